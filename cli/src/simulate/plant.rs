//! The plant: the reference forward dynamics, integrated by fixed-step RK4 (see the module docs
//! of [`super`]).

use super::*;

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
    /// A plant from a reference tree, masses and inertias scaled by `mass_scale`.
    pub fn new(tree: &Tree, mass_scale: f64, gravity: Option<[f64; 3]>) -> anyhow::Result<Plant> {
        let mut tree = tree.clone();
        for l in &mut tree.links {
            l.mass *= mass_scale;
            l.inertia *= mass_scale;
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
