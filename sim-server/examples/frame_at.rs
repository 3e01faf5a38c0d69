//! Renders one frame of a built-in track at an arc length, for looking at: `cargo run --example frame_at -- paper 1.2 out.png`.
use protocol::EnvConfig;
use sim_server::kinematics::Pose;
use sim_server::render::{RenderScratch, Renderer};
use sim_server::track::Track;
use std::path::Path;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let track_spec = args.get(1).map_or("paper", |s| s.as_str());
    let s: f64 = args.get(2).map_or(Ok(1.2), |s| s.parse())?;
    let out = args.get(3).map_or("frame.png", |s| s.as_str());
    let cfg = EnvConfig {
        track: track_spec.parse()?,
        ..Default::default()
    };
    let track = Track::from_spec(cfg.track.first(), Path::new("."))?;
    let renderer = Renderer::new(&cfg.camera, &cfg.line);
    let (p, heading, _) = track.pose_at(s);
    let mut frame = vec![0; renderer.frame_len()];
    renderer.render(
        &track,
        &Pose {
            x: p.x,
            y: p.y,
            theta: heading,
        },
        &mut frame,
        &mut RenderScratch::default(),
    );
    image::GrayImage::from_raw(cfg.camera.width, cfg.camera.height, frame)
        .ok_or("size")?
        .save(out)?;
    Ok(())
}
