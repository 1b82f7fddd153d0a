//! Transport models: what turns a lighting vector into one RGB radiance per output.
//!
//! Every environment-lit model kind is a module of its own implementing
//! [`TransportModel`], and a variant of [`Model`], the type a relighter loads and drives: the
//! dense matrix ([`crate::dense`]), Haar-wavelet transport ([`crate::wavelet`], Ng et al. 2003)
//! and (clustered) PCA models ([`crate::pca`], Sloan et al. 2003). The sidecar's `kind` says
//! which ([`ModelKind`]); what the rows mean is [`crate::layout`]'s. DTIT models
//! ([`crate::dtit`]) are lit by punctual lights and have no [`Model`] variant.

use crate::dense::DenseTransport;
use crate::layout::{ModelKind, ModelLayout, TransportModel};
use crate::lighting::Lighting;
use crate::pca::PcaTransport;
use crate::wavelet::WaveletTransport;

/// Every model kind relight can load.
pub enum Model {
    Dense(DenseTransport),
    Wavelet(WaveletTransport),
    Pca(PcaTransport),
}

impl Model {
    fn inner(&self) -> &dyn TransportModel {
        match self {
            Model::Dense(m) => m,
            Model::Wavelet(m) => m,
            Model::Pca(m) => m,
        }
    }

    /// Every output's transfer vector, `outputs × 3 × basis.len()` floats (output by output,
    /// channel-major), read through the model's own synthesis: lighting coefficient j = 1
    /// alone gives column j of every output. Exact for every kind (the synthesis is linear),
    /// so that a dense or a CPCA model exports the numbers it relights with (the glTF of
    /// `formats::scene::gltf_export`).
    pub fn transfer_vectors(&self) -> Vec<f32> {
        let basis = self.layout().basis;
        let (outputs, coefficients) = (self.layout().outputs(), basis.len());
        let mut transfer = vec![0.0f32; outputs * 3 * coefficients];
        let mut out = vec![[0.0f32; 3]; outputs];
        for j in 0..coefficients {
            let mut unit = vec![0.0f32; coefficients];
            unit[j] = 1.0;
            self.synthesize(&Lighting::from_channels(basis, [unit.clone(), unit.clone(), unit]), &mut out);
            for (o, radiance) in out.iter().enumerate() {
                for c in 0..3 {
                    transfer[(o * 3 + c) * coefficients + j] = radiance[c];
                }
            }
        }
        transfer
    }

    pub fn kind(&self) -> ModelKind {
        match self {
            Model::Dense(_) => ModelKind::DenseTransport,
            Model::Wavelet(_) => ModelKind::WaveletTransport,
            Model::Pca(_) => ModelKind::PcaModel,
        }
    }
}

impl TransportModel for Model {
    fn layout(&self) -> &ModelLayout {
        self.inner().layout()
    }
    fn synthesize(&self, lighting: &Lighting, out: &mut [[f32; 3]]) {
        self.inner().synthesize(lighting, out)
    }
    fn describe(&self) -> String {
        self.inner().describe()
    }
}
