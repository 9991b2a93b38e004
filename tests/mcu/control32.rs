//! f32 controllers against f64 along one trajectory (shared by tests/f32.rs and tests/mcu.rs).
//!
//! * [`f64_closed_loop`] runs the seed experiment (sagittarius, 5 s at 1 kHz, the seed's reference
//!   and disturbance, plant: the committed f64 forward dynamics, RK4 with 4 substeps, zero-order
//!   hold) with one law stepped in f64 by [`PlanStep`]: the law's traced kernel through the
//!   interpreter and its step plan's bookkeeping (the same kernel both back ends print). Every
//!   sample records the inputs, the controller state before the step and the f64 torque.
//! * [`trajectory_file`] writes that record rounded to f32 (bit patterns in hex), for a harness
//!   that steps the generated f32 controller either with its state **injected** from the f64 run
//!   before every step (then each step's outputs are compared with the f64 kernel at the same
//!   rounded inputs, within the running error bound of [`super::f32_bound`]), or **free** (its
//!   own f32 state, along the same measured trajectory: the accumulated difference is reported).
//! * [`c_harness`] and [`rust_harness`] print those harnesses from the law's step plan.

use armgen::control::plan::{FieldType, Signal, Sink, Source};
use armgen::control::Law;

/// Seed experiment length (s).
pub const SEED_T: f64 = 5.0;

/// The state of a law's step plan, in f64: joint fields (empty for flags), flags, ramps.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanState {
    /// Per field of the plan: its DOF values (empty for a flag).
    pub joints: Vec<Vec<f64>>,
    /// Per field of the plan: its flag value (false for joint fields).
    pub flags: Vec<bool>,
    /// ρ^t of every gain ramp.
    pub ramp: Vec<f64>,
}

/// A law stepped in f64 through its interpreted kernel and its plan (finite inputs only).
pub struct PlanStep<'a> {
    /// The law.
    pub law: &'a Law,
    /// Its state.
    pub state: PlanState,
}

impl<'a> PlanStep<'a> {
    /// The state of `init`.
    pub fn new(law: &'a Law, n: usize) -> PlanStep<'a> {
        let plan = &law.step;
        PlanStep {
            law,
            state: PlanState {
                joints: plan
                    .fields
                    .iter()
                    .map(|f| if f.ty == FieldType::Joints { vec![0.0; n] } else { vec![] })
                    .collect(),
                flags: vec![false; plan.fields.len()],
                ramp: vec![1.0; plan.ramps.len()],
            },
        }
    }

    /// The kernel's inputs for `signals` (q, q̇, q_ref, q̇_ref, q̈_ref) and `state`.
    pub fn inputs(law: &Law, state: &PlanState, signals: &[Vec<f64>; 5]) -> Vec<Vec<f64>> {
        law.step
            .inputs
            .iter()
            .map(|s| match *s {
                Source::Signal(sig) => signals[Signal::ALL.iter().position(|x| *x == sig).unwrap()].clone(),
                Source::Ramps => state.ramp.clone(),
                Source::Params => panic!("{}: the MCU harness runs folded kernels (no θ input)", law.kind.id()),
                Source::Field(id) => match law.step.field(id).ty {
                    FieldType::Joints => state.joints[id.0].clone(),
                    FieldType::Flag => vec![if state.flags[id.0] { 1.0 } else { 0.0 }],
                },
            })
            .collect()
    }

    /// One accepted step: returns the kernel outputs (the command is [`Sink::Command`]'s).
    pub fn step(&mut self, signals: &[Vec<f64>; 5]) -> Vec<Vec<f64>> {
        let plan = &self.law.step;
        let inputs = Self::inputs(self.law, &self.state, signals);
        let refs: Vec<&[f64]> = inputs.iter().map(Vec::as_slice).collect();
        let out = self.law.kernel.run(&refs);
        assert!(out.iter().flatten().all(|x| x.is_finite()), "{}: non-finite kernel output", self.law.kind.id());
        for (sink, v) in plan.outputs.iter().zip(&out) {
            if let Sink::Commit { field, .. } = *sink {
                self.state.joints[field.0] = v.clone();
            }
        }
        for &(id, v) in &plan.on_commit {
            self.state.flags[id.0] = v;
        }
        for (r, slot) in self.state.ramp.iter_mut().zip(&plan.ramps) {
            *r *= slot.rate;
        }
        out
    }

    /// The command among the kernel outputs.
    pub fn command<'o>(&self, out: &'o [Vec<f64>]) -> &'o [f64] {
        &out[self.law.step.output(Sink::Command).expect("every law outputs a command")]
    }
}

/// One sample of the f64 closed loop.
#[derive(Clone, Debug)]
pub struct Sample {
    /// q, q̇, q_ref, q̇_ref, q̈_ref.
    pub signals: [Vec<f64>; 5],
    /// The controller state before the step.
    pub state: PlanState,
    /// The f64 command.
    pub tau: Vec<f64>,
}

/// The seed experiment in f64 with `law` ([`PlanStep`]); stops early if the plant leaves
/// |x| < 1e6 (returns the samples up to there).
pub fn f64_closed_loop(law: &Law, dt: f64) -> Vec<Sample> {
    let mut ctl = PlanStep::new(law, 6);
    let mut q: [f64; 6] = [0.2, -2.0, -1.5, 2.5, 3.0, -1.0];
    let mut qd = [0.0f64; 6];
    let steps = (SEED_T / dt).round() as usize;
    let mut out = Vec::with_capacity(steps);
    for k in 0..steps {
        let t = k as f64 * dt;
        let [r, rd, rdd] = armgen_tests::seed::reference(t);
        if !q.iter().chain(&qd).all(|x| x.is_finite() && x.abs() < 1e6) {
            break;
        }
        let signals = [q.to_vec(), qd.to_vec(), r.to_vec(), rd.to_vec(), rdd.to_vec()];
        let state = ctl.state.clone();
        let kout = ctl.step(&signals);
        let tau: [f64; 6] = ctl.command(&kout).try_into().unwrap();
        out.push(Sample { signals, state, tau: tau.to_vec() });
        armgen_tests::seed::plant_sample(t, dt, &tau, &mut q, &mut qd);
    }
    out
}

/// `v` rounded to f32 and back.
pub fn round(v: &[f64]) -> Vec<f64> {
    v.iter().map(|&x| x as f32 as f64).collect()
}

/// The state rounded to f32 (what the injected f32 controller holds).
pub fn round_state(s: &PlanState) -> PlanState {
    PlanState { joints: s.joints.iter().map(|v| round(v)).collect(), flags: s.flags.clone(), ramp: round(&s.ramp) }
}

/// The trajectory as the harnesses read it: the sample count, then per sample the five signals,
/// the joint fields in plan order, the flags (0/1) in plan order and the ramps, every real as
/// the hex bit pattern of its f32.
pub fn trajectory_file(law: &Law, samples: &[Sample]) -> String {
    use std::fmt::Write as _;
    let mut s = format!("{}\n", samples.len());
    let hex = |s: &mut String, v: f64| {
        let _ = write!(s, " {:08x}", (v as f32).to_bits());
    };
    for smp in samples {
        for v in smp.signals.iter().flatten() {
            hex(&mut s, *v);
        }
        for (f, id) in law.step.joint_fields().map(|(id, f)| (f, id)) {
            let _ = f;
            for v in &smp.state.joints[id.0] {
                hex(&mut s, *v);
            }
        }
        for (id, _) in law.step.flags() {
            s += if smp.state.flags[id.0] { " 1" } else { " 0" };
        }
        for v in &smp.state.ramp {
            hex(&mut s, *v);
        }
        s.push('\n');
    }
    s
}

/// One line of a harness's output: status, the command, the committed joint fields (plan order).
#[derive(Clone, Debug)]
pub struct Printed {
    /// Step status.
    pub status: u32,
    /// The command.
    pub tau: Vec<f64>,
    /// Per joint field of the plan, its value after the step.
    pub fields: Vec<Vec<f64>>,
}

/// Parses a harness's output (`n` joints).
pub fn parse(law: &Law, text: &str, n: usize) -> Vec<Printed> {
    let joint_fields = law.step.joint_fields().count();
    text.lines()
        .map(|l| {
            let w: Vec<&str> = l.split_whitespace().collect();
            assert_eq!(w.len(), 1 + n * (1 + joint_fields), "harness line: {l}");
            let x: Vec<f64> =
                w[1..].iter().map(|s| f32::from_bits(u32::from_str_radix(s, 16).unwrap()) as f64).collect();
            Printed {
                status: w[0].parse().unwrap(),
                tau: x[..n].to_vec(),
                fields: (0..joint_fields).map(|k| x[n * (1 + k)..n * (2 + k)].to_vec()).collect(),
            }
        })
        .collect()
}

/// A C program that steps `<name>_<law>` over a trajectory file: `harness inject|free FILE`.
pub fn c_harness(law: &Law, name: &str, n: usize) -> String {
    let id = law.kind.id();
    let plan = &law.step;
    let mut s = format!(
        "#include <stdio.h>\n#include <stdlib.h>\n#include <string.h>\n#include \"{name}_control.h\"\n\n\
         static float rd(FILE *f)\n{{\n    unsigned u;\n    float x;\n    if (fscanf(f, \"%x\", &u) != 1) {{\n        exit(2);\n    }}\n    \
         memcpy(&x, &u, sizeof x);\n    return x;\n}}\n\nstatic void wr(float x)\n{{\n    unsigned u;\n    memcpy(&u, &x, sizeof u);\n    \
         printf(\" %08x\", u);\n}}\n\nint main(int argc, char **argv)\n{{\n    {name}_{id}_state s;\n    int steps, k, i, inject;\n    \
         FILE *f;\n    if (argc != 3) {{\n        return 2;\n    }}\n    inject = argv[1][0] == 'i';\n    (void)inject;\n    f = fopen(argv[2], \"r\");\n    \
         if (!f || fscanf(f, \"%d\", &steps) != 1) {{\n        return 2;\n    }}\n    {name}_{id}_init(&s);\n    for (k = 0; k < steps; ++k) {{\n        \
         float sig[5][{n}], tau[{n}], dh[{n}];\n        uint32_t st;\n        for (i = 0; i < 5 * {n}; ++i) {{\n            sig[i / {n}][i % {n}] = rd(f);\n        }}\n"
    );
    for (_, fl) in plan.joint_fields() {
        s += &format!("        for (i = 0; i < {n}; ++i) {{\n            float v = rd(f);\n            if (inject) {{\n                s.{}[i] = v;\n            }}\n        }}\n", fl.name);
    }
    for (_, fl) in plan.flags() {
        s += &format!(
            "        {{\n            int v;\n            if (fscanf(f, \"%d\", &v) != 1) {{\n                return 2;\n            }}\n            if (inject) {{\n                s.{} = (unsigned char)v;\n            }}\n        }}\n",
            fl.name
        );
    }
    for j in 0..plan.ramps.len() {
        s += &format!("        {{\n            float v = rd(f);\n            if (inject) {{\n                s.ramp[{j}] = v;\n            }}\n        }}\n");
    }
    let dh = if plan.estimate.is_some() { ", dh" } else { "" };
    s += &format!(
        "        (void)dh;\n        st = {name}_{id}_step(&s, sig[0], sig[1], sig[2], sig[3], sig[4], tau{dh});\n        printf(\"%u\", (unsigned)st);\n        \
         for (i = 0; i < {n}; ++i) {{\n            wr(tau[i]);\n        }}\n"
    );
    for (_, fl) in plan.joint_fields() {
        s += &format!("        for (i = 0; i < {n}; ++i) {{\n            wr(s.{}[i]);\n        }}\n", fl.name);
    }
    s += "        printf(\"\\n\");\n    }\n    fclose(f);\n    return 0;\n}\n";
    s
}

/// A Rust program (to be compiled with `rustc` against the runtime) that does what
/// [`c_harness`] does, for every law of `laws`, with the generated Rust module `<name>_control`
/// included from `path`: `harness <law> inject|free FILE`.
pub fn rust_harness(laws: &[Law], name: &str, path: &std::path::Path, n: usize) -> String {
    let mut s = format!(
        "#![deny(warnings)]\n#![allow(dead_code)]\ninclude!({path:?});\n\
         fn main() {{\n    let args: Vec<String> = std::env::args().collect();\n    \
         let inject = args[2].starts_with('i');\n    let text = std::fs::read_to_string(&args[3]).unwrap();\n    \
         let out = match args[1].as_str() {{\n"
    );
    for law in laws {
        let id = law.kind.id();
        s += &format!("        \"{id}\" => run_{id}(inject, &text),\n");
    }
    s += "        other => panic!(\"unknown law {other}\"),\n    };\n    print!(\"{out}\");\n}\n";
    for law in laws {
        s += &rust_law(law, name, n);
    }
    s
}

fn rust_law(law: &Law, name: &str, n: usize) -> String {
    let id = law.kind.id();
    let plan = &law.step;
    let mut s = format!(
        "\nfn run_{id}(inject: bool, text: &str) -> String {{\n    use {name}_control::{id} as l;\n    let _ = inject;\n    let mut w = text.split_whitespace();\n    \
         let steps: usize = w.next().unwrap().parse().unwrap();\n    \
         let mut rd = move || f32::from_bits(u32::from_str_radix(w.next().unwrap(), 16).unwrap());\n    \
         let mut s = l::init();\n    let mut out = String::new();\n    for _ in 0..steps {{\n        \
         let sig: [[f32; {n}]; 5] = core::array::from_fn(|_| core::array::from_fn(|_| rd()));\n"
    );
    for (_, fl) in plan.joint_fields() {
        s += &format!("        let v: [f32; {n}] = core::array::from_fn(|_| rd());\n        if inject {{\n            s.{} = v;\n        }}\n", fl.name);
    }
    // Flags are written as 0/1, which read as hex give the bit patterns 0 and 1.
    for (_, fl) in plan.flags() {
        s += &format!(
            "        let v = rd().to_bits();\n        if inject {{\n            s.{} = v != 0;\n        }}\n",
            fl.name
        );
    }
    for j in 0..plan.ramps.len() {
        s += &format!("        let v = rd();\n        if inject {{\n            s.ramp[{j}] = v;\n        }}\n");
    }
    let dh = if plan.estimate.is_some() { format!(", &mut [0.0; {n}]") } else { String::new() };
    s += &format!(
        "        let mut tau = [0.0f32; {n}];\n        let st = l::step(&mut s, &sig[0], &sig[1], &sig[2], &sig[3], &sig[4], &mut tau{dh});\n        \
         out += &st.0.to_string();\n        for v in tau {{\n            out += &format!(\" {{:08x}}\", v.to_bits());\n        }}\n"
    );
    for (_, fl) in plan.joint_fields() {
        s += &format!(
            "        for v in s.{} {{\n            out += &format!(\" {{:08x}}\", v.to_bits());\n        }}\n",
            fl.name
        );
    }
    s += "        out.push('\\n');\n    }\n    out\n}\n";
    s
}
