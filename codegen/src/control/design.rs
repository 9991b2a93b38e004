//! The generation-time design, in f64 (nalgebra): everything constant about the controllers is
//! computed and checked here, once, so the run-time step needs no inverse and no eigenvalue
//! assignment.
//!
//! * The law-independent part ([`Base`]): the input matrix B (the paper's constraint 2, |B| ≠ 0:
//!   nonsingular and conditioned) and B⁻¹, the torque limits, the safe torque.
//! * Each law the spec asks for designs itself ([`super::law::LawSpec::design`]: HOFA's Ā and
//!   observer, the baselines' gains and ramps).
//! * The analyses: every constant finite, with the kernels traced once ([`super::analysis::finite`]),
//!   and the robustness margins of every law ([`super::analysis::margins`]).
//!
//! Every failure is an [`crate::error::Error::Robot`] naming the spec file and key, the offending value and a
//! fix. Nothing is written on failure: the design runs before any output is generated.

use super::analysis::{finite, margins};
use super::common::{condition, lt, Base, Ctx, TorqueLimits, DEFAULT_SPEED};
use super::law::{DesignCx, LawDesign, LawSpec, Traced};
use super::registry::Kind;
use super::spec::Spec;
use crate::error::Result;
use crate::ir::schedule::Function;
use crate::model::Model;
use armgen_runtime::compare::max_of;
use armgen_runtime::reference::Model as Reference;
use nalgebra::{DMatrix, DVector};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// One designed law, traced once.
#[derive(Clone, Debug)]
pub struct Designed {
    /// Which law.
    pub kind: Kind,
    /// Its design.
    pub design: Arc<dyn LawDesign>,
    /// Its kernel and step plan.
    pub traced: Arc<Traced>,
    /// The extra functions printed next to its step ([`LawDesign::extras`]).
    pub extras: Vec<Function>,
}

/// Everything the controller trace needs, computed and checked.
#[derive(Clone, Debug)]
pub struct Design {
    /// dt, B, limits, safe torque.
    pub base: Base,
    /// The designed laws, in registry order.
    pub laws: Vec<Designed>,
    /// What was checked and measured, and which defaults were used (one line each).
    pub notes: Vec<String>,
    /// Robustness margins of every designed controller ([`super::analysis::margins`]).
    pub margins: Vec<margins::Margins>,
    /// Gains K_o of the momentum observer (`None`: not generated).
    pub momentum_gain: Option<Vec<f64>>,
    /// What redesigning one law needs (the margins' remedy search).
    redo: Arc<Redo>,
}

/// The inputs of a law's design, kept to redesign it with scaled gains or another dt.
#[derive(Debug)]
struct Redo {
    specs: Vec<Arc<dyn LawSpec>>,
    model: Model,
    robot: PathBuf,
    default_spec: bool,
    source: Option<String>,
}

impl Redo {
    /// Law `kind` designed again with its gains' bandwidth × α ([`LawSpec::scaled`]) and sample
    /// period `dt` (`None`: the law does not scale, or the design fails).
    fn redesign(
        &self,
        base: &Base,
        reference: &Reference,
        kind: Kind,
        alpha: f64,
        dt: f64,
    ) -> Option<(Base, Arc<dyn LawDesign>)> {
        let mut specs = self.specs.clone();
        let i = specs.iter().position(|s| Kind::from_law(s.law()) == kind)?;
        if alpha != 1.0 {
            specs[i] = specs[i].scaled(alpha)?.0;
        }
        let base = Base { dt, ..base.clone() };
        let path = base.spec.clone().unwrap_or_else(|| PathBuf::from("(default controller)"));
        let cx = Ctx { path: &path };
        let mut notes = Vec::new();
        let mut d = DesignCx {
            cx: &cx,
            model: &self.model,
            reference,
            robot: &self.robot,
            base: &base,
            specs: &specs,
            default_spec: self.default_spec,
            notes: &mut notes,
        };
        let law = specs[i].design(&mut d).ok()?;
        Some((base, law))
    }

    /// How law `kind`'s gains scale ([`LawSpec::scaled`]; `None`: they do not).
    fn gain_how(&self, kind: Kind) -> Option<&'static str> {
        let s = self.specs.iter().find(|s| Kind::from_law(s.law()) == kind)?;
        s.scaled(1.0).map(|(_, how)| how)
    }
}

impl std::ops::Deref for Design {
    type Target = Base;
    fn deref(&self) -> &Base {
        &self.base
    }
}

impl Design {
    /// The designed law `kind` (`None` if the spec does not generate it).
    pub fn get(&self, kind: Kind) -> Option<&Designed> {
        self.laws.iter().find(|l| l.kind == kind)
    }

    /// The design of law type `T` (e.g. [`super::law::hofa::HofaDesign`]).
    pub fn law<T: 'static>(&self) -> Option<&T> {
        self.laws.iter().find_map(|l| l.design.as_any().downcast_ref::<T>())
    }

    /// True when the design contains law `kind`.
    pub fn has(&self, kind: Kind) -> bool {
        self.get(kind).is_some()
    }

    /// The reference implementation of law `kind` (`None` if not designed).
    pub fn reference_law(&self, kind: Kind) -> Option<Arc<dyn armgen_runtime::reference::control::Law>> {
        self.get(kind).map(|l| l.design.reference())
    }

    /// The joint-speed bound of the design (the observer's, where a law has one; else the robot
    /// file's `<limit velocity>`, [`DEFAULT_SPEED`] where it gives none).
    pub fn velocity_bound(&self, model: &Model) -> Vec<f64> {
        self.laws.iter().find_map(|l| l.design.velocity_bound().map(|v| v.to_vec())).unwrap_or_else(|| {
            model
                .bodies
                .iter()
                .map(|b| b.limits.velocity.filter(|s| s.is_finite() && *s >= 0.0).unwrap_or(DEFAULT_SPEED))
                .collect()
        })
    }

    /// The margins of law `kind` at the operating points (q*, q̇*) given (e.g. states along a
    /// simulated run); see [`margins::compute_at`].
    pub fn margins_at(
        &self,
        reference: &Reference,
        kind: Kind,
        at: &[(DVector<f64>, DVector<f64>)],
    ) -> Option<margins::Margins> {
        let redesign = |alpha: f64, dt: f64| self.redo.redesign(&self.base, reference, kind, alpha, dt);
        let search = self.search(kind, &redesign);
        margins::compute_at(&self.base, &*self.get(kind)?.design, reference, at, Some(&search))
    }

    /// The margins of law `kind` along a reference trajectory; see [`margins::compute_along`].
    pub fn margins_along(
        &self,
        reference: &Reference,
        kind: Kind,
        at: &[(DVector<f64>, DVector<f64>, DVector<f64>)],
    ) -> Option<margins::Margins> {
        let redesign = |alpha: f64, dt: f64| self.redo.redesign(&self.base, reference, kind, alpha, dt);
        let search = self.search(kind, &redesign);
        margins::compute_along(&self.base, &*self.get(kind)?.design, reference, at, Some(&search))
    }

    /// Law `kind` designed again with its gains' bandwidth × α and sample period `dt` (what the
    /// margins' remedy search analyses); `None` when the law's gains do not scale or the design
    /// fails.
    pub fn redesigned(
        &self,
        reference: &Reference,
        kind: Kind,
        alpha: f64,
        dt: f64,
    ) -> Option<(Base, Arc<dyn LawDesign>)> {
        self.redo.redesign(&self.base, reference, kind, alpha, dt)
    }

    fn search<'a>(&self, kind: Kind, redesign: &'a margins::Redesign<'a>) -> margins::Search<'a> {
        margins::Search { redesign, gain_how: self.redo.gain_how(kind), source: self.redo.source.clone() }
    }
}

/// B and B⁻¹ (`None`: identity).
type InputMatrix = (Option<DMatrix<f64>>, Option<DMatrix<f64>>);

struct Checker<'a> {
    cx: Ctx<'a>,
    model: &'a Model,
    notes: Vec<String>,
}

/// Runs the design for `spec` on `model` (`reference`: the numeric reference of the same robot;
/// `robot`: its file, for messages about the robot itself): the base, the laws the spec asks
/// for, the finiteness check (which traces each law once) and the margins.
pub fn design(spec: &Spec, model: &Model, reference: &Reference, robot: &Path) -> Result<Design> {
    let default_path = PathBuf::from("(default controller)");
    let path = spec.path.clone().unwrap_or(default_path);
    let mut ck = Checker { cx: Ctx { path: &path }, model, notes: Vec::new() };
    if spec.path.is_none() {
        ck.notes.push(format!(
            "no controller spec: using the default (dt = {} s; see docs/controllers.md, \"Controller spec\")",
            spec.dt
        ));
    }
    let n = model.dof();
    let (input_matrix, input_matrix_inv) = ck.input_matrix(spec)?;
    let limits = ck.limits(spec, input_matrix.is_some())?;
    let base = Base {
        spec: spec.path.clone(),
        dof: n,
        dt: spec.dt,
        input_matrix,
        input_matrix_inv,
        limits,
        safe_torque: spec.safe_torque,
    };
    let Checker { cx, mut notes, .. } = ck;
    let mut designs = Vec::new();
    for s in &spec.laws {
        let mut d = DesignCx {
            cx: &cx,
            model,
            reference,
            robot,
            base: &base,
            specs: &spec.laws,
            default_spec: spec.path.is_none(),
            notes: &mut notes,
        };
        designs.push(s.design(&mut d)?);
    }
    let traced = finite::check(&base, &designs, model, &cx)?;
    let laws: Vec<Designed> = designs
        .into_iter()
        .zip(traced)
        .map(|(design, (traced, extras))| Designed {
            kind: Kind::from_law(design.law()),
            design,
            traced: Arc::new(traced),
            extras,
        })
        .collect();
    let redo = Arc::new(Redo {
        specs: spec.laws.clone(),
        model: model.clone(),
        robot: robot.to_path_buf(),
        default_spec: spec.path.is_none(),
        source: spec.source.clone(),
    });
    let mut design =
        Design { base, laws, notes, margins: Vec::new(), momentum_gain: spec.momentum_observer.clone(), redo };
    let vmax = design.velocity_bound(model);
    design.margins = design
        .laws
        .iter()
        .filter_map(|l| {
            let redesign = |alpha: f64, dt: f64| design.redo.redesign(&design.base, reference, l.kind, alpha, dt);
            let search = design.search(l.kind, &redesign);
            margins::compute(&design.base, &*l.design, model, reference, &vmax, Some(&search))
        })
        .collect();
    for m in &design.margins {
        design.notes.push(m.note());
    }
    margins::require(&design.margins, &spec.margins, &cx)?;
    if let Some(k) = &design.momentum_gain {
        design.notes.push(format!(
            "momentum observer: K_o = {k:?} 1/s: r follows an external torque with the lag 1/K_o (K_o dt <= {:.3})",
            max_of(k.iter()) * design.dt
        ));
    }
    Ok(design)
}

impl Checker<'_> {
    fn input_matrix(&mut self, spec: &Spec) -> Result<InputMatrix> {
        let Some(b) = &spec.input_matrix else { return Ok((None, None)) };
        let n = self.model.dof();
        if *b == DMatrix::identity(n, n) {
            return Ok((None, None));
        }
        let cond = condition(b);
        if !lt(cond, 1e12) {
            return Err(self.cx.err(
                "input_matrix",
                format!(
                    "B is singular or nearly so (condition number {cond:.3e}): the fully-actuated design needs \
                     |B| ≠ 0 (the paper's constraint 2)"
                ),
                "give an invertible input matrix (every joint driven by its own independent actuator input)",
            ));
        }
        let inv = b
            .clone()
            .try_inverse()
            .ok_or_else(|| self.cx.err("input_matrix", "B could not be inverted", "give an invertible input matrix"))?;
        self.notes.push(format!("input matrix B: condition number {cond:.3e}; B⁻¹ embedded as constants"));
        Ok((Some(b.clone()), Some(inv)))
    }

    fn limits(&mut self, spec: &Spec, has_b: bool) -> Result<Vec<f64>> {
        let n = self.model.dof();
        match &spec.torque_limits {
            TorqueLimits::Off => {
                self.notes.push("torque limits: off (torque_limits = false), no saturation".into());
                Ok(vec![f64::INFINITY; n])
            }
            TorqueLimits::Given(l) => {
                self.notes.push(format!("torque limits (spec): {l:?}"));
                Ok(l.clone())
            }
            TorqueLimits::Robot => {
                if has_b {
                    return Err(self.cx.err(
                        "torque_limits",
                        "with an input_matrix the limits apply to the actuator command u, not to the joint \
                         torques the robot file's <limit effort> gives",
                        "give torque_limits = [...] in actuator units, or torque_limits = false",
                    ));
                }
                let mut out = Vec::with_capacity(n);
                for b in &self.model.bodies {
                    match b.limits.effort {
                        Some(e) if e > 0.0 && e.is_finite() => out.push(e),
                        other => {
                            if spec.path.is_none() {
                                self.notes.push(format!(
                                    "torque limits: joint \"{}\" has no positive <limit effort>, so the default \
                                     controller does not saturate",
                                    b.joint
                                ));
                                return Ok(vec![f64::INFINITY; n]);
                            }
                            return Err(self.cx.err(
                                "torque_limits",
                                format!(
                                    "torque_limits defaults to the robot file's efforts, but joint \"{}\" has {}",
                                    b.joint,
                                    match other {
                                        Some(e) => format!("effort {e}"),
                                        None => "no <limit effort>".into(),
                                    }
                                ),
                                "give torque_limits = [...] (inf for none), or torque_limits = false",
                            ));
                        }
                    }
                }
                self.notes.push(format!("torque limits (robot file <limit effort>): {out:?}"));
                Ok(out)
            }
        }
    }
}

#[cfg(test)]
mod margin_tests {
    //! The margins ([`super::margins`]) against closed forms.
    use super::*;
    use margins::{MAX_DELAY, SCALE_RANGE};
    use std::path::Path;

    /// One prismatic joint along z, no gravity: the plant is the double integrator m q̈ = u.
    fn slider(mass: f64) -> crate::generate::Checked {
        let text = format!(
            "name = \"slider\"\nconvention = \"modified\"\ngravity = [0.0, 0.0, 0.0]\n[[link]]\nname = \"l1\"\n\
             joint = \"j1\"\ntype = \"prismatic\"\na = 0.0\nalpha = 0.0\nd = 0.0\ntheta = 0.0\nmass = {mass}\n\
             com = [0.0, 0.0, 0.0]\nvelocity = 1.0\ninertia = {{ ixx = 0.01, iyy = 0.01, izz = 0.01 }}\n"
        );
        let desc = crate::front::dh::parse(Path::new("slider.toml"), &text).unwrap();
        crate::generate::Checked::new(desc).unwrap()
    }

    fn design(robot: &crate::generate::Checked, spec: &str) -> crate::Result<Design> {
        let path = Path::new("slider.control.toml");
        let spec = crate::control::spec::Spec::parse(spec, path, &robot.model)?;
        let reference = robot.reference()?;
        crate::control::design::design(&spec, &robot.model, &reference, Path::new("slider.toml"))
    }

    /// PD u = −kp e − kd ė on the sampled double integrator s m q̈ = u (ZOH, period dt): the
    /// closed-loop characteristic polynomial is z² − (2 − α/2 − β) z + (1 + α/2 − β) with
    /// α = kp dt² / (s m), β = kd dt / (s m), and Jury's conditions reduce to kd > kp dt / 2
    /// and β < 2, i.e. s > kd dt / (2 m) with no upper bound. The computed range matches.
    #[test]
    fn pd_on_a_double_integrator_matches_jury() {
        let (m, dt, kp, kd) = (2.0, 0.01, 100.0, 20.0);
        let robot = slider(m);
        let d = design(&robot, &format!("dt = {dt}\ntorque_limits = false\n[pd]\nkp = [{kp}]\nkd = [{kd}]\n")).unwrap();
        let pd = d.margins.iter().find(|x| x.kind == Kind::of("pd").unwrap()).unwrap();
        let (lo, hi) = pd.inertia_scale.unwrap();
        let want = kd * dt / (2.0 * m);
        assert!(((lo - want) / want).abs() < 2e-3, "lo = {lo}, Jury {want}");
        assert_eq!(hi, SCALE_RANGE);
        // The nominal radius is the largest root's modulus of the polynomial above (s = 1).
        let (a, b) = (kp * dt * dt / m, kd * dt / m);
        let (tr, det) = (2.0 - a / 2.0 - b, 1.0 + a / 2.0 - b);
        let disc = tr * tr - 4.0 * det;
        let rho = if disc < 0.0 { det.sqrt() } else { (tr.abs() + disc.sqrt()) / 2.0 };
        assert!((pd.nominal_radius - rho).abs() < 1e-6, "{} vs {rho}", pd.nominal_radius);
        // One sample of delay: z (z² − T z + D) + … — checked against the same loop stepped.
        assert!(pd.delay_samples.is_some());
        assert!(d.notes.iter().any(|n| n.starts_with("pd margins") && n.contains("inertia")), "{:?}", d.notes);
    }

    /// The delay margin is where the delayed loop, stepped sample by sample (exact ZOH of the
    /// double integrator, PD, K samples of delay), stops decaying.
    #[test]
    fn delay_margin_matches_the_stepped_loop() {
        let (m, dt, kp, kd) = (1.0, 0.01, 400.0, 15.0);
        let robot = slider(m);
        let d = design(&robot, &format!("dt = {dt}\ntorque_limits = false\n[pd]\nkp = [{kp}]\nkd = [{kd}]\n")).unwrap();
        let k = d.margins.iter().find(|x| x.kind == Kind::of("pd").unwrap()).unwrap().delay_samples.unwrap();
        assert!(k < MAX_DELAY, "the test needs a finite margin: {k}");
        let grows = |delay: usize| {
            let (mut x, mut v) = (1.0f64, 0.0f64);
            let mut buf = std::collections::VecDeque::from(vec![0.0; delay]);
            let mut peak: f64 = 0.0;
            for step in 0..20_000 {
                buf.push_back(-kp * x - kd * v);
                let u = buf.pop_front().unwrap();
                x += v * dt + u / m * dt * dt / 2.0;
                v += u / m * dt;
                if step > 19_000 {
                    peak = peak.max(x.abs());
                }
            }
            peak > 1.0
        };
        assert!(!grows(k), "delay {k} should be stable");
        assert!(grows(k + 1), "delay {} should be unstable", k + 1);
    }

    /// Joint limits spanning ±1e308 reach the design's state sampling without a panic: a slide is
    /// sampled over the metre around zero, a revolute joint over one turn, and the design runs.
    #[test]
    fn huge_joint_limits_are_sampled_within_reach() {
        use crate::control::common::sample_positions;
        use crate::model::Motion;
        let mut robot = slider(2.0);
        robot.model.bodies[0].limits.lower = Some(-1e308);
        robot.model.bodies[0].limits.upper = Some(1e308);
        let qs = sample_positions(&robot.model, 16, 7);
        assert!(qs.iter().all(|q| q[0].abs() <= 0.5), "{qs:?}");
        let d = design(&robot, "dt = 0.01\ntorque_limits = false\n[pd]\nkp = [100.0]\nkd = [20.0]\n").unwrap();
        assert!(d.margins.iter().all(|m| m.nominal_radius < 1.0), "{:?}", d.margins);
        robot.model.bodies[0].motion = Motion::Revolute;
        let qs = sample_positions(&robot.model, 16, 7);
        assert!(qs.iter().all(|q| q[0].abs() <= std::f64::consts::PI), "{qs:?}");
    }

    /// A spec's required margins: met → fine; not met → an error naming the law and the key.
    #[test]
    fn required_margins_are_enforced() {
        let robot = slider(2.0);
        let base = "dt = 0.01\ntorque_limits = false\n[pd]\nkp = [100.0]\nkd = [20.0]\n";
        design(&robot, &format!("{base}[margins]\ninertia_scale = [0.4, 2.0]\n")).unwrap();
        let e = design(&robot, &format!("{base}[margins]\ninertia_scale = [0.01, 2.0]\n")).unwrap_err().to_string();
        assert!(e.contains("margins.inertia_scale") && e.contains("fix"), "{e}");
        let e = design(&robot, &format!("{base}[margins]\ninertia_scale = [2.0, 3.0]\n")).unwrap_err().to_string();
        assert!(e.contains("0 < lo <= 1 <= hi"), "{e}");
        let e = design(&robot, &format!("{base}[margins]\ndelay_samples = 10\n")).unwrap_err().to_string();
        assert!(e.contains("margins.delay_samples") && e.contains("samples of actuation delay"), "{e}");
    }
}

#[cfg(test)]
mod plan_tests {
    use crate::control::law::trace;
    use crate::control::plan::{FieldType, Sink, Source};
    use crate::control::Kind;
    use crate::ir::schedule::Shape;

    /// Every kernel parameter has exactly one binding, signals keep their names, state reads
    /// have the field's length, and the seed spec's laws declare what their step needs.
    #[test]
    fn plans_bind_every_kernel_parameter() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let mut gen = crate::Config::new(root.join("urdf/sagittarius.toml"));
        gen.controller(root.join("urdf/sagittarius.control.toml"));
        let robot = gen.load().unwrap();
        let design = &gen.design(&robot).unwrap().unwrap();
        let model = robot.model;
        let n = model.dof();
        assert_eq!(design.laws.len(), 4, "the seed spec designs hofa, ct, pd and backstepping");
        let params = crate::params::base_parameters(
            &model,
            &crate::derive::functions::regressor_function(&model),
            &robot.desc.source,
        )
        .unwrap();
        let runtimes = [None, Some(params.base.as_slice())];
        for (l, runtime) in design.laws.iter().flat_map(|l| runtimes.iter().map(move |r| (l, *r))) {
            let kind = l.kind;
            let t = trace(&*l.design, &model, &design.base, runtime);
            let (k, p) = (&t.kernel, &t.plan);
            assert_eq!(k.inputs.len(), p.inputs.len(), "{kind:?}");
            assert_eq!(k.outputs.len(), p.outputs.len(), "{kind:?}");
            for (param, source) in k.inputs.iter().zip(&p.inputs) {
                let len = match param.shape {
                    Shape::Vector(l) => l,
                    Shape::Matrix(..) => panic!("{kind:?}: matrix input {}", param.name),
                };
                match *source {
                    Source::Signal(s) => assert_eq!((param.name.as_str(), len), (s.name(), n)),
                    Source::Ramps => assert_eq!(len, p.ramps.len()),
                    Source::Params => {
                        assert_eq!((param.name.as_str(), Some(len)), ("theta", runtime.map(<[usize]>::len)))
                    }
                    Source::Field(f) => {
                        let want = if p.field(f).ty == FieldType::Flag { 1 } else { n };
                        assert_eq!(len, want, "{kind:?} {}", param.name);
                    }
                }
            }
            assert_eq!(p.output(Sink::Command), Some(0));
            assert_eq!(p.output(Sink::Raw), Some(1));
            let observer = kind == Kind::of("hofa").unwrap();
            assert_eq!(p.estimate.is_some(), observer, "{kind:?}");
            assert_eq!(p.safe_applied.is_some(), observer, "{kind:?}");
            // Every committed field is read back by the next step (else the commit is dead).
            for s in &p.outputs {
                if let Sink::Commit { field, .. } = *s {
                    assert!(
                        p.inputs.contains(&Source::Field(field)),
                        "{kind:?}: {} is never read",
                        p.field(field).name
                    );
                }
            }
            let ramps = match kind.id() {
                "pd" => 2,           // kp_ramp, kd_ramp
                "backstepping" => 2, // c0_ramp, c1_ramp (c2 has none)
                _ => 0,
            };
            assert_eq!(p.ramps.len(), ramps, "{kind:?}");
        }
    }
}
