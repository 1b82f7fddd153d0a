//! Atomic output: write to a temporary file in the destination's directory, then rename.
//! A crash or an error never leaves a half-written file that `make` would take as up to date.
//! `-` means stdout (not atomic, by nature).

use std::io::Write;
use std::path::{Path, PathBuf};

/// A file being written. Nothing appears at `path` until [`AtomicFile::commit`]; dropping it
/// uncommitted removes the temporary file.
pub struct AtomicFile {
    _private: (),
}

impl AtomicFile {
    /// Starts writing `path` (`-` = stdout).
    pub fn create(path: &Path) -> crate::Result<Self> {
        todo!("{}", path.display())
    }
    /// The final path (or `-`).
    pub fn path(&self) -> &Path {
        todo!()
    }
    /// Flushes, fsyncs and renames into place.
    pub fn commit(self) -> crate::Result<()> {
        todo!()
    }
}

impl Write for AtomicFile {
    fn write(&mut self, _buf: &[u8]) -> std::io::Result<usize> {
        todo!()
    }
    fn flush(&mut self) -> std::io::Result<()> {
        todo!()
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

#[allow(dead_code)]
fn temp_path_for(path: &Path) -> PathBuf {
    todo!("{}", path.display())
}
