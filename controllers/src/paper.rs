//! The paper's full experimental system (sections 6–8): the section-6 law with
//!
//! - **camera pan** (7.1): the camera turns to keep the line in view; the measured points are
//!   mapped to the robot frame through the pan (`protocol::camera`), and a focus rule re-centres
//!   the line when it drifts out of a dead band;
//! - **speed modulation** (8): V from the curvature c estimated in the image, between a floor and a
//!   ceiling (V = √(a_lat/|c|), a bound on the lateral acceleration), and inside the wheel-speed limits;
//! - **adaptive horizon**: σ adapted through the horizon (the target row is the one whose ground
//!   point lies nearest H = σ*/|c| ahead of P, within [h_min, h_max]) and ϖ through k, with the
//!   section-6 gain k = V·(1 + √(1 − H²c²))/H² at the target point's own H;
//! - **the width check** (7): bright runs narrower or wider than the line can look on their row are
//!   rejected before the middle of the first and last run is taken.
//!
//! Each part can be switched off alone ([`PaperOptions`]). Lost line: the last target point and
//! curvature are held, and the camera keeps its last pan target.

use crate::perception::{fit_circle, HeldMeasurement, Horizon, HorizonRow, Perception};
use crate::{Action, Observation, Policy};
use protocol::config::WheelLimits;
use protocol::{CameraModel, ConfigError};
use serde::Serialize;
use serde_json::json;

/// How the camera re-centres the line once it leaves the dead band.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Recentre {
    /// Turn by a fixed angle (rad) towards the line.
    Step(f64),
    /// Turn by this fraction of the line's bearing from the camera axis.
    Proportional(f64),
}

/// The focus rule of section 7.1: "focus on the white line if this one is far too much from the
/// centre of the picture".
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct FocusRule {
    /// Half-width (pixels, from the centre column) inside which the camera does not move.
    pub dead_band_px: f64,
    pub recentre: Recentre,
}

impl Default for FocusRule {
    fn default() -> Self {
        FocusRule {
            dead_band_px: 8.0,
            recentre: Recentre::Proportional(0.8),
        }
    }
}

/// Which parts of the full system are on (all by default).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PaperOptions {
    pub pan: bool,
    pub speed_modulation: bool,
    pub width_check: bool,
    pub adaptive_horizon: bool,
}

impl Default for PaperOptions {
    fn default() -> Self {
        PaperOptions {
            pan: true,
            speed_modulation: true,
            width_check: true,
            adaptive_horizon: true,
        }
    }
}

/// The full system's settings as the user gives them (None: the default).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PaperTuning {
    pub options: PaperOptions,
    pub v_min: Option<f64>,
    pub lateral_accel: Option<f64>,
    pub target_sigma: Option<f64>,
    pub focus: Option<FocusRule>,
}

impl PaperTuning {
    /// Applies these settings to `params` and checks them.
    pub fn apply(&self, mut params: PaperParams) -> Result<PaperParams, ConfigError> {
        params.options = self.options;
        params.v_min = self.v_min.unwrap_or(params.v_min);
        params.lateral_accel = self.lateral_accel.unwrap_or(params.lateral_accel);
        params.target_sigma = self.target_sigma.unwrap_or(params.target_sigma);
        params.focus = self.focus.unwrap_or(params.focus);
        params.validate()?;
        Ok(params)
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct PaperParams {
    /// Speed ceiling (the speed on straights; the constant speed without modulation).
    pub v_max: f64,
    /// Speed floor.
    pub v_min: f64,
    /// Lateral acceleration bound of the speed modulation (m/s²).
    pub lateral_accel: f64,
    /// σ* = H·|c| the adaptive horizon aims at.
    pub target_sigma: f64,
    /// Horizon range (m ahead of P); `h_max` is also the horizon without adaptation.
    pub h_min: f64,
    pub h_max: f64,
    pub threshold: u8,
    /// Rows measured on every frame (the target point and the curvature fit come from them).
    pub rows: Vec<HorizonRow>,
    /// The line's width on the ground (m), for the width check.
    pub line_width_m: f64,
    /// Weight of a new curvature estimate in its low-pass filter, in (0, 1].
    pub smoothing: f64,
    /// Cap on σ = H·|c| in the gain formula (it needs σ < 1).
    pub max_sigma: f64,
    pub focus: FocusRule,
    pub options: PaperOptions,
    pub wheel_limits: Option<WheelLimits>,
    /// The pan joint's range (rad), so the law never asks for more.
    pub pan_range: f64,
}

impl PaperParams {
    /// Rows every `row_step` pixels from the bottom of the image, defaults elsewhere.
    pub fn new(
        camera: &CameraModel,
        v_max: f64,
        h_max: Horizon,
        threshold: u8,
        line_width_m: f64,
    ) -> Result<PaperParams, ConfigError> {
        ConfigError::check_range("v0", v_max, 0.0, 5.0)?;
        let h_max = HorizonRow::resolve(camera, h_max)?.distance_m();
        let row_step = (camera.height / 60).max(1);
        let rows = (0..camera.height / row_step)
            .map(|i| camera.height - 1 - i * row_step)
            .filter_map(|r| HorizonRow::resolve(camera, Horizon::Row(r)).ok())
            .collect();
        Ok(PaperParams {
            v_max,
            v_min: 0.1 * v_max.max(0.0),
            lateral_accel: 0.15,
            target_sigma: 0.7,
            h_min: 0.0,
            h_max,
            threshold,
            rows,
            line_width_m,
            smoothing: 0.3,
            max_sigma: 0.95,
            focus: FocusRule::default(),
            options: PaperOptions::default(),
            wheel_limits: None,
            pan_range: camera.pan.range_deg.to_radians(),
        })
    }

    /// Checks the user-given parts; errors name the flag and its range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        ConfigError::check_range("v_min", self.v_min, 0.0, self.v_max.max(0.0))?;
        ConfigError::check_above("lateral_accel", self.lateral_accel, 0.0, 100.0)?;
        ConfigError::check_above("target_sigma", self.target_sigma, 0.0, 1.0)?;
        ConfigError::check_range("pan_dead_band_px", self.focus.dead_band_px, 0.0, 1e4)?;
        match self.focus.recentre {
            Recentre::Step(a) => {
                ConfigError::check_above("pan_step_deg", a, 0.0, std::f64::consts::PI)
            }
            Recentre::Proportional(g) => ConfigError::check_above("pan_gain", g, 0.0, 1.0),
        }
    }

    /// The section-6 gain at horizon `h` for curvature `c`, per unit of speed: k/V.
    pub fn gain_per_speed(&self, h: f64, curvature: f64) -> f64 {
        let sigma = (h * curvature.abs()).min(self.max_sigma);
        (1.0 + (1.0 - sigma * sigma).sqrt()) / (h * h)
    }

    /// The speed for curvature `c` (the ceiling without modulation).
    pub fn speed(&self, curvature: f64) -> f64 {
        if !self.options.speed_modulation {
            return self.v_max;
        }
        let bound = if curvature == 0.0 {
            f64::INFINITY
        } else {
            (self.lateral_accel / curvature.abs()).sqrt()
        };
        bound.clamp(self.v_min, self.v_max)
    }

    /// The horizon the target point should sit at for curvature `c`.
    pub fn horizon_for(&self, curvature: f64) -> f64 {
        if !self.options.adaptive_horizon || curvature == 0.0 {
            return self.h_max;
        }
        (self.target_sigma / curvature.abs()).clamp(self.h_min, self.h_max)
    }
}

/// The bright runs `[start, end)` of one row, keeping only those whose width (pixels) lies in
/// `[min_px, max_px]` when a width window is given (the width check of section 7).
pub fn bright_runs(
    pixels: &[u8],
    threshold: u8,
    width_px: Option<(f64, f64)>,
    out: &mut Vec<(usize, usize)>,
) {
    out.clear();
    let mut j = 0;
    while j < pixels.len() {
        if pixels[j] < threshold {
            j += 1;
            continue;
        }
        let start = j;
        while j < pixels.len() && pixels[j] >= threshold {
            j += 1;
        }
        let run = (j - start) as f64;
        if width_px.is_none_or(|(lo, hi)| (lo..=hi).contains(&run)) {
            out.push((start, j));
        }
    }
}

/// The paper's point on a row: the middle of the first and the last (accepted) run.
pub fn line_column(pixels: &[u8], threshold: u8, width_px: Option<(f64, f64)>) -> Option<f64> {
    let mut runs = Vec::new();
    bright_runs(pixels, threshold, width_px, &mut runs);
    Some((runs.first()?.0 + runs.last()?.1) as f64 / 2.0)
}

/// The middle of the run nearest column `near`: where a tight curve crosses a row twice, the
/// middle of the first and last run lies between the two branches, off the line.
pub fn nearest_run(runs: &[(usize, usize)], near: f64) -> Option<f64> {
    runs.iter()
        .map(|&(a, b)| (a + b) as f64 / 2.0)
        .min_by(|x, y| (x - near).abs().total_cmp(&(y - near).abs()))
}

/// One measured point: its column, its row's centre column and its ground point in the robot
/// frame and in the panned camera's frame.
#[derive(Clone, Copy, Debug)]
struct Seen {
    column: f64,
    centre_u: f64,
    robot: (f64, f64),
    pan_frame: (f64, f64),
}

#[derive(Clone, Debug)]
pub struct PaperLaw {
    params: PaperParams,
    camera: CameraModel,
    perception: Perception,
    held: HeldMeasurement,
    curvature: f64,
    /// The last target point (robot frame) and the last pan target.
    target: Option<(f64, f64)>,
    pan_target: f64,
    /// The side (±1) the camera searches first while no row sees the line.
    search_side: f64,
    seen: Vec<Seen>,
    points: Vec<(f64, f64)>,
    runs: Vec<(usize, usize)>,
    /// The column of the nearest row's point on the last frame, where tracing starts.
    start_column: Option<f64>,
}

impl PaperLaw {
    pub fn new(params: PaperParams, camera: &CameraModel, perception: Perception) -> PaperLaw {
        PaperLaw {
            params,
            camera: camera.clone(),
            perception,
            held: HeldMeasurement::default(),
            curvature: 0.0,
            target: None,
            pan_target: 0.0,
            search_side: 1.0,
            seen: Vec::new(),
            points: Vec::new(),
            runs: Vec::new(),
            start_column: None,
        }
    }

    pub fn params(&self) -> &PaperParams {
        &self.params
    }

    /// The filtered curvature estimate (1/m).
    pub fn curvature(&self) -> f64 {
        self.curvature
    }

    /// The line's points measured on the last frame, in the robot frame (m), nearest row first.
    pub fn seen_points(&self) -> Vec<(f64, f64)> {
        self.seen.iter().map(|s| s.robot).collect()
    }

    fn width_window(&self, row: &HorizonRow) -> Option<(f64, f64)> {
        // Across a row the line looks at least its width wide, and wider when it crosses the row
        // at a slant (up to 1/cos 70° ≈ 3× here); a pixel of blur either way.
        self.params.options.width_check.then(|| {
            let px = self.params.line_width_m / row.scanline.metres_per_px;
            (0.6 * px - 1.5, 3.0 * px + 2.0)
        })
    }

    /// Measures every row of the frame, nearest row first, tracing the line upwards: on each row
    /// the run nearest the previous row's point (a jump of more than an eighth of the image ends
    /// the trace, the line has left the rows' reach or turned back).
    fn measure(&mut self, frame: &[u8], pan: f64) {
        self.seen.clear();
        let width = self.camera.width as usize;
        let max_jump = width as f64 / 8.0;
        let mut near = self.start_column;
        for i in 0..self.params.rows.len() {
            let row = self.params.rows[i];
            let start = row.row as usize * width;
            bright_runs(
                &frame[start..start + width],
                self.params.threshold,
                self.width_window(&row),
                &mut self.runs,
            );
            let u = match near {
                Some(n) => match nearest_run(&self.runs, n) {
                    Some(u) if (u - n).abs() <= max_jump || self.seen.is_empty() => u,
                    Some(_) if !self.seen.is_empty() => break,
                    _ => continue,
                },
                None if self.runs.is_empty() => continue,
                None => (self.runs[0].0 + self.runs[self.runs.len() - 1].1) as f64 / 2.0,
            };
            near = Some(u);
            let pan_frame = (row.scanline.x, row.scanline.lateral_at(u));
            let robot = self.camera.pan_to_robot(pan, pan_frame);
            self.seen.push(Seen {
                column: u,
                centre_u: row.scanline.centre_u,
                robot,
                pan_frame,
            });
        }
        self.start_column = self.seen.first().map(|s| s.column);
    }

    /// Curvature from the seen points: a circle fit, signed by the side of the centre relative to
    /// the direction from the nearest to the farthest point (left positive).
    fn fit(&mut self) -> Option<f64> {
        self.points.clear();
        self.points.extend(self.seen.iter().map(|s| s.robot));
        let (cx, cy, r) = fit_circle(&self.points)?;
        if !r.is_finite() {
            return Some(0.0);
        }
        let (first, last) = (self.points[0], self.points[self.points.len() - 1]);
        let n = self.points.len() as f64;
        let (mx, my) = self
            .points
            .iter()
            .fold((0.0, 0.0), |(a, b), p| (a + p.0 / n, b + p.1 / n));
        let (dx, dy) = (last.0 - first.0, last.1 - first.1);
        let side = (dx * (cy - my) - dy * (cx - mx)).signum();
        Some(side / r)
    }

    /// The target: walking along the traced line from the nearest row, the first point at least
    /// `h` ahead of P (where the line crosses the horizon x = h, as in the paper); when the line
    /// never gets that far ahead (a curve tighter than h), its point farthest ahead.
    fn target_near(&self, h: f64) -> Option<Seen> {
        let first_past = self.seen.iter().find(|s| s.robot.0 >= h).copied();
        first_past.or_else(|| {
            self.seen
                .iter()
                .copied()
                .max_by(|a, b| a.robot.0.total_cmp(&b.robot.0))
        })
    }

    /// The focus rule: where the camera should turn so the target stays near the centre column.
    fn focus(&mut self, target: &Seen, pan: f64) {
        let off = target.column - target.centre_u;
        if off.abs() <= self.params.focus.dead_band_px {
            self.pan_target = pan;
            return;
        }
        let bearing = target
            .pan_frame
            .1
            .atan2(target.pan_frame.0 - self.camera.mount_forward_m);
        self.search_side = if bearing + pan >= 0.0 { 1.0 } else { -1.0 };
        let turn = match self.params.focus.recentre {
            Recentre::Step(a) => a.copysign(bearing),
            Recentre::Proportional(g) => g * bearing,
        };
        self.pan_target = (pan + turn).clamp(-self.params.pan_range, self.params.pan_range);
    }

    /// No row sees the line: sweep the camera to one end of its range, then to the other,
    /// starting on the side the line was last seen.
    fn search(&mut self, pan: f64) {
        let end = self.search_side * self.params.pan_range;
        if (pan - end).abs() < 1e-9 {
            self.search_side = -self.search_side;
        }
        self.pan_target = self.search_side * self.params.pan_range;
    }

    /// ω and V for target point `(h, z)` and the current curvature, inside the wheel limits.
    fn command(&self, (h, z): (f64, f64)) -> (f64, f64) {
        let g = self.params.gain_per_speed(h.max(1e-3), self.curvature) * z; // ω/V
        let mut v = self.params.speed(self.curvature);
        if let Some(limits) = &self.params.wheel_limits {
            v = v.min(limits.max_wheel_speed / (1.0 + 0.5 * limits.axle_m * g.abs()));
        }
        (v, g * v)
    }
}

impl Policy for PaperLaw {
    fn act(&mut self, obs: &Observation) -> Action {
        let (target, c) = match self.perception {
            Perception::Image => {
                self.measure(obs.frame, obs.pan);
                let c = self.fit();
                if let Some(c) = c {
                    self.curvature += self.params.smoothing * (c - self.curvature);
                }
                let seen = self.target_near(self.params.horizon_for(self.curvature));
                if self.params.options.pan {
                    match &seen {
                        Some(t) => self.focus(t, obs.pan),
                        None => self.search(obs.pan),
                    }
                }
                (seen.map(|s| s.robot), None)
            }
            Perception::Exact => match obs.exact {
                Some(e) => (
                    e.z.map(|z| (self.params.h_max, z)),
                    e.z.map(|_| e.curvature),
                ),
                None => (None, None),
            },
        };
        if let Some(c) = c {
            self.curvature += self.params.smoothing * (c - self.curvature);
        }
        self.held.update(target.map(|t| t.1));
        if target.is_some() {
            self.target = target;
        }
        let (mut v, mut omega) = self.command(self.target.unwrap_or((self.params.h_max, 0.0)));
        if target.is_none() && self.params.options.pan {
            // Searching: creep at the floor speed on the same arc until the camera finds the line.
            let slow = self.params.v_min / v.max(1e-9);
            (v, omega) = (v * slow.min(1.0), omega * slow.min(1.0));
        }
        let pan = (self.params.options.pan && self.perception == Perception::Image)
            .then_some(self.pan_target);
        Action { v, omega, pan }
    }

    fn reset(&mut self) {
        self.held = HeldMeasurement::default();
        self.curvature = 0.0;
        self.target = None;
        self.pan_target = 0.0;
        self.search_side = 1.0;
        self.start_column = None;
    }

    fn memory(&self) -> Vec<u8> {
        crate::memory::encode(&(
            self.held,
            self.curvature,
            self.target,
            self.pan_target,
            self.search_side,
            self.start_column,
        ))
    }

    fn set_memory(&mut self, memory: &[u8]) -> Result<(), String> {
        (
            self.held,
            self.curvature,
            self.target,
            self.pan_target,
            self.search_side,
            self.start_column,
        ) = crate::memory::decode(memory)?;
        Ok(())
    }

    fn last_measurement(&self) -> Option<f64> {
        self.held.current()
    }

    fn horizon_m(&self) -> f64 {
        self.params.h_max
    }

    fn describe(&self) -> serde_json::Value {
        let p = &self.params;
        json!({
            "controller": "paper",
            "v_max": p.v_max,
            "v_min": p.v_min,
            "lateral_accel": p.lateral_accel,
            "target_sigma": p.target_sigma,
            "horizon_m": p.h_max,
            "h_min": p.h_min,
            "threshold": p.threshold,
            "perception": self.perception,
            "rows": p.rows.len(),
            "line_width_m": p.line_width_m,
            "curvature_smoothing": p.smoothing,
            "max_sigma": p.max_sigma,
            "focus": p.focus,
            "options": p.options,
            "pan_range_rad": p.pan_range,
            "wheel_limits": p.wheel_limits.as_ref().map(|w| json!({"axle_m": w.axle_m, "max_wheel_speed": w.max_wheel_speed})),
            "lost_line": "hold the last target point, curvature and pan target",
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn width_check_rejects_a_blob_wider_than_the_line() {
        let mut row = vec![40u8; 320];
        row[100..104].fill(230); // the line: 4 px
        row[200..260].fill(230); // a bright object: 60 px
        let plain = line_column(&row, 135, None).unwrap();
        assert_eq!(
            plain,
            (100 + 260) as f64 / 2.0,
            "without the check the blob drags the point"
        );
        assert_eq!(line_column(&row, 135, Some((2.0, 12.0))).unwrap(), 102.0);
        assert_eq!(
            line_column(&row[..150], 135, Some((6.0, 12.0))),
            None,
            "a run too narrow is rejected too"
        );
    }

    #[test]
    fn speed_lies_between_floor_and_ceiling_and_falls_with_curvature() {
        let cam = CameraModel::default();
        let p = PaperParams::new(&cam, 0.4, Horizon::Metres(0.3), 135, 0.02).unwrap();
        assert_eq!(p.speed(0.0), 0.4);
        assert!(p.speed(2.5) < p.speed(1.0) && p.speed(1.0) < 0.4);
        assert_eq!(p.speed(1e6), p.v_min);
        assert!((p.speed(2.5) - (0.15f64 / 2.5).sqrt()).abs() < 1e-12);
        let fixed = PaperParams {
            options: PaperOptions {
                speed_modulation: false,
                ..Default::default()
            },
            ..p.clone()
        };
        assert_eq!(fixed.speed(2.5), 0.4);
        // σ through the horizon: H·|c| = σ* until the horizon hits its bounds.
        assert!((p.horizon_for(2.5) * 2.5 - 0.7).abs() < 1e-12);
        assert_eq!(p.horizon_for(0.1), p.h_max);
    }

    #[test]
    fn the_gain_puts_p_on_the_circle_at_any_horizon() {
        // ϖ = V/(k R²) = 1 − √(1 − σ²) with σ = H/R: the section-6 condition.
        let cam = CameraModel::default();
        let p = PaperParams::new(&cam, 0.3, Horizon::Metres(0.3), 135, 0.02).unwrap();
        for (h, r) in [(0.25, 0.5), (0.18, 0.2), (0.3, 2.0)] {
            let k = 0.3 * p.gain_per_speed(h, 1.0 / r);
            let (sigma, varpi) = (h / r, 0.3 / (k * r * r));
            assert!((varpi - (1.0 - (1.0 - sigma * sigma).sqrt())).abs() < 1e-12);
        }
    }

    #[test]
    fn bad_settings_name_the_flag() {
        let cam = CameraModel::default();
        let p = PaperParams::new(&cam, 0.4, Horizon::Metres(0.3), 135, 0.02).unwrap();
        let bad = |t: PaperTuning| t.apply(p.clone()).unwrap_err().field;
        assert_eq!(
            bad(PaperTuning {
                v_min: Some(0.5),
                ..Default::default()
            }),
            "v_min"
        );
        assert_eq!(
            bad(PaperTuning {
                lateral_accel: Some(-1.0),
                ..Default::default()
            }),
            "lateral_accel"
        );
        assert_eq!(
            bad(PaperTuning {
                target_sigma: Some(1.2),
                ..Default::default()
            }),
            "target_sigma"
        );
        assert_eq!(
            bad(PaperTuning {
                focus: Some(FocusRule {
                    dead_band_px: -1.0,
                    ..Default::default()
                }),
                ..Default::default()
            }),
            "pan_dead_band_px"
        );
        assert_eq!(
            bad(PaperTuning {
                focus: Some(FocusRule {
                    dead_band_px: 4.0,
                    recentre: Recentre::Proportional(2.0)
                }),
                ..Default::default()
            }),
            "pan_gain"
        );
        assert!(PaperTuning::default().apply(p).is_ok());
    }

    #[test]
    fn wheel_limits_bound_the_commanded_speed() {
        let cam = CameraModel::default();
        let mut p = PaperParams::new(&cam, 0.6, Horizon::Metres(0.3), 135, 0.02).unwrap();
        p.wheel_limits = Some(WheelLimits {
            axle_m: 0.074,
            max_wheel_speed: 0.3,
        });
        let law = PaperLaw::new(p, &cam, Perception::Image);
        let (v, omega) = law.command((0.3, 0.05));
        assert!(
            v + 0.5 * 0.074 * omega.abs() <= 0.3 + 1e-12,
            "v {v} ω {omega}"
        );
    }
}
