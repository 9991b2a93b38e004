//! Reading an MJCF model: its XML files → one owned element tree ([`El`]), the `<include>`d
//! files spliced in where they are included (resolved relative to the including file; depth,
//! file count, cycles and the input budget checked).

use super::*;

pub(super) struct Loader<'o> {
    pub(super) opts: &'o LoadOptions,
    pub(super) files: Vec<Source>,
    /// Bytes read so far (all files).
    pub(super) used: u64,
    /// The chain of files being included (canonical paths), for cycles.
    pub(super) stack: Vec<PathBuf>,
}

pub(super) fn robot_err(
    path: &Path,
    loc: Option<Location>,
    element: impl Into<String>,
    problem: impl Into<String>,
    fix: impl Into<String>,
) -> Error {
    Error::robot(path, element, problem, fix).at(loc)
}

impl Loader<'_> {
    /// Parses file `file` (already in `files`) and returns its root element, includes spliced.
    pub(super) fn load(&mut self, file: usize, include_depth: usize, depth: usize) -> Result<El> {
        let canonical = std::fs::canonicalize(&self.files[file].path).unwrap_or_else(|_| self.files[file].path.clone());
        self.stack.push(canonical);
        // The text is moved out while its document borrows it (put back below).
        let text = std::mem::take(&mut self.files[file].text);
        let result = (|| {
            let xml = ParsingOptions { allow_dtd: false, nodes_limit: MAX_NODES, ..ParsingOptions::default() };
            let doc = Document::parse_with_options(&text, xml).map_err(|e| xml_error(&self.files[file].path, e))?;
            let root = doc.root_element();
            if root.tag_name().name() != "mujoco" {
                let tag = root.tag_name().name();
                let (problem, fix) = if tag == "robot" && include_depth == 0 {
                    (
                        "the root element is <robot>: this is a URDF, not an MJCF model".to_string(),
                        "name URDF files .urdf (an .xml file is read as MJCF when its root is <mujoco>)",
                    )
                } else {
                    (
                        format!("the root element is <{tag}>, not <mujoco>: this is not an MJCF model"),
                        "an MJCF file (and every file it includes) has one <mujoco> root element",
                    )
                };
                return Err(Error::robot(&self.files[file].path, format!("<{tag}>"), problem, fix)
                    .at(Some(LineIndex::new(&text).locate(root.range().start))));
            }
            self.convert(root, file, depth, include_depth, &text)
        })();
        self.files[file].text = text;
        self.stack.pop();
        result
    }

    fn convert(&mut self, node: Node, file: usize, depth: usize, include_depth: usize, text: &str) -> Result<El> {
        let at = Pos { file, offset: node.range().start };
        let tag = node.tag_name().name().to_string();
        if depth > MAX_DEPTH {
            return Err(Error::robot(
                &self.files[file].path,
                format!("<{tag}>"),
                format!("elements nested more than {MAX_DEPTH} deep"),
                "an arm's body tree nests one level per body; remove the deep nesting",
            )
            .at(Some(LineIndex::new(text).locate(at.offset))));
        }
        let attrs = node
            .attributes()
            .map(|a| Attr {
                name: a.name().to_string(),
                value: a.value().to_string(),
                at: Pos { file, offset: a.range_value().start },
            })
            .collect();
        let mut children = Vec::new();
        for c in node.children().filter(|n| n.is_element()) {
            if c.tag_name().name() == "include" {
                children.extend(self.include(c, file, depth, include_depth, text)?);
            } else {
                children.push(self.convert(c, file, depth + 1, include_depth, text)?);
            }
        }
        Ok(El { tag, attrs, children, at })
    }

    /// The children of the `<mujoco>` root of the file an `<include>` names.
    fn include(&mut self, node: Node, file: usize, depth: usize, include_depth: usize, text: &str) -> Result<Vec<El>> {
        let here = |offset: usize| Some(LineIndex::new(text).locate(offset));
        let path = self.files[file].path.clone();
        let Some(name) = node.attribute("file") else {
            return Err(robot_err(
                &path,
                here(node.range().start),
                "<include>",
                "<include> has no file attribute",
                "write <include file=\"other.xml\"/> (relative to this file)",
            ));
        };
        let at = here(node.attribute_node("file").map_or(node.range().start, |a| a.range_value().start));
        let el = format!("<include file=\"{name}\">");
        if include_depth + 1 > MAX_INCLUDE_DEPTH {
            return Err(robot_err(
                &path,
                at,
                el,
                format!("includes nested more than {MAX_INCLUDE_DEPTH} deep"),
                "include the files from fewer levels",
            ));
        }
        if self.files.len() >= MAX_FILES {
            return Err(robot_err(
                &path,
                at,
                el,
                format!("more than {MAX_FILES} files included"),
                "merge the included files",
            ));
        }
        let target = path.parent().unwrap_or(Path::new("")).join(name);
        let canonical = std::fs::canonicalize(&target).unwrap_or_else(|_| target.clone());
        if self.stack.contains(&canonical) {
            return Err(robot_err(
                &path,
                at,
                el,
                "the file includes itself (directly or through other includes)",
                "remove the <include> that closes the cycle",
            ));
        }
        let body = crate::front::read_input_budget(&target, "included MJCF file", self.opts.max_input_bytes, self.used)
            .map_err(|e| match e {
                Error::Read { source, .. } => robot_err(
                    &path,
                    at,
                    el.clone(),
                    format!("cannot read {}: {source}", target.display()),
                    "give the path of the file relative to the file that includes it",
                ),
                e => e,
            })?;
        self.used += body.len() as u64;
        self.files.push(Source { path: target, text: body });
        let index = self.files.len() - 1;
        // The included root stands at the level of the element holding the <include>, so its
        // children are nested as deep as the <include> was.
        Ok(self.load(index, include_depth + 1, depth)?.children)
    }
}

pub(super) fn xml_error(path: &Path, e: roxmltree::Error) -> Error {
    let pos = e.pos();
    let full = e.to_string();
    let suffix = format!(" at {}:{}", pos.row, pos.col);
    let message = full.strip_suffix(&suffix).unwrap_or(&full).to_string();
    let fix = if matches!(e, roxmltree::Error::DtdDetected) {
        "remove the <!DOCTYPE ...> declaration (MJCF files do not use one)"
    } else if matches!(e, roxmltree::Error::NodesLimitReached) {
        "the file has more XML nodes than any robot needs; strip generated content from it"
    } else {
        "correct the XML at this position (every tag closed, attributes quoted, one root element)"
    };
    Error::robot(path, "XML", format!("not well-formed: {message}"), fix)
        .at(Some(Location { line: pos.row, column: pos.col }))
}
