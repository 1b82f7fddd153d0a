//! The live temporaries of this process, so that a signal handler can remove them.
//!
//! Every temporary is created, renamed into place and removed while holding one lock. The
//! handler takes the same lock: it removes what is live and keeps the lock until the process
//! exits ([`abandon_live_temps`]), so it never sees a temporary half-created, never removes a
//! file that a commit has just renamed into place (the rename and the deregistration happen
//! together), and nothing is created or committed after it.

use std::collections::BTreeSet;
use std::fs::File;
use std::io;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};

/// Paths of the temporaries this process has created and not yet renamed or removed.
static LIVE: Mutex<BTreeSet<PathBuf>> = Mutex::new(BTreeSet::new());

/// The registry, locked. A panic elsewhere while holding it leaves the set consistent (each
/// operation edits it after its file system call), so a poisoned lock is taken as it is.
fn live() -> MutexGuard<'static, BTreeSet<PathBuf>> {
    LIVE.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// Creates `temp` (never an existing file) and registers it, as one step.
pub(super) fn create(temp: &Path) -> io::Result<File> {
    let mut live = live();
    let file = File::options().write(true).create_new(true).open(temp)?;
    live.insert(temp.to_owned());
    Ok(file)
}

/// Removes `temp` and forgets it.
pub(super) fn remove(temp: &Path) {
    let mut live = live();
    let _ = std::fs::remove_file(temp);
    live.remove(temp);
}

/// Renames each `(temp, destination)` in order, as one step against the signal handler. On the
/// first failure the temporaries not yet renamed are removed; the error says which file.
pub(super) fn rename_all(files: &[(PathBuf, PathBuf)]) -> Result<(), (usize, io::Error)> {
    let mut live = live();
    for (i, (temp, destination)) in files.iter().enumerate() {
        if let Err(e) = std::fs::rename(temp, destination) {
            for (rest, _) in &files[i..] {
                let _ = std::fs::remove_file(rest);
                live.remove(rest);
            }
            return Err((i, e));
        }
        live.remove(temp);
    }
    Ok(())
}

/// Whether `temp` is registered (for tests).
#[cfg(test)]
pub(super) fn is_live(temp: &Path) -> bool {
    live().contains(temp)
}

/// Proof that this process's temporaries are gone, holding the registry locked: while it lives
/// no temporary is created or committed. Keep it until the process exits.
pub struct Abandoned {
    _live: MutexGuard<'static, BTreeSet<PathBuf>>,
    removed: usize,
}

impl Abandoned {
    /// How many temporaries were removed.
    pub fn removed(&self) -> usize {
        self.removed
    }
}

/// Removes every live temporary of this process, for a handler of SIGINT or SIGTERM about to
/// exit. Files already committed are kept; uncommitted ones never appear.
pub fn abandon_live_temps() -> Abandoned {
    let mut live = live();
    let removed = live.len();
    for temp in std::mem::take(&mut *live) {
        let _ = std::fs::remove_file(temp);
    }
    Abandoned { _live: live, removed }
}
