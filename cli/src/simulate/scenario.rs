//! What to simulate: the reference trajectory, the initial state, the disturbance, the
//! sampling and the plant mismatch ([`Scenario`]), and the scenario table's variants.

use super::*;

/// The reference trajectory: q_ref,i(t) = offset_i + amp_i cos(w t) for even i, sin for odd i.
#[derive(Clone, Debug)]
pub struct Reference {
    /// Offset per joint.
    pub offset: Vec<f64>,
    /// Amplitude per joint.
    pub amp: Vec<f64>,
    /// Angular frequency (rad/s).
    pub w: f64,
}

/// What to simulate. [`Scenario::seed`] is the seed experiment.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// Simulated time (s).
    pub duration: f64,
    /// Controller sample time (s); the controllers were designed for the spec's dt.
    pub dt: f64,
    /// RK4 steps per controller sample.
    pub substeps: usize,
    /// Plant masses and inertias = nominal × this factor (1 = exact model).
    pub mass_scale: f64,
    /// Samples of actuation delay: the command of sample k is applied over sample k + delay
    /// (zero torque before the first one arrives).
    pub delay: usize,
    /// Standard deviation of the Gaussian noise added to measured q (rad) and q̇ (rad/s).
    pub noise: f64,
    /// Seed of the noise generator (runs are deterministic).
    pub noise_seed: u64,
    /// Disturbance d_i(t) = amp_i sin(6 t) (first `cos_from` joints) or amp_i cos(6 t) (the rest).
    pub disturbance: Vec<f64>,
    /// Joints from this index on have a cosine disturbance.
    pub cos_from: usize,
    /// Clip the applied torque at these limits (the controllers' own limits).
    pub torque_limits: Option<Vec<f64>>,
    /// Hold the reference at q_ref(0) with zero velocity (set-point regulation).
    pub setpoint: bool,
    /// Rate-limit the reference the controller sees to these speeds (rad/s or m/s per joint),
    /// starting from the measured q(0): a reference prefilter against the torque spike of a large
    /// initial error. `None`: the reference as is.
    pub velocity_limit: Option<Vec<f64>>,
    /// Plant gravity (root frame, m/s²); `None` keeps the robot file's.
    pub gravity: Option<[f64; 3]>,
    /// The reference.
    pub reference: Reference,
    /// Initial joint positions.
    pub q0: Vec<f64>,
    /// Initial joint velocities.
    pub qd0: Vec<f64>,
}

impl Scenario {
    /// The seed experiment: 5 s at 1 ms, exact model, no noise, disturbance on, no limits,
    /// sinusoid references, q(0) = [0.2, -2, -1.5, 2.5, 3, -1], q̇(0) = 0.
    pub fn seed() -> Scenario {
        Scenario {
            duration: 5.0,
            dt: 1e-3,
            substeps: 10,
            mass_scale: 1.0,
            delay: 0,
            noise: 0.0,
            noise_seed: 1,
            disturbance: vec![20.0, 40.0, 10.0, 2.0, 0.5, 0.1],
            cos_from: 3,
            torque_limits: None,
            setpoint: false,
            velocity_limit: None,
            gravity: None,
            reference: Reference { offset: vec![0.0; DOF], amp: vec![0.1, 0.3, 0.5, 0.7, 0.9, 1.5], w: 0.6 },
            q0: vec![0.2, -2.0, -1.5, 2.5, 3.0, -1.0],
            qd0: vec![0.0; DOF],
        }
    }

    /// The scenario for `robot`: the seed experiment for the bundled arm (a 6-DOF robot named
    /// sagittarius), else a generic one of the same shape — per joint a sinusoid of amplitude
    /// 0.3 (or a quarter of the joint's range, if smaller) about the middle of its range (0
    /// without limits), q(0) = q_ref(0) + 0.2 (alternating sign, within the limits), and a
    /// disturbance of 5% of the joint's effort limit (1 N m without one) at 6 rad/s.
    pub fn for_robot(robot: &Checked, dt: f64) -> Scenario {
        let mut sc = Scenario::seed();
        sc.dt = dt;
        let n = robot.model.dof();
        if n == DOF && robot.desc.name == "sagittarius" {
            return sc;
        }
        let mut offset = vec![0.0; n];
        let mut amp = vec![0.3f64; n];
        let mut q0 = vec![0.0; n];
        let mut dist = vec![1.0; n];
        for (i, b) in robot.model.bodies.iter().enumerate() {
            let l = &b.limits;
            if let (Some(lo), Some(hi)) = (l.lower, l.upper) {
                if lo.is_finite() && hi.is_finite() && hi > lo {
                    offset[i] = 0.5 * (lo + hi);
                    amp[i] = amp[i].min(0.25 * (hi - lo));
                }
            }
            let r0 = offset[i] + if i % 2 == 0 { amp[i] } else { 0.0 };
            let step = if i % 2 == 0 { 0.2 } else { -0.2 };
            q0[i] = match (l.lower, l.upper) {
                (Some(lo), Some(hi)) if lo.is_finite() && hi.is_finite() => (r0 + step).clamp(lo, hi),
                _ => r0 + step,
            };
            if let Some(e) = l.effort.filter(|e| e.is_finite() && *e > 0.0) {
                dist[i] = 0.05 * e;
            }
        }
        sc.reference = Reference { offset, amp, w: 0.6 };
        sc.q0 = q0;
        sc.qd0 = vec![0.0; n];
        sc.disturbance = dist;
        sc.cos_from = n;
        sc
    }

    /// Degrees of freedom.
    pub fn dof(&self) -> usize {
        self.q0.len()
    }

    /// The reference (q_ref, q̇_ref, q̈_ref) at time `t` (before any velocity limiting).
    pub fn reference(&self, t: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let n = self.dof();
        let t = if self.setpoint { 0.0 } else { t };
        let r = &self.reference;
        let (s, c) = (r.w * t).sin_cos();
        let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        for i in 0..n {
            // Joints 1, 3, 5, … follow a cosine, 2, 4, 6, … a sine.
            let (p, v, a) = if i % 2 == 0 { (c, -r.w * s, -r.w * r.w * c) } else { (s, r.w * c, -r.w * r.w * s) };
            q[i] = r.offset[i] + r.amp[i] * p;
            if !self.setpoint {
                qd[i] = r.amp[i] * v;
                qdd[i] = r.amp[i] * a;
            }
        }
        (q, qd, qdd)
    }

    /// The disturbance d(t) (N m).
    pub fn disturbance(&self, t: f64) -> Vec<f64> {
        let (s, c) = (6.0 * t).sin_cos();
        self.disturbance.iter().enumerate().map(|(i, a)| a * if i < self.cos_from { s } else { c }).collect()
    }

    /// Turns the disturbance off.
    pub fn no_disturbance(&mut self) {
        self.disturbance.iter_mut().for_each(|d| *d = 0.0);
    }

    /// Number of controller samples after t = 0.
    pub fn steps(&self) -> usize {
        (self.duration / self.dt).round() as usize
    }
}

/// Standard deviation of the measurement noise of the "noise" scenario (rad, rad/s).
pub const SCENARIO_NOISE: f64 = 1e-3;

/// The scenario table's variants of `base`: (name, scenario) — as given, no disturbance,
/// measurement noise σ = [`SCENARIO_NOISE`], plant mass ×0.5 and ×2, one sample of actuation delay.
pub fn scenario_variants(base: &Scenario) -> Vec<(&'static str, Scenario)> {
    let v = |f: &dyn Fn(&mut Scenario)| {
        let mut s = base.clone();
        f(&mut s);
        s
    };
    vec![
        ("seed experiment", base.clone()),
        ("no disturbance", v(&|s| s.no_disturbance())),
        ("noise σ = 1e-3", v(&|s| s.noise = SCENARIO_NOISE)),
        ("plant mass ×0.5", v(&|s| s.mass_scale = 0.5)),
        ("plant mass ×2", v(&|s| s.mass_scale = 2.0)),
        ("one sample delay", v(&|s| s.delay = 1)),
    ]
}
