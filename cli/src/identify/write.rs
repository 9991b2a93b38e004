//! Writing identified parameters back into robot files: the URDF with the consistent inertials in
//! place of the original ones (every other byte as written), the DH table with its rows' `mass`,
//! `com` and `inertia` lines replaced, and the drive file.

use armgen::desc::{Description, JointKind};
use nalgebra::{Matrix3, Vector3};
use std::fmt::Write as _;
use std::path::Path;

/// Mass, centre of mass and inertia about the centre of mass of 10 body parameters.
pub fn mass_com_inertia(p: &[f64]) -> (f64, Vector3<f64>, Matrix3<f64>) {
    let m = p[0];
    let c = if m > 0.0 { Vector3::new(p[1], p[2], p[3]) / m } else { Vector3::zeros() };
    let io = Matrix3::new(p[4], p[5], p[7], p[5], p[6], p[8], p[7], p[8], p[9]);
    let ic = io - (Matrix3::identity() * c.norm_squared() - c * c.transpose()) * m;
    (m, c, ic)
}

/// For every moving joint (in `joints` order): its child link index and the links welded to
/// that link by fixed joints (whose inertia the body's parameters include).
pub fn bodies(desc: &Description, joints: &[String]) -> anyhow::Result<Vec<(usize, Vec<usize>)>> {
    joints
        .iter()
        .map(|name| {
            let j = desc
                .joints
                .iter()
                .find(|j| &j.name == name)
                .ok_or_else(|| anyhow::anyhow!("joint \"{name}\" not in the description (a bug in armgen)"))?;
            let mut welded = Vec::new();
            let mut stack = vec![j.child];
            while let Some(l) = stack.pop() {
                for f in desc.joints.iter().filter(|f| f.parent == l && f.kind == JointKind::Fixed) {
                    welded.push(f.child);
                    stack.push(f.child);
                }
            }
            Ok((j.child, welded))
        })
        .collect()
}

/// A number as written into a robot file: the shortest text that reads back to the same f64.
fn num(x: f64) -> String {
    if x == 0.0 {
        "0".into()
    } else {
        format!("{x:?}")
    }
}

/// The `<inertial>` element of 10 body parameters (about the link-frame origin): the centre of mass as
/// its origin, the inertia about it.
pub fn inertial_xml(p: &[f64], indent: &str) -> String {
    let (m, c, i) = mass_com_inertia(p);
    format!(
        "<inertial>\n{indent}  <origin xyz=\"{} {} {}\" rpy=\"0 0 0\"/>\n{indent}  <mass value=\"{}\"/>\n{indent}  <inertia ixx=\"{}\" ixy=\"{}\" ixz=\"{}\" iyy=\"{}\" iyz=\"{}\" izz=\"{}\"/>\n{indent}</inertial>",
        num(c.x),
        num(c.y),
        num(c.z),
        num(m),
        num(i[(0, 0)]),
        num(i[(0, 1)]),
        num(i[(0, 2)]),
        num(i[(1, 1)]),
        num(i[(1, 2)]),
        num(i[(2, 2)])
    )
}

/// The URDF `text` with, for every body, the child link's `<inertial>` replaced by the body's
/// parameters (in the link frame, about the centre of mass) and the `<inertial>` of every link
/// welded to it removed (its inertia is part of the body's now). Returns the text and notes.
pub fn urdf(
    path: &Path,
    text: &str,
    desc: &Description,
    joints: &[String],
    pi: &[f64],
) -> anyhow::Result<(String, Vec<String>)> {
    let doc = roxmltree::Document::parse(text)
        .map_err(|e| anyhow::anyhow!("{}: cannot re-read the URDF: {e}", path.display()))?;
    let links: Vec<roxmltree::Node> =
        doc.root_element().children().filter(|n| n.is_element() && n.tag_name().name() == "link").collect();
    let find = |name: &str| links.iter().find(|n| n.attribute("name") == Some(name)).copied();
    let mut edits: Vec<(std::ops::Range<usize>, String)> = Vec::new();
    let mut notes = Vec::new();
    for (k, (child, welded)) in bodies(desc, joints)?.iter().enumerate() {
        let name = &desc.links[*child].name;
        let node =
            find(name).ok_or_else(|| anyhow::anyhow!("{}: link \"{name}\" not found on re-reading", path.display()))?;
        let p = &pi[10 * k..10 * k + 10];
        let indent = line_indent(text, node.range().start);
        let inner = format!("{indent}  ");
        match node.children().find(|c| c.is_element() && c.tag_name().name() == "inertial") {
            Some(inertial) => edits.push((inertial.range(), inertial_xml(p, &inner))),
            None => {
                let r = node.range();
                let src = &text[r.clone()];
                if src.trim_end().ends_with("/>") {
                    let open = src.trim_end().trim_end_matches("/>").trim_end();
                    edits.push((r, format!("{open}>\n{inner}{}\n{indent}</link>", inertial_xml(p, &inner))));
                } else {
                    let close = src.rfind("</").unwrap_or(src.len());
                    let at = r.start + close;
                    edits.push((at..at, format!("  {}\n{indent}", inertial_xml(p, &inner))));
                }
            }
        }
        for w in welded {
            let wname = &desc.links[*w].name;
            if let Some(node) = find(wname) {
                if let Some(inertial) = node.children().find(|c| c.is_element() && c.tag_name().name() == "inertial") {
                    if desc.links[*w].mass > 0.0 {
                        notes.push(format!(
                            "link \"{wname}\" is welded to \"{name}\": its inertial is merged into \"{name}\"'s and removed"
                        ));
                    }
                    edits.push((inertial.range(), String::new()));
                }
            }
        }
    }
    edits.sort_by_key(|e| std::cmp::Reverse(e.0.start));
    let mut out = text.to_string();
    for (r, s) in edits {
        out.replace_range(r, &s);
    }
    Ok((out, notes))
}

fn line_indent(text: &str, at: usize) -> String {
    let start = text[..at].rfind('\n').map_or(0, |i| i + 1);
    text[start..at].chars().take_while(|c| c.is_whitespace()).collect()
}

/// The DH table `text` with every row's `mass`, `com` and `inertia` lines replaced by the
/// body's parameters (in DH frame i; a standard-DH row's are taken back from the description's
/// link frame through the row's constant part).
pub fn dh(path: &Path, text: &str, joints: &[String], pi: &[f64]) -> anyhow::Result<String> {
    let top: toml::Table =
        toml::from_str(text).map_err(|e| anyhow::anyhow!("{}: cannot re-read: {e}", path.display()))?;
    let standard = top.get("convention").and_then(|v| v.as_str()) == Some("standard");
    let rows = top.get("link").and_then(|v| v.as_array()).cloned().unwrap_or_default();
    let lines: Vec<&str> = text.split_inclusive('\n').collect();
    // Row starts: lines that are `[[link]]`.
    let starts: Vec<usize> = lines.iter().enumerate().filter(|(_, l)| l.trim() == "[[link]]").map(|(i, _)| i).collect();
    if starts.len() != rows.len() {
        anyhow::bail!(
            "{}: {} [[link]] rows but {} header lines `[[link]]`; write each row header on a line of its own",
            path.display(),
            rows.len(),
            starts.len()
        );
    }
    let mut out = String::new();
    let mut row_of_line = vec![None; lines.len()];
    for (r, &s) in starts.iter().enumerate() {
        let end = lines
            .iter()
            .enumerate()
            .skip(s + 1)
            .find(|(_, l)| l.trim_start().starts_with('['))
            .map_or(lines.len(), |(i, _)| i);
        for slot in row_of_line.iter_mut().take(end).skip(s) {
            *slot = Some(r);
        }
    }
    let key_of = |l: &str| l.split('=').next().map(|k| k.trim().to_string()).filter(|_| l.contains('='));
    let mut done = vec![false; rows.len()];
    for (i, l) in lines.iter().enumerate() {
        let Some(r) = row_of_line[i] else {
            out.push_str(l);
            continue;
        };
        let row = rows[r].as_table().cloned().unwrap_or_default();
        let joint = row.get("joint").and_then(|v| v.as_str()).unwrap_or_default().to_string();
        let Some(k) = joints.iter().position(|j| *j == joint) else {
            out.push_str(l);
            continue;
        };
        let key = key_of(l);
        if matches!(key.as_deref(), Some("mass" | "com" | "inertia")) {
            if !done[r] {
                done[r] = true;
                let f = |name: &str| {
                    row.get(name).and_then(|v| v.as_float().or(v.as_integer().map(|i| i as f64))).unwrap_or(0.0)
                };
                out.push_str(&dh_lines(&pi[10 * k..10 * k + 10], standard, [f("a"), f("alpha"), f("d"), f("theta")]));
            }
            continue;
        }
        out.push_str(l);
        // A row without inertial lines gets them after its `joint =` line.
        if key.as_deref() == Some("joint") && !row.contains_key("mass") && !done[r] {
            done[r] = true;
            if !l.ends_with('\n') {
                out.push('\n');
            }
            let f = |name: &str| {
                row.get(name).and_then(|v| v.as_float().or(v.as_integer().map(|i| i as f64))).unwrap_or(0.0)
            };
            out.push_str(&dh_lines(&pi[10 * k..10 * k + 10], standard, [f("a"), f("alpha"), f("d"), f("theta")]));
        }
    }
    Ok(out)
}

fn dh_lines(p: &[f64], standard: bool, [a, alpha, d, theta]: [f64; 4]) -> String {
    let (m, mut c, mut i) = mass_com_inertia(p);
    if standard {
        // Description link frame = DH frame i moved by the row's constant part C = Rz(θ) Dz(d) Dx(a) Rx(α).
        let (st, ct) = theta.sin_cos();
        let (sa, ca) = alpha.sin_cos();
        let rz = Matrix3::new(ct, -st, 0.0, st, ct, 0.0, 0.0, 0.0, 1.0);
        let rx = Matrix3::new(1.0, 0.0, 0.0, 0.0, ca, -sa, 0.0, sa, ca);
        let rc = rz * rx;
        let pc = Vector3::new(0.0, 0.0, d) + rz * Vector3::new(a, 0.0, 0.0);
        c = rc.transpose() * (c - pc);
        i = rc.transpose() * i * rc;
    }
    let mut s = String::new();
    let _ = writeln!(s, "mass = {}", num(m));
    let _ = writeln!(s, "com = [{}, {}, {}]", num(c.x), num(c.y), num(c.z));
    let _ = writeln!(
        s,
        "inertia = {{ ixx = {}, iyy = {}, izz = {}, ixy = {}, ixz = {}, iyz = {} }}",
        num(i[(0, 0)]),
        num(i[(1, 1)]),
        num(i[(2, 2)]),
        num(i[(0, 1)]),
        num(i[(0, 2)]),
        num(i[(1, 2)])
    );
    s
}

/// The drive file of the identified drive parameters (`[joint.<name>]` per joint).
pub fn drive(joints: &[String], pi: &[f64], velocity_scales: &[f64], source: &str) -> String {
    let n = joints.len();
    let mut s = format!("# Drive train identified by armgen identify from {source}.\n");
    for (k, j) in joints.iter().enumerate() {
        let d = &pi[10 * n + 4 * k..10 * n + 4 * k + 4];
        let _ = writeln!(s, "\n[joint.{}]", toml_key(j));
        let _ = writeln!(s, "armature = {}", num(d[0]));
        let _ = writeln!(s, "viscous = {}", num(d[1]));
        let _ = writeln!(s, "coulomb = {}", num(d[2]));
        let _ = writeln!(s, "offset = {}", num(d[3]));
        let _ = writeln!(s, "velocity_scale = {}", num(velocity_scales[k]));
    }
    s
}

/// A TOML key: bare when it may be, else a basic string with escapes.
pub fn toml_key(k: &str) -> String {
    if !k.is_empty() && k.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-') {
        k.to_string()
    } else {
        toml_string(k)
    }
}

/// A TOML basic string (every character outside printable ASCII escaped).
pub fn toml_string(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            ' '..='~' => out.push(c),
            c => {
                let _ = write!(out, "\\U{:08X}", c as u32);
            }
        }
    }
    out.push('"');
    out
}
