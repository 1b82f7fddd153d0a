//! Atomic output: write to a temporary file in the destination's directory, then rename.
//! A crash or an error never leaves a half-written file that `make` would take as up to date.
//! `-` means stdout (not atomic, by nature).
//!
//! The temporary file lives beside the destination (`.NAME.tmp.<pid>.<n>`), so the final
//! `rename(2)` stays within one file system and is atomic. Commit is flush → `fsync` →
//! rename → `fsync` of the directory (so the rename itself survives a power cut); dropping an
//! uncommitted file removes the temporary.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Write buffer size: large enough that a stream of small writes costs few syscalls.
const BUFFER_BYTES: usize = 1 << 20;

/// A file being written. Nothing appears at `path` until [`AtomicFile::commit`]; dropping it
/// uncommitted removes the temporary file.
pub struct AtomicFile {
    path: PathBuf,
    sink: Sink,
}

enum Sink {
    Stdout(BufWriter<std::io::Stdout>),
    /// `file` is `None` only after a commit has taken it.
    File {
        file: Option<BufWriter<File>>,
        temp: PathBuf,
    },
}

impl AtomicFile {
    /// Starts writing `path` (`-` = stdout).
    pub fn create(path: &Path) -> crate::Result<Self> {
        if is_stdio(path) {
            // Not locked: a stdout lock held for the whole write would block other threads' prints.
            let out = BufWriter::with_capacity(BUFFER_BYTES, std::io::stdout());
            return Ok(AtomicFile { path: path.to_owned(), sink: Sink::Stdout(out) });
        }
        let temp = temp_path_for(path);
        // `create_new`: never clobber a file that happens to carry the temporary's name.
        let file =
            File::options().write(true).create_new(true).open(&temp).map_err(|e| crate::FormatError::io(path, e))?;
        Ok(AtomicFile {
            path: path.to_owned(),
            sink: Sink::File { file: Some(BufWriter::with_capacity(BUFFER_BYTES, file)), temp },
        })
    }

    /// The final path (or `-`).
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Flushes, fsyncs and renames into place.
    pub fn commit(mut self) -> crate::Result<()> {
        let io = |e| crate::FormatError::io(&self.path, e);
        match &mut self.sink {
            Sink::Stdout(out) => out.flush().map_err(io),
            Sink::File { file, temp } => {
                let writer = file.take().expect("an uncommitted AtomicFile holds its file");
                let file = writer.into_inner().map_err(|e| io(e.into_error()))?;
                file.sync_all().map_err(io)?;
                drop(file);
                std::fs::rename(&*temp, &self.path).map_err(io)?;
                // The temporary is gone now: nothing for Drop to remove.
                temp.clear();
                sync_parent_dir(&self.path);
                Ok(())
            }
        }
    }
}

/// Makes a rename durable. Best effort: some file systems refuse to fsync a directory, and
/// the data itself is already safe.
fn sync_parent_dir(path: &Path) {
    #[cfg(unix)]
    if let Ok(dir) = File::open(parent_dir(path)) {
        let _ = dir.sync_all();
    }
    #[cfg(not(unix))]
    let _ = path;
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if let Sink::File { file, temp } = &mut self.sink {
            if !temp.as_os_str().is_empty() {
                // Close before removing (required on Windows); errors are moot, the file goes.
                drop(file.take());
                let _ = std::fs::remove_file(&*temp);
            }
        }
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match &mut self.sink {
            Sink::Stdout(out) => out.write(buf),
            Sink::File { file, .. } => file.as_mut().expect("uncommitted").write(buf),
        }
    }
    fn write_all(&mut self, buf: &[u8]) -> std::io::Result<()> {
        match &mut self.sink {
            Sink::Stdout(out) => out.write_all(buf),
            Sink::File { file, .. } => file.as_mut().expect("uncommitted").write_all(buf),
        }
    }
    fn flush(&mut self) -> std::io::Result<()> {
        match &mut self.sink {
            Sink::Stdout(out) => out.flush(),
            Sink::File { file, .. } => file.as_mut().expect("uncommitted").flush(),
        }
    }
}

/// Writes `bytes` to `path` atomically.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> crate::Result<()> {
    let mut f = AtomicFile::create(path)?;
    f.write_all(bytes).map_err(|e| crate::FormatError::io(path, e))?;
    f.commit()
}

/// `true` for the stream path `-`.
pub fn is_stdio(path: &Path) -> bool {
    path.as_os_str() == "-"
}

/// The directory holding `path` (`.` for a bare file name).
fn parent_dir(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// `dir/NAME` → `dir/.NAME.tmp.<pid>.<n>`: hidden, in the same directory (same file system,
/// so the rename is atomic), unique per process and per call.
fn temp_path_for(path: &Path) -> PathBuf {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let name = path.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    parent_dir(path).join(format!(".{name}.tmp.{}.{n}", std::process::id()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entries(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> =
            std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        v.sort();
        v
    }

    #[test]
    fn nothing_appears_before_commit_and_only_the_file_after() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.bin");
        let mut f = AtomicFile::create(&path).unwrap();
        f.write_all(b"hello").unwrap();
        assert!(!path.exists());
        assert_eq!(f.path(), path);
        f.commit().unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"hello");
        assert_eq!(entries(dir.path()), vec!["out.bin".to_string()]);
    }

    #[test]
    fn drop_without_commit_leaves_no_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.bin");
        {
            let mut f = AtomicFile::create(&path).unwrap();
            f.write_all(&[7u8; 100_000]).unwrap();
        }
        assert!(entries(dir.path()).is_empty());
    }

    #[test]
    fn commit_replaces_an_existing_file_whole() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.bin");
        std::fs::write(&path, b"old contents, longer").unwrap();
        {
            // An aborted rewrite keeps the old file intact.
            let mut f = AtomicFile::create(&path).unwrap();
            f.write_all(b"partial").unwrap();
        }
        assert_eq!(std::fs::read(&path).unwrap(), b"old contents, longer");
        write_atomic(&path, b"new").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"new");
    }

    #[test]
    fn temporaries_are_hidden_siblings_and_unique() {
        let a = temp_path_for(Path::new("dir/x.npy"));
        let b = temp_path_for(Path::new("dir/x.npy"));
        assert_ne!(a, b);
        assert_eq!(a.parent(), Some(Path::new("dir")));
        assert!(a.file_name().unwrap().to_string_lossy().starts_with(".x.npy.tmp."));
        assert_eq!(temp_path_for(Path::new("x.npy")).parent(), Some(Path::new(".")));
    }

    #[test]
    fn a_missing_directory_is_an_error_naming_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("no/such/dir/out.bin");
        let err = write_atomic(&path, b"x").unwrap_err();
        assert!(matches!(err, crate::FormatError::Io { .. }));
        assert!(err.to_string().contains("out.bin"), "{err}");
    }
}
