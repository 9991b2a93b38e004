//! Elementary functions for generated code, available with and without `std`.
//!
//! Generated code calls these instead of `f64::sin` so that it compiles under `#![no_std]`.
//! They are thin `#[inline]` wrappers around the `libm` crate (a port of musl's libm).

/// Sine of `x` (rad).
#[inline]
pub fn sin(x: f64) -> f64 {
    libm::sin(x)
}

/// Cosine of `x` (rad).
#[inline]
pub fn cos(x: f64) -> f64 {
    libm::cos(x)
}

/// Square root of `x`.
#[inline]
pub fn sqrt(x: f64) -> f64 {
    libm::sqrt(x)
}

/// Hyperbolic tangent of `x` (the drive train's smooth Coulomb friction).
#[inline]
pub fn tanh(x: f64) -> f64 {
    libm::tanh(x)
}

/// Single-precision hyperbolic tangent of `x`.
#[inline]
pub fn tanhf(x: f32) -> f32 {
    libm::tanhf(x)
}

/// Single-precision sine of `x` (rad).
#[inline]
pub fn sinf(x: f32) -> f32 {
    libm::sinf(x)
}

/// Single-precision cosine of `x` (rad).
#[inline]
pub fn cosf(x: f32) -> f32 {
    libm::cosf(x)
}

/// Single-precision square root of `x`.
#[inline]
pub fn sqrtf(x: f32) -> f32 {
    libm::sqrtf(x)
}

/// `(sin x, cos x)` in one call, the same algorithm as the generated C, which must stay right
/// under `-ffast-math` (Rust has no fast-math, but the two give the same results): for
/// |x| ≤ 1e5 (a compare of the bit pattern, which infinities and NaNs fail), k = x · 2/π
/// rounded by converting x · 2/π + 65536.5 to an integer (positive, so truncation is floor);
/// h = x − k · p₁ is exact (p₁ = π/2 to 33 bits, |k| < 2¹⁷); fdlibm's minimax kernels on
/// [−π/4, π/4] are evaluated at h, and the rest lo = k · (π/2 − p₁) enters by the
/// angle-difference formula to second order (the third-order term is below 1e-17). The
/// quadrant k mod 4 swaps the two and multiplies by signs converted from k's bits. About 1 ulp;
/// larger, infinite or NaN arguments use `libm`. (Why each step: the comment on the C helper in
/// `templates/c/robot.c.tera`.)
#[inline]
pub fn sincos(x: f64) -> (f64, f64) {
    if x.to_bits() & 0x7fff_ffff_ffff_ffff > 0x40f8_6a00_0000_0000 {
        // |x| > 1e5, infinite or NaN
        return (libm::sin(x), libm::cos(x));
    }
    let k = (x * core::f64::consts::FRAC_2_PI + 65_536.5) as i64 - 65_536;
    let n = k as f64;
    let h = x - n * 1.570_796_326_734_125_6;
    let lo = n * 6.077_100_506_506_192e-11;
    let z = h * h;
    let ps = z
        * (-1.666_666_666_666_663_2e-1
            + z * (8.333_333_333_322_49e-3
                + z * (-1.984_126_982_985_795e-4
                    + z * (2.755_731_370_707_006_8e-6
                        + z * (-2.505_076_025_340_686_3e-8 + z * 1.589_690_995_211_55e-10)))));
    let pc = z
        * (-0.5
            + z * (4.166_666_666_666_66e-2
                + z * (-1.388_888_888_887_411e-3
                    + z * (2.480_158_728_947_673e-5
                        + z * (-2.755_731_435_139_066_3e-7
                            + z * (2.087_572_321_298_175e-9 + z * -1.135_964_755_778_819_5e-11))))));
    let sh = h + h * ps;
    let ch = 1.0 + pc;
    let l2 = 0.5 * lo * lo;
    let sr = (sh - lo * ch) - l2 * sh;
    let cr = (ch + lo * sh) - l2 * ch;
    let ss = (1 - (k & 2)) as f64;
    let sc = (1 - ((k + 1) & 2)) as f64;
    if k & 1 != 0 {
        (ss * cr, sc * sr)
    } else {
        (ss * sr, sc * cr)
    }
}

/// Single-precision `(sin x, cos x)` in float arithmetic only (no double: on a Cortex-M4F,
/// whose FPU is single precision, `libm::sincosf` reduces and evaluates in f64, i.e. in software).
/// The same algorithm as the generated f32 C and as [`sincos`], for |x| ≤ 100: k = x · 2/π
/// rounded by converting x · 2/π + 128.5 to an integer, fdlibm's three-part float constant
/// (17-bit parts, so `k · part` is exact for |k| < 2⁷), the angle-difference formula to third
/// order (lo reaches 7e-4) with the sine's leading term d = (h − k · p₂) − k · p₃, and musl's
/// minimax kernels on
/// [−π/4, π/4] (|error| < 2⁻³⁷ before rounding): within 2 ulp (`tests::sincosf_within_2_ulp`).
/// Larger, infinite or NaN arguments use `libm`.
#[inline]
pub fn sincosf(x: f32) -> (f32, f32) {
    if x.to_bits() & 0x7fff_ffff > 0x42c8_0000 {
        // |x| > 100, infinite or NaN
        return libm::sincosf(x);
    }
    let k = (x * core::f32::consts::FRAC_2_PI + 128.5) as i32 - 128;
    let n = k as f32;
    let h = x - n * 1.570_785_5;
    let d = (h - n * 1.080_427_3e-5) - n * 6.077_094_4e-11;
    let lo = n * 1.080_433_4e-5;
    let z = h * h;
    let ps = z * (-1.666_666_7e-1 + z * (8.333_329e-3 + z * (-1.983_933_5e-4 + z * 2.718_311_4e-6)));
    let pc = z * (-5.0e-1 + z * (4.166_662_3e-2 + z * (-1.388_676_3e-3 + z * 2.439_044_9e-5)));
    let sh = h + h * ps;
    let ch = 1.0 + pc;
    let l2 = 0.5 * lo * lo;
    let sr = d + (((h * ps - lo * pc) - l2 * sh) + l2 * lo * 0.333_333_34);
    let cr = (ch + lo * sh) - l2 * ch;
    let ss = (1 - (k & 2)) as f32;
    let sc = (1 - ((k + 1) & 2)) as f32;
    if k & 1 != 0 {
        (ss * cr, sc * sr)
    } else {
        (ss * sr, sc * cr)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sincos_matches_libm() {
        let mut worst: f64 = 0.0;
        let mut x = -1000.0f64;
        while x < 1000.0 {
            let (s, c) = sincos(x);
            worst = worst.max((s - libm::sin(x)).abs()).max((c - libm::cos(x)).abs());
            x += 0.000_731;
        }
        assert!(worst < 4e-16, "worst abs error {worst:e}");
        // Out to the libm fallback at |x| = 1e5, where the rest of pi/2 (lo) is largest.
        let mut x = -1.001e5f64;
        while x < 1.001e5 {
            let (s, c) = sincos(x);
            worst = worst.max((s - libm::sin(x)).abs()).max((c - libm::cos(x)).abs());
            x += 0.731_3;
        }
        assert!(worst < 4e-16, "worst abs error {worst:e} for |x| <= 1e5");
        for x in [0.0, -0.0, 1e-300, 1e5, -1e5, 1e5 + 1.0, 1e300, f64::INFINITY] {
            let (s, c) = sincos(x);
            assert!((s - libm::sin(x)).abs() < 4e-16 || (s.is_nan() && libm::sin(x).is_nan()));
            assert!((c - libm::cos(x)).abs() < 4e-16 || (c.is_nan() && libm::cos(x).is_nan()));
        }
        assert!(sincos(f64::NAN).0.is_nan());
    }

    /// Error of `got` in units in the last place of the f32 nearest to `want`.
    fn ulps(got: f32, want: f64) -> f64 {
        let w = want as f32;
        let ulp = (f32::from_bits(w.abs().to_bits() + 1) - w.abs()) as f64;
        (got as f64 - want).abs() / ulp.max(f32::MIN_POSITIVE as f64)
    }

    #[test]
    fn sincosf_within_2_ulp() {
        let mut worst: f64 = 0.0;
        let mut check = |x: f32| {
            let (s, c) = sincosf(x);
            let xd = x as f64;
            let e = ulps(s, libm::sin(xd)).max(ulps(c, libm::cos(xd)));
            worst = worst.max(e);
        };
        // Every 4099th float in [0, 4] (the joint range) and a dense sweep out to the libm fallback.
        let mut b = 0u32;
        while f32::from_bits(b) <= 4.0 {
            check(f32::from_bits(b));
            check(-f32::from_bits(b));
            b += 4099;
        }
        let mut x = -200.0f32;
        while x < 200.0 {
            check(x);
            x += 0.000_37;
        }
        // Near multiples of pi/2, where the reduction cancels.
        for k in -64i32..=64 {
            let m = k as f64 * core::f64::consts::FRAC_PI_2;
            let x = m as f32;
            for d in -64i32..=64 {
                check(f32::from_bits((x.to_bits() as i32 + d) as u32));
            }
        }
        assert!(worst <= 2.0, "sincosf: worst error {worst:.3} ulp");
        assert!(sincosf(f32::NAN).0.is_nan() && sincosf(f32::INFINITY).1.is_nan());
        assert_eq!(sincosf(1e6), libm::sincosf(1e6));
    }
}
