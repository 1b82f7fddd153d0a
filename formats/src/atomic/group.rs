//! All-or-nothing runs: a run's outputs (data, sidecars, images, reports) appear together or
//! not at all.
//!
//! Inside [`all_or_nothing`] every [`AtomicFile`](super::AtomicFile) that the calling thread
//! commits is written whole and fsynced to its temporary, but not renamed: it is *staged*.
//! When the closure succeeds, every staged file is renamed into place in the order it was
//! committed, under the registry lock (so SIGINT or SIGTERM either comes before the first rename
//! and leaves nothing, or waits for the last); when it fails or panics, every staged temporary is
//! removed and no output appears. Writers need no change: `sidecar::write`, `write_exr`,
//! `MatrixWriter::finish` all end in a commit.
//!
//! Only commits on the calling thread are staged (the group is thread-local, so that tests
//! running side by side do not join each other's runs): the tools commit from their main thread.
//! A stream on stdout (`-`) cannot be held back; it is flushed where it is committed. Once the
//! first rename has happened the others follow within microseconds, but a rename that still
//! fails then (the directory changed under the run) leaves the files renamed before it in
//! place; the error names the file.

use super::registry;
use crate::FormatError;
use std::cell::RefCell;
use std::path::{Path, PathBuf};

/// A file written whole and fsynced to `temp`, waiting to be renamed to `path`.
pub(super) struct Staged {
    pub temp: PathBuf,
    pub path: PathBuf,
}

thread_local! {
    /// The files staged by the group running on this thread (`None`: no group).
    static ACTIVE: RefCell<Option<Vec<Staged>>> = const { RefCell::new(None) };
}

/// Hands `file` to this thread's group; gives it back when no group is running.
pub(super) fn stage(file: Staged) -> Option<Staged> {
    ACTIVE.with(|active| match active.borrow_mut().as_mut() {
        Some(staged) => {
            staged.push(file);
            None
        }
        None => Some(file),
    })
}

/// The temporary holding `path` in this thread's group, if it is staged there.
pub(super) fn staged_temp(path: &Path) -> Option<PathBuf> {
    ACTIVE.with(|active| {
        active.borrow().as_ref().and_then(|staged| staged.iter().rev().find(|f| f.path == path).map(|f| f.temp.clone()))
    })
}

/// Runs `write` and commits every file it commits together, when it succeeds; when it fails
/// (or panics) nothing it wrote appears. Inside another `all_or_nothing` it joins the outer one.
pub fn all_or_nothing<T, E: From<FormatError>>(write: impl FnOnce() -> Result<T, E>) -> Result<T, E> {
    if ACTIVE.with(|active| active.borrow().is_some()) {
        return write();
    }
    let group = Group::begin();
    let outcome = write();
    let staged = group.end();
    match outcome {
        Ok(value) => {
            commit(staged)?;
            Ok(value)
        }
        Err(e) => {
            discard(staged);
            Err(e)
        }
    }
}

/// This thread's group while it runs; dropping it unended (a panic) discards what it staged.
struct Group;

impl Group {
    fn begin() -> Group {
        ACTIVE.with(|active| *active.borrow_mut() = Some(Vec::new()));
        Group
    }

    fn end(self) -> Vec<Staged> {
        let staged = ACTIVE.with(|active| active.borrow_mut().take()).unwrap_or_default();
        std::mem::forget(self);
        staged
    }
}

impl Drop for Group {
    fn drop(&mut self) {
        discard(ACTIVE.with(|active| active.borrow_mut().take()).unwrap_or_default());
    }
}

fn discard(staged: Vec<Staged>) {
    for file in staged {
        registry::remove(&file.temp);
    }
}

/// Renames every staged file into place. A destination that is a directory would fail its
/// rename: it is refused before the first one.
fn commit(staged: Vec<Staged>) -> crate::Result<()> {
    if let Some(blocked) = staged.iter().find(|f| std::fs::symlink_metadata(&f.path).is_ok_and(|m| m.is_dir())) {
        let path = blocked.path.clone();
        discard(staged);
        return Err(FormatError::invalid(path, "is a directory; give a file name"));
    }
    let pairs: Vec<(PathBuf, PathBuf)> = staged.into_iter().map(|f| (f.temp, f.path)).collect();
    registry::rename_all(&pairs).map_err(|(i, e)| FormatError::io(&pairs[i].1, e))?;
    let mut dirs: Vec<&Path> = pairs.iter().map(|(_, path)| super::parent_dir(path)).collect();
    dirs.sort();
    dirs.dedup();
    for dir in dirs {
        super::sync_dir(dir);
    }
    Ok(())
}
