//! The `pca-fit` binary: model, sidecar and report; exit codes; no output on bad input.

mod common;

use common::*;
use formats::basis::Basis;
use formats::npy::{self, DenseMatrix, NpyArray};
use formats::sidecar::{self, RowMeaning, Sidecar, SidecarKind};
use pca_fit::PcaModel;
use std::path::{Path, PathBuf};
use std::process::Command;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("pca-fit-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn write_input(dir: &Path, m: &DenseMatrix, labels: &[i32]) -> (PathBuf, PathBuf) {
    let path = dir.join("T.npy");
    npy::write_matrix(&path, m).unwrap();
    let sc = Sidecar {
        kind: SidecarKind::Transport,
        basis: Some(Basis::Sh { order: 3 }),
        rows: Some(RowMeaning::Vertices { count: m.rows / 3 }),
        channels: 3,
        albedo_applied: true,
        scene: None,
        shape: Some([m.rows, m.cols]),
        parameters: Default::default(),
        statistics: Default::default(),
        shard: None,
        command: vec!["test".into()],
        created_by: "test".into(),
    };
    sidecar::write(&sidecar::sidecar_path(&path), &sc).unwrap();
    let lp = dir.join("labels.npy");
    npy::write_array(&lp, &NpyArray { shape: vec![labels.len()], data: labels.to_vec() }).unwrap();
    (path, lp)
}

fn pca_fit(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_pca-fit")).args(args).arg("--quiet").output().unwrap()
}

#[test]
fn cpca_writes_model_sidecar_and_report() {
    let dir = scratch("ok");
    let (x, labels) = subspace_union(3, 30, 2, 9, 0.05, &mut Gauss::new(1));
    let (input, lp) = write_input(&dir, &x, &labels);
    let model_path = dir.join("model.npz");
    let out = pca_fit(&[
        input.to_str().unwrap(),
        "--mode",
        "cpca",
        "--labels",
        lp.to_str().unwrap(),
        "--rank",
        "2",
        "--iterate",
        "4",
        "-o",
        model_path.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let model = PcaModel::read(&model_path).unwrap();
    assert_eq!((model.clusters, model.max_rank, model.channels), (3, 2, 3));
    let sc = sidecar::read(&sidecar::sidecar_path(&model_path)).unwrap();
    assert_eq!((sc.kind.as_str(), sc.basis, sc.albedo_applied), ("pca-model", Some(Basis::Sh { order: 3 }), true));
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("model.report.json")).unwrap()).unwrap();
    let norm: f64 = x.data.iter().map(|&v| (v as f64).powi(2)).sum();
    let relative = squared_difference(&x, &model.reconstruct_dense()) / norm;
    let reported = report["relative_squared_error"].as_f64().unwrap();
    assert!((reported - relative).abs() <= 1e-9 + 1e-6 * relative, "{reported} vs {relative}");
    assert_eq!(report["per_cluster"].as_array().unwrap().len(), 3);
    assert_eq!(report["storage_bytes"].as_u64().unwrap() as usize, model.storage_bytes());
}

#[test]
fn bad_inputs_exit_2_with_a_message_and_no_output() {
    let dir = scratch("bad");
    let (x, labels) = subspace_union(2, 6, 1, 4, 0.1, &mut Gauss::new(2));
    let (input, _) = write_input(&dir, &x, &labels);
    let short = dir.join("short.npy");
    npy::write_array(&short, &NpyArray { shape: vec![5], data: vec![0i32; 5] }).unwrap();
    let model = dir.join("model.npz");
    let (i, s, m) = (input.to_str().unwrap(), short.to_str().unwrap(), model.to_str().unwrap());
    for (args, needle) in [
        (vec![i, "--mode", "cpca", "--labels", s, "--rank", "1", "-o", m], "5 labels"),
        (vec![i, "--mode", "cpca", "--rank", "1", "-o", m], "--labels: clustered PCA needs labels"),
        (vec![i, "--mode", "pca", "--rank", "1", "--energy", "0.9", "-o", m], "cannot be used with"),
        (vec![i, "--mode", "pca", "-o", m], "--rank"),
        (vec![i, "--mode", "pca", "--energy", "2", "-o", m], "energy"),
    ] {
        let out = pca_fit(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!model.exists());
    }
    let mut nan = x.clone();
    nan.row_mut(4)[1] = f32::NAN;
    let (input, _) = write_input(&dir, &nan, &labels);
    let out = pca_fit(&[input.to_str().unwrap(), "--mode", "svd", "--rank", "1", "-o", m]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2));
    assert!(err.starts_with("pca-fit: error:") && err.contains("T.npy") && err.contains("row 4"), "{err}");
    assert!(!model.exists());
}

#[test]
fn help_documents_every_flag() {
    let out = Command::new(env!("CARGO_BIN_EXE_pca-fit")).arg("--help").output().unwrap();
    let help = String::from_utf8_lossy(&out.stdout);
    for flag in [
        "--mode",
        "--labels",
        "--rank",
        "--energy",
        "--iterate",
        "--tol",
        "--seed",
        "--threads",
        "--quiet",
        "--output",
        "--version",
    ] {
        assert!(help.contains(flag), "--help lacks {flag}");
    }
}

#[test]
fn rank_zero_is_refused_not_written_as_a_mean_only_model() {
    let dir = scratch("rank0");
    let (x, labels) = subspace_union(3, 30, 2, 9, 0.05, &mut Gauss::new(3));
    let (input, _) = write_input(&dir, &x, &labels);
    let model_path = dir.join("model.npz");
    for mode in ["svd", "pca"] {
        let out =
            pca_fit(&[input.to_str().unwrap(), "--mode", mode, "--rank", "0", "-o", model_path.to_str().unwrap()]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{mode}: {stderr}");
        assert!(stderr.contains("--rank") && stderr.contains("rank 0 keeps no basis vector"), "{mode}: {stderr}");
        assert!(!model_path.exists() && !sidecar::sidecar_path(&model_path).exists(), "{mode}: wrote output");
    }
}
