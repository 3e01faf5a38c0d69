//! The episode picture: what `render()` returns and `sim-server run --video` writes. A top view
//! of the ground around the robot (the track at its true width, the episode's marks, the robot,
//! its trail, the camera's footprint, the horizon line, image Z and exact Z), the camera frame
//! scaled up beside it with the horizon row marked, and a caption. Drawn anti-aliased with
//! tiny-skia, only when asked: stepping never touches this module but for the trail's push.
//!
//! `layout.rs` sizes the panels, `top.rs` draws the top view, `inset.rs` the camera frame,
//! `caption.rs` the text, `trail.rs` keeps the short ring of past positions per env.

mod caption;
mod inset;
pub mod layout;
mod top;
pub mod trail;
pub mod video;

use crate::kinematics::Pose;
use crate::track::Track;
use crate::world::marks::Marks;
use controllers::perception::{Horizon, HorizonRow};
use protocol::{EnvConfig, EnvRecord};
use tiny_skia::Pixmap;

pub use layout::{check_width, Layout, RENDER_WIDTH_MAX, RENDER_WIDTH_MIN};
pub use trail::Trail;

/// What one environment shows now: its episode's geometry and state (from `BatchEnv::watch`).
#[derive(Clone, Copy)]
pub struct Watched<'a> {
    pub track: &'a Track,
    /// The randomized world's marks of this episode (None: a clean world, the track alone).
    pub marks: Option<&'a Marks>,
    pub pose: Pose,
    pub pan: f64,
    pub trail: &'a Trail,
}

/// How to frame the top view.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Framing {
    /// Centred ahead of the robot, about two camera reaches across (the default).
    #[default]
    Follow,
    /// The whole track, fixed.
    WholeTrack,
}

/// Everything the picture shows besides the env's own state: the frame and record the client
/// saw (the server does not keep them past the reply) and the episode's seed, which only the
/// caller knows.
pub struct Shown<'a> {
    pub frame: &'a [u8],
    pub record: &'a EnvRecord,
    /// The seed of the episode's reset, when one was given.
    pub seed: Option<u64>,
    /// The track's name for the caption (`paper`, `circle:radius=0.8`, ...).
    pub track_name: &'a str,
}

/// A drawn picture: `height` rows of `width` RGB pixels.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Picture {
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<u8>,
}

/// The picture of `watched` at `width` px. `width` must pass [`check_width`].
pub fn draw(
    config: &EnvConfig,
    watched: &Watched<'_>,
    shown: &Shown<'_>,
    width: u32,
    framing: Framing,
) -> Result<Picture, protocol::ConfigError> {
    let cam = &config.camera;
    let layout = Layout::new(width, cam.width, cam.height)?;
    let expected = cam.width as usize * cam.height as usize;
    if shown.frame.len() != expected {
        return Err(protocol::ConfigError::new(
            "frame",
            format!(
                "has {} bytes, a {}×{} frame has {expected}",
                shown.frame.len(),
                cam.width,
                cam.height
            ),
        ));
    }
    let mut pixmap = Pixmap::new(layout.width, layout.height).expect("a checked, non-zero size");
    // The row the reference law measures on (the same resolution as the law's).
    let row = HorizonRow::resolve(cam, Horizon::Metres(config.reference_horizon_m)).ok();
    let z_image = row.and_then(|r| {
        r.measure(
            shown.frame,
            cam.width as usize,
            config.line.midpoint_threshold(),
        )
        .map(|z| (r.scanline.x, z))
    });
    top::draw(
        &mut pixmap,
        &layout,
        config,
        watched,
        shown.record,
        row.map(|r| r.scanline.x),
        z_image,
        framing,
    );
    inset::draw(&mut pixmap, &layout, cam, shown.frame, row, z_image);
    caption::draw(&mut pixmap, &layout, shown, z_image.map(|(_, z)| z));
    Ok(Picture {
        width: layout.width,
        height: layout.height,
        rgb: to_rgb(&pixmap),
    })
}

/// The track's name for the caption: its spec, a random track by its seed, cut to fit.
pub fn track_name(config: &EnvConfig, index: usize, seed: Option<u64>) -> String {
    let spec = &config.track.specs()[index % config.track.specs().len()];
    let name = match (spec, seed) {
        (protocol::TrackSpec::Random { .. }, Some(seed)) => format!("random (seed {seed})"),
        _ => spec.to_string(),
    };
    const MAX_CHARS: usize = 34;
    if name.chars().count() > MAX_CHARS {
        name.chars().take(MAX_CHARS - 1).chain(['…']).collect()
    } else {
        name
    }
}

/// The opaque pixmap's RGB bytes (every pixel is opaque: premultiplied equals straight).
fn to_rgb(pixmap: &Pixmap) -> Vec<u8> {
    let mut out = Vec::with_capacity(pixmap.width() as usize * pixmap.height() as usize * 3);
    for px in pixmap.data().chunks_exact(4) {
        out.extend_from_slice(&px[..3]);
    }
    out
}
