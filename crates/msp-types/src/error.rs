//! The one error enum of the shared types.

use thiserror::Error;

/// Why a value of this crate could not be built.
///
/// Every variant names the offending field (a path such as `"triangle.b[0]"` or
/// `"task.f_desired"`) and, where there is one, the value that was rejected.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum Error {
    /// A value that must be finite was NaN or infinite.
    #[error("{field} must be finite, got {value}")]
    NonFinite {
        /// Path of the field.
        field: String,
        /// The rejected value.
        value: f64,
    },
    /// A finite value outside its allowed range.
    #[error("{field} = {value} is out of range: {requirement}")]
    OutOfRange {
        /// Path of the field.
        field: String,
        /// The rejected value.
        value: f64,
        /// The range it must lie in, in words.
        requirement: &'static str,
    },
    /// The force bounds of a task spec do not satisfy `0 <= F_preload < F_d < F_max`.
    #[error(
        "task forces must satisfy 0 <= f_preload < f_desired < f_max, \
         got f_preload = {f_preload} N, f_desired = {f_desired} N, f_max = {f_max} N"
    )]
    ForceOrder {
        /// Preload force, N.
        f_preload: f64,
        /// Desired contact force, N.
        f_desired: f64,
        /// Maximum allowed contact force, N.
        f_max: f64,
    },
    /// Three vertices that do not form a valid hole triangle.
    #[error("degenerate triangle: {reason}")]
    DegenerateTriangle {
        /// Which condition failed.
        reason: &'static str,
    },
    /// A matrix that must be symmetric positive definite is not.
    #[error("{field} is not symmetric positive definite: {reason}")]
    NotPositiveDefinite {
        /// Path of the field.
        field: String,
        /// Which condition failed.
        reason: &'static str,
    },
}

/// Result with this crate's [`Error`](enum@Error).
pub type Result<T, E = Error> = core::result::Result<T, E>;

/// Checks that `value` is finite, naming `field` otherwise.
pub fn check_finite(field: &str, value: f64) -> Result<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(Error::NonFinite {
            field: field.to_owned(),
            value,
        })
    }
}

/// Checks that every element of `values` is finite; the error names `field[i]`.
pub fn check_all_finite<'a>(field: &str, values: impl IntoIterator<Item = &'a f64>) -> Result<()> {
    for (i, &v) in values.into_iter().enumerate() {
        if !v.is_finite() {
            return Err(Error::NonFinite {
                field: format!("{field}[{i}]"),
                value: v,
            });
        }
    }
    Ok(())
}

/// Checks that `value` is finite and strictly positive.
pub fn check_positive(field: &str, value: f64) -> Result<f64> {
    check_finite(field, value)?;
    if value > 0.0 {
        Ok(value)
    } else {
        Err(Error::OutOfRange {
            field: field.to_owned(),
            value,
            requirement: "must be > 0",
        })
    }
}

/// Checks that `value` is finite and non-negative.
pub fn check_non_negative(field: &str, value: f64) -> Result<f64> {
    check_finite(field, value)?;
    if value >= 0.0 {
        Ok(value)
    } else {
        Err(Error::OutOfRange {
            field: field.to_owned(),
            value,
            requirement: "must be >= 0",
        })
    }
}

/// Checks that `value` is finite and lies in the closed interval `[0, 1]`.
pub fn check_unit_interval(field: &str, value: f64) -> Result<f64> {
    check_finite(field, value)?;
    if (0.0..=1.0).contains(&value) {
        Ok(value)
    } else {
        Err(Error::OutOfRange {
            field: field.to_owned(),
            value,
            requirement: "must lie in [0, 1]",
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finite_checks_name_field_and_value() {
        assert_eq!(check_finite("x", 1.5), Ok(1.5));
        let e = check_finite("frame.q[2]", f64::NAN).unwrap_err();
        assert!(
            matches!(&e, Error::NonFinite { field, value } if field == "frame.q[2]" && value.is_nan())
        );
        assert!(e.to_string().contains("frame.q[2]"));
        assert_eq!(
            check_all_finite("v", &[1.0, f64::INFINITY]),
            Err(Error::NonFinite {
                field: "v[1]".into(),
                value: f64::INFINITY
            })
        );
        assert!(check_all_finite("v", &[1.0, 2.0]).is_ok());
    }

    #[test]
    fn range_checks() {
        assert!(check_positive("k", 1.0).is_ok());
        assert!(matches!(
            check_positive("k", 0.0),
            Err(Error::OutOfRange { .. })
        ));
        assert!(matches!(
            check_positive("k", f64::NAN),
            Err(Error::NonFinite { .. })
        ));
        assert!(check_non_negative("k", 0.0).is_ok());
        assert!(check_non_negative("k", -1e-12).is_err());
        assert!(check_unit_interval("r", 1.0).is_ok());
        assert!(check_unit_interval("r", 1.0 + 1e-9).is_err());
        let e = check_unit_interval("cfg.reliability", -0.5).unwrap_err();
        assert_eq!(
            e.to_string(),
            "cfg.reliability = -0.5 is out of range: must lie in [0, 1]"
        );
    }
}
