//! The subcommands of the `sim-server` binary, one module each.

pub mod analyse;
pub mod run;
pub mod schema;
pub mod serve;

/// What a subcommand returns: errors are printed as `error: ...` and exit with status 2.
pub type CliResult = Result<(), Box<dyn std::error::Error>>;

/// Reads an `EnvConfig` from a JSON or TOML file (by extension). Relative track paths in it are
/// resolved against the file's folder, which is returned with it.
pub fn load_config_file(
    path: &std::path::Path,
) -> Result<(protocol::EnvConfig, std::path::PathBuf), Box<dyn std::error::Error>> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read --config {}: {e}", path.display()))?;
    let is_toml = path.extension().is_some_and(|e| e == "toml");
    let cfg =
        parse_config(&text, is_toml).map_err(|e| format!("--config {}: {e}", path.display()))?;
    let cwd = std::env::current_dir()?;
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .map_or(cwd, |p| p.to_path_buf());
    Ok((cfg, dir))
}

/// An `EnvConfig` from JSON or TOML text, validated; errors name the field.
pub fn parse_config(
    text: &str,
    is_toml: bool,
) -> Result<protocol::EnvConfig, protocol::ConfigError> {
    if !is_toml {
        return protocol::EnvConfig::from_json(text);
    }
    let de = toml::Deserializer::parse(text)
        .map_err(|e| protocol::ConfigError::new("config", e.to_string().trim_end()))?;
    let cfg: protocol::EnvConfig =
        serde_path_to_error::deserialize(de).map_err(protocol::ConfigError::from_parse)?;
    cfg.validate()?;
    Ok(cfg)
}

/// A camera resolution as `run` and `serve` spell it: `WIDTHxHEIGHT` (e.g. `160x120`).
/// The range check is the configuration's (`camera.width`, `camera.height`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Resolution {
    pub width: u32,
    pub height: u32,
}

impl std::str::FromStr for Resolution {
    type Err = protocol::ConfigError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let (w, h) = s
            .split_once(['x', 'X'])
            .and_then(|(w, h)| Some((w.trim().parse().ok()?, h.trim().parse().ok()?)))
            .ok_or_else(|| {
                protocol::ConfigError::new(
                    "resolution",
                    format!("`{s}` is not WIDTHxHEIGHT, e.g. 160x120"),
                )
            })?;
        Ok(Self {
            width: w,
            height: h,
        })
    }
}

/// A seed: any integer in `[0, u64::MAX]`; a negative one is reported with that range.
pub fn parse_seed(s: &str) -> Result<u64, String> {
    s.trim()
        .parse::<i128>()
        .ok()
        .and_then(|v| u64::try_from(v).ok())
        .ok_or_else(|| {
            format!(
                "`{s}` is outside the allowed range [0, {}] (an integer)",
                u64::MAX
            )
        })
}
