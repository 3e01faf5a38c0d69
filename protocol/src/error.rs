use std::fmt;

/// A configuration value outside its allowed range, or a file that does not parse.
/// `field` is the dotted path of the offending value (`track.radius`, `camera.tilt_deg`).
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigError {
    pub field: String,
    pub message: String,
}

impl ConfigError {
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            field: field.into(),
            message: message.into(),
        }
    }

    /// `value` must lie in `[lo, hi]` (either bound may be infinite).
    pub fn check_range(field: &str, value: f64, lo: f64, hi: f64) -> Result<(), ConfigError> {
        if value.is_finite() && value >= lo && value <= hi {
            Ok(())
        } else {
            Err(Self::new(
                field,
                format!("{value} is outside the allowed range [{lo}, {hi}]"),
            ))
        }
    }

    /// `value` must lie in `(lo, hi]` (strictly above `lo`).
    pub fn check_above(field: &str, value: f64, lo: f64, hi: f64) -> Result<(), ConfigError> {
        if value.is_finite() && value > lo && value <= hi {
            Ok(())
        } else {
            Err(Self::new(
                field,
                format!("{value} is outside the allowed range ({lo}, {hi}]"),
            ))
        }
    }

    /// A document that does not parse, named by the path of the value that failed
    /// (`line.ground_level`), or `config` when the document as a whole is broken.
    pub fn from_parse<E: fmt::Display>(e: serde_path_to_error::Error<E>) -> Self {
        let message = e.inner().to_string();
        Self::named(e.path().to_string(), message, None)
    }

    /// [`Self::from_parse`] for a JSON document. serde_json ends every message with the position
    /// of the value in the document; a value refused by its own checked type (a track spec)
    /// already names itself, and the JSON may be one a client generated from the user's keywords,
    /// so that error goes without the position.
    pub fn from_json_parse(e: serde_path_to_error::Error<serde_json::Error>) -> Self {
        let inner = e.inner();
        let position = format!(" at line {} column {}", inner.line(), inner.column());
        Self::named(e.path().to_string(), inner.to_string(), Some(&position))
    }

    fn named(path: String, message: String, position: Option<&str>) -> Self {
        let field = if path == "." || path.is_empty() {
            "config".to_string()
        } else {
            path
        };
        // A value that parses through a checked type (a track name) fails with that type's own
        // error, which names the field within the value (`track[2].radius`): keep that name.
        if let Some((inner, rest)) = message
            .strip_prefix("invalid `")
            .and_then(|m| m.split_once("`: "))
        {
            if inner.starts_with(field.as_str()) {
                let rest = rest.trim_end_matches(&[' ', '\n'][..]);
                let rest = position.and_then(|p| rest.strip_suffix(p)).unwrap_or(rest);
                return Self::new(inner, rest.to_string());
            }
        }
        Self::new(field, message)
    }

    /// Prefix the field path, so nested validators can report `env.camera.width`.
    pub fn within(mut self, parent: &str) -> Self {
        self.field = format!("{parent}.{}", self.field);
        self
    }
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "invalid `{}`: {}", self.field, self.message)
    }
}

impl std::error::Error for ConfigError {}
