//! Fuzzing (proptest) of what users type: the `EnvConfig` loader (JSON and TOML), track names and
//! the track-file parser, fed arbitrary bytes and structured mutations of valid documents. None
//! may panic; each returns a track/config or a `ConfigError`.
//!
//! `cargo test` runs a short form (2,000 cases per property, seconds). The long form is the same
//! tests with more cases: `FUZZ_CASES=1000000 cargo test --release -p sim-server --test fuzz_inputs`
//! (last run: 1,000,000 cases of each property, 353 s, all passed).

use proptest::prelude::*;
use proptest::test_runner::Config;
use serde_json::{json, Value};
use sim_server::cli::parse_config;
use sim_server::track::{file, Track};
use std::path::Path;

fn config() -> Config {
    let cases = std::env::var("FUZZ_CASES")
        .ok()
        .and_then(|c| c.parse().ok())
        .unwrap_or(2000);
    // Failures become named regression tests below, not files in the tree.
    Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    }
}

/// Numbers users and random bytes produce: ordinary, extreme, negative zero, huge integers.
fn number() -> impl Strategy<Value = Value> {
    prop_oneof![
        8 => (-10.0f64..10.0).prop_map(|x| json!(x)),
        2 => (0u32..400).prop_map(|x| json!(x)),
        1 => any::<f64>().prop_filter("JSON has no NaN/inf", |x| x.is_finite()).prop_map(|x| json!(x)),
        1 => any::<i64>().prop_map(|x| json!(x)),
        1 => any::<u64>().prop_map(|x| json!(x)),
        1 => Just(json!(0)),
        1 => Just(json!(-0.0)),
        1 => Just(json!(1e308)),
        1 => Just(json!(5e-324)),
    ]
}

/// Any JSON value, numbers weighted up.
fn value() -> impl Strategy<Value = Value> {
    let leaf = prop_oneof![4 => number(), 1 => any::<bool>().prop_map(Value::from), 1 => ".{0,12}".prop_map(Value::from), 1 => Just(Value::Null)];
    leaf.prop_recursive(2, 8, 3, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..3).prop_map(Value::from),
            prop::collection::btree_map("[a-z_]{1,8}", inner, 0..3).prop_map(|m| json!(m))
        ]
    })
}

/// A track name: a known kind with random parameters, or noise.
fn track_name() -> impl Strategy<Value = String> {
    let kind = prop::sample::select(vec![
        "straight", "circle", "s-curve", "paper", "random", "file", "spiral", "",
    ]);
    let key = prop::sample::select(vec![
        "length",
        "radius",
        "clockwise",
        "arc_deg",
        "lead",
        "seed",
        "min_radius",
        "min_inflection_gap",
        "bogus",
    ]);
    let param = (
        key,
        prop_oneof![number().prop_map(|n| n.to_string()), ".{0,6}"],
    )
        .prop_map(|(k, v)| format!("{k}={v}"));
    prop_oneof![
        (kind, prop::collection::vec(param, 0..3)).prop_map(|(k, p)| if p.is_empty() {
            k.to_string()
        } else {
            format!("{k}:{}", p.join(","))
        }),
        ".{0,24}",
    ]
}

/// The default configuration with a few of its keys (at any depth) replaced or added.
fn mutated_config() -> impl Strategy<Value = Value> {
    let defaults = serde_json::to_value(protocol::EnvConfig::default()).unwrap();
    let mut paths: Vec<Vec<String>> = vec![];
    for (k, v) in defaults.as_object().unwrap() {
        paths.push(vec![k.clone()]);
        if let Some(inner) = v.as_object() {
            paths.extend(inner.keys().map(|i| vec![k.clone(), i.clone()]));
        }
    }
    paths.push(vec!["wheel_limits".into(), "max_wheel_speed".into()]);
    paths.push(vec!["unknown_key".into()]);
    let edit = (
        prop::sample::select(paths),
        prop_oneof![3 => value(), 1 => track_name().prop_map(Value::from)],
    );
    prop::collection::vec(edit, 1..4).prop_map(move |edits| {
        let mut doc = defaults.clone();
        for (path, v) in edits {
            let mut node = &mut doc;
            for part in &path[..path.len() - 1] {
                if !node[part.as_str()].is_object() {
                    node[part.as_str()] = json!({});
                }
                node = &mut node[part.as_str()];
            }
            node[path.last().unwrap().as_str()] = v;
        }
        doc
    })
}

/// A track file: segments or a polyline (or both, or neither) with random numbers and keys.
fn track_file() -> impl Strategy<Value = Value> {
    let segment = prop_oneof![
        number().prop_map(|l| json!({"straight": l})),
        (number(), number()).prop_map(|(r, a)| json!({"arc": {"radius": r, "angle_deg": a}})),
        value(),
    ];
    let vertex = prop_oneof![
        (-20.0f64..20.0, -20.0f64..20.0).prop_map(|(x, y)| json!([x, y])),
        (number(), number()).prop_map(|(x, y)| json!([x, y])),
        value()
    ];
    (
        any::<bool>(),
        prop::option::of(prop::collection::vec(segment, 0..12)),
        prop::option::of(prop::collection::vec(vertex, 0..12)),
        prop::option::of(number()),
        prop::option::of(number()),
        prop::option::of(number()),
        prop::option::of((number(), number(), number())),
    )
        .prop_map(
            |(closed, segments, polyline, fillet, min_radius, clearance, start)| {
                let mut doc = json!({"closed": closed});
                let mut put = |k: &str, v: Option<Value>| {
                    if let Some(v) = v {
                        doc[k] = v;
                    }
                };
                put("segments", segments.map(Value::from));
                put("polyline", polyline.map(Value::from));
                put("fillet_radius", fillet);
                put("min_radius", min_radius);
                put("clearance", clearance);
                put(
                    "start",
                    start.map(|(x, y, h)| json!({"x": x, "y": y, "heading_deg": h})),
                );
                doc
            },
        )
}

/// Builds the track a valid configuration names, as the server would (files resolve nowhere).
fn build_named_track(cfg: &protocol::EnvConfig) {
    let _ = Track::from_spec(cfg.track.first(), Path::new("/nonexistent"));
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn config_loader_never_panics_on_arbitrary_bytes(bytes in prop::collection::vec(any::<u8>(), 0..256), toml in any::<bool>()) {
        let text = String::from_utf8_lossy(&bytes);
        let _ = parse_config(&text, toml);
    }

    #[test]
    fn config_loader_never_panics_on_mutated_documents(doc in mutated_config(), toml in any::<bool>()) {
        let text = if toml { toml::to_string(&doc).unwrap_or_default() } else { doc.to_string() };
        if let Ok(cfg) = parse_config(&text, toml) {
            prop_assert!(cfg.validate().is_ok());
            eprintln!("CFGOK");
            build_named_track(&cfg);
        }
    }

    #[test]
    fn track_names_never_panic(name in track_name()) {
        if let Ok(spec) = name.parse::<protocol::TrackSpec>() {
            let _ = Track::from_spec(&spec, Path::new("/nonexistent"));
        }
    }

    #[test]
    fn track_file_parser_never_panics_on_arbitrary_bytes(bytes in prop::collection::vec(any::<u8>(), 0..256), toml in any::<bool>()) {
        let text = String::from_utf8_lossy(&bytes);
        let _ = file::from_text(&text, Path::new(if toml { "fuzz.toml" } else { "fuzz.json" }));
    }

    #[test]
    fn track_file_parser_never_panics_on_structured_files(doc in track_file(), toml in any::<bool>()) {
        let text = if toml { toml::to_string(&doc).unwrap_or_default() } else { doc.to_string() };
        let built = file::from_text(&text, Path::new(if toml { "fuzz.toml" } else { "fuzz.json" }));
        if built.is_ok() { eprintln!("BUILT"); } else if std::env::var("SHOWERR").is_ok() { eprintln!("ERR {}", built.as_ref().err().unwrap()); }
        if let Ok(track) = built {
            prop_assert!(track.length().is_finite() && track.length() > 0.0, "a built track of length {}", track.length());
        }
    }
}

// Found by the fuzzing above: the clearance check sampled these for ever (the test hung).

#[test]
fn an_astronomically_long_track_file_is_refused_naming_the_limit() {
    let e = file::from_text(
        r#"{"segments": [{"straight": 1e300}, {"arc": {"radius": 1, "angle_deg": 90}}]}"#,
        Path::new("long.json"),
    )
    .unwrap_err();
    assert_eq!(e.field, "track");
    assert!(e.message.contains("1e5 m"), "{e}");
}

#[test]
fn a_clearance_too_fine_for_the_track_is_refused_naming_clearance() {
    let e = file::from_text(r#"{"clearance": 1e-300, "segments": [{"straight": 2}, {"arc": {"radius": 1, "angle_deg": 90}}]}"#, Path::new("fine.json")).unwrap_err();
    assert_eq!(e.field, "track.clearance");
    assert!(e.message.contains("give 0 (no check) or at least"), "{e}");
    // 0 still turns the check off.
    assert!(file::from_text(
        r#"{"clearance": 0, "segments": [{"straight": 2}]}"#,
        Path::new("off.json")
    )
    .is_ok());
}
