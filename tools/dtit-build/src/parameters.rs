//! What a DTIT model's sidecar records: the precompute's request (`parameters`) and what it
//! cost (`statistics`).

use crate::build::{BuildOptions, BuildStatistics};
use crate::gathers::FootprintRegion;
use crate::strata::StrataOrder;
use crate::transfer_pick::TransferPick;
use formats::sparse::KeepRule;
use models::dtit::StoredGathers;
use serde::Serialize;

/// The sidecar's `parameters` of a DTIT model (serialised with sorted keys).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Parameters {
    pub gathers: usize,
    pub gather_square_side: usize,
    pub gather_order: &'static str,
    pub gather_area: f64,
    pub bounces: usize,
    /// `{"top": K}` or `{"energy": F}`.
    pub keep: KeepRule,
    pub column_basis: &'static str,
    pub kernel: &'static str,
    pub pixel_samples: usize,
    pub transfer_samples: usize,
    /// How the transfer samples are picked, `"random"` ([`crate::transfer_pick`], the
    /// default); absent for the first T, as in every sidecar written before the choice existed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub transfer_pick: Option<&'static str>,
    /// Footprint points per gather (16 by default; absent for 1, as in every sidecar written
    /// before footprints existed).
    #[serde(skip_serializing_if = "is_one")]
    pub gather_footprint: usize,
    /// The area line's triangle order, `"connected"` ([`crate::strata`], the default); absent
    /// for the scene order, as in every sidecar written before the choice existed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gather_strata: Option<&'static str>,
    /// Where the footprint points lie, `"seen"` ([`crate::gathers::FootprintRegion`], the
    /// default); absent for the whole stratum, as in every sidecar written before the choice.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub footprint_region: Option<&'static str>,
    pub seed: u64,
}

fn is_one(n: &usize) -> bool {
    *n == 1
}

impl Parameters {
    /// The parameters of a build by `options` whose gathers are `gathers` (the same in every
    /// shard of the build).
    pub fn new(options: &BuildOptions, gathers: &StoredGathers) -> Parameters {
        Parameters {
            gathers: options.gathers,
            gather_square_side: gathers.side,
            gather_order: "k-d tree over (position, normal·extent/4), Morton layout on the square",
            gather_area: gathers.area,
            bounces: options.bounces,
            keep: options.keep,
            column_basis: "orthonormal non-standard Haar over the gather square (formats::haar)",
            kernel: "point-to-disk form factor A cos cos' / (pi r^2 + A), visibility by one segment",
            pixel_samples: options.pixel_samples,
            transfer_samples: options.transfer_samples,
            transfer_pick: (options.transfer_pick != TransferPick::First).then(|| options.transfer_pick.name()),
            gather_footprint: options.footprint,
            footprint_region: (options.footprint > 1 && options.footprint_region != FootprintRegion::Stratum)
                .then(|| options.footprint_region.name()),
            gather_strata: (options.strata != StrataOrder::SceneOrder).then(|| options.strata.name()),
            seed: options.seed,
        }
    }
}

/// The sidecar's `statistics` of a DTIT model.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Statistics {
    pub seconds: f64,
    pub threads: usize,
    pub rays: u64,
    pub view_samples: usize,
    pub view_samples_hit: usize,
    pub gather_and_view_seconds: f64,
    pub final_gather_seconds: f64,
    pub bounce_seconds: f64,
    pub final_gather_nnz: usize,
    pub bounce_nnz: usize,
    /// Entries of the dense matrices the compressed ones stand for.
    pub dense_entries: usize,
}

impl Statistics {
    pub fn new(stats: &BuildStatistics, options: &BuildOptions, seconds: f64, threads: usize) -> Statistics {
        let pixels = options.width * options.height;
        Statistics {
            seconds,
            threads,
            rays: stats.rays,
            view_samples: stats.view_samples,
            view_samples_hit: stats.view_samples_hit,
            gather_and_view_seconds: stats.gather_seconds,
            final_gather_seconds: stats.final_gather_seconds,
            bounce_seconds: stats.bounce_seconds,
            final_gather_nnz: stats.final_gather_nnz,
            bounce_nnz: stats.bounce_nnz,
            dense_entries: pixels * options.gathers + if options.bounces > 1 { options.gathers.pow(2) } else { 0 },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keep_rules_are_recorded_by_name() {
        assert_eq!(serde_json::to_value(KeepRule::Top(8)).unwrap(), serde_json::json!({"top": 8}));
        assert_eq!(serde_json::to_value(KeepRule::Energy(0.9)).unwrap(), serde_json::json!({"energy": 0.9}));
    }
}
