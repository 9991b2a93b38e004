//! The generated C on a Cortex-M4F: every bundled robot's f32 dynamics (and its generated
//! controller, where the bundle has one) cross-compiled with `arm-none-eabi-gcc` for
//! `-mcpu=cortex-m4 -mfpu=fpv4-sp-d16 -mfloat-abi=hard -O2`, linked with the harness in
//! `tests/mcu/` and run under `qemu-system-arm -machine mps2-an386` (a Cortex-M4 with FPU), with
//! semihosting for output. Needs arm-none-eabi-gcc, libnewlib-arm-none-eabi and qemu-system-arm
//! (`.ci/apt-packages`), so it is `#[ignore]`d in the default test run and run by
//! `.ci/steps/40-embedded.sh` (`cargo test --release -p armgen-tests --test all -- --ignored mcu::`).
//!
//! Checked, per robot:
//! * every output of the five functions on 16 fixed states equals the f64 reference within the
//!   running error bound of the f32 program ([`f32_bound`]), element by element;
//! * the closed loop (the controller's step, then the f32 plant: forward dynamics and
//!   semi-implicit Euler, LOOP_STEPS samples of a minimum-jerk move with a constant disturbance)
//!   is replayed on the host sample by sample: the controller's torque equals the generated Rust
//!   controller's on the same inputs, the plant's q̈ is within the bound, the integrator is
//!   bit-exact; and the whole run stays close to an all-f64 simulation of the same loop;
//! * the same loop with the **f32** controllers (generated here from the bundle's spec with
//!   `--precision f32`, compiled with the same flags, `-Wdouble-promotion` included): the f32 HOFA
//!   torque stays within [`F32_TORQUE_MAX`] of the host's f64 step on the same measurements
//!   (relative to the torque scale), the loop within [`F32_LOOP_DEV_MAX`] of the all-f64 loop, and
//!   its step costs under 5000 instructions (the target of issue 17; the f64 step is software
//!   double on this FPU);
//! * the image: the generated objects reference only math functions (and, for the controller,
//!   the `memset` GCC emits for zeroing loops); the link pulls only libm and libgcc members (no
//!   libc: it is linked `-nostdlib`), no `malloc`; the call graph of the image (from its
//!   disassembly) has no cycle, so no recursion; every function's stack is static
//!   (`-fstack-usage`).
//!
//! Reported: `.text`/`.data`/`.bss` of the generated objects, stack per function (static from
//! `-fstack-usage` and measured high-water mark including libm callees), instructions per
//! call, and instructions per step of every law in f64 and f32, counted by the emulator (QEMU `-icount shift=7`: each instruction advances virtual time
//! 128 ns, so SysTick at the board's 25 MHz advances 3.2 ticks per instruction).

use crate::f32_bound;

use armgen::back::Precision;
use armgen::ir::schedule::Function;
use armgen_runtime::compare::{max_abs_of, nan_max};
use armgen_runtime::control::Controller;
use armgen_tests::*;
use f32_bound::running_error;
use nalgebra::DVector;
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

const STATES: usize = 16;
const LOOP_STEPS: usize = 300;
/// Minimum-jerk move duration (s).
const LOOP_T: f64 = 0.2;
/// QEMU `-icount` shift: 2^7 ns of virtual time per instruction.
const ICOUNT_SHIFT: u32 = 7;
/// SysTick ticks per instruction: 2^shift ns × 25 MHz (the mps2-an386 CPU clock).
const TICKS_PER_INSN: f64 = (1u64 << ICOUNT_SHIFT) as f64 * 25e6 / 1e9;
/// Error of the f64 reference, relative to each quantity's scale.
const REF_SLACK: f64 = 1e-10;
/// The f32 HOFA step's torque on the MCU against the host's f64 step on the same measurements,
/// relative to the loop's torque scale (the f32 rounding of the controller state accumulates).
const F32_TORQUE_MAX: f64 = 1e-3;
/// The f32-controller loop against the all-f64 loop (rad).
const F32_LOOP_DEV_MAX: f64 = 1e-4;
/// K_o (1/s) of the momentum observer added to the f32 controllers.
const MOMENTUM_GAIN: f64 = 50.0;
/// Steps per law in the per-law instruction count (from the loop's start, along the reference).
const LAW_STEPS: usize = 20;
const NAMES: [&str; 5] = ["mass_matrix", "coriolis_matrix", "gravity", "inverse_dynamics", "forward_dynamics"];

/// The deployment flags of the issue, plus sections per function (size per function, dead code
/// removed at link) and stack usage files.
const CFLAGS: [&str; 13] = [
    "-mcpu=cortex-m4",
    "-mthumb",
    "-mfpu=fpv4-sp-d16",
    "-mfloat-abi=hard",
    "-O2",
    "-Wall",
    "-Wextra",
    "-Werror",
    "-Wdouble-promotion",
    "-ffunction-sections",
    "-fdata-sections",
    "-fstack-usage",
    "-fno-common",
];

fn run(cmd: &mut Command) -> String {
    let out = cmd.output().unwrap_or_else(|e| panic!("cannot run {cmd:?}: {e} (install .ci/apt-packages)"));
    assert!(
        out.status.success(),
        "{cmd:?} failed:\n{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn gcc(dir: &Path) -> Command {
    let mut c = Command::new("arm-none-eabi-gcc");
    c.current_dir(dir).args(CFLAGS);
    c
}

/// `v` as a C float literal that parses back to exactly `v` (Rust prints the shortest decimal
/// that round-trips; GCC rounds decimal literals correctly).
fn c_float(v: f32) -> String {
    assert!(v.is_finite());
    format!("{v:?}f")
}

fn c_array(name: &str, rows: &[Vec<f32>]) -> String {
    let mut s = format!("static const float {name}[{}][DOF] = {{\n", rows.len());
    for r in rows {
        let items: Vec<String> = r.iter().map(|&v| c_float(v)).collect();
        let _ = writeln!(s, "    {{ {} }},", items.join(", "));
    }
    s + "};\n"
}

fn c_vector(name: &str, v: &[f32]) -> String {
    let items: Vec<String> = v.iter().map(|&v| c_float(v)).collect();
    format!("static const float {name}[DOF] = {{ {} }};\n", items.join(", "))
}

fn f32s(v: &[f64]) -> Vec<f32> {
    v.iter().map(|&x| x as f32).collect()
}

fn f64s(v: &[f32]) -> Vec<f64> {
    v.iter().map(|&x| x as f64).collect()
}

/// The fixed inputs of one robot: states (f32), and the closed loop's start, move and disturbance.
struct Inputs {
    q: Vec<Vec<f32>>,
    qd: Vec<Vec<f32>>,
    qdd: Vec<Vec<f32>>,
    tau: Vec<Vec<f32>>,
    loop_q0: Vec<f32>,
    loop_qa: Vec<f32>,
    loop_qb: Vec<f32>,
    loop_dist: Vec<f32>,
    /// The controller's input matrix B (plant torque B u + d), row-major.
    loop_b: Vec<f64>,
    dt: f64,
}

fn inputs(e: &Entry, reference: &armgen_runtime::reference::Model, dt: f64, loop_b: Vec<f64>) -> Inputs {
    let mut states = States::new(e, 4242);
    let (mut q, mut qd, mut qdd, mut tau) = (vec![], vec![], vec![], vec![]);
    for _ in 0..STATES {
        let (a, b, c) = states.sample();
        let (a, b, c) = (f32s(&a), f32s(&b), f32s(&c));
        let t = reference.inverse_dynamics(
            &DVector::from_vec(f64s(&a)),
            &DVector::from_vec(f64s(&b)),
            &DVector::from_vec(f64s(&c)),
        );
        tau.push(f32s(t.as_slice()));
        q.push(a);
        qd.push(b);
        qdd.push(c);
    }
    let n = reference.dof();
    let sign = |i: usize| if i.is_multiple_of(2) { 1.0f32 } else { -1.0 };
    // planar2 swings in the vertical plane with torque limits below its horizontal gravity
    // torque: move it about the hanging pose.
    let start = |i: usize| if e.name == "planar2" && i == 0 { -std::f32::consts::FRAC_PI_2 } else { 0.1 * sign(i) };
    let loop_qa: Vec<f32> = (0..n).map(start).collect();
    let loop_qb: Vec<f32> = (0..n).map(|i| loop_qa[i] + 0.3 * sign(i + 1)).collect();
    let loop_q0: Vec<f32> = (0..n).map(|i| loop_qa[i] + 0.02).collect();
    let loop_dist: Vec<f32> = (0..n).map(|i| 0.5 * sign(i) / (1 + i) as f32).collect();
    Inputs { q, qd, qdd, tau, loop_q0, loop_qa, loop_qb, loop_dist, loop_b, dt }
}

fn inputs_h(inp: &Inputs) -> String {
    let mut s = String::from("/* Written by tests/mcu.rs: the fixed inputs of the harness. */\n");
    let _ = writeln!(s, "#define N_STATES {STATES}");
    s += &c_array("in_q", &inp.q);
    s += &c_array("in_qd", &inp.qd);
    s += &c_array("in_qdd", &inp.qdd);
    s += &c_array("in_tau", &inp.tau);
    let _ = writeln!(s, "#define LOOP_STEPS {LOOP_STEPS}");
    let _ = writeln!(s, "#define LOOP_DT {:?}", inp.dt);
    let _ = writeln!(s, "#define LOOP_DT_F {}", c_float(inp.dt as f32));
    let _ = writeln!(s, "#define LOOP_T {LOOP_T:?}");
    s += &c_vector("loop_q0", &inp.loop_q0);
    s += &c_vector("loop_qa", &inp.loop_qa);
    s += &c_vector("loop_qb", &inp.loop_qb);
    s += &c_vector("loop_dist", &inp.loop_dist);
    let n = inp.loop_q0.len();
    let rows: Vec<String> = inp
        .loop_b
        .chunks(n)
        .map(|r| format!("{{ {} }}", r.iter().map(|v| format!("{v:?}")).collect::<Vec<_>>().join(", ")))
        .collect();
    let _ = writeln!(s, "static const double loop_b[DOF][DOF] = {{ {} }};", rows.join(", "));
    s
}

/// The controller spec of a bundled robot (generated/bundled.toml's `controller` key).
fn controller_spec(name: &str) -> Option<PathBuf> {
    #[derive(serde::Deserialize)]
    struct Robot {
        name: String,
        controller: Option<String>,
    }
    #[derive(serde::Deserialize)]
    struct Manifest {
        robot: Vec<Robot>,
    }
    let text = std::fs::read_to_string(root().join("generated/bundled.toml")).unwrap();
    let m: Manifest = toml::from_str(&text).unwrap();
    m.robot.into_iter().find(|r| r.name == name).and_then(|r| r.controller).map(|c| root().join(c))
}

/// The input matrix B of the controller design (identity when the spec has none), row-major.
fn input_matrix(e: &Entry, n: usize) -> Vec<f64> {
    let identity = (0..n * n).map(|k| if k / n == k % n { 1.0 } else { 0.0 }).collect();
    let Some(spec) = controller_spec(&e.name) else { return identity };
    let mut gen = armgen::Config::from_description(description(e));
    gen.langs(&[armgen::Lang::C, armgen::Lang::Rust]);
    gen.controller(&spec);
    match &gen.controller_design().unwrap().unwrap().input_matrix {
        Some(b) => b.transpose().as_slice().to_vec(),
        None => identity,
    }
}

/// Sizes (text, data, bss) of an object file.
fn size(dir: &Path, obj: &str) -> [u64; 3] {
    let out = run(Command::new("arm-none-eabi-size").current_dir(dir).arg(obj));
    let line = out.lines().nth(1).expect("arm-none-eabi-size prints a table");
    let v: Vec<u64> = line.split_whitespace().take(3).map(|x| x.parse().unwrap()).collect();
    [v[0], v[1], v[2]]
}

/// `function -> bytes` from a `-fstack-usage` file; every entry must be `static`.
fn stack_usage(path: &Path) -> BTreeMap<String, u64> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut m = BTreeMap::new();
    for line in text.lines() {
        let f: Vec<&str> = line.split('\t').collect();
        let name = f[0].rsplit(':').next().unwrap().to_string();
        assert_eq!(f[2], "static", "{}: {name} has a {} stack frame (VLA or alloca)", path.display(), f[2]);
        m.insert(name, f[1].parse().unwrap());
    }
    m
}

/// Direct call graph of the linked image from its disassembly: function → callees (`bl` and
/// branches leaving the function, i.e. tail calls). Also returns the functions with indirect
/// calls (`blx rN`).
fn call_graph(dir: &Path, elf: &str) -> (BTreeMap<String, BTreeSet<String>>, BTreeSet<String>) {
    let dis = run(Command::new("arm-none-eabi-objdump").current_dir(dir).args(["-d", "--no-show-raw-insn", elf]));
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let mut indirect = BTreeSet::new();
    let mut current = String::new();
    for line in dis.lines() {
        // "00000120 <name>:" starts a function.
        if let Some(rest) = line.strip_suffix(">:") {
            if let Some(i) = rest.find(" <") {
                current = rest[i + 2..].to_string();
                graph.entry(current.clone()).or_default();
                continue;
            }
        }
        let mut parts = line.split('\t').map(str::trim).filter(|s| !s.is_empty());
        let (_addr, Some(mnemonic), Some(operand)) = (parts.next(), parts.next(), parts.next()) else { continue };
        let m = mnemonic.split('.').next().unwrap_or(mnemonic);
        let is_branch = m == "bl" || m == "b" || m.starts_with('b') && m.len() == 3 && m != "bic" && m != "blx";
        if m == "blx" && !operand.contains('<') {
            indirect.insert(current.clone());
        }
        if is_branch || m == "blx" {
            if let (Some(a), Some(b)) = (operand.find('<'), operand.find('>')) {
                let target = &operand[a + 1..b];
                let target = target.split('+').next().unwrap_or(target);
                if target != current {
                    graph.entry(current.clone()).or_default().insert(target.to_string());
                } else if m == "bl" {
                    // A call (not a loop branch) to itself.
                    graph.entry(current.clone()).or_default().insert(current.clone());
                }
            }
        }
    }
    (graph, indirect)
}

/// A cycle in the call graph, if any (depth-first search, iterative).
fn find_cycle(graph: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    #[derive(Clone, Copy, PartialEq)]
    enum Mark {
        New,
        Open,
        Done,
    }
    let mut mark: BTreeMap<&str, Mark> = graph.keys().map(|k| (k.as_str(), Mark::New)).collect();
    for root in graph.keys() {
        if mark[root.as_str()] != Mark::New {
            continue;
        }
        let mut stack: Vec<(&str, Vec<&str>)> = vec![(root, graph[root].iter().map(String::as_str).collect())];
        mark.insert(root, Mark::Open);
        while let Some((node, rest)) = stack.last_mut() {
            let node = *node;
            match rest.pop() {
                Some(next) => match mark.get(next).copied().unwrap_or(Mark::Done) {
                    Mark::Open => {
                        let mut cycle: Vec<String> = stack.iter().map(|(n, _)| n.to_string()).collect();
                        cycle.push(next.to_string());
                        return Some(cycle);
                    }
                    Mark::New => {
                        mark.insert(next, Mark::Open);
                        stack.push((next, graph[next].iter().map(String::as_str).collect()));
                    }
                    Mark::Done => {}
                },
                None => {
                    mark.insert(node, Mark::Done);
                    stack.pop();
                }
            }
        }
    }
    None
}

/// Archive members the linker pulled in (from the map file): `(archive, member)`.
fn archive_members(map: &str) -> BTreeSet<(String, String)> {
    let mut set = BTreeSet::new();
    let section = map.split("Archive member included").nth(1).unwrap_or("");
    for line in section.lines() {
        let line = line.trim();
        if line.starts_with("Discarded") || line.starts_with("Memory Configuration") {
            break;
        }
        if let Some(open) = line.find(".a(") {
            let archive = line[..open + 2].rsplit('/').next().unwrap().to_string();
            let close = line[open..].find(')').map_or(line.len(), |c| c + open);
            set.insert((archive, line[open + 3..close].to_string()));
        }
    }
    set
}

fn hex_f32(s: &str) -> f32 {
    f32::from_bits(u32::from_str_radix(s, 16).unwrap())
}

fn hex_f64(s: &str) -> f64 {
    f64::from_bits(u64::from_str_radix(s, 16).unwrap())
}

/// What one robot's run measured, for the report.
struct Report {
    name: String,
    dyn_size: [u64; 3],
    ctl_size: Option<[u64; 3]>,
    image_size: [u64; 3],
    static_stack: BTreeMap<String, u64>,
    measured_stack: BTreeMap<String, u64>,
    insns: BTreeMap<String, f64>,
    max_rel: [f64; 5],
    max_ratio: f64,
    loop_summary: Option<String>,
    loop32_summary: Option<String>,
    ctl32_size: Option<[u64; 3]>,
    /// Instructions of one step per `<law>_<f64|f32>`.
    law_insns: BTreeMap<String, f64>,
    laws: Vec<String>,
}

/// The host side of the closed loop for a controller `C`: replays the MCU's samples and runs the
/// same loop in f64.
///
/// With `f32_ctl` the lines are the f32 HOFA step's loop (`loop32`: reference, torque and
/// estimate printed as floats); the host's f64 controller `C`, stepped on the same measurements,
/// then gives the torque the f32 one is compared with (worst difference relative to the run's
/// torque scale, at most [`F32_TORQUE_MAX`]).
fn check_loop<C: Controller<N>, const N: usize>(
    e: &Entry,
    fd: &Function,
    inp: &Inputs,
    lines: &[Vec<&str>],
    f32_ctl: bool,
) -> String {
    let reference = reference(e);
    let real = |s: &str| if f32_ctl { hex_f32(s) as f64 } else { hex_f64(s) };
    assert_eq!(lines.len(), LOOP_STEPS, "{}: the MCU printed {} loop samples", e.name, lines.len());
    let arr = |v: &[f64]| -> [f64; N] { v.try_into().unwrap() };
    let mut state = C::init();
    let dt32 = inp.dt as f32;
    let (mut worst_tau, mut worst_ratio, mut saturated) = (0.0f64, 0.0f64, 0usize);
    let mut next: Option<(Vec<f32>, Vec<f32>)> = None;
    // The all-f64 loop.
    let mut sim = C::init();
    let (mut sq, mut sqd): (Vec<f64>, Vec<f64>) = (f64s(&inp.loop_q0), vec![0.0; N]);
    let mut worst_dev = 0.0f64;
    let mut last = (vec![], vec![], vec![]);
    let mut host_taus = Vec::new();
    for (k, l) in lines.iter().enumerate() {
        assert_eq!(l[0].parse::<usize>().unwrap(), k);
        let mcu_status: u32 = l[1].parse().unwrap();
        let vals = &l[2..];
        assert_eq!(vals.len(), 2 * N + 3 * N + N + N + N, "{}: loop sample {k}: wrong number of values", e.name);
        let q: Vec<f32> = vals[..N].iter().map(|s| hex_f32(s)).collect();
        let qd: Vec<f32> = vals[N..2 * N].iter().map(|s| hex_f32(s)).collect();
        let r: Vec<f64> = vals[2 * N..5 * N].iter().map(|s| real(s)).collect();
        let tau: Vec<f64> = vals[5 * N..6 * N].iter().map(|s| real(s)).collect();
        let d_hat: Vec<f64> = vals[6 * N..7 * N].iter().map(|s| real(s)).collect();
        let qdd: Vec<f32> = vals[7 * N..8 * N].iter().map(|s| hex_f32(s)).collect();
        if k == 0 {
            assert_eq!(q, inp.loop_q0, "{}: initial state", e.name);
        }
        if let Some((nq, nqd)) = next.take() {
            assert_eq!((&q, &qd), (&nq, &nqd), "{}: loop sample {k}: the f32 integrator is not bit-exact", e.name);
        }
        // The reference move, as the host computes it.
        let t = k as f64 * inp.dt;
        let s = (t / LOOP_T).min(1.0);
        let (s2, s3) = (s * s, s * s * s);
        let (p, v, a) = (
            s3 * (10.0 + s * (-15.0 + 6.0 * s)),
            s2 * (30.0 + s * (-60.0 + 30.0 * s)) / LOOP_T,
            s * (60.0 + s * (-180.0 + 120.0 * s)) / (LOOP_T * LOOP_T),
        );
        let want_ref: Vec<f64> = (0..3 * N)
            .map(|j| {
                let i = j % N;
                let delta = inp.loop_qb[i] as f64 - inp.loop_qa[i] as f64;
                [inp.loop_qa[i] as f64 + delta * p, delta * v, delta * a][j / N]
            })
            .collect();
        let ref_tol = if f32_ctl { 1e-6 } else { 1e-14 };
        assert!(rel_err(&r, &want_ref, 1e-12) < ref_tol, "{}: loop sample {k}: reference move differs", e.name);
        // The controller on the same inputs.
        let (fq, fqd) = (f64s(&q), f64s(&qd));
        let mut host_tau = [0.0; N];
        let st = C::step(
            &mut state,
            &arr(&fq),
            &arr(&fqd),
            &arr(&r[..N]),
            &arr(&r[N..2 * N]),
            &arr(&r[2 * N..]),
            &mut host_tau,
        );
        assert!(!st.nonfinite(), "{}: loop sample {k}: host controller status {st:?}", e.name);
        assert!(mcu_status & 6 == 0, "{}: loop sample {k}: MCU controller status {mcu_status}", e.name);
        saturated += usize::from(mcu_status & 1 != 0);
        if f32_ctl {
            // Compared below, relative to the run's torque scale.
            host_taus.push((tau.clone(), host_tau.to_vec()));
        } else {
            assert_eq!(mcu_status, st.0, "{}: loop sample {k}: MCU and host controller status differ", e.name);
            let dt_err = rel_err(&tau, &host_tau, 1e-9);
            worst_tau = worst_tau.max(dt_err);
            assert!(
                dt_err < 1e-10,
                "{}: loop sample {k}: MCU controller torque differs from the host's by {dt_err:.2e}",
                e.name
            );
        }
        // The plant's forward dynamics within the f32 bound.
        let bu = |u: &[f64]| -> Vec<f64> {
            (0..N).map(|i| (0..N).fold(0.0, |s, j| s + inp.loop_b[i * N + j] * u[j])).collect()
        };
        let ptau: Vec<f32> = bu(&tau).iter().zip(&inp.loop_dist).map(|(&x, &d)| x as f32 + d).collect();
        let want = reference.forward_dynamics(
            &DVector::from_vec(fq.clone()),
            &DVector::from_vec(fqd.clone()),
            &DVector::from_vec(f64s(&ptau)),
        );
        let (_, bound) = running_error(fd, &[&fq, &fqd, &f64s(&ptau)]);
        let scale = nan_max(1e-12, max_abs_of(want.iter()));
        for i in 0..N {
            let err = (qdd[i] as f64 - want[i]).abs();
            assert!(
                err <= bound[i] + REF_SLACK * scale,
                "{}: loop sample {k}: plant qdd[{i}] error {err:.2e} > bound {:.2e}",
                e.name,
                bound[i]
            );
            if bound[i] > 0.0 {
                worst_ratio = worst_ratio.max(err / bound[i]);
            }
        }
        // The next state, as the harness integrates it (float, no contraction).
        let nqd: Vec<f32> = (0..N).map(|i| qd[i] + dt32 * qdd[i]).collect();
        let nq: Vec<f32> = (0..N).map(|i| q[i] + dt32 * nqd[i]).collect();
        next = Some((nq, nqd));
        // The all-f64 loop: same controller, reference forward dynamics, f64 state.
        worst_dev = nan_max(worst_dev, max_abs_of((0..N).map(|i| sq[i] - q[i] as f64)));
        let mut stau = [0.0; N];
        let _ =
            C::step(&mut sim, &arr(&sq), &arr(&sqd), &arr(&r[..N]), &arr(&r[N..2 * N]), &arr(&r[2 * N..]), &mut stau);
        let applied: Vec<f64> = bu(&stau).iter().zip(&inp.loop_dist).map(|(&x, &d)| x + d as f64).collect();
        let sqdd = reference.forward_dynamics(
            &DVector::from_vec(sq.clone()),
            &DVector::from_vec(sqd.clone()),
            &DVector::from_vec(applied),
        );
        for i in 0..N {
            sqd[i] += inp.dt * sqdd[i];
            sq[i] += inp.dt * sqd[i];
        }
        last = (f64s(&q), r[..N].to_vec(), d_hat);
    }
    if f32_ctl {
        let scale = nan_max(1e-12, max_abs_of(host_taus.iter().flat_map(|(_, h)| h)));
        worst_tau = max_abs_of(host_taus.iter().flat_map(|(a, b)| a.iter().zip(b).map(|(x, y)| (x - y) / scale)));
        assert!(
            worst_tau <= F32_TORQUE_MAX,
            "{}: the f32 HOFA torque on the MCU left the host's f64 one by {worst_tau:.2e} of scale",
            e.name
        );
    }
    let track = max_abs_of((0..N).map(|i| last.0[i] - last.1[i]));
    let obs = max_abs_of((0..N).map(|i| last.2[i] - inp.loop_dist[i] as f64));
    // The f32 plant's rounding (u |q| per sample on the state, the q̈ bound) enters the loop as a
    // disturbance the observer cancels: measured ≤ 5e-7 rad, asserted below 1e-5 rad.
    let dev_max = if f32_ctl { F32_LOOP_DEV_MAX } else { 1e-5 };
    assert!(worst_dev < dev_max, "{}: the MCU loop left the f64 loop by {worst_dev:.2e} rad", e.name);
    let vs = if f32_ctl { "f32 MCU vs f64 host torque (of scale)" } else { "MCU vs host torque (rel)" };
    format!(
        "{} samples ({saturated} saturated): {vs} {worst_tau:.1e}, plant q̈ err/bound ≤ {worst_ratio:.2}, \
         |q_MCU − q_f64-loop| ≤ {worst_dev:.1e} rad, final |q − q_ref| {track:.1e} rad, |d̂ − d| {obs:.1e} N m",
        lines.len()
    )
}

fn run_robot(e: &Entry, work: &Path) -> Report {
    let root = root();
    let gen_c = c_dir(&format!("{}_f32", e.name));
    let mcu = root.join("tests/mcu");
    let dir = work.join(&e.name);
    std::fs::create_dir_all(&dir).unwrap();
    let reference = reference(e);
    let n = reference.dof();
    let f32_name = format!("{}_f32", e.name);
    let control_c = gen_c.join(format!("{}_control.c", e.name));
    let has_control = control_c.exists();
    let dt = if has_control { control_dt(&e.name) } else { 1e-3 };
    let inp = inputs(e, &reference, dt, if has_control { input_matrix(e, n) } else { vec![0.0; n * n] });
    std::fs::write(dir.join("inputs.h"), inputs_h(&inp)).unwrap();

    // Compile: the generated objects with the deployment flags, then the harness.
    run(gcc(&dir).arg("-c").arg(gen_c.join(format!("{f32_name}.c"))).args(["-o", "dyn.o"]));
    let mut static_stack = stack_usage(&dir.join("dyn.su"));
    let mut objs = vec!["startup.o", "harness.o", "dyn.o"];
    let mut h = gcc(&dir);
    h.args(["-ffreestanding", "-ffp-contract=off", "-I."]).arg("-I").arg(&mcu).arg("-I").arg(&gen_c);
    h.arg(format!("-DROBOT={f32_name}")).arg(format!("-DDOF={n}")).args(["-include", &format!("{f32_name}.h")]);
    let mut laws = Vec::new();
    if has_control {
        run(gcc(&dir).arg("-c").arg(&control_c).args(["-o", "ctl.o"]));
        static_stack.extend(stack_usage(&dir.join("ctl.su")));
        objs.push("ctl.o");
        h.arg(format!("-DCONTROL={}", e.name)).args(["-include", &format!("{}_control.h", e.name)]);
        // The same controllers in f32, generated here (the bundle commits them in f64).
        laws = write_f32_controllers(e, &dir);
        std::fs::write(dir.join("laws.h"), laws_h(&e.name, &laws)).unwrap();
        run(gcc(&dir).arg("-I").arg(&gen_c).arg("-c").arg(format!("{f32_name}_control.c")).args(["-o", "ctl32.o"]));
        static_stack.extend(stack_usage(&dir.join("ctl32.su")));
        objs.push("ctl32.o");
        h.arg(format!("-DCONTROL32={f32_name}")).args(["-include", &format!("{f32_name}_control.h")]);
    }
    run(h.arg("-c").arg(mcu.join("harness.c")).args(["-o", "harness.o"]));
    run(gcc(&dir).args(["-ffreestanding", "-c"]).arg(mcu.join("startup.c")).args(["-o", "startup.o"]));
    run(Command::new("arm-none-eabi-gcc")
        .current_dir(&dir)
        .args(&CFLAGS[..4])
        .args(["-nostartfiles", "-nostdlib", "-Wl,--gc-sections", "-Wl,-Map=image.map", "-T"])
        .arg(mcu.join("mps2_an386.ld"))
        .args(&objs)
        .args(["-lm", "-lgcc", "-o", "image.elf"]));

    // The image: what the generated code needs from outside, what the link pulled in, recursion.
    let undefined = run(Command::new("arm-none-eabi-nm").current_dir(&dir).args(["-u", "dyn.o"]));
    let math =
        ["sinf", "cosf", "sqrtf", "tanhf", "fminf", "fmaxf", "sin", "cos", "sqrt", "tanh", "fabs", "fmin", "fmax"];
    for sym in undefined.split_whitespace().filter(|s| *s != "U") {
        assert!(math.contains(&sym), "{}: the generated f32 dynamics call {sym}, not a math function", e.name);
    }
    for obj in if has_control { &["ctl.o", "ctl32.o"][..] } else { &[] } {
        let undefined = run(Command::new("arm-none-eabi-nm").current_dir(&dir).args(["-u", obj]));
        for sym in undefined.split_whitespace().filter(|s| *s != "U") {
            assert!(
                math.contains(&sym) || sym.starts_with("__aeabi_") || sym == "memset" || sym == "memcpy",
                "{}: the generated controller calls {sym}",
                e.name
            );
        }
    }
    let map = std::fs::read_to_string(dir.join("image.map")).unwrap();
    let members = archive_members(&map);
    assert!(members.iter().any(|(a, _)| a == "libm.a"), "{}: no libm member found in image.map", e.name);
    for (archive, member) in members {
        assert!(archive == "libm.a" || archive == "libgcc.a", "{}: the image links {archive}({member})", e.name);
    }
    let symbols = run(Command::new("arm-none-eabi-nm").current_dir(&dir).arg("image.elf"));
    // (`__errno` is startup.c's own errno cell, for libm's tanhf: not a C library.)
    for bad in ["malloc", "_malloc_r", "free", "calloc", "realloc", "_sbrk", "printf"] {
        assert!(!symbols.split_whitespace().any(|s| s == bad), "{}: the image contains {bad}", e.name);
    }
    let (graph, indirect) = call_graph(&dir, "image.elf");
    assert!(graph.contains_key(&format!("{f32_name}_forward_dynamics")), "call graph: the functions were not found");
    if let Some(cycle) = find_cycle(&graph) {
        panic!("{}: recursion in the image: {}", e.name, cycle.join(" -> "));
    }
    for f in &indirect {
        assert!(!f.starts_with(&format!("{}_", e.name)), "{}: generated function {f} calls through a pointer", e.name);
    }
    assert!(!indirect.is_empty(), "call graph: the harness's probes call through pointers, none found");

    // Run it.
    let out = Command::new("timeout")
        .current_dir(&dir)
        .args([
            "120",
            "qemu-system-arm",
            "-machine",
            "mps2-an386",
            "-cpu",
            "cortex-m4",
            "-nographic",
            "-monitor",
            "none",
        ])
        .args(["-semihosting-config", "enable=on,target=native", "-icount", &format!("shift={ICOUNT_SHIFT}")])
        .args(["-kernel", "image.elf"])
        .stdin(std::process::Stdio::null())
        .output()
        .expect("cannot run qemu-system-arm (install .ci/apt-packages)");
    // Semihosting console output goes to stderr under -nographic.
    let text = String::from_utf8_lossy(&out.stderr).into_owned() + &String::from_utf8_lossy(&out.stdout);
    std::fs::write(dir.join("qemu.log"), &text).unwrap();
    assert!(out.status.success(), "{}: qemu exited with {:?}:\n{}", e.name, out.status, &text[..text.len().min(2000)]);
    assert!(text.lines().any(|l| l == "done"), "{}: the harness did not finish:\n{text}", e.name);
    assert!(!text.contains("FAULT"), "{}: the core faulted", e.name);

    // Compare with the reference, within the f32 bound.
    let mut gen = armgen::Config::from_description(description(e));
    gen.langs(&[armgen::Lang::C, armgen::Lang::Rust]);
    gen.name(&f32_name).precision(Precision::F32);
    let unit = gen.generate().unwrap().unit;
    let fun = |name: &str| unit.functions.iter().find(|f| f.name == name).unwrap().clone();
    let mut max_rel = [0.0f64; 5];
    let mut max_ratio = 0.0f64;
    let mut seen = 0;
    let mut ticks = BTreeMap::new();
    let mut measured_stack = BTreeMap::new();
    let mut loop_lines = Vec::new();
    let mut loop32_lines = Vec::new();
    let mut law_ticks = BTreeMap::new();
    for line in text.lines() {
        let w: Vec<&str> = line.split_whitespace().collect();
        match w.first().copied() {
            Some("fn") => {
                let k_fn = NAMES.iter().position(|n| *n == w[1]).unwrap();
                let k: usize = w[2].parse().unwrap();
                let got: Vec<f64> = w[3..].iter().map(|s| hex_f32(s) as f64).collect();
                let (q, qd) = (f64s(&inp.q[k]), f64s(&inp.qd[k]));
                let third = if k_fn == 4 { f64s(&inp.tau[k]) } else { f64s(&inp.qdd[k]) };
                let (vq, vqd, vx) =
                    (DVector::from_vec(q.clone()), DVector::from_vec(qd.clone()), DVector::from_vec(third.clone()));
                let tr = |m: nalgebra::DMatrix<f64>| m.transpose().as_slice().to_vec();
                let (want, args): (Vec<f64>, Vec<&[f64]>) = match k_fn {
                    0 => (tr(reference.mass_matrix(&vq)), vec![&q]),
                    1 => (tr(reference.coriolis_matrix(&vq, &vqd)), vec![&q, &qd]),
                    2 => (reference.gravity_torque(&vq).as_slice().to_vec(), vec![&q]),
                    3 => (reference.inverse_dynamics(&vq, &vqd, &vx).as_slice().to_vec(), vec![&q, &qd, &third]),
                    _ => (reference.forward_dynamics(&vq, &vqd, &vx).as_slice().to_vec(), vec![&q, &qd, &third]),
                };
                assert_eq!(got.len(), want.len(), "{}: {}: wrong number of outputs", e.name, w[1]);
                let (_, bound) = running_error(&fun(w[1]), &args);
                let scale = nan_max(1e-12, max_abs_of(want.iter()));
                for i in 0..got.len() {
                    let err = (got[i] - want[i]).abs();
                    assert!(
                        err <= bound[i] + REF_SLACK * scale,
                        "{}: MCU {} state {k} element {i}: error {err:.3e} exceeds the f32 bound {:.3e}",
                        e.name,
                        w[1],
                        bound[i]
                    );
                    if bound[i] > 0.0 {
                        max_ratio = max_ratio.max(err / bound[i]);
                    }
                }
                max_rel[k_fn] = max_rel[k_fn].max(rel_err(&got, &want, 1e-12));
                seen += 1;
            }
            Some("cost") => {
                ticks.insert(w[1].to_string(), w[2].parse::<f64>().unwrap());
            }
            Some("stack") => {
                measured_stack.insert(w[1].to_string(), w[2].parse::<u64>().unwrap());
            }
            Some("loop") => loop_lines.push(w[1..].to_vec()),
            Some("loop32") => loop32_lines.push(w[1..].to_vec()),
            Some("lawcost") => {
                law_ticks.insert(w[1].to_string(), w[2].parse::<f64>().unwrap());
            }
            _ => {}
        }
    }
    assert_eq!(seen, 5 * STATES, "{}: the MCU printed {seen} function results", e.name);
    let base = ticks.get("none").copied().unwrap_or(0.0) / TICKS_PER_INSN;
    assert!((2.0..=10.0).contains(&base), "{}: the empty probe counts {base} instructions", e.name);
    let insns: BTreeMap<String, f64> =
        ticks.iter().filter(|(k, _)| *k != "none").map(|(k, t)| (k.clone(), t / TICKS_PER_INSN - base)).collect();
    let loop_summary = has_control.then(|| check_control_loop(e, &fun("forward_dynamics"), &inp, &loop_lines, false));
    let loop32_summary =
        has_control.then(|| check_control_loop(e, &fun("forward_dynamics"), &inp, &loop32_lines, true));
    let law_insns: BTreeMap<String, f64> =
        law_ticks.iter().map(|(k, t)| (k.clone(), t / TICKS_PER_INSN - base)).collect();
    for law in &laws {
        for p in ["f64", "f32"] {
            assert!(law_insns.contains_key(&format!("{law}_{p}")), "{}: no instruction count for {law} {p}", e.name);
        }
    }
    let image_size = size(&dir, "image.elf");
    Report {
        name: e.name.clone(),
        dyn_size: size(&dir, "dyn.o"),
        ctl_size: has_control.then(|| size(&dir, "ctl.o")),
        image_size,
        static_stack,
        measured_stack,
        insns,
        max_rel,
        max_ratio,
        loop_summary,
        loop32_summary,
        ctl32_size: has_control.then(|| size(&dir, "ctl32.o")),
        law_insns,
        laws,
    }
}

/// Generates `<name>_f32_control.{h,c}` of a bundled robot (its bundle spec, f32, plus the
/// momentum observer with K_o = [`MOMENTUM_GAIN`] when the spec has none) into `dir`; returns
/// the law ids.
fn write_f32_controllers(e: &Entry, dir: &Path) -> Vec<String> {
    let bundled = controller_spec(&e.name).expect("a robot with a committed controller has a spec");
    let mut text = std::fs::read_to_string(&bundled).unwrap();
    if !text.contains("[momentum_observer]") {
        text += &format!("\n[momentum_observer]\ngain = {MOMENTUM_GAIN:?}\n");
    }
    let spec = dir.join(format!("{}_f32.control.toml", e.name));
    std::fs::write(&spec, text).unwrap();
    let mut gen = armgen::Config::from_description(description(e));
    gen.langs(&[armgen::Lang::C]);
    gen.name(&format!("{}_f32", e.name)).precision(Precision::F32).controller(&spec);
    let out = gen.generate().unwrap();
    assert!(out.control.as_ref().is_some_and(|c| c.momentum.is_some()), "{}: no momentum observer", e.name);
    // The dynamics header is the committed one (generated/c): only the controller files here.
    let files: Vec<armgen::generate::File> =
        out.files.iter().filter(|f| f.name.contains("_control.")).cloned().collect();
    assert_eq!(files.len(), 2, "{}: the f32 controller files", e.name);
    armgen::generate::write_files(&files, dir).unwrap();
    out.control.unwrap().laws.iter().map(|l| l.kind.id().to_string()).collect()
}

/// `laws.h`: one init and one step probe per law, in f64 (`<name>_<law>_*`) and f32
/// (`<name>_f32_<law>_*`), over the harness's buffers.
fn laws_h(name: &str, laws: &[String]) -> String {
    let mut s = format!("/* Written by tests/mcu.rs: one init and one step probe per law and precision. */\n#define LAW_STEPS {LAW_STEPS}\n");
    let mut table = Vec::new();
    for law in laws {
        let dh = if law == "hofa" { ", d_hat" } else { "" };
        let fdh = if law == "hofa" { ", fd_hat" } else { "" };
        for (p, robot, args) in [
            ("f64", name.to_string(), format!("cq, cqd, ref[0], ref[1], ref[2], tau{dh}")),
            ("f32", format!("{name}_f32"), format!("fq, fqd, fref[0], fref[1], fref[2], ftau{fdh}")),
        ] {
            let _ = write!(
                s,
                "static {robot}_{law}_state law_{p}_{law};\n\
                 static void init_{p}_{law}(void) {{ {robot}_{law}_init(&law_{p}_{law}); }}\n\
                 static void step_{p}_{law}(void) {{ (void){robot}_{law}_step(&law_{p}_{law}, {args}); }}\n"
            );
            table.push(format!("    {{ \"{law}_{p}\", init_{p}_{law}, step_{p}_{law} }},"));
        }
    }
    // The momentum observer (f32 only: the committed f64 controllers have none).
    let _ = write!(
        s,
        "static {name}_f32_momentum_observer_state law_f32_mo;\nstatic float law_f32_mo_r[DOF];\n\
         static void init_f32_mo(void) {{ {name}_f32_momentum_observer_init(&law_f32_mo); }}\n\
         static void step_f32_mo(void) {{ (void){name}_f32_momentum_observer_step(&law_f32_mo, fq, fqd, ftau, law_f32_mo_r); }}\n"
    );
    table.push("    { \"momentum_observer_f32\", init_f32_mo, step_f32_mo },".into());
    s += "struct law_probe {\n    const char *name;\n    void (*init)(void);\n    void (*step)(void);\n};\n";
    s += &format!("static const struct law_probe law_probes[] = {{\n{}\n}};\n", table.join("\n"));
    s += "#define N_LAW_PROBES (int)(sizeof law_probes / sizeof law_probes[0])\n";
    s
}

/// The sample period of a bundled robot's generated controller.
fn control_dt(name: &str) -> f64 {
    use armgen_generated as g;
    match name {
        "sagittarius" => <g::sagittarius_control::hofa::Hofa as Controller<6>>::DT,
        "planar2" => <g::planar2_control::hofa::Hofa as Controller<2>>::DT,
        other => panic!("{other} has generated/c/{other}_control.c but no controller registered in tests/mcu.rs"),
    }
}

fn check_control_loop(e: &Entry, fd: &Function, inp: &Inputs, lines: &[Vec<&str>], f32_ctl: bool) -> String {
    use armgen_generated as g;
    match e.name.as_str() {
        "sagittarius" => check_loop::<g::sagittarius_control::hofa::Hofa, 6>(e, fd, inp, lines, f32_ctl),
        "planar2" => check_loop::<g::planar2_control::hofa::Hofa, 2>(e, fd, inp, lines, f32_ctl),
        other => panic!("no controller registered for {other} in tests/mcu.rs"),
    }
}

#[test]
#[ignore = "needs arm-none-eabi-gcc, newlib and qemu-system-arm; run by .ci/steps/40-embedded.sh"]
fn generated_c_runs_on_a_cortex_m4f() {
    let work = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("mcu");
    let robots = bundled();
    let reports: Vec<Report> = std::thread::scope(|s| {
        let handles: Vec<_> = robots.iter().map(|e| s.spawn(|| run_robot(e, &work))).collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    println!("Cortex-M4F (QEMU mps2-an386), arm-none-eabi-gcc {CFLAGS:?}");
    println!(
        "\nf32 dynamics on {STATES} fixed states: max error relative to each quantity's scale (err/bound: tightness)"
    );
    println!("{:18} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9}", "robot", "M", "C", "G", "ID", "FD", "err/bound");
    for r in &reports {
        let m = r.max_rel;
        println!(
            "{:18} {:>9.1e} {:>9.1e} {:>9.1e} {:>9.1e} {:>9.1e} {:>9.2}",
            r.name, m[0], m[1], m[2], m[3], m[4], r.max_ratio
        );
    }
    println!("\nsize (bytes, arm-none-eabi-size; text includes rodata), image = harness + generated + libm + libgcc after --gc-sections");
    println!("{:18} {:>22} {:>22} {:>22}", "robot", "<name>_f32.o text/data/bss", "<name>_control.o", "image.elf");
    let fmt = |s: [u64; 3]| format!("{}/{}/{}", s[0], s[1], s[2]);
    for r in &reports {
        println!(
            "{:18} {:>22} {:>22} {:>22}",
            r.name,
            fmt(r.dyn_size),
            r.ctl_size.map_or("-".into(), fmt),
            fmt(r.image_size)
        );
    }
    println!(
        "\nstack (bytes): static frame from -fstack-usage / measured high-water mark of one call (incl. libm callees)"
    );
    println!("instructions per call: counted by QEMU (-icount), worst over the states (control step: over the loop)");
    let fns = [
        "mass_matrix",
        "coriolis_matrix",
        "gravity",
        "inverse_dynamics",
        "forward_dynamics",
        "hofa_step",
        "hofa_f32_step",
    ];
    println!("{:18} {}", "robot", fns.map(|f| format!("{f:>24}")).join(""));
    for r in &reports {
        let cells: Vec<String> = fns
            .iter()
            .map(|f| {
                let full = match *f {
                    "hofa_step" => format!("{}_{f}", r.name),
                    "hofa_f32_step" => format!("{}_f32_hofa_step", r.name),
                    _ => format!("{}_f32_{f}", r.name),
                };
                match (r.static_stack.get(&full), r.measured_stack.get(*f), r.insns.get(*f)) {
                    (Some(s), Some(m), Some(i)) => format!("{:>24}", format!("{s}/{m} B {i:.0} insn")),
                    _ => format!("{:>24}", "-"),
                }
            })
            .collect();
        println!("{:18} {}", r.name, cells.join(""));
    }
    for r in &reports {
        if let Some(s) = &r.loop_summary {
            println!("\nclosed loop {} (controller f64, plant f32): {s}", r.name);
        }
        if let Some(s) = &r.loop32_summary {
            println!("closed loop {} (controller f32, plant f32): {s}", r.name);
        }
    }
    println!(
        "\ninstructions per controller step (QEMU -icount, worst over {LAW_STEPS} steps from the loop start; f64 is \
         software double on the M4F), and <name>_f32_control.o text/data/bss"
    );
    for r in reports.iter().filter(|r| !r.laws.is_empty()) {
        println!(
            "{:18} {:>14} {:>9} {:>9} {:>7}   f32 controller object {}",
            r.name,
            "law",
            "f64",
            "f32",
            "f64/f32",
            r.ctl32_size.map_or("-".into(), fmt)
        );
        for law in &r.laws {
            let (a, b) = (r.law_insns[&format!("{law}_f64")], r.law_insns[&format!("{law}_f32")]);
            println!("{:18} {:>14} {:>9.0} {:>9.0} {:>7.1}", "", law, a, b, a / b);
        }
        if let Some(m) = r.law_insns.get("momentum_observer_f32") {
            println!("{:18} {:>14} {:>9} {:>9.0}", "", "momentum obs.", "-", m);
        }
    }
    // The target: the f32 HOFA step (worst over the closed loop) under 5k instructions.
    for r in &reports {
        if let Some(i) = r.insns.get("hofa_f32_step") {
            assert!(*i < 5000.0, "{}: the f32 HOFA step takes {i:.0} instructions on the M4F", r.name);
        }
    }
}
