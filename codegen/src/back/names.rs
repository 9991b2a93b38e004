//! The one namer: makes identifiers legal in both C and Rust.

const C_KEYWORDS: &[&str] = &[
    "auto", "break", "case", "char", "const", "continue", "default", "do", "double", "else", "enum", "extern", "float",
    "for", "goto", "if", "inline", "int", "long", "register", "restrict", "return", "short", "signed", "sizeof",
    "static", "struct", "switch", "typedef", "union", "unsigned", "void", "volatile", "while", "bool", "true", "false",
];
const RUST_KEYWORDS: &[&str] = &[
    "as", "async", "await", "break", "const", "continue", "crate", "dyn", "else", "enum", "extern", "false", "fn",
    "for", "gen", "if", "impl", "in", "let", "loop", "match", "mod", "move", "mut", "pub", "ref", "return", "self",
    "Self", "static", "struct", "super", "trait", "true", "type", "unsafe", "use", "where", "while", "abstract",
    "become", "box", "do", "final", "macro", "override", "priv", "typeof", "unsized", "virtual", "yield", "try",
    "core", "std",
];

/// A lower-case snake-case identifier legal in C and Rust: non-alphanumerics become `_`, runs of
/// `_` collapse, a leading digit gets an `r` prefix, keywords get a `_` suffix.
pub fn snake(name: &str) -> String {
    let mut out = String::new();
    for ch in name.chars() {
        let c = if ch.is_ascii_alphanumeric() { ch.to_ascii_lowercase() } else { '_' };
        if c == '_' && out.ends_with('_') {
            continue;
        }
        out.push(c);
    }
    let mut out = out.trim_matches('_').to_string();
    if out.is_empty() {
        out = "robot".into();
    }
    if out.starts_with(|c: char| c.is_ascii_digit()) {
        out.insert(0, 'r');
    }
    if C_KEYWORDS.contains(&out.as_str()) || RUST_KEYWORDS.contains(&out.as_str()) {
        out.push('_');
    }
    // `<name>.h` must not shadow a system header: with `-I` on the output folder, the C library's
    // own `#include <features.h>` (from <stdint.h>) would pick up a robot called "features".
    if SYSTEM_HEADERS.contains(&out.as_str()) {
        out.push_str("_robot");
    }
    out
}

/// Basenames of C standard and common POSIX/glibc headers.
const SYSTEM_HEADERS: &[&str] = &[
    "alloca",
    "assert",
    "complex",
    "ctype",
    "endian",
    "errno",
    "features",
    "fenv",
    "float",
    "inttypes",
    "iso646",
    "limits",
    "locale",
    "malloc",
    "math",
    "memory",
    "setjmp",
    "signal",
    "stdalign",
    "stdarg",
    "stdatomic",
    "stdbool",
    "stddef",
    "stdint",
    "stdio",
    "stdlib",
    "stdnoreturn",
    "string",
    "strings",
    "tgmath",
    "threads",
    "time",
    "uchar",
    "unistd",
    "wchar",
    "wctype",
];

/// Upper camel case of [`snake`], for Rust type names.
pub fn camel(name: &str) -> String {
    snake(name)
        .split('_')
        .filter(|p| !p.is_empty())
        .map(|p| {
            let mut c = p.chars();
            match c.next() {
                Some(f) => f.to_ascii_uppercase().to_string() + c.as_str(),
                None => String::new(),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn legalises() {
        assert_eq!(snake("ur5e-robot.v2"), "ur5e_robot_v2");
        assert_eq!(snake("3dof"), "r3dof");
        assert_eq!(snake("double"), "double_");
        assert_eq!(snake("Panda Arm"), "panda_arm");
        assert_eq!(camel("panda_arm"), "PandaArm");
        assert_eq!(snake("--"), "robot");
        assert_eq!(snake("features"), "features_robot");
        assert_eq!(snake("Math"), "math_robot");
    }
}
