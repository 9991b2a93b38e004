//! NaN-safe error measures and extrema: the one comparison every armgen test and `armgen check`
//! uses.
//!
//! `f64::max` drops NaN (`x.max(NaN) == x`), so the usual `fold(0.0, f64::max)` over errors
//! turns a function that returns NaN into a perfect match (and `fold(f64::INFINITY, f64::min)`
//! does the same for a smallest margin). Everything here follows one rule instead: **a NaN
//! anywhere makes the result NaN**, and a NaN fails every comparison (`<= tol`, `>= tol`, `<`,
//! `>`), whichever way the caller checks. A length mismatch in [`rel_err`], [`abs_err`] and
//! [`MaxError`] is an infinite error. Either way a comparison that is not a clean finite number
//! fails.
//!
//! Write `max_of(errors)` / `max_abs_of(values)` / `min_of(margins)` instead of a `fold` with
//! `f64::max`/`f64::min` (or a closure calling `.max`/`.min`): `cli/tests/lint.rs` fails on the
//! latter anywhere in the workspace.

use core::borrow::Borrow;
/// The largest error seen so far, absolute and relative to each comparison's scale.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MaxError {
    /// Largest absolute error (NaN after any NaN, infinite after a length mismatch).
    pub abs: f64,
    /// Largest error relative to the scale of the compared quantity (NaN after any NaN, infinite
    /// after a length mismatch).
    pub rel: f64,
}

/// Largest of `a` and `b`, NaN if either is NaN: the NaN-propagating `f64::max`.
pub fn nan_max(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else if a > b {
        a
    } else {
        b
    }
}

/// Smallest of `a` and `b`, NaN if either is NaN: the NaN-propagating `f64::min`.
pub fn nan_min(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else if a < b {
        a
    } else {
        b
    }
}

/// Largest of `values` (−∞ for none), NaN if any is NaN.
///
/// Takes `f64` or `&f64` items. For a floor (the `0.0` or `1e-12` a fold started from) write
/// `nan_max(floor, max_of(values))`.
pub fn max_of<T: Borrow<f64>>(values: impl IntoIterator<Item = T>) -> f64 {
    values.into_iter().fold(f64::NEG_INFINITY, |m, v| nan_max(m, *v.borrow()))
}

/// Smallest of `values` (+∞ for none), NaN if any is NaN.
pub fn min_of<T: Borrow<f64>>(values: impl IntoIterator<Item = T>) -> f64 {
    values.into_iter().fold(f64::INFINITY, |m, v| nan_min(m, *v.borrow()))
}

/// Largest absolute value of `values` (0 for none), NaN if any is NaN.
pub fn max_abs_of<T: Borrow<f64>>(values: impl IntoIterator<Item = T>) -> f64 {
    values.into_iter().fold(0.0, |m, v| nan_max(m, v.borrow().abs()))
}

/// Largest absolute value of `values` (0 for none), NaN if any is NaN: [`max_abs_of`] on a slice.
pub fn max_abs(values: &[f64]) -> f64 {
    max_abs_of(values)
}

/// max |got − want| / max(max |want|, `floor`): the relative error of `got` against `want`,
/// NaN on any NaN, infinite on different lengths.
pub fn rel_err(got: &[f64], want: &[f64], floor: f64) -> f64 {
    let mut e = MaxError::default();
    e.add_scaled(got, want, nan_max(max_abs(want), floor));
    e.rel
}

/// max |got − want|, NaN on any NaN, infinite on different lengths.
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

    /// True when the relative error is within `tol` (false after any NaN or length mismatch).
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
        assert!(rel_err(&[1.0, f64::NAN], &want, 1e-12).is_nan());
        assert!(rel_err(&[1.0, 2.0], &[1.0, f64::NAN], 1e-12).is_nan());
        assert!(abs_err(&[f64::NAN, 2.0], &want).is_nan());
        assert!(rel_err(&[1.0], &want, 1e-12).is_infinite());
        let mut e = MaxError::new();
        e.add(&[1.0, 2.0], &want);
        assert!(e.within(0.0));
        e.add(&[f64::NAN, 2.0], &want);
        assert!(!e.within(1e300));
        // A NaN stays: later clean comparisons do not wash it out.
        e.add(&[1.0, 2.0], &want);
        assert!(!e.within(f64::INFINITY));
        let mut e = MaxError::new();
        e.add_error(f64::NAN, 1.0);
        assert!(!e.within(f64::MAX));
        assert_eq!(nan_max(1.0, 2.0), 2.0);
        assert!(nan_max(f64::NAN, 2.0).is_nan());
        assert!(nan_max(2.0, f64::NAN).is_nan());
        assert!(max_abs(&[1.0, f64::NAN]).is_nan());
        assert!(rel_err(&[1.0, 2.0], &want, 1e-12) == 0.0);
        assert!((rel_err(&[1.0, 2.2], &want, 1e-12) - 0.1).abs() < 1e-12);
    }

    #[test]
    fn extrema_propagate_nan_anywhere() {
        let v = [3.0f64, -7.0, 5.0];
        assert_eq!(max_of(v), 5.0);
        assert_eq!(max_of(v.as_slice()), 5.0);
        assert_eq!(min_of(v.iter()), -7.0);
        assert_eq!(max_abs_of(v), 7.0);
        assert_eq!(nan_min(1.0, 2.0), 1.0);
        assert_eq!(max_of(core::iter::empty::<f64>()), f64::NEG_INFINITY);
        assert_eq!(min_of(core::iter::empty::<f64>()), f64::INFINITY);
        assert_eq!(max_abs_of(core::iter::empty::<f64>()), 0.0);
        // NaN first, in the middle and last: the result is NaN and fails every comparison, where
        // a fold with f64::max / f64::min would return 5 / -7 / 7.
        for at in 0..=v.len() {
            let mut w = [0.0f64; 4];
            w[..at].copy_from_slice(&v[..at]);
            w[at] = f64::NAN;
            w[at + 1..].copy_from_slice(&v[at..]);
            for r in [max_of(w), min_of(w), max_abs_of(w), nan_min(f64::NAN, w[0])] {
                assert!(r.is_nan(), "NaN at {at} gave {r}");
                assert!(r.partial_cmp(&1e300).is_none() && r.partial_cmp(&-1e300).is_none());
            }
        }
    }
}
