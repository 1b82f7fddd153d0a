//! # raytrace-transport: the shadowed (and interreflected) transport matrix of a scene
//!
//! Precomputed radiance transfer (Sloan, Kautz & Snyder 2002; Ng, Ramamoorthi & Hanrahan 2003
//! for the cube-map "all-frequency" basis) splits rendering under distant lighting into a
//! precompute and a per-frame matrix–vector product. For a diffuse point with normal n and
//! albedo ρ, the outgoing radiance under distant lighting L is
//!
//! ```text
//!     B = ρ/π ∫ L(ω) V(ω) max(0, n·ω) dω,
//! ```
//!
//! linear in L. Writing L = Σ_j l_j b_j(ω) in a lighting basis (cube-map texels, or real
//! spherical harmonics), B = ρ Σ_j T_j l_j with
//!
//! ```text
//!     T_j = 1/π ∫ b_j(ω) V(ω) max(0, n·ω) dω.
//! ```
//!
//! One row of T per output (mesh vertex, or camera pixel and colour channel), one column per
//! basis function. Transport maps radiance to radiance, so an unoccluded point's cube row sums
//! to 1 (the furnace test) and relighting with a constant environment L gives ρ·L.
//!
//! ## How a row is integrated ([`integrate`])
//!
//! The sphere is split into the texels of a cube map of resolution R (the output basis for
//! `cube:R`; for `sh:L` an internal integration cube of resolution max(8, 2L rounded up to a
//! power of two), see [`TransportSpec::integration_resolution`], recorded in the sidecar).
//! A texel is a rectangle on its face plane and the horizon of n is a line there, so a texel lies
//! wholly below the horizon exactly when all four corner directions have n·ω ≤ 0: such texels
//! cost nothing. Every other texel gets `texel_samples` rays, stratified on an nx × ny grid in
//! the face coordinates (s, t) and jittered, each weighted by the gnomonic Jacobian
//! dω/(ds dt) ∝ (1 + a² + b²)^(−3/2) normalised so that the weights of a texel sum to its exact
//! solid angle. A texel's entry is Σ_k w_k V_k max(0, n·ω_k)/π; for SH the same weighted
//! samples are projected onto every Y_i(ω_k).
//!
//! ## Rows ([`compute()`], [`Plan`])
//!
//! - Vertex rows exclude the albedo (the sidecar says `albedo_applied: false`): relight
//!   multiplies by the vertex albedo. With bounces the rows include the albedos of the
//!   surfaces the bounce light came off (and become three rows per vertex, vertex·3 + c, when
//!   those are coloured) but still not the vertex's own, which stays factored out.
//! - Pixel rows average `pixel_samples` jittered camera rays per pixel (a box filter). A sample
//!   that hits a surface adds albedo × that point's transport row; one that escapes adds the
//!   environment it sees directly (a one in the texel of its direction, or Y_i(dir)), so a
//!   relit pixel row is the complete, anti-aliased pixel, background included.
//!
//! ## Interreflections ([`bounce`])
//!
//! `--bounces N` adds the light that reaches a point after 1..N diffuse bounces (Sloan et al.
//! 2002, interreflected transfer): cosine-sampled random walks from the point whose escaping
//! throughput lands in the column of the escape direction; the direct part stays the
//! stratified texel integral above, bit for bit (the walks draw from their own random stream).
//! `--bounces auto` first runs the walks alone on every 16th output and takes the smallest N at
//! which bounce N + 1 would add less than `--bounce-tolerance` of the energy
//! ([`bounce::choose_bounces`]); the sidecar statistics give N and the energy per bounce.
//! Path vertices on glossy surfaces continue by BRDF sampling (below).
//!
//! By default (`--bounce-estimator cache`, [`bounce_cache`]) the bounce rows of Lambertian
//! receivers are not traced per receiver: a transfer cache (Ward, Rubinstein & Clear 1988)
//! places records by a deterministic pass over the whole job, gives each many paths, and
//! interpolates their rows to every receiver with Ward's position-and-normal weights, so the
//! per-pixel noise of independent paths becomes a smooth, much smaller error at the same
//! number of paths. Glossy receivers and ones no record covers keep their own paths;
//! `--bounce-estimator paths` reproduces the older rows exactly.
//!
//! ## Glossy pixel rows ([`glossy`])
//!
//! A camera sample that hits a material other than the Lambertian "roughness 1, metallic 0"
//! gets the view-dependent row entry_j = ∫_texel_j f(ω, ω_o) V(ω) max(0, n·ω) dω, ω_o towards
//! the camera, f the glTF metallic–roughness BRDF (`trace::brdf::PbrBrdf`, base colour = the
//! vertex albedo): texel-stratified samples as above, plus GGX visible-normal samples combined
//! by multiple importance sampling (Veach 1997, §9.2) where the lobe is too sharp for the
//! texel strata. Pixel rows stay `albedo_applied: true`. Vertex rows stay Lambertian (a
//! vertex has no view direction; the sidecar says `"vertex_rows_brdf": "lambertian"`).
//!
//! ## Skipping what a scene does not need
//!
//! Every skip is counted in [`Statistics`] and none changes a row:
//! (a) texels and samples below a point's horizon cost no ray; (b) visibility samples whose
//! direction cannot meet any geometry ([`occluders`]: nothing above the point's tangent plane,
//! or only boxes in other directions) cost no ray — a convex object alone traces none;
//! (c) one row per output while the transport is albedo-separable and grey, three only when
//! colours mix ([`Plan::new`]); (d) path directions that provably escape cost no ray, and a
//! coloured scene in which no vertex sees another surface keeps one channel; (5) glossy work
//! only for glossy materials: a Lambertian hit takes the diffuse path, draws the same random
//! numbers and gives the same bytes as before glossy transport existed, and the statistics
//! count diffuse and glossy hits, texel samples and BRDF samples apart.
//!
//! ## Ray origins
//!
//! Vertex rays leave from the vertex itself and ignore the triangles with a corner there
//! (`SceneAccel::occluded_from_vertex`: exact, so vertex rows are bit-identical translated by
//! 1e5); hit-point rays from `SurfacePoint::ray_origin` (pbrt-v4 §6.8.6), whose offset follows
//! the triangle's size, not its distance from the world origin, so rows are the same scaled and
//! change translated far away only by what the f32 grid there cannot hold
//! (`tests/far_from_origin.rs` has the figures). A hit point's two origins (front and back
//! side) are computed once per point, not per ray.
//!
//! ## One-sided surfaces
//!
//! glTF surfaces are one-sided (`doubleSided: false`): a camera ray whose first hit is the back
//! of a triangle sees black there, and nothing behind it (`trace::camera`, the rule of every
//! stage's camera: relight's G-buffer, DTIT's view samples, mc-render, whose one-sided BSDFs are
//! black from behind as Mitsuba 3's are). Bounce paths end at back faces the same way, and
//! transport (visibility) rays treat every hit as occluding, front or back, as the Mitsuba 3
//! references do: surfaces shade one-sided but still cast shadows.
//!
//! ## Determinism
//!
//! Output o draws its random numbers from `Rng::for_stream(seed, o)` (and, for bounce paths and
//! BRDF samples, from two more streams of (seed, o)) only, in a fixed order, so
//! the matrix depends on the seed and not on the thread count or schedule. Rows are produced in
//! chunks of outputs computed in parallel and handed to a sink in order: memory is bounded by a
//! chunk, not by the matrix.

pub mod adaptive;
pub mod bounce;
pub mod bounce_cache;
pub mod compute;
pub mod error;
pub mod glossy;
pub mod integrate;
pub mod occluders;
pub mod parameters;
pub mod spec;
pub mod texels;

pub use compute::{compute, compute_matrix, Plan, SkipBounds, Statistics};
pub use error::{SampleCount, TransportError};
pub use parameters::Parameters;
pub use spec::{
    BounceEstimator, Bounces, BrdfSampling, CacheSpec, GlossySpec, MisHeuristic, PixelSpec, RowSpec, TexelSamplingMode,
    TransportSpec,
};
