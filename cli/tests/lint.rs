//! No `fold` of `f64` with `f64::max` / `f64::min` anywhere in the workspace's Rust sources.
//!
//! `f64::max` drops NaN (`x.max(NaN) == x`), so `errors.fold(0.0, f64::max) <= tol` passes for a
//! function that returns NaN. Every extremum goes through `armgen_runtime::compare` instead
//! (`max_of`, `min_of`, `max_abs_of`, `nan_max`, `nan_min`: a NaN anywhere makes the result NaN).
//!
//! The check walks every `.rs` file under the repository root (skipping `target/`, the generated
//! crate `generated/` and hidden folders), blanks comments, string and character literals (line
//! numbers kept), and reports `file:line` for
//! * a `fold` / `try_fold` / `rfold` / `reduce` call whose arguments call `.max(` / `.min(` or
//!   name `…::max` / `…::min` (`f64::max` passed as the function, or called in a closure), unless
//!   the fold starts from an integer literal (an integer maximum is not NaN-prone);
//! * `f64::max`, `f64::min`, `f32::max` or `f32::min` passed as a function value anywhere (not
//!   followed by `(`).
//!
//! It cannot pass by finding nothing: it requires more than 100 scanned files, and the same
//! matcher must flag each known-bad snippet below (and none of the known-good ones).
//!
//! Only `std`: it also runs without cargo, from the repository root:
//! `rustc --edition 2021 --test cli/tests/lint.rs -o /tmp/lint && /tmp/lint`.

use std::fs;
use std::path::{Path, PathBuf};

/// Folders (relative to the root, `/`-separated) whose findings are not reported: none.
const ALLOWED: &[&str] = &[];

/// The repository root: the parent of this crate (`cli/`) under cargo, else the current folder.
fn root() -> PathBuf {
    match option_env!("CARGO_MANIFEST_DIR") {
        Some(d) => PathBuf::from(d).join(".."),
        None => PathBuf::from("."),
    }
}

/// Every `.rs` file under `dir`, skipping `target/`, `generated/` at the root and hidden folders.
fn sources(root: &Path, dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<PathBuf> = fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: cannot list: {e}", dir.display()))
        .map(|e| e.expect("directory entry").path())
        .collect();
    entries.sort();
    for p in entries {
        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if p.is_dir() {
            let top_generated = dir == root && name == "generated";
            if name == "target" || name.starts_with('.') || top_generated {
                continue;
            }
            sources(root, &p, out);
        } else if name.ends_with(".rs") {
            out.push(p);
        }
    }
}

/// `src` with every comment and every string / character literal replaced by spaces (newlines
/// kept, so line numbers stay), so that a pattern named in a doc comment or a message is not code.
fn blank(src: &str) -> String {
    let b: Vec<char> = src.chars().collect();
    let mut out: Vec<char> = b.clone();
    let is_ident = |c: char| c.is_alphanumeric() || c == '_';
    let clear = |out: &mut Vec<char>, from: usize, to: usize| {
        for c in &mut out[from..to.min(b.len())] {
            if *c != '\n' {
                *c = ' ';
            }
        }
    };
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        let next = b.get(i + 1).copied();
        let prev_ident = i > 0 && is_ident(b[i - 1]);
        if c == '/' && next == Some('/') {
            let end = b[i..].iter().position(|&x| x == '\n').map_or(b.len(), |k| i + k);
            clear(&mut out, i, end);
            i = end;
        } else if c == '/' && next == Some('*') {
            let (mut depth, mut j) = (1, i + 2);
            while j < b.len() && depth > 0 {
                if b[j] == '/' && b.get(j + 1) == Some(&'*') {
                    depth += 1;
                    j += 2;
                } else if b[j] == '*' && b.get(j + 1) == Some(&'/') {
                    depth -= 1;
                    j += 2;
                } else {
                    j += 1;
                }
            }
            clear(&mut out, i, j);
            i = j;
        } else if (c == 'r' || (c == 'b' && next == Some('r'))) && !prev_ident && {
            let s = if c == 'b' { i + 2 } else { i + 1 };
            let h = b[s..].iter().take_while(|&&x| x == '#').count();
            b.get(s + h) == Some(&'"')
        } {
            // Raw string r"…", r#"…"#, br"…".
            let s = if c == 'b' { i + 2 } else { i + 1 };
            let hashes = b[s..].iter().take_while(|&&x| x == '#').count();
            let mut j = s + hashes + 1;
            loop {
                if j >= b.len() {
                    break;
                }
                if b[j] == '"' && b[j + 1..].iter().take(hashes).filter(|&&x| x == '#').count() == hashes {
                    j += 1 + hashes;
                    break;
                }
                j += 1;
            }
            clear(&mut out, i, j);
            i = j;
        } else if c == '"' {
            let mut j = i + 1;
            while j < b.len() && b[j] != '"' {
                j += if b[j] == '\\' { 2 } else { 1 };
            }
            clear(&mut out, i, j + 1);
            i = j + 1;
        } else if c == '\'' {
            // A character literal ('x', '\n', '\u{..}', '\''), else a lifetime or label.
            let end = if next == Some('\\') {
                b[i + 2..].iter().position(|&x| x == '\'').map(|k| i + 2 + k + usize::from(b[i + 2] == '\''))
            } else if b.get(i + 2) == Some(&'\'') {
                Some(i + 2)
            } else {
                None
            };
            match end {
                Some(e) => {
                    clear(&mut out, i, e + 1);
                    i = e + 1;
                }
                None => i += 1,
            }
        } else {
            i += 1;
        }
    }
    out.into_iter().collect()
}

/// The arguments of the call whose `(` is at byte `open` of `code`, without the parentheses
/// (to the end of the text when unbalanced).
fn call_args(code: &str, open: usize) -> &str {
    let mut depth = 0usize;
    for (k, c) in code[open..].char_indices() {
        match c {
            '(' | '[' | '{' => depth += 1,
            ')' | ']' | '}' => {
                depth = depth.saturating_sub(1);
                if depth == 0 {
                    return &code[open + 1..open + k];
                }
            }
            _ => {}
        }
    }
    &code[open + 1..]
}

/// True when `text` calls `.max(` / `.min(` or names `…::max` / `…::min` (not `nan_max`,
/// `max_of`, `compare::max_abs_of`, …).
fn names_max_or_min(text: &str) -> bool {
    let t: Vec<char> = text.chars().collect();
    let is_ident = |c: char| c.is_alphanumeric() || c == '_';
    for i in 0..t.len() {
        for word in ["max", "min"] {
            let w: Vec<char> = word.chars().collect();
            if t.len() < i + 3 || t[i..i + 3] != w[..] {
                continue;
            }
            if t.get(i + 3).is_some_and(|&c| is_ident(c)) {
                continue;
            }
            let after = t[i + 3..].iter().find(|c| !c.is_whitespace()).copied();
            let dot = i >= 1 && t[i - 1] == '.';
            let path = i >= 2 && t[i - 2] == ':' && t[i - 1] == ':';
            if (dot && after == Some('(')) || path {
                return true;
            }
        }
    }
    false
}

/// True when `init` (a fold's first argument) is an integer literal such as `0` or `0usize`.
fn integer_literal(init: &str) -> bool {
    let s = init.trim();
    let digits = s.chars().take_while(|c| c.is_ascii_digit() || *c == '_').count();
    digits > 0
        && ["", "usize", "u8", "u16", "u32", "u64", "u128", "isize", "i8", "i16", "i32", "i64", "i128"]
            .contains(&&s[digits..])
}

/// The first argument of a call's argument text (up to the first top-level comma).
fn first_arg(args: &str) -> &str {
    let mut depth = 0usize;
    for (k, c) in args.char_indices() {
        match c {
            '(' | '[' | '{' => depth += 1,
            ')' | ']' | '}' => depth = depth.saturating_sub(1),
            ',' if depth == 0 => return &args[..k],
            _ => {}
        }
    }
    args
}

/// The 1-based line and a description of every finding in the Rust source `src`.
fn findings(src: &str) -> Vec<(usize, String)> {
    let code = blank(src);
    let line_of = |at: usize| code[..at].matches('\n').count() + 1;
    let is_ident = |c: char| c.is_alphanumeric() || c == '_';
    let mut found = Vec::new();
    let mut spans = Vec::new();
    for (open, _) in code.match_indices('(') {
        let head = code[..open].trim_end();
        let name_len = head.chars().rev().take_while(|&c| is_ident(c)).map(char::len_utf8).sum::<usize>();
        let name = &head[head.len() - name_len..];
        let before = head[..head.len() - name_len].trim_end();
        let method = ["fold", "try_fold", "rfold", "try_rfold", "reduce", "try_reduce"].contains(&name);
        if !method || !before.ends_with('.') {
            continue;
        }
        let args = call_args(&code, open);
        let integer = name.contains("fold") && integer_literal(first_arg(args));
        if names_max_or_min(args) && !integer {
            spans.push(open..open + args.len() + 2);
            found.push((
                line_of(open),
                format!(
                    "`{name}` with a max/min drops NaN; use armgen_runtime::compare::{{max_of, min_of, max_abs_of}}"
                ),
            ));
        }
    }
    for ty in ["f64::max", "f64::min", "f32::max", "f32::min"] {
        for (at, _) in code.match_indices(ty) {
            let rest = &code[at + ty.len()..];
            let bounded = !rest.starts_with(|c: char| is_ident(c));
            let called = rest.trim_start().starts_with('(');
            let start = at == 0 || !code[..at].ends_with(|c: char| is_ident(c) || c == ':');
            if bounded && !called && start && !spans.iter().any(|s| s.contains(&at)) {
                found
                    .push((line_of(at), format!("`{ty}` passed as a function drops NaN; use armgen_runtime::compare")));
            }
        }
    }
    found.sort();
    found
}

#[test]
fn the_matcher_flags_each_known_bad_form() {
    let bad = [
        "let m = v.iter().copied().fold(0.0, f64::max);",
        "let m = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));",
        "let m = v.iter().fold(0.0, |a, b| a.max(b));",
        "let m = v.iter().fold(0f64, |a, &b| f64::max(a, b));",
        "let m = v.iter().copied().fold(f64::INFINITY, f64::min);",
        "let m = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);",
        "let m = errs.iter().fold(worst, |x, &y| x.max(y));",
        "let (lo, hi) = ev.iter().fold((f64::MAX, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));",
        "let m = v.iter().copied().reduce(f64::max);",
        "let s = it.try_fold(0.0f64, |acc, s| s.map(|v| acc.max(v)));",
        "let m = v.iter().copied().map(|x| x).fold(0.0, f32::max);",
        "let m = v.iter()\n    .map(|x| x.abs())\n    .fold(\n        0.0,\n        f64::max,\n    );",
        "let m = v.iter().copied().rfold(1.0, |a, b| a.min(b));",
        "let f = f64::max;",
    ];
    for snippet in bad {
        let f = findings(snippet);
        assert_eq!(f.len(), 1, "not flagged exactly once: {snippet:?} -> {f:?}");
    }
    // A multi-line fold is reported at the line of its `(`.
    assert_eq!(findings("fn f() {\n    let m = v\n        .iter()\n        .fold(0.0, f64::max);\n}")[0].0, 4);
    let good = [
        "let m = armgen_runtime::compare::max_abs_of(v.iter());",
        "let m = max_of(&v).max(1e-3);",
        "let m = v.iter().copied().fold(0.0, nan_max);",
        "let m = v.iter().copied().fold(0.0, armgen_runtime::compare::nan_max);",
        "let s = v.iter().fold(0.0, |s, x| s + x);",
        "let n = v.iter().fold(0usize, |m, s| m.max(s.len()));",
        "// v.iter().fold(0.0, f64::max) in a comment",
        "/* v.iter().fold(0.0, f64::max) /* nested */ still a comment */ let x = 1;",
        "let s = \"v.iter().fold(0.0, f64::max)\";",
        "let s = r#\"v.iter().fold(0.0, \"f64::max\")\"#;",
        "let c = '\"'; let m = v.iter().fold(0.0, |s, x| s + x); let d = '\\'';",
        "fn f<'a>(v: &'a [f64]) -> f64 { f64::max(v[0], v[1]).min(2.0) }",
        "let m = f64::MAX; let k = v.iter().fold(0.0, |a, b| a + b.maximum);",
    ];
    for snippet in good {
        assert!(findings(snippet).is_empty(), "flagged: {snippet:?} -> {:?}", findings(snippet));
    }
}

#[test]
fn no_fold_with_f64_max_or_min() {
    let root = root();
    let mut files = Vec::new();
    sources(&root, &root, &mut files);
    for dir in ALLOWED {
        assert!(root.join(dir).is_dir(), "allow-listed folder {dir} does not exist: remove it from ALLOWED");
    }
    let mut report = Vec::new();
    let mut scanned = 0;
    let mut this_file = false;
    for path in &files {
        let rel = path.strip_prefix(&root).unwrap_or(path).to_string_lossy().replace('\\', "/");
        this_file |= rel == "cli/tests/lint.rs";
        let text = fs::read_to_string(path).unwrap_or_else(|e| panic!("{rel}: cannot read: {e}"));
        scanned += 1;
        if ALLOWED.iter().any(|d| rel.starts_with(d)) {
            continue;
        }
        for (line, what) in findings(&text) {
            report.push(format!("{rel}:{line}: {what}"));
        }
    }
    assert!(scanned > 100, "only {scanned} .rs files scanned under {}: wrong root?", root.display());
    assert!(this_file, "the walk did not reach cli/tests/lint.rs itself");
    assert!(report.is_empty(), "{} fold(s) that drop NaN:\n{}", report.len(), report.join("\n"));
}
