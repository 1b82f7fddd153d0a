//! What the sidecars of an encoding record: the request (`parameters`) and what it kept and
//! cost (`statistics`), and for a projected environment how sparse its lighting is.

use crate::encode::{EncodeConfig, EncodeStatistics};
use formats::sparse::KeepRule;
use models::Lighting;
use serde::{Serialize, Serializer};
use std::collections::BTreeMap;
use std::path::PathBuf;

/// The sidecar's `parameters` of a `wavelet-transport` matrix (serialised with sorted keys).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Parameters {
    #[serde(serialize_with = "record_keep_rule")]
    pub keep: KeepRule,
    /// How coefficients were ranked: `magnitude`, `area` or `lighting`.
    pub weight: &'static str,
    /// The environment maps of `weight: lighting`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lighting: Option<Vec<PathBuf>>,
    /// How the lighting prior was pooled (`level`, `face-level`); absent for per-coefficient.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lighting_pool: Option<&'static str>,
    /// Turns about +Y each lighting map counted at (`--lighting-rotations`); absent for 1.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lighting_rotations: Option<u32>,
    pub decomposition: &'static str,
    pub quantization: Option<Quantization>,
    /// The packed layout's members (`formats::sparse::PackedCsr`); absent for scipy's f32 CSR.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub layout: Option<&'static str>,
    /// `--noise-floor K`: coefficients below K × the row's noise level were never kept.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub noise_floor: Option<f64>,
    /// `--keep-mean N`: `keep` is the threshold that kept at most N × rows coefficients.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub keep_mean: Option<usize>,
    /// The input as given (`-` for a stream).
    pub input: PathBuf,
    pub seed: u64,
    /// What the input did not say (no sidecar): `rows`, `channels`, `albedo_applied`, `scene`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub unknown: Option<[&'static str; 4]>,
    /// The job digest of the transport shard encoded (`formats::shard`): what ties the
    /// encoded shards of one transport together, since `input` (each shard's file name) is
    /// left out of the job digest. Absent for a whole input.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub input_job: Option<String>,
}

impl Parameters {
    /// The parameters of `config`; `weight` names its ranking, `input_known` whether the input
    /// came with a sidecar.
    pub fn new(
        config: &EncodeConfig,
        weight: &'static str,
        input: PathBuf,
        seed: u64,
        input_known: bool,
    ) -> Parameters {
        Parameters {
            keep: config.rule,
            weight,
            lighting: None,
            lighting_pool: None,
            lighting_rotations: None,
            decomposition: "non-standard",
            quantization: config.quantizer.map(|q| Quantization {
                scheme: "uniform, per-row step max|c|/(2^(bits-1)-1); data stored dequantised as float32",
                bits: q.bits(),
                scale: None,
                max_abs_error: "step/2 per value",
            }),
            layout: None,
            noise_floor: None,
            keep_mean: None,
            input,
            seed,
            unknown: (!input_known).then_some(["rows", "channels", "albedo_applied", "scene"]),
            input_job: None,
        }
    }
}

/// The sidecar's `parameters` of an environment's `haar:R` lighting coefficients.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LightingParameters {
    /// The lat-long map projected.
    pub env: PathBuf,
}

/// How kept values were quantised.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Quantization {
    pub scheme: &'static str,
    /// `level` or `face-level` (`--quantize-scale`): one step per row and group; absent for
    /// one step per row.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scale: Option<&'static str>,
    pub bits: u32,
    pub max_abs_error: &'static str,
}

/// `{"rule": "top", "n": N}`, `{"rule": "energy", "fraction": F}` or `{"rule": "threshold", "t": T}`
/// (wavelet sidecars name the rule; DTIT's record `KeepRule`'s own `{"top": N}` form).
pub fn record_keep_rule<S: Serializer>(keep: &KeepRule, serializer: S) -> Result<S::Ok, S::Error> {
    #[derive(Serialize)]
    #[serde(tag = "rule", rename_all = "lowercase")]
    enum Recorded {
        Top { n: usize },
        Energy { fraction: f64 },
        Threshold { t: f64 },
    }
    match *keep {
        KeepRule::Top(n) => Recorded::Top { n },
        KeepRule::Energy(fraction) => Recorded::Energy { fraction },
        KeepRule::Threshold(t) => Recorded::Threshold { t },
    }
    .serialize(serializer)
}

/// The sidecar's `statistics` of a `wavelet-transport` matrix.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Statistics {
    pub rows: usize,
    pub nnz: usize,
    pub nnz_per_row: f64,
    pub kept_coefficient_fraction: f64,
    pub kept_energy_fraction: f64,
    pub row_kept_energy_fraction_min: f64,
    pub row_kept_energy_fraction_mean: f64,
    pub relative_frobenius_error: f64,
    pub row_relative_error_rms: f64,
    pub max_quantization_step: f64,
    pub dense_f32_bytes: f64,
    pub npz_bytes: u64,
    pub compression_ratio: f64,
    /// What a packed layout would take: b-bit values (f32 without quantisation), u16 column
    /// indices when the columns fit, u32 row offsets, and one f32 step per row when quantised.
    pub packed_bytes_estimate: f64,
    pub packed_compression_ratio: f64,
    pub seconds: f64,
    pub rows_per_second: f64,
    pub threads: usize,
    /// With `--noise-floor`: coefficients left out for sitting below the row's noise floor.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub below_noise_floor: Option<usize>,
}

impl Statistics {
    /// The statistics of encoding a `shape` matrix with `config` into `npz_bytes` in `seconds`.
    pub fn new(
        stats: &EncodeStatistics,
        config: &EncodeConfig,
        shape: [usize; 2],
        npz_bytes: u64,
        seconds: f64,
        threads: usize,
    ) -> Statistics {
        let [rows, cols] = shape;
        let value_bytes = config.quantizer.map_or(4.0, |q| q.bits() as f64 / 8.0);
        let index_bytes = if cols <= 1 << 16 { 2.0 } else { 4.0 };
        let steps = if config.quantizer.is_some() { 4.0 * rows as f64 } else { 0.0 };
        let packed = stats.nnz as f64 * (value_bytes + index_bytes) + 4.0 * (rows + 1) as f64 + steps;
        let dense_bytes = (rows * cols * 4) as f64;
        Statistics {
            rows,
            nnz: stats.nnz,
            nnz_per_row: stats.nnz as f64 / rows.max(1) as f64,
            kept_coefficient_fraction: stats.nnz as f64 / (rows * cols).max(1) as f64,
            kept_energy_fraction: stats.kept_energy_fraction(),
            row_kept_energy_fraction_min: stats.min_row_kept_fraction,
            row_kept_energy_fraction_mean: stats.mean_row_kept_fraction(),
            relative_frobenius_error: stats.relative_error(),
            row_relative_error_rms: stats.row_relative_error_rms(),
            max_quantization_step: stats.max_quantization_step,
            dense_f32_bytes: dense_bytes,
            npz_bytes,
            compression_ratio: dense_bytes / npz_bytes as f64,
            packed_bytes_estimate: packed,
            packed_compression_ratio: dense_bytes / packed,
            seconds,
            rows_per_second: rows as f64 / seconds,
            threads,
            below_noise_floor: None,
        }
    }
}

/// How much of a lighting's energy its K largest coefficients hold, for K in 10 … 1000
/// (`energy_fraction_top_K`): how sparse it is in the Haar basis.
pub fn top_energy_fractions(lighting: &Lighting) -> BTreeMap<String, f64> {
    let mut energies: Vec<f64> = lighting.iter_rgb().map(|v| v.iter().map(|&c| (c as f64).powi(2)).sum()).collect();
    energies.sort_unstable_by(|a, b| b.total_cmp(a));
    let total: f64 = energies.iter().sum();
    [10, 20, 50, 100, 200, 500, 1000]
        .into_iter()
        .map(|k| {
            let kept: f64 = energies.iter().take(k).sum();
            (format!("energy_fraction_top_{k}"), if total > 0.0 { kept / total } else { 1.0 })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn keep_rules_are_recorded_with_their_rule_name() {
        let record = |k| record_keep_rule(&k, serde_json::value::Serializer).unwrap();
        assert_eq!(record(KeepRule::Top(3)), json!({"rule": "top", "n": 3}));
        assert_eq!(record(KeepRule::Energy(0.9)), json!({"rule": "energy", "fraction": 0.9}));
        assert_eq!(record(KeepRule::Threshold(0.5)), json!({"rule": "threshold", "t": 0.5}));
    }

    #[test]
    fn a_lighting_that_fits_in_ten_terms_holds_all_its_energy_there() {
        let mut coeffs = vec![[0.0f32; 3]; 96];
        coeffs[5] = [1.0, 2.0, 3.0];
        let fractions =
            top_energy_fractions(&Lighting::from_rgb(formats::basis::Basis::Haar { resolution: 4 }, &coeffs));
        assert_eq!(fractions.len(), 7);
        assert!(fractions.values().all(|&f| f == 1.0));
    }
}
