//! Policies that act on camera images, through the camera model of `protocol` (the one place
//! that maps pixels to the ground).
//!
//! - [`kz::KzLaw`]: the paper's law ω = k·Z at constant speed V0 (section 4);
//! - [`section6::Section6Law`]: the improvement of section 6, which estimates the curvature of
//!   the line and adapts ϖ (hence k) so that P settles on the line;
//! - [`paper::PaperLaw`]: the paper's full experimental system (camera pan, speed modulation,
//!   adaptive horizon, width check) around the section-6 gain;
//! - [`perception`]: the image processing of section 7 (threshold one row, middle of the first
//!   and last bright pixel) and the ground geometry behind it;
//! - [`spec::ControllerSpec`]: a law as configured, built for `sim-server run` and for the
//!   server's per-frame reference alike.

pub mod kz;
mod memory;
pub mod paper;
pub mod perception;
pub mod section6;
pub mod spec;

pub use kz::{KzLaw, KzParams};
pub use paper::{FocusRule, PaperLaw, PaperOptions, PaperParams, PaperTuning, Recentre};
pub use perception::{Horizon, Perception};
pub use section6::{Section6Law, Section6Params};
pub use spec::ControllerSpec;

/// What a policy sees at each step.
#[derive(Clone, Copy, Debug)]
pub struct Observation<'a> {
    /// The camera frame, row-major 8-bit grey, `camera.width × camera.height`.
    pub frame: &'a [u8],
    /// The true geometry at the policy's horizon, for `Perception::Exact` (None otherwise).
    pub exact: Option<ExactView>,
    /// The camera's pan angle for this frame (rad, left positive; the joint's encoder).
    pub pan: f64,
}

/// Ground truth the simulator can give a policy in place of image processing.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ExactView {
    /// Z at the policy's horizon (m, left positive); None when the horizon misses the line in view.
    pub z: Option<f64>,
    /// Curvature of the line where the horizon meets it (1/m).
    pub curvature: f64,
}

/// Forward speed, angular velocity and, for laws that turn the camera, the pan angle to move to.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Action {
    pub v: f64,
    pub omega: f64,
    /// Target pan angle (rad, left positive); None leaves the camera where it is.
    pub pan: Option<f64>,
}

/// A controller acting on observations.
pub trait Policy: Send {
    /// The command for this frame.
    fn act(&mut self, obs: &Observation) -> Action;
    /// Forget everything remembered from the previous episode.
    fn reset(&mut self);
    /// The Z measured on the last frame (None when the line was lost).
    fn last_measurement(&self) -> Option<f64>;
    /// Ground distance ahead of P of the row the policy looks at (m).
    fn horizon_m(&self) -> f64;
    /// Every parameter actually used, for metrics files.
    fn describe(&self) -> serde_json::Value;
    /// What the law remembers of the episode (held Z, filters...), as bytes for a state snapshot.
    fn memory(&self) -> Vec<u8>;
    /// Takes back a memory from [`Policy::memory`] of the same law; a bad one changes nothing.
    fn set_memory(&mut self, memory: &[u8]) -> Result<(), String>;
}
