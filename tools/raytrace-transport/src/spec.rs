//! What to compute: which rows, in which basis, with how many samples.

use crate::error::{SampleCount, TransportError};
use formats::basis::Basis;
use formats::scene::Scene;

/// Which outputs the matrix rows are.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RowSpec {
    /// One row per vertex of the flattened scene, in its vertex order; albedo not applied.
    Vertices,
    /// One row per pixel (and colour channel) of a scene camera; albedo applied.
    Pixels(PixelSpec),
}

/// The image whose pixels are the rows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PixelSpec {
    /// Index into `Scene::cameras`.
    pub camera: usize,
    pub width: usize,
    pub height: usize,
    /// Jittered camera rays per pixel (stratified over the pixel, box filter).
    pub pixel_samples: usize,
}

impl PixelSpec {
    /// The `width` × `height` pixels of camera `camera` of `scene`; a scene without that
    /// camera is an error naming the scene file.
    pub fn for_camera(
        scene: &Scene,
        camera: usize,
        width: usize,
        height: usize,
        pixel_samples: usize,
    ) -> Result<PixelSpec, TransportError> {
        if camera >= scene.cameras.len() {
            return Err(TransportError::NoCamera {
                scene: scene.source.clone(),
                index: camera,
                count: scene.cameras.len(),
            });
        }
        Ok(PixelSpec { camera, width, height, pixel_samples })
    }
}

/// A transport request, independent of files and flags.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TransportSpec {
    pub rows: RowSpec,
    /// `cube:R` or `sh:L`.
    pub basis: Basis,
    /// Rays per cube texel above the horizon (for `sh:L`: per texel of the integration cube):
    /// the count of every texel, or with [`TexelSamplingMode::Adaptive`] the count of the
    /// texels whose visibility is mixed.
    pub texel_samples: usize,
    /// Fixed or adaptive texel samples ([`crate::adaptive`]).
    pub texel_sampling: TexelSamplingMode,
    /// `false`: V = 1, no visibility rays (unshadowed transport).
    pub shadowed: bool,
    pub seed: u64,
    /// Diffuse interreflections ([`crate::bounce`]): none (direct light only), a fixed count, or
    /// as many as the energy needs.
    pub bounces: Bounces,
    /// Paths per point for the interreflected part (stratified cosine-weighted first
    /// directions).
    pub bounce_samples: usize,
    /// How the bounce rows of Lambertian receivers are estimated ([`BounceEstimator`]).
    pub bounce_estimator: BounceEstimator,
    /// Skip rays that provably hit nothing ([`crate::occluders`]); `false` traces them all
    /// (same rows, for benchmarks).
    pub skip_unoccludable: bool,
    /// How pixel rows integrate non-Lambertian (glossy) materials ([`crate::glossy`]).
    pub glossy: GlossySpec,
}

/// How many rays each texel gets ([`crate::adaptive`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum TexelSamplingMode {
    /// `texel_samples` stratified rays in every texel above the horizon.
    #[default]
    Fixed,
    /// One ray per texel, then `texel_samples` fresh stratified rays where visibility is mixed.
    Adaptive,
}

impl TexelSamplingMode {
    pub fn name(self) -> &'static str {
        match self {
            TexelSamplingMode::Fixed => "fixed",
            TexelSamplingMode::Adaptive => "adaptive",
        }
    }
}

/// Sampling of the view-dependent transport at glossy camera hits ([`crate::glossy`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GlossySpec {
    /// GGX visible-normal (VNDF) samples per glossy camera hit, combined with the texel
    /// samples by multiple importance sampling, when [`GlossySpec::sampling`] asks for them.
    pub brdf_samples: usize,
    pub sampling: BrdfSampling,
    pub heuristic: MisHeuristic,
}

impl Default for GlossySpec {
    fn default() -> Self {
        GlossySpec { brdf_samples: 64, sampling: BrdfSampling::Auto, heuristic: MisHeuristic::Power }
    }
}

/// Whether a glossy hit adds BRDF samples to the texel-stratified ones.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BrdfSampling {
    /// Only where it pays: lobes too sharp for the texel strata to resolve
    /// ([`crate::glossy::lobe_is_sharp`]).
    Auto,
    /// At every glossy hit (MIS with the texel samples).
    Mis,
    /// Never: texel-stratified samples only.
    Texels,
}

/// The multiple-importance-sampling weights of Veach 1997, §9.2.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MisHeuristic {
    /// w_i = n_i p_i / Σ_k n_k p_k (§9.2.2).
    Balance,
    /// w_i = (n_i p_i)² / Σ_k (n_k p_k)², the power heuristic with β = 2 (§9.2.4).
    Power,
}

impl BrdfSampling {
    pub fn name(self) -> &'static str {
        match self {
            BrdfSampling::Auto => "auto",
            BrdfSampling::Mis => "mis",
            BrdfSampling::Texels => "texels",
        }
    }
}

impl MisHeuristic {
    pub fn name(self) -> &'static str {
        match self {
            MisHeuristic::Balance => "balance",
            MisHeuristic::Power => "power",
        }
    }
}

/// How the bounce rows of Lambertian receivers are estimated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BounceEstimator {
    /// `bounce_samples` independent paths per receiver ([`crate::bounce`]).
    Paths,
    /// A transfer cache ([`crate::bounce_cache`]): rows of many paths at sparse records,
    /// interpolated with Ward's weights; receivers no record covers, and glossy ones, take
    /// per-point paths.
    Cache(CacheSpec),
}

/// The settings of [`BounceEstimator::Cache`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CacheSpec {
    /// Paths per record; `None`: as many as the path estimator would spend on the receivers
    /// the records serve ([`crate::bounce_cache::auto_record_paths`]).
    pub record_paths: Option<usize>,
    /// Ward's accuracy a (records valid where ε < a).
    pub error: f64,
}

impl Default for CacheSpec {
    fn default() -> Self {
        CacheSpec { record_paths: None, error: 0.2 }
    }
}

impl BounceEstimator {
    pub fn name(self) -> &'static str {
        match self {
            BounceEstimator::Paths => "paths",
            BounceEstimator::Cache(_) => "cache",
        }
    }
}

/// How many diffuse interreflections the rows include.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bounces {
    /// Exactly this many (0: direct light only, the first-light transport).
    Fixed(usize),
    /// Until one more bounce adds less than `tolerance` of the energy so far (estimated by a
    /// pilot pass, [`crate::bounce::choose_bounces`]), at most [`Bounces::MAX`].
    Auto { tolerance: f64 },
}

impl Bounces {
    /// The most bounces a path takes.
    pub const MAX: usize = 64;
}

impl Default for Bounces {
    fn default() -> Self {
        Bounces::Fixed(0)
    }
}

impl std::str::FromStr for Bounces {
    type Err = String;
    /// `N` or `auto` (tolerance set separately).
    fn from_str(s: &str) -> Result<Bounces, String> {
        if s == "auto" {
            return Ok(Bounces::Auto { tolerance: 0.01 });
        }
        match s.parse::<usize>() {
            Ok(n) if n <= Bounces::MAX => Ok(Bounces::Fixed(n)),
            Ok(n) => Err(format!("{n} bounces: at most {}", Bounces::MAX)),
            Err(_) => Err(format!("{s:?}: expected a bounce count or `auto`")),
        }
    }
}

impl TransportSpec {
    /// Resolution of the cube whose texels the hemisphere integral is stratified over.
    ///
    /// For `cube:R` it is R itself (one column per texel). For `sh:L` it is the smallest power
    /// of two ≥ 2L, and at least 8: the highest band, l = L−1, oscillates about 2(L−1) times
    /// around a great circle, and a cube of resolution R has 4R texels around its equator, so
    /// R ≥ 2L keeps at least 8 strata per oscillation period of the integrand.
    pub fn integration_resolution(&self) -> usize {
        match self.basis {
            Basis::Cube { resolution } | Basis::Haar { resolution } => resolution,
            Basis::Sh { order } => (2 * order).next_power_of_two().max(8),
        }
    }

    /// Samples of every texel's first pass: `texel_samples` when fixed, one when adaptive (the
    /// density that the MIS weights of glossy hits assume: those never refine).
    pub fn first_pass_texel_samples(&self) -> usize {
        match self.texel_sampling {
            TexelSamplingMode::Fixed => self.texel_samples,
            TexelSamplingMode::Adaptive => 1,
        }
    }

    /// A direct-light request with the default bounce and skip settings and fixed texel
    /// samples (the library's default; the command line's is adaptive).
    pub fn direct(rows: RowSpec, basis: Basis, texel_samples: usize, shadowed: bool, seed: u64) -> TransportSpec {
        TransportSpec {
            rows,
            basis,
            texel_samples,
            texel_sampling: TexelSamplingMode::Fixed,
            shadowed,
            seed,
            bounces: Bounces::Fixed(0),
            bounce_samples: 64,
            bounce_estimator: BounceEstimator::Paths,
            skip_unoccludable: true,
            glossy: GlossySpec::default(),
        }
    }

    /// Checks the request against the scene (camera present, counts and sizes non-zero,
    /// basis supported) before any work.
    pub fn validate(&self, scene: &Scene) -> Result<(), TransportError> {
        self.basis.validate()?;
        if let Basis::Haar { .. } = self.basis {
            return Err(TransportError::UnsupportedBasis(self.basis));
        }
        if self.texel_samples == 0 {
            return Err(TransportError::ZeroSamples(SampleCount::Texel));
        }
        if self.bounce_samples == 0 {
            return Err(TransportError::ZeroSamples(SampleCount::Bounce));
        }
        if let BounceEstimator::Cache(cache) = self.bounce_estimator {
            if cache.record_paths == Some(0) {
                return Err(TransportError::ZeroSamples(SampleCount::Record));
            }
            if !(cache.error > 0.0 && cache.error <= 2.0) {
                return Err(TransportError::BadCacheError(cache.error));
            }
        }
        if self.glossy.brdf_samples == 0 {
            return Err(TransportError::ZeroSamples(SampleCount::Brdf));
        }
        if let Bounces::Auto { tolerance } = self.bounces {
            if !(tolerance > 0.0 && tolerance < 1.0) {
                return Err(TransportError::BadTolerance(tolerance));
            }
        }
        if !self.shadowed && self.bounces != Bounces::Fixed(0) {
            return Err(TransportError::UnshadowedBounces);
        }
        if let RowSpec::Pixels(p) = self.rows {
            if p.camera >= scene.cameras.len() {
                return Err(TransportError::NoCamera {
                    scene: scene.source.clone(),
                    index: p.camera,
                    count: scene.cameras.len(),
                });
            }
            if p.width == 0 || p.height == 0 {
                return Err(TransportError::ZeroResolution { width: p.width, height: p.height });
            }
            if p.pixel_samples == 0 {
                return Err(TransportError::ZeroSamples(SampleCount::Pixel));
            }
        }
        Ok(())
    }
}
