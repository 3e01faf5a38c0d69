//! The paper's full experimental system (issue 10): camera pan, speed modulation, adaptive
//! horizon and width check, on the rendered 320×240 image in clean conditions.

use controllers::{Observation, PaperLaw, PaperParams, Perception, Policy};
use controllers::perception::Horizon;
use protocol::config::LineStyle;
use protocol::{CameraModel, EnvConfig};
use sim_server::kinematics::Pose;
use sim_server::render::{RenderScratch, Renderer};
use sim_server::track::{Track, Vec2};
use std::path::Path;

#[test]
fn points_measured_through_a_panned_camera_lie_on_the_line_in_the_robot_frame() {
    let cam = CameraModel::default();
    let track = Track::from_spec(&"circle:radius=0.2".parse().unwrap(), Path::new(".")).unwrap();
    let renderer = Renderer::new(&cam, &LineStyle::default());
    let mut frame = vec![0u8; renderer.frame_len()];
    let (s0, heading, _) = track.pose_at(0.0);
    let pose = Pose { x: s0.x, y: s0.y, theta: heading };
    let params = PaperParams::new(&cam, 0.2, Horizon::Metres(0.25), 135, 0.02).unwrap();
    for pan in [0.6f64, 0.9, 1.2] {
        renderer.render_panned(&track, &pose, pan, &mut frame, &mut RenderScratch::default());
        let mut law = PaperLaw::new(params.clone(), &cam, Perception::Image);
        law.act(&Observation { frame: &frame, exact: None, pan });
        let points = law.seen_points();
        assert!(points.len() >= 5, "pan {pan}: {} points", points.len());
        let (s, c) = pose.theta.sin_cos();
        for &(x, y) in &points {
            let world = Vec2::new(pose.x + c * x - s * y, pose.y + s * x + c * y);
            let off = track.project(world).signed_distance;
            eprintln!("pan {pan}: ({x:.3}, {y:.3}) off the line by {:.2} mm", off * 1e3);
            assert!(off.abs() < 3e-3, "pan {pan}: point ({x:.3}, {y:.3}) is {off} m off the line");
        }
    }
}
