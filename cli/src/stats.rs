//! Size of the generated code: per function, the emitted operation counts, temporaries and lines
//! of code, compared with the operation counts of the generic recursive algorithms (Featherstone,
//! *Rigid Body Dynamics Algorithms*, 2008, Table 10.1) for the robot's number of joints.
//!
//! [`Stats::of`] is pure: it reads an [`Output`] (the scheduled functions and the printed files)
//! and measures; [`Stats::markdown`] and the `Serialize` impl (JSON) only print. `armgen stats`
//! is the command-line front of this module.
//!
//! * **Operation counts** are those of the scheduled straight-line program
//!   ([`armgen::ir::schedule::Function::op_count`]): one per emitted `+ − × ÷`, negation, `sin`
//!   or `cos` (a paired `sincos` counts as two), `sqrt`, `min`/`max`. Constant folding and
//!   common-subexpression elimination have already happened, so this is what the compiler gets.
//! * **Temporaries**: the SSA values of the program; **slots**: the locals the Rust back end
//!   declares after register allocation (the maximum number of simultaneously live values).
//! * **Lines**: lines of the emitted definition, from the signature to the closing brace (so
//!   one statement per line plus the stores), in the C source and in the Rust module.
//! * **Featherstone's counts** are for a generic, numeric implementation on an n-joint chain
//!   (RNEA 93n − 108 multiplications + 81n − 100 additions, CRBA 10n² + 22n − 32
//!   multiplications + 6n² + 37n − 43 additions); they exclude the sines and cosines of the joint
//!   transforms, which the emitted counts include. For a branched tree the CRBA count is an upper
//!   bound (the recursion stops at the root of each branch).

use armgen::control::Kind;
use armgen::generate::Output;
use armgen::ir::schedule::{Function, OpCount};
use serde::Serialize;
use std::fmt::Write as _;

/// What a measured function belongs to: a function group of the unit (`<name>.c` /
/// `<name>.rs`, [`armgen::functions`]) or the controllers (`<name>_control.c` /
/// `<name>_control.rs`). Serialized as the group's name (`"dynamics"`, …, `"controller"`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Group {
    /// A function of the unit, by its group.
    Unit(armgen::functions::Group),
    /// A controller kernel.
    Controller,
}

impl Group {
    /// The name printed and serialized.
    pub fn id(self) -> &'static str {
        match self {
            Group::Unit(g) => g.id(),
            Group::Controller => "controller",
        }
    }
}

impl Serialize for Group {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.id())
    }
}

/// The totals of one group, for budgeting code size and flash before choosing groups.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GroupStats {
    /// The group.
    pub group: Group,
    /// Number of functions.
    pub functions: usize,
    /// Emitted operations, summed.
    pub ops: usize,
    /// Lines of the C definitions, summed.
    pub c_lines: usize,
    /// `.text` bytes of the group's functions in single precision on a Cortex-M4F
    /// (`arm-none-eabi-gcc -O2`, see [`m4f_text`]); `None` when not measured.
    pub m4f_text: Option<usize>,
}

/// Measurements of one generated function.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FunctionStats {
    /// Name as used in this report: the dynamics function's name (`mass_matrix`, …) or, for a
    /// controller, `<law>_kernel` (the traced step), `hofa_split` or `safe_torque`.
    pub name: String,
    /// Dynamics or controller.
    pub group: Group,
    /// Emitted operations by kind.
    pub ops: OpCount,
    /// Sum of [`FunctionStats::ops`].
    pub total: usize,
    /// SSA temporaries of the scheduled program.
    pub temps: usize,
    /// Locals of the emitted Rust after slot allocation (the peak live set).
    pub slots: usize,
    /// Lines of the emitted C definition (`None` when C was not generated or not found).
    pub c_lines: Option<usize>,
    /// Lines of the emitted Rust definition (`None` when Rust was not generated or not found).
    pub rust_lines: Option<usize>,
}

/// The Cortex-M4F bytes no single group owns.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct M4fShared {
    /// `.text` of the helpers the functions share.
    pub text: usize,
    /// `.rodata` of the unit (tables such as the parameters, and constants).
    pub rodata: usize,
    /// The compiler command line, without the file names.
    pub flags: &'static str,
}

/// Operation counts of a generic algorithm.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct AlgorithmCount {
    /// Multiplications.
    pub mul: i64,
    /// Additions and subtractions.
    pub add: i64,
    /// `mul + add`.
    pub total: i64,
}

/// Featherstone's Table 10.1 counts for `n` joints.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Featherstone {
    /// Number of joints the counts are for.
    pub n: usize,
    /// Recursive Newton–Euler (inverse dynamics): 93n − 108 mul, 81n − 100 add.
    pub rnea: AlgorithmCount,
    /// Composite-rigid-body (mass matrix): 10n² + 22n − 32 mul, 6n² + 37n − 43 add.
    pub crba: AlgorithmCount,
}

impl Featherstone {
    /// The counts for `n` joints (clamped at zero for the smallest n, where the affine formulas
    /// go negative).
    pub fn new(n: usize) -> Featherstone {
        let k = n as i64;
        let count = |mul: i64, add: i64| {
            let (mul, add) = (mul.max(0), add.max(0));
            AlgorithmCount { mul, add, total: mul + add }
        };
        Featherstone {
            n,
            rnea: count(93 * k - 108, 81 * k - 100),
            crba: count(10 * k * k + 22 * k - 32, 6 * k * k + 37 * k - 43),
        }
    }
}

/// An emitted count divided by a reference count.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Ratio {
    /// What is compared, e.g. `inverse_dynamics / RNEA`.
    pub what: String,
    /// All emitted operations / reference multiplications + additions.
    pub total: f64,
    /// Emitted multiplications / reference multiplications (`None` for a reference that is not a
    /// Table 10.1 count).
    pub mul: Option<f64>,
    /// Emitted additions, subtractions and negations / reference additions (`None` as for `mul`).
    pub add: Option<f64>,
}

/// The measurements of one robot.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Stats {
    /// Identifier prefix of the generated code.
    pub robot: String,
    /// The robot description file.
    pub source: String,
    /// Number of actuated joints.
    pub dof: usize,
    /// Every generated function: the unit's, then the controller kernels when generated.
    pub functions: Vec<FunctionStats>,
    /// Per group: functions, operations, lines of C and, once measured ([`Stats::measure_m4f`]),
    /// the Cortex-M4F `.text`.
    pub groups: Vec<GroupStats>,
    /// The Cortex-M4F `.text` of what no single group owns (the shared sine/cosine kernel and
    /// helpers), and the `.rodata` of the whole unit (constant tables), once measured.
    pub m4f_shared: Option<M4fShared>,
    /// Featherstone's counts for n = dof.
    pub featherstone: Featherstone,
    /// `inverse_dynamics / RNEA`, `mass_matrix / CRBA`, the derivative functions over the
    /// function they differentiate (`inverse_dynamics_derivatives / inverse_dynamics`, …) and, with
    /// a controller, `hofa_kernel / inverse_dynamics` (the target: ≤ 3).
    pub ratios: Vec<Ratio>,
}

fn ratio(x: usize, y: i64) -> f64 {
    if y <= 0 {
        f64::NAN
    } else {
        x as f64 / y as f64
    }
}

impl Stats {
    /// Measures `output` (the result of [`armgen::Config::generate`]); `source` names the robot
    /// file in the report.
    pub fn of(output: &Output, source: &str) -> Stats {
        let unit = &output.unit;
        let text = |ext: &str| -> Vec<&str> {
            output.files.iter().filter(|f| f.name.ends_with(ext)).map(|f| f.contents.as_str()).collect()
        };
        let (c_files, rust_files) = (text(".c"), text(".rs"));
        let lines = |files: &[&str], anchors: &[String]| files.iter().find_map(|t| definition_lines(t, anchors));
        let measure = |f: &Function, name: String, group: Group, c: Vec<String>, rust: Vec<String>| {
            let ops = f.op_count();
            FunctionStats {
                name,
                group,
                total: ops.total(),
                ops,
                temps: f.temps.len(),
                slots: f.allocate_slots().names.len(),
                c_lines: lines(&c_files, &c),
                rust_lines: lines(&rust_files, &rust),
            }
        };
        let group_of =
            |name: &str| Group::Unit(armgen::functions::group_of(name).unwrap_or(armgen::functions::Group::Dynamics));
        let mut functions: Vec<FunctionStats> = unit
            .functions
            .iter()
            .map(|f| {
                measure(
                    f,
                    f.name.clone(),
                    group_of(&f.name),
                    vec![format!("void {}_{}(", unit.name, f.name)],
                    vec![format!("pub mod {} {{", unit.name), format!("pub fn {}(", f.name)],
                )
            })
            .collect();
        if let Some(cu) = &output.control {
            let ctl_mod = format!("pub mod {}_control {{", cu.name);
            for law in &cu.laws {
                let id = law.kind.id();
                functions.push(measure(
                    &law.kernel,
                    format!("{id}_kernel"),
                    Group::Controller,
                    vec![format!("void {}_{id}_{}(", cu.name, law.kernel.name)],
                    vec![ctl_mod.clone(), format!("pub mod {id} {{"), format!("fn {}(", law.kernel.name)],
                ));
                if let Some(split) = &law.split {
                    functions.push(measure(
                        split,
                        format!("{id}_{}", split.name),
                        Group::Controller,
                        vec![format!("void {}_{id}_{}(", cu.name, split.name)],
                        vec![ctl_mod.clone(), format!("pub mod {id} {{"), format!("fn {}(", split.name)],
                    ));
                }
            }
            if let Some(safe) = &cu.safe {
                functions.push(measure(
                    safe,
                    safe.name.clone(),
                    Group::Controller,
                    vec![format!("void {}_{}(", cu.name, safe.name)],
                    vec![ctl_mod.clone(), format!("fn {}(", safe.name)],
                ));
            }
        }
        let dof = output.robot.model.dof();
        let featherstone = Featherstone::new(dof);
        let find = |name: &str| functions.iter().find(|f| f.name == name);
        let mut ratios = Vec::new();
        for (name, alg, count) in
            [("inverse_dynamics", "RNEA", featherstone.rnea), ("mass_matrix", "CRBA", featherstone.crba)]
        {
            if let Some(f) = find(name) {
                ratios.push(Ratio {
                    what: format!("{name} / {alg}"),
                    total: ratio(f.total, count.total),
                    mul: Some(ratio(f.ops.mul, count.mul)),
                    add: Some(ratio(f.ops.add + f.ops.neg, count.add)),
                });
            }
        }
        for (d, base) in
            [("inverse_dynamics_derivatives", "inverse_dynamics"), ("forward_dynamics_derivatives", "forward_dynamics")]
        {
            if let (Some(d), Some(b)) = (find(d), find(base)) {
                ratios.push(Ratio {
                    what: format!("{} / {}", d.name, b.name),
                    total: ratio(d.total, b.total as i64),
                    mul: None,
                    add: None,
                });
            }
        }
        for kind in Kind::all() {
            let kernel = format!("{}_kernel", kind.id());
            if let (Some(step), Some(id)) = (find(&kernel), find("inverse_dynamics")) {
                ratios.push(Ratio {
                    what: format!("{kernel} / inverse_dynamics"),
                    total: ratio(step.total, id.total as i64),
                    mul: None,
                    add: None,
                });
            }
        }
        let mut groups: Vec<GroupStats> = Vec::new();
        for f in &functions {
            match groups.iter_mut().find(|g| g.group == f.group) {
                Some(g) => {
                    g.functions += 1;
                    g.ops += f.total;
                    g.c_lines += f.c_lines.unwrap_or(0);
                }
                None => groups.push(GroupStats {
                    group: f.group,
                    functions: 1,
                    ops: f.total,
                    c_lines: f.c_lines.unwrap_or(0),
                    m4f_text: None,
                }),
            }
        }
        Stats {
            robot: unit.name.clone(),
            source: source.to_string(),
            dof,
            functions,
            groups,
            m4f_shared: None,
            featherstone,
            ratios,
        }
    }

    /// Adds the Cortex-M4F `.text` per group ([`m4f_text`]) when `arm-none-eabi-gcc` is
    /// installed; returns false (and changes nothing) when it is not.
    pub fn measure_m4f(&mut self, output: &Output) -> armgen::Result<bool> {
        let Some(sizes) = m4f_text(output)? else { return Ok(false) };
        for g in &mut self.groups {
            g.m4f_text = Some(sizes.groups.iter().filter(|(k, _)| *k == g.group).map(|(_, v)| v).sum());
        }
        self.m4f_shared = Some(M4fShared { text: sizes.shared, rodata: sizes.rodata, flags: M4F_FLAGS });
        Ok(true)
    }

    /// The report as Markdown: a title line, the table of functions, Featherstone's counts and
    /// the ratios.
    pub fn markdown(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "### {} ({} DOF, {})\n", self.robot, self.dof, self.source);
        s.push_str(
            "| function | add/sub | mul | div | neg | sin/cos | sqrt | min/max | total | temps | slots | C lines | Rust lines |\n",
        );
        s.push_str("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
        let opt = |v: Option<usize>| v.map_or("–".to_string(), |v| v.to_string());
        for f in &self.functions {
            let o = &f.ops;
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                f.name,
                o.add,
                o.mul,
                o.div,
                o.neg,
                o.trig,
                o.sqrt,
                o.minmax,
                f.total,
                f.temps,
                f.slots,
                opt(f.c_lines),
                opt(f.rust_lines)
            );
        }
        let _ =
            writeln!(s, "\n| group | functions | ops | C lines | Cortex-M4F .text (f32) |\n|---|---:|---:|---:|---:|");
        for g in &self.groups {
            let text = g.m4f_text.map_or("–".to_string(), |b| format!("{b} B"));
            let _ = writeln!(s, "| {} | {} | {} | {} | {text} |", g.group.id(), g.functions, g.ops, g.c_lines);
        }
        match &self.m4f_shared {
            Some(m) => {
                let _ = writeln!(
                    s,
                    "\nCortex-M4F: `arm-none-eabi-gcc {}`, the unit in f32; shared helpers {} B of .text, tables and \
                     constants {} B of .rodata.",
                    m.flags, m.text, m.rodata
                );
            }
            None => s.push_str("\nCortex-M4F .text: not measured (arm-none-eabi-gcc is not installed).\n"),
        }
        let fs = &self.featherstone;
        let _ = writeln!(
            s,
            "\nFeatherstone, Table 10.1, n = {}: RNEA {} mul + {} add = {}; CRBA {} mul + {} add = {}.\n",
            fs.n, fs.rnea.mul, fs.rnea.add, fs.rnea.total, fs.crba.mul, fs.crba.add, fs.crba.total
        );
        if !self.ratios.is_empty() {
            s.push_str("| ratio | all ops | mul | add/sub/neg |\n|---|---:|---:|---:|\n");
            let r = |v: Option<f64>| v.map_or("–".to_string(), |v| format!("{v:.2}"));
            for x in &self.ratios {
                let _ = writeln!(s, "| {} | {:.2} | {} | {} |", x.what, x.total, r(x.mul), r(x.add));
            }
        }
        s.push('\n');
        s
    }
}

/// The flags of [`m4f_text`]: the deployment flags of the microcontroller tests, one section
/// per function so that each function's size can be read.
pub const M4F_FLAGS: &str =
    "-O2 -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard -ffunction-sections -fdata-sections -c";

/// Cortex-M4F sizes of a unit, by group.
pub struct M4fSizes {
    /// `.text` bytes per (group, function).
    pub groups: Vec<(Group, usize)>,
    /// `.text` of the helpers no group owns.
    pub shared: usize,
    /// `.rodata` of the unit.
    pub rodata: usize,
}

/// Compiles the unit of `output` (and its controllers, if any) in single precision with
/// `arm-none-eabi-gcc` ([`M4F_FLAGS`]) in a temporary folder and reads each function's `.text`
/// section (`arm-none-eabi-size -A`); a part of a split function counts to its function.
/// `Ok(None)` when the cross compiler is not installed.
pub fn m4f_text(output: &Output) -> armgen::Result<Option<M4fSizes>> {
    use armgen::back::{c::COptions, Precision};
    use std::process::Command;
    let installed = |tool: &str| Command::new(tool).arg("--version").output().is_ok_and(|o| o.status.success());
    if !installed("arm-none-eabi-gcc") || !installed("arm-none-eabi-size") {
        return Ok(None);
    }
    let unit = &output.unit;
    let dir = tempfile::tempdir().map_err(|source| armgen::Error::Write { path: std::env::temp_dir(), source })?;
    let werr = |path: &std::path::Path| {
        let path = path.to_path_buf();
        move |source| armgen::Error::Write { path, source }
    };
    let mut files = armgen::back::c::emit(unit, &COptions { precision: Precision::F32 })?;
    if let Some(cu) = &output.control {
        let mut cu = cu.clone();
        cu.precision = Precision::F32;
        files.extend(armgen::back::plan::c::emit(&cu)?);
    }
    let mut sizes = M4fSizes { groups: Vec::new(), shared: 0, rodata: 0 };
    for (name, text) in &files {
        let path = dir.path().join(name);
        std::fs::write(&path, text).map_err(werr(&path))?;
    }
    let fail = |what: String| armgen::Error::Backend { backend: "Cortex-M4F size", message: what };
    for (name, _) in files.iter().filter(|(n, _)| n.ends_with(".c")) {
        let control = name.ends_with("_control.c");
        let obj = dir.path().join(format!("{name}.o"));
        let out = Command::new("arm-none-eabi-gcc")
            .args(M4F_FLAGS.split_whitespace())
            .arg("-I")
            .arg(dir.path())
            .arg(dir.path().join(name))
            .arg("-o")
            .arg(&obj)
            .output()
            .map_err(|e| fail(format!("arm-none-eabi-gcc: {e}")))?;
        if !out.status.success() {
            return Err(fail(format!("arm-none-eabi-gcc {name}: {}", String::from_utf8_lossy(&out.stderr))));
        }
        let out = Command::new("arm-none-eabi-size")
            .arg("-A")
            .arg(&obj)
            .output()
            .map_err(|e| fail(format!("arm-none-eabi-size: {e}")))?;
        let prefix = format!("{}_", unit.name);
        for line in String::from_utf8_lossy(&out.stdout).lines() {
            let mut cols = line.split_whitespace();
            let (Some(section), Some(bytes)) = (cols.next(), cols.next().and_then(|b| b.parse::<usize>().ok())) else {
                continue;
            };
            if section.starts_with(".rodata") {
                sizes.rodata += bytes;
                continue;
            }
            let Some(symbol) = section.strip_prefix(".text.") else { continue };
            if control {
                sizes.groups.push((Group::Controller, bytes));
                continue;
            }
            // The function whose name is the longest prefix of the symbol (`mass_matrix_part3`).
            let rest = symbol.strip_prefix(&prefix).unwrap_or(symbol);
            let owner = unit
                .functions
                .iter()
                .filter(|f| rest == f.name || rest.starts_with(&format!("{}_", f.name)))
                .max_by_key(|f| f.name.len());
            match owner.and_then(|f| armgen::functions::group_of(&f.name)) {
                Some(g) => sizes.groups.push((Group::Unit(g), bytes)),
                None => sizes.shared += bytes,
            }
        }
    }
    Ok(Some(sizes))
}

/// Lines of the definition found by `anchors`: each anchor is searched (as a substring, on a line
/// that is not a declaration ending in `;`) from the line after the previous anchor's; the last
/// one starts the definition, which ends where its braces balance. `None` if an anchor is missing.
pub fn definition_lines(text: &str, anchors: &[String]) -> Option<usize> {
    let lines: Vec<&str> = text.lines().collect();
    let mut at = 0;
    for (k, anchor) in anchors.iter().enumerate() {
        let found = (at..lines.len()).find(|&i| {
            let l = lines[i].trim_start();
            l.contains(anchor.as_str())
                && !l.trim_end().ends_with(';')
                && !l.starts_with("//")
                && !l.starts_with('*')
                && !l.starts_with("/*")
        })?;
        at = if k + 1 == anchors.len() { found } else { found + 1 };
    }
    let mut depth = 0i64;
    let mut opened = false;
    for (i, l) in lines.iter().enumerate().skip(at) {
        for ch in l.chars() {
            match ch {
                '{' => {
                    depth += 1;
                    opened = true;
                }
                '}' => depth -= 1,
                _ => {}
            }
        }
        if opened && depth <= 0 {
            return Some(i - at + 1);
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn featherstone_counts() {
        // Table 10.1 at n = 6 (a 6-DOF arm): RNEA 450 + 386, CRBA 460 + 395.
        let f = Featherstone::new(6);
        assert_eq!((f.rnea.mul, f.rnea.add), (450, 386));
        assert_eq!((f.crba.mul, f.crba.add), (460, 395));
        assert_eq!(Featherstone::new(1).crba.total, 0);
    }

    #[test]
    fn definition_lines_balances_braces_and_skips_declarations() {
        let text = "void f(int x);\n/* void f( */\nvoid f(int x)\n{\n    if (x) { g(); }\n}\nvoid h(void)\n{\n}\n";
        assert_eq!(definition_lines(text, &["void f(".into()]), Some(4));
        assert_eq!(definition_lines(text, &["void h(".into()]), Some(3));
        assert_eq!(definition_lines(text, &["void k(".into()]), None);
        let rs = "pub mod a {\n    pub fn f() {\n    }\n}\npub mod b {\n    pub fn f() {\n        x();\n    }\n}\n";
        assert_eq!(definition_lines(rs, &["pub mod b {".into(), "pub fn f(".into()]), Some(3));
    }

    #[test]
    fn planar_arm_counts_match_the_scheduled_program() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let out = armgen::Config::new(root.join("urdf/planar2.urdf"))
            .langs(&[armgen::Lang::C, armgen::Lang::Rust])
            .functions(&["all"])
            .generate()
            .unwrap();
        let mut stats = Stats::of(&out, "urdf/planar2.urdf");
        assert_eq!(stats.dof, 2);
        assert_eq!(stats.functions.len(), out.unit.functions.len());
        for (s, f) in stats.functions.iter().zip(&out.unit.functions) {
            assert_eq!(s.ops, f.op_count());
            assert_eq!(s.total, f.op_count().total());
            // One line per statement (a sincos pair is one), plus signature, braces and stores:
            // the emitted definition is never shorter than the program.
            let statements = f.body.iter().filter(|s| !matches!(s.op, armgen::ir::schedule::Op::CosPaired(_))).count();
            assert!(s.c_lines.unwrap() >= statements + 2, "{}: C {:?}", s.name, s.c_lines);
            assert!(s.rust_lines.unwrap() >= statements + 2, "{}: Rust {:?}", s.name, s.rust_lines);
            assert!(s.slots <= s.temps);
        }
        let md = stats.markdown();
        assert!(md.contains("| inverse_dynamics |") && md.contains("inverse_dynamics / RNEA"));
        assert!(md.contains("| inverse_dynamics_derivatives |") && md.contains("| link2_jacobian |"), "{md}");
        assert!(md.contains("forward_dynamics_derivatives / forward_dynamics"));
        use armgen::functions::Group as G;
        let count = |g: G| stats.functions.iter().filter(|f| f.group == Group::Unit(g)).count();
        assert_eq!(count(G::Task), 3 * out.unit.frames.len());
        assert_eq!(count(G::Derivatives), 2);
        // The group totals add up to the functions'.
        assert_eq!(stats.groups.len(), 5);
        assert_eq!(
            stats.groups.iter().map(|g| g.ops).sum::<usize>(),
            stats.functions.iter().map(|f| f.total).sum::<usize>()
        );
        assert_eq!(stats.groups.iter().map(|g| g.functions).sum::<usize>(), stats.functions.len());
        assert!(md.contains("| dynamics | 7 |"), "{md}");
        // Where the cross compiler is installed, every group has code on the Cortex-M4F.
        if stats.measure_m4f(&out).unwrap() {
            for g in &stats.groups {
                assert!(g.m4f_text.is_some_and(|b| b > 100), "{:?}", g);
            }
            assert!(stats.markdown().contains("Cortex-M4F: `arm-none-eabi-gcc"));
        }
    }
}
