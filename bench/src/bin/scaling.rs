//! The scaling study: random serial chains (2 … 40 DOF) and branching trees (12 … 45 DOF), all
//! with generic (non-aligned) joint axes, rotated joint frames and random inertias
//! (`armgen_cli::random::random_robot`); per robot: generation time and peak memory, the emitted
//! operation count of every function, and the compile time of the emitted C (`gcc -O2 -c`) and
//! Rust (`rustc -O`, a library against a prebuilt `armgen-runtime`). Large functions are emitted
//! in parts (`Function::split`); the C is also compiled as it was before splitting existed (every
//! function whole, `SplitLimits::NEVER`), and callgrind counts the instructions of one call of
//! each of the five functions in both builds (when valgrind is installed).
//!
//! ```sh
//! cargo run --release -p armgen-bench --bin scaling                 # writes docs/scaling.{md,svg}
//! cargo run --release -p armgen-bench --bin scaling -- --quick      # 3 chains, 1 tree, to a temp folder
//! cargo run --release -p armgen-bench --bin scaling -- --out DIR --no-compile
//! cargo run --release -p armgen-bench --bin scaling -- --replot    # redraw docs/scaling.{md,svg} from docs/scaling.json
//! cargo run --release -p armgen-bench --bin scaling -- --compile-limit 300   # default 180 s of CPU per compiler run
//! cargo run --release -p armgen-bench --bin scaling -- --only chain:40,tree:29 --out DIR   # a reduced run
//! cargo run --release -p armgen-bench --bin scaling -- --functions all --out DIR   # every group (default: dynamics)
//! ```
//!
//! Each robot is generated in a child process (this binary with `--child`), so its peak resident
//! memory (`VmHWM`) is that of one generation, not of the whole study; generation time is the
//! CPU time (and, in parentheses, the wall time) of `Config::generate` (model, derivation,
//! scheduling, C and Rust printing; no controller). Compile times are the CPU time of the
//! compiler's whole process tree, which a shared machine barely disturbs (wall time would).
//! Everything is seeded: the robots, hence the operation counts and the sizes, are reproducible.

use armgen::back::c::COptions;
use armgen::ir::schedule::SplitLimits;
use armgen_cli::random::{random_robot, RandomRobot};
use armgen_cli::stats::Featherstone;
use plotters::prelude::*;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode, Stdio};
use std::time::{Duration, Instant};

const FUNCTIONS: [&str; 5] = ["inverse_dynamics", "mass_matrix", "coriolis_matrix", "gravity", "forward_dynamics"];
const SHORT: [&str; 5] = ["ID", "M", "C", "G", "FD"];
const CHAINS: [usize; 11] = [2, 4, 6, 8, 12, 16, 20, 24, 29, 34, 40];
const TREES: [usize; 5] = [12, 20, 29, 37, 45];
/// Probability that a new joint branches off a random earlier link (see `RandomRobot`).
const TREE_BRANCHING: f64 = 0.3;
/// Default CPU-time limit of one compiler run (`--compile-limit SECONDS`): a longer run is
/// stopped and reported as over the limit, which keeps the study's total time bounded.
const COMPILE_LIMIT: u64 = 180;

#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
enum Shape {
    Chain,
    Tree,
}

impl Shape {
    fn options(self, dof: usize) -> RandomRobot {
        RandomRobot {
            dof,
            branching: if self == Shape::Tree { TREE_BRANCHING } else { 0.0 },
            prismatic: 0.0,
            fixed: 0.0,
            generic_axes: true,
        }
    }
    fn seed(self, dof: usize) -> u64 {
        match self {
            Shape::Chain => dof as u64,
            Shape::Tree => 1000 + dof as u64,
        }
    }
    fn label(self) -> &'static str {
        match self {
            Shape::Chain => "chain",
            Shape::Tree => "tree",
        }
    }
}

/// What the child process measures.
#[derive(Debug, Serialize, Deserialize)]
struct Generated {
    name: String,
    max_depth: usize,
    generation_s: f64,
    generation_cpu_s: f64,
    peak_rss_kib: Option<u64>,
    ops: Vec<usize>,
    c_bytes: usize,
    rust_bytes: usize,
    /// Number of part helpers of the split functions (0: every function whole).
    #[serde(default)]
    parts: usize,
    /// Size of the C with every function whole.
    #[serde(default)]
    c_whole_bytes: usize,
}

#[derive(Debug, Serialize, Deserialize)]
struct Row {
    shape: Shape,
    dof: usize,
    gen: Generated,
    gcc_s: Option<Result<f64, String>>,
    rustc_s: Option<Result<f64, String>>,
    /// `gcc -O2` of the C with every function whole (as before splitting).
    #[serde(default)]
    gcc_whole_s: Option<Result<f64, String>>,
    /// Instructions of one call of each of the five functions (callgrind), split C.
    #[serde(default)]
    instructions: Option<u64>,
    /// The same, C with every function whole.
    #[serde(default)]
    instructions_whole: Option<u64>,
}

/// CPU time (user + system, s) of this process, or of its waited-for descendants.
fn cpu_seconds(who: libc::c_int) -> f64 {
    // SAFETY: getrusage only writes the struct it is given.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    unsafe { libc::getrusage(who, &mut u) };
    let t = |tv: libc::timeval| tv.tv_sec as f64 + tv.tv_usec as f64 * 1e-6;
    t(u.ru_utime) + t(u.ru_stime)
}

fn peak_rss_kib() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// The environment variable through which `--functions LIST` reaches the child processes.
const FUNCTIONS_ENV: &str = "ARMGEN_SCALING_FUNCTIONS";

/// `--child chain|tree DOF DIR`: generate one robot into DIR, print [`Generated`] as JSON.
fn child(shape: &str, dof: &str, dir: &Path, part: Option<usize>) -> Result<(), String> {
    let shape = match shape {
        "chain" => Shape::Chain,
        "tree" => Shape::Tree,
        s => return Err(format!("unknown shape {s}")),
    };
    let dof: usize = dof.parse().map_err(|e| format!("DOF {dof}: {e}"))?;
    let desc = random_robot(shape.seed(dof), shape.options(dof));
    let mut gen = armgen::Config::from_description(desc);
    gen.langs(&[armgen::Lang::C, armgen::Lang::Rust]);
    // Set by the parent for `--functions LIST` (default: the default groups).
    if let Ok(list) = std::env::var(FUNCTIONS_ENV) {
        gen.functions(&list.split(',').collect::<Vec<_>>());
    }
    let (t0, c0) = (Instant::now(), cpu_seconds(libc::RUSAGE_SELF));
    let out = gen.generate().map_err(|e| e.to_string())?;
    let (generation_s, generation_cpu_s) = (t0.elapsed().as_secs_f64(), cpu_seconds(libc::RUSAGE_SELF) - c0);
    let peak = peak_rss_kib();
    out.write(dir).map_err(|e| e.to_string())?;
    let limits = SplitLimits { part: part.unwrap_or(armgen::ir::schedule::PART_STATEMENTS), ..SplitLimits::default() };
    if part.is_some() {
        // `--part N`: the C split into parts of about N statements instead of the default.
        for (file, text) in
            armgen::back::c::emit_with(&out.unit, &COptions::default(), limits).map_err(|e| e.to_string())?
        {
            std::fs::write(dir.join(file), text).map_err(|e| e.to_string())?;
        }
    }
    let mut depth = vec![0usize; out.robot.model.dof()];
    for i in 0..depth.len() {
        depth[i] = 1 + out.robot.model.parent(i).map_or(0, |p| depth[p]);
    }
    let ops = FUNCTIONS
        .iter()
        .map(|name| out.unit.functions.iter().find(|f| f.name == *name).map_or(0, |f| f.op_count().total()))
        .collect();
    let size = |ext: &str| out.files.iter().filter(|f| f.name.ends_with(ext)).map(|f| f.contents.len()).sum();
    // The C as it was before splitting: every function whole.
    let whole =
        armgen::back::c::emit_with(&out.unit, &COptions::default(), SplitLimits::NEVER).map_err(|e| e.to_string())?;
    let (_, whole_c) = whole.iter().find(|(n, _)| n.ends_with(".c")).ok_or("no C source")?;
    std::fs::write(dir.join(format!("{}_whole.c", out.unit.name)), whole_c).map_err(|e| e.to_string())?;
    let parts = out.unit.functions.iter().filter_map(|f| f.split_with(limits)).map(|s| s.parts.len()).sum();
    let g = Generated {
        name: out.unit.name.clone(),
        max_depth: depth.iter().copied().max().unwrap_or(0),
        generation_s,
        generation_cpu_s,
        peak_rss_kib: peak,
        ops,
        c_bytes: size(".c"),
        rust_bytes: size(".rs"),
        parts,
        c_whole_bytes: whole_c.len(),
    };
    println!("{}", serde_json::to_string(&g).map_err(|e| e.to_string())?);
    Ok(())
}

/// CPU time (s) used so far by process `pid` and all its descendants, live or waited-for
/// (`/proc/<pid>/stat` utime + stime + cutime + cstime, children from `/proc/<pid>/task/*/children`).
fn tree_cpu_seconds(pid: u32) -> f64 {
    // SAFETY: sysconf has no preconditions.
    let tick = unsafe { libc::sysconf(libc::_SC_CLK_TCK) }.max(1) as f64;
    let own = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok().map_or(0.0, |s| {
        // Fields after the parenthesised command name: state is field 3, utime field 14.
        let rest = s.rsplit_once(')').map_or("", |(_, r)| r);
        let f: Vec<f64> = rest.split_whitespace().map(|x| x.parse().unwrap_or(0.0)).collect();
        f.get(11..15).map_or(0.0, |t| t.iter().sum::<f64>()) / tick
    });
    let mut children = 0.0;
    if let Ok(tasks) = std::fs::read_dir(format!("/proc/{pid}/task")) {
        for t in tasks.flatten() {
            let list = std::fs::read_to_string(t.path().join("children")).unwrap_or_default();
            children += list.split_whitespace().filter_map(|c| c.parse().ok()).map(tree_cpu_seconds).sum::<f64>();
        }
    }
    own + children
}

/// Runs `cmd` in its own process group, returns the CPU time (user + system, s) it and its
/// descendants used, or why it failed (non-zero exit, or over `limit` of CPU time, when the whole
/// group is killed). CPU time rather than wall time: the machine may be shared, and a compiler's
/// CPU time barely depends on what else runs. The compiler's messages go to `log`.
fn timed(cmd: &mut Command, limit: Duration, log: &Path) -> Result<f64, String> {
    use std::os::unix::process::CommandExt;
    let c0 = cpu_seconds(libc::RUSAGE_CHILDREN);
    let err = std::fs::File::create(log).map_err(|e| format!("{}: {e}", log.display()))?;
    let mut c = cmd.stdout(Stdio::null()).stderr(err).process_group(0).spawn().map_err(|e| format!("{cmd:?}: {e}"))?;
    loop {
        if let Some(status) = c.try_wait().map_err(|e| e.to_string())? {
            if status.success() {
                return Ok(cpu_seconds(libc::RUSAGE_CHILDREN) - c0);
            }
            let text = std::fs::read_to_string(log).unwrap_or_default();
            return Err(format!("{cmd:?} failed: {}", text.lines().take(5).collect::<Vec<_>>().join(" / ")));
        }
        if tree_cpu_seconds(c.id()) > limit.as_secs_f64() {
            // SAFETY: kill(2) on the process group this function created (pgid = the child's pid).
            unsafe { libc::kill(-(c.id() as libc::pid_t), libc::SIGKILL) };
            let _ = c.wait();
            return Err(format!("over {} s", limit.as_secs()));
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// Builds `armgen-runtime` once (a throw-away cargo project in `dir`), returns the `rustc`
/// arguments that link a generated module against it.
fn prebuilt_runtime(dir: &Path) -> Result<Vec<String>, String> {
    let root = armgen_bench::workspace_root();
    std::fs::create_dir_all(dir.join("src")).map_err(|e| e.to_string())?;
    let manifest = format!(
        "[package]\nname = \"scaling-runtime\"\nversion = \"0.0.0\"\nedition = \"2021\"\npublish = false\n\n\
         [dependencies]\narmgen-runtime = {{ path = {:?} }}\n\n[workspace]\n",
        root.join("runtime").display().to_string()
    );
    std::fs::write(dir.join("Cargo.toml"), manifest).map_err(|e| e.to_string())?;
    std::fs::write(dir.join("src/lib.rs"), "pub use armgen_runtime;\n").map_err(|e| e.to_string())?;
    // The workspace's lock file pins the same libm, so no registry look-up is needed.
    let _ = std::fs::copy(root.join("Cargo.lock"), dir.join("Cargo.lock"));
    let target = dir.join("target");
    let build = |offline: bool| {
        let mut c = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
        c.args(["build", "--release", "--message-format=json", "--quiet"])
            .current_dir(dir)
            .env("CARGO_TARGET_DIR", &target)
            .env_remove("RUSTFLAGS")
            .env_remove("CARGO_ENCODED_RUSTFLAGS");
        if offline {
            c.arg("--offline");
        }
        c.output()
    };
    let out = match build(true) {
        Ok(o) if o.status.success() => o,
        _ => build(false).map_err(|e| e.to_string())?,
    };
    if !out.status.success() {
        return Err(format!("building armgen-runtime failed: {}", String::from_utf8_lossy(&out.stderr)));
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let rlib = text
        .lines()
        .filter(|l| l.contains("\"compiler-artifact\"") && l.contains("\"name\":\"armgen_runtime\""))
        .find_map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).ok()?;
            v["filenames"]
                .as_array()?
                .iter()
                .filter_map(|f| f.as_str())
                .find(|f| f.ends_with(".rlib"))
                .map(String::from)
        })
        .ok_or("no armgen_runtime rlib in cargo's output")?;
    Ok(vec![
        "--extern".into(),
        format!("armgen_runtime={rlib}"),
        "-L".into(),
        format!("dependency={}", target.join("release/deps").display()),
    ])
}

/// A harness that calls each of the five functions once per iteration, cycling over 4 fixed
/// states, `argv[1]` iterations.
fn harness(name: &str) -> String {
    let up = name.to_ascii_uppercase();
    format!(
        "#include <stdio.h>\n#include <stdlib.h>\n#include \"{name}.h\"\n#define N {up}_DOF\n\
         static double q[4][N], qd[4][N], x[4][N], out[N * N], acc;\n\
         int main(int argc, char **argv) {{\n  long n = argc > 1 ? atol(argv[1]) : 1;\n\
           for (int k = 0; k < 4; k++) for (int i = 0; i < N; i++) {{\n\
             q[k][i] = 0.3 * (i + 1) - 0.7 * k; qd[k][i] = 0.1 * k - 0.05 * i; x[k][i] = 0.2 * i - k; }}\n\
           for (long c = 0; c < n; c++) {{\n    int k = (int)(c % 4);\n\
             {name}_inverse_dynamics(q[k], qd[k], x[k], out); acc += out[0];\n\
             {name}_mass_matrix(q[k], out); acc += out[0];\n\
             {name}_coriolis_matrix(q[k], qd[k], out); acc += out[0];\n\
             {name}_gravity(q[k], out); acc += out[0];\n\
             {name}_forward_dynamics(q[k], qd[k], x[k], out); acc += out[0];\n  }}\n\
           printf(\"%g\\n\", acc);\n  return 0;\n}}\n"
    )
}

/// Instructions per iteration of the harness linked with `object` (callgrind: the whole
/// program's count at 2N iterations minus at N, over N), or `None` without valgrind.
fn instructions(cc: &str, dir: &Path, name: &str, object: &Path) -> Option<u64> {
    let exe = dir.join("harness");
    let ok = Command::new(cc)
        .args(["-O2", "-I"])
        .arg(dir)
        .arg(dir.join("harness.c"))
        .arg(object)
        .args(["-lm", "-o"])
        .arg(&exe)
        .status()
        .ok()?
        .success();
    if !ok {
        eprintln!("warning: {name}: linking the instruction-count harness failed");
        return None;
    }
    let count = |n: u64| -> Option<u64> {
        let out = Command::new("valgrind")
            .args(["--tool=callgrind", "--callgrind-out-file=/dev/null"])
            .arg(&exe)
            .arg(n.to_string())
            .output()
            .ok()?;
        let text = String::from_utf8_lossy(&out.stderr);
        text.lines().find_map(|l| l.split("Collected : ").nth(1)).and_then(|v| v.trim().parse().ok())
    };
    const N: u64 = 8;
    let (a, b) = (count(N)?, count(2 * N)?);
    Some((b.saturating_sub(a) + N / 2) / N)
}

fn fmt_count(c: Option<u64>) -> String {
    c.map_or("–".into(), |c| c.to_string())
}

fn fmt_time(t: &Option<Result<f64, String>>) -> String {
    match t {
        None => "–".into(),
        Some(Ok(s)) if *s < 10.0 => format!("{s:.2} s"),
        Some(Ok(s)) => format!("{s:.1} s"),
        Some(Err(e)) if e.starts_with("over ") => format!("> {}", e[5..].split(" (").next().unwrap_or("")),
        Some(Err(_)) => "failed".into(),
    }
}

fn markdown(rows: &[Row], compile: bool, cc: &str, limit: u64) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Random robots from `armgen_cli::random::random_robot` (generic joint axes, rotated joint frames, random \
         inertias; chains: seed = DOF; trees: seed = 1000 + DOF, branching probability {TREE_BRANCHING}). \
         Operation counts: all emitted operations (add/sub, mul, div, neg, sin/cos, sqrt). RNEA and CRBA: \
         Featherstone, Table 10.1 (mul + add) for the same n. Generation: CPU time (wall time in parentheses) \
         of `Config::generate` (C and Rust, no controller) in its own process; peak RSS: that process's `VmHWM`. \
         Parts: number of helper functions the split functions are printed in (functions over {} statements, parts of \
         about {}; 0: every function whole).{}\n",
        armgen::ir::schedule::SPLIT_ABOVE,
        armgen::ir::schedule::PART_STATEMENTS,
        if compile {
            format!(
                " Compile: `{cc} -O2 -c` of the emitted C (split, and *whole*: every function in one piece, as before \
                 splitting) and `rustc -O --crate-type lib` of the emitted Rust against a prebuilt `armgen-runtime`: CPU \
                 time (user + system, all threads); a run over {limit} s of CPU time is stopped, and the larger robots \
                 of that shape are then not compiled by it. Instructions: callgrind's count for one call of each of the \
                 five functions, the objects of those two `{cc} -O2` builds."
            )
        } else {
            String::new()
        }
    );
    s.push_str(
        "| robot | DOF | depth | generation | peak RSS | ID | M | C | G | FD | ID / RNEA | M / CRBA | C source | parts | gcc -O2 whole | gcc -O2 | instructions whole | instructions | rustc -O |\n\
         |---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for r in rows {
        let f = Featherstone::new(r.dof);
        let g = &r.gen;
        let _ = writeln!(
            s,
            "| {} | {} | {} | {:.3} s ({:.3} s) | {} | {} | {} | {} | {} | {} | {:.2} | {:.2} | {} KiB | {} | {} | {} | {} | {} | {} |",
            r.shape.label(),
            r.dof,
            g.max_depth,
            g.generation_cpu_s,
            g.generation_s,
            g.peak_rss_kib.map_or("–".into(), |k| format!("{:.0} MiB", k as f64 / 1024.0)),
            g.ops[0],
            g.ops[1],
            g.ops[2],
            g.ops[3],
            g.ops[4],
            g.ops[0] as f64 / f.rnea.total as f64,
            g.ops[1] as f64 / f.crba.total as f64,
            g.c_bytes / 1024,
            g.parts,
            fmt_time(&r.gcc_whole_s),
            fmt_time(&r.gcc_s),
            fmt_count(r.instructions_whole),
            fmt_count(r.instructions),
            fmt_time(&r.rustc_s),
        );
    }
    // Growth exponents between the smallest and largest chain: d log(ops) / d log(n).
    let chains: Vec<&Row> = rows.iter().filter(|r| r.shape == Shape::Chain && r.dof >= 8).collect();
    if let (Some(a), Some(b)) = (chains.first(), chains.last()) {
        if b.dof > a.dof {
            let slope = |x: f64, y: f64| (y / x).ln() / (b.dof as f64 / a.dof as f64).ln();
            let parts: Vec<String> = SHORT
                .iter()
                .enumerate()
                .map(|(k, n)| format!("{n} {:.2}", slope(a.gen.ops[k] as f64, b.gen.ops[k] as f64)))
                .collect();
            let _ = writeln!(
                s,
                "\nGrowth exponent of the chains' op counts from {} to {} DOF (log-log slope): {}; generation CPU time {:.2}.",
                a.dof,
                b.dof,
                parts.join(", "),
                slope(a.gen.generation_cpu_s, b.gen.generation_cpu_s)
            );
        }
    }
    s
}

/// The font the plot's text is laid out with (the SVG names the family `sans-serif`; the
/// viewer draws it with its own font).
const FONT: &str = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";

fn plot(rows: &[Row], path: &Path) -> Result<(), Box<dyn std::error::Error>> {
    let bytes = std::fs::read(FONT).map_err(|e| format!("{FONT}: {e} (install fonts-dejavu-core)"))?;
    plotters::style::register_font("sans-serif", FontStyle::Normal, Box::leak(bytes.into_boxed_slice()))
        .map_err(|_| format!("{FONT}: not a usable font"))?;
    let root = SVGBackend::new(path, (900, 620)).into_drawing_area();
    root.fill(&WHITE)?;
    let max_ops = rows.iter().flat_map(|r| r.gen.ops.iter().copied()).max().unwrap_or(10) as f64;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "Emitted operations vs DOF: random generic-axis chains (lines) and trees (triangles)",
            ("sans-serif", 18),
        )
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(64)
        .build_cartesian_2d((1.8f64..50f64).log_scale(), (10f64..max_ops * 3.0).log_scale())?;
    chart
        .configure_mesh()
        .x_desc("DOF n")
        .y_desc("operations per call")
        .x_label_formatter(&|x| format!("{x:.0}"))
        .y_label_formatter(&|y| format!("{y:.0e}"))
        .draw()?;
    let colors = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
    ];
    for (k, name) in SHORT.iter().enumerate() {
        let color = colors[k];
        let chain: Vec<(f64, f64)> =
            rows.iter().filter(|r| r.shape == Shape::Chain).map(|r| (r.dof as f64, r.gen.ops[k] as f64)).collect();
        let tree: Vec<(f64, f64)> =
            rows.iter().filter(|r| r.shape == Shape::Tree).map(|r| (r.dof as f64, r.gen.ops[k] as f64)).collect();
        chart
            .draw_series(LineSeries::new(chain.clone(), color.stroke_width(2)))?
            .label(*name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
        chart.draw_series(chain.iter().map(|&p| Circle::new(p, 3, color.filled())))?;
        chart.draw_series(tree.iter().map(|&p| TriangleMarker::new(p, 5, color.filled())))?;
    }
    let ns: Vec<f64> = (2..=45).map(|n| n as f64).collect();
    let featherstone = [
        ("RNEA, Featherstone 10.1 (~n)", BLACK, (|n: usize| Featherstone::new(n).rnea.total) as fn(usize) -> i64),
        ("CRBA, Featherstone 10.1 (~n²)", RGBColor(120, 120, 120), |n: usize| Featherstone::new(n).crba.total),
    ];
    for (label, color, f) in featherstone {
        let pts: Vec<(f64, f64)> = ns.iter().map(|&n| (n, f(n as usize) as f64)).filter(|p| p.1 > 0.0).collect();
        chart
            .draw_series(DashedLineSeries::new(pts, 6, 4, color.stroke_width(1)))?
            .label(label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(1)));
    }
    // Pure slopes through the 8-DOF chain's ID (n), M (n²) and C (n²).
    if let Some(r8) = rows.iter().find(|r| r.shape == Shape::Chain && r.dof == 8) {
        for (k, p, label) in [(0usize, 1i32, "∝ n"), (1, 2, "∝ n²"), (2, 2, "∝ n²")] {
            let y8 = r8.gen.ops[k] as f64;
            let pts: Vec<(f64, f64)> = ns.iter().map(|&n| (n, y8 * (n / 8.0).powi(p))).collect();
            let color = RGBColor(190, 190, 190);
            chart
                .draw_series(DottedLineSeries::new(pts, 2, 5, move |c| Circle::new(c, 1, color.filled())))?
                .label(format!("{label} (through the 8-DOF chain's {})", SHORT[k]))
                .legend(move |(x, y)| Circle::new((x + 10, y), 2, color.filled()));
        }
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 13))
        .draw()?;
    root.present()?;
    Ok(())
}

fn run(args: &[String]) -> Result<(), String> {
    let quick = args.iter().any(|a| a == "--quick");
    let compile = !args.iter().any(|a| a == "--no-compile");
    let out = match args.iter().position(|a| a == "--out") {
        Some(i) => PathBuf::from(args.get(i + 1).ok_or("--out needs a folder")?),
        None if quick => std::env::temp_dir().join("armgen-scaling-quick"),
        None => armgen_bench::workspace_root().join("docs"),
    };
    let limit = match args.iter().position(|a| a == "--compile-limit") {
        Some(i) => Duration::from_secs(
            args.get(i + 1).and_then(|v| v.parse().ok()).ok_or("--compile-limit needs a number of seconds")?,
        ),
        None => Duration::from_secs(COMPILE_LIMIT),
    };
    let cc = std::env::var("CC").unwrap_or_else(|_| "gcc".into());
    // `--part N`: C parts of about N statements instead of the default (for choosing it).
    let part: Option<usize> = match args.iter().position(|a| a == "--part") {
        Some(i) => Some(args.get(i + 1).and_then(|v| v.parse().ok()).ok_or("--part needs a number of statements")?),
        None => None,
    };
    let count_instructions = Command::new("valgrind").arg("--version").output().is_ok_and(|o| o.status.success());
    if !count_instructions {
        eprintln!("warning: valgrind is not installed: no instruction counts (apt-get install valgrind)");
    }
    // `--only chain:24,tree:29`: a reduced run of the listed robots.
    let only: Option<Vec<(Shape, usize)>> = match args.iter().position(|a| a == "--only") {
        Some(i) => Some(
            args.get(i + 1)
                .ok_or("--only needs a list such as chain:24,tree:29")?
                .split(',')
                .map(|item| {
                    let (shape, dof) = item.split_once(':').ok_or(format!("--only: {item}: expected SHAPE:DOF"))?;
                    let shape = match shape {
                        "chain" => Shape::Chain,
                        "tree" => Shape::Tree,
                        s => return Err(format!("--only: unknown shape {s} (chain or tree)")),
                    };
                    Ok((shape, dof.parse().map_err(|e| format!("--only: {item}: {e}"))?))
                })
                .collect::<Result<_, String>>()?,
        ),
        None => None,
    };
    if args.iter().any(|a| a == "--replot") {
        let path = out.join("scaling.json");
        let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        let study: Study = serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
        return write_outputs(&study, &out);
    }
    let work = std::env::temp_dir().join(format!("armgen-scaling-{}", std::process::id()));
    std::fs::create_dir_all(&work).map_err(|e| e.to_string())?;
    let rustc_args = if compile { Some(prebuilt_runtime(&work.join("runtime"))?) } else { None };
    let configs: Vec<(Shape, usize)> = if let Some(only) = only {
        only
    } else if quick {
        vec![(Shape::Chain, 2), (Shape::Chain, 6), (Shape::Chain, 12), (Shape::Tree, 12)]
    } else {
        CHAINS.iter().map(|&n| (Shape::Chain, n)).chain(TREES.iter().map(|&n| (Shape::Tree, n))).collect()
    };
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let mut rows = Vec::new();
    let mut over_limit: Vec<(Shape, &str)> = Vec::new();
    for (shape, dof) in configs {
        let dir = work.join(format!("{}{dof}", shape.label()));
        std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
        let mut child_cmd = Command::new(&exe);
        child_cmd.args(["--child", shape.label(), &dof.to_string()]).arg(&dir);
        if let Some(i) = args.iter().position(|a| a == "--functions") {
            child_cmd.env(FUNCTIONS_ENV, args.get(i + 1).ok_or("--functions needs a list of groups")?);
        }
        if let Some(p) = part {
            child_cmd.arg(p.to_string());
        }
        let o = child_cmd.output().map_err(|e| e.to_string())?;
        if !o.status.success() {
            return Err(format!("{} {dof}: {}", shape.label(), String::from_utf8_lossy(&o.stderr)));
        }
        let gen: Generated = serde_json::from_slice(&o.stdout).map_err(|e| format!("child output: {e}"))?;
        let (mut gcc_s, mut rustc_s, mut gcc_whole_s) = (None, None, None);
        let (mut instructions_split, mut instructions_whole) = (None, None);
        if let Some(rargs) = &rustc_args {
            // Configurations come in increasing DOF per shape: once a compiler ran over the limit,
            // the larger robots of that shape are not compiled by it (reported as over the limit).
            let over = Err(format!("over {} s (a smaller {} was)", limit.as_secs(), shape.label()));
            let c = dir.join(format!("{}.c", gen.name));
            gcc_s = Some(if over_limit.contains(&(shape, "gcc")) {
                over.clone()
            } else {
                timed(
                    Command::new(&cc).args(["-O2", "-c"]).arg(&c).arg("-o").arg(dir.join("robot.o")),
                    limit,
                    &dir.join("gcc.log"),
                )
            });
            let whole = dir.join(format!("{}_whole.c", gen.name));
            gcc_whole_s = Some(if over_limit.contains(&(shape, "gcc whole")) {
                over.clone()
            } else {
                timed(
                    Command::new(&cc).args(["-O2", "-c"]).arg(&whole).arg("-o").arg(dir.join("robot_whole.o")),
                    limit,
                    &dir.join("gcc_whole.log"),
                )
            });
            if count_instructions {
                std::fs::write(dir.join("harness.c"), harness(&gen.name)).map_err(|e| e.to_string())?;
                if matches!(gcc_s, Some(Ok(_))) {
                    instructions_split = instructions(&cc, &dir, &gen.name, &dir.join("robot.o"));
                }
                if matches!(gcc_whole_s, Some(Ok(_))) {
                    instructions_whole = instructions(&cc, &dir, &gen.name, &dir.join("robot_whole.o"));
                }
            }
            let rs = dir.join(format!("{}.rs", gen.name));
            rustc_s = Some(if over_limit.contains(&(shape, "rustc")) {
                over
            } else {
                timed(
                    Command::new("rustc")
                        .args(["--edition", "2021", "--crate-type", "lib", "--crate-name", "robot", "-O"])
                        .args(rargs)
                        .arg("--out-dir")
                        .arg(&dir)
                        .arg(&rs),
                    limit,
                    &dir.join("rustc.log"),
                )
            });
            for (what, r) in [("gcc", &gcc_s), ("rustc", &rustc_s), ("gcc whole", &gcc_whole_s)] {
                if matches!(r, Some(Err(e)) if e.starts_with("over ")) {
                    over_limit.push((shape, what));
                }
            }
            for (what, r) in [("gcc", &gcc_s), ("rustc", &rustc_s), ("gcc whole", &gcc_whole_s)] {
                if let Some(Err(e)) = r {
                    eprintln!("warning: {} {dof}: {what}: {e}", shape.label());
                }
            }
        }
        eprintln!(
            "{:5} {:2} DOF: generated in {:.3} s, ops {:?}, {} parts, gcc whole {} / split {}, instructions whole {} / split {}, rustc {}",
            shape.label(),
            dof,
            gen.generation_s,
            gen.ops,
            gen.parts,
            fmt_time(&gcc_whole_s),
            fmt_time(&gcc_s),
            fmt_count(instructions_whole),
            fmt_count(instructions_split),
            fmt_time(&rustc_s)
        );
        rows.push(Row {
            shape,
            dof,
            gen,
            gcc_s,
            rustc_s,
            gcc_whole_s,
            instructions: instructions_split,
            instructions_whole,
        });
        let _ = std::fs::remove_dir_all(&dir);
    }
    let _ = std::fs::remove_dir_all(&work);
    std::fs::create_dir_all(&out).map_err(|e| e.to_string())?;
    let only_text = args.iter().position(|a| a == "--only").and_then(|i| args.get(i + 1).cloned());
    let study = Study { only: only_text, compile, cc, limit_s: limit.as_secs(), rows };
    let json = serde_json::to_string_pretty(&study).map_err(|e| e.to_string())?;
    std::fs::write(out.join("scaling.json"), json + "\n").map_err(|e| e.to_string())?;
    write_outputs(&study, &out)
}

/// Everything measured, as saved in `scaling.json` (`--replot` redraws from it).
#[derive(Debug, Serialize, Deserialize)]
struct Study {
    /// `--only`'s list for a reduced run (`None`: the full set of robots).
    #[serde(default)]
    only: Option<String>,
    compile: bool,
    cc: String,
    limit_s: u64,
    rows: Vec<Row>,
}

fn write_outputs(study: &Study, out: &Path) -> Result<(), String> {
    let table = markdown(&study.rows, study.compile, &study.cc, study.limit_s);
    let md = format!(
        "# Scaling study\n\nGenerated by `cargo run --release -p armgen-bench --bin scaling` (plot: `scaling.svg`, \
         data: `scaling.json`){}.\n\n{table}",
        study.only.as_ref().map_or(String::new(), |o| format!(
            ", a reduced run of `--only {o}` (the full study takes longer than a session allows on a shared \
             machine)"
        ))
    );
    std::fs::write(out.join("scaling.md"), &md).map_err(|e| e.to_string())?;
    plot(&study.rows, &out.join("scaling.svg")).map_err(|e| format!("plot: {e}"))?;
    print!("{table}");
    eprintln!("wrote {} and {}", out.join("scaling.md").display(), out.join("scaling.svg").display());
    Ok(())
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = if args.first().map(String::as_str) == Some("--child") {
        match args.get(1..) {
            Some([shape, dof, dir]) => child(shape, dof, Path::new(dir), None),
            Some([shape, dof, dir, part]) => child(
                shape,
                dof,
                Path::new(dir),
                Some(part.parse().map_err(|e| format!("part {part}: {e}")).unwrap_or(0)),
            ),
            _ => Err("usage: scaling --child chain|tree DOF DIR [PART]".into()),
        }
    } else {
        run(&args)
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
