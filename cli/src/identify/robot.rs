//! The robot both `excite` and `identify` work on: the checked description, the numeric
//! reference of it, and its base parameters (the regrouping K the generated code uses, so that
//! θ here is `<name>_base_params` there).

use anyhow::Context;
use armgen::generate::Checked;
use armgen::params::Parameters;
use armgen_runtime::reference;
use nalgebra::{DMatrix, DVector};
use std::path::{Path, PathBuf};

/// A loaded robot.
pub struct Robot {
    /// The robot file.
    pub path: PathBuf,
    /// The description and derivation model.
    pub checked: Checked,
    /// The numeric reference of the same description.
    pub reference: reference::Model,
    /// Standard and base parameters, the regrouping K.
    pub params: Parameters,
}

impl Robot {
    /// Loads `path` (URDF or DH TOML; `drive` as `generate --drive`, else the default
    /// `<stem>.drive.toml` beside it), builds the reference and finds the base parameters.
    pub fn load(path: &Path, drive: Option<&Path>) -> anyhow::Result<Robot> {
        Robot::load_with(path, drive, None)
    }

    /// [`Robot::load`] with an inertia policy (`strict`, `balance`, `accept`, as `generate
    /// --inertia`; `None`: the default).
    pub fn load_with(path: &Path, drive: Option<&Path>, inertia: Option<&str>) -> anyhow::Result<Robot> {
        let mut config = armgen::Config::new(path);
        if let Some(p) = inertia {
            config.inertia(p.parse()?);
        }
        if let Some(d) = drive {
            config.drive(d);
        }
        let checked = config.load()?;
        // What the inertia policy changed or let through (as `generate` prints it).
        for w in checked.desc.warnings.iter().filter(|w| w.contains("balanced to") || w.contains("--inertia accept")) {
            eprintln!("warning: {w}");
        }
        if checked.model.dof() == 0 {
            return Err(armgen::error::Error::robot(
                path,
                "joints",
                "the robot has no moving joint: there is nothing to excite or identify",
                "give a robot with at least one revolute, continuous or prismatic joint",
            )
            .into());
        }
        let reference = checked.reference()?;
        let regressor = armgen::derive::functions::regressor_function(&checked.model);
        let params = armgen::params::base_parameters(&checked.model, &regressor, path)?;
        for w in &params.warnings {
            eprintln!("warning: {w}");
        }
        let (a, b) = (checked.model.joint_names(), reference.joint_names());
        if a != b {
            anyhow::bail!(
                "{}: the code generator's joint order ({}) differs from the reference's ({}); this is a bug in armgen",
                path.display(),
                a.join(", "),
                b.join(", ")
            );
        }
        Ok(Robot { path: path.to_path_buf(), checked, reference, params })
    }

    /// Number of moving joints.
    pub fn dof(&self) -> usize {
        self.reference.dof()
    }

    /// Joint names in coordinate order.
    pub fn joints(&self) -> Vec<String> {
        self.reference.joint_names()
    }

    /// The base regressor Y_b(q, q̇, q̈) (dof × nbase): the columns of Y that the base
    /// parameters are based on. Exact because Y = Y_b K (τ depends on π only through K π, and
    /// K has the identity on those columns).
    pub fn base_regressor(&self, q: &DVector<f64>, qd: &DVector<f64>, qdd: &DVector<f64>) -> DMatrix<f64> {
        let y = self.reference.regressor(q, qd, qdd);
        DMatrix::from_fn(y.nrows(), self.params.base.len(), |r, c| y[(r, self.params.base[c])])
    }

    /// Position limits of every joint, `None` where the robot file gives none (or a continuous
    /// joint).
    pub fn position_limits(&self) -> Vec<Option<(f64, f64)>> {
        self.checked
            .model
            .bodies
            .iter()
            .map(|b| match (b.limits.lower, b.limits.upper) {
                (Some(lo), Some(hi)) if lo < hi && !b.continuous => Some((lo, hi)),
                _ => None,
            })
            .collect()
    }

    /// Velocity limits of every joint (`None` where the file gives none).
    pub fn velocity_limits(&self) -> Vec<Option<f64>> {
        self.checked.model.bodies.iter().map(|b| b.limits.velocity.filter(|v| *v > 0.0)).collect()
    }
}

/// Reads a whole text file with the path in the error.
pub fn read(path: &Path) -> anyhow::Result<String> {
    let bytes = armgen::files::read_regular(path, "input file", armgen::front::MAX_INPUT_BYTES, "give a smaller file")?;
    String::from_utf8(bytes).with_context(|| format!("{}: not UTF-8 text", path.display()))
}
