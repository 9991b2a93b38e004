//! The f32 error bound of a generated function on one state: running error analysis of the
//! scheduled program (shared by tests/f32.rs and tests/mcu.rs).
//!
//! Each generated function is a fixed straight-line program (the schedule both back ends print).
//! Running error analysis (Wilkinson; Higham, *Accuracy and Stability of Numerical Algorithms*,
//! 2nd ed., §3.3) walks that program once in f64 and carries, for every temporary, its value v and
//! a bound E on |fl32(v) − v|, with u = 2⁻²⁴ (f32 unit roundoff, round to nearest):
//!
//! | statement | E |
//! |---|---|
//! | input element | 0 (the states are drawn, then rounded to f32: the same inputs go to both sides) |
//! | literal c | \|fl32(c) − c\| (exact) |
//! | a ± b | (Ea + Eb)(1 + u) + u\|v\| |
//! | a · b | (\|b\| Ea + \|a\| Eb + Ea Eb)(1 + u) + u\|v\| |
//! | a / b | (Ea + \|v\| Eb) / (\|b\| − Eb) (1 + u) + u\|v\| |
//! | −a | Ea |
//! | sin a, cos a | Ea + 2 ulp = Ea + 4u\|v\| (the generated `sincosf` helper, C and Rust alike: within 2 ulp, `armgen_runtime::math` tests; libm's sinf/cosf: within 1 ulp) |
//! | √a | Ea / (√a + √(a − Ea)) (1 + u) + u\|v\| |
//! | min, max | max(Ea, Eb) |
//!
//! The propagated terms are exact bounds of the perturbed operation (|x̂ ∘ ŷ − x ∘ y|), the
//! rounding of the result is u |x̂ ∘ ŷ| ≤ u |v| + u (propagated): so E bounds the f32 result's
//! error without assuming anything about cancellation — it *is* the condition of the program on
//! that state. It is large exactly where the computation is ill-conditioned: the forward dynamics'
//! divisions by the LᵀDL pivots amplify Eb by |v| / |b|. A fused multiply–add (the Cortex-M4F
//! compiler contracts `a * b + c`) rounds once instead of twice, so E bounds it too.
//!

use armgen::ir::schedule::{Function, Op, Operand};

/// f32 unit roundoff 2⁻²⁴.
pub const U: f64 = f32::EPSILON as f64 / 2.0;

/// The values of `f`'s outputs and their error bounds, evaluated in f64 on `inputs`.
pub fn running_error(f: &Function, inputs: &[&[f64]]) -> (Vec<f64>, Vec<f64>) {
    let mut val = vec![0.0f64; f.temps.len()];
    let mut err = vec![0.0f64; f.temps.len()];
    let get = |o: Operand, val: &[f64], err: &[f64]| -> (f64, f64) {
        match o {
            Operand::Temp(k) => (val[k], err[k]),
            Operand::Input { arg, index } => (inputs[arg][index], 0.0),
            Operand::Const(c) => (c, ((c as f32) as f64 - c).abs()),
        }
    };
    for s in &f.body {
        let [a, b] = s.op.operands();
        let (va, ea) = get(a.unwrap(), &val, &err);
        let (vb, eb) = b.map_or((0.0, 0.0), |b| get(b, &val, &err));
        let grow = 1.0 + U;
        let (v, e) = match s.op {
            Op::Add(..) => {
                let v = va + vb;
                (v, (ea + eb) * grow + U * v.abs())
            }
            Op::Sub(..) => {
                let v = va - vb;
                (v, (ea + eb) * grow + U * v.abs())
            }
            Op::Mul(..) => {
                let v = va * vb;
                (v, (vb.abs() * ea + va.abs() * eb + ea * eb) * grow + U * v.abs())
            }
            Op::Div(..) => {
                let v = va / vb;
                let den = vb.abs() - eb;
                let prop = if den > 0.0 { (ea + v.abs() * eb) / den } else { f64::INFINITY };
                (v, prop * grow + U * v.abs())
            }
            Op::Neg(_) => (-va, ea),
            Op::Sin(_) | Op::SinCos(_) => {
                let v = va.sin();
                (v, ea + 4.0 * U * v.abs())
            }
            Op::Cos(_) | Op::CosPaired(_) => {
                let v = va.cos();
                (v, ea + 4.0 * U * v.abs())
            }
            // |d tanh| = 1 − tanh² ≤ 1; libm's tanhf is within a few ulp.
            Op::Tanh(_) => {
                let v = va.tanh();
                (v, ea * (1.0 - v * v).max(0.0) + 4.0 * U * v.abs())
            }
            Op::Sqrt(_) => {
                let v = va.sqrt();
                let prop = ea / (v + (va - ea).max(0.0).sqrt());
                (v, prop * grow + U * v)
            }
            Op::Min(..) => (va.min(vb), ea.max(eb)),
            Op::Max(..) => (va.max(vb), ea.max(eb)),
        };
        val[s.temp] = v;
        err[s.temp] = e;
    }
    let n: usize = f.outputs.iter().map(|p| p.shape.len()).sum();
    let offset: Vec<usize> = f
        .outputs
        .iter()
        .scan(0, |acc, p| {
            let o = *acc;
            *acc += p.shape.len();
            Some(o)
        })
        .collect();
    let (mut v, mut e) = (vec![f64::NAN; n], vec![f64::NAN; n]);
    for st in &f.stores {
        let (x, ex) = get(st.value, &val, &err);
        v[offset[st.param] + st.index] = x;
        e[offset[st.param] + st.index] = ex;
    }
    (v, e)
}
