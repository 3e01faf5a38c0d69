//! The configuration schema shipped in the Python package is the one the server prints.

use std::path::Path;
use std::process::Command;

const SHIPPED: &str = "python-client/python/linefollow/config_schema.json";

#[test]
fn shipped_schema_file_equals_sim_server_schema_output() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_sim-server"))
        .arg("schema")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "sim-server schema failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let printed = String::from_utf8(out.stdout).unwrap();
    let shipped = std::fs::read_to_string(root.join(SHIPPED)).unwrap_or_default();
    assert!(
        printed == shipped,
        "{SHIPPED} is not what `sim-server schema` prints; regenerate it with\n    \
         cargo run --release -p sim-server -- schema > {SHIPPED}"
    );
}

#[test]
fn schema_lists_every_default_config_field_with_its_default() {
    let schema = protocol::EnvConfig::json_schema();
    let defaults = serde_json::to_value(protocol::EnvConfig::default()).unwrap();
    for (key, value) in defaults.as_object().unwrap() {
        let field = &schema["properties"][key];
        assert_eq!(&field["default"], value, "default of `{key}`");
        assert!(
            field["description"].as_str().is_some_and(|d| !d.is_empty()),
            "`{key}` has no description"
        );
    }
}
