//! Reading input files and writing output files safely, for every command: `generate`,
//! `bundle`, and the command line's `excite`, `identify` and `simulate`.
//!
//! * [`read_regular`] refuses what is not a regular file (a FIFO would block the read, a device
//!   would stream) before reading, and reads at most a given number of bytes.
//! * [`write_all`] writes a set of files (in one or several folders) atomically: every file is
//!   first written to a temporary file beside it, and only when all of them are written are they
//!   renamed into place; a special file or folder in the way of an output, an unwritable folder
//!   or a full disk fails before any output file is created or changed, and removes the folders
//!   the write created. New files get mode 0644, a replaced file keeps its mode.
//! * [`write_stream`] writes one large file (e.g. an excitation CSV) through a buffer into a
//!   temporary file and renames it into place, so its text is never held in memory whole.

use crate::error::{Error, Result};
use std::io::Read;
use std::path::{Path, PathBuf};

/// What `path` is, in words (`a FIFO (named pipe)`, `a folder`, …).
pub fn file_type_name(t: &std::fs::FileType) -> &'static str {
    if t.is_dir() {
        return "a folder";
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return "a FIFO (named pipe)";
        }
        if t.is_char_device() {
            return "a character device";
        }
        if t.is_block_device() {
            return "a block device";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    if t.is_file() {
        return "a regular file";
    }
    "a special file"
}

/// `n` bytes in the largest binary unit that keeps it readable.
pub fn bytes(n: u64) -> String {
    match n {
        n if n >= 1 << 30 => format!("{:.1} GiB", n as f64 / (1u64 << 30) as f64),
        n if n >= 1 << 20 => format!("{:.1} MiB", n as f64 / (1u64 << 20) as f64),
        n if n >= 1 << 10 => format!("{:.1} KiB", n as f64 / (1u64 << 10) as f64),
        n => format!("{n} bytes"),
    }
}

/// Reads the regular file `path` (`what` names it in errors, e.g. `identification log`), at most
/// `limit` bytes. Refuses, with an [`Error::Input`] naming the file, the problem and `fix_large`
/// for a file past the limit: anything that is not a regular file (checked on the opened file,
/// opened non-blocking, so a FIFO never blocks) and files larger than `limit` (read through a
/// bounded reader, so a file growing meanwhile cannot exceed it).
pub fn read_regular(path: &Path, what: &str, limit: u64, fix_large: &str) -> Result<Vec<u8>> {
    read_bounded(path, what, limit, &|size| {
        (format!("is {size}, larger than the limit of {}", bytes(limit)), fix_large.to_string())
    })
}

/// [`read_regular`] with the message of a file past `limit` chosen by the caller: `too_large`
/// takes the file's size as text (`"2.0 MiB"`, or `"more than …"` for a file that grew while
/// read) and gives the problem and the fix.
pub fn read_bounded(
    path: &Path,
    what: &str,
    limit: u64,
    too_large: &dyn Fn(String) -> (String, String),
) -> Result<Vec<u8>> {
    let read_err = |source| Error::Read { path: path.into(), source };
    let input_err = |problem: String, fix: String| Error::Input {
        path: path.into(),
        location: None,
        what: what.into(),
        problem,
        fix,
    };
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    {
        // Opening a FIFO for reading blocks until a writer appears; non-blocking, it returns at
        // once and the type check below refuses it. (No effect on regular files.)
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(libc::O_NONBLOCK);
    }
    let file = options.open(path).map_err(read_err)?;
    let meta = file.metadata().map_err(read_err)?;
    if !meta.is_file() {
        return Err(input_err(
            format!("is {}, not a regular file", file_type_name(&meta.file_type())),
            "give the path of a file (armgen reads regular files only, so that reading is bounded)".into(),
        ));
    }
    let too_large = |size: String| {
        let (problem, fix) = too_large(size);
        input_err(problem, fix)
    };
    if meta.len() > limit {
        return Err(too_large(bytes(meta.len())));
    }
    let mut buf = Vec::with_capacity(usize::try_from(meta.len()).unwrap_or(0));
    file.take(limit.saturating_add(1)).read_to_end(&mut buf).map_err(read_err)?;
    if buf.len() as u64 > limit {
        return Err(too_large(format!("more than {}", bytes(limit))));
    }
    Ok(buf)
}

fn write_error(path: &Path, problem: impl Into<String>) -> Error {
    Error::Write { path: path.into(), source: std::io::Error::other(problem.into()) }
}

/// Refuses anything at `path` that is not a regular file (a FIFO would block, a device or socket
/// is no output file; a symbolic link to one counts as one); nothing there is fine.
pub fn check_output(path: &Path) -> Result<()> {
    match std::fs::metadata(path) {
        Ok(m) if m.is_file() => Ok(()),
        Ok(m) => Err(write_error(
            path,
            format!(
                "{} is in the way of this output file (armgen replaces regular files only, never a folder or special file); remove it or write elsewhere",
                file_type_name(&m.file_type())
            ),
        )),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(Error::Write { path: path.into(), source: e }),
    }
}

/// Refuses an output folder that is something else, or below a file; a missing one is fine.
fn check_folder(dir: &Path) -> Result<()> {
    match std::fs::metadata(dir) {
        Ok(m) if m.is_dir() => Ok(()),
        Ok(m) => Err(write_error(dir, format!("this output folder is {}", file_type_name(&m.file_type())))),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(Error::Write { path: dir.into(), source: e }),
    }
}

/// Mode of a newly written output file: the usual `rw-r--r--`.
#[cfg(unix)]
fn set_default_permissions(f: &std::fs::File) -> std::io::Result<()> {
    use std::os::unix::fs::PermissionsExt;
    f.set_permissions(std::fs::Permissions::from_mode(0o644))
}
#[cfg(not(unix))]
fn set_default_permissions(_: &std::fs::File) -> std::io::Result<()> {
    Ok(())
}

/// A temporary file beside `path`, created exclusively: `.<name>.<pid>-<n>.armgen-tmp`.
fn create_temporary(dir: &Path, name: &str) -> std::io::Result<(PathBuf, std::fs::File)> {
    use std::sync::atomic::{AtomicU64, Ordering};
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    loop {
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let tmp = dir.join(format!(".{name}.{}-{n}.armgen-tmp", std::process::id()));
        match std::fs::OpenOptions::new().write(true).create_new(true).open(&tmp) {
            Ok(f) => return Ok((tmp, f)),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e),
        }
    }
}

/// What a write in progress has made: temporary files and new folders, removed when dropped
/// unless [`Staged::commit`] ran (an error or an interrupt leaves nothing behind).
#[derive(Default)]
struct Staged {
    temporaries: Vec<PathBuf>,
    /// Folders this write created, outermost first.
    folders: Vec<PathBuf>,
    committed: bool,
}

impl Staged {
    /// Creates `dir` and the folders above it that are missing, recording them.
    fn create_dir(&mut self, dir: &Path) -> Result<()> {
        let mut missing = Vec::new();
        let mut d = Some(dir);
        while let Some(p) = d.filter(|p| !p.as_os_str().is_empty()) {
            match std::fs::symlink_metadata(p) {
                Ok(_) => break,
                Err(_) => missing.push(p.to_path_buf()),
            }
            d = p.parent();
        }
        for p in missing.into_iter().rev() {
            match std::fs::create_dir(&p) {
                Ok(()) => self.folders.push(p),
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && p.is_dir() => {}
                Err(source) => return Err(Error::Write { path: p, source }),
            }
        }
        if !dir.as_os_str().is_empty() && !dir.is_dir() {
            return Err(write_error(dir, "this output folder is not a folder"));
        }
        Ok(())
    }

    fn commit(&mut self) {
        self.temporaries.clear();
        self.committed = true;
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        for tmp in &self.temporaries {
            let _ = std::fs::remove_file(tmp);
        }
        if !self.committed {
            for f in self.folders.iter().rev() {
                let _ = std::fs::remove_dir(f);
            }
        }
    }
}

/// The folder of an output path (`.` for a bare file name) and its file name.
fn split(path: &Path) -> Result<(PathBuf, String)> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new(".")).to_path_buf();
    let name = path
        .file_name()
        .and_then(|n| n.to_str())
        .ok_or_else(|| write_error(path, "this output path does not end in a file name"))?;
    Ok((dir, name.to_string()))
}

/// Locks every folder of `dirs` (an exclusive advisory lock on the folder itself, taken in a fixed
/// order), so two runs writing the same folders at once leave the complete set of one of them.
fn lock(dirs: &[PathBuf]) -> Result<Vec<std::fs::File>> {
    let mut sorted: Vec<&PathBuf> = dirs.iter().collect();
    sorted.sort();
    sorted.dedup();
    sorted
        .into_iter()
        .map(|d| {
            let f = std::fs::File::open(d).map_err(|source| Error::Write { path: d.clone(), source })?;
            f.lock().map_err(|source| Error::Write { path: d.clone(), source })?;
            Ok(f)
        })
        .collect()
}

/// Writes every `(path, contents)` of `files` atomically as a set (see the module's
/// documentation): a file whose content is unchanged is not touched (its modification time
/// stays). Two entries naming the same path are an error (nothing is written).
pub fn write_all(files: &[(PathBuf, &[u8])]) -> Result<Vec<crate::generate::Written>> {
    let mut staged = Staged::default();
    let mut parts = Vec::with_capacity(files.len());
    for (k, (path, _)) in files.iter().enumerate() {
        if files[..k].iter().any(|(p, _)| p == path) {
            return Err(write_error(path, "two outputs of this run have this path (a bug in armgen)"));
        }
        parts.push(split(path)?);
    }
    let mut dirs: Vec<PathBuf> = parts.iter().map(|(d, _)| d.clone()).collect();
    dirs.sort();
    dirs.dedup();
    // Every output folder and path checked before anything is created.
    for d in &dirs {
        check_folder(d)?;
    }
    for (path, _) in files {
        check_output(path)?;
    }
    for d in &dirs {
        staged.create_dir(d)?;
    }
    let _locks = lock(&dirs)?;
    let mut done = Vec::new();
    let mut renames = Vec::new();
    for ((path, contents), (dir, name)) in files.iter().zip(&parts) {
        check_output(path)?;
        if std::fs::read(path).map(|old| old == *contents).unwrap_or(false) {
            done.push(crate::generate::Written { path: path.clone(), changed: false });
            continue;
        }
        let werr = |source| Error::Write { path: path.clone(), source };
        let (tmp, mut file) = create_temporary(dir, name).map_err(werr)?;
        staged.temporaries.push(tmp.clone());
        std::io::Write::write_all(&mut file, contents).map_err(werr)?;
        // The output keeps the permissions of the file it replaces, or gets the usual 0644.
        match std::fs::metadata(path) {
            Ok(old) => file.set_permissions(old.permissions()).map_err(werr)?,
            Err(_) => set_default_permissions(&file).map_err(werr)?,
        }
        file.sync_all().map_err(werr)?;
        renames.push((tmp, path.clone()));
        done.push(crate::generate::Written { path: path.clone(), changed: true });
    }
    for (tmp, path) in &renames {
        std::fs::rename(tmp, path).map_err(|source| Error::Write { path: path.clone(), source })?;
        staged.temporaries.retain(|t| t != tmp);
    }
    staged.commit();
    Ok(done)
}

/// Writes one file at `path` from `fill`, which writes the contents into a buffered writer: into
/// a temporary file beside `path`, renamed into place when `fill` succeeded (mode as
/// [`write_all`]), so a large file is never held in memory and never seen half-written. An
/// error of `fill` or of the write leaves nothing behind (no temporary, no new folder).
pub fn write_stream(
    path: &Path,
    fill: impl FnOnce(&mut dyn std::io::Write) -> std::io::Result<()>,
) -> Result<crate::generate::Written> {
    let (dir, name) = split(path)?;
    check_folder(&dir)?;
    check_output(path)?;
    let mut staged = Staged::default();
    staged.create_dir(&dir)?;
    let _locks = lock(std::slice::from_ref(&dir))?;
    check_output(path)?;
    let werr = |source| Error::Write { path: path.into(), source };
    let (tmp, file) = create_temporary(&dir, &name).map_err(werr)?;
    staged.temporaries.push(tmp.clone());
    let mut w = std::io::BufWriter::with_capacity(1 << 16, file);
    fill(&mut w).map_err(werr)?;
    let file = w.into_inner().map_err(|e| werr(e.into_error()))?;
    match std::fs::metadata(path) {
        Ok(old) => file.set_permissions(old.permissions()).map_err(werr)?,
        Err(_) => set_default_permissions(&file).map_err(werr)?,
    }
    file.sync_all().map_err(werr)?;
    std::fs::rename(&tmp, path).map_err(werr)?;
    staged.commit();
    Ok(crate::generate::Written { path: path.into(), changed: true })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(unix)]
    #[test]
    fn a_fifo_is_neither_read_nor_replaced_and_a_failed_set_writes_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("x.csv");
        let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
        // SAFETY: a valid NUL-terminated path.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o644) }, 0);
        let e = read_regular(&fifo, "log", 1 << 20, "smaller").unwrap_err().to_string();
        assert!(e.contains("FIFO") && e.contains("x.csv"), "{e}");
        let sub = dir.path().join("new/deeper");
        let a = sub.join("a.txt");
        let e = write_all(&[(a.clone(), b"a".as_slice()), (fifo.clone(), b"b".as_slice())]).unwrap_err().to_string();
        assert!(e.contains("FIFO") && e.contains("x.csv"), "{e}");
        assert!(!dir.path().join("new").exists(), "the write created a folder");
        let e = write_stream(&fifo, |w| w.write_all(b"x")).unwrap_err().to_string();
        assert!(e.contains("FIFO"), "{e}");
        // A failing fill leaves no temporary and no folder.
        let e = write_stream(&a, |_| Err(std::io::Error::other("boom"))).unwrap_err().to_string();
        assert!(e.contains("boom") && e.contains("a.txt"), "{e}");
        assert!(!dir.path().join("new").exists());
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names.len(), 1, "{names:?}");
    }

    #[cfg(unix)]
    #[test]
    fn new_files_are_0644_in_every_writer() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a");
        let b = dir.path().join("b");
        write_all(&[(a.clone(), b"1".as_slice())]).unwrap();
        write_stream(&b, |w| w.write_all(b"2")).unwrap();
        for p in [a, b] {
            assert_eq!(std::fs::metadata(&p).unwrap().permissions().mode() & 0o777, 0o644, "{}", p.display());
        }
    }
}
