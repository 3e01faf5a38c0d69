//! Built-in tracks. (Initial version: straight and circle; the rest lands with the track work.)

use super::{Primitive, Track, Vec2};
use protocol::{ConfigError, TrackSpec};
use std::f64::consts::{FRAC_PI_2, TAU};
use std::path::Path;

pub fn build(spec: &TrackSpec, _base_dir: &Path) -> Result<Track, ConfigError> {
    match *spec {
        TrackSpec::Straight { length } => straight(length),
        TrackSpec::Circle { radius, clockwise } => circle(radius, clockwise),
        _ => Err(ConfigError::new("track", format!("`{spec}` is not built yet"))),
    }
}

/// From the origin along +x.
pub fn straight(length: f64) -> Result<Track, ConfigError> {
    Track::new(vec![Primitive::Line { start: Vec2::zeros(), dir: Vec2::x(), length }], false)
}

/// Centred on the origin, starting at (R, 0) heading +y (anticlockwise) or −y (clockwise).
pub fn circle(radius: f64, clockwise: bool) -> Result<Track, ConfigError> {
    let sweep = if clockwise { -TAU } else { TAU };
    let _ = FRAC_PI_2;
    Track::new(vec![Primitive::Arc { centre: Vec2::zeros(), radius, start_angle: 0.0, sweep }], true)
}
