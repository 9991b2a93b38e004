//! `armgen identify ROBOT DATA.csv... --payload LINK`: the inertial parameters of a payload (a
//! tool, a gripper, a load) rigidly fixed to LINK, with the arm's own parameters held fixed.
//!
//! Model. The payload's 10 standard parameters π_p = `[m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy,
//! I_xz, I_yz, I_zz]` (I about LINK's origin, in LINK's axes) add linearly to the parameters of the
//! moving body that carries LINK (LINK itself when a moving joint's child, else the link it is
//! welded to by fixed joints: π_body += T π_p, T the constant 10 × 10 change of frame from LINK to
//! that body's link frame). So `τ − τ_arm(q, q̇, q̈) = Y_body(q, q̇, q̈) T π_p`, with Y_body the
//! body's 10 columns of the reference regressor (`armgen_runtime::reference`, independent of the
//! code generator's symbolic path) and τ_arm the arm's model (the robot file with its drive file:
//! the nominal one, or one `armgen identify` wrote). With `--unloaded` (logs of the same motions
//! without the payload) the left side is `τ_loaded − τ_unloaded` instead, from which the arm's own
//! model errors and friction cancel; the states are the loaded log's.
//!
//! Fit: the excitation of the ten columns is checked first (column-scaled condition number of
//! the stacked Y_body T, at most [`MAX_CONDITION`]); then the two-step weighted least squares of
//! [`fit::wls`] (per-joint noise weights), then the physically consistent estimate by the
//! interior-point method of [`fit::Consistent`] on one body (pseudo-inertia positive definite:
//! m > 0, the inertia about the centre of mass positive definite with its triangle
//! inequalities), with K the identity on the ten parameters and the regularisation toward the
//! least-squares estimate itself (the solver's four drive slots of that body are unused and
//! dropped). Standard errors of m, c and the inertia about the centre of mass: the delta method
//! (the Jacobian of the map π_p → (m, c, I_c) at the consistent estimate) on the covariance of the
//! least-squares estimate.
//!
//! Outputs (all checked first, written together, nothing when anything fails): `payload.toml`,
//! `payload_report.md`, and with `--write-urdf` `<stem>.payload.urdf` (the robot file with the
//! payload as a fixed child link `<LINK>_payload`, read back and checked) and its drive file
//! `<stem>.payload.drive.toml` (the arm's drive train, so that `generate` finds it beside it).

use super::robot::Robot;
use super::{data, fit, rms, write, Log, Options};
use armgen::error::Error;
use nalgebra::{DMatrix, DVector, Matrix3, SMatrix, Vector3};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The payload options of `armgen identify` (on its command line with the others).
#[derive(Clone, Debug, Default, clap::Args)]
pub struct PayloadOptions {
    /// Identify a payload rigidly fixed to this link (mass, centre of mass, inertia) with the
    /// arm's parameters fixed (those of the robot file and its drive file: the nominal ones, or an
    /// identified robot file); writes payload.toml and payload_report.md.
    #[arg(long, value_name = "LINK")]
    pub payload: Option<String>,
    /// With --payload: logs of the same motions without the payload, one per DATA.csv in the
    /// same order; the fit is then on τ_loaded − τ_unloaded (the arm's own model errors cancel).
    #[arg(long, num_args = 1.., value_name = "FILE.csv", action = clap::ArgAction::Append)]
    pub unloaded: Vec<PathBuf>,
    /// With --payload and a URDF robot: also write `<stem>.payload.urdf` (the payload as a fixed
    /// child link `<LINK>_payload` of LINK) and its drive file into --out.
    #[arg(long)]
    pub write_urdf: bool,
}

/// Names of the payload's 10 parameters (about LINK's origin, in LINK's axes).
pub const NAMES: [&str; 10] = ["m", "mcx", "mcy", "mcz", "ixx", "ixy", "iyy", "ixz", "iyz", "izz"];

/// Largest column-scaled condition number of the stacked payload regressor accepted: beyond it
/// some combination of the ten parameters is amplified from the noise beyond use.
pub const MAX_CONDITION: f64 = 1e5;

/// Where a payload fixed to a link enters the regressor.
#[derive(Clone, Debug)]
pub struct Attachment {
    /// The link the payload is fixed to.
    pub link: String,
    /// The moving body (index in joint coordinate order) whose parameters include that link.
    pub body: usize,
    /// That body's link (the child link of joint `body`).
    pub carrier: String,
    /// The body parameters, in the carrier's frame, of a payload given by its 10 parameters in
    /// LINK's frame (a constant linear map; the identity when LINK is the carrier).
    pub to_carrier: SMatrix<f64, 10, 10>,
}

impl Attachment {
    /// The payload's regressor (dof × 10) from the full standard regressor `y` (dof × 14 dof).
    pub fn columns(&self, y: &DMatrix<f64>) -> DMatrix<f64> {
        let t = DMatrix::from_fn(10, 10, |i, j| self.to_carrier[(i, j)]);
        y.columns(10 * self.body, 10) * t
    }

    /// The standard parameters `pi` (of the arm) with the payload `p` (LINK frame) added.
    pub fn add_to(&self, pi: &DVector<f64>, p: &[f64; 10]) -> DVector<f64> {
        let d = self.to_carrier * SMatrix::<f64, 10, 1>::from_column_slice(p);
        let mut out = pi.clone();
        for (i, v) in d.iter().enumerate() {
            out[10 * self.body + i] += v;
        }
        out
    }
}

/// The 10 parameters (about the origin of a frame C, in C's axes) of a body whose 10 parameters
/// `p` are given about the origin of a frame L, in L's axes; L's axes are the columns of `r` and
/// its origin `t`, both in C. Linear in `p`.
pub fn change_frame(p: &[f64; 10], r: &Matrix3<f64>, t: &Vector3<f64>) -> [f64; 10] {
    let m = p[0];
    let h = r * Vector3::new(p[1], p[2], p[3]);
    let io = Matrix3::new(p[4], p[5], p[7], p[5], p[6], p[8], p[7], p[8], p[9]);
    let one = Matrix3::identity();
    // Σ m_i ((t + s_i)² 1 − (t + s_i)(t + s_i)ᵀ) with s_i the points in C's axes about L's origin.
    let ic = r * io * r.transpose() + (one * t.norm_squared() - t * t.transpose()) * m + one * (2.0 * t.dot(&h))
        - t * h.transpose()
        - h * t.transpose();
    let hc = h + t * m;
    [m, hc.x, hc.y, hc.z, ic[(0, 0)], ic[(0, 1)], ic[(1, 1)], ic[(0, 2)], ic[(1, 2)], ic[(2, 2)]]
}

/// The closest of `known` to `name` within two edits (or containing it), for a "did you mean".
fn closest<'a>(name: &str, known: &[&'a str]) -> Option<&'a str> {
    if name.chars().count() > 64 {
        return None;
    }
    let d = |a: &str, b: &str| {
        let (a, b): (Vec<char>, Vec<char>) = (a.chars().collect(), b.chars().collect());
        let mut prev: Vec<usize> = (0..=b.len()).collect();
        for i in 1..=a.len() {
            let mut cur = vec![i; b.len() + 1];
            for j in 1..=b.len() {
                cur[j] = (prev[j - 1] + usize::from(a[i - 1] != b[j - 1])).min(prev[j] + 1).min(cur[j - 1] + 1);
            }
            prev = cur;
        }
        prev[b.len()]
    };
    let lower = name.to_lowercase();
    known
        .iter()
        .map(|k| (if k.to_lowercase() == lower { 0 } else { d(name, k) }, *k))
        .filter(|(n, _)| *n <= 2)
        .min_by_key(|(n, _)| *n)
        .map(|(_, k)| k)
        .or_else(|| known.iter().find(|k| !lower.is_empty() && k.to_lowercase().contains(&lower)).copied())
}

/// Finds LINK in `robot` (loaded from `path`) and the body that carries it; `flag` names the
/// option in messages.
pub fn attachment(robot: &Robot, path: &Path, link: &str, flag: &str) -> anyhow::Result<Attachment> {
    let desc = &robot.checked.desc;
    let joints = robot.joints();
    let bodies = write::bodies(desc, &joints)?;
    let Some(li) = desc.links.iter().position(|l| l.name == link) else {
        let names: Vec<&str> = desc.links.iter().map(|l| l.name.as_str()).collect();
        let shown: Vec<String> = names.iter().take(8).map(|n| format!("\"{n}\"")).collect();
        let more = if names.len() > 8 { format!(", … ({} links in all)", names.len()) } else { String::new() };
        let hint = closest(link, &names).map_or(String::new(), |k| format!("did you mean \"{k}\"? "));
        return Err(Error::Option {
            option: flag.into(),
            problem: format!("{}: the robot has no link \"{}\"", path.display(), link.escape_debug()),
            fix: format!("{hint}give the link the payload is mounted on; the links are {}{more}", shown.join(", ")),
        }
        .into());
    };
    let Some(body) = bodies.iter().position(|(c, w)| *c == li || w.contains(&li)) else {
        let flange = bodies.last().map_or("the last link".to_string(), |(c, _)| format!("\"{}\"", desc.links[*c].name));
        return Err(Error::Option {
            option: flag.into(),
            problem: format!(
                "{}: link \"{}\" is fixed to the world (no moving joint above it): a payload on it changes no joint torque and cannot be identified",
                path.display(),
                link.escape_debug()
            ),
            fix: format!("give the link the payload is mounted on, a link moved by the arm's joints (e.g. the flange {flange})"),
        }
        .into());
    };
    let carrier = desc.links[bodies[body].0].name.clone();
    let q0 = DVector::zeros(robot.dof());
    let pose = |name: &str| {
        robot.reference.link_pose(&q0, name).ok_or_else(|| {
            anyhow::anyhow!("{}: link \"{name}\" is not in the numeric reference (a bug in armgen)", path.display())
        })
    };
    let (rc, pc) = pose(&carrier)?;
    let (rl, pl) = pose(link)?;
    let r = rc.transpose() * rl;
    let t = rc.transpose() * (pl - pc);
    let mut to_carrier = SMatrix::<f64, 10, 10>::zeros();
    for i in 0..10 {
        let mut e = [0.0; 10];
        e[i] = 1.0;
        let c = change_frame(&e, &r, &t);
        for (k, v) in c.iter().enumerate() {
            to_carrier[(k, i)] = *v;
        }
    }
    Ok(Attachment { link: link.to_string(), body, carrier, to_carrier })
}

/// Checks that the stacked payload regressors `yl` excite the ten parameters: returns the
/// column-scaled condition number, or the least excited parameters (by name) and it.
pub fn excitation(yl: &[DMatrix<f64>]) -> Result<f64, (Vec<&'static str>, f64)> {
    let mut g = DMatrix::<f64>::zeros(10, 10);
    for y in yl {
        g += y.transpose() * y;
    }
    let dmax = armgen_runtime::compare::max_of((0..10).map(|i| g[(i, i)]));
    if !(dmax.is_finite() && dmax > 0.0) {
        return Err((NAMES.to_vec(), f64::INFINITY));
    }
    // Columns (all but) zero: not excited at all (rounding would make them look random after scaling).
    let dead: Vec<&'static str> =
        (0..10).filter(|&i| g[(i, i)].is_nan() || g[(i, i)] <= 1e-20 * dmax).map(|i| NAMES[i]).collect();
    if !dead.is_empty() {
        return Err((dead, f64::INFINITY));
    }
    let s = DMatrix::from_fn(10, 10, |i, j| g[(i, j)] / (g[(i, i)] * g[(j, j)]).sqrt());
    let eig = s.symmetric_eigen();
    let (mut mn, mut mx, mut at) = (f64::MAX, 0.0f64, 0);
    for (i, &v) in eig.eigenvalues.iter().enumerate() {
        if v < mn {
            (mn, at) = (v, i);
        }
        mx = mx.max(v);
    }
    let cond = if mn > 0.0 { (mx / mn).sqrt() } else { f64::INFINITY };
    if cond.partial_cmp(&MAX_CONDITION) != Some(std::cmp::Ordering::Less) {
        let v = eig.eigenvectors.column(at);
        let mut idx: Vec<usize> = (0..10).collect();
        idx.sort_by(|&i, &j| v[j].abs().partial_cmp(&v[i].abs()).unwrap_or(std::cmp::Ordering::Equal));
        idx.retain(|&i| v[i].abs() > 0.2);
        return Err((idx.iter().map(|&i| NAMES[i]).collect(), cond));
    }
    Ok(cond)
}

/// Mass, centre of mass and inertia about it, `[m, cx, cy, cz, ixx, ixy, ixz, iyy, iyz, izz]`, of
/// the 10 parameters `p`.
pub fn physical(p: &[f64]) -> [f64; 10] {
    let (m, c, i) = write::mass_com_inertia(p);
    [m, c.x, c.y, c.z, i[(0, 0)], i[(0, 1)], i[(0, 2)], i[(1, 1)], i[(1, 2)], i[(2, 2)]]
}

/// Standard errors of [`physical`] at `p` from the covariance `cov` of the 10 parameters (delta
/// method, central differences).
pub fn physical_std_errors(p: &[f64; 10], cov: &DMatrix<f64>) -> [f64; 10] {
    let m = p[0].abs().max(1e-9);
    let c = Vector3::new(p[1], p[2], p[3]).norm() / m;
    let l = c.max(0.01);
    let i = ((p[4] + p[6] + p[9]) / 3.0).abs().max(m * l * l);
    let scale = [m, m * l, m * l, m * l, i, i, i, i, i, i];
    let mut jac = DMatrix::<f64>::zeros(10, 10);
    for (k, s) in scale.iter().enumerate() {
        let h = 1e-6 * s;
        let (mut a, mut b) = (*p, *p);
        a[k] += h;
        b[k] -= h;
        for (r, (fa, fb)) in physical(&a).iter().zip(physical(&b)).enumerate() {
            jac[(r, k)] = (fa - fb) / (2.0 * h);
        }
    }
    let c = &jac * cov * jac.transpose();
    std::array::from_fn(|k| c[(k, k)].max(0.0).sqrt())
}

/// Sorted principal moments of the inertia about the centre of mass of the 10 parameters `p`.
pub fn principal_moments(p: &[f64]) -> [f64; 3] {
    let (_, _, i) = write::mass_com_inertia(p);
    let mut e: Vec<f64> = i.symmetric_eigenvalues().iter().copied().collect();
    e.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
    [e[0], e[1], e[2]]
}

/// Per sample the payload regressor (dof × 10) and the arm model's torque.
type Sampled = (Vec<DMatrix<f64>>, Vec<Vec<f64>>);

/// The payload regressor and the arm model's torque of every sample of `log`.
fn sample(robot: &Robot, o: &Options, log: &Log, att: &Attachment, pi_arm: &DVector<f64>) -> anyhow::Result<Sampled> {
    let joints = robot.joints();
    let d = &log.d;
    let ns = d.t.len();
    let mut yl = Vec::with_capacity(ns);
    let mut arm = Vec::with_capacity(ns);
    for i in 0..ns {
        super::check_range(robot, o, &joints, &log.path, d, i)?;
        let q = DVector::from_column_slice(&d.q[i]);
        let qd = DVector::from_column_slice(&d.qd[i]);
        let qdd = DVector::from_column_slice(&d.qdd[i]);
        let y = robot.reference.regressor(&q, &qd, &qdd);
        let tau = &y * pi_arm;
        let c = att.columns(&y);
        if c.iter().chain(tau.iter()).any(|v| !v.is_finite()) {
            anyhow::bail!(
                "{}:{}: row {}: the regressor overflows at this sample (q, qd, qdd too large for the model)\n  fix: check the units and the logging of that row",
                log.path.display(),
                d.lines[i],
                d.lines[i]
            );
        }
        yl.push(c);
        arm.push(tau.iter().copied().collect());
        if ns >= 1000 && (i + 1) % (ns / 4) == 0 {
            eprintln!("identify:   {}/{ns} samples", i + 1);
        }
    }
    Ok((yl, arm))
}

/// Reads the unloaded logs, one per loaded log, and checks each is the same motion sampled the
/// same way.
fn read_unloaded(o: &Options, p: &PayloadOptions, joints: &[String], logs: &[Log]) -> anyhow::Result<Vec<data::Data>> {
    if p.unloaded.len() != logs.len() {
        return Err(Error::Option {
            option: "--unloaded".into(),
            problem: format!("{} unloaded log(s) for {} loaded log(s) (DATA.csv)", p.unloaded.len(), logs.len()),
            fix: "give one log of the same motion without the payload per DATA.csv, in the same order".into(),
        }
        .into());
    }
    let mut out = Vec::new();
    for (path, l) in p.unloaded.iter().zip(logs) {
        let text = data::read(path)?;
        let canonical = std::fs::canonicalize(path).ok();
        if let Some(same) = o.data.iter().find(|d| canonical.is_some() && std::fs::canonicalize(d).ok() == canonical) {
            return Err(Error::robot(
                path,
                "log",
                format!("the same file as the loaded log {} (DATA.csv)", same.display()),
                "give the log of the motion without the payload to --unloaded, the one with it as DATA.csv",
            )
            .into());
        }
        let u = data::parse(path, &text, joints, data::MIN_ROWS, o.cutoff)?;
        if u.used != l.d.used {
            return Err(Error::robot(
                path,
                "columns",
                format!(
                    "its used columns ({}) differ from those of the loaded log {} ({}): a log without every qd_/qdd_ is filtered, one with them is not, so their torques would not be comparable",
                    u.used.join(", "),
                    l.path.display(),
                    l.d.used.join(", ")
                ),
                "log both motions with the same columns",
            )
            .into());
        }
        let fix = "give a log of the same motion (the same trajectory, sampled at the same times) without the payload, cut to the same rows as the loaded log";
        if u.t.len() != l.d.t.len() {
            return Err(Error::robot(
                path,
                "samples",
                format!("{} samples, but the loaded log {} has {}", u.t.len(), l.path.display(), l.d.t.len()),
                fix,
            )
            .into());
        }
        let ns = u.t.len();
        let dt = (l.d.t[ns - 1] - l.d.t[0]) / (ns - 1) as f64;
        if let Some(i) = (0..ns).find(|&i| {
            let gap = (u.t[i] - l.d.t[i]).abs();
            gap.is_nan() || gap > 0.01 * dt
        }) {
            return Err(Error::robot(
                path,
                format!("row {}, column \"t\"", u.lines[i]),
                format!(
                    "t = {} s, but the loaded log {} has t = {} s at the same sample (row {}): a different time base",
                    u.t[i],
                    l.path.display(),
                    l.d.t[i],
                    l.d.lines[i]
                ),
                fix,
            )
            .at(Some(armgen::error::Location { line: u.lines[i] as u32, column: 1 }))
            .into());
        }
        for (j, name) in joints.iter().enumerate() {
            let diff = rms((0..ns).map(|i| u.q[i][j] - l.d.q[i][j]));
            let mean = l.d.q.iter().map(|q| q[j]).sum::<f64>() / ns as f64;
            let motion = rms(l.d.q.iter().map(|q| q[j] - mean));
            if diff.is_nan() || diff > 0.05 * motion + 1e-3 {
                return Err(Error::robot(
                    path,
                    format!("column \"q_{name}\""),
                    format!(
                        "not the motion of the loaded log {}: the RMS difference of q_{name} is {diff:.4} ({:.0}% of the joint's RMS motion {motion:.4}); the difference of the torques would not be the payload's",
                        l.path.display(),
                        100.0 * diff / motion.max(1e-300),
                    ),
                    fix,
                )
                .into());
            }
        }
        out.push(u);
    }
    Ok(out)
}

/// Escapes an XML attribute value.
fn xml_attr(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;").replace('\'', "&apos;")
}

/// The URDF `text` with the payload `p` (LINK frame) as a fixed child link `<LINK>_payload` of
/// LINK, inserted before `</robot>`.
pub fn payload_urdf(path: &Path, text: &str, link: &str, p: &[f64]) -> anyhow::Result<String> {
    let doc = roxmltree::Document::parse(text)
        .map_err(|e| anyhow::anyhow!("{}: cannot re-read the URDF: {e}", path.display()))?;
    let root = doc.root_element();
    let (child, joint) = (format!("{link}_payload"), format!("{link}_payload_joint"));
    for n in root.children().filter(|n| n.is_element()) {
        let name = n.attribute("name").unwrap_or_default();
        if (n.tag_name().name() == "link" && name == child) || (n.tag_name().name() == "joint" && name == joint) {
            return Err(Error::robot(
                path,
                format!("{} \"{}\"", n.tag_name().name(), name.escape_debug()),
                format!(
                    "--write-urdf adds {child} and its joint {joint}, but the robot file has one of that name already"
                ),
                "rename that element, or leave out --write-urdf",
            )
            .into());
        }
    }
    let r = root.range();
    let close = text[r.clone()].rfind("</").ok_or_else(|| {
        anyhow::anyhow!("{}: the <robot> element has no closing tag to add the payload before", path.display())
    })?;
    let at = r.start + close;
    let mut add = String::new();
    let _ = writeln!(add, "<!-- payload identified by armgen identify (payload fit) -->");
    let _ = writeln!(add, "  <joint name=\"{}\" type=\"fixed\">", xml_attr(&joint));
    let _ = writeln!(add, "    <parent link=\"{}\"/>", xml_attr(link));
    let _ = writeln!(add, "    <child link=\"{}\"/>", xml_attr(&child));
    let _ = writeln!(add, "    <origin xyz=\"0 0 0\" rpy=\"0 0 0\"/>");
    let _ = writeln!(add, "  </joint>");
    let _ = writeln!(add, "  <link name=\"{}\">", xml_attr(&child));
    let _ = writeln!(add, "    {}", write::inertial_xml(p, "    "));
    let _ = writeln!(add, "  </link>");
    let mut out = text.to_string();
    // Keep `</robot>` where it was: the addition goes on lines of its own before it.
    let line_start = text[..at].rfind('\n').map_or(0, |i| i + 1);
    if text[line_start..at].trim().is_empty() {
        out.insert_str(line_start, &format!("  {add}"));
    } else {
        out.insert_str(at, &format!("\n  {add}"));
    }
    Ok(out)
}

/// What [`run`] found.
#[derive(Clone, Debug)]
pub struct Summary {
    /// The consistent estimate: mass, centre of mass, inertia about it (see [`physical`]).
    pub physical: [f64; 10],
    /// Their standard errors.
    pub std_error: [f64; 10],
    /// The least-squares estimate's (not necessarily consistent).
    pub physical_least_squares: [f64; 10],
    /// The consistent 10 parameters (LINK frame, about its origin).
    pub parameters: [f64; 10],
    /// Whether the τ_loaded − τ_unloaded mode ran.
    pub unloaded: bool,
    /// Files written.
    pub files: Vec<PathBuf>,
}

/// `armgen identify` with its payload options: the payload fit with `--payload`, else the
/// identification of the arm (`--unloaded` and `--write-urdf` refused without `--payload`).
pub fn run_command(o: &Options, p: &PayloadOptions) -> anyhow::Result<()> {
    if p.payload.is_some() {
        run(o, p)?;
        return Ok(());
    }
    if !p.unloaded.is_empty() || p.write_urdf {
        let flag = if p.write_urdf { "--write-urdf" } else { "--unloaded" };
        return Err(Error::Option {
            option: flag.into(),
            problem: "only with --payload (it belongs to the payload fit)".into(),
            fix: format!("add --payload LINK (the link the payload is fixed to), or leave out {flag}"),
        }
        .into());
    }
    super::run(o)?;
    Ok(())
}

/// Runs `armgen identify … --payload LINK`.
pub fn run(o: &Options, p: &PayloadOptions) -> anyhow::Result<Summary> {
    let t0 = std::time::Instant::now();
    let Some(link) = p.payload.as_deref() else {
        anyhow::bail!("identify: payload::run without --payload (a bug in armgen)");
    };
    if !(1..=100_000).contains(&o.iterations) {
        return Err(Error::Option {
            option: "--iterations".into(),
            problem: format!("{} is not in 1..=100000", o.iterations),
            fix: "e.g. --iterations 500".into(),
        }
        .into());
    }
    if !o.validate.is_empty() {
        return Err(Error::Option {
            option: "--validate".into(),
            problem: "held-out logs are not supported with --payload yet".into(),
            fix: "leave out --validate (the payload report gives the residual of the fit logs)".into(),
        }
        .into());
    }
    let ext = o.robot.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    if p.write_urdf && ext != "urdf" {
        return Err(Error::Option {
            option: "--write-urdf".into(),
            problem: format!("{} is not a URDF file; the payload is written into URDF files only", o.robot.display()),
            fix: "leave out --write-urdf (payload.toml holds the payload and the arm's base parameters with it)".into(),
        }
        .into());
    }
    let robot = Robot::load_with(&o.robot, o.drive.as_deref(), o.inertia.as_deref())?;
    let att = attachment(&robot, &o.robot, link, "--payload")?;
    let joints = robot.joints();
    let n = robot.dof();
    let stem = o.robot.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "robot".into());
    let unloaded_mode = !p.unloaded.is_empty();
    eprintln!(
        "identify: {} ({n} DOF), payload on link \"{link}\" (carried by joint {}'s body \"{}\"); {}",
        o.robot.display(),
        joints[att.body],
        att.carrier,
        if unloaded_mode { "fitting loaded − unloaded torques" } else { "the arm's parameters fixed" }
    );
    let toml_path = o.out.join("payload.toml");
    let rep_path = o.out.join("payload_report.md");
    let urdf_path = o.out.join(format!("{stem}.payload.urdf"));
    let drive_name = format!("{stem}.payload.drive.toml");
    let drive_path = o.out.join(&drive_name);
    let mut checked = vec![&toml_path, &rep_path];
    if p.write_urdf {
        checked.push(&urdf_path);
        checked.push(&drive_path);
    }
    for path in checked {
        armgen::files::check_output(path)?;
    }
    let min_samples = 20usize.div_ceil(n).max(3);
    let (logs, _) = super::read_logs(o, &joints, min_samples)?;
    for l in &logs {
        for note in &l.d.notes {
            eprintln!("identify: {}: {note}", l.path.display());
        }
    }
    let unloaded = if unloaded_mode { read_unloaded(o, p, &joints, &logs)? } else { Vec::new() };
    let pi_arm = robot.reference.standard_parameters();
    let mut yl: Vec<DMatrix<f64>> = Vec::new();
    let mut rhs: Vec<Vec<f64>> = Vec::new();
    let mut tau_all: Vec<Vec<f64>> = Vec::new();
    let mut arm_residual: Vec<Vec<f64>> = Vec::new();
    for (k, l) in logs.iter().enumerate() {
        let (y, arm) = sample(&robot, o, l, &att, &pi_arm)?;
        for (i, (t, a)) in l.d.tau.iter().zip(&arm).enumerate() {
            let r: Vec<f64> = match unloaded.get(k) {
                Some(u) => t.iter().zip(&u.tau[i]).map(|(x, y)| x - y).collect(),
                None => t.iter().zip(a).map(|(x, y)| x - y).collect(),
            };
            rhs.push(r);
            arm_residual.push(t.iter().zip(a).map(|(x, y)| x - y).collect());
            tau_all.push(t.clone());
        }
        yl.extend(y);
    }
    let ns = yl.len();
    let data_names = super::names(&logs);
    let poor = |names: Vec<&str>, cond: f64| -> anyhow::Error {
        let cond = if cond.is_finite() { format!("{cond:.1e}") } else { "infinite".into() };
        anyhow::anyhow!(
            "{data_names}: the motion does not excite the payload's ten parameters on link \"{link}\" (column-scaled condition number {cond}, at most {:.0e} accepted); least excited (about {link}'s origin, in its axes): {}\n  fix: log a richer motion that turns and accelerates {link} about every axis, e.g. along `armgen excite {} --payload {link}`",
            MAX_CONDITION,
            names.join(", "),
            o.robot.display()
        )
    };
    let cond = excitation(&yl).map_err(|(names, cond)| poor(names, cond))?;
    let names: Vec<String> = NAMES.iter().map(|s| format!("payload.{s}")).collect();
    let w = fit::wls(&yl, &rhs, &names)
        .map_err(|e| poor(e.names.iter().map(|s| s.trim_start_matches("payload.")).collect(), e.cond.sqrt()))?;
    eprintln!("identify: payload least squares done (condition number, columns scaled, {cond:.3e}); consistent fit");
    // The consistent estimate: one body, K the identity on its ten parameters (the four drive
    // slots of the solver's layout are not in the misfit; they stay near their start and are dropped).
    let k = DMatrix::from_fn(10, 14, |i, j| if i == j { 1.0 } else { 0.0 });
    let mut pi0 = DVector::zeros(14);
    pi0.rows_mut(0, 10).copy_from(&w.theta);
    let problem = fit::Consistent::new(&k, &w.theta, &w.information, &pi0, 1);
    let (pi_c, steps) = problem.solve(o.iterations, |_, _| {});
    let pc: [f64; 10] = std::array::from_fn(|i| pi_c[i]);
    let pls: [f64; 10] = std::array::from_fn(|i| w.theta[i]);
    if pc.iter().any(|v| !v.is_finite()) || !fit::consistent_body(&pc) {
        anyhow::bail!(
            "{data_names}: the consistent payload fit did not reach a physical payload in {steps} Newton steps; nothing was written\n  fix: raise --iterations, or log a richer motion (armgen excite {} --payload {link})",
            o.robot.display()
        );
    }
    let misfit = problem.misfit(&pi_c);
    let phys = physical(&pc);
    let phys_ls = physical(&pls);
    let se = physical_std_errors(&pc, &w.covariance);
    let principal = principal_moments(&pc);
    // Residuals per joint: before (the right-hand side), after the least-squares and the consistent fit.
    let predict = |p: &[f64; 10]| {
        let v = DVector::from_column_slice(p);
        yl.iter().map(|y| y * &v).collect::<Vec<DVector<f64>>>()
    };
    let (pred_ls, pred_c) = (predict(&pls), predict(&pc));
    let per_joint =
        |f: &dyn Fn(usize, usize) -> f64| -> Vec<f64> { (0..n).map(|j| rms((0..ns).map(|i| f(i, j)))).collect() };
    let torque_rms = per_joint(&|i, j| tau_all[i][j]);
    let before = per_joint(&|i, j| rhs[i][j]);
    let after_ls = per_joint(&|i, j| rhs[i][j] - pred_ls[i][j]);
    let after = per_joint(&|i, j| rhs[i][j] - pred_c[i][j]);
    let arm_before = per_joint(&|i, j| arm_residual[i][j]);
    let all =
        |f: &dyn Fn(usize, usize) -> f64| rms((0..ns).flat_map(|i| (0..n).map(move |j| (i, j))).map(|(i, j)| f(i, j)));
    let (all_tau, all_before, all_after) =
        (all(&|i, j| tau_all[i][j]), all(&|i, j| rhs[i][j]), all(&|i, j| rhs[i][j] - pred_c[i][j]));
    // The arm's base parameters with the payload (θ of `<name>_base_params`).
    let nb = robot.params.base_count();
    let kmat = DMatrix::from_row_slice(nb, robot.params.count(), &robot.params.map);
    let pi_loaded = att.add_to(&pi_arm, &pc);
    let theta_arm = &kmat * &pi_arm;
    let theta_loaded = &kmat * &pi_loaded;
    let extra = [cond, misfit, w.s2];
    let numbers = phys
        .iter()
        .chain(&se)
        .chain(&phys_ls)
        .chain(&principal)
        .chain(&before)
        .chain(&after)
        .chain(&after_ls)
        .chain(&torque_rms)
        .chain(&arm_before)
        .chain(theta_loaded.iter())
        .chain(&extra);
    if numbers.into_iter().any(|v| !v.is_finite()) {
        anyhow::bail!(
            "{data_names}: the payload fit gives a non-finite number (overflow or a degenerate log); nothing was written\n  fix: check the logs' units and values (torques, accelerations)"
        );
    }
    let mut outputs: Vec<(PathBuf, Vec<u8>)> = Vec::new();
    let mut files: Vec<PathBuf> = Vec::new();
    let mut notes: Vec<String> = Vec::new();
    if p.write_urdf {
        let text = String::from_utf8(armgen::files::read_regular(
            &o.robot,
            "robot file",
            armgen::front::MAX_INPUT_BYTES,
            "give the robot description itself",
        )?)?;
        let urdf = payload_urdf(&o.robot, &text, link, &pc)?;
        let velocity_scales: Vec<f64> = robot.reference.drives().iter().map(|d| d.velocity_scale).collect();
        let arm_pis: Vec<f64> = pi_arm.iter().copied().collect();
        let drive = write::drive(&joints, &arm_pis, &velocity_scales, &format!("the arm of {}", o.robot.display()));
        // Read back from a scratch folder: its standard parameters must be the arm's plus the payload.
        let scratch = tempfile::tempdir().map_err(|e| anyhow::anyhow!("cannot create a temporary folder: {e}"))?;
        let (su, sd) =
            (scratch.path().join(urdf_path.file_name().unwrap_or_default()), scratch.path().join(&drive_name));
        std::fs::write(&su, &urdf).map_err(|e| anyhow::anyhow!("{}: {e}", su.display()))?;
        std::fs::write(&sd, &drive).map_err(|e| anyhow::anyhow!("{}: {e}", sd.display()))?;
        let back = Robot::load_with(&su, Some(sd.as_path()), o.inertia.as_deref()).map_err(|e| {
            anyhow::anyhow!("{}: the written robot file does not load (a bug in armgen): {e:#}", urdf_path.display())
        })?;
        let got = back.reference.standard_parameters();
        let scale = armgen_runtime::compare::max_abs(pi_loaded.as_slice()).max(1e-300);
        let worst = armgen_runtime::compare::max_abs_of((0..got.len()).map(|i| (got[i] - pi_loaded[i]).abs() / scale));
        if got.len() != pi_loaded.len() || worst.partial_cmp(&1e-9) != Some(std::cmp::Ordering::Less) {
            anyhow::bail!(
                "{}: read back, its standard parameters differ from the arm's plus the payload's by {worst:.2e} (relative); a bug in armgen",
                urdf_path.display()
            );
        }
        outputs.push((urdf_path.clone(), urdf.into_bytes()));
        outputs.push((drive_path.clone(), drive.into_bytes()));
        files.push(urdf_path.clone());
        files.push(drive_path.clone());
    }
    let mode_note = if unloaded_mode {
        "Fitted τ_loaded − τ_unloaded (--unloaded): the arm's own model errors and friction cancel from the difference as far as the two logs are the same motion".to_string()
    } else {
        format!(
            "Fitted τ − τ_arm with the arm model of {} fixed: the arm model's own errors (its inertial parameters, friction) go into the payload fit and bias it; for a fit free of them, log the same motion without the payload and give it with --unloaded",
            o.robot.display()
        )
    };
    notes.push(mode_note.clone());
    // payload.toml
    let mut t = String::new();
    let list = |v: &[f64]| format!("[{}]", v.iter().map(|x| format!("{x:?}")).collect::<Vec<_>>().join(", "));
    let strings =
        |v: &[String]| format!("[{}]", v.iter().map(|x| write::toml_string(x)).collect::<Vec<_>>().join(", "));
    let inertia = |v: &[f64]| {
        format!(
            "{{ ixx = {:?}, ixy = {:?}, ixz = {:?}, iyy = {:?}, iyz = {:?}, izz = {:?} }}",
            v[4], v[5], v[6], v[7], v[8], v[9]
        )
    };
    let _ = writeln!(t, "# armgen identify --payload: a rigid payload fixed to a link, the arm's parameters fixed.");
    let _ = writeln!(
        t,
        "# Units of the robot file (kg, m, kg m^2). com in the link's frame; inertia about the centre of mass, in the link's axes."
    );
    let _ = writeln!(t, "link = {}", write::toml_string(link));
    let _ = writeln!(t, "mass = {:?}", phys[0]);
    let _ = writeln!(t, "com = {}", list(&phys[1..4]));
    let _ = writeln!(t, "inertia = {}", inertia(&phys));
    let _ =
        writeln!(t, "principal_moments = {} # of the inertia about the centre of mass, ascending", list(&principal));
    let _ = writeln!(t, "consistent = true # pseudo-inertia positive definite: mass > 0, triangle inequalities hold");
    let _ = writeln!(t, "\n[std_error] # delta method at the consistent estimate, on the least-squares covariance");
    let _ = writeln!(t, "mass = {:?}", se[0]);
    let _ = writeln!(t, "com = {}", list(&se[1..4]));
    let _ = writeln!(t, "inertia = {}", inertia(&se));
    let _ = writeln!(t, "\n[least_squares] # the unconstrained weighted least-squares estimate");
    let _ = writeln!(t, "mass = {:?}", phys_ls[0]);
    let _ = writeln!(t, "com = {}", list(&phys_ls[1..4]));
    let _ = writeln!(t, "inertia = {}", inertia(&phys_ls));
    let _ = writeln!(
        t,
        "parameters = {} # m, m cx, m cy, m cz, ixx, ixy, iyy, ixz, iyz, izz about the link origin",
        list(&pls)
    );
    let _ = writeln!(t, "\n[fit]");
    let _ = writeln!(t, "robot = {}", write::toml_string(&o.robot.display().to_string()));
    let data: Vec<String> = o.data.iter().map(|d| d.display().to_string()).collect();
    let _ = writeln!(t, "data = {}", strings(&data));
    if unloaded_mode {
        let u: Vec<String> = p.unloaded.iter().map(|d| d.display().to_string()).collect();
        let _ = writeln!(t, "unloaded = {}", strings(&u));
        let _ = writeln!(t, "mode = \"difference\" # tau_loaded - tau_unloaded");
    } else {
        let _ = writeln!(
            t,
            "mode = \"arm_model\" # tau - tau_arm(q, qd, qdd); the arm model's errors enter the payload fit"
        );
    }
    let _ = writeln!(t, "samples = {ns}");
    let _ = writeln!(
        t,
        "carrier_link = {} # the moving body whose parameters the payload adds to",
        write::toml_string(&att.carrier)
    );
    let _ = writeln!(
        t,
        "parameters = {} # consistent: m, m cx, m cy, m cz, ixx, ixy, iyy, ixz, iyz, izz about the link origin",
        list(&pc)
    );
    let _ = writeln!(t, "condition_number_column_scaled = {cond:?}");
    let _ = writeln!(t, "consistent_misfit_chi2 = {misfit:?}");
    let _ = writeln!(t, "consistent_newton_steps = {steps}");
    let _ = writeln!(t, "joint_sigma = {}", list(&w.sigma));
    let _ = writeln!(t, "\n[residual] # RMS per joint (torque units of the robot file), in the order of joints");
    let _ = writeln!(t, "joints = {}", strings(&joints));
    let _ = writeln!(t, "torque_rms = {}", list(&torque_rms));
    let what = if unloaded_mode { "tau_loaded - tau_unloaded" } else { "tau - tau_arm (the arm model alone)" };
    let _ = writeln!(t, "before = {} # {what}", list(&before));
    let _ = writeln!(t, "after = {} # the same minus the consistent payload's torque", list(&after));
    let _ = writeln!(t, "after_least_squares = {}", list(&after_ls));
    if unloaded_mode {
        let _ = writeln!(t, "arm_model = {} # tau_loaded - tau_arm, for comparison", list(&arm_before));
    }
    let _ = writeln!(t, "\n[base_parameters] # theta of <name>_base_params (--runtime-params), same order");
    let _ = writeln!(t, "arm = {}", list(theta_arm.as_slice()));
    let _ =
        writeln!(t, "with_payload = {} # arm + K[:, carrier's 10 columns] T payload", list(theta_loaded.as_slice()));
    outputs.push((toml_path.clone(), t.into_bytes()));
    files.push(toml_path.clone());
    // payload_report.md
    let mut r = String::new();
    let _ = writeln!(r, "# Payload on link `{link}` of {}\n", o.robot.display());
    let _ = writeln!(
        r,
        "Mode: **{}**. {mode_note}.\n",
        if unloaded_mode { "difference of a loaded and an unloaded log" } else { "arm model fixed" }
    );
    let _ = writeln!(
        r,
        "Data: {data_names} ({ns} samples){}. Column-scaled condition number of the payload regressor: {cond:.3e}.\n",
        if unloaded_mode {
            format!("; unloaded: {}", p.unloaded.iter().map(|u| u.display().to_string()).collect::<Vec<_>>().join(", "))
        } else {
            String::new()
        }
    );
    let _ = writeln!(r, "| quantity | consistent | std. error | least squares |");
    let _ = writeln!(r, "|---|---:|---:|---:|");
    let labels = ["mass (kg)", "com x (m)", "com y (m)", "com z (m)", "ixx (kg m²)", "ixy", "ixz", "iyy", "iyz", "izz"];
    for (i, label) in labels.iter().enumerate() {
        let _ = writeln!(r, "| {label} | {:.6e} | {:.2e} | {:.6e} |", phys[i], se[i], phys_ls[i]);
    }
    let _ = writeln!(
        r,
        "\nCentre of mass in `{link}`'s frame, inertia about it in `{link}`'s axes; principal moments {:.4e}, {:.4e}, {:.4e} kg m². Standard errors: the delta method at the consistent estimate on the covariance of the least-squares one.\n",
        principal[0], principal[1], principal[2]
    );
    let _ = writeln!(r, "| joint | torque RMS | before ({what}) | after, consistent | after, least squares |");
    let _ = writeln!(r, "|---|---:|---:|---:|---:|");
    for j in 0..n {
        let pct = |x: f64| 100.0 * x / torque_rms[j].max(1e-300);
        let _ = writeln!(
            r,
            "| {} | {:.4e} | {:.4e} ({:.2}%) | {:.4e} ({:.2}%) | {:.4e} ({:.2}%) |",
            joints[j],
            torque_rms[j],
            before[j],
            pct(before[j]),
            after[j],
            pct(after[j]),
            after_ls[j],
            pct(after_ls[j])
        );
    }
    let pct = |x: f64| 100.0 * x / all_tau.max(1e-300);
    let _ = writeln!(
        r,
        "| all | {all_tau:.4e} | {all_before:.4e} ({:.2}%) | {all_after:.4e} ({:.2}%) | |\n",
        pct(all_before),
        pct(all_after)
    );
    let _ = writeln!(
        r,
        "The arm's base parameters with the payload (θ of `<name>_base_params`, for a unit generated with `--runtime-params`) are in payload.toml, `[base_parameters] with_payload`.\n"
    );
    if !notes.is_empty() {
        let _ = writeln!(r, "Notes:");
        for note in &notes {
            let _ = writeln!(r, "- {note}");
        }
    }
    outputs.push((rep_path.clone(), r.into_bytes()));
    files.push(rep_path.clone());
    let set: Vec<(PathBuf, &[u8])> = outputs.iter().map(|(p, b)| (p.clone(), b.as_slice())).collect();
    armgen::files::write_all(&set)?;
    if !unloaded_mode {
        eprintln!("identify: note: {mode_note}");
    }
    println!(
        "identify --payload {link}: mass {:.5} ± {:.1e} kg, com [{:.5}, {:.5}, {:.5}] m, principal moments [{:.3e}, {:.3e}, {:.3e}] kg m² from {ns} samples ({}), cond {cond:.3e}; residual {:.2}% → {:.2}% of the torque RMS in {:.1} s; wrote {}",
        phys[0],
        se[0],
        phys[1],
        phys[2],
        phys[3],
        principal[0],
        principal[1],
        principal[2],
        if unloaded_mode { "loaded − unloaded" } else { "arm model fixed" },
        pct(all_before),
        pct(all_after),
        t0.elapsed().as_secs_f64(),
        files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>().join(", ")
    );
    Ok(Summary {
        physical: phys,
        std_error: se,
        physical_least_squares: phys_ls,
        parameters: pc,
        unloaded: unloaded_mode,
        files,
    })
}

/// `armgen payload …`.
#[derive(Clone, Debug, clap::Args)]
pub struct PayloadCommand {
    /// What to do.
    #[command(subcommand)]
    pub action: PayloadAction,
}

/// The actions of `armgen payload`.
#[derive(Clone, Debug, clap::Subcommand)]
pub enum PayloadAction {
    /// Print the base parameters θ (order of `<name>_base_params`, for a unit generated with
    /// --runtime-params) of ROBOT with the payload of a payload.toml (from `armgen identify
    /// --payload`) added: θ + K[:, the body's 10 columns] T π_p.
    Apply(ApplyOptions),
}

/// The options of `armgen payload apply`.
#[derive(Clone, Debug, clap::Args)]
pub struct ApplyOptions {
    /// The robot description whose θ the controller uses (.urdf or DH .toml).
    pub robot: PathBuf,
    /// The payload.toml written by `armgen identify --payload`.
    #[arg(value_name = "PAYLOAD.toml")]
    pub payload: PathBuf,
    /// Drive file of the robot. Default: `<robot stem>.drive.toml` next to it if it exists.
    #[arg(long, value_name = "FILE")]
    pub drive: Option<PathBuf>,
    /// What to do with a link inertia that violates the triangle inequality, as `generate
    /// --inertia`.
    #[arg(long, value_name = "strict|balance|accept")]
    pub inertia: Option<String>,
}

/// Reads the payload of a payload.toml: its link and 10 parameters (about the link's origin).
pub fn read_payload(path: &Path) -> anyhow::Result<(String, [f64; 10])> {
    let bytes = armgen::files::read_regular(path, "payload file", 1 << 20, "give the payload.toml of armgen identify")?;
    let text = String::from_utf8(bytes).map_err(|_| {
        Error::robot(path, "text", "not UTF-8 text", "give the payload.toml written by armgen identify --payload")
    })?;
    let t: toml::Table =
        toml::from_str(&text).map_err(|e| Error::Syntax { path: path.into(), message: e.to_string() })?;
    let fix = "give the payload.toml written by armgen identify --payload (keys link, mass, com = [x, y, z], inertia = { ixx, ixy, ixz, iyy, iyz, izz })";
    let bad = |key: &str, problem: &str| -> anyhow::Error {
        Error::robot(path, format!("key \"{key}\""), problem, fix).into()
    };
    let num = |v: Option<&toml::Value>, key: &str| -> anyhow::Result<f64> {
        let x = v
            .and_then(|v| v.as_float().or(v.as_integer().map(|i| i as f64)))
            .ok_or_else(|| bad(key, "missing or not a number"))?;
        if x.is_finite() {
            Ok(x)
        } else {
            Err(bad(key, "not a finite number"))
        }
    };
    let link =
        t.get("link").and_then(|v| v.as_str()).ok_or_else(|| bad("link", "missing or not a string"))?.to_string();
    let m = num(t.get("mass"), "mass")?;
    let com = t
        .get("com")
        .and_then(|v| v.as_array())
        .filter(|a| a.len() == 3)
        .ok_or_else(|| bad("com", "missing or not an array of 3 numbers"))?;
    let c = Vector3::new(num(com.first(), "com")?, num(com.get(1), "com")?, num(com.get(2), "com")?);
    let it = t.get("inertia").and_then(|v| v.as_table()).ok_or_else(|| bad("inertia", "missing or not a table"))?;
    let g = |k: &str| num(it.get(k), &format!("inertia.{k}"));
    let (ixx, ixy, ixz, iyy, iyz, izz) = (g("ixx")?, g("ixy")?, g("ixz")?, g("iyy")?, g("iyz")?, g("izz")?);
    let ic = Matrix3::new(ixx, ixy, ixz, ixy, iyy, iyz, ixz, iyz, izz);
    let io = ic + (Matrix3::identity() * c.norm_squared() - c * c.transpose()) * m;
    let h = c * m;
    let p = [m, h.x, h.y, h.z, io[(0, 0)], io[(0, 1)], io[(1, 1)], io[(0, 2)], io[(1, 2)], io[(2, 2)]];
    if !fit::consistent_body(&p) {
        return Err(bad("mass\", \"com\", \"inertia", "together not a physical body (mass > 0, inertia about the centre of mass positive definite with its triangle inequalities)"));
    }
    Ok((link, p))
}

/// `armgen payload apply`: the base parameters of the robot with the payload (printed; also returned).
pub fn apply(o: &ApplyOptions) -> anyhow::Result<Vec<f64>> {
    let (link, p) = read_payload(&o.payload)?;
    let robot = Robot::load_with(&o.robot, o.drive.as_deref(), o.inertia.as_deref())?;
    let att = attachment(&robot, &o.robot, &link, &format!("{}: link", o.payload.display()))?;
    let nb = robot.params.base_count();
    let k = DMatrix::from_row_slice(nb, robot.params.count(), &robot.params.map);
    let pi = robot.reference.standard_parameters();
    let theta = &k * att.add_to(&pi, &p);
    if theta.iter().any(|v| !v.is_finite()) {
        anyhow::bail!(
            "{}: the base parameters with the payload are not finite (overflow)\n  fix: check the payload's numbers",
            o.payload.display()
        );
    }
    let names = robot.params.describe();
    println!(
        "# base parameters of {} with the payload of {} on link \"{link}\" (order of <name>_base_params)",
        o.robot.display(),
        o.payload.display()
    );
    println!("theta = [{}]", theta.iter().map(|v| format!("{v:?}")).collect::<Vec<_>>().join(", "));
    for (b, name) in names.iter().enumerate() {
        println!("# {b}: {name} = {:?} (arm alone {:?})", theta[b], robot.params.base_values[b]);
    }
    Ok(theta.iter().copied().collect())
}

/// Runs `armgen payload …`.
pub fn run_payload_command(c: &PayloadCommand) -> anyhow::Result<()> {
    match &c.action {
        PayloadAction::Apply(o) => apply(o).map(|_| ()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn change_of_frame_is_the_spatial_transform() {
        // A body given in L, L rotated and moved in C: the linear map against the other path, through
        // the centre of mass (moved and turned into C, the inertia about it turned, parallel axes).
        let (m, c) = (1.3, Vector3::new(0.04, -0.02, 0.07));
        let ic = Matrix3::new(0.004, 0.0003, -0.0002, 0.0003, 0.005, 0.0001, -0.0002, 0.0001, 0.006);
        let io: Matrix3<f64> = ic + (Matrix3::identity() * c.norm_squared() - c * c.transpose()) * m;
        let p = [m, m * c.x, m * c.y, m * c.z, io[(0, 0)], io[(0, 1)], io[(1, 1)], io[(0, 2)], io[(1, 2)], io[(2, 2)]];
        let r = *nalgebra::Rotation3::from_euler_angles(0.3, -0.7, 1.1).matrix();
        let t = Vector3::new(0.1, 0.2, -0.05);
        let got = change_frame(&p, &r, &t);
        // Directly: the centre of mass r c + t, the inertia about it r ic rᵀ, parallel axes to C's origin.
        let cc = r * c + t;
        let icc = r * ic * r.transpose();
        let ioc = icc + (Matrix3::identity() * cc.norm_squared() - cc * cc.transpose()) * m;
        let want = [
            m,
            m * cc.x,
            m * cc.y,
            m * cc.z,
            ioc[(0, 0)],
            ioc[(0, 1)],
            ioc[(1, 1)],
            ioc[(0, 2)],
            ioc[(1, 2)],
            ioc[(2, 2)],
        ];
        for (a, b) in got.iter().zip(want) {
            assert!((a - b).abs() < 1e-15, "{got:?} vs {want:?}");
        }
    }

    #[test]
    fn delta_method_of_the_mass_is_its_variance() {
        let p = [2.0, 0.1, 0.0, -0.2, 0.05, 0.0, 0.06, 0.0, 0.0, 0.04];
        let mut cov = DMatrix::zeros(10, 10);
        cov[(0, 0)] = 1e-4;
        let se = physical_std_errors(&p, &cov);
        assert!((se[0] - 1e-2).abs() < 1e-9, "{se:?}");
        // c = h / m: dc_x/dm = −h_x / m² = −0.025, so se(c_x) = 0.025 · 0.01.
        assert!((se[1] - 2.5e-4).abs() < 1e-9, "{se:?}");
    }

    /// The payload options beside identify's own on one command line (clap's checks of
    /// conflicting names, run in release builds too).
    #[derive(clap::Parser)]
    struct Cli {
        #[command(flatten)]
        options: Options,
        #[command(flatten)]
        payload: PayloadOptions,
    }

    #[test]
    fn payload_options_sit_beside_identify_options() {
        use clap::{CommandFactory, Parser};
        Cli::command().debug_assert();
        let c = Cli::try_parse_from([
            "identify",
            "r.urdf",
            "a.csv",
            "b.csv",
            "--payload",
            "link6",
            "--unloaded",
            "u.csv",
            "v.csv",
            "--out",
            "o",
            "--write-urdf",
        ])
        .unwrap();
        assert_eq!(c.options.data.len(), 2);
        assert_eq!(c.payload.payload.as_deref(), Some("link6"));
        assert_eq!(c.payload.unloaded.len(), 2);
        assert!(c.payload.write_urdf);
    }

    #[test]
    fn closest_link_names() {
        assert_eq!(closest("lnk6", &["link5", "link6", "base_link"]), Some("link6"));
        assert_eq!(closest("LINK6", &["link5", "link6"]), Some("link6"));
        assert_eq!(closest("flange", &["link1", "base_link"]), None);
    }
}
