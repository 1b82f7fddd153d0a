//! The large benchmark scene of issue 12: a field of Loop-subdivided, displaced bunnies on a
//! ground plane, with a row of tall bunnies along one side, written as glTF (.gltf + .bin) with
//! a camera looking across the field and a KHR_lights_punctual point light.
//!
//! Deterministic: the same flags give the same bytes (every random number comes from
//! `rng::Rng::for_stream(seed, …)`, nothing from the clock or a hash map's order). The bunny is
//! the `bunny_mat` mesh of `assets/bunny/bunny_on_plane.gltf` (read through
//! `formats::scene`), subdivided `--levels` times by Loop's scheme (Loop 1987, "Smooth
//! Subdivision Surfaces Based on Triangles", §3: edge points 3/8·(a+b) + 1/8·(c+d), vertex
//! points (1 − nβ)·v + β·Σ neighbours with β = (5/8 − (3/8 + 1/4·cos 2π/n)²)/n; boundary edges
//! and vertices by the cubic B-spline rule), displaced along its normals by smooth value noise,
//! and instanced by nodes (one mesh in the .bin: the loader flattens every instance, so the
//! scene has instances × mesh triangles while the file stays small).
//!
//! cargo run --release -p relume-trace --example large_scene -- [--out DIR] [--levels 2]
//!     [--grid 5] [--tall 3] [--seed 0]
//!
//! Defaults: 5×5 bunnies plus 3 tall ones, 2 levels: 1 664 384 triangles (`make large-scene`).

use std::collections::HashMap;
use std::f64::consts::PI;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use formats::scene::Scene;
use glam::{DMat3, DQuat, DVec3};
use trace::sampling::{splitmix64, Rng};

/// A triangle mesh in f64 (subdivision and displacement are computed before rounding to f32).
struct Mesh {
    positions: Vec<DVec3>,
    triangles: Vec<[u32; 3]>,
}

struct Options {
    out: PathBuf,
    levels: u32,
    grid: u32,
    tall: u32,
    seed: u64,
}

fn parse_options() -> Result<Options, String> {
    let mut options = Options { out: PathBuf::from("bench/results/tmp/large"), levels: 2, grid: 5, tall: 3, seed: 0 };
    let mut args = std::env::args().skip(1);
    while let Some(flag) = args.next() {
        let mut value = || args.next().ok_or_else(|| format!("{flag} needs a value"));
        let number = |s: String, range: std::ops::RangeInclusive<u64>| match s.parse::<u64>() {
            Ok(n) if range.contains(&n) => Ok(n),
            _ => Err(format!("{flag}: {s:?} is not a whole number in {}..={}", range.start(), range.end())),
        };
        match flag.as_str() {
            "--out" => options.out = PathBuf::from(value()?),
            "--levels" => options.levels = number(value()?, 0..=4)? as u32,
            "--grid" => options.grid = number(value()?, 1..=64)? as u32,
            "--tall" => options.tall = number(value()?, 0..=64)? as u32,
            "--seed" => options.seed = number(value()?, 0..=u64::MAX)?,
            _ => return Err(format!("unknown flag {flag} (expected --out, --levels, --grid, --tall, --seed)")),
        }
    }
    Ok(options)
}

fn main() -> ExitCode {
    let options = match parse_options() {
        Ok(o) => o,
        Err(e) => {
            eprintln!("large_scene: {e}");
            return ExitCode::from(2);
        }
    };
    match run(&options) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("large_scene: {e}");
            ExitCode::from(2)
        }
    }
}

fn run(options: &Options) -> Result<(), String> {
    let source = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/bunny/bunny_on_plane.gltf");
    let mut bunny = bunny_mesh(&source)?;
    for _ in 0..options.levels {
        bunny = loop_subdivide(&bunny);
    }
    let normals = displace(&mut bunny, options.seed);
    let ground = ground_grid(GROUND_HALF, GROUND_QUADS);
    let instances = instances(options);
    std::fs::create_dir_all(&options.out).map_err(|e| format!("{}: {e}", options.out.display()))?;
    let gltf = options.out.join("large_scene.gltf");
    write_gltf(&gltf, &bunny, &normals, &ground, &instances)?;

    let bunny_tris = bunny.triangles.len() * instances.len();
    let bunny_verts = bunny.positions.len() * instances.len();
    println!(
        "{}: {} bunnies ({} tall) of {} triangles / {} vertices (Loop level {}), ground {} triangles",
        gltf.display(),
        instances.len(),
        options.tall,
        bunny.triangles.len(),
        bunny.positions.len(),
        options.levels,
        ground.triangles.len()
    );
    println!("triangles {}  vertices {}", bunny_tris + ground.triangles.len(), bunny_verts + ground.positions.len());
    Ok(())
}

/// The bunny of the asset scene: the triangles of its `bunny_mat` material, re-indexed.
fn bunny_mesh(path: &Path) -> Result<Mesh, String> {
    let scene = Scene::load(path).map_err(|e| e.to_string())?;
    let material = scene
        .materials
        .iter()
        .position(|m| m.name == "bunny_mat")
        .ok_or_else(|| format!("{}: no material \"bunny_mat\"", path.display()))? as u32;
    let mut remap = vec![u32::MAX; scene.positions.len()];
    let mut mesh = Mesh { positions: Vec::new(), triangles: Vec::new() };
    for (tri, &m) in scene.triangles.iter().zip(&scene.triangle_material) {
        if m != material {
            continue;
        }
        mesh.triangles.push(tri.map(|v| {
            if remap[v as usize] == u32::MAX {
                remap[v as usize] = mesh.positions.len() as u32;
                mesh.positions.push(scene.positions[v as usize].as_dvec3());
            }
            remap[v as usize]
        }));
    }
    Ok(mesh)
}

// ---------------------------------------------------------------------------------------------
// Loop subdivision
// ---------------------------------------------------------------------------------------------

/// An edge of the control mesh: its ends (a < b), the vertices opposite it in its triangles,
/// and how many triangles share it (2 inside a manifold, 1 on a boundary).
struct Edge {
    a: u32,
    b: u32,
    opposite: [u32; 2],
    faces: u32,
}

/// One level of Loop subdivision (Loop 1987 §3). Edges with other than two triangles (a
/// boundary, or non-manifold) are creases: their points and their vertices use the boundary
/// rules, so the mesh stays closed where it was and keeps its border where it had one. New
/// vertices are numbered after the old ones in the order their edges are first met walking the
/// triangles: deterministic.
fn loop_subdivide(mesh: &Mesh) -> Mesh {
    let n = mesh.positions.len();
    let mut edge_of: HashMap<(u32, u32), u32> = HashMap::with_capacity(mesh.triangles.len() * 3 / 2);
    let mut edges: Vec<Edge> = Vec::with_capacity(mesh.triangles.len() * 3 / 2);
    let mut triangle_edges = Vec::with_capacity(mesh.triangles.len());
    for tri in &mesh.triangles {
        let mut ids = [0u32; 3];
        for k in 0..3 {
            let (a, b, c) = (tri[k], tri[(k + 1) % 3], tri[(k + 2) % 3]);
            let key = (a.min(b), a.max(b));
            let id = *edge_of.entry(key).or_insert_with(|| {
                edges.push(Edge { a: key.0, b: key.1, opposite: [c, c], faces: 0 });
                (edges.len() - 1) as u32
            });
            let edge = &mut edges[id as usize];
            if edge.faces == 1 {
                edge.opposite[1] = c;
            }
            edge.faces += 1;
            ids[k] = id;
        }
        triangle_edges.push(ids);
    }

    // Even (old) vertices: the sums of interior and of crease neighbours.
    let mut ring = vec![(DVec3::ZERO, 0u32); n];
    let mut crease = vec![(DVec3::ZERO, 0u32); n];
    for e in &edges {
        let (pa, pb) = (mesh.positions[e.a as usize], mesh.positions[e.b as usize]);
        let sums = if e.faces == 2 { &mut ring } else { &mut crease };
        sums[e.a as usize].0 += pb;
        sums[e.a as usize].1 += 1;
        sums[e.b as usize].0 += pa;
        sums[e.b as usize].1 += 1;
    }
    let mut positions = Vec::with_capacity(n + edges.len());
    for v in 0..n {
        let p = mesh.positions[v];
        let (crease_sum, crease_count) = crease[v];
        positions.push(if crease_count == 2 {
            0.75 * p + 0.125 * crease_sum
        } else if crease_count > 0 {
            p // a corner of creases stays where it is
        } else {
            let (sum, valence) = ring[v];
            if valence == 0 {
                p
            } else {
                let k = f64::from(valence);
                let w = 0.375 + 0.25 * (2.0 * PI / k).cos();
                let beta = (0.625 - w * w) / k;
                (1.0 - k * beta) * p + beta * sum
            }
        });
    }
    // Odd (new) vertices, one per edge.
    for e in &edges {
        let (pa, pb) = (mesh.positions[e.a as usize], mesh.positions[e.b as usize]);
        positions.push(if e.faces == 2 {
            let [c, d] = e.opposite.map(|v| mesh.positions[v as usize]);
            0.375 * (pa + pb) + 0.125 * (c + d)
        } else {
            0.5 * (pa + pb)
        });
    }
    // Each triangle (a, b, c) with edge points ab, bc, ca becomes four, counter-clockwise still.
    let mut triangles = Vec::with_capacity(mesh.triangles.len() * 4);
    for (tri, ids) in mesh.triangles.iter().zip(&triangle_edges) {
        let [a, b, c] = *tri;
        let [ab, bc, ca] = ids.map(|e| n as u32 + e);
        triangles.extend([[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]);
    }
    Mesh { positions, triangles }
}

// ---------------------------------------------------------------------------------------------
// Displacement
// ---------------------------------------------------------------------------------------------

/// Bump amplitude (scene units; the bunny is about 1 tall) and the noise frequencies (cycles
/// per unit) of its two octaves.
const DISPLACEMENT: f64 = 0.004;
const OCTAVES: [f64; 2] = [12.0, 31.0];

/// Moves every vertex along its (area-weighted) normal by value noise, and returns the
/// normals of the displaced mesh.
fn displace(mesh: &mut Mesh, seed: u64) -> Vec<DVec3> {
    let before = vertex_normals(mesh);
    for (p, n) in mesh.positions.iter_mut().zip(&before) {
        let bump: f64 =
            OCTAVES.iter().enumerate().map(|(o, f)| value_noise(*p * *f, seed, o as u64) / (o + 1) as f64).sum();
        *p += DISPLACEMENT * bump * *n;
    }
    vertex_normals(mesh)
}

/// Area-weighted vertex normals (the unnormalised face cross products summed), +Y where they
/// cancel.
fn vertex_normals(mesh: &Mesh) -> Vec<DVec3> {
    let mut sum = vec![DVec3::ZERO; mesh.positions.len()];
    for tri in &mesh.triangles {
        let [a, b, c] = tri.map(|v| mesh.positions[v as usize]);
        let cross = (b - a).cross(c - a);
        for &v in tri {
            sum[v as usize] += cross;
        }
    }
    sum.into_iter().map(|s| s.try_normalize().unwrap_or(DVec3::Y)).collect()
}

/// Value noise in [−1, 1]: random values at the integer lattice, blended by smoothstep
/// (Perlin 1985's lattice, with values rather than gradients). Each lattice point's value is
/// the first number of its own stream, so the noise does not depend on visiting order.
fn value_noise(p: DVec3, seed: u64, octave: u64) -> f64 {
    let cell = p.floor();
    let f = p - cell;
    let s = f * f * (DVec3::splat(3.0) - 2.0 * f);
    let lattice = |dx: i64, dy: i64, dz: i64| {
        let (x, y, z) = (cell.x as i64 + dx, cell.y as i64 + dy, cell.z as i64 + dz);
        let key = splitmix64(splitmix64(splitmix64(x as u64 ^ (octave << 56)) ^ y as u64) ^ z as u64);
        2.0 * Rng::for_stream(seed, key).next_f64() - 1.0
    };
    let lerp = |a: f64, b: f64, t: f64| a + (b - a) * t;
    let mut x = [[0.0; 2]; 2];
    for dy in 0..2 {
        for dz in 0..2 {
            x[dy][dz] = lerp(lattice(0, dy as i64, dz as i64), lattice(1, dy as i64, dz as i64), s.x);
        }
    }
    let y = [lerp(x[0][0], x[1][0], s.y), lerp(x[0][1], x[1][1], s.y)];
    lerp(y[0], y[1], s.z)
}

// ---------------------------------------------------------------------------------------------
// Layout
// ---------------------------------------------------------------------------------------------

/// The ground: a square of half-width `GROUND_HALF` at y = 0, split into `GROUND_QUADS`² quads
/// (fine enough for vertex rows to show the shadows).
const GROUND_HALF: f64 = 6.0;
const GROUND_QUADS: u32 = 96;
/// Distance between neighbouring bunnies of the field (about their size, so they occlude each
/// other from the camera and from the sky).
const SPACING: f64 = 0.9;
/// Scale of the tall bunnies.
const TALL_SCALE: f64 = 2.6;

fn ground_grid(half: f64, quads: u32) -> Mesh {
    let mut positions = Vec::new();
    for j in 0..=quads {
        for i in 0..=quads {
            let (u, v) = (f64::from(i) / f64::from(quads), f64::from(j) / f64::from(quads));
            positions.push(DVec3::new(-half + 2.0 * half * u, 0.0, -half + 2.0 * half * v));
        }
    }
    let mut triangles = Vec::new();
    let row = quads + 1;
    for j in 0..quads {
        for i in 0..quads {
            let (a, b, c, d) = (j * row + i, j * row + i + 1, (j + 1) * row + i, (j + 1) * row + i + 1);
            // Counter-clockwise seen from +Y (x right, z towards the viewer).
            triangles.push([a, c, b]);
            triangles.push([b, c, d]);
        }
    }
    Mesh { positions, triangles }
}

/// One bunny node: translation, rotation about +Y (radians), uniform scale.
struct Instance {
    translation: DVec3,
    yaw: f64,
    scale: f64,
}

/// The field: `grid`² bunnies centred on the origin, each jittered, turned and scaled by its
/// own random stream; then `tall` tall bunnies in a row along the +X side, which shade that
/// side of the field from the sky.
fn instances(options: &Options) -> Vec<Instance> {
    let mut out = Vec::new();
    let g = options.grid;
    let offset = 0.5 * f64::from(g - 1) * SPACING;
    for j in 0..g {
        for i in 0..g {
            let mut rng = Rng::for_stream(options.seed, u64::from(j * g + i));
            let jitter = DVec3::new(rng.next_f64() - 0.5, 0.0, rng.next_f64() - 0.5) * (0.3 * SPACING);
            out.push(Instance {
                translation: DVec3::new(f64::from(i) * SPACING - offset, 0.0, f64::from(j) * SPACING - offset) + jitter,
                yaw: 2.0 * PI * rng.next_f64(),
                scale: 0.8 + 0.4 * rng.next_f64(),
            });
        }
    }
    let tall_x = offset + 1.4 * SPACING;
    for t in 0..options.tall {
        let mut rng = Rng::for_stream(options.seed ^ 0x7a11, u64::from(t));
        let z =
            if options.tall == 1 { 0.0 } else { -offset + 2.0 * offset * f64::from(t) / f64::from(options.tall - 1) };
        out.push(Instance {
            translation: DVec3::new(tall_x, 0.0, z),
            yaw: -0.5 * PI + 0.6 * (rng.next_f64() - 0.5),
            scale: TALL_SCALE,
        });
    }
    out
}

// ---------------------------------------------------------------------------------------------
// glTF output
// ---------------------------------------------------------------------------------------------

/// The camera: low at the front-left corner of the field, looking across it to the tall row.
const EYE: [f64; 3] = [-3.4, 1.5, 4.2];
const TARGET: [f64; 3] = [0.6, 0.45, -0.4];
const YFOV: f64 = 0.75;
/// The point light of `dtit-build` (radiant intensity, W/sr), above the field's left half.
const LIGHT: [f64; 3] = [-1.5, 3.5, 1.0];
const LIGHT_INTENSITY: f64 = 40.0;

/// Rotation taking the camera's −Z to `forward` with +Y kept up.
fn look_rotation(forward: DVec3) -> DQuat {
    let z = -forward.normalize();
    let x = DVec3::Y.cross(z).normalize();
    let y = z.cross(x);
    DQuat::from_mat3(&DMat3::from_cols(x, y, z)).normalize()
}

/// Appends f32 little-endian values to `bin`; returns (offset, length) of the view.
fn push_f32s(bin: &mut Vec<u8>, values: impl Iterator<Item = f64>) -> (usize, usize) {
    let start = bin.len();
    for v in values {
        bin.extend_from_slice(&(v as f32).to_le_bytes());
    }
    (start, bin.len() - start)
}

fn push_u32s(bin: &mut Vec<u8>, values: impl Iterator<Item = u32>) -> (usize, usize) {
    let start = bin.len();
    for v in values {
        bin.extend_from_slice(&v.to_le_bytes());
    }
    (start, bin.len() - start)
}

/// Accessor JSON (with min/max for positions, which glTF requires).
fn accessor(view: usize, component: u32, count: usize, kind: &str, bounds: Option<([f32; 3], [f32; 3])>) -> String {
    let bounds = bounds.map_or(String::new(), |(lo, hi)| format!(", \"min\": {lo:?}, \"max\": {hi:?}"));
    format!(
        "{{\"bufferView\": {view}, \"componentType\": {component}, \"count\": {count}, \"type\": \"{kind}\"{bounds}}}"
    )
}

fn bounds(positions: &[DVec3]) -> ([f32; 3], [f32; 3]) {
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for p in positions {
        let p = p.as_vec3().to_array();
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (lo, hi)
}

fn write_gltf(
    path: &Path,
    bunny: &Mesh,
    normals: &[DVec3],
    ground: &Mesh,
    instances: &[Instance],
) -> Result<(), String> {
    let mut bin = Vec::new();
    let mut views = Vec::new();
    let mut accessors = Vec::new();
    for (mesh, normals) in [(bunny, normals.to_vec()), (ground, vec![DVec3::Y; ground.positions.len()])] {
        let count = mesh.positions.len();
        views.push((push_f32s(&mut bin, mesh.positions.iter().flat_map(|p| p.to_array())), 34962));
        accessors.push(accessor(views.len() - 1, 5126, count, "VEC3", Some(bounds(&mesh.positions))));
        views.push((push_f32s(&mut bin, normals.iter().flat_map(|n| n.to_array())), 34962));
        accessors.push(accessor(views.len() - 1, 5126, count, "VEC3", None));
        views.push((push_u32s(&mut bin, mesh.triangles.iter().flatten().copied()), 34963));
        accessors.push(accessor(views.len() - 1, 5125, mesh.triangles.len() * 3, "SCALAR", None));
    }
    let bin_name = path.with_extension("bin");
    let bin_file = bin_name.file_name().and_then(|n| n.to_str()).ok_or("output name is not UTF-8")?.to_string();

    let mut nodes = Vec::new();
    for (i, inst) in instances.iter().enumerate() {
        let q = DQuat::from_rotation_y(inst.yaw);
        nodes.push(format!(
            "{{\"name\": \"bunny{i}\", \"mesh\": 0, \"translation\": {:?}, \"rotation\": {:?}, \"scale\": {:?}}}",
            inst.translation.to_array(),
            q.to_array(),
            [inst.scale; 3]
        ));
    }
    nodes.push("{\"name\": \"ground\", \"mesh\": 1}".to_string());
    let eye = DVec3::from(EYE);
    nodes.push(format!(
        "{{\"name\": \"camera\", \"camera\": 0, \"translation\": {:?}, \"rotation\": {:?}}}",
        EYE,
        look_rotation(DVec3::from(TARGET) - eye).to_array()
    ));
    nodes.push(format!(
        "{{\"name\": \"light\", \"translation\": {LIGHT:?}, \"extensions\": {{\"KHR_lights_punctual\": {{\"light\": 0}}}}}}"
    ));

    let mut json = String::new();
    let join = |items: &[String]| items.join(",\n  ");
    let node_ids: Vec<String> = (0..nodes.len()).map(|i| i.to_string()).collect();
    let view_json: Vec<String> = views
        .iter()
        .map(|((offset, length), target)| {
            format!("{{\"buffer\": 0, \"byteOffset\": {offset}, \"byteLength\": {length}, \"target\": {target}}}")
        })
        .collect();
    let material = |name: &str, albedo: f64| {
        format!(
            "{{\"name\": \"{name}\", \"pbrMetallicRoughness\": {{\"baseColorFactor\": [{albedo}, {albedo}, {albedo}, 1.0], \
             \"metallicFactor\": 0.0, \"roughnessFactor\": 1.0}}}}"
        )
    };
    let primitive = |a: usize, material: usize| {
        format!(
            "{{\"primitives\": [{{\"attributes\": {{\"POSITION\": {a}, \"NORMAL\": {}}}, \"indices\": {}, \"material\": {material}, \"mode\": 4}}]",
            a + 1,
            a + 2
        )
    };
    writeln!(json, "{{\n \"asset\": {{\"version\": \"2.0\", \"generator\": \"relume trace/examples/large_scene.rs\"}},")
        .and_then(|_| writeln!(json, " \"extensionsUsed\": [\"KHR_lights_punctual\"],"))
        .and_then(|_| writeln!(json, " \"scene\": 0,\n \"scenes\": [{{\"name\": \"field\", \"nodes\": [{}]}}],", node_ids.join(", ")))
        .and_then(|_| writeln!(json, " \"nodes\": [\n  {}\n ],", join(&nodes)))
        .and_then(|_| {
            writeln!(
                json,
                " \"meshes\": [\n  {}, \"name\": \"bunny\"}},\n  {}, \"name\": \"ground\"}}\n ],",
                primitive(0, 0),
                primitive(3, 1)
            )
        })
        .and_then(|_| writeln!(json, " \"materials\": [\n  {},\n  {}\n ],", material("bunny_mat", 0.8), material("ground_mat", 0.6)))
        .and_then(|_| {
            writeln!(
                json,
                " \"cameras\": [{{\"name\": \"camera\", \"type\": \"perspective\", \"perspective\": {{\"yfov\": {YFOV}, \"aspectRatio\": 1.0, \"znear\": 0.01}}}}],"
            )
        })
        .and_then(|_| writeln!(json, " \"accessors\": [\n  {}\n ],", join(&accessors)))
        .and_then(|_| writeln!(json, " \"bufferViews\": [\n  {}\n ],", join(&view_json)))
        .and_then(|_| writeln!(json, " \"buffers\": [{{\"uri\": \"{bin_file}\", \"byteLength\": {}}}],", bin.len()))
        .and_then(|_| {
            writeln!(
                json,
                " \"extensions\": {{\"KHR_lights_punctual\": {{\"lights\": [{{\"name\": \"key\", \"type\": \"point\", \"color\": [1.0, 1.0, 1.0], \"intensity\": {LIGHT_INTENSITY}}}]}}}}\n}}"
            )
        })
        .map_err(|e| e.to_string())?;
    std::fs::write(&bin_name, &bin).map_err(|e| format!("{}: {e}", bin_name.display()))?;
    std::fs::write(path, json).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(())
}
