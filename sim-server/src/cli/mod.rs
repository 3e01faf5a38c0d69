//! The subcommands of the `sim-server` binary, one module each.

pub mod analyse;
pub mod run;
pub mod schema;
pub mod serve;

/// What a subcommand returns: errors are printed as `error: ...` and exit with status 2.
pub type CliResult = Result<(), Box<dyn std::error::Error>>;

/// Reads an `EnvConfig` from a JSON or TOML file (by extension). Relative track paths in it are
/// resolved against the file's folder, which is returned with it.
pub fn load_config_file(path: &std::path::Path) -> Result<(protocol::EnvConfig, std::path::PathBuf), Box<dyn std::error::Error>> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("cannot read --config {}: {e}", path.display()))?;
    let cfg: protocol::EnvConfig = if path.extension().is_some_and(|e| e == "toml") {
        let cfg: protocol::EnvConfig = toml::from_str(&text).map_err(|e| format!("--config {}: {e}", path.display()))?;
        cfg.validate().map_err(|e| format!("--config {}: {e}", path.display()))?;
        cfg
    } else {
        protocol::EnvConfig::from_json(&text).map_err(|e| format!("--config {}: {e}", path.display()))?
    };
    let cwd = std::env::current_dir()?;
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).map_or(cwd, |p| p.to_path_buf());
    Ok((cfg, dir))
}
