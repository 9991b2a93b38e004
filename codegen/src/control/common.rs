//! The bottom of the controller stack: what every law and every check shares. Spec errors
//! that name the file and the key ([`Ctx`]), one spec table read with its positions
//! ([`SpecText::section`]), gain ramps, the law-independent part of a design ([`Base`]: dt, B, B⁻¹,
//! limits, safe torque) and the numeric helpers of the design checks (eigenvalues, the
//! zero-order hold, NaN-safe extrema, state sampling). It imports nothing else of
//! [`crate::control`] but the eigenvalue solver.

use crate::error::{Error, Result};
use crate::model::{Model, Motion};
use armgen_runtime::compare::{max_of, min_of, nan_max};
use nalgebra::{Complex, DMatrix, DVector};
use rand::{Rng, SeedableRng};
use serde::de::{DeserializeOwned, DeserializeSeed, IgnoredAny, MapAccess, Visitor};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Joint speed assumed where the robot file gives none (rad/s for revolute, m/s for prismatic
/// joints): the observer's stability check and the margins' operating points.
pub const DEFAULT_SPEED: f64 = std::f64::consts::TAU;
/// Largest delay (samples) the margin search covers.
pub const MAX_DELAY: usize = 10;
/// Largest magnitude of a finite number in a controller spec (gains, eigenvalues, matrix
/// entries, ramp coefficients, limits other than `inf`): squares and products of such numbers,
/// and the sampled loop's matrices built from them, stay far from overflow, and a value beyond
/// it is refused with the key that holds it (docs/controllers.md, "Controller spec").
pub const SPEC_MAX: f64 = 1e9;
/// Longest sample period `dt` (s) a controller spec may give.
pub const MAX_DT: f64 = 1.0;

/// A number for messages: plain when moderate, else in exponent form (never 300 digits).
pub(crate) fn fmt_num(x: f64) -> String {
    if x == 0.0 || !x.is_finite() || (1e-4..1e6).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// Fails unless |x| <= [`SPEC_MAX`] (x finite), naming `key` and `what` (e.g. "entry 2").
fn in_range(cx: &Ctx<'_>, key: &str, what: &str, x: f64) -> Result<()> {
    if x.is_finite() && x.abs() <= SPEC_MAX {
        return Ok(());
    }
    Err(cx.err(
        key,
        format!(
            "{what} is {}, outside the range |x| <= {SPEC_MAX:e} of a controller spec's numbers (beyond it the \
             design's products and the sampled loop overflow)",
            fmt_num(x)
        ),
        format!("give a value of magnitude at most {SPEC_MAX:e} in SI units (N m/rad, 1/s, s)"),
    ))
}

/// Where the torque limits come from.
#[derive(Clone, Debug, PartialEq)]
pub enum TorqueLimits {
    /// The robot file's `<limit effort>` of every joint.
    Robot,
    /// No saturation.
    Off,
    /// One limit per joint (`f64::INFINITY`: none).
    Given(Vec<f64>),
}

/// The command when the law cannot be evaluated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SafeTorque {
    /// Zero.
    Zero,
    /// Gravity compensation at the last finite measured q.
    Gravity,
}

/// The law-independent part of a design: what the step does around every law.
#[derive(Clone, Debug)]
pub struct Base {
    /// The spec file (`None`: the built-in default).
    pub spec: Option<PathBuf>,
    /// DOF.
    pub dof: usize,
    /// Sample period (s).
    pub dt: f64,
    /// B (`None`: identity).
    pub input_matrix: Option<DMatrix<f64>>,
    /// B⁻¹ (`None`: identity).
    pub input_matrix_inv: Option<DMatrix<f64>>,
    /// Command limit per joint (`f64::INFINITY`: none).
    pub limits: Vec<f64>,
    /// Safe torque policy.
    pub safe_torque: SafeTorque,
}

impl Base {
    /// The reference implementation's settings of this design.
    pub fn reference_common(&self) -> armgen_runtime::reference::control::Common {
        use armgen_runtime::reference::control as rc;
        rc::Common {
            dt: self.dt,
            input_matrix: self.input_matrix.clone().unwrap_or_else(|| DMatrix::identity(self.dof, self.dof)),
            limits: self.limits.clone(),
            safe: match self.safe_torque {
                SafeTorque::Zero => rc::SafeTorque::Zero,
                SafeTorque::Gravity => rc::SafeTorque::Gravity,
            },
        }
    }
}

/// A spec file's text, for reading one table of it at a time ([`SpecText::section`]).
pub struct SpecText<'a> {
    /// The text.
    pub text: &'a str,
    /// Error context (the file).
    pub cx: Ctx<'a>,
}

impl SpecText<'_> {
    /// Table `key` of the spec, deserialized from the text so that an error (an unknown or
    /// missing key, a wrong type) keeps its line and column; `None` when the spec has no such
    /// table.
    pub fn section<T: DeserializeOwned>(&self, key: &str) -> Result<Option<T>> {
        struct Pick<'k, T>(&'k str, std::marker::PhantomData<T>);
        impl<'de, T: DeserializeOwned> Visitor<'de> for Pick<'_, T> {
            type Value = Option<T>;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a table")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> std::result::Result<Option<T>, A::Error> {
                let mut out = None;
                while let Some(k) = map.next_key::<String>()? {
                    if k == self.0 {
                        out = Some(map.next_value::<T>()?);
                    } else {
                        map.next_value::<IgnoredAny>()?;
                    }
                }
                Ok(out)
            }
        }
        impl<'de, T: DeserializeOwned> DeserializeSeed<'de> for Pick<'_, T> {
            type Value = Option<T>;
            fn deserialize<D: serde::Deserializer<'de>>(self, d: D) -> std::result::Result<Option<T>, D::Error> {
                d.deserialize_map(self)
            }
        }
        let de = toml::de::Deserializer::parse(self.text).map_err(|e| toml_error(&e, self.text, self.cx.path))?;
        Pick(key, std::marker::PhantomData).deserialize(de).map_err(|e| toml_error(&e, self.text, self.cx.path))
    }
}

/// A TOML error of a spec file with its position and a `fix:` line: malformed TOML, an unknown
/// or missing key, or a value of the wrong type.
pub(crate) fn toml_error(e: &toml::de::Error, text: &str, path: &Path) -> Error {
    let at = e.span().map(|s| crate::error::Location::of_offset(text, s.start));
    let msg = e.message().trim().to_string();
    let fix = if msg.starts_with("unknown field") {
        "remove the key or correct its spelling (the spec format is documented in \
         urdf/sagittarius.control.toml and the armgen::control::spec docs)"
    } else if msg.starts_with("missing field") {
        "add the key (e.g. dt = 0.001 for the sample period in s)"
    } else {
        "write the value with the type the key needs (a number, a list of numbers, a boolean or a string)"
    };
    Error::robot(path, "controller spec", msg, fix).at(at)
}

/// A gain ramp K(t) = K (a + b (1 − ρ^t)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ramp {
    /// Factor at t = 0.
    pub a: f64,
    /// Added as t → ∞.
    pub b: f64,
    /// ρ per second, in (0, 1].
    pub rho: f64,
}

/// A ramp as written: `{ a = .., b = .., rho = .. }`.
#[derive(Deserialize, Clone, Copy)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawRamp {
    pub(crate) a: f64,
    pub(crate) b: f64,
    pub(crate) rho: f64,
}

/// Builds spec errors that name the file and the key.
pub struct Ctx<'a> {
    /// The spec file.
    pub path: &'a Path,
}

impl Ctx<'_> {
    pub(crate) fn err(&self, key: &str, problem: impl Into<String>, fix: impl Into<String>) -> Error {
        Error::robot(self.path, format!("key `{key}`"), problem, fix)
    }

    pub(crate) fn number(&self, key: &str, v: &toml::Value) -> Result<f64> {
        self.number_named(key, v, "the value")
    }

    /// [`Ctx::number`], naming the value `what` (e.g. "entry 2") in a range error.
    fn number_named(&self, key: &str, v: &toml::Value, what: &str) -> Result<f64> {
        let x = match v {
            toml::Value::Float(f) => *f,
            toml::Value::Integer(i) => *i as f64,
            other => {
                return Err(self.err(key, format!("{other} is not a number"), "write a number, e.g. 1.0"));
            }
        };
        if x.is_nan() {
            return Err(self.err(key, "the value is NaN", "write a finite number"));
        }
        if x.is_finite() {
            in_range(self, key, what, x)?;
        }
        Ok(x)
    }

    /// The spec number `x` of `key` read outside [`Ctx::number`], if within [`SPEC_MAX`] (the one
    /// range check every spec number goes through).
    pub(crate) fn bounded(&self, key: &str, x: f64) -> Result<f64> {
        in_range(self, key, "the value", x).map(|()| x)
    }

    pub(crate) fn list(&self, key: &str, v: &toml::Value) -> Result<Vec<f64>> {
        match v {
            toml::Value::Array(a) => {
                a.iter().enumerate().map(|(i, x)| self.number_named(key, x, &format!("entry {i}"))).collect()
            }
            other => Err(self.err(key, format!("{other} is not a list of numbers"), "write a list, e.g. [1.0, 2.0]")),
        }
    }

    /// A list of `n` finite numbers.
    pub(crate) fn vector(&self, key: &str, v: &[f64], n: usize, what: &str) -> Result<Vec<f64>> {
        if v.len() != n {
            return Err(self.err(
                key,
                format!("has {} entries, but the robot has {what} {n}", v.len()),
                format!("give exactly {n} numbers"),
            ));
        }
        if let Some((i, x)) = v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
            return Err(self.err(key, format!("entry {i} is {x}"), "give finite numbers"));
        }
        for (i, &x) in v.iter().enumerate() {
            in_range(self, key, &format!("entry {i}"), x)?;
        }
        Ok(v.to_vec())
    }

    /// A `rows × cols` matrix written as rows, or (when `diagonal` and square) as the list of its
    /// diagonal. Returns the matrix and whether it was given as a diagonal.
    pub(crate) fn matrix(
        &self,
        key: &str,
        v: &toml::Value,
        rows: usize,
        cols: usize,
        diagonal: bool,
    ) -> Result<(DMatrix<f64>, bool)> {
        let shape = if diagonal && rows == cols {
            format!("a list of the {rows} diagonal entries or {rows} rows of {cols} numbers")
        } else {
            format!("{rows} rows of {cols} numbers, e.g. [[1.0, 0.0], [0.0, 1.0]]")
        };
        let toml::Value::Array(items) = v else {
            return Err(self.err(key, format!("{v} is not a matrix"), format!("write {shape}")));
        };
        let nested = items.iter().any(|x| matches!(x, toml::Value::Array(_)));
        let m = if !nested {
            let d = self.list(key, v)?;
            if !(diagonal && rows == cols) {
                return Err(self.err(key, "is a flat list, but a full matrix is needed", format!("write {shape}")));
            }
            let d = self.vector(key, &d, rows, "DOF")?;
            return Ok((DMatrix::from_diagonal(&nalgebra::DVector::from_vec(d)), true));
        } else {
            if items.len() != rows {
                return Err(self.err(
                    key,
                    format!("has {} rows, {rows} are needed", items.len()),
                    format!("write {shape}"),
                ));
            }
            let mut m = DMatrix::zeros(rows, cols);
            for (i, row) in items.iter().enumerate() {
                let r = self.list(key, row)?;
                if r.len() != cols {
                    return Err(self.err(
                        key,
                        format!("row {i} has {} entries, {cols} are needed", r.len()),
                        format!("write {shape}"),
                    ));
                }
                for (j, x) in r.iter().enumerate() {
                    if !x.is_finite() {
                        return Err(self.err(key, format!("entry [{i}][{j}] is {x}"), "give finite numbers"));
                    }
                    in_range(self, key, &format!("entry [{i}][{j}]"), *x)?;
                    m[(i, j)] = *x;
                }
            }
            m
        };
        Ok((m, false))
    }

    /// A diagonal gain list of `n` nonnegative (or, when `positive`, positive) numbers.
    pub(crate) fn gains(&self, key: &str, v: &toml::Value, n: usize, positive: bool) -> Result<Vec<f64>> {
        let g = self.list(key, v)?;
        let g = self.vector(key, &g, n, "DOF")?;
        if let Some((i, x)) = g.iter().enumerate().find(|(_, &x)| if positive { x <= 0.0 } else { x < 0.0 }) {
            let need = if positive { "> 0" } else { ">= 0" };
            return Err(self.err(
                key,
                format!("entry {i} (joint {i}) is {x}; every gain must be {need} for the closed loop to be stable"),
                format!("give gains {need}"),
            ));
        }
        Ok(g)
    }

    pub(crate) fn ramp(&self, key: &str, r: Option<RawRamp>) -> Result<Option<Ramp>> {
        let Some(r) = r else { return Ok(None) };
        if ![r.a, r.b, r.rho, r.a + r.b].iter().all(|x| x.is_finite()) {
            return Err(self.err(key, "a, b, rho and a + b must be finite", "give finite numbers of moderate size"));
        }
        in_range(self, key, "a", r.a)?;
        in_range(self, key, "b", r.b)?;
        if !(r.rho > 0.0 && r.rho <= 1.0) {
            return Err(self.err(
                key,
                format!("rho = {} is outside (0, 1]: ρ^t would not converge", r.rho),
                "give 0 < rho <= 1 (the ramp K (a + b (1 − ρ^t)) reaches K (a + b) as t grows)",
            ));
        }
        if r.a < 0.0 || r.a + r.b < 0.0 {
            return Err(self.err(
                key,
                format!(
                    "the factor a + b (1 − ρ^t) runs from a = {} to a + b = {}: a gain would turn negative",
                    r.a,
                    r.a + r.b
                ),
                "give a >= 0 and a + b >= 0",
            ));
        }
        Ok(Some(Ramp { a: r.a, b: r.b, rho: r.rho }))
    }
}

/// The ramp of a spec with its per-step factor ρ^dt.
pub fn ramp_design(r: &Option<Ramp>, dt: f64) -> Option<RampDesign> {
    r.map(|ramp| RampDesign { ramp, rate: ramp.rho.powf(dt) })
}

/// A gain ramp with its per-step factor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RampDesign {
    /// The ramp.
    pub ramp: Ramp,
    /// ρ^dt: the state's ρ^t is multiplied by it after every step.
    pub rate: f64,
}

/// Eigenvalues of a real square matrix, sorted by real part, then imaginary part (NaN if the
/// QR iteration fails); see [`super::eig`].
pub fn complex_eigs(m: &DMatrix<f64>) -> Vec<Complex<f64>> {
    super::eig::eigenvalues(m)
}

pub(crate) fn fmt_c(z: Complex<f64>) -> String {
    if z.re.is_nan() || z.im.is_nan() {
        "NaN (the eigenvalue solver did not converge or its input overflowed)".to_string()
    } else if z.im == 0.0 {
        format!("{}", z.re)
    } else {
        format!("{}{:+}i", z.re, z.im)
    }
}

/// Greedy matching of `got` to `want`: the largest |got − want| / max(|want|, 1).
pub(crate) fn match_error(want: &[Complex<f64>], got: &[Complex<f64>]) -> (f64, usize) {
    let mut used = vec![false; got.len()];
    let mut worst = (0.0f64, 0usize);
    for (i, w) in want.iter().enumerate() {
        let mut best = (f64::INFINITY, usize::MAX);
        for (j, g) in got.iter().enumerate() {
            if !used[j] {
                let d = (g - w).norm();
                if d < best.0 {
                    best = (d, j);
                }
            }
        }
        if best.1 == usize::MAX {
            return (f64::INFINITY, i);
        }
        used[best.1] = true;
        let rel = best.0 / w.norm().max(1.0);
        if rel > worst.0 {
            worst = (rel, i);
        }
    }
    worst
}

pub(crate) fn condition(m: &DMatrix<f64>) -> f64 {
    let s = m.clone().singular_values();
    let (lo, hi) = (min_of(s.iter()), max_of(s.iter()));
    if lo == 0.0 {
        f64::INFINITY
    } else {
        hi / lo
    }
}

/// The zero-order-hold discretisation of ë = Ā x_k held over one sample:
/// Φ = [[I + Ā₀ dt²/2, dt I + Ā₁ dt²/2], [Ā₀ dt, I + Ā₁ dt]].
pub fn zoh_matrix(abar: &DMatrix<f64>, dt: f64) -> DMatrix<f64> {
    let n = abar.nrows();
    let mut phi = DMatrix::identity(2 * n, 2 * n);
    for i in 0..n {
        phi[(i, n + i)] += dt;
        for j in 0..2 * n {
            phi[(i, j)] += abar[(i, j)] * dt * dt / 2.0;
            phi[(n + i, j)] += abar[(i, j)] * dt;
        }
    }
    phi
}

/// The closed-loop error matrix `[[0, I], [Ā]]` (2n × 2n).
pub fn closed_loop(abar: &DMatrix<f64>) -> DMatrix<f64> {
    let n = abar.nrows();
    let mut a = DMatrix::zeros(2 * n, 2 * n);
    for i in 0..n {
        a[(i, n + i)] = 1.0;
        for j in 0..2 * n {
            a[(n + i, j)] = abar[(i, j)];
        }
    }
    a
}

/// Random joint positions within the limits (±π where none), deterministic. A revolute joint
/// whose limits span more than a turn is sampled over one turn (the same configurations); a
/// prismatic joint whose limits span more than [`WIDE_SLIDE`] m is sampled over the metre around
/// the point of its range nearest zero (limits like ±1e308 would overflow the sampler).
pub fn sample_positions(model: &Model, count: usize, seed: u64) -> Vec<DVector<f64>> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let range = |motion: Motion, lo: f64, hi: f64| -> (f64, f64) {
        let span = hi - lo;
        match motion {
            Motion::Revolute if span.is_nan() || span > std::f64::consts::TAU => {
                (-std::f64::consts::PI, std::f64::consts::PI)
            }
            Motion::Prismatic if span.is_nan() || span > WIDE_SLIDE => {
                let c = 0.0f64.clamp(lo, hi);
                ((c - 0.5).max(lo), (c + 0.5).min(hi))
            }
            _ => (lo, hi),
        }
    };
    (0..count)
        .map(|_| {
            DVector::from_iterator(
                model.dof(),
                model.bodies.iter().map(|b| match (b.limits.lower, b.limits.upper) {
                    (Some(lo), Some(hi)) if lo < hi => match range(b.motion, lo, hi) {
                        (lo, hi) if lo < hi && (hi - lo).is_finite() => rng.random_range(lo..hi),
                        (lo, _) => lo,
                    },
                    _ => match b.motion {
                        Motion::Revolute => rng.random_range(-std::f64::consts::PI..std::f64::consts::PI),
                        Motion::Prismatic => rng.random_range(-0.5..0.5),
                    },
                }),
            )
        })
        .collect()
}

/// Widest prismatic range (m) [`sample_positions`] samples as given.
pub const WIDE_SLIDE: f64 = 1e3;

/// `a < b`, false when either is NaN (the checks below refuse NaN by asking for the good case).
pub(crate) fn lt(a: f64, b: f64) -> bool {
    a < b
}

/// `a <= b`, false when either is NaN.
pub(crate) fn le(a: f64, b: f64) -> bool {
    a <= b
}

/// The first non-finite literal of `f`.
pub(crate) fn non_finite_constant(f: &crate::ir::schedule::Function) -> Option<f64> {
    use crate::ir::schedule::Operand;
    let ops = f.body.iter().flat_map(|s| s.op.operands().into_iter().flatten()).chain(f.stores.iter().map(|s| s.value));
    ops.filter_map(|o| match o {
        Operand::Const(v) => Some(v),
        _ => None,
    })
    .find(|v| !v.is_finite())
}

/// Largest |λ|; NaN when any eigenvalue is NaN (`f64::max` would drop it), so that a check
/// written `!(radius < 1.0)` fails closed.
pub(crate) fn spectral_radius(m: &DMatrix<f64>) -> f64 {
    radius(&complex_eigs(m))
}

pub(crate) fn radius(eig: &[Complex<f64>]) -> f64 {
    nan_max(0.0, max_of(eig.iter().map(|z| z.norm())))
}

/// A vector with 4 decimals, for messages.
pub(crate) fn short(v: &[f64]) -> String {
    format!("[{}]", v.iter().map(|x| format!("{x:.4}")).collect::<Vec<_>>().join(", "))
}
