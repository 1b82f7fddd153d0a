//! Expands a pca-fit model back into the dense transport matrix it stands for, so that any
//! consumer of dense transport (`relight T.npy`) can show what the compression costs:
//!
//!     cargo run --release -p pca-fit --example reconstruct -- MODEL.npz -o T_hat.npy
//!
//! T_hat.npy is float32 rows × columns (`PcaModel::reconstruct_dense`, accumulated in f64);
//! its sidecar is the model's (the fitted input's basis, rows, channels, albedo and scene)
//! with kind "transport". Relighting it gives the image `relight MODEL.npz` gives, to the
//! 1e-5 relative the model-relight equivalence test checks.

use anyhow::{bail, Context, Result};
use formats::npy;
use formats::sidecar::{self, Sidecar, SidecarKind};
use pca_fit::PcaModel;
use std::path::PathBuf;

fn main() {
    if let Err(e) = run() {
        eprintln!("reconstruct: error: {e:#}");
        std::process::exit(2);
    }
}

fn run() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (model_path, output) = match args.as_slice() {
        [m, o, out] if o == "-o" => (PathBuf::from(m), PathBuf::from(out)),
        _ => bail!("usage: reconstruct MODEL.npz -o OUT.npy"),
    };
    let model = PcaModel::read(&model_path)?;
    let model_sidecar = sidecar::read(&sidecar::sidecar_path(&model_path)).context("reading the model's sidecar")?;
    if model_sidecar.kind != "pca-model" {
        bail!("{}: sidecar kind is '{}', expected 'pca-model'", model_path.display(), model_sidecar.kind);
    }
    let dense = model.reconstruct_dense();
    let mut parameters = serde_json::Map::new();
    parameters.insert("reconstructed_from".into(), serde_json::json!(model_path));
    let sc = Sidecar {
        kind: SidecarKind::Transport,
        shape: Some([dense.rows, dense.cols]),
        parameters,
        statistics: Default::default(),
        command: std::env::args().collect(),
        created_by: format!("pca-fit {} (example reconstruct)", env!("CARGO_PKG_VERSION")),
        ..model_sidecar
    };
    // Sidecar first: a make target on OUT.npy is complete only when both exist.
    sidecar::write(&sidecar::sidecar_path(&output), &sc)?;
    npy::write_matrix(&output, &dense)?;
    Ok(())
}
