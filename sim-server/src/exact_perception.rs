//! Exact perception: where the true centre line crosses the ground line a horizon ahead of P,
//! within the camera's view. Every record carries it (`z_exact`), and a law with exact
//! perception reads it in place of the frame.

use crate::kinematics::Pose;
use crate::track::{Track, Vec2};
use controllers::ExactView;
use protocol::{CameraModel, EnvConfig};

/// The camera and line geometry exact perception needs, taken once from the configuration.
#[derive(Debug)]
pub struct ExactPerception {
    camera: CameraModel,
    line_half_width_m: f64,
    reference_horizon_m: f64,
    /// The camera's lateral reach at the reference horizon (computed once: it is asked every step).
    reference_reach: f64,
}

impl ExactPerception {
    pub fn new(config: &EnvConfig) -> ExactPerception {
        ExactPerception {
            camera: config.camera.clone(),
            line_half_width_m: config.line.width_m / 2.0,
            reference_horizon_m: config.reference_horizon_m,
            reference_reach: config
                .camera
                .half_width_at(config.reference_horizon_m)
                .unwrap_or(0.0),
        }
    }

    /// The exact Z at `horizon_m` ahead of P on `track` (the crossing of that ground line with the
    /// centre line nearest the robot's axis, within the camera's view; where the centre is beyond
    /// the view's edge but the line is partly in view, the middle of that part) and the curvature
    /// there.
    pub fn view(
        &self,
        track: &Track,
        pose: &Pose,
        horizon_m: f64,
        crossings: &mut Vec<f64>,
    ) -> ExactView {
        let (z, origin, left) = self.crossing(track, pose, horizon_m, crossings);
        let curvature = z.map_or(0.0, |t| track.project(origin + left * t).curvature);
        ExactView { z, curvature }
    }

    /// The exact Z alone (what every record carries): [`Self::view`] without the curvature,
    /// whose projection costs more than the crossing itself.
    pub fn z(
        &self,
        track: &Track,
        pose: &Pose,
        horizon_m: f64,
        crossings: &mut Vec<f64>,
    ) -> Option<f64> {
        self.crossing(track, pose, horizon_m, crossings).0
    }

    /// Z, with the ground line it was measured on (origin and unit direction).
    fn crossing(
        &self,
        track: &Track,
        pose: &Pose,
        horizon_m: f64,
        crossings: &mut Vec<f64>,
    ) -> (Option<f64>, Vec2, Vec2) {
        let (s, c) = pose.theta.sin_cos();
        let (forward, left) = (Vec2::new(c, s), Vec2::new(-s, c));
        let origin = Vec2::new(pose.x, pose.y) + forward * horizon_m;
        let reach = if horizon_m == self.reference_horizon_m {
            self.reference_reach
        } else {
            self.camera.half_width_at(horizon_m).unwrap_or(0.0)
        };
        track.centre_crossings_within(origin, left, reach, crossings);
        let centre = crossings
            .iter()
            .copied()
            .min_by(|a, b| a.abs().total_cmp(&b.abs()));
        // The centre beyond the view's edge with the line still half in view: a detector on the
        // frame sees the line there, so Z is the middle of its part within the view.
        let z = centre.or_else(|| {
            track.covered_middle_within(
                origin,
                left,
                reach,
                self.line_half_width_m,
                &mut Vec::new(), // rare: no scratch kept for it
            )
        });
        (z, origin, left)
    }
}
