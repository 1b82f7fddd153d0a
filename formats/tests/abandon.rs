//! What a SIGINT/SIGTERM handler does before it exits: every live temporary of the process goes,
//! committed files stay, and nothing can be created until the process ends. In its own test
//! binary (a process of its own), since it removes every temporary of the process and keeps the
//! registry locked.

use formats::atomic::{abandon_live_temps, all_or_nothing, write_atomic, AtomicFile};
use std::io::Write;
use std::path::Path;

fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> =
        std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    v.sort();
    v
}

#[test]
fn abandoning_removes_every_live_temporary_and_blocks_new_ones() {
    let dir = tempfile::tempdir().unwrap();
    write_atomic(&dir.path().join("done.json"), b"{}").unwrap();
    // One file being written, two staged in a group that has not committed yet.
    let mut writing = AtomicFile::create(&dir.path().join("T.npy")).unwrap();
    writing.write_all(b"rows").unwrap();
    let (staged_tx, staged_rx) = std::sync::mpsc::channel();
    let (release_tx, release_rx) = std::sync::mpsc::channel::<()>();
    let group_dir = dir.path().to_owned();
    let group = std::thread::spawn(move || {
        all_or_nothing(|| -> formats::Result<()> {
            write_atomic(&group_dir.join("image.exr"), b"exr")?;
            write_atomic(&group_dir.join("image.exr.json"), b"{}")?;
            staged_tx.send(()).unwrap();
            // Wait for the handler; the group's commit then cannot rename.
            let _ = release_rx.recv();
            Ok(())
        })
    });
    staged_rx.recv().unwrap();
    assert_eq!(entries(dir.path()).len(), 4, "{:?}", entries(dir.path()));

    let abandoned = abandon_live_temps();
    assert_eq!(abandoned.removed(), 3);
    assert_eq!(entries(dir.path()), vec!["done.json".to_string()]);

    // While the handler holds it, a new temporary waits.
    let (created_tx, created_rx) = std::sync::mpsc::channel();
    let late_dir = dir.path().to_owned();
    std::thread::spawn(move || {
        let late = AtomicFile::create(&late_dir.join("late.npy"));
        let _ = created_tx.send(late.is_ok());
    });
    release_tx.send(()).unwrap();
    assert!(created_rx.recv_timeout(std::time::Duration::from_millis(300)).is_err(), "created while abandoned");
    assert_eq!(entries(dir.path()), vec!["done.json".to_string()]);
    // (A real handler exits here, still holding it.)
    drop(abandoned);
    // The group's renames find their temporaries gone: it fails, and nothing appears.
    assert!(group.join().unwrap().is_err());
    drop(writing);
    assert!(created_rx.recv().unwrap());
}
