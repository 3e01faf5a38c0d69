//! The shared vocabulary of the line-following simulator.
//!
//! Everything that both the simulation and its users must agree on lives here, once:
//! - [`camera`]: the pinhole camera model, the single source of the pixel↔ground mapping;
//! - [`config`]: the environment configuration (serde), with validation that names the field;
//! - [`track_spec`]: how a track is named (`circle:radius=0.8`, a file, ...);
//! - [`record`]: the fixed `#[repr(C)]` per-environment record written every step.

pub mod bounds;
pub mod camera;
pub mod config;
pub mod error;
#[cfg(feature = "ipc")]
pub mod messages;
pub mod randomization;
pub mod randomization_robot;
pub mod record;
pub mod track_spec;

pub use camera::{CameraModel, PanJoint, Scanline};
pub use config::{EnvConfig, Perception, ReferenceLaw};
pub use error::ConfigError;
pub use randomization::{RandomizationConfig, RandomizationPreset, ResolvedWorld};
pub use record::EnvRecord;
pub use track_spec::{TrackSpec, Tracks, MAX_TRACK_SEED};

/// Version of everything that crosses a process boundary (layouts, command codes, config schema).
/// Bump it on any change: a client and a server of different versions refuse each other.
pub const PROTOCOL_VERSION: u32 = 7;
