//! Errors of every layer. Each names the file, the element (link, joint, key) and a fix.

use std::path::PathBuf;

/// Everything that can go wrong in `armgen`.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The input file could not be read.
    #[error("{}: cannot read the file: {source}\n  fix: check the path and that the file is readable", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The input file is not one armgen reads: not a regular file (a FIFO, device or folder),
    /// larger than the input limit, or not UTF-8. Checked before parsing, by
    /// [`crate::front::read_input`].
    #[error("{}{}: {what}: {problem}\n  fix: {fix}", path.display(), at(location))]
    Input {
        /// The file.
        path: PathBuf,
        /// Where in the file (for text that is not UTF-8), if anywhere.
        location: Option<Location>,
        /// What the file was read as, e.g. `robot file` or `controller spec`.
        what: String,
        /// What is wrong.
        problem: String,
        /// How to fix it.
        fix: String,
    },
    /// The file is not valid XML/URDF or TOML.
    #[error("{}: {message}", path.display())]
    Syntax {
        /// The file.
        path: PathBuf,
        /// What the parser said (with line and column where it gives them).
        message: String,
    },
    /// The robot description is malformed, or well-formed but not a valid or supported robot.
    /// Printed as `file:line:column: element: problem` plus a `fix:` line (the position where the
    /// front end knows it, as compilers print it so editors can jump there).
    #[error("{}{}: {element}: {problem}\n  fix: {fix}", path.display(), at(location))]
    Robot {
        /// The file.
        path: PathBuf,
        /// Line and column in the file, where known.
        location: Option<Location>,
        /// The element, e.g. `joint "elbow"` or `link "base"`.
        element: String,
        /// What is wrong.
        problem: String,
        /// How to fix it.
        fix: String,
    },
    /// A command-line or builder option is invalid.
    #[error("{option}: {problem}\n  fix: {fix}")]
    Option {
        /// The option, e.g. `--gravity`.
        option: String,
        /// What is wrong.
        problem: String,
        /// How to fix it.
        fix: String,
    },
    /// An output file could not be written; nothing was left half-written.
    #[error(
        "{}: cannot write: {source}\n  fix: write into a folder you can write to (created if missing), with no folder or special file \
         in the way of an output file; \
         no output file was created or changed",
        path.display()
    )]
    Write {
        /// The file or folder.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A back end failed (a template error): a bug in armgen, please report it.
    #[error("internal error in the {backend} back end: {message}")]
    Backend {
        /// Which back end.
        backend: &'static str,
        /// Details.
        message: String,
    },
}

/// A position in an input file (1-based line and column, columns counted in characters).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Location {
    /// Line, from 1.
    pub line: u32,
    /// Column, from 1.
    pub column: u32,
}

impl Location {
    /// The 1-based line and column of byte offset `offset` in `text` (clamped to the text).
    pub fn of_offset(text: &str, offset: usize) -> Location {
        let mut end = offset.min(text.len());
        while !text.is_char_boundary(end) {
            end -= 1;
        }
        let before = &text[..end];
        count_scanned(before.len());
        let line = before.bytes().filter(|&b| b == b'\n').count() + 1;
        let start = before.rfind('\n').map_or(0, |i| i + 1);
        let column = before[start..].chars().count() + 1;
        Location { line: saturate(line), column: saturate(column) }
    }
}

/// Byte offset → [`Location`] in O(log lines) (`Location::of_offset` scans the text, which is
/// quadratic when called for every element of a large file).
#[derive(Clone, Debug)]
pub struct LineIndex<'a> {
    text: &'a str,
    starts: Vec<usize>,
}

impl<'a> LineIndex<'a> {
    /// Indexes the line starts of `text`.
    pub fn new(text: &'a str) -> Self {
        let starts = std::iter::once(0).chain(text.match_indices('\n').map(|(i, _)| i + 1)).collect();
        LineIndex { text, starts }
    }

    /// The location of byte `offset` (clamped to the text).
    pub fn locate(&self, offset: usize) -> Location {
        let mut offset = offset.min(self.text.len());
        while !self.text.is_char_boundary(offset) {
            offset -= 1;
        }
        let line = self.starts.partition_point(|&s| s <= offset).max(1);
        let start = self.starts[line - 1];
        count_scanned(offset - start);
        let column = self.text[start..offset].chars().count() + 1;
        Location { line: saturate(line), column: saturate(column) }
    }
}

thread_local! {
    static SCANNED: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

fn count_scanned(bytes: usize) {
    SCANNED.with(|c| c.set(c.get().saturating_add(bytes)));
}

/// Bytes of source text this thread has scanned to turn offsets into line:column, so far.
/// A work counter for the regression test of a quadratic-time bug (locations must be computed
/// for errors only, not for every element); not part of the stable API.
#[doc(hidden)]
pub fn location_bytes_scanned() -> usize {
    SCANNED.with(|c| c.get())
}

fn saturate(n: usize) -> u32 {
    u32::try_from(n).unwrap_or(u32::MAX)
}

fn at(location: &Option<Location>) -> String {
    location.map(|l| format!(":{}:{}", l.line, l.column)).unwrap_or_default()
}

/// `Result` with [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// A [`Error::Robot`] error.
    pub fn robot(
        path: impl Into<PathBuf>,
        element: impl Into<String>,
        problem: impl Into<String>,
        fix: impl Into<String>,
    ) -> Self {
        Error::Robot {
            path: path.into(),
            location: None,
            element: element.into(),
            problem: problem.into(),
            fix: fix.into(),
        }
    }

    /// Attaches a file position to a [`Error::Robot`] error that has none (other errors are
    /// returned unchanged).
    pub fn at(mut self, loc: Option<Location>) -> Self {
        if let Error::Robot { location, .. } = &mut self {
            if location.is_none() {
                *location = loc;
            }
        }
        self
    }

    /// The element a [`Error::Robot`] error names (`None` for other errors).
    pub fn element(&self) -> Option<&str> {
        match self {
            Error::Robot { element, .. } => Some(element),
            _ => None,
        }
    }
}
