//! The line-following simulator: kinematics, tracks, the camera renderer, the batched
//! environment, the paper's analysis, plots and the command line.

pub mod analysis;
pub mod cli;
pub mod env;
pub mod exact_perception;
pub mod kinematics;
pub mod metrics;
pub mod plot;
pub mod render;
pub mod robot;
pub mod runner;
pub mod sensor;
pub mod service;
pub mod snapshot;
pub mod track;
pub mod view;
pub mod world;
