//! Error types of the simulator core.
//!
//! Every fallible operation returns [`SimError`]; the Python bindings map each variant to its
//! own exception class. Panics are reserved for bugs.

use serde::de::DeserializeOwned;
use thiserror::Error;

/// Errors raised by the simulator core.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SimError {
    /// A parameter or argument has a value outside its physical domain.
    #[error("invalid value for `{field}`: {value} ({reason})")]
    InvalidValue {
        /// Dotted name of the field, e.g. `body.mass`.
        field: String,
        /// The offending value as text.
        value: String,
        /// What the value must satisfy.
        reason: String,
    },
    /// A parameter name that the parameter set does not have.
    #[error("unknown parameter `{field}`")]
    UnknownField {
        /// The name that was given.
        field: String,
    },
    /// A value of the wrong type (for example a string where a number is needed).
    #[error("wrong type for `{field}`: {detail}")]
    WrongType {
        /// Dotted name of the field.
        field: String,
        /// What was expected and what was found.
        detail: String,
    },
    /// A file could not be read or written.
    #[error("cannot access `{path}`: {detail}")]
    Io {
        /// The path.
        path: String,
        /// The operating-system message.
        detail: String,
    },
    /// A file or text could not be parsed.
    #[error("cannot parse {what}: {detail}")]
    Parse {
        /// What was being parsed (file name or format).
        what: String,
        /// Where and why.
        detail: String,
    },
    /// The integration left the region where the model is valid (non-finite or runaway state).
    #[error("simulation diverged at step {step} (t = {time:.6} s): {cause}")]
    Diverged {
        /// Integrator step index at which divergence was detected.
        step: u64,
        /// Simulated time in seconds.
        time: f64,
        /// What was detected.
        cause: String,
    },
}

impl SimError {
    /// Shorthand for [`SimError::InvalidValue`].
    pub fn invalid(
        field: impl Into<String>,
        value: impl ToString,
        reason: impl Into<String>,
    ) -> Self {
        SimError::InvalidValue {
            field: field.into(),
            value: value.to_string(),
            reason: reason.into(),
        }
    }
}

/// Result alias used throughout the crate.
pub type Result<T> = std::result::Result<T, SimError>;

/// Checks that `value` is finite and strictly positive.
pub(crate) fn check_positive(field: &str, value: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(SimError::invalid(field, value, "must be finite and > 0"))
    }
}

/// Checks that `value` is finite and non-negative.
pub(crate) fn check_non_negative(field: &str, value: f64) -> Result<()> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(SimError::invalid(field, value, "must be finite and >= 0"))
    }
}

/// Checks that `value` is finite.
pub(crate) fn check_finite(field: &str, value: f64) -> Result<()> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(SimError::invalid(field, value, "must be finite"))
    }
}

/// Checks that `value` lies in the open interval `(lo, hi)`.
pub(crate) fn check_open_interval(field: &str, value: f64, lo: f64, hi: f64) -> Result<()> {
    if value.is_finite() && value > lo && value < hi {
        Ok(())
    } else {
        Err(SimError::invalid(
            field,
            value,
            format!("must lie in ({lo}, {hi})"),
        ))
    }
}

/// Deserialises a `T` from JSON text; the error names `what` was parsed and the path of the
/// field at fault, e.g. "cannot parse case: at `config.integrator`: unknown variant `euler`,
/// expected `midpoint` or `runge_kutta4`".
pub fn parse_json<T: DeserializeOwned>(what: &str, text: &str) -> Result<T> {
    let mut de = serde_json::Deserializer::from_str(text);
    let value = serde_path_to_error::deserialize(&mut de).map_err(|e| parse_failure(what, e))?;
    de.end().map_err(|e| SimError::Parse {
        what: what.into(),
        detail: e.to_string(),
    })?;
    Ok(value)
}

/// [`parse_json`] from a JSON tree.
pub(crate) fn from_json_value<T: DeserializeOwned>(
    what: &str,
    value: serde_json::Value,
) -> Result<T> {
    serde_path_to_error::deserialize(value).map_err(|e| parse_failure(what, e))
}

fn parse_failure(what: &str, e: serde_path_to_error::Error<serde_json::Error>) -> SimError {
    let path = e.path().to_string();
    let detail = if path == "." {
        e.inner().to_string()
    } else {
        format!("at `{path}`: {}", e.inner())
    };
    SimError::Parse {
        what: what.into(),
        detail,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Inner {
        #[allow(dead_code)]
        speed: f64,
    }

    #[derive(Debug, serde::Deserialize)]
    struct Outer {
        #[allow(dead_code)]
        config: Inner,
    }

    #[test]
    fn parse_errors_name_the_field_path() {
        let err = parse_json::<Outer>("case", r#"{"config": {"speed": "fast"}}"#).unwrap_err();
        let text = err.to_string();
        assert!(
            text.starts_with("cannot parse case: at `config.speed`: invalid type"),
            "{text}"
        );
        let err = from_json_value::<Outer>("case", serde_json::json!({"config": {"sped": 1.0}}))
            .unwrap_err();
        assert!(
            err.to_string()
                .contains("at `config.sped`: unknown field `sped`, expected `speed`"),
            "{err}"
        );
        let err = parse_json::<Outer>("case", r#"{"config": {"speed": 1.0}} x"#).unwrap_err();
        assert!(err.to_string().contains("trailing characters"), "{err}");
        assert_eq!(
            parse_json::<Outer>("case", r#"{"config": {"speed": 2.5}}"#)
                .unwrap()
                .config
                .speed,
            2.5
        );
    }
}
