//! `armgen simulate`: the generated controllers of the bundled sagittarius arm in closed loop with
//! the numeric reference dynamics, on the seed experiment (`EXPERIMENT.md`: references, initial
//! state, disturbance, 1 ms, 5 s) or a variant of it.
//!
//! Pure core: [`Scenario`] says what to simulate, [`run`] returns a [`Trace`] per controller,
//! [`Metrics::of`] condenses a trace into numbers. Writing files (CSV, Markdown, plots) is in
//! [`output`].
//!
//! # Plant and integrator
//! The plant is the reference articulated-body forward dynamics
//! ([`armgen_runtime::reference::Model::forward_dynamics`]) of the robot file, optionally with
//! masses and inertias scaled by `mismatch` (the controller keeps its nominal model), driven by
//! `u + d(t)`. It is integrated with classic fixed-step RK4 at `dt / substeps` (default 0.1 ms).
//! A fixed step is chosen over an adaptive one because the input is a zero-order hold, constant
//! over each controller sample: the right-hand side is smooth inside a sample and only changes
//! at the sample instants, which a fixed step aligned to the samples never straddles. RK4's
//! local error at 0.1 ms is O(h⁵) ≈ 1e-20 s⁵ × the fifth derivative, orders of magnitude below
//! the controller's own 1 ms discretisation effects; the energy test (`tests/simulate.rs`)
//! measures it (relative energy drift ≈ 1e-13 over 2 s unforced).
//!
//! # Controller
//! Each law is the committed generated code (`armgen_generated::sagittarius_control`), stepped
//! once per `dt` with the (optionally noisy) measured state at the sample instant; its torque is
//! held until the next sample.

pub mod cli;
pub mod output;

use armgen_generated::sagittarius_control as sc;
use armgen_runtime::control::Controller;
use armgen_runtime::reference::{Model, Tree};
use nalgebra::{DVector, Vector3};
use rand::{Rng, SeedableRng};

/// Degrees of freedom of the bundled arm.
pub const DOF: usize = sc::DOF;

/// A control law of the generated module.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Law {
    /// Fully-actuated state feedback with the nonlinear disturbance observer.
    Hofa,
    /// Computed torque: HOFA's feedback without the observer.
    Ct,
    /// The seed's PD baseline (ramped gains, no model).
    Pd,
    /// The seed's backstepping baseline.
    Backstepping,
}

impl Law {
    /// Every law, in table order.
    pub const ALL: [Law; 4] = [Law::Hofa, Law::Ct, Law::Pd, Law::Backstepping];

    /// The generated module's name (`hofa`, `ct`, `pd`, `backstepping`).
    pub fn name(self) -> &'static str {
        match self {
            Law::Hofa => sc::hofa::Hofa::NAME,
            Law::Ct => sc::ct::Ct::NAME,
            Law::Pd => sc::pd::Pd::NAME,
            Law::Backstepping => sc::backstepping::Backstepping::NAME,
        }
    }

    /// A label for tables and legends.
    pub fn label(self) -> &'static str {
        match self {
            Law::Hofa => "HOFA+NDO",
            Law::Ct => "computed torque",
            Law::Pd => "PD",
            Law::Backstepping => "backstepping",
        }
    }

    /// Parses a law name as [`Law::name`] spells it (also `computed-torque`).
    pub fn parse(s: &str) -> Option<Law> {
        match s.trim().to_ascii_lowercase().as_str() {
            "hofa" | "hofa+ndo" => Some(Law::Hofa),
            "ct" | "computed-torque" | "computed_torque" => Some(Law::Ct),
            "pd" => Some(Law::Pd),
            "backstepping" | "bs" => Some(Law::Backstepping),
            _ => None,
        }
    }
}

/// What to simulate. [`Scenario::seed`] is the seed experiment.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// Simulated time (s).
    pub duration: f64,
    /// Controller sample time (s); the generated controllers were designed for [`sc::DT`].
    pub dt: f64,
    /// RK4 steps per controller sample.
    pub substeps: usize,
    /// Plant masses and inertias = nominal × this factor (1 = exact model).
    pub mismatch: f64,
    /// Standard deviation of the Gaussian noise added to measured q (rad) and q̇ (rad/s).
    pub noise: f64,
    /// Seed of the noise generator (runs are deterministic).
    pub noise_seed: u64,
    /// Apply the seed disturbance d(t).
    pub disturbance: bool,
    /// Clip the applied torque at the robot file's efforts (at the actuator: the generated
    /// controllers were generated without limits, so their observer sees the unclipped command).
    pub torque_limits: Option<[f64; DOF]>,
    /// Hold the reference at q_ref(0) with zero velocity (set-point regulation).
    pub setpoint: bool,
    /// Plant gravity (root frame, m/s²); `None` keeps the robot file's.
    pub gravity: Option<[f64; 3]>,
    /// Initial joint positions (rad).
    pub q0: [f64; DOF],
    /// Initial joint velocities (rad/s).
    pub qd0: [f64; DOF],
}

impl Scenario {
    /// The seed experiment: 5 s at 1 ms, exact model, no noise, disturbance on, no limits,
    /// sinusoid references, q(0) = [0.2, -2, -1.5, 2.5, 3, -1], q̇(0) = 0.
    pub fn seed() -> Scenario {
        Scenario {
            duration: 5.0,
            dt: sc::DT,
            substeps: 10,
            mismatch: 1.0,
            noise: 0.0,
            noise_seed: 1,
            disturbance: true,
            torque_limits: None,
            setpoint: false,
            gravity: None,
            q0: [0.2, -2.0, -1.5, 2.5, 3.0, -1.0],
            qd0: [0.0; DOF],
        }
    }

    /// The reference (q_ref, q̇_ref, q̈_ref) at time `t`.
    pub fn reference(&self, t: f64) -> ([f64; DOF], [f64; DOF], [f64; DOF]) {
        let t = if self.setpoint { 0.0 } else { t };
        let (w, amp) = (0.6, [0.1, 0.3, 0.5, 0.7, 0.9, 1.5]);
        let (s, c) = (w * t).sin_cos();
        let mut q = [0.0; DOF];
        let mut qd = [0.0; DOF];
        let mut qdd = [0.0; DOF];
        for i in 0..DOF {
            // Joints 1, 3, 5 follow a cosine, 2, 4, 6 a sine.
            let (p, v, a) = if i % 2 == 0 { (c, -w * s, -w * w * c) } else { (s, w * c, -w * w * s) };
            q[i] = amp[i] * p;
            if !self.setpoint {
                qd[i] = amp[i] * v;
                qdd[i] = amp[i] * a;
            }
        }
        (q, qd, qdd)
    }

    /// The disturbance d(t) (N m); zero when [`Scenario::disturbance`] is off.
    pub fn disturbance(&self, t: f64) -> [f64; DOF] {
        if !self.disturbance {
            return [0.0; DOF];
        }
        let (s, c) = (6.0 * t).sin_cos();
        [20.0 * s, 40.0 * s, 10.0 * s, 2.0 * c, 0.5 * c, 0.1 * c]
    }

    /// Number of controller samples after t = 0.
    pub fn steps(&self) -> usize {
        (self.duration / self.dt).round() as usize
    }
}

/// The plant: reference forward dynamics integrated by fixed-step RK4.
pub struct Plant {
    /// The (possibly mismatched) model.
    pub model: Model,
    /// Joint positions (rad).
    pub q: DVector<f64>,
    /// Joint velocities (rad/s).
    pub qd: DVector<f64>,
}

impl Plant {
    /// A plant from a reference tree, masses and inertias scaled by `mismatch`.
    pub fn new(tree: &Tree, mismatch: f64, gravity: Option<[f64; 3]>) -> anyhow::Result<Plant> {
        let mut tree = tree.clone();
        for l in &mut tree.links {
            l.mass *= mismatch;
            l.inertia *= mismatch;
        }
        let mut model = Model::new(&tree)?;
        if let Some(g) = gravity {
            model.set_gravity(Vector3::new(g[0], g[1], g[2]));
        }
        let n = model.dof();
        Ok(Plant { model, q: DVector::zeros(n), qd: DVector::zeros(n) })
    }

    /// One RK4 step of length `h` from time `t`: applied torque `u` held constant, plus `d(t)`
    /// evaluated at each stage time.
    pub fn rk4(&mut self, t: f64, h: f64, u: &DVector<f64>, d: &dyn Fn(f64) -> DVector<f64>) {
        let f = |t: f64, q: &DVector<f64>, qd: &DVector<f64>| self.model.forward_dynamics(q, qd, &(u + d(t)));
        let (q0, v0) = (&self.q, &self.qd);
        let a1 = f(t, q0, v0);
        let (q2, v2) = (q0 + v0 * (h / 2.0), v0 + &a1 * (h / 2.0));
        let a2 = f(t + h / 2.0, &q2, &v2);
        let (q3, v3) = (q0 + &v2 * (h / 2.0), v0 + &a2 * (h / 2.0));
        let a3 = f(t + h / 2.0, &q3, &v3);
        let (q4, v4) = (q0 + &v3 * h, v0 + &a3 * h);
        let a4 = f(t + h, &q4, &v4);
        let q = q0 + (v0 + &v2 * 2.0 + &v3 * 2.0 + &v4) * (h / 6.0);
        let qd = v0 + (&a1 + &a2 * 2.0 + &a3 * 2.0 + &a4) * (h / 6.0);
        self.q = q;
        self.qd = qd;
    }

    /// Kinetic plus potential energy (J).
    pub fn energy(&self) -> f64 {
        self.model.kinetic_energy(&self.q, &self.qd) + self.model.potential_energy(&self.q)
    }
}

/// One controller sample of a run (all at the sample instant t_k).
#[derive(Clone, Debug)]
pub struct Sample {
    /// Time (s).
    pub t: f64,
    /// True joint positions.
    pub q: [f64; DOF],
    /// Reference positions.
    pub q_ref: [f64; DOF],
    /// Tracking error e = q − q_ref (true state).
    pub e: [f64; DOF],
    /// True disturbance d(t_k).
    pub d: [f64; DOF],
    /// The controller's disturbance estimate (zero for laws without an observer).
    pub d_hat: [f64; DOF],
    /// HOFA's split: compensation and feed-forward u_c (HOFA only).
    pub u_c: Option<[f64; DOF]>,
    /// HOFA's split: state feedback u_f (HOFA only).
    pub u_f: Option<[f64; DOF]>,
    /// The command u the controller returned.
    pub u: [f64; DOF],
}

/// The samples of one law's run.
#[derive(Clone, Debug)]
pub struct Trace {
    /// The law.
    pub law: Law,
    /// One sample per controller step, t = 0, dt, …, duration.
    pub samples: Vec<Sample>,
    /// Number of steps whose status was not OK (non-finite input/result).
    pub bad_steps: usize,
}

enum LawState {
    Hofa(sc::hofa::State),
    Ct(sc::ct::State),
    Pd(sc::pd::State),
    Bs(sc::backstepping::State),
}

/// Runs one law on the scenario, from the robot's reference tree. `progress` is called after
/// each controller sample with the sample index.
pub fn run(tree: &Tree, scenario: &Scenario, law: Law, progress: &mut dyn FnMut(usize)) -> anyhow::Result<Trace> {
    let mut plant = Plant::new(tree, scenario.mismatch, scenario.gravity)?;
    anyhow::ensure!(plant.model.dof() == DOF, "the plant has {} joints, the controller {DOF}", plant.model.dof());
    plant.q = DVector::from_row_slice(&scenario.q0);
    plant.qd = DVector::from_row_slice(&scenario.qd0);
    let mut state = match law {
        Law::Hofa => LawState::Hofa(sc::hofa::init()),
        Law::Ct => LawState::Ct(sc::ct::init()),
        Law::Pd => LawState::Pd(sc::pd::init()),
        Law::Backstepping => LawState::Bs(sc::backstepping::init()),
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(scenario.noise_seed);
    let mut gauss = || {
        // Box–Muller.
        let u1: f64 = 1.0 - rng.random::<f64>();
        let u2: f64 = rng.random::<f64>();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    };
    let n = scenario.steps();
    let h = scenario.dt / scenario.substeps as f64;
    let dist = |t: f64| DVector::from_row_slice(&scenario.disturbance(t));
    let mut samples = Vec::with_capacity(n + 1);
    let mut bad_steps = 0;
    for k in 0..=n {
        let t = k as f64 * scenario.dt;
        let (qr, qdr, qddr) = scenario.reference(t);
        let mut q = [0.0; DOF];
        let mut qd = [0.0; DOF];
        let mut qm = [0.0; DOF];
        let mut qdm = [0.0; DOF];
        for i in 0..DOF {
            q[i] = plant.q[i];
            qd[i] = plant.qd[i];
            qm[i] = q[i];
            qdm[i] = qd[i];
            if scenario.noise > 0.0 {
                qm[i] += scenario.noise * gauss();
                qdm[i] += scenario.noise * gauss();
            }
        }
        let mut u = [0.0; DOF];
        let mut d_hat = [0.0; DOF];
        let (mut u_c, mut u_f) = (None, None);
        let status = match &mut state {
            LawState::Hofa(s) => {
                let st = sc::hofa::step(s, &qm, &qdm, &qr, &qdr, &qddr, &mut u, &mut d_hat);
                let (mut c, mut f) = ([0.0; DOF], [0.0; DOF]);
                sc::hofa::split(&qm, &qdm, &qr, &qdr, &qddr, &d_hat, &mut c, &mut f);
                u_c = Some(c);
                u_f = Some(f);
                st
            }
            LawState::Ct(s) => sc::ct::Ct::step(s, &qm, &qdm, &qr, &qdr, &qddr, &mut u),
            LawState::Pd(s) => sc::pd::Pd::step(s, &qm, &qdm, &qr, &qdr, &qddr, &mut u),
            LawState::Bs(s) => sc::backstepping::Backstepping::step(s, &qm, &qdm, &qr, &qdr, &qddr, &mut u),
        };
        if status.nonfinite() {
            bad_steps += 1;
        }
        let mut e = [0.0; DOF];
        for i in 0..DOF {
            e[i] = q[i] - qr[i];
        }
        samples.push(Sample { t, q, q_ref: qr, e, d: scenario.disturbance(t), d_hat, u_c, u_f, u });
        progress(k);
        if k == n {
            break;
        }
        let mut applied = DVector::from_row_slice(&u);
        if let Some(lim) = &scenario.torque_limits {
            for i in 0..DOF {
                applied[i] = applied[i].clamp(-lim[i], lim[i]);
            }
        }
        for j in 0..scenario.substeps {
            plant.rk4(t + j as f64 * h, h, &applied, &dist);
        }
        anyhow::ensure!(
            plant.q.iter().chain(plant.qd.iter()).all(|x| x.is_finite()),
            "{}: the closed loop diverged (non-finite state) at t = {:.3} s",
            law.label(),
            t
        );
    }
    Ok(Trace { law, samples, bad_steps })
}

/// Summary numbers of one trace. "After 1 s" means samples with t ≥ 1 s.
#[derive(Clone, Debug)]
pub struct Metrics {
    /// The law.
    pub law: Law,
    /// RMS over time of the Euclidean error norm ‖e(t)‖ (rad), whole run.
    pub rms_e: f64,
    /// Max of ‖e(t)‖, whole run.
    pub max_e: f64,
    /// RMS of ‖e(t)‖ for t ≥ 1 s.
    pub rms_e_1s: f64,
    /// Max of ‖e(t)‖ for t ≥ 1 s.
    pub max_e_1s: f64,
    /// RMS of ‖e(t)‖ for t ≥ 2 s (the steady state of the tests).
    pub rms_e_2s: f64,
    /// 2% settling time per joint: the first sample time after which |e_i| stays within
    /// 2% of |e_i(0)| to the end of the run; `None` if it is outside the band at the last sample
    /// (or e_i(0) = 0).
    pub settling: [Option<f64>; DOF],
    /// Peak |u_i| over all joints and samples (N m).
    pub peak_u: f64,
    /// RMS of ‖d − d̂‖ for t ≥ 1 s (N m); `None` for laws without an observer.
    pub rms_obs_1s: Option<f64>,
}

fn norm(v: &[f64; DOF]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

fn rms(it: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = it.fold((0.0, 0usize), |(s, n), x| (s + x * x, n + 1));
    if n == 0 {
        0.0
    } else {
        (s / n as f64).sqrt()
    }
}

/// 2% settling time of joint `i` (see [`Metrics::settling`]).
pub fn settling_time(samples: &[Sample], i: usize) -> Option<f64> {
    let band = 0.02 * samples.first()?.e[i].abs();
    if band == 0.0 {
        return None;
    }
    let last_out = samples.iter().rposition(|s| s.e[i].abs() > band)?;
    samples.get(last_out + 1).map(|s| s.t)
}

impl Metrics {
    /// The metrics of a trace.
    pub fn of(trace: &Trace) -> Metrics {
        let s = &trace.samples;
        let after = |t0: f64| s.iter().filter(move |x| x.t >= t0 - 1e-9);
        let en = |x: &Sample| norm(&x.e);
        let max = |it: &mut dyn Iterator<Item = f64>| it.fold(0.0f64, armgen_runtime::compare::nan_max);
        let mut settling = [None; DOF];
        for (i, st) in settling.iter_mut().enumerate() {
            *st = settling_time(s, i);
        }
        let rms_obs_1s = (trace.law == Law::Hofa).then(|| {
            rms(after(1.0).map(|x| {
                let err: [f64; DOF] = std::array::from_fn(|i| x.d[i] - x.d_hat[i]);
                norm(&err)
            }))
        });
        Metrics {
            law: trace.law,
            rms_e: rms(s.iter().map(en)),
            max_e: max(&mut s.iter().map(en)),
            rms_e_1s: rms(after(1.0).map(en)),
            max_e_1s: max(&mut after(1.0).map(en)),
            rms_e_2s: rms(after(2.0).map(en)),
            settling,
            peak_u: max(&mut s.iter().flat_map(|x| x.u.iter().map(|u| u.abs()))),
            rms_obs_1s,
        }
    }
}
