//! Atomic output: write to a temporary file in the destination's directory, then rename.
//! A crash or an error never leaves a half-written file that `make` would take as up to date.
//! `-` means stdout, which cannot be atomic: its reader sees the bytes as they are written, so a
//! run that fails or is interrupted leaves it a truncated stream (which the `.npy` readers
//! refuse: the header declares the rows), never a complete-looking one.
//!
//! The temporary file lives beside the destination (`.NAME.tmp.<pid>.<n>`), so the final
//! `rename(2)` stays within one file system and is atomic. Commit is flush → `fsync` →
//! rename → `fsync` of the directory (so the rename itself survives a power cut); dropping an
//! uncommitted file removes the temporary.
//!
//! What else keeps temporaries from outliving their run:
//! - [`all_or_nothing`] ([`group`]): a run's outputs are renamed together at its end, or none is;
//! - [`abandon_live_temps`] ([`registry`]): every live temporary is registered, so a SIGINT or
//!   SIGTERM handler (installed by `cli::Tool::main`) removes them all before exiting;
//! - [`remove_stale_temps`] ([`stale`]): the first file a process creates in a directory first
//!   removes the temporaries there of processes that no longer exist (after `kill -9`).

pub mod group;
pub mod registry;
pub mod stale;

pub use group::all_or_nothing;
pub use registry::{abandon_live_temps, Abandoned};
pub use stale::{remove_stale_temps, temp_owner};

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
        stale::sweep_once(parent_dir(path));
        let temp = temp_path_for(path);
        // `create_new`: never clobber a file that happens to carry the temporary's name.
        let file = registry::create(&temp).map_err(|e| crate::FormatError::io(path, e))?;
        Ok(AtomicFile {
            path: path.to_owned(),
            sink: Sink::File { file: Some(BufWriter::with_capacity(BUFFER_BYTES, file)), temp },
        })
    }

    /// The final path (or `-`).
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Flushes, fsyncs and renames into place; inside [`all_or_nothing`], stages the file for
    /// the group to rename at its end.
    pub fn commit(mut self) -> crate::Result<()> {
        let io = |e| crate::FormatError::io(&self.path, e);
        match &mut self.sink {
            Sink::Stdout(out) => out.flush().map_err(io),
            Sink::File { file, temp } => {
                let writer = file.take().expect("an uncommitted AtomicFile holds its file");
                let file = writer.into_inner().map_err(|e| io(e.into_error()))?;
                file.sync_all().map_err(io)?;
                drop(file);
                // From here the temporary is the group's, or renamed: nothing for Drop to remove.
                let staged = group::Staged { temp: std::mem::take(temp), path: self.path.clone() };
                let Some(staged) = group::stage(staged) else { return Ok(()) };
                registry::rename_all(&[(staged.temp, staged.path)]).map_err(|(_, e)| io(e))?;
                sync_dir(parent_dir(&self.path));
                Ok(())
            }
        }
    }
}

/// Makes a rename in `dir` durable. Best effort: some file systems refuse to fsync a
/// directory, and the data itself is already safe.
fn sync_dir(dir: &Path) {
    #[cfg(unix)]
    if let Ok(dir) = File::open(dir) {
        let _ = dir.sync_all();
    }
    #[cfg(not(unix))]
    let _ = dir;
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if let Sink::File { file, temp } = &mut self.sink {
            if !temp.as_os_str().is_empty() {
                // Close before removing (required on Windows); errors are moot, the file goes.
                drop(file.take());
                registry::remove(temp);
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

/// The length of `path` as this thread wrote it: its staged temporary while an
/// [`all_or_nothing`] group still holds it, else the file itself.
pub fn written_len(path: &Path) -> crate::Result<u64> {
    let file = group::staged_temp(path).unwrap_or_else(|| path.to_owned());
    std::fs::metadata(&file).map(|m| m.len()).map_err(|e| crate::FormatError::io(path, e))
}

/// The digest ([`crate::hash::file_digest`]) of `path` as this thread wrote it: its staged
/// temporary while an [`all_or_nothing`] group still holds it, else the file itself (a shard's
/// sidecar records its data's digest before both are renamed into place).
pub fn written_digest(path: &Path) -> crate::Result<String> {
    let file = group::staged_temp(path).unwrap_or_else(|| path.to_owned());
    crate::hash::file_digest(&file).map_err(|e| match e {
        crate::FormatError::Io { source, .. } => crate::FormatError::io(path, source),
        other => other,
    })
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
    fn a_group_renames_nothing_before_it_succeeds_then_everything() {
        let dir = tempfile::tempdir().unwrap();
        let [a, b] = [dir.path().join("T.npy"), dir.path().join("T.npy.json")];
        all_or_nothing(|| -> crate::Result<()> {
            write_atomic(&a, b"data")?;
            let mut f = AtomicFile::create(&b)?;
            f.write_all(b"{}").unwrap();
            f.commit()?;
            // Both written whole and staged: on disk as temporaries only, still registered.
            assert!(!a.exists() && !b.exists());
            assert_eq!(written_len(&a)?, 4);
            let temps = entries(dir.path());
            assert_eq!(temps.len(), 2, "{temps:?}");
            assert!(temps.iter().all(|t| registry::is_live(&dir.path().join(t))), "{temps:?}");
            Ok(())
        })
        .unwrap();
        assert_eq!(entries(dir.path()), vec!["T.npy".to_string(), "T.npy.json".to_string()]);
        assert_eq!(std::fs::read(&a).unwrap(), b"data");
        assert_eq!(written_len(&a).unwrap(), 4);
    }

    #[test]
    fn a_failed_group_leaves_nothing_and_keeps_the_old_files() {
        let dir = tempfile::tempdir().unwrap();
        let [a, b] = [dir.path().join("image.exr"), dir.path().join("image.exr.json")];
        std::fs::write(&a, b"old image").unwrap();
        let err = all_or_nothing(|| -> crate::Result<()> {
            write_atomic(&a, b"new image")?;
            write_atomic(&b, b"{}")?;
            // The third output cannot be written (no such directory): the run fails.
            write_atomic(&dir.path().join("missing/image.png"), b"png")
        })
        .unwrap_err();
        assert!(err.to_string().contains("image.png"), "{err}");
        assert_eq!(entries(dir.path()), vec!["image.exr".to_string()]);
        assert_eq!(std::fs::read(&a).unwrap(), b"old image");
    }

    #[test]
    fn a_panicking_group_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("labels.npy");
        let panicked = std::panic::catch_unwind(|| {
            let _ = all_or_nothing(|| -> crate::Result<()> {
                write_atomic(&a, b"labels")?;
                panic!("a bug after the first output");
            });
        });
        assert!(panicked.is_err());
        assert!(entries(dir.path()).is_empty());
        // The thread is out of the group: a later commit renames at once.
        write_atomic(&a, b"labels").unwrap();
        assert!(a.exists());
    }

    #[test]
    fn a_destination_that_is_a_directory_fails_the_group_before_any_rename() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("centroids.npy");
        let blocked = dir.path().join("labels.npy");
        std::fs::create_dir(&blocked).unwrap();
        let err = all_or_nothing(|| -> crate::Result<()> {
            write_atomic(&a, b"centroids")?;
            write_atomic(&blocked, b"labels")
        })
        .unwrap_err();
        assert!(err.to_string().contains("labels.npy") && err.to_string().contains("directory"), "{err}");
        assert_eq!(entries(dir.path()), vec!["labels.npy".to_string()]);
        assert!(blocked.is_dir());
    }

    #[test]
    fn a_nested_group_joins_the_outer_one() {
        let dir = tempfile::tempdir().unwrap();
        let [a, b] = [dir.path().join("a"), dir.path().join("b")];
        let outer = all_or_nothing(|| -> crate::Result<()> {
            all_or_nothing(|| write_atomic(&a, b"a"))?;
            assert!(!a.exists(), "the inner group must not commit on its own");
            write_atomic(&dir.path().join("no/dir/b"), b"b")?;
            write_atomic(&b, b"b")
        });
        assert!(outer.is_err());
        assert!(entries(dir.path()).is_empty());
    }

    #[test]
    fn a_stream_on_stdout_is_not_held_back() {
        // Flushed where it is committed: nothing is staged for it.
        all_or_nothing(|| -> crate::Result<()> {
            AtomicFile::create(Path::new("-"))?.commit()?;
            assert!(group::staged_temp(Path::new("-")).is_none());
            Ok(())
        })
        .unwrap();
    }

    #[test]
    fn creating_a_file_removes_stale_temporaries_of_dead_processes_there() {
        if !Path::new("/proc/self").exists() {
            return; // no /proc: the sweep does nothing, as documented
        }
        let dir = tempfile::tempdir().unwrap();
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let dead = child.id();
        child.wait().unwrap();
        let stale = dir.path().join(format!(".T.npy.tmp.{dead}.0"));
        let ours = dir.path().join(format!(".T.npy.tmp.{}.999999", std::process::id()));
        std::fs::write(&stale, b"left by kill -9").unwrap();
        std::fs::write(&ours, b"live").unwrap();
        write_atomic(&dir.path().join("other.json"), b"{}").unwrap();
        assert!(!stale.exists());
        assert!(ours.exists());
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
