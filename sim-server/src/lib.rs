//! The line-following simulator: kinematics, tracks, the camera renderer and the batched environment.

pub mod cli;
pub mod env;
pub mod kinematics;
pub mod render;
pub mod track;
pub mod service;
