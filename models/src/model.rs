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
