//! The `wavelet-encode` binary: files in, files out, exit codes, and no partial output on
//! bad input.

mod common;
use formats::basis::Basis;
use formats::npy::{DenseMatrix, NpyArray};
use formats::sidecar::{self, RowMeaning, Sidecar, SidecarKind};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

const BIN: &str = env!("CARGO_BIN_EXE_wavelet-encode");

fn scratch_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("wavelet-encode-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn transport_sidecar(basis: Basis, m: &DenseMatrix) -> Sidecar {
    Sidecar {
        kind: SidecarKind::Transport,
        basis: Some(basis),
        rows: Some(RowMeaning::Vertices { count: m.rows / 3 }),
        channels: 3,
        albedo_applied: false,
        scene: None,
        shape: Some([m.rows, m.cols]),
        parameters: Default::default(),
        statistics: Default::default(),
        shard: None,
        command: vec!["test".into()],
        created_by: "test".into(),
    }
}

fn write_transport(dir: &Path, basis: Basis, m: &DenseMatrix) -> PathBuf {
    let path = dir.join("T.npy");
    formats::npy::write_matrix(&path, m).unwrap();
    sidecar::write(&sidecar::sidecar_path(&path), &transport_sidecar(basis, m)).unwrap();
    path
}

#[test]
fn encodes_a_file_into_a_csr_archive_with_its_sidecar() {
    let dir = scratch_dir("file");
    let r = 4;
    let m = common::transport_rows(12, r, 1);
    let input = write_transport(&dir, Basis::Cube { resolution: r }, &m);
    let out = dir.join("T.npz");
    let status = Command::new(BIN)
        .args([
            input.to_str().unwrap(),
            "--keep-energy",
            "0.99",
            "--weight",
            "area",
            "--quantize",
            "10",
            "--quiet",
            "-o",
        ])
        .arg(&out)
        .status()
        .unwrap();
    assert!(status.success());
    let csr = formats::npz::read_csr(&out).unwrap();
    assert_eq!((csr.rows, csr.cols), (12, 6 * r * r));
    let side = sidecar::read(&sidecar::sidecar_path(&out)).unwrap();
    assert_eq!(side.kind, "wavelet-transport");
    assert_eq!(side.basis, Some(Basis::Haar { resolution: r }));
    assert_eq!((side.channels, side.rows.clone()), (3, Some(RowMeaning::Vertices { count: 4 })));
    assert_eq!(side.statistics["nnz"], csr.nnz());
    assert!(side.statistics["kept_energy_fraction"].as_f64().unwrap() >= 0.99);
    assert_eq!(side.parameters["quantization"]["bits"], 10);
}

#[test]
fn streams_stdin_without_a_sidecar() {
    let dir = scratch_dir("stdin");
    let r = 4;
    let m = common::transport_rows(5, r, 2);
    let input = write_transport(&dir, Basis::Cube { resolution: r }, &m);
    let bytes = std::fs::read(&input).unwrap();
    let out = dir.join("T.npz");
    let mut child = Command::new(BIN)
        .args(["-", "--keep-top", "10", "-o"])
        .arg(&out)
        .stdin(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child.stdin.take().unwrap().write_all(&bytes).unwrap();
    let output = child.wait_with_output().unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    assert!(String::from_utf8_lossy(&output.stderr).contains("no sidecar"));
    let csr = formats::npz::read_csr(&out).unwrap();
    assert_eq!(csr.nnz(), 5 * 10);
    let side = sidecar::read(&sidecar::sidecar_path(&out)).unwrap();
    assert_eq!(side.rows, None);
    assert!(side.parameters.contains_key("unknown"));
}

fn assert_fails_cleanly(args: &[&str], out: &Path, expect: &[&str]) {
    let output = Command::new(BIN).args(args).arg("-o").arg(out).output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(2), "{stderr}");
    assert!(stderr.lines().any(|l| l.starts_with("wavelet-encode: error: ")), "{stderr}");
    for e in expect {
        assert!(stderr.contains(e), "{stderr} should mention {e}");
    }
    assert!(!out.exists() && !sidecar::sidecar_path(out).exists(), "no partial output");
}

#[test]
fn refuses_another_basis_non_finite_values_and_bad_parameters() {
    let dir = scratch_dir("bad");
    let out = dir.join("T.npz");
    let m = common::transport_rows(3, 4, 3);
    let sh = write_transport(&dir, Basis::Sh { order: 1 }, &DenseMatrix { rows: 3, cols: 1, data: vec![1.0; 3] });
    assert_fails_cleanly(&[sh.to_str().unwrap(), "--keep-top", "3"], &out, &["T.npy", "basis sh:1"]);

    let mut nan = m.clone();
    nan.data[7] = f32::INFINITY;
    let bad = write_transport(&dir, Basis::Cube { resolution: 4 }, &nan);
    assert_fails_cleanly(
        &[bad.to_str().unwrap(), "--keep-top", "3"],
        &out,
        &["T.npy", "non-finite", "row 0, column 7"],
    );

    let good = write_transport(&dir, Basis::Cube { resolution: 4 }, &m);
    assert_fails_cleanly(&[good.to_str().unwrap(), "--keep-energy", "1.5"], &out, &["--keep-energy"]);
    assert_fails_cleanly(&[good.to_str().unwrap(), "--keep-top", "3", "--quantize", "4"], &out, &["6..=16"]);
    assert_fails_cleanly(&[good.to_str().unwrap(), "--keep-top", "3", "--weight", "lighting"], &out, &["--lighting"]);
}

#[test]
fn projects_an_environment_map_to_haar_coefficients() {
    let dir = scratch_dir("env");
    // A constant lat-long map of radiance (1, 2, 3): each cube face is constant, so each
    // face's scaling coefficient is R·L (Σ over R² texels of L/R) and every detail is 0.
    let (w, h) = (64, 32);
    let mut image = formats::image::RgbImage::new(w, h);
    for y in 0..h {
        for x in 0..w {
            image.set(x, y, [1.0, 2.0, 3.0]);
        }
    }
    let env = dir.join("env.exr");
    formats::image::write_exr(&env, &image).unwrap();
    let out = dir.join("L.npy");
    let status =
        Command::new(BIN).args(["--env", env.to_str().unwrap(), "--basis", "cube:8", "-o"]).arg(&out).status().unwrap();
    assert!(status.success());
    let l: NpyArray<f32> = formats::npy::read_array(&out).unwrap();
    assert_eq!(l.shape, [6 * 64, 3]);
    for (j, v) in l.data.chunks(3).enumerate() {
        let expected = if j % 64 == 0 { [8.0, 16.0, 24.0] } else { [0.0; 3] };
        for c in 0..3 {
            assert!((v[c] - expected[c]).abs() < 1e-3, "coefficient {j}: {v:?}");
        }
    }
    let side = sidecar::read(&sidecar::sidecar_path(&out)).unwrap();
    assert_eq!((side.kind.as_str(), side.basis), ("lighting", Some(Basis::Haar { resolution: 8 })));
}

#[test]
fn help_documents_every_flag() {
    let output = Command::new(BIN).arg("--help").output().unwrap();
    let help = String::from_utf8_lossy(&output.stdout);
    for flag in [
        "--keep-top",
        "--keep-energy",
        "--threshold",
        "--weight",
        "--quantize",
        "--env",
        "--basis",
        "--sidecar",
        "--seed",
        "--threads",
        "--quiet",
        "--version",
    ] {
        assert!(help.contains(flag), "--help lacks {flag}");
    }
}
