//! The ranges user-given values must lie in, checked before anything is allocated or trained.
//! Each bound is defined once, next to the configuration field it bounds, and every error names
//! the value's flag or field, the value and the range
//! (`--episodes 1000000000000: expected 1 to 100000`).

use crate::{Error, Result};

/// An inclusive range of whole numbers a count must lie in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Count {
    /// The smallest value allowed.
    pub min: u64,
    /// The largest value allowed.
    pub max: u64,
}

impl Count {
    /// The range `min..=max`.
    pub const fn new(min: u64, max: u64) -> Self {
        Self { min, max }
    }

    /// Refuses `value` outside the range, naming `name` (a flag such as `--episodes`, or a
    /// configuration field), the value and the range.
    pub fn check(&self, name: &str, value: u64) -> Result<()> {
        if (self.min..=self.max).contains(&value) {
            return Ok(());
        }
        Err(Error::Config(format!(
            "{name} {value}: expected {} to {}",
            self.min, self.max
        )))
    }

    /// [`Count::check`] of a `usize` (lossless: `usize` is at most 64 bits wide).
    pub fn check_usize(&self, name: &str, value: usize) -> Result<()> {
        self.check(name, value as u64)
    }
}

/// Refuses a `value` that is not a finite number above 0, naming `name`.
pub fn positive(name: &str, value: f64) -> Result<()> {
    if value > 0.0 && value.is_finite() {
        return Ok(());
    }
    Err(Error::Config(format!(
        "{name} {value}: expected a finite number above 0"
    )))
}

/// Refuses a `value` that is not a finite number of at least 0, naming `name`.
pub fn non_negative(name: &str, value: f64) -> Result<()> {
    if value >= 0.0 && value.is_finite() {
        return Ok(());
    }
    Err(Error::Config(format!(
        "{name} {value}: expected a finite number of at least 0"
    )))
}

/// Refuses a NaN or infinite `value`, naming `name`.
pub fn finite(name: &str, value: f64) -> Result<()> {
    if value.is_finite() {
        return Ok(());
    }
    Err(Error::Config(format!(
        "{name} {value}: expected a finite number"
    )))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_outside_the_range_are_refused_naming_flag_value_and_range() {
        let c = Count::new(1, 100_000);
        assert!(c.check("--episodes", 1).is_ok() && c.check("--episodes", 100_000).is_ok());
        let e = c
            .check("--episodes", 1_000_000_000_000)
            .expect_err("refused")
            .to_string();
        assert!(
            e.contains("--episodes 1000000000000: expected 1 to 100000"),
            "{e}"
        );
        assert!(c.check_usize("--episodes", 0).is_err());
    }

    #[test]
    fn floats_must_be_finite_and_positive_where_asked() {
        assert!(positive("--disc-lr", 1e-3).is_ok());
        for v in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let e = positive("--disc-lr", v).expect_err("refused").to_string();
            assert!(e.contains("--disc-lr") && e.contains("above 0"), "{e}");
        }
        assert!(finite("--expert-return", -5.0).is_ok());
        let e = finite("--expert-return", f64::NAN)
            .expect_err("refused")
            .to_string();
        assert!(e.contains("--expert-return NaN"), "{e}");
    }
}
