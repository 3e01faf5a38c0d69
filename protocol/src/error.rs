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
        let path = e.path().to_string();
        let field = if path == "." || path.is_empty() {
            "config".to_string()
        } else {
            path
        };
        let message = e.inner().to_string();
        // A value that parses through a checked type (a track name) fails with that type's own
        // error, which names the field within the value (`track[2].radius`): keep that name.
        if let Some((inner, rest)) = message
            .strip_prefix("invalid `")
            .and_then(|m| m.split_once("`: "))
        {
            if inner.starts_with(field.as_str()) {
                return Self::new(inner, rest.trim_end_matches(&[' ', '\n'][..]).to_string());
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
