//! The choice of the K relit terms of `haar:R` lighting (Ng, Ramamoorthi,
//! Hanrahan 2003, §5: "non-linear wavelet lighting approximation").
//!
//! Relighting is B = Σⱼ Tⱼ Lⱼ over the K kept lighting coefficients j. Which K to keep:
//! - [`TermRanking::Magnitude`]: the K largest ‖Lⱼ‖ (RGB Euclidean norm) — the best K-term
//!   approximation of the lighting itself in L2;
//! - [`TermRanking::Area`]: ‖Lⱼ‖·Aⱼ, Aⱼ the solid angle of the coefficient's support
//!   ([`formats::haar::support_solid_angles`]); favours coarse terms, which matter to every
//!   pixel, over small bright details;
//! - [`TermRanking::Transport`]: ‖Lⱼ‖·‖T·ⱼ‖, ‖T·ⱼ‖ the L2 norm of transport column j (its
//!   energy, square-rooted): the Cauchy–Schwarz bound on term j's contribution to the image,
//!   Ng 2003's "transport-weighted" selection.
//!
//! One index set serves all three colour channels, so the product walks each column once.

use crate::error::{ModelError, Result};
use crate::lighting::Lighting;
use formats::basis::Basis;
use formats::haar::support_solid_angles;

/// How lighting terms are ranked (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub enum TermRanking {
    Magnitude,
    /// Support solid angle per coefficient.
    Area(Vec<f64>),
    /// Transport column norm per coefficient.
    Transport(Vec<f64>),
}

impl TermRanking {
    pub fn area(resolution: usize) -> TermRanking {
        TermRanking::Area(support_solid_angles(resolution))
    }
    fn weight(&self, j: usize) -> f64 {
        match self {
            TermRanking::Magnitude => 1.0,
            TermRanking::Area(w) | TermRanking::Transport(w) => w[j],
        }
    }
    pub fn name(&self) -> &'static str {
        match self {
            TermRanking::Magnitude => "magnitude",
            TermRanking::Area(_) => "area",
            TermRanking::Transport(_) => "transport",
        }
    }
}

/// The K relit lighting terms, indices ascending.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SparseLighting {
    pub indices: Vec<u32>,
    pub values: Vec<[f32; 3]>,
}

impl SparseLighting {
    pub fn len(&self) -> usize {
        self.indices.len()
    }
    pub fn is_empty(&self) -> bool {
        self.indices.is_empty()
    }
    /// The dense `haar:R` lighting (zeros where no term was kept).
    pub fn to_dense(&self, resolution: usize) -> Lighting {
        let mut channels: [Vec<f32>; 3] = std::array::from_fn(|_| vec![0.0; 6 * resolution * resolution]);
        for (&j, v) in self.indices.iter().zip(&self.values) {
            for c in 0..3 {
                channels[c][j as usize] = v[c];
            }
        }
        Lighting::from_channels(Basis::Haar { resolution }, channels)
    }
}

/// Keeps the K highest-ranked non-zero terms of `lighting` (all of them when K exceeds their
/// number). Ties go to the lower index, so the choice is deterministic.
pub fn select_terms(lighting: &Lighting, k: usize, ranking: &TermRanking) -> Result<SparseLighting> {
    if let TermRanking::Area(w) | TermRanking::Transport(w) = ranking {
        if w.len() != lighting.len() {
            return Err(ModelError::RankingWeights { weights: w.len(), coefficients: lighting.len() });
        }
    }
    let mut ranked: Vec<(f64, u32)> = lighting
        .iter_rgb()
        .enumerate()
        .filter(|(_, v)| v.iter().any(|&c| c != 0.0))
        .map(|(j, v)| {
            let norm = v.iter().map(|&c| (c as f64).powi(2)).sum::<f64>().sqrt();
            (norm * ranking.weight(j), j as u32)
        })
        .collect();
    let by_rank = |a: &(f64, u32), b: &(f64, u32)| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1));
    if k < ranked.len() {
        ranked.select_nth_unstable_by(k, by_rank);
        ranked.truncate(k);
    }
    let mut indices: Vec<u32> = ranked.into_iter().map(|(_, j)| j).collect();
    indices.sort_unstable();
    let values = indices.iter().map(|&j| lighting.rgb(j as usize)).collect();
    Ok(SparseLighting { indices, values })
}
