//! The paper's closed-loop analysis on a circle (section 5), as pure math.
//!
//! The state is `(u, v)` of eq. 3 — O's position in the robot frame, scaled by R — and it
//! evolves by eq. 6 in the time `τ = k R t`. Equation numbers are the paper's, with two of its
//! misprints corrected (re-derived symbolically and checked by simulation): eq. 8's equilibrium is
//! ū = σ, v̄ = (√(1−σ²) + √(1−σ²+4ϖ))/2, and eq. 10's first entry is J11 = −σ v̄ / √(1−σ²).

use protocol::{CameraModel, ConfigError};
use rayon::prelude::*;
use serde::Serialize;

/// The paper's convergence criterion: within `0.1 σ` of the equilibrium in the (u, v) plane.
pub const ARRIVAL_RADIUS_PER_SIGMA: f64 = 0.1;
/// RK4 step in τ: small against the fastest rate (|trace| < 3 on the paper's parameters).
const DT: f64 = 0.05;

/// `value` must lie in the open interval `(lo, hi)`; the message names the interval.
fn check_open(field: &str, value: f64, lo: f64, hi: f64) -> Result<(), ConfigError> {
    if value.is_finite() && value > lo && value < hi {
        Ok(())
    } else {
        Err(ConfigError::new(
            field,
            format!("{value} is outside the allowed range ({lo}, {hi})"),
        ))
    }
}

/// `√(1 − u²)`, clamped at 0 so RK4's intermediate stages just past |u| = 1 stay finite.
fn root(u: f64) -> f64 {
    (1.0 - u * u).max(0.0).sqrt()
}

/// eq. 11: the scaled lateral offset `z = Z / R` of the target point.
pub fn z_of(u: f64, v: f64) -> f64 {
    v - root(u)
}

/// The state just after an inflection point between two arcs of the same radius (Fig. 5):
/// the new circle is the mirror image, so `u` and `z` change sign.
pub fn inflection_jump((u, v): (f64, f64)) -> (f64, f64) {
    (-u, 2.0 * root(u) - v)
}

/// Section 6: the ϖ that puts P exactly on the circle (`v̄ = 1`), eq. 17.
pub fn section6_varpi(sigma: f64) -> f64 {
    1.0 - (1.0 - sigma * sigma).sqrt()
}

/// `z_max = Z_max(H) / R` for the paper's camera, where `Z_max(H)` is the half-width of the
/// ground it sees on the line `H` ahead of P. `None` when no such line is in front of it.
pub fn camera_z_max(horizon_m: f64, radius_m: f64) -> Option<f64> {
    CameraModel::default()
        .half_width_at(horizon_m)
        .map(|z| z / radius_m)
}

/// One eigenvalue of the 2×2 Jacobian.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Eigenvalue {
    pub re: f64,
    pub im: f64,
}

/// The physical parameters behind σ and ϖ (eq. 7).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Physical {
    pub radius_m: f64,
    pub horizon_m: f64,
    /// Forward speed V0 (m/s).
    pub v0: f64,
    /// Gain k of ω = k Z (1/(m·s)).
    pub k: f64,
}

impl Physical {
    pub fn new(radius_m: f64, horizon_m: f64, v0: f64, k: f64) -> Result<Self, ConfigError> {
        ConfigError::check_above("radius", radius_m, 0.0, f64::INFINITY)?;
        ConfigError::check_above("horizon_m", horizon_m, 0.0, f64::INFINITY)?;
        ConfigError::check_above("v0", v0, 0.0, f64::INFINITY)?;
        ConfigError::check_above("k", k, 0.0, f64::INFINITY)?;
        Ok(Self {
            radius_m,
            horizon_m,
            v0,
            k,
        })
    }

    /// The inverse of eq. 7: `H = σ R`, `k = V0 / (ϖ R²)`.
    pub fn from_dimensionless(sigma: f64, varpi: f64, radius_m: f64, v0: f64) -> Self {
        Self {
            radius_m,
            horizon_m: sigma * radius_m,
            v0,
            k: v0 / (varpi * radius_m * radius_m),
        }
    }

    /// σ = H / R.
    pub fn sigma(&self) -> f64 {
        self.horizon_m / self.radius_m
    }

    /// ϖ = V0 / (k R²).
    pub fn varpi(&self) -> f64 {
        self.v0 / (self.k * self.radius_m * self.radius_m)
    }
}

/// Which constraints a trajectory must keep on its way to the equilibrium.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Constraint {
    /// eqs. 4 and 5: `|u| ≤ 1` (the horizon meets the circle) and `v > 0` (Z is defined).
    Geometry,
    /// Also `|z| ≤ z_max`: the target point stays in the field of vision (eq. 11).
    GeometryAndVision,
}

/// How an integrated trajectory ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Outcome {
    /// Reached within 0.1σ of the equilibrium at this τ.
    Arrived(f64),
    /// Broke a constraint at this τ.
    Left(f64),
    /// Neither, within the time limit.
    TimedOut,
}

/// A grid of initial states: cell centres over `u ∈ [−1, 1]`, `v ∈ (0, v_max]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PhaseGrid {
    pub nu: usize,
    pub nv: usize,
    pub v_max: f64,
}

impl PhaseGrid {
    pub fn cell_centre(&self, i: usize, j: usize) -> (f64, f64) {
        (
            -1.0 + (i as f64 + 0.5) * 2.0 / self.nu as f64,
            (j as f64 + 0.5) * self.v_max / self.nv as f64,
        )
    }

    /// The cell holding `(u, v)`, if it is in the grid's box.
    pub fn cell_of(&self, u: f64, v: f64) -> Option<(usize, usize)> {
        let (fi, fj) = (
            (u + 1.0) / 2.0 * self.nu as f64,
            v / self.v_max * self.nv as f64,
        );
        (fi >= 0.0 && fj >= 0.0 && fi < self.nu as f64 && fj < self.nv as f64)
            .then_some((fi as usize, fj as usize))
    }
}

/// The numerical domain of attraction on a [`PhaseGrid`]: for each cell, the τ at which
/// the trajectory from its centre arrives, or `None` if it does not (keeping the constraint).
#[derive(Clone, Debug, PartialEq)]
pub struct Domain {
    pub grid: PhaseGrid,
    pub constraint: Constraint,
    /// Row-major in `v`: index `j * nu + i`.
    arrival: Vec<Option<f64>>,
}

impl Domain {
    pub fn contains(&self, u: f64, v: f64) -> bool {
        self.grid
            .cell_of(u, v)
            .is_some_and(|(i, j)| self.arrival[j * self.grid.nu + i].is_some())
    }

    /// Fraction of the box `[−1, 1] × (0, v_max]` in the domain.
    pub fn area_fraction(&self) -> f64 {
        self.arrival.iter().filter(|a| a.is_some()).count() as f64 / self.arrival.len() as f64
    }

    /// The longest arrival time over the domain: `T_s` of section 5.3.
    pub fn max_arrival_tau(&self) -> Option<f64> {
        self.arrival.iter().flatten().copied().reduce(f64::max)
    }
}

/// The closed loop on a circle for given σ = H/R, ϖ = V0/(kR²) and optional z_max = Z_max/R.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CircleAnalysis {
    pub sigma: f64,
    pub varpi: f64,
    pub z_max: Option<f64>,
}

impl CircleAnalysis {
    /// Checks σ ∈ (0, 1) (the horizon inside the circle), ϖ > 0 and z_max > 0.
    pub fn new(sigma: f64, varpi: f64, z_max: Option<f64>) -> Result<Self, ConfigError> {
        check_open("sigma", sigma, 0.0, 1.0)?;
        check_open("varpi", varpi, 0.0, f64::INFINITY)?;
        if let Some(z) = z_max {
            check_open("z_max", z, 0.0, f64::INFINITY)?;
        }
        Ok(Self {
            sigma,
            varpi,
            z_max,
        })
    }

    /// From physical parameters; a σ out of range is reported against `horizon_m`, and a
    /// missing z_max comes from the paper's camera.
    pub fn from_physical(p: &Physical, z_max: Option<f64>) -> Result<Self, ConfigError> {
        let sigma = p.sigma();
        check_open("sigma", sigma, 0.0, 1.0).map_err(|e| {
            ConfigError::new(
                "horizon_m",
                format!("horizon_m / radius = {sigma} ({})", e.message),
            )
        })?;
        let z_max = z_max.or_else(|| camera_z_max(p.horizon_m, p.radius_m));
        Self::new(sigma, p.varpi(), z_max)
    }

    /// eq. 6: `(du/dτ, dv/dτ)`.
    pub fn field(&self, u: f64, v: f64) -> (f64, f64) {
        let r = root(u);
        (v * r - v * v + self.varpi, (u - self.sigma) * (v - r))
    }

    /// The only equilibrium, corrected eq. 8: `ū = σ`, `v̄ = (√(1−σ²) + √(1−σ²+4ϖ)) / 2`.
    pub fn equilibrium(&self) -> (f64, f64) {
        let c = 1.0 - self.sigma * self.sigma;
        (self.sigma, (c.sqrt() + (c + 4.0 * self.varpi).sqrt()) / 2.0)
    }

    /// |OP| at the equilibrium, in metres, for a circle of radius `radius_m`: `v̄ R`.
    pub fn op_distance(&self, radius_m: f64) -> f64 {
        self.equilibrium().1 * radius_m
    }

    /// Steady lateral error `(v̄ − 1) R` (negative: P runs inside the circle).
    pub fn steady_lateral_error(&self, radius_m: f64) -> f64 {
        (self.equilibrium().1 - 1.0) * radius_m
    }

    /// eq. 9: the Jacobian of the field at `(u, v)`, `|u| < 1`.
    pub fn jacobian_at(&self, u: f64, v: f64) -> [[f64; 2]; 2] {
        let r = root(u);
        [
            [-u * v / r, r - 2.0 * v],
            [v - r + u * (u - self.sigma) / r, u - self.sigma],
        ]
    }

    /// eq. 10 with the corrected first entry `J11 = −(σ/2)(1 + √(1 + 4ϖ/(1−σ²)))`.
    pub fn jacobian_at_equilibrium(&self) -> [[f64; 2]; 2] {
        let (s, w) = (self.sigma, self.varpi);
        let c = 1.0 - s * s;
        let j11 = -(s / 2.0) * (1.0 + (1.0 + 4.0 * w / c).sqrt());
        let wide = (c + 4.0 * w).sqrt();
        [[j11, -wide], [(wide - c.sqrt()) / 2.0, 0.0]]
    }

    pub fn trace(&self) -> f64 {
        let j = self.jacobian_at_equilibrium();
        j[0][0] + j[1][1]
    }

    pub fn determinant(&self) -> f64 {
        let j = self.jacobian_at_equilibrium();
        j[0][0] * j[1][1] - j[0][1] * j[1][0]
    }

    /// Eigenvalues of the equilibrium's Jacobian: a complex pair (`im = ±…`) or two reals.
    pub fn eigenvalues(&self) -> [Eigenvalue; 2] {
        let (t, d) = (self.trace(), self.determinant());
        let disc = t * t - 4.0 * d;
        if disc < 0.0 {
            let im = (-disc).sqrt() / 2.0;
            [
                Eigenvalue { re: t / 2.0, im },
                Eigenvalue {
                    re: t / 2.0,
                    im: -im,
                },
            ]
        } else {
            let s = disc.sqrt();
            [
                Eigenvalue {
                    re: (t + s) / 2.0,
                    im: 0.0,
                },
                Eigenvalue {
                    re: (t - s) / 2.0,
                    im: 0.0,
                },
            ]
        }
    }

    /// Locally asymptotically stable: both eigenvalues in the open left half-plane.
    pub fn is_stable(&self) -> bool {
        self.trace() < 0.0 && self.determinant() > 0.0
    }

    /// eq. 13: the distance from the equilibrium to the vision boundary `z = z_max` (a unit
    /// circle centred on `(0, z_max)`), divided by σ. `None` without z_max.
    pub fn margin(&self) -> Option<f64> {
        let z = self.z_max?;
        let (_, v) = self.equilibrium();
        Some((1.0 - (self.sigma * self.sigma + (v - z) * (v - z)).sqrt()) / self.sigma)
    }

    /// eq. 12, the paper's recommendation for a good domain of attraction: ϖ ≤ σ²/4.
    pub fn satisfies_eq12(&self) -> bool {
        self.varpi <= self.sigma * self.sigma / 4.0
    }

    fn keeps(&self, constraint: Constraint, (u, v): (f64, f64)) -> bool {
        let geometry = u.abs() <= 1.0 && v > 0.0;
        match constraint {
            Constraint::Geometry => geometry,
            Constraint::GeometryAndVision => {
                geometry && self.z_max.is_some_and(|z| z_of(u, v).abs() <= z)
            }
        }
    }

    /// Time limit in τ: long enough for the slowest mode to shrink a unit error below 0.1σ
    /// many times over, bounded to keep tiny-ϖ cases finite.
    fn tau_limit(&self) -> f64 {
        let slow = self
            .eigenvalues()
            .iter()
            .map(|e| e.re.abs())
            .fold(f64::INFINITY, f64::min);
        (60.0 / slow).clamp(200.0, 4000.0)
    }

    fn rk4_step(&self, (u, v): (f64, f64), h: f64) -> (f64, f64) {
        let k1 = self.field(u, v);
        let k2 = self.field(u + h / 2.0 * k1.0, v + h / 2.0 * k1.1);
        let k3 = self.field(u + h / 2.0 * k2.0, v + h / 2.0 * k2.1);
        let k4 = self.field(u + h * k3.0, v + h * k3.1);
        (
            u + h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0),
            v + h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1),
        )
    }

    /// Integrates eq. 6 with RK4 from `start`, calling `visit` on every state (start included),
    /// until the state is within 0.1σ of the equilibrium, breaks `constraint`, or time runs out.
    pub fn integrate(
        &self,
        start: (f64, f64),
        constraint: Constraint,
        mut visit: impl FnMut((f64, f64)),
    ) -> Outcome {
        let eq = self.equilibrium();
        let radius = ARRIVAL_RADIUS_PER_SIGMA * self.sigma;
        let steps = (self.tau_limit() / DT).ceil() as usize;
        let mut s = start;
        for n in 0..=steps {
            visit(s);
            let tau = n as f64 * DT;
            if !self.keeps(constraint, s) {
                return Outcome::Left(tau);
            }
            if (s.0 - eq.0).hypot(s.1 - eq.1) <= radius {
                return Outcome::Arrived(tau);
            }
            s = self.rk4_step(s, DT);
        }
        Outcome::TimedOut
    }

    /// The trajectory from `start` (see [`CircleAnalysis::integrate`]), for plotting.
    pub fn trajectory(
        &self,
        start: (f64, f64),
        constraint: Constraint,
    ) -> (Vec<(f64, f64)>, Outcome) {
        let mut points = Vec::new();
        let outcome = self.integrate(start, constraint, |p| points.push(p));
        (points, outcome)
    }

    /// The numerical domain of attraction: cells whose centre's trajectory arrives while
    /// keeping `constraint`. The vision variant needs z_max (error names `z_max`).
    pub fn domain_of_attraction(
        &self,
        grid: PhaseGrid,
        constraint: Constraint,
    ) -> Result<Domain, ConfigError> {
        if constraint == Constraint::GeometryAndVision && self.z_max.is_none() {
            return Err(ConfigError::new(
                "z_max",
                "no value given: the domain inside the field of vision needs it",
            ));
        }
        let arrival = (0..grid.nu * grid.nv)
            .into_par_iter()
            .map(|idx| {
                match self.integrate(
                    grid.cell_centre(idx % grid.nu, idx / grid.nu),
                    constraint,
                    |_| {},
                ) {
                    Outcome::Arrived(tau) => Some(tau),
                    _ => None,
                }
            })
            .collect();
        Ok(Domain {
            grid,
            constraint,
            arrival,
        })
    }

    /// Section 5.3's stabilisation angle for an arrival time `tau`: `φ = ϖ τ` (rad, eq. 15).
    pub fn angle_of(&self, tau: f64) -> f64 {
        self.varpi * tau
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fig4() -> CircleAnalysis {
        CircleAnalysis::new(0.6, 0.07, None).unwrap()
    }

    fn finite_difference_jacobian(a: &CircleAnalysis, (u, v): (f64, f64)) -> [[f64; 2]; 2] {
        let h = 1e-6;
        let du = (a.field(u + h, v), a.field(u - h, v));
        let dv = (a.field(u, v + h), a.field(u, v - h));
        [
            [
                (du.0 .0 - du.1 .0) / (2.0 * h),
                (dv.0 .0 - dv.1 .0) / (2.0 * h),
            ],
            [
                (du.0 .1 - du.1 .1) / (2.0 * h),
                (dv.0 .1 - dv.1 .1) / (2.0 * h),
            ],
        ]
    }

    #[test]
    fn equilibrium_is_a_zero_of_the_field() {
        for &(s, w) in &[(0.6, 0.07), (0.1, 0.0025), (0.9, 2.0), (0.3, 0.3)] {
            let a = CircleAnalysis::new(s, w, None).unwrap();
            let (u, v) = a.equilibrium();
            let (du, dv) = a.field(u, v);
            assert!(
                du.abs() < 1e-12 && dv.abs() < 1e-12,
                "σ={s} ϖ={w}: field {du} {dv}"
            );
        }
    }

    #[test]
    fn corrected_j11_matches_the_finite_difference_jacobian_and_the_misprint_does_not() {
        for &(s, w) in &[(0.6, 0.07), (0.2, 0.01), (0.8, 0.5)] {
            let a = CircleAnalysis::new(s, w, None).unwrap();
            let eq = a.equilibrium();
            let (closed, fd, eq9) = (
                a.jacobian_at_equilibrium(),
                finite_difference_jacobian(&a, eq),
                a.jacobian_at(eq.0, eq.1),
            );
            for r in 0..2 {
                for c in 0..2 {
                    assert!(
                        (closed[r][c] - fd[r][c]).abs() < 1e-6,
                        "σ={s} ϖ={w} J{}{}: {} vs {}",
                        r + 1,
                        c + 1,
                        closed[r][c],
                        fd[r][c]
                    );
                    assert!((eq9[r][c] - fd[r][c]).abs() < 1e-6);
                }
            }
            let misprint = -0.5 * (s + (1.0 + 4.0 * w / (1.0 - s * s)).sqrt());
            assert!(
                (misprint - fd[0][0]).abs() > 1e-2,
                "misprint {misprint} agrees with {}",
                fd[0][0]
            );
        }
    }

    #[test]
    fn fig4_parameters_give_the_equilibrium_0_60_0_88() {
        let (u, v) = fig4().equilibrium();
        assert_eq!(format!("{u:.2} {v:.2}"), "0.60 0.88");
    }

    #[test]
    fn trace_is_negative_and_determinant_positive_over_a_parameter_grid() {
        for i in 1..20 {
            for &w in &[1e-4, 0.01, 0.07, 0.3, 1.0, 10.0] {
                let a = CircleAnalysis::new(i as f64 / 20.0, w, None).unwrap();
                assert!(
                    a.trace() < 0.0 && a.determinant() > 0.0 && a.is_stable(),
                    "σ={} ϖ={w}",
                    a.sigma
                );
                assert!(a.eigenvalues().iter().all(|e| e.re < 0.0));
            }
        }
    }

    #[test]
    fn eigenvalues_multiply_to_the_determinant_and_sum_to_the_trace() {
        for &(s, w) in &[(0.6, 0.07), (0.6, 0.5)] {
            let a = CircleAnalysis::new(s, w, None).unwrap();
            let [l1, l2] = a.eigenvalues();
            assert!((l1.re + l2.re - a.trace()).abs() < 1e-12 && (l1.im + l2.im).abs() < 1e-12);
            let prod = (l1.re * l2.re - l1.im * l2.im, l1.re * l2.im + l1.im * l2.re);
            assert!((prod.0 - a.determinant()).abs() < 1e-12 && prod.1.abs() < 1e-12);
        }
        assert!(
            CircleAnalysis::new(0.6, 0.5, None).unwrap().eigenvalues()[0].im > 0.0,
            "expected a complex pair"
        );
    }

    #[test]
    fn section6_varpi_puts_p_on_the_line() {
        for i in 1..10 {
            let s = i as f64 / 10.0;
            let a = CircleAnalysis::new(s, section6_varpi(s), None).unwrap();
            assert!((a.equilibrium().1 - 1.0).abs() < 1e-12);
            assert!(a.steady_lateral_error(0.8).abs() < 1e-12);
        }
    }

    #[test]
    fn on_the_eq12_family_with_the_paper_camera_k_is_4_v0_over_h_squared() {
        let cam = CameraModel::default();
        let h = cam
            .scanline(cam.height as f64 / 2.0, f64::INFINITY)
            .unwrap()
            .x;
        for &(r, v0) in &[(0.5, 0.1), (1.0, 0.3), (3.0, 1.2)] {
            let sigma = h / r;
            let p = Physical::from_dimensionless(sigma, sigma * sigma / 4.0, r, v0);
            assert!(
                (p.k - 4.0 * v0 / (h * h)).abs() < 1e-9 * p.k,
                "R={r}: k={}",
                p.k
            );
            assert!(
                (p.sigma() - sigma).abs() < 1e-12
                    && (p.varpi() - sigma * sigma / 4.0).abs() < 1e-12
            );
        }
    }

    #[test]
    fn physical_parameters_map_to_sigma_varpi_and_the_camera_z_max() {
        let p = Physical::new(1.0, 0.312, 0.2, 5.0).unwrap();
        let a = CircleAnalysis::from_physical(&p, None).unwrap();
        assert!((a.sigma - 0.312).abs() < 1e-12 && (a.varpi - 0.04).abs() < 1e-12);
        assert!(
            (a.z_max.unwrap() - 0.139).abs() < 5e-4,
            "z_max {:?}",
            a.z_max
        );
        let scaled =
            CircleAnalysis::from_physical(&Physical::new(2.0, 0.312, 0.2, 5.0).unwrap(), None)
                .unwrap();
        assert!((scaled.z_max.unwrap() - a.z_max.unwrap() / 2.0).abs() < 1e-12);
    }

    #[test]
    fn margin_is_the_scaled_distance_to_the_vision_boundary() {
        let a = CircleAnalysis::new(0.6, 0.07, Some(0.26)).unwrap();
        let (m, (u, v)) = (a.margin().unwrap(), a.equilibrium());
        assert!(m > 0.0);
        // Step m·σ from the equilibrium away from the boundary circle's centre (0, z_max).
        let (du, dv) = (u, v - 0.26);
        let n = du.hypot(dv);
        let (bu, bv) = (u + du / n * m * a.sigma, v + dv / n * m * a.sigma);
        assert!((z_of(bu, bv) - 0.26).abs() < 1e-12);
        assert!(fig4().margin().is_none());
    }

    #[test]
    fn jump_map_sends_the_equilibrium_to_u_minus_sigma_and_flips_z() {
        let a = fig4();
        let eq = a.equilibrium();
        let (u, v) = inflection_jump(eq);
        assert_eq!(u, -a.sigma);
        assert!((z_of(u, v) + z_of(eq.0, eq.1)).abs() < 1e-12);
        assert!(matches!(
            a.integrate((u, v), Constraint::Geometry, |_| {}),
            Outcome::Arrived(_)
        ));
    }

    #[test]
    fn inflection_transition_at_sigma_0_7_on_eq12_takes_about_89_degrees() {
        let a = CircleAnalysis::new(0.7, 0.49 / 4.0, None).unwrap();
        let Outcome::Arrived(tau) = a.integrate(
            inflection_jump(a.equilibrium()),
            Constraint::Geometry,
            |_| {},
        ) else {
            panic!("the transition does not converge")
        };
        let degrees = a.angle_of(tau).to_degrees();
        assert!((87.0..92.0).contains(&degrees), "{degrees}°");
    }

    #[test]
    fn domain_of_attraction_holds_the_equilibrium_and_a_neighbourhood_and_nothing_beyond_u_1() {
        let a = CircleAnalysis::new(0.6, 0.07, Some(0.26)).unwrap();
        let grid = PhaseGrid {
            nu: 20,
            nv: 20,
            v_max: 2.0,
        };
        let d = a.domain_of_attraction(grid, Constraint::Geometry).unwrap();
        let (u, v) = a.equilibrium();
        for (du, dv) in [(0.0, 0.0), (0.1, 0.0), (-0.1, 0.0), (0.0, 0.1), (0.0, -0.1)] {
            assert!(d.contains(u + du, v + dv), "({}, {})", u + du, v + dv);
        }
        assert!(!d.contains(1.02, v) && !d.contains(-1.02, v) && !d.contains(u, -0.05));
        let f = d.area_fraction();
        assert!(f > 0.05 && f < 1.0, "area fraction {f}");
        let vision = a
            .domain_of_attraction(grid, Constraint::GeometryAndVision)
            .unwrap();
        assert!(vision.area_fraction() < f);
        for j in 0..grid.nv {
            for i in 0..grid.nu {
                let (cu, cv) = grid.cell_centre(i, j);
                assert!(
                    !vision.contains(cu, cv) || (d.contains(cu, cv) && z_of(cu, cv).abs() <= 0.26)
                );
            }
        }
    }

    #[test]
    fn range_errors_name_the_field_and_the_interval() {
        let e = CircleAnalysis::new(1.2, 0.07, None).unwrap_err();
        assert_eq!(
            e.to_string(),
            "invalid `sigma`: 1.2 is outside the allowed range (0, 1)"
        );
        assert_eq!(
            CircleAnalysis::new(0.5, 0.0, None).unwrap_err().field,
            "varpi"
        );
        assert_eq!(
            CircleAnalysis::new(0.5, 0.1, Some(-1.0)).unwrap_err().field,
            "z_max"
        );
        assert_eq!(Physical::new(1.0, 0.3, 0.2, -1.0).unwrap_err().field, "k");
        let far = Physical::new(0.2, 0.3, 0.2, 1.0).unwrap();
        assert_eq!(
            CircleAnalysis::from_physical(&far, None).unwrap_err().field,
            "horizon_m"
        );
        let no_vision = CircleAnalysis::new(0.5, 0.1, None).unwrap();
        assert_eq!(
            no_vision
                .domain_of_attraction(
                    PhaseGrid {
                        nu: 2,
                        nv: 2,
                        v_max: 2.0
                    },
                    Constraint::GeometryAndVision
                )
                .unwrap_err()
                .field,
            "z_max"
        );
    }
}
