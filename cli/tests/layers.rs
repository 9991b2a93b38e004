//! The library's layers point one way: the modules of `codegen/src/control/` import each other
//! without a cycle, the description (`desc`) does not import the front ends (`front`), and the
//! laws do not import what sits above them (the registry, the spec, the design).
//!
//! The check reads the sources (only `std`): for every file of `codegen/src/control/` outside
//! its `#[cfg(test)]` part and comments, the `crate::control::X` and (in files directly under
//! `control/`) `super::X` paths, including those in `use … {…}` groups; `X` is mapped to the
//! top-level module it lives in (`Kind` is `registry`'s, `ControlUnit` `unit`'s, …). The graph of
//! those modules must be acyclic. It cannot pass by finding nothing: it must see the known
//! modules and at least as many edges as there are modules.

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<_> = fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

/// The product code of a file: up to its first `#[cfg(test)]`, `//` comments removed.
fn code(src: &str) -> String {
    let src = src.split("#[cfg(test)]").next().unwrap_or("");
    src.lines().map(|l| l.split("//").next().unwrap_or("")).collect::<Vec<_>>().join("\n")
}

/// The first path segments named after `prefix` (`prefix` ends in `::`): `a` of `prefix a::…`,
/// and every first segment of a `prefix {a::…, b, …}` group.
fn targets(code: &str, prefix: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = code;
    while let Some(i) = rest.find(prefix) {
        let before = rest[..i].chars().last();
        rest = &rest[i + prefix.len()..];
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_' || c == ':') {
            continue;
        }
        if let Some(group) = rest.strip_prefix('{') {
            // Split the group at depth 0 commas; each item's first segment.
            let (mut depth, mut item) = (0, String::new());
            for c in group.chars() {
                match c {
                    '{' => depth += 1,
                    '}' if depth == 0 => break,
                    '}' => depth -= 1,
                    ',' if depth == 0 => {
                        out.push(first_segment(&item));
                        item.clear();
                        continue;
                    }
                    _ => {}
                }
                item.push(c);
            }
            out.push(first_segment(&item));
        } else {
            out.push(first_segment(rest));
        }
    }
    out.retain(|s| !s.is_empty());
    out
}

fn first_segment(s: &str) -> String {
    s.trim().chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect()
}

/// The module graph of `codegen/src/control/` (module → the modules it imports).
fn control_graph() -> BTreeMap<String, BTreeSet<String>> {
    let dir = root().join("codegen/src/control");
    let mut all = Vec::new();
    files(&dir, &mut all);
    let module = |p: &Path| -> String {
        let rel = p.strip_prefix(&dir).unwrap();
        let first = rel.components().next().unwrap().as_os_str().to_string_lossy().into_owned();
        first.trim_end_matches(".rs").to_string()
    };
    let nodes: BTreeSet<String> = all.iter().map(|p| module(p)).filter(|m| m != "mod").collect();
    // Names `control/mod.rs` re-exports, and the module each comes from.
    let reexports =
        [("Kind", "registry"), ("ControlUnit", "unit"), ("Law", "unit"), ("wrap", "unit"), ("margins", "analysis")];
    let mut graph: BTreeMap<String, BTreeSet<String>> = nodes.iter().map(|n| (n.clone(), BTreeSet::new())).collect();
    for p in &all {
        let from = module(p);
        if from == "mod" {
            continue;
        }
        let code = code(&fs::read_to_string(p).unwrap());
        let top_level = p.parent() == Some(dir.as_path());
        let mut names = targets(&code, "crate::control::");
        if top_level {
            names.extend(targets(&code, "super::"));
        }
        for name in names {
            let to = match reexports.iter().find(|(n, _)| *n == name) {
                Some((_, m)) => m.to_string(),
                None if nodes.contains(&name) => name,
                None => continue,
            };
            if to != from {
                graph.get_mut(&from).unwrap().insert(to);
            }
        }
    }
    graph
}

/// A cycle of `graph`, if it has one.
fn cycle(graph: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        n: &str,
        graph: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        path: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        state.insert(n.to_string(), 1);
        path.push(n.to_string());
        for m in &graph[n] {
            match state.get(m.as_str()).copied().unwrap_or(0) {
                1 => {
                    let start = path.iter().position(|x| x == m).unwrap();
                    let mut c = path[start..].to_vec();
                    c.push(m.clone());
                    return Some(c);
                }
                0 => {
                    if let Some(c) = visit(m, graph, state, path) {
                        return Some(c);
                    }
                }
                _ => {}
            }
        }
        path.pop();
        state.insert(n.to_string(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for n in graph.keys() {
        if state.get(n.as_str()).copied().unwrap_or(0) == 0 {
            if let Some(c) = visit(n, graph, &mut state, &mut Vec::new()) {
                return Some(c);
            }
        }
    }
    None
}

#[test]
fn the_cycle_finder_finds_a_cycle() {
    let g = |edges: &[(&str, &str)]| {
        let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
        for (a, b) in edges {
            g.entry(a.to_string()).or_default().insert(b.to_string());
            g.entry(b.to_string()).or_default();
        }
        g
    };
    assert_eq!(cycle(&g(&[("a", "b"), ("b", "c")])), None);
    assert_eq!(
        cycle(&g(&[("a", "b"), ("b", "c"), ("c", "a")])),
        Some(vec!["a".into(), "b".into(), "c".into(), "a".into()])
    );
    assert_eq!(targets("use super::{common::{Base, Ctx}, law::X};", "super::"), ["common", "law"]);
    assert_eq!(targets("crate::control::spec::Spec; my_crate::control::x", "crate::control::"), ["spec"]);
}

#[test]
fn control_has_no_import_cycle() {
    let graph = control_graph();
    for n in ["common", "plan", "trace", "law", "registry", "spec", "analysis", "design", "unit"] {
        assert!(graph.contains_key(n), "module {n} not found in codegen/src/control: {:?}", graph.keys());
    }
    let edges: usize = graph.values().map(|s| s.len()).sum();
    assert!(edges >= graph.len(), "too few imports seen ({edges}); the reader is broken:\n{graph:#?}");
    if let Some(c) = cycle(&graph) {
        panic!("import cycle in codegen/src/control: {}\n{graph:#?}", c.join(" → "));
    }
    // The bottom of the stack and the laws import nothing above them.
    for (module, above) in [
        ("common", &["law", "registry", "spec", "design", "analysis", "unit", "trace"][..]),
        ("law", &["registry", "spec", "design", "analysis", "unit"][..]),
    ] {
        for a in above {
            assert!(!graph[module].contains(*a), "{module} imports {a}, which sits above it");
        }
    }
}

#[test]
fn desc_does_not_import_front() {
    let src = root().join("codegen/src");
    let mut all = Vec::new();
    files(&src, &mut all);
    let desc: Vec<_> =
        all.iter().filter(|p| p.strip_prefix(&src).unwrap().to_string_lossy().starts_with("desc")).collect();
    assert!(!desc.is_empty(), "no desc sources found");
    for p in desc {
        let code = code(&fs::read_to_string(p).unwrap());
        assert!(
            targets(&code, "crate::front::").is_empty() && !code.contains("crate::front"),
            "{} imports crate::front",
            p.display()
        );
    }
}
