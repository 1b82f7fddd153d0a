//! Haar-wavelet transport: all-frequency relighting by a sparse × sparse product (Ng,
//! Ramamoorthi and Hanrahan 2003, §4–5).
//!
//! The model is a `haar:R` CSR matrix from `wavelet-encode` ([`formats::schema::wavelet`]:
//! each `cube:R` transport row in the orthonormal per-face Haar basis, only its significant
//! coefficients kept). Per frame the lighting arrives in the same basis ([`crate::lighting`]:
//! cube filter, then the Haar transform); the model keeps its K highest-ranked terms
//! ([`select_terms`], the "non-linear wavelet lighting approximation" of §5) and walks only
//! those K columns of the transport ([`ColumnBlocks`]: row blocks stored by columns, parallel
//! over blocks, f64 accumulation), so a frame costs Σⱼ nnz(T̂·ⱼ) over the kept terms, not
//! nnz(T̂).
//!
//! The terms are ranked by ‖Lⱼ‖ (magnitude), by ‖Lⱼ‖ times the support's solid angle (area)
//! or by ‖Lⱼ‖·‖T̂·ⱼ‖ (transport: the Cauchy–Schwarz bound on the term's contribution to the
//! image, Ng 2003's transport-weighted choice); with every term kept the product is T·L
//! exactly (Parseval), which the tests pin against the dense model.
//!
//! - [`terms`]: the ranking and choice of the K terms ([`TermRanking`], [`SparseLighting`]);
//! - [`blocks`]: the blocked-CSC layout and its product ([`ColumnBlocks`]).

pub mod blocks;
pub mod terms;

pub use blocks::ColumnBlocks;
pub use terms::{select_terms, SparseLighting, TermRanking};

use crate::error::{ModelError, Result};
use crate::layout::{ModelKind, ModelLayout, TransportModel};
use crate::lighting::Lighting;
use formats::basis::Basis;
use formats::npz::CsrMatrix;

/// How a frame's lighting terms are ranked (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TermRule {
    Magnitude,
    Area,
    Transport,
}

/// Which lighting terms each frame relights with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LightingTerms {
    /// K; `None` keeps every non-zero term (the exact product).
    pub count: Option<usize>,
    pub rule: TermRule,
}

impl LightingTerms {
    /// Every non-zero lighting term.
    pub const ALL: LightingTerms = LightingTerms { count: None, rule: TermRule::Magnitude };
}

/// A `haar:R` transport laid out for sparse lighting, with its per-frame term selection.
pub struct WaveletTransport {
    layout: ModelLayout,
    blocks: ColumnBlocks,
    terms: LightingTerms,
    ranking: TermRanking,
}

impl WaveletTransport {
    /// Checks the basis (`haar:R`) and the matrix's shape against the layout, lays the CSR
    /// rows out by column blocks, and prepares the ranking (the transport rule needs the
    /// column norms of this matrix).
    pub fn new(layout: ModelLayout, csr: &CsrMatrix, terms: LightingTerms) -> Result<WaveletTransport> {
        ModelKind::WaveletTransport.check_basis(layout.basis)?;
        let Basis::Haar { resolution } = layout.basis else { unreachable!("checked above") };
        layout.check_shape(csr.rows, csr.cols)?;
        if terms.count == Some(0) {
            return Err(ModelError::Terms(0));
        }
        let blocks = ColumnBlocks::from_csr(csr, layout.channels)?;
        let ranking = match terms.rule {
            TermRule::Magnitude => TermRanking::Magnitude,
            TermRule::Area => TermRanking::area(resolution),
            TermRule::Transport => TermRanking::Transport(blocks.column_norms()),
        };
        Ok(WaveletTransport { layout, blocks, terms, ranking })
    }

    /// Stored (kept) transport coefficients.
    pub fn nnz(&self) -> usize {
        self.blocks.nnz()
    }

    /// [`TransportModel::synthesize`] with `count` lighting terms (`None`: every non-zero
    /// one) instead of the model's own K, ranked by the model's rule: a viewer changes K per
    /// frame without laying the matrix out again.
    pub fn synthesize_terms(&self, lighting: &Lighting, count: Option<usize>, out: &mut [[f32; 3]]) {
        assert_eq!(lighting.basis(), self.layout.basis, "lighting and model bases differ");
        let kept = select_terms(lighting, count.unwrap_or(usize::MAX), &self.ranking)
            .expect("ranking weights sized for this basis in new");
        self.blocks.relight(&kept, out).expect("one output slot per model output, terms within the columns");
    }
}

impl TransportModel for WaveletTransport {
    fn layout(&self) -> &ModelLayout {
        &self.layout
    }

    fn synthesize(&self, lighting: &Lighting, out: &mut [[f32; 3]]) {
        self.synthesize_terms(lighting, self.terms.count, out)
    }

    fn describe(&self) -> String {
        let terms = match self.terms.count {
            Some(k) => format!("K = {k} lighting terms by {}", self.ranking.name()),
            None => "all lighting terms".into(),
        };
        format!(
            "wavelet {} × {} ({}, {} channel(s)), {} stored ({:.1}/row), {terms}, blocked-CSC sparse × sparse product",
            self.layout.matrix_rows(),
            self.layout.basis.len(),
            self.layout.basis,
            self.layout.channels,
            self.nnz(),
            self.nnz() as f64 / self.layout.matrix_rows().max(1) as f64,
        )
    }
}
