//! The line-following simulator: kinematics, tracks, the camera renderer and the batched environment.

pub mod analysis;
pub mod cli;
pub mod plot;
pub mod track;
