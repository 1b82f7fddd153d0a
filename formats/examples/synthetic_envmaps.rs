//! Deterministic lat-long test maps for the accuracy benchmarks: the two shipped maps are an
//! outdoor courtyard and a sunrise, both fairly smooth, while the all-frequency cases that
//! PRT methods disagree on are small bright sources — lamps and windows indoors, a sun, studio
//! softboxes (Ng, Ramamoorthi & Hanrahan 2003, §6, chose their maps for exactly this). Every map
//! here is analytic (discs and rectangles in direction space over a smooth background),
//! supersampled 4×4 per texel so its edges are box-filtered, and written as linear EXR.
//!
//!   cargo run --release -p relume-formats --example synthetic_envmaps -- OUT_DIR [HEIGHT]
//!
//! writes OUT_DIR/{interior_lamps,interior_window,night_lamps,sun_sky,sunset,studio,overcast,
//! ring_lights}.exr (HEIGHT rows, default 256, width 2·HEIGHT). No randomness: the same bytes
//! every run.

use formats::envmap::LatLongMap;
use formats::image::{write_exr, RgbImage};
use glam::DVec3;
use std::f64::consts::PI;
use std::path::PathBuf;

/// A light source in direction space.
enum Source {
    /// A disc of angular radius `radius_deg` around a direction.
    Disc { centre: DVec3, radius_deg: f64, radiance: [f64; 3] },
    /// A "window": |angle along the azimuth| ≤ half_width and |angle along the elevation| ≤
    /// half_height around a centre given as (azimuth, elevation) in degrees.
    Rect { azimuth_deg: f64, elevation_deg: f64, half_width_deg: f64, half_height_deg: f64, radiance: [f64; 3] },
}

/// The smooth part of a map: sky above the horizon, ground below.
struct Background {
    zenith: [f64; 3],
    horizon: [f64; 3],
    ground: [f64; 3],
}

struct Map {
    name: &'static str,
    background: Background,
    sources: Vec<Source>,
}

/// The unit direction of an azimuth (degrees, 0 = −Z, 90 = +X: the lat-long map's u·360°) and
/// an elevation above the horizon (degrees).
fn direction(azimuth_deg: f64, elevation_deg: f64) -> DVec3 {
    let (u, v) = (azimuth_deg / 360.0, 0.5 - elevation_deg / 180.0);
    LatLongMap::direction(u.rem_euclid(1.0), v)
}

fn lerp(a: [f64; 3], b: [f64; 3], t: f64) -> [f64; 3] {
    [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t, a[2] + (b[2] - a[2]) * t]
}

impl Background {
    fn radiance(&self, dir: DVec3) -> [f64; 3] {
        if dir.y >= 0.0 {
            lerp(self.horizon, self.zenith, dir.y.sqrt())
        } else {
            lerp(self.horizon, self.ground, (-dir.y).sqrt().min(1.0) * 0.5 + 0.5)
        }
    }
}

impl Source {
    fn radiance(&self, dir: DVec3) -> Option<[f64; 3]> {
        match *self {
            Source::Disc { centre, radius_deg, radiance } => {
                (dir.dot(centre.normalize()) >= radius_deg.to_radians().cos()).then_some(radiance)
            }
            Source::Rect { azimuth_deg, elevation_deg, half_width_deg, half_height_deg, radiance } => {
                let elevation = dir.y.clamp(-1.0, 1.0).asin().to_degrees();
                let azimuth = dir.x.atan2(-dir.z).to_degrees();
                let mut d_az = (azimuth - azimuth_deg).rem_euclid(360.0);
                if d_az > 180.0 {
                    d_az -= 360.0;
                }
                // Azimuth spans shrink towards the poles: measure the width as an arc.
                let arc = d_az.abs() * elevation.to_radians().cos();
                (arc <= half_width_deg && (elevation - elevation_deg).abs() <= half_height_deg).then_some(radiance)
            }
        }
    }
}

impl Map {
    fn radiance(&self, dir: DVec3) -> [f64; 3] {
        // The last source covering a direction wins (a lamp in front of a window).
        self.sources.iter().rev().find_map(|s| s.radiance(dir)).unwrap_or_else(|| self.background.radiance(dir))
    }

    fn render(&self, height: usize) -> RgbImage {
        const SUPER: usize = 4;
        let width = 2 * height;
        let mut image = RgbImage::new(width, height);
        for y in 0..height {
            for x in 0..width {
                let mut sum = [0.0f64; 3];
                let mut weight = 0.0;
                for sy in 0..SUPER {
                    for sx in 0..SUPER {
                        let u = (x as f64 + (sx as f64 + 0.5) / SUPER as f64) / width as f64;
                        let v = (y as f64 + (sy as f64 + 0.5) / SUPER as f64) / height as f64;
                        // Solid-angle weighting inside the texel (sin θ), so the texel holds
                        // the true average radiance over its cell.
                        let w = (v * PI).sin();
                        let l = self.radiance(LatLongMap::direction(u, v));
                        for c in 0..3 {
                            sum[c] += w * l[c];
                        }
                        weight += w;
                    }
                }
                let p = sum.map(|s| (s / weight) as f32);
                image.pixels[y * width + x] = p;
            }
        }
        image
    }
}

fn grey(v: f64) -> [f64; 3] {
    [v, v, v]
}

fn maps() -> Vec<Map> {
    let room = |wall: f64| Background { zenith: grey(wall * 1.2), horizon: grey(wall), ground: grey(wall * 0.5) };
    let lamp =
        |az, el, r, l: f64| Source::Disc { centre: direction(az, el), radius_deg: r, radiance: [l, l * 0.85, l * 0.6] };
    vec![
        // Three small lamps (2–3°) and a window in a dim room: the hard interior case.
        Map {
            name: "interior_lamps",
            background: room(0.04),
            sources: vec![
                Source::Rect {
                    azimuth_deg: 40.0,
                    elevation_deg: 20.0,
                    half_width_deg: 12.0,
                    half_height_deg: 18.0,
                    radiance: [1.6, 1.8, 2.2],
                },
                lamp(160.0, 55.0, 2.5, 220.0),
                lamp(250.0, 35.0, 2.0, 300.0),
                lamp(300.0, 70.0, 3.0, 120.0),
            ],
        },
        // A tall window and one ceiling lamp.
        Map {
            name: "interior_window",
            background: room(0.06),
            sources: vec![
                Source::Rect {
                    azimuth_deg: 200.0,
                    elevation_deg: 15.0,
                    half_width_deg: 20.0,
                    half_height_deg: 28.0,
                    radiance: [2.5, 2.6, 3.0],
                },
                lamp(0.0, 85.0, 4.0, 60.0),
            ],
        },
        // Night: a dark sky and six tiny street lamps near the horizon.
        Map {
            name: "night_lamps",
            background: Background { zenith: [0.002, 0.003, 0.008], horizon: [0.01, 0.01, 0.02], ground: grey(0.005) },
            sources: (0..6).map(|i| lamp(15.0 + 60.0 * i as f64, 8.0 + 3.0 * (i % 3) as f64, 1.5, 800.0)).collect(),
        },
        // A sun of 1.5° over a clear sky: most of the energy in a few texels.
        Map {
            name: "sun_sky",
            background: Background { zenith: [0.15, 0.3, 0.7], horizon: [0.6, 0.7, 0.9], ground: [0.15, 0.13, 0.1] },
            sources: vec![Source::Disc {
                centre: direction(120.0, 50.0),
                radius_deg: 1.5,
                radiance: [2500.0, 2300.0, 2000.0],
            }],
        },
        // A low sun: long shadows across the ground.
        Map {
            name: "sunset",
            background: Background { zenith: [0.1, 0.15, 0.35], horizon: [1.2, 0.6, 0.3], ground: [0.08, 0.06, 0.05] },
            sources: vec![Source::Disc {
                centre: direction(290.0, 6.0),
                radius_deg: 2.0,
                radiance: [900.0, 500.0, 200.0],
            }],
        },
        // Three softboxes on black (a product-photography studio).
        Map {
            name: "studio",
            background: room(0.005),
            sources: vec![
                Source::Rect {
                    azimuth_deg: 315.0,
                    elevation_deg: 35.0,
                    half_width_deg: 10.0,
                    half_height_deg: 15.0,
                    radiance: grey(30.0),
                },
                Source::Rect {
                    azimuth_deg: 60.0,
                    elevation_deg: 25.0,
                    half_width_deg: 6.0,
                    half_height_deg: 20.0,
                    radiance: grey(15.0),
                },
                Source::Rect {
                    azimuth_deg: 180.0,
                    elevation_deg: 60.0,
                    half_width_deg: 15.0,
                    half_height_deg: 5.0,
                    radiance: grey(20.0),
                },
            ],
        },
        // Overcast: no sources at all, the low-frequency control case.
        Map {
            name: "overcast",
            background: Background { zenith: grey(1.0), horizon: grey(0.55), ground: grey(0.12) },
            sources: vec![],
        },
        // A ring of twelve small lights overhead (a chandelier).
        Map {
            name: "ring_lights",
            background: room(0.02),
            sources: (0..12).map(|i| lamp(30.0 * i as f64, 60.0, 1.8, 250.0)).collect(),
        },
    ]
}

fn main() {
    let mut args = std::env::args().skip(1);
    let Some(out) = args.next().map(PathBuf::from) else {
        eprintln!("usage: synthetic_envmaps OUT_DIR [HEIGHT]");
        std::process::exit(2);
    };
    let height: usize = match args.next().map(|h| h.parse()) {
        None => 256,
        Some(Ok(h)) if h >= 4 => h,
        Some(_) => {
            eprintln!("synthetic_envmaps: HEIGHT must be an integer ≥ 4");
            std::process::exit(2);
        }
    };
    if let Err(e) = std::fs::create_dir_all(&out) {
        eprintln!("synthetic_envmaps: {}: {e}", out.display());
        std::process::exit(1);
    }
    for map in maps() {
        let path = out.join(format!("{}.exr", map.name));
        if let Err(e) = write_exr(&path, &map.render(height)) {
            eprintln!("synthetic_envmaps: {e}");
            std::process::exit(1);
        }
        println!("{}", path.display());
    }
}
