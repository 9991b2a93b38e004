//! `armgen check`'s C harness: the emitted C, compiled (strict C99, warnings are errors, e.g.
//! under sanitizers) together with a generated harness that reads the validation states of
//! [`armgen::check::check`] from a file, calls every function and prints every output with
//! `%.17g` (exact round trip); its results get their own rows: each function against the
//! reference, and the whole C against the interpreter. Everything is built in a temporary folder
//! that is removed afterwards.

use armgen::back::Unit;
use armgen::check::{Report, Row, Sample, REFERENCE_ROWS, TOL_DIRECT};
use armgen::ir::schedule::Function;
use armgen::{Error, Output, Result};
use armgen_runtime::compare::MaxError;
use std::fmt::Write as _;
use std::path::Path;
use std::process::Command;
use std::time::Instant;

/// Tolerance of the compiled C against the interpreter of the same program (relative to each
/// output's scale). Both evaluate the same operations in the same order in IEEE double (every
/// statement of a generated function is one operation, so C's contraction rules have nothing to
/// fuse), but not the same `sin`/`cos`: the interpreter calls Rust's, the C the generated
/// `sincos` polynomial, about 1 ulp apart; the conditioning of each function (for forward
/// dynamics, that of M) amplifies those ulps. A printing bug (wrong operand, index or sign)
/// gives errors of order 1.
pub const TOL_C_VS_INTERPRETER: f64 = 1e-12;

/// The strict flags the emitted C must compile under (warnings are errors): the one list, in
/// `cli/strict-c-flags.txt`, which the CI scripts and the workspace tests read too.
pub fn strict_c_flags() -> Vec<&'static str> {
    include_str!("../strict-c-flags.txt").split_whitespace().collect()
}

/// Whether and how [`c_check`] compiles and runs the emitted C.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub enum CCompiler {
    /// Interpreter rows only.
    Skip,
    /// `cc` if it is installed; otherwise the C rows are skipped and the report says so.
    #[default]
    Auto,
    /// This compiler command: the program and its flags, separated by spaces, e.g.
    /// `gcc -O2` or `clang -fsanitize=address,undefined -fno-sanitize-recover=all -g -O1`.
    /// [`strict_c_flags`], the sources, `-o` and `-lm` are appended. A missing program is an
    /// error (it was asked for).
    Command(String),
}

/// Adds the C rows to `report`: compiles `c_files` (the emitted `<name>.h` and `<name>.c`, as
/// generated or as read back from disk) with the harness, runs it on `samples` and compares.
pub fn c_check(
    out: &Output,
    c_files: &[(String, String)],
    cc: &CCompiler,
    samples: &[Sample],
    report: &mut Report,
) -> Result<()> {
    if out.precision != armgen::back::Precision::F64 {
        report.notes.push("C: skipped: the harness calls the f64 functions; this output is f32".into());
        return Ok(());
    }
    match cc {
        CCompiler::Skip => Ok(()),
        CCompiler::Auto => c_rows(&out.unit, c_files, "cc", false, samples, report),
        CCompiler::Command(cmd) => c_rows(&out.unit, c_files, cmd, true, samples, report),
    }
}

/// `armgen check`: generates `config` in memory (C and Rust), runs the interpreter rows on
/// `states` states and adds the C rows as `cc` says.
pub fn check_with(config: &armgen::Config, states: usize, cc: &CCompiler) -> Result<Report> {
    let mut config = config.clone();
    config.langs(&[armgen::Lang::C, armgen::Lang::Rust]);
    let out = config.generate()?;
    let (mut report, samples) = armgen::check::check(&out, states)?;
    c_check(&out, &emitted_c(&out), cc, &samples, &mut report)?;
    Ok(report)
}

/// The emitted C of `out`: its `.h` and `.c` files (dynamics only; the controller files are
/// checked by `armgen check --controller`).
pub fn emitted_c(out: &Output) -> Vec<(String, String)> {
    let stem = &out.unit.name;
    out.files
        .iter()
        .filter(|f| f.name == format!("{stem}.h") || f.name == format!("{stem}.c"))
        .map(|f| (f.name.clone(), f.contents.clone()))
        .collect()
}

/// The emitted C of `out` as written in `dir` (for `generate --check`: what is on disk).
pub fn c_on_disk(out: &Output, dir: &Path) -> Result<Vec<(String, String)>> {
    emitted_c(out)
        .into_iter()
        .map(|(name, _)| {
            let path = dir.join(&name);
            let text = std::fs::read_to_string(&path).map_err(|source| Error::Read { path, source })?;
            Ok((name, text))
        })
        .collect()
}

/// The first `max` lines of a tool's output, indented.
fn excerpt(bytes: &[u8], max: usize) -> String {
    let text = String::from_utf8_lossy(bytes);
    let mut lines: Vec<&str> = text.lines().take(max).collect();
    if text.lines().count() > max {
        lines.push("…");
    }
    lines.join("\n")
}

/// The C source of the harness: reads, from the file named by its argument, the number of
/// states and then, per state, the inputs of every function in `fs` in order; calls the
/// functions; prints every output array on one line with `%.17g`.
fn harness_source(unit: &Unit, fs: &[&Function]) -> String {
    let mut c = String::new();
    let _ = write!(
        c,
        "/* armgen check: test harness for {name}.c, generated for one run and deleted after it. */\n\
         #include <stdio.h>\n\
         #include \"{name}.h\"\n\n\
         static int read_array(FILE *in, double *a, int n)\n{{\n    int i;\n    for (i = 0; i < n; ++i) {{\n        \
         if (fscanf(in, \"%lf\", &a[i]) != 1) {{\n            return 0;\n        }}\n    }}\n    return 1;\n}}\n\n\
         static void print_array(const double *a, int n)\n{{\n    int i;\n    for (i = 0; i < n; ++i) {{\n        \
         printf(i == 0 ? \"%.17g\" : \" %.17g\", a[i]);\n    }}\n    printf(\"\\n\");\n}}\n\n\
         int main(int argc, char **argv)\n{{\n    FILE *in;\n    long states, s;\n    \
         if (argc != 2) {{\n        fprintf(stderr, \"usage: %s STATES_FILE\\n\", argv[0]);\n        return 2;\n    }}\n    \
         in = fopen(argv[1], \"r\");\n    if (in == NULL) {{\n        perror(argv[1]);\n        return 2;\n    }}\n    \
         if (fscanf(in, \"%ld\", &states) != 1) {{\n        fprintf(stderr, \"%s: no state count\\n\", argv[1]);\n        \
         return 2;\n    }}\n    for (s = 0; s < states; ++s) {{\n",
        name = unit.name
    );
    for f in fs {
        let size = |n: usize| n.max(1);
        let _ = writeln!(c, "        {{ /* {} */", f.name);
        for (k, p) in f.inputs.iter().enumerate() {
            let _ = writeln!(c, "            double in{k}[{}];", size(p.shape.len()));
        }
        for (k, p) in f.outputs.iter().enumerate() {
            let _ = writeln!(c, "            double out{k}[{}];", size(p.shape.len()));
        }
        for (k, p) in f.inputs.iter().enumerate() {
            let _ = writeln!(
                c,
                "            if (!read_array(in, in{k}, {})) {{\n                \
                 fprintf(stderr, \"state %ld: cannot read input {} of {}\\n\", s);\n                \
                 return 3;\n            }}",
                p.shape.len(),
                p.name,
                f.name
            );
        }
        let args: Vec<String> = (0..f.inputs.len())
            .map(|k| format!("in{k}"))
            .chain((0..f.outputs.len()).map(|k| format!("out{k}")))
            .collect();
        let _ = writeln!(c, "            {}_{}({});", unit.name, f.name, args.join(", "));
        for (k, p) in f.outputs.iter().enumerate() {
            let _ = writeln!(c, "            print_array(out{k}, {});", p.shape.len());
        }
        let _ = writeln!(c, "        }}");
    }
    c.push_str("    }\n    fclose(in);\n    return 0;\n}\n");
    c
}

/// Compiles the emitted C of `unit` with `cmd` and the strict flags, runs it on `samples` and
/// appends its rows (or a failed row, or a note saying why it was skipped) to `report`.
fn c_rows(
    unit: &Unit,
    c_files: &[(String, String)],
    cmd: &str,
    required: bool,
    samples: &[Sample],
    report: &mut Report,
) -> Result<()> {
    let words: Vec<&str> = cmd.split_whitespace().collect();
    let Some((program, flags)) = words.split_first() else {
        return Err(Error::Option {
            option: "--cc".into(),
            problem: "the compiler command is empty".into(),
            fix: "pass a compiler and its flags, e.g. --cc \"gcc -O2\", or --no-c to skip the C".into(),
        });
    };
    let (callable, skipped): (Vec<&Function>, Vec<&Function>) =
        unit.functions.iter().partition(|f| samples.first().is_none_or(|s| s.inputs_for(f).is_some()));
    if !skipped.is_empty() {
        let names: Vec<&str> = skipped.iter().map(|f| f.name.as_str()).collect();
        report.notes.push(format!("C: not called (the harness has no values for their inputs): {}", names.join(", ")));
    }
    let tmp_err = |source| Error::Write { path: std::env::temp_dir(), source };
    let dir = tempfile::Builder::new().prefix("armgen-check-").tempdir().map_err(tmp_err)?;
    let write = |name: &str, contents: &str| {
        let path = dir.path().join(name);
        std::fs::write(&path, contents).map_err(|source| Error::Write { path: path.clone(), source })?;
        Ok::<_, Error>(path)
    };
    let mut sources = Vec::new();
    for (name, contents) in c_files {
        let path = write(name, contents)?;
        if name.ends_with(".c") {
            sources.push(path);
        }
    }
    sources.push(write("harness.c", &harness_source(unit, &callable))?);
    let mut input = format!("{}\n", samples.len());
    for s in samples {
        for f in &callable {
            for a in s.inputs_for(f).expect("callable") {
                for v in a {
                    let _ = write!(input, "{v:e} ");
                }
                input.push('\n');
            }
        }
    }
    let states_file = write("states.txt", &input)?;
    let exe = dir.path().join("harness");
    let shown = format!("{} {}", words.join(" "), strict_c_flags().join(" "));
    let t0 = Instant::now();
    // Both run inside the temporary folder, so whatever they write (object files, sanitizer or
    // profiling logs) is removed with it.
    // A relative program path (`./my-cc`) means relative to where armgen was started.
    let program_path = match Path::new(program) {
        p if p.components().count() > 1 && p.is_relative() => {
            std::env::current_dir().map(|d| d.join(p)).unwrap_or_else(|_| p.to_path_buf())
        }
        p => p.to_path_buf(),
    };
    let compiled = Command::new(&program_path)
        .current_dir(dir.path())
        .args(flags)
        .args(strict_c_flags())
        // No -I: the sources find "<name>.h" next to themselves, and a -I folder would also be
        // searched for the system's <…> headers (a robot named "features" would hide glibc's
        // <features.h>).
        .args(&sources)
        .arg("-o")
        .arg(&exe)
        .arg("-lm")
        .output();
    let compiled = match compiled {
        Ok(o) => o,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            if required {
                return Err(Error::Option {
                    option: "--cc".into(),
                    problem: format!("the C compiler \"{program}\" was not found"),
                    fix: "install it, pass another compiler with --cc, or skip the C with --no-c".into(),
                });
            }
            report.notes.push(format!(
                "C: skipped: no C compiler found (\"{program}\" is not on PATH); install one or pass --cc"
            ));
            return Ok(());
        }
        Err(e) => {
            return Err(Error::Option {
                option: "--cc".into(),
                problem: format!("cannot run the C compiler \"{program}\": {e}"),
                fix: "pass a runnable compiler with --cc, or skip the C with --no-c".into(),
            })
        }
    };
    let compile_time = t0.elapsed();
    if !compiled.status.success() {
        report.rows.push(Row::failed("C compiles (strict flags, warnings = errors)"));
        report.notes.push(format!(
            "C: `{shown}` failed ({}):\n{}",
            compiled.status,
            excerpt(&[compiled.stdout, compiled.stderr].concat(), 40)
        ));
        return Ok(());
    }
    let t1 = Instant::now();
    let ran = Command::new(&exe)
        .current_dir(dir.path())
        .arg(&states_file)
        .output()
        .map_err(|source| Error::Write { path: exe.clone(), source })?;
    let run_time = t1.elapsed();
    if !ran.status.success() {
        report.rows.push(Row::failed("C harness runs (no crash, no sanitizer error)"));
        report.notes.push(format!(
            "C: the harness built with `{shown}` failed ({}):\n{}",
            ran.status,
            excerpt(&ran.stderr, 40)
        ));
        return Ok(());
    }
    let text = String::from_utf8_lossy(&ran.stdout);
    match compare_c(&text, &callable, samples) {
        Ok(rows) => report.rows.extend(rows),
        Err(problem) => {
            report.rows.push(Row::failed("C harness output readable"));
            report.notes.push(format!("C: the harness output is not what was expected: {problem}"));
            return Ok(());
        }
    }
    if !ran.stderr.is_empty() {
        report.notes.push(format!("C: the harness wrote to stderr:\n{}", excerpt(&ran.stderr, 20)));
    }
    report.notes.push(format!(
        "C: compiled with `{shown}` in {:.2} s; {} states × {} functions ran in {:.3} s",
        compile_time.as_secs_f64(),
        samples.len(),
        callable.len(),
        run_time.as_secs_f64()
    ));
    Ok(())
}

/// Reads the harness output and compares it with the reference (standard functions) and with
/// the interpreter (every function).
fn compare_c(text: &str, fs: &[&Function], samples: &[Sample]) -> std::result::Result<Vec<Row>, String> {
    let mut vs_reference = vec![MaxError::new(); REFERENCE_ROWS.len()];
    let mut vs_interpreter = MaxError::new();
    let mut lines = text.lines();
    for (k, s) in samples.iter().enumerate() {
        for f in fs {
            let inputs = s.inputs_for(f).expect("callable");
            let interpreted = f.run(&inputs);
            for (p, want) in f.outputs.iter().zip(&interpreted) {
                let line = lines.next().ok_or_else(|| format!("output ends at state {k}, function {}", f.name))?;
                let got: Vec<f64> = line
                    .split_whitespace()
                    .map(|w| w.parse::<f64>().map_err(|_| format!("\"{w}\" is not a number (state {k}, {})", f.name)))
                    .collect::<std::result::Result<_, _>>()?;
                if got.len() != p.shape.len() {
                    return Err(format!(
                        "state {k}, {} output {}: {} numbers instead of {}",
                        f.name,
                        p.name,
                        got.len(),
                        p.shape.len()
                    ));
                }
                vs_interpreter.add(&got, want);
                if f.outputs.len() == 1 {
                    if let (Some(r), Some(i)) =
                        (s.reference_of(&f.name), REFERENCE_ROWS.iter().position(|(n, _)| *n == f.name))
                    {
                        vs_reference[i].add(&got, r);
                    }
                }
            }
        }
    }
    if lines.any(|l| !l.trim().is_empty()) {
        return Err("more output than expected".into());
    }
    let mut rows: Vec<Row> = REFERENCE_ROWS
        .iter()
        .zip(&vs_reference)
        .filter(|((n, _), _)| fs.iter().any(|f| f.name == *n))
        .map(|((_, label), acc)| Row::new(&format!("C {label}"), acc, TOL_DIRECT))
        .collect();
    rows.push(Row::new(&format!("C = interpreter ({} functions)", fs.len()), &vs_interpreter, TOL_C_VS_INTERPRETER));
    Ok(rows)
}
