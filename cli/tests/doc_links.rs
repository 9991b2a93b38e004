//! Every relative link of the user documentation resolves: README.md, CHANGELOG.md, every
//! `docs/*.md` and every `examples/*/README.md`.
//!
//! For each Markdown link or image `[text](target)` (and each reference definition
//! `[label]: target`) outside fenced code blocks and inline code spans:
//! * targets starting with `http:`, `https:` or `mailto:` are skipped (no network here);
//! * the path (the target without its `#fragment`) is resolved relative to the Markdown file's
//!   folder (a leading `/` means the repository root, as on GitHub) and must name an existing
//!   file or folder;
//! * a `#fragment` on a link to a `.md` file, or a bare `#fragment` (the same file), must be the
//!   GitHub slug of one of that file's headings.
//!
//! Heading slugs follow GitHub: the heading text with inline markup removed (backticks,
//! emphasis markers, link syntax keeps its text), lowercased, every character that is not a
//! letter, digit, space, `-` or `_` dropped, spaces turned into `-`; a repeated slug gets `-1`,
//! `-2`, … Where this is lenient, on purpose: only ATX headings (`# …`) are collected, not
//! setext ones (`===` underlines), and explicit HTML anchors (`<a id="…">`, `<a name="…">`)
//! also count as fragments; underscore emphasis (`_x_`) keeps its underscores in the slug, where
//! GitHub would drop them (no heading here uses it). A fragment on a link to anything other than
//! a `.md` file is not checked.
//!
//! The test fails with one line per broken link (`file:line: target: problem`), and it cannot
//! pass by finding nothing: it requires at least 20 checked links in all and 5 in README.md.
//!
//! Only `std`: it also runs without cargo, from the repository root:
//! `rustc --edition 2021 --test cli/tests/doc_links.rs -o /tmp/doc_links && /tmp/doc_links`.

use std::collections::{BTreeMap, HashMap};
use std::fs;
use std::path::{Component, Path, PathBuf};

/// The repository root: the parent of this crate (`cli/`) under cargo, else the current folder.
fn root() -> PathBuf {
    match option_env!("CARGO_MANIFEST_DIR") {
        Some(d) => PathBuf::from(d).join(".."),
        None => PathBuf::from("."),
    }
}

/// The Markdown files this test covers, relative to the root, in a fixed order.
fn documents(root: &Path) -> Vec<PathBuf> {
    let mut docs = vec![PathBuf::from("README.md"), PathBuf::from("CHANGELOG.md")];
    let mut pages: Vec<PathBuf> = fs::read_dir(root.join("docs"))
        .map(|rd| {
            rd.flatten()
                .map(|e| e.path())
                .filter(|p| p.is_file() && p.extension().is_some_and(|x| x == "md"))
                .map(|p| Path::new("docs").join(p.file_name().expect("file name")))
                .collect()
        })
        .unwrap_or_default();
    pages.sort();
    docs.extend(pages);
    let mut examples: Vec<PathBuf> = fs::read_dir(root.join("examples"))
        .map(|rd| {
            rd.flatten()
                .map(|e| e.path())
                .filter(|p| p.join("README.md").is_file())
                .map(|p| Path::new("examples").join(p.file_name().expect("folder name")).join("README.md"))
                .collect()
        })
        .unwrap_or_default();
    examples.sort();
    docs.extend(examples);
    docs
}

/// One link found in a document.
#[derive(Debug)]
struct Link {
    line: usize,
    target: String,
}

/// The lines of `text` outside fenced code blocks (``` or ~~~, closed by a fence of the same
/// character at least as long), with their 1-based numbers.
fn prose_lines(text: &str) -> Vec<(usize, &str)> {
    let mut out = Vec::new();
    let mut fence: Option<(char, usize)> = None;
    for (i, line) in text.lines().enumerate() {
        let t = line.trim_start();
        let run = |c: char| t.chars().take_while(|&x| x == c).count();
        match fence {
            Some((c, n)) => {
                if run(c) >= n && t.trim_start_matches(c).trim().is_empty() {
                    fence = None;
                }
            }
            None => {
                let opened = ['`', '~'].into_iter().map(|c| (c, run(c))).find(|&(_, n)| n >= 3);
                match opened {
                    Some(f) => fence = Some(f),
                    None => out.push((i + 1, line)),
                }
            }
        }
    }
    out
}

/// `line` with its inline code spans (a run of N backticks up to the next run of exactly N)
/// replaced by spaces, so that nothing inside them counts as a link.
fn without_code_spans(line: &str) -> String {
    let chars: Vec<char> = line.chars().collect();
    let mut out = String::with_capacity(line.len());
    let mut i = 0;
    while i < chars.len() {
        if chars[i] != '`' {
            out.push(chars[i]);
            i += 1;
            continue;
        }
        let n = chars[i..].iter().take_while(|&&c| c == '`').count();
        // Find the closing run of exactly n backticks.
        let mut j = i + n;
        let mut close = None;
        while j < chars.len() {
            if chars[j] == '`' {
                let m = chars[j..].iter().take_while(|&&c| c == '`').count();
                if m == n {
                    close = Some(j);
                    break;
                }
                j += m;
            } else {
                j += 1;
            }
        }
        match close {
            Some(j) => {
                out.push_str(&" ".repeat(j + n - i));
                i = j + n;
            }
            None => {
                // An unmatched run is literal text.
                out.push_str(&"`".repeat(n));
                i += n;
            }
        }
    }
    out
}

/// The inline links and images `[text](target)` of one line (code spans already removed):
/// every `](` whose `[` is on the line, the target up to the matching `)`, without an optional
/// `"title"` and without `<…>` brackets.
fn inline_links(line: &str) -> Vec<String> {
    let chars: Vec<char> = line.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i + 1 < chars.len() {
        if chars[i] == ']' && chars[i + 1] == '(' && chars[..i].contains(&'[') {
            let mut depth = 0usize;
            let mut j = i + 2;
            let mut end = None;
            while j < chars.len() {
                match chars[j] {
                    '(' => depth += 1,
                    ')' if depth == 0 => {
                        end = Some(j);
                        break;
                    }
                    ')' => depth -= 1,
                    _ => {}
                }
                j += 1;
            }
            if let Some(end) = end {
                let raw: String = chars[i + 2..end].iter().collect();
                let raw = raw.trim();
                let target = if let Some(rest) = raw.strip_prefix('<') {
                    rest.split('>').next().unwrap_or("").to_string()
                } else {
                    raw.split_whitespace().next().unwrap_or("").to_string()
                };
                out.push(target);
                i = end + 1;
                continue;
            }
        }
        i += 1;
    }
    out
}

/// A reference definition `[label]: target` (not a footnote `[^x]:`), if the line is one.
fn reference_definition(line: &str) -> Option<String> {
    let t = line.trim_start();
    let rest = t.strip_prefix('[')?;
    if rest.starts_with('^') {
        return None;
    }
    let close = rest.find("]:")?;
    if close == 0 || rest[..close].contains(']') {
        return None;
    }
    let target = rest[close + 2..].trim();
    let target = target.strip_prefix('<').map(|r| r.split('>').next().unwrap_or("")).unwrap_or(target);
    target.split_whitespace().next().map(str::to_string)
}

/// Every link of a document, outside code.
fn links(text: &str) -> Vec<Link> {
    let mut out = Vec::new();
    for (line, raw) in prose_lines(text) {
        let clean = without_code_spans(raw);
        if let Some(target) = reference_definition(&clean) {
            out.push(Link { line, target });
            continue;
        }
        for target in inline_links(&clean) {
            out.push(Link { line, target });
        }
    }
    out
}

/// The GitHub slug of a heading's text.
fn slug(heading: &str) -> String {
    // Links keep their text: `[text](url)` → `[text]`, whose brackets the filter below drops.
    let mut text = String::new();
    let chars: Vec<char> = heading.chars().collect();
    let mut i = 0;
    while i < chars.len() {
        text.push(chars[i]);
        if chars[i] == ']' && chars.get(i + 1) == Some(&'(') {
            if let Some(off) = chars[i + 2..].iter().position(|&c| c == ')') {
                i += off + 3;
                continue;
            }
        }
        i += 1;
    }
    text.trim()
        .to_lowercase()
        .chars()
        .filter_map(|c| match c {
            ' ' => Some('-'),
            '-' | '_' => Some(c),
            c if c.is_alphanumeric() => Some(c),
            _ => None,
        })
        .collect()
}

/// The fragments a document defines: its headings' slugs (duplicates numbered as GitHub does)
/// and its explicit HTML anchors.
fn anchors(text: &str) -> Vec<String> {
    let mut seen: HashMap<String, usize> = HashMap::new();
    let mut out = Vec::new();
    for (_, line) in prose_lines(text) {
        for key in ["<a id=\"", "<a name=\""] {
            let mut rest = line;
            while let Some(p) = rest.find(key) {
                let after = &rest[p + key.len()..];
                if let Some(end) = after.find('"') {
                    out.push(after[..end].to_string());
                }
                rest = after;
            }
        }
        let t = line.trim_start();
        let hashes = t.chars().take_while(|&c| c == '#').count();
        if !(1..=6).contains(&hashes) || line.len() - t.len() > 3 {
            continue;
        }
        let body = &t[hashes..];
        if !(body.is_empty() || body.starts_with(' ') || body.starts_with('\t')) {
            continue;
        }
        // A closing run of #s is not part of the heading.
        let body = body.trim().trim_end_matches('#').trim_end();
        let base = slug(body);
        let n = seen.entry(base.clone()).or_insert(0);
        out.push(if *n == 0 { base } else { format!("{base}-{n}") });
        *n += 1;
    }
    out
}

/// `%20` and other percent escapes decoded (GitHub accepts escaped paths).
fn percent_decode(s: &str) -> String {
    let bytes = s.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let hex = bytes.get(i + 1..i + 3).and_then(|h| std::str::from_utf8(h).ok());
        if let (b'%', Some(Ok(b))) = (bytes[i], hex.map(|h| u8::from_str_radix(h, 16))) {
            out.push(b);
            i += 3;
            continue;
        }
        out.push(bytes[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// `path` with `.` and `..` folded (without touching the file system), relative to the root.
/// `None` when it climbs out of the repository.
fn normalise(path: &Path) -> Option<PathBuf> {
    let mut parts: Vec<&std::ffi::OsStr> = Vec::new();
    for c in path.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                parts.pop()?;
            }
            Component::Normal(p) => parts.push(p),
            Component::RootDir | Component::Prefix(_) => {}
        }
    }
    Some(parts.iter().collect())
}

#[test]
fn every_relative_link_of_the_documentation_resolves() {
    let root = root();
    let docs = documents(&root);
    assert!(root.join("README.md").is_file(), "README.md not found under {}", root.display());

    let mut texts: BTreeMap<PathBuf, String> = BTreeMap::new();
    for doc in &docs {
        if let Ok(t) = fs::read_to_string(root.join(doc)) {
            texts.insert(doc.clone(), t);
        }
    }
    // The anchors of any .md file a link points to, read on demand.
    let mut anchor_cache: HashMap<PathBuf, Option<Vec<String>>> = HashMap::new();
    let mut anchors_of = |file: &Path| -> Option<Vec<String>> {
        anchor_cache
            .entry(file.to_path_buf())
            .or_insert_with(|| fs::read_to_string(root.join(file)).ok().map(|t| anchors(&t)))
            .clone()
    };

    let mut broken = Vec::new();
    let mut checked = 0usize;
    let mut per_doc: BTreeMap<PathBuf, usize> = BTreeMap::new();
    for (doc, text) in &texts {
        let folder = doc.parent().unwrap_or(Path::new(""));
        for link in links(text) {
            let target = link.target.trim();
            let lower = target.to_ascii_lowercase();
            if ["http:", "https:", "mailto:"].iter().any(|s| lower.starts_with(s)) {
                continue;
            }
            let where_ = format!("{}:{}: ({target})", doc.display(), link.line);
            if target.is_empty() {
                broken.push(format!("{where_}: empty link target"));
                continue;
            }
            checked += 1;
            *per_doc.entry(doc.clone()).or_insert(0) += 1;
            let (path, fragment) = match target.split_once('#') {
                Some((p, f)) => (p, Some(f)),
                None => (target, None),
            };
            let path = percent_decode(path);
            let file = if path.is_empty() {
                doc.clone()
            } else if let Some(abs) = path.strip_prefix('/') {
                PathBuf::from(abs)
            } else {
                folder.join(path.as_str())
            };
            let Some(file) = normalise(&file) else {
                broken.push(format!("{where_}: leaves the repository"));
                continue;
            };
            if !root.join(&file).exists() {
                broken.push(format!("{where_}: {} does not exist", file.display()));
                continue;
            }
            let Some(fragment) = fragment else { continue };
            if file.extension().is_none_or(|x| x != "md") {
                continue;
            }
            let fragment = percent_decode(fragment).to_lowercase();
            match anchors_of(&file) {
                Some(list) if list.contains(&fragment) => {}
                Some(list) => broken.push(format!(
                    "{where_}: {} has no heading with the anchor #{fragment} (anchors: {})",
                    file.display(),
                    list.join(", ")
                )),
                None => broken.push(format!("{where_}: {} cannot be read", file.display())),
            }
        }
    }

    assert!(broken.is_empty(), "{} broken link(s) in the documentation:\n{}", broken.len(), broken.join("\n"));
    let readme = per_doc.get(Path::new("README.md")).copied().unwrap_or(0);
    assert!(checked >= 20, "only {checked} relative links found in {} documents: is the scan broken?", texts.len());
    assert!(readme >= 5, "only {readme} relative links found in README.md: is the scan broken?");
    eprintln!("{checked} relative links checked in {} documents ({readme} in README.md)", texts.len());
}

#[test]
fn the_link_scanner_itself() {
    // Links, images, titles, angle brackets, nested parentheses; code is skipped.
    let text = "see [a](x.md) and ![b](img/p.png \"t\") `[c](no.md)` [d](<sp ace.md>) [e](f(1).md)\n\
                ```\n[g](fenced.md)\n```\n[ref]: defs.md#top\n~~~~\n[h](tilde.md)\n~~~~\n[i](#here)\n";
    let found: Vec<(usize, String)> = links(text).into_iter().map(|l| (l.line, l.target)).collect();
    let want: Vec<(usize, String)> =
        [(1, "x.md"), (1, "img/p.png"), (1, "sp ace.md"), (1, "f(1).md"), (5, "defs.md#top"), (9, "#here")]
            .into_iter()
            .map(|(l, t)| (l, t.to_string()))
            .collect();
    assert_eq!(found, want);

    // GitHub slugs: punctuation dropped, backticks and links stripped, duplicates numbered.
    assert_eq!(
        slug("Identifying the parameters of your arm: `armgen excite` and `armgen identify`"),
        "identifying-the-parameters-of-your-arm-armgen-excite-and-armgen-identify"
    );
    assert_eq!(slug("C (`<name>.h`, `<name>.c`)"), "c-nameh-namec");
    assert_eq!(slug("Collision / external-torque observer"), "collision--external-torque-observer");
    assert_eq!(slug("MJCF (MuJoCo `.xml`)"), "mjcf-mujoco-xml");
    assert_eq!(slug("What Pinocchio and MuJoCo do with `<dynamics>`"), "what-pinocchio-and-mujoco-do-with-dynamics");
    assert_eq!(slug("See [the docs](docs/x.md) now"), "see-the-docs-now");
    let a = anchors("# Top\n## Same\n```\n# not a heading\n```\n## Same\n<a id=\"custom\"></a>\n#hashtag\n");
    assert_eq!(a, ["top", "same", "same-1", "custom"]);
    assert_eq!(percent_decode("a%20b%zz%4"), "a b%zz%4");
}
