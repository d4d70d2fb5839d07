//! The one error type for a configuration value a stage refuses, and the checks that
//! produce it. Every stage's constructor (`Allocator::new`, `Pwm::new`, `Plant::new`, ...)
//! and the scenario loader return a [`ConfigError`] naming the key as it is written in a
//! scenario file, the value (in Rust's shortest round-trip form, so `1e300`, not three
//! hundred digits) and the rule it breaks.

use std::fmt::Display;

/// A configuration value that breaks a rule: ``` `key` = value must be rule ```.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("`{key}` = {value} must be {rule}")]
pub struct ConfigError {
    /// The key as written in a scenario file (`allocation.max_torque_nm`, `payloads[0].mass_kg`).
    pub key: String,
    /// The refused value as text.
    pub value: String,
    /// What the value must be ("a finite number greater than zero", "at most 2 m").
    pub rule: String,
}

impl ConfigError {
    /// An error naming `key`, its refused `value` (as `Display` writes it) and the `rule`
    /// it breaks.
    pub fn new(key: impl Into<String>, value: impl Display, rule: impl Into<String>) -> Self {
        Self {
            key: key.into(),
            value: value.to_string(),
            rule: rule.into(),
        }
    }

    /// An error about a number, written in its shortest round-trip form.
    pub fn number(key: impl Into<String>, value: f64, rule: impl Into<String>) -> Self {
        Self::new(key, check::num(value), rule)
    }

    /// The same error with its key under a table: `under("pwm")` turns `min_on_time_s` into
    /// `pwm.min_on_time_s`.
    pub fn under(mut self, table: &str) -> Self {
        if !self.key.starts_with(&format!("{table}.")) {
            self.key = format!("{table}.{}", self.key);
        }
        self
    }
}

/// The checks every stage uses: each returns `Ok` or the [`ConfigError`] that names `key`.
pub mod check {
    use super::ConfigError;

    /// ` unit`, or nothing for a pure number.
    fn sfx(unit: &str) -> String {
        if unit.is_empty() {
            String::new()
        } else {
            format!(" {unit}")
        }
    }

    /// `v` in its shortest round-trip form (`0.1`, `1e300`, `NaN`, `inf`).
    pub fn num(v: f64) -> String {
        format!("{v:?}")
    }

    /// `v` finite (not NaN, not infinite).
    pub fn finite(key: &str, v: f64) -> Result<(), ConfigError> {
        if v.is_finite() {
            Ok(())
        } else {
            Err(ConfigError::number(key, v, "finite"))
        }
    }

    /// `v` finite and greater than zero.
    pub fn positive(key: &str, v: f64) -> Result<(), ConfigError> {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(ConfigError::number(
                key,
                v,
                "a finite number greater than zero",
            ))
        }
    }

    /// `v` finite and at least zero.
    pub fn non_negative(key: &str, v: f64) -> Result<(), ConfigError> {
        if v.is_finite() && v >= 0.0 {
            Ok(())
        } else {
            Err(ConfigError::number(key, v, "a finite number at least zero"))
        }
    }

    /// `v` positive and at most `max` (in `unit`).
    pub fn positive_at_most(key: &str, v: f64, max: f64, unit: &str) -> Result<(), ConfigError> {
        positive(key, v)?;
        if v > max {
            return Err(ConfigError::number(
                key,
                v,
                format!("at most {max}{}", sfx(unit)),
            ));
        }
        Ok(())
    }

    /// `v` finite and `|v| <= max` (in `unit`).
    pub fn magnitude_at_most(key: &str, v: f64, max: f64, unit: &str) -> Result<(), ConfigError> {
        if v.is_finite() && v.abs() <= max {
            Ok(())
        } else {
            Err(ConfigError::number(
                key,
                v,
                format!("at most {max}{} in magnitude", sfx(unit)),
            ))
        }
    }

    /// `v` finite and in `[lo, hi]` (in `unit`).
    pub fn within(key: &str, v: f64, lo: f64, hi: f64, unit: &str) -> Result<(), ConfigError> {
        if v.is_finite() && (lo..=hi).contains(&v) {
            Ok(())
        } else {
            Err(ConfigError::number(
                key,
                v,
                format!("in [{lo}, {hi}]{}", sfx(unit)),
            ))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_name_key_value_and_rule() {
        let e = check::positive("pwm.min_on_time_s", -0.5).unwrap_err();
        assert_eq!(
            e.to_string(),
            "`pwm.min_on_time_s` = -0.5 must be a finite number greater than zero"
        );
        let e = check::within("x", 1e300, -2.0, 2.0, "m").unwrap_err();
        assert_eq!(e.to_string(), "`x` = 1e300 must be in [-2, 2] m");
        assert!(check::within("x", f64::NAN, -2.0, 2.0, "m").is_err());
        assert!(check::within("x", 2.0, -2.0, 2.0, "m").is_ok());
        assert!(check::non_negative("x", 0.0).is_ok());
        assert!(check::non_negative("x", -0.0 - 1e-300).is_err());
        assert!(check::positive("x", 0.0).is_err());
        assert!(check::positive_at_most("m", 100.0, 100.0, "kg").is_ok());
        assert!(check::positive_at_most("m", 100.5, 100.0, "kg").is_err());
        assert!(check::magnitude_at_most("x", -100.0, 100.0, "m").is_ok());
        let e = check::magnitude_at_most("x", -100.5, 100.0, "m").unwrap_err();
        assert_eq!(
            e.to_string(),
            "`x` = -100.5 must be at most 100 m in magnitude"
        );
        assert_eq!(ConfigError::new("k", 1, "r").under("t").key, "t.k");
        assert_eq!(ConfigError::new("t.k", 1, "r").under("t").key, "t.k");
    }
}
