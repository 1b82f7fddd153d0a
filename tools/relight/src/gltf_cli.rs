//! `relight --export-gltf OUT.gltf`: a vertex-row SH model's per-vertex transfer as custom
//! glTF vertex attributes (`_PRT_SH_n`, [`formats::scene::gltf_export`]; `docs/engines.md`),
//! for engines and for relume-view. Refused, before any work, for other rows or bases.

use crate::{Args, ModelLayout};
use anyhow::Result;
use formats::basis::Basis;
use formats::scene::gltf_export::{prt_gltf, PrtMesh};
use formats::scene::Scene;
use formats::sidecar::RowMeaning;
use models::Model;

/// The flag applies: vertex rows in an SH basis.
pub fn check(args: &Args, layout: &ModelLayout) -> Result<()> {
    if args.export_gltf.is_none() {
        return Ok(());
    }
    match (&layout.rows, layout.basis) {
        (RowMeaning::Vertices { .. }, Basis::Sh { .. }) => Ok(()),
        _ => anyhow::bail!(
            "--export-gltf: model {} has {} rows in basis {}; the glTF carries per-vertex SH transfer \
             (vertex rows, basis sh:L)",
            args.model.display(),
            if matches!(layout.rows, RowMeaning::Vertices { .. }) { "vertex" } else { "pixel" },
            layout.basis
        ),
    }
}

/// The glTF text of the model on its scene (camera `camera`).
pub fn gltf_text(model: &Model, layout: &ModelLayout, scene: &Scene, camera: usize) -> Result<String> {
    let Basis::Sh { order } = layout.basis else { unreachable!("checked by check") };
    let transfer = model.transfer_vectors();
    Ok(prt_gltf(&PrtMesh {
        positions: &scene.positions,
        normals: &scene.normals,
        albedo: &scene.albedo,
        triangles: &scene.triangles,
        camera: scene.cameras.get(camera),
        order,
        channels: 3,
        transfer: &transfer,
        albedo_applied: layout.albedo_applied,
    })?)
}
