//! `sim-server schema`: print the JSON schema of the environment configuration.

use super::CliResult;
use std::io::Write;

/// The schema as shipped in the Python package (`linefollow/config_schema.json`): pretty JSON
/// with a final newline, so the shipped file and this output compare byte for byte.
pub fn schema_text() -> String {
    serde_json::to_string_pretty(&protocol::EnvConfig::json_schema())
        .expect("a JSON value serializes")
        + "\n"
}

pub fn main() -> CliResult {
    std::io::stdout()
        .lock()
        .write_all(schema_text().as_bytes())?;
    Ok(())
}
