//! What every environment-lit model shares, whatever its kind: the kind itself, read from the
//! sidecar ([`ModelKind`]); what the rows mean — basis, vertices or pixels, channels, albedo
//! ([`ModelLayout`]); and the per-frame kernel every kind implements ([`TransportModel`]).
//! Applying albedo and building the image is done once, outside the models.

use crate::error::{ModelError, Result};
use crate::lighting::Lighting;
use formats::basis::Basis;
use formats::scene::Scene;
use formats::sidecar::{RowMeaning, SceneRef, Sidecar, SidecarKind};
/// The model kinds relight can synthesise, by the sidecar's `kind`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ModelKind {
    /// `kind: "transport"`: a dense float32 `.npy`, rows × basis coefficients (any basis).
    DenseTransport,
    /// `kind: "wavelet-transport"`: a CSR `.npz` (scipy layout) in `haar:R`, from
    /// `wavelet-encode`.
    WaveletTransport,
    /// `kind: "pca-model"`: a `pca-fit` `.npz` (svd, pca or cpca) in its input's basis.
    PcaModel,
    /// `kind: "dtit"`: a `dtit-build` `.npz`, relit by punctual lights ([`crate::dtit`]), not by
    /// an environment map; it has no [`crate::Model`] variant.
    Dtit,
}

impl ModelKind {
    /// The `kind` strings accepted, for error messages.
    pub const SUPPORTED: &'static str = "transport, wavelet-transport, pca-model, dtit";

    /// The model's kind, checked against the basis its sidecar records.
    pub fn from_sidecar(sidecar: &Sidecar) -> Result<ModelKind> {
        let kind = match sidecar.kind {
            SidecarKind::Transport => ModelKind::DenseTransport,
            SidecarKind::WaveletTransport => ModelKind::WaveletTransport,
            SidecarKind::PcaModel => ModelKind::PcaModel,
            SidecarKind::Dtit => ModelKind::Dtit,
            other => return Err(ModelError::UnsupportedKind { kind: other, supported: ModelKind::SUPPORTED }),
        };
        if let Some(basis) = sidecar.basis {
            kind.check_basis(basis)?;
        }
        Ok(kind)
    }

    /// The sidecar kind of this model's files.
    pub fn sidecar_kind(self) -> SidecarKind {
        match self {
            ModelKind::DenseTransport => SidecarKind::Transport,
            ModelKind::WaveletTransport => SidecarKind::WaveletTransport,
            ModelKind::PcaModel => SidecarKind::PcaModel,
            ModelKind::Dtit => SidecarKind::Dtit,
        }
    }

    /// The sidecar's `kind` string.
    pub fn name(self) -> &'static str {
        self.sidecar_kind().as_str()
    }

    /// Wavelet models are `haar:R` by construction (the sparse lighting is Haar); dense and
    /// PCA models hold whatever basis their rows were computed in.
    pub fn check_basis(self, basis: Basis) -> Result<()> {
        match (self, basis) {
            (ModelKind::WaveletTransport, Basis::Haar { .. }) => Ok(()),
            (ModelKind::WaveletTransport, _) => {
                Err(ModelError::KindBasis { kind: self.name(), basis, expected: "haar:R" })
            }
            _ => Ok(()),
        }
    }
}

/// What a model's rows mean, independent of how the model stores them.
///
/// Row `output·channels + c` is colour channel c of `output`; with one channel the row serves
/// all three colour channels (grey or albedo-separable transport).
#[derive(Clone, Debug, PartialEq)]
pub struct ModelLayout {
    pub basis: Basis,
    pub rows: RowMeaning,
    /// 1 or 3.
    pub channels: usize,
    /// `false`: rows exclude albedo and relight multiplies each output by its albedo.
    pub albedo_applied: bool,
    /// The scene the model was computed from (needed for vertex rows).
    pub scene: Option<SceneRef>,
}

impl ModelLayout {
    /// Reads and checks the fields relighting needs from a model sidecar.
    pub fn from_sidecar(sidecar: &Sidecar) -> Result<ModelLayout> {
        let basis = sidecar.basis.ok_or(ModelError::MissingField("basis"))?;
        basis.validate()?;
        let rows = sidecar.rows.clone().ok_or(ModelError::MissingField("rows"))?;
        if let RowMeaning::GatherSamples { .. } = rows {
            return Err(ModelError::UnsupportedRows("gather samples"));
        }
        if sidecar.channels != 1 && sidecar.channels != 3 {
            return Err(ModelError::Channels(sidecar.channels));
        }
        let layout = ModelLayout {
            basis,
            rows,
            channels: sidecar.channels,
            albedo_applied: sidecar.albedo_applied,
            scene: sidecar.scene.clone(),
        };
        if let Some(found) = sidecar.shape {
            let expected = [layout.matrix_rows(), layout.basis.len()];
            if found != expected {
                return Err(ModelError::SidecarShape { found, expected });
            }
        }
        Ok(layout)
    }

    /// Number of outputs (vertices or pixels).
    pub fn outputs(&self) -> usize {
        self.rows.outputs()
    }

    /// Number of matrix rows: outputs × channels.
    pub fn matrix_rows(&self) -> usize {
        self.outputs() * self.channels
    }

    /// Checks that `scene` is the one vertex rows were computed from: the same content hash as
    /// the sidecar records, and one vertex per output.
    pub fn check_scene(&self, scene: &Scene) -> Result<()> {
        let recorded = self.scene.as_ref().ok_or(ModelError::NoSceneRef)?;
        if scene.content_hash != recorded.content_hash {
            return Err(ModelError::SceneMismatch {
                found: scene.content_hash.clone(),
                expected: recorded.content_hash.clone(),
                recorded: recorded.path.display().to_string(),
            });
        }
        if scene.positions.len() != self.outputs() {
            return Err(ModelError::VertexCount { model: self.outputs(), scene: scene.positions.len() });
        }
        Ok(())
    }

    /// Checks a stored matrix's shape against the layout.
    pub fn check_shape(&self, rows: usize, cols: usize) -> Result<()> {
        if rows == self.matrix_rows() && cols == self.basis.len() {
            return Ok(());
        }
        Err(ModelError::ShapeMismatch {
            found_rows: rows,
            found_cols: cols,
            expected_rows: self.matrix_rows(),
            expected_cols: self.basis.len(),
            outputs: self.outputs(),
            channels: self.channels,
            basis: self.basis,
        })
    }
}

/// A model that synthesises outputs from lighting in its basis.
pub trait TransportModel: Send + Sync {
    fn layout(&self) -> &ModelLayout;

    /// Writes each output's radiance, before albedo (`out.len()` = outputs): colour channel c
    /// is the output's channel-c row (its only row when `channels` = 1) against channel c of
    /// the lighting. Parallel over outputs (rayon, in the current thread pool); the result
    /// must not depend on the thread count.
    fn synthesize(&self, lighting: &Lighting, out: &mut [[f32; 3]]);

    /// One line saying what runs (kind, size, kernel), for the log and the timings.
    fn describe(&self) -> String;
}
