//! The `cluster` binary: outputs and their sidecars, exit codes, no output on bad input.

use formats::basis::Basis;
use formats::npy::{self, DenseMatrix};
use formats::sidecar::{self, RowMeaning, Sidecar, SidecarKind};
use std::path::{Path, PathBuf};
use std::process::Command;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cluster-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Writes a transport-like matrix with a sidecar (SH order 2, grey vertices).
fn write_input(dir: &Path, m: &DenseMatrix) -> PathBuf {
    let path = dir.join("T.npy");
    npy::write_matrix(&path, m).unwrap();
    let sc = Sidecar {
        kind: SidecarKind::Transport,
        basis: Some(Basis::Sh { order: 2 }),
        rows: Some(RowMeaning::Vertices { count: m.rows }),
        channels: 1,
        albedo_applied: false,
        scene: None,
        shape: Some([m.rows, m.cols]),
        parameters: Default::default(),
        statistics: Default::default(),
        shard: None,
        command: vec!["test".into()],
        created_by: "test".into(),
    };
    sidecar::write(&sidecar::sidecar_path(&path), &sc).unwrap();
    path
}

fn two_groups() -> DenseMatrix {
    let mut m = DenseMatrix::zeros(40, 4);
    for r in 0..40 {
        let base = if r % 2 == 0 { 0.0 } else { 50.0 };
        for c in 0..4 {
            m.row_mut(r)[c] = base + ((r * 7 + c * 3) % 5) as f32 * 0.1;
        }
    }
    m
}

fn cluster(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_cluster")).args(args).arg("--quiet").output().unwrap()
}

#[test]
fn writes_labels_centroids_report_and_sidecars() {
    let dir = scratch("ok");
    let input = write_input(&dir, &two_groups());
    let labels = dir.join("labels.npy");
    let out = cluster(&[input.to_str().unwrap(), "--k", "2", "--threads", "2", "-o", labels.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));

    let l = npy::read_array::<i32>(&labels).unwrap();
    assert_eq!(l.shape, vec![40]);
    assert!(l.data.iter().enumerate().all(|(r, &v)| v == l.data[r % 2]) && l.data[0] != l.data[1]);
    let c = npy::read_array::<f32>(&dir.join("labels.centroids.npy")).unwrap();
    assert_eq!(c.shape, vec![2, 4]);
    let sc = sidecar::read(&sidecar::sidecar_path(&labels)).unwrap();
    assert_eq!((sc.kind.as_str(), sc.basis, sc.channels), ("cluster-labels", Some(Basis::Sh { order: 2 }), 1));
    assert_eq!(sc.rows, Some(RowMeaning::Vertices { count: 40 }));
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("labels.report.json")).unwrap()).unwrap();
    let history = report["inertia_history"].as_array().unwrap();
    assert_eq!(history.last().unwrap().as_f64(), report["inertia"].as_f64());
    assert_eq!(report["cluster_sizes"], serde_json::json!([20, 20]));
}

#[test]
fn bad_inputs_exit_2_with_a_message_and_no_output() {
    let dir = scratch("bad");
    let input = write_input(&dir, &two_groups());
    let labels = dir.join("labels.npy");
    let run = |args: &[&str]| {
        let mut all = vec![input.to_str().unwrap()];
        all.extend_from_slice(args);
        all.extend_from_slice(&["-o", labels.to_str().unwrap()]);
        cluster(&all)
    };
    for (args, needle) in [
        (&["--k", "0"][..], "K = 0"),
        (&["--k", "41"][..], "exceeds the number of distinct rows"),
        (&["--k", "2", "--tol=-1"][..], "tolerance"),
    ] {
        let out = run(args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.starts_with("cluster: error:") && err.contains(needle), "{args:?}: {err}");
        assert!(err.contains("T.npy"), "the message names the file: {err}");
        assert!(!labels.exists() && !dir.join("labels.centroids.npy").exists());
    }

    let mut m = two_groups();
    m.row_mut(7)[2] = f32::NAN;
    let input = write_input(&dir, &m);
    let out = cluster(&[input.to_str().unwrap(), "--k", "2", "-o", labels.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2));
    assert!(err.contains("T.npy") && err.contains("row 7") && err.contains("NaN"), "{err}");
    assert!(!labels.exists());

    let out = cluster(&[dir.join("missing.npy").to_str().unwrap(), "--k", "2", "-o", labels.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(!labels.exists());
}

#[test]
fn help_documents_every_flag() {
    let out = Command::new(env!("CARGO_BIN_EXE_cluster")).arg("--help").output().unwrap();
    let help = String::from_utf8_lossy(&out.stdout);
    for flag in [
        "--k",
        "--init",
        "--candidates",
        "--max-iter",
        "--tol",
        "--stop",
        "--seed",
        "--threads",
        "--quiet",
        "--output",
        "--version",
    ] {
        assert!(help.contains(flag), "--help lacks {flag}");
    }
    assert!(help.contains("kmeans++"));
}
