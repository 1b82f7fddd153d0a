//! What a transport run was asked to do, as its sidecar records it (`parameters`): the
//! request, the sampling patterns derived from it and which BRDF each kind of row uses.

use crate::compute::Plan;
use crate::spec::{BounceEstimator, Bounces, RowSpec};
use formats::scene::Scene;
use serde::{Serialize, Serializer};
use trace::brdf::PbrBrdf;

/// The sidecar's `parameters` of a transport matrix (serialised with sorted keys).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Parameters {
    pub texel_samples: usize,
    /// `fixed`, or `adaptive` (`texel_samples` only where visibility is mixed).
    pub texel_sampling: &'static str,
    /// nx × ny of a texel's samples (adaptive: of a mixed texel's).
    pub texel_strata: [usize; 2],
    pub integration_cube_resolution: usize,
    /// Pixel rows only.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pixel_samples: Option<usize>,
    /// nx × ny of a pixel's camera samples (pixel rows only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pixel_strata: Option<[usize; 2]>,
    pub seed: u64,
    pub shadowed: bool,
    pub bounces: Bounces,
    pub bounce_samples: usize,
    /// `paths` or `cache` (with its record paths and Ward's a), when there are bounces.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bounce_estimator: Option<&'static str>,
    /// A count, or `"auto"` (the count chosen is in the statistics' `bounce_cache`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bounce_record_paths: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bounce_cache_error: Option<f64>,
    pub skip_unoccludable: bool,
    pub albedo_note: &'static str,
    /// Names of the materials that are not Lambertian.
    pub glossy_materials: Vec<String>,
    pub vertex_rows_brdf: &'static str,
    pub pixel_rows_brdf: &'static str,
    pub bounce_vertex_brdf: &'static str,
    pub brdf_samples: usize,
    pub brdf_sampling: &'static str,
    pub mis_heuristic: &'static str,
    pub threads: usize,
    pub chunk_outputs: usize,
}

impl Parameters {
    /// The parameters of `plan` (made for `scene`) run on `threads` threads.
    pub fn new(plan: &Plan<'_>, scene: &Scene, threads: usize) -> Parameters {
        let spec = plan.spec();
        let texel = plan.texel_strata();
        let pixels = match (spec.rows, plan.pixel_strata()) {
            (RowSpec::Pixels(p), Some(strata)) => Some((p.pixel_samples, [strata.nx, strata.ny])),
            _ => None,
        };
        let bounces = spec.bounces != Bounces::Fixed(0);
        let cache = match spec.bounce_estimator {
            BounceEstimator::Cache(c) if bounces => Some(c),
            _ => None,
        };
        let glossy_materials = scene
            .materials
            .iter()
            .filter(|m| {
                !PbrBrdf { base_color: m.base_color, roughness: m.roughness, metallic: m.metallic }.is_lambertian()
            })
            .map(|m| m.name.clone())
            .collect();
        Parameters {
            texel_samples: spec.texel_samples,
            texel_sampling: spec.texel_sampling.name(),
            texel_strata: [texel.nx, texel.ny],
            integration_cube_resolution: spec.integration_resolution(),
            pixel_samples: pixels.map(|(samples, _)| samples),
            pixel_strata: pixels.map(|(_, strata)| strata),
            seed: spec.seed,
            shadowed: spec.shadowed,
            bounces: spec.bounces,
            bounce_samples: spec.bounce_samples,
            bounce_estimator: bounces.then_some(spec.bounce_estimator.name()),
            bounce_record_paths: cache.map(|c| c.record_paths.map_or_else(|| "auto".to_string(), |p| p.to_string())),
            bounce_cache_error: cache.map(|c| c.error),
            skip_unoccludable: spec.skip_unoccludable,
            albedo_note: if plan.albedo_applied() {
                "rows include the albedo of every surface"
            } else {
                "rows exclude the albedo of the vertex itself (relight multiplies by it); bounce light includes the albedos it came off"
            },
            glossy_materials,
            vertex_rows_brdf: "lambertian",
            pixel_rows_brdf: "gltf metallic-roughness (GGX, height-correlated Smith, Schlick) towards the camera; lambertian where roughness 1 and metallic 0",
            bounce_vertex_brdf: "material (BRDF sampling at glossy vertices, cosine at lambertian ones)",
            brdf_samples: spec.glossy.brdf_samples,
            brdf_sampling: spec.glossy.sampling.name(),
            mis_heuristic: spec.glossy.heuristic.name(),
            threads,
            chunk_outputs: plan.chunk_outputs(),
        }
    }
}

/// `N` for a fixed count, `{"auto": {"tolerance": T}}` for an energy-driven one.
impl Serialize for Bounces {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        #[derive(Serialize)]
        struct Tolerance {
            tolerance: f64,
        }
        #[derive(Serialize)]
        #[serde(untagged)]
        enum Recorded {
            Fixed(usize),
            Auto { auto: Tolerance },
        }
        match *self {
            Bounces::Fixed(n) => Recorded::Fixed(n),
            Bounces::Auto { tolerance } => Recorded::Auto { auto: Tolerance { tolerance } },
        }
        .serialize(serializer)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounces_are_recorded_as_a_count_or_an_auto_tolerance() {
        assert_eq!(serde_json::to_value(Bounces::Fixed(3)).unwrap(), serde_json::json!(3));
        assert_eq!(
            serde_json::to_value(Bounces::Auto { tolerance: 0.05 }).unwrap(),
            serde_json::json!({"auto": {"tolerance": 0.05}})
        );
    }
}
