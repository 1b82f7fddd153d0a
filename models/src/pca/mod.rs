//! (Clustered) PCA models from `pca-fit`: relighting straight from the compressed form (Sloan,
//! Hall, Hart and Snyder 2003, §4).
//!
//! A row x of cluster k is stored as μ_k + Σ_j c_j b_kj, so x·L = μ_k·L + Σ_j c_j (b_kj·L).
//! Per frame the lighting (in the model's basis, cube:R or sh:L, as for the dense transport it
//! was fitted to) is projected once onto every cluster mean and basis vector
//! ([`PcaModel::project_lighting`], K·(R+1)·d multiply-adds per colour channel); then each row
//! costs R multiply-adds ([`PcaModel::relight_into`]), whatever the number d of lighting
//! coefficients. Global SVD and PCA models are the one-cluster case.
//!
//! - [`model`]: [`PcaModel`], its file ([`formats::schema::pca`]) and reconstruction;
//! - [`relight`]: the per-frame kernel ([`ProjectedLighting`]).

pub mod model;
pub mod relight;

pub use model::{ClusterError, Mode, PcaArchive, PcaModel};
pub use relight::ProjectedLighting;

use crate::error::{ModelError, Result};
use crate::layout::{ModelLayout, TransportModel};
use crate::lighting::Lighting;

/// A PCA / CPCA model with its layout.
pub struct PcaTransport {
    layout: ModelLayout,
    model: PcaModel,
}

impl PcaTransport {
    /// Checks the model's rows, columns and channels against the layout.
    pub fn new(layout: ModelLayout, model: PcaModel) -> Result<PcaTransport> {
        layout.check_shape(model.rows, model.cols)?;
        if model.channels != layout.channels {
            return Err(ModelError::ChannelsMismatch { model: model.channels, sidecar: layout.channels });
        }
        Ok(PcaTransport { layout, model })
    }

    pub fn model(&self) -> &PcaModel {
        &self.model
    }
}

impl TransportModel for PcaTransport {
    fn layout(&self) -> &ModelLayout {
        &self.layout
    }

    fn synthesize(&self, lighting: &Lighting, out: &mut [[f32; 3]]) {
        assert_eq!(lighting.basis(), self.layout.basis, "lighting and model bases differ");
        let projected = self.model.project_lighting(lighting).expect("lighting sized for the model's basis");
        self.model.relight_into(&projected, out).expect("one output slot per model output");
    }

    fn describe(&self) -> String {
        let m = &self.model;
        format!(
            "{} model {} × {} ({}, {} channel(s)), {} cluster(s) × up to {} components: \
             lighting projected onto {} vectors, then ≤ {} multiply-adds per row",
            m.mode.name(),
            m.rows,
            m.cols,
            self.layout.basis,
            m.channels,
            m.clusters,
            m.max_rank,
            m.clusters * (m.max_rank + 1),
            m.max_rank,
        )
    }
}
