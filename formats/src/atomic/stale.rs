//! Temporaries left by processes that no longer exist (`kill -9`, a power cut): before a
//! process first writes into a directory it removes them, so they do not pile up.
//!
//! A temporary is `.NAME.tmp.<pid>.<n>` (see `temp_path_for`); only regular files with exactly
//! that name are touched. A pid is dead when `/proc/<pid>` does not exist; where `/proc` is
//! absent (not Linux) nothing is removed.
//!
//! Caveats of deciding by pid: a temporary whose pid has since been reused by another process
//! is kept until that process ends (safe, only late). A process in another pid namespace (a
//! container sharing the directory) is invisible in our `/proc`, so its live temporaries look
//! stale and would be removed: do not share an output directory across pid namespaces while
//! a run writes into it.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The pid in a temporary's file name `.NAME.tmp.<pid>.<n>`, or `None` for any other name.
pub fn temp_owner(file_name: &str) -> Option<u32> {
    let rest = file_name.strip_prefix('.')?;
    let (rest, n) = rest.rsplit_once('.')?;
    let (rest, pid) = rest.rsplit_once('.')?;
    let name = rest.strip_suffix(".tmp")?;
    let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    if name.is_empty() || !digits(n) || !digits(pid) {
        return None;
    }
    pid.parse().ok()
}

/// Whether process `pid` exists: `None` when this system has no `/proc` to tell.
fn process_exists(pid: u32) -> Option<bool> {
    if !Path::new("/proc/self").exists() {
        return None;
    }
    Some(pid == std::process::id() || Path::new("/proc").join(pid.to_string()).exists())
}

/// Removes the temporaries in `dir` whose process no longer exists; returns their paths.
/// Unreadable directories and entries that vanish meanwhile (another process sweeping) are
/// skipped: this is housekeeping, never a reason to fail a run.
pub fn remove_stale_temps(dir: &Path) -> Vec<PathBuf> {
    let mut removed = Vec::new();
    let Ok(entries) = std::fs::read_dir(dir) else { return removed };
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(pid) = name.to_str().and_then(temp_owner) else { continue };
        // `file_type` does not follow symbolic links: a link with such a name is left alone.
        if !entry.file_type().is_ok_and(|t| t.is_file()) {
            continue;
        }
        match process_exists(pid) {
            None => return removed,
            Some(true) => {}
            Some(false) => {
                let path = entry.path();
                if std::fs::remove_file(&path).is_ok() {
                    removed.push(path);
                }
            }
        }
    }
    removed
}

/// [`remove_stale_temps`] once per directory and process: a tool writing many files into one
/// directory lists it once.
pub(super) fn sweep_once(dir: &Path) {
    static SWEPT: Mutex<BTreeSet<PathBuf>> = Mutex::new(BTreeSet::new());
    let key = std::fs::canonicalize(dir).unwrap_or_else(|_| dir.to_owned());
    let first = SWEPT.lock().unwrap_or_else(|poisoned| poisoned.into_inner()).insert(key);
    if first {
        remove_stale_temps(dir);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_exact_temporary_pattern_has_an_owner() {
        assert_eq!(temp_owner(".T.npy.tmp.1234.0"), Some(1234));
        assert_eq!(temp_owner(".a.b.c.tmp.7.99"), Some(7));
        assert_eq!(temp_owner(".x.tmp.tmp.1.2"), Some(1));
        for other in [
            "T.npy.tmp.1234.0",  // not hidden
            "..tmp.1234.0",      // no name
            ".T.npy.tmp.1234",   // no counter
            ".T.npy.tmp.12a4.0", // pid not a number
            ".T.npy.tmp..0",     // empty pid
            ".T.npy.tmp.1234.",  // empty counter
            ".T.npy.tmp.1234.0.bak",
            ".T.npy.temp.1234.0",
            ".T.npy",
            ".T.npy.tmp.99999999999.0", // beyond any pid
        ] {
            assert_eq!(temp_owner(other), None, "{other}");
        }
    }

    /// A pid that existed and is gone: a child that has exited and been waited for.
    fn dead_pid() -> u32 {
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let pid = child.id();
        child.wait().unwrap();
        pid
    }

    #[test]
    fn temporaries_of_dead_processes_go_and_everything_else_stays() {
        if process_exists(1).is_none() {
            return; // no /proc: the sweep is documented to do nothing
        }
        let dir = tempfile::tempdir().unwrap();
        let dead = dead_pid();
        let alive = std::process::id();
        let stale = [format!(".T.npy.tmp.{dead}.0"), format!(".T.npy.json.tmp.{dead}.3")];
        let kept = [
            format!(".T.npy.tmp.{alive}.0"),      // this process: live
            format!("T.npy.tmp.{dead}.0"),        // not the pattern
            format!(".T.npy.tmp.{dead}.0.notes"), // not the pattern
            "T.npy".to_string(),
        ];
        for name in stale.iter().chain(&kept) {
            std::fs::write(dir.path().join(name), b"x").unwrap();
        }
        // A directory, or a symbolic link, with a stale-looking name is not a temporary.
        std::fs::create_dir(dir.path().join(format!(".d.tmp.{dead}.1"))).unwrap();
        #[cfg(unix)]
        std::os::unix::fs::symlink("T.npy", dir.path().join(format!(".link.tmp.{dead}.2"))).unwrap();
        let mut removed: Vec<String> = remove_stale_temps(dir.path())
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        removed.sort();
        let mut expected = stale.to_vec();
        expected.sort();
        assert_eq!(removed, expected);
        for name in &kept {
            assert!(dir.path().join(name).exists(), "{name} was removed");
        }
        assert!(dir.path().join(format!(".d.tmp.{dead}.1")).is_dir());
        #[cfg(unix)]
        assert!(dir.path().join(format!(".link.tmp.{dead}.2")).symlink_metadata().is_ok());
    }

    #[test]
    fn an_unreadable_directory_is_not_an_error() {
        assert!(remove_stale_temps(Path::new("/no/such/relume/dir")).is_empty());
    }
}
