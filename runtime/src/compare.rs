//! NaN-safe error measures: the one comparison every armgen test and `armgen check` uses.
//!
//! `f64::max` drops NaN (`x.max(NaN) == x`), so the usual `fold(0.0, f64::max)` over errors
//! turns a function that returns NaN into a perfect match. Here a NaN or infinite error, or a
//! NaN in either operand, counts as an infinite error, and a length mismatch is an infinite
//! error too: every comparison that is not a clean finite number fails.

/// The largest error seen so far, absolute and relative to each comparison's scale.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MaxError {
    /// Largest absolute error (infinite after any NaN).
    pub abs: f64,
    /// Largest error relative to the scale of the compared quantity (infinite after any NaN).
    pub rel: f64,
}

/// Largest of `a` and `b` where NaN wins (as infinity): the NaN-propagating `max`.
pub fn nan_max(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::INFINITY
    } else if a > b {
        a
    } else {
        b
    }
}

/// Largest absolute value of `values` (0 for none); infinite if any is NaN.
pub fn max_abs(values: &[f64]) -> f64 {
    values.iter().fold(0.0, |m, v| nan_max(m, v.abs()))
}

/// max |got − want| / max(max |want|, `floor`): the relative error of `got` against `want`,
/// infinite on any NaN or on different lengths.
pub fn rel_err(got: &[f64], want: &[f64], floor: f64) -> f64 {
    let mut e = MaxError::default();
    e.add_scaled(got, want, nan_max(max_abs(want), floor));
    e.rel
}

/// max |got − want|, infinite on any NaN or on different lengths.
pub fn abs_err(got: &[f64], want: &[f64]) -> f64 {
    let mut e = MaxError::default();
    e.add_scaled(got, want, 1.0);
    e.abs
}

impl MaxError {
    /// No error yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds `got` against `want`, relative to max |want| (at least 1e-12).
    pub fn add(&mut self, got: &[f64], want: &[f64]) {
        self.add_scaled(got, want, max_abs(want));
    }

    /// Adds `got` against `want`, relative to `scale` (at least 1e-12).
    pub fn add_scaled(&mut self, got: &[f64], want: &[f64], scale: f64) {
        let scale = nan_max(scale, 1e-12);
        if got.len() != want.len() {
            self.abs = f64::INFINITY;
            self.rel = f64::INFINITY;
            return;
        }
        for (g, w) in got.iter().zip(want) {
            let e = (g - w).abs();
            self.abs = nan_max(self.abs, e);
            self.rel = nan_max(self.rel, e / scale);
        }
    }

    /// Adds one error value (already measured), with its scale.
    pub fn add_error(&mut self, error: f64, scale: f64) {
        let scale = nan_max(scale, 1e-12);
        self.abs = nan_max(self.abs, error.abs());
        self.rel = nan_max(self.rel, error.abs() / scale);
    }

    /// True when the relative error is within `tol` (false on NaN, which is infinite here).
    pub fn within(&self, tol: f64) -> bool {
        self.rel <= tol
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nan_fails_every_path() {
        let want = [1.0, 2.0];
        assert!(rel_err(&[1.0, f64::NAN], &want, 1e-12).is_infinite());
        assert!(rel_err(&[1.0, 2.0], &[1.0, f64::NAN], 1e-12).is_infinite());
        assert!(abs_err(&[f64::NAN, 2.0], &want).is_infinite());
        assert!(rel_err(&[1.0], &want, 1e-12).is_infinite());
        let mut e = MaxError::new();
        e.add(&[1.0, 2.0], &want);
        assert!(e.within(0.0));
        e.add(&[f64::NAN, 2.0], &want);
        assert!(!e.within(1e300));
        let mut e = MaxError::new();
        e.add_error(f64::NAN, 1.0);
        assert!(!e.within(f64::MAX));
        assert_eq!(nan_max(1.0, 2.0), 2.0);
        assert!(nan_max(f64::NAN, 2.0).is_infinite());
        assert!(max_abs(&[1.0, f64::NAN]).is_infinite());
        assert!(rel_err(&[1.0, 2.0], &want, 1e-12) == 0.0);
        assert!((rel_err(&[1.0, 2.2], &want, 1e-12) - 0.1).abs() < 1e-12);
    }
}
