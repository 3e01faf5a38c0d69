//! Exact perception reads the true line at the horizon as a perfect detector on the frame would:
//! the centre line's crossing where it is in view, and the middle of the line's part within the
//! view where the line is only half in view at the frame's edge (before, "no line" there: a
//! teacher blind exactly where the frame-reading law still turns).

use controllers::ControllerSpec;
use protocol::{EnvConfig, Perception, ReferenceLaw};
use sim_server::env::{BatchEnv, EnvCommand, OwnedBatch};
use std::path::Path;

/// Env 0 on a straight line, P `offset` m left of it, heading along it, serving `law` with
/// `perception`: its first record and frame.
fn first_record(
    offset: f64,
    law: ReferenceLaw,
    perception: Perception,
) -> (protocol::EnvRecord, Vec<u8>, EnvConfig) {
    let mut cfg = EnvConfig {
        track: "straight".parse().unwrap(),
        reference_law: law,
        reference_perception: perception,
        ..Default::default()
    };
    cfg.start.lateral_offset_m = offset;
    let mut env = BatchEnv::new(cfg.clone(), 1, 1, Path::new(".")).unwrap();
    env.set_reference(Some(&ControllerSpec::reference(&cfg, None)))
        .unwrap();
    let mut b = OwnedBatch::new(env);
    b.apply(&[EnvCommand::Reset { seed: Some(1) }]).unwrap();
    (b.records[0], b.frames.clone(), cfg)
}

fn reach(cfg: &EnvConfig) -> f64 {
    cfg.camera.half_width_at(cfg.reference_horizon_m).unwrap()
}

#[test]
fn exact_z_is_the_centre_crossing_where_the_centre_is_in_view() {
    let (r, _, _) = first_record(0.05, ReferenceLaw::Section6, Perception::Exact);
    assert!((r.z_exact + 0.05).abs() < 1e-12, "z_exact {}", r.z_exact);
}

#[test]
fn exact_z_is_the_middle_of_the_lines_part_in_view_where_its_centre_is_beyond_the_edge() {
    let cfg = EnvConfig::default();
    let (reach, w) = (reach(&cfg), cfg.line.width_m);
    // The centre a quarter width beyond the right edge: the line's inner quarter is in view.
    let (r, frame, cfg) = first_record(reach + w / 4.0, ReferenceLaw::Section6, Perception::Exact);
    let expected = -reach + w / 8.0;
    assert!(
        (r.z_exact - expected).abs() < 1e-9,
        "z_exact {} against {expected}",
        r.z_exact
    );
    // The control: the frame shows the line at its right edge on the horizon row.
    let row = cfg.camera.horizon_row(cfg.reference_horizon_m).unwrap() as usize;
    let width = cfg.camera.width as usize;
    let line = &frame[row * width..(row + 1) * width];
    assert!(
        line[width - 1] > 128 && line[0] < 128,
        "the horizon row does not show the line at its right edge"
    );
    // The law with exact perception turns toward it (right), as the frame-reading law does.
    let (image, _, _) = first_record(reach + w / 4.0, ReferenceLaw::Section6, Perception::Image);
    assert!(r.reference_omega < 0.0 && image.reference_omega < 0.0);
}

#[test]
fn exact_z_reads_no_line_where_none_of_it_is_in_view() {
    let cfg = EnvConfig::default();
    let offset = reach(&cfg) + cfg.line.width_m / 2.0 + 0.002;
    let (r, _, _) = first_record(offset, ReferenceLaw::Section6, Perception::Exact);
    assert!(r.z_exact.is_nan(), "z_exact {}", r.z_exact);
}
