//! The one namer: makes identifiers legal in both C and Rust, and the escapers through which
//! every other piece of input text (file names, robot, link and joint names, spec values)
//! reaches a generated file:
//!
//! | context | function |
//! |---|---|
//! | identifier (C and Rust) | [`snake`], [`camel`] |
//! | comment or doc text (C `/* */`, C and Rust `//`, Rust `///` and `//!`) | [`comment_text`]; [`comment_line`] for a text of several lines |
//! | C string literal | [`c_string`] |
//! | Rust string literal | [`rust_string`] |
//!
//! Each output is plain printable ASCII: anything else (control characters, newlines, Unicode
//! bidirectional controls, any non-ASCII character) is written as an escape, so no input can
//! end a comment or a literal, start a new line of code, or be shown differently from what the
//! compiler reads.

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
/// `_` collapse, a leading digit gets an `r` prefix, keywords and system header names get a
/// `_robot` suffix.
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
    // A keyword gets a word, not a bare `_` (`self_` would make `self__control`, which is not
    // snake case).
    if C_KEYWORDS.contains(&out.as_str()) || RUST_KEYWORDS.contains(&out.as_str()) {
        out.push_str("_robot");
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

/// Upper camel case of [`snake`], for Rust type names (never a keyword: `self` gives `Self_`).
pub fn camel(name: &str) -> String {
    let out: String = snake(name)
        .split('_')
        .filter(|p| !p.is_empty())
        .map(|p| {
            let mut c = p.chars();
            match c.next() {
                Some(f) => f.to_ascii_uppercase().to_string() + c.as_str(),
                None => String::new(),
            }
        })
        .collect();
    if RUST_KEYWORDS.contains(&out.as_str()) {
        out + "_"
    } else {
        out
    }
}

/// `text` made safe inside any comment of the generated C and Rust, on one line: `*/`, `/*` and
/// `??` (a C trigraph) are broken up (`* /`, `/ *`, `? ?`); a backslash (which would continue a
/// `//` line) and every invisible or reordering character — control characters (newline, tab,
/// …), Unicode bidirectional controls, zero-width and other format characters, line and paragraph
/// separators — are written as `\u{XXXX}`. Other text, non-ASCII letters and symbols included,
/// is kept as it is.
pub fn comment_text(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for ch in text.chars() {
        match ch {
            '/' if out.ends_with('*') => out.push_str(" /"),
            '*' if out.ends_with('/') => out.push_str(" *"),
            '?' if out.ends_with('?') => out.push_str(" ?"),
            '\\' => out.push_str("\\u{005c}"),
            c if is_invisible(c) => out.push_str(&format!("\\u{{{:04x}}}", c as u32)),
            c => out.push(c),
        }
    }
    out
}

/// A documentation text of several lines (separated by `\n`) as one comment line: the lines
/// joined by a space, then [`comment_text`].
pub fn comment_line(text: &str) -> String {
    comment_text(&text.lines().map(str::trim).collect::<Vec<_>>().join(" "))
}

/// Control characters, and the Unicode format characters and separators that are invisible or
/// change the order text is shown in (bidi controls, zero-width characters, the byte-order mark,
/// tag characters): what a reader of the generated file could not see, or would see reordered.
pub fn is_invisible(c: char) -> bool {
    c.is_control()
        || matches!(
            c,
            '\u{00ad}'
                | '\u{034f}'
                | '\u{061c}'
                | '\u{115f}'..='\u{1160}'
                | '\u{17b4}'..='\u{17b5}'
                | '\u{180b}'..='\u{180f}'
                | '\u{200b}'..='\u{200f}'
                | '\u{2028}'..='\u{202e}'
                | '\u{2060}'..='\u{206f}'
                | '\u{3164}'
                | '\u{fe00}'..='\u{fe0f}'
                | '\u{feff}'
                | '\u{ffa0}'
                | '\u{fff0}'..='\u{fffb}'
                | '\u{1d173}'..='\u{1d17a}'
                | '\u{e0000}'..='\u{e0fff}'
        )
}

/// The name of an input file as the generated banners show it: its file name only (not the
/// path as typed, so `./x.urdf` and `x.urdf` give the same output), as [`comment_text`].
pub fn file_label(path: &std::path::Path) -> String {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| path.display().to_string());
    comment_text(&name)
}

/// The contents of a C string literal (without the quotes) that reads back as `text`: printable
/// ASCII is kept except `"`, `\\` and `?` (trigraphs), which are escaped; every other byte of the
/// UTF-8 encoding is a three-digit octal escape.
pub fn c_string(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for &b in text.as_bytes() {
        match b {
            b'"' => out.push_str("\\\""),
            b'\\' => out.push_str("\\\\"),
            b'?' => out.push_str("\\?"),
            b' '..=b'~' => out.push(b as char),
            _ => out.push_str(&format!("\\{b:03o}")),
        }
    }
    out
}

/// A Rust string literal, quotes included, that reads back as `text`; only printable ASCII
/// appears in it (everything else as `\u{…}`, so bidi controls cannot reorder the source).
pub fn rust_string(text: &str) -> String {
    let mut out = String::from("\"");
    for ch in text.chars() {
        match ch {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            ' '..='~' => out.push(ch),
            _ => out.push_str(&format!("\\u{{{:x}}}", ch as u32)),
        }
    }
    out.push('"');
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn legalises() {
        assert_eq!(snake("ur5e-robot.v2"), "ur5e_robot_v2");
        assert_eq!(snake("3dof"), "r3dof");
        assert_eq!(snake("double"), "double_robot");
        assert_eq!(snake("Panda Arm"), "panda_arm");
        assert_eq!(camel("panda_arm"), "PandaArm");
        assert_eq!(snake("--"), "robot");
        assert_eq!(snake("features"), "features_robot");
        assert_eq!(snake("Math"), "math_robot");
        assert_eq!(snake("self"), "self_robot");
        assert_eq!(camel("self"), "SelfRobot");
        assert_eq!(camel("Self"), "SelfRobot");
    }

    #[test]
    fn escapes_comments_and_literals() {
        assert_eq!(comment_text("p */ int x = 7; /*"), "p * / int x = 7; / *");
        assert_eq!(comment_text("a\nb"), "a\\u{000a}b");
        assert_eq!(comment_text("x\u{202e}y"), "x\\u{202e}y");
        assert_eq!(comment_text("gelenk ä 日本 q\u{307}"), "gelenk ä 日本 q\u{307}");
        assert_eq!(comment_text("a\u{200b}b\u{feff}"), "a\\u{200b}b\\u{feff}");
        assert_eq!(comment_text("///"), "///");
        assert_eq!(comment_text("a\\"), "a\\u{005c}");
        assert_eq!(comment_text("??/"), "? ?/");
        assert_eq!(comment_text("/**/"), "/ ** /");
        assert_eq!(c_string("a\"b\\c?\u{e9}"), "a\\\"b\\\\c\\?\\303\\251");
        assert_eq!(rust_string("a\"\u{202e}"), "\"a\\\"\\u{202e}\"");
        assert_eq!(comment_line("a d̂\n(b */)"), "a d̂ (b * /)");
        assert_eq!(file_label(std::path::Path::new("./dir/x.urdf")), "x.urdf");
    }
}
