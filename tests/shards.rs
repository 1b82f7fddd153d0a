//! Sharded precompute (issue 13): `raytrace-transport --shard I/K` (and `--row-range A..B`)
//! computes a contiguous range of outputs, `shard-merge` joins the shards, and the merged data
//! file must be byte-identical to the unsharded run's, at every K and thread count:
//!
//! - pixel rows of the Cornell box (coloured: three rows per pixel) with `--bounces auto`, whose
//!   pilot pass and bounce paths would change the rows if a shard saw only its own outputs;
//! - vertex rows of the bunny (one row per vertex), also as explicit `--row-range`s;
//! - the same with the pilot run once and `--bounces N` given to every shard (`--help`'s
//!   recipe for many shards);
//! - the vertex shards wavelet-encoded one by one and merged as CSR rows, against
//!   `wavelet-encode` of the unsharded matrix (the dense matrix never exists whole).
//!
//! K = 1, 2, 7, 16 at `--threads 1` and `2` (the shards of one K at one count; the unsharded
//! run at 2). Sizes are small (a 16-pixel-wide image, cube:4) so that the 100-odd runs stay
//! within seconds.

use relume_e2e::*;
use serde_json::Value;
use std::path::{Path, PathBuf};

const KS: [usize; 4] = [1, 2, 7, 16];
const THREADS: [usize; 2] = [1, 2];

fn pixel_rows() -> Vec<String> {
    let scene = asset("cornell/cornell_box.gltf").display().to_string();
    [&scene, "--rows", "pixels", "--basis", "cube:4", "--width", "16", "--bounces", "auto", "--bounce-samples", "8"]
        .map(String::from)
        .to_vec()
}

fn vertex_rows() -> Vec<String> {
    let scene = asset("bunny/bunny_on_plane.gltf").display().to_string();
    [&scene, "--rows", "vertices", "--basis", "cube:4"].map(String::from).to_vec()
}

fn transport(args: &[String], extra: &[&str], out: &Path) {
    run_ok(cmd("raytrace-transport").args(args).args(extra).arg("-o").arg(out));
}

fn sidecar(data: &Path) -> Value {
    let mut name = data.as_os_str().to_owned();
    name.push(".json");
    serde_json::from_slice(&std::fs::read(PathBuf::from(name)).unwrap()).unwrap()
}

fn merge(shards: &[PathBuf], out: &Path) {
    run_ok(cmd("shard-merge").args(shards).arg("-o").arg(out));
}

fn assert_same_bytes(a: &Path, b: &Path, what: &str) {
    let (x, y) = (std::fs::read(a).unwrap(), std::fs::read(b).unwrap());
    assert!(x == y, "{what}: {} ({} bytes) differs from {} ({} bytes)", a.display(), x.len(), b.display(), y.len());
}

/// The K shards of `args` at `threads`, written to `dir` (given to the merge in reverse order),
/// checked for one job digest and ranges that tile the outputs.
fn shards(args: &[String], dir: &Path, k: usize, threads: usize) -> Vec<PathBuf> {
    std::fs::create_dir_all(dir).unwrap();
    let mut files = Vec::new();
    let mut job = None;
    let mut next = 0;
    for i in 0..k {
        let out = dir.join(format!("k{k}_t{threads}_{i}.npy"));
        transport(args, &["--shard", &format!("{i}/{k}"), "--threads", &threads.to_string()], &out);
        let info = sidecar(&out)["shard"].clone();
        assert_eq!(info["start"], next, "{}: shards tile the outputs in order", out.display());
        next = info["end"].as_u64().unwrap();
        assert_eq!(info["selection"], format!("{i}/{k}"));
        assert!(sidecar(&out)["parameters"].get("shard").is_none(), "the selection stays out of the parameters");
        let digest = info["job"].as_str().unwrap().to_string();
        assert_eq!(job.get_or_insert_with(|| digest.clone()), &digest, "one job digest for every shard");
        files.push(out);
    }
    files.reverse();
    files
}

/// Every K at every thread count merges into the unsharded bytes; the merged sidecar is the
/// whole run's (same rows and shape, no shard field, counts summed).
fn merged_equals_unsharded(name: &str, args: &[String]) -> (PathBuf, Vec<PathBuf>) {
    let dir = scratch(name);
    let whole = dir.join("whole.npy");
    transport(args, &["--threads", "2"], &whole);
    let whole_side = sidecar(&whole);
    let mut seven = Vec::new();
    for k in KS {
        for threads in THREADS {
            let files = shards(args, &dir, k, threads);
            let merged = dir.join(format!("merged_k{k}_t{threads}.npy"));
            merge(&files, &merged);
            assert_same_bytes(&merged, &whole, &format!("{name}: K = {k}, --threads {threads}"));
            let side = sidecar(&merged);
            assert!(side.get("shard").is_none(), "a merged output is whole");
            for key in ["kind", "rows", "shape", "channels", "basis"] {
                assert_eq!(side[key], whole_side[key], "{name}: merged sidecar's {key}");
            }
            for key in ["rows", "outputs", "camera_rays", "bounces"] {
                assert_eq!(side["statistics"][key], whole_side["statistics"][key], "{name}: statistics.{key}");
            }
            if k == 7 && threads == 2 {
                seven = files;
            }
        }
    }
    (dir, seven)
}

#[test]
fn pixel_row_shards_with_auto_bounces_merge_into_the_unsharded_bytes() {
    let args = pixel_rows();
    let (dir, _) = merged_equals_unsharded("shards_pixels", &args);

    // The recipe of --help for many shards: the pilot once (one output), then --bounces N in
    // every shard: the same bytes as the auto run.
    let pilot = dir.join("pilot.npy");
    transport(&args, &["--row-range", "0..1"], &pilot);
    let n = sidecar(&pilot)["statistics"]["bounces"].as_u64().unwrap();
    assert!(n > 0, "the Cornell box's pilot chooses some bounces");
    let fixed: Vec<String> = args.iter().map(|a| if a == "auto" { n.to_string() } else { a.clone() }).collect();
    let files = shards(&fixed, &dir.join("fixed"), 3, 2);
    let merged = dir.join("merged_fixed.npy");
    merge(&files, &merged);
    assert_same_bytes(&merged, &dir.join("whole.npy"), "shards at the pilot's --bounces N");
}

#[test]
fn vertex_row_shards_and_their_wavelet_encodings_merge_into_the_unsharded_bytes() {
    let args = vertex_rows();
    let (dir, seven) = merged_equals_unsharded("shards_vertices", &args);
    let whole = dir.join("whole.npy");

    // Explicit ranges, uneven and given out of order.
    let ranges = ["1000..6064", "0..1", "1..1000"];
    let files: Vec<PathBuf> = ranges
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let out = dir.join(format!("range_{i}.npy"));
            transport(&args, &["--row-range", r], &out);
            out
        })
        .collect();
    let merged = dir.join("merged_ranges.npy");
    merge(&files, &merged);
    assert_same_bytes(&merged, &whole, "vertex rows in --row-range shards");

    // Wavelet-encoded shards, joined as CSR rows, against the encoding of the whole matrix.
    let encode = |input: &Path, out: &Path| {
        run_ok(cmd("wavelet-encode").arg(input).args(["--keep-top", "12"]).arg("-o").arg(out));
    };
    let whole_npz = dir.join("whole.npz");
    encode(&whole, &whole_npz);
    let mut encoded = Vec::new();
    for shard in &seven {
        let out = shard.with_extension("npz");
        encode(shard, &out);
        let info = sidecar(&out)["shard"].clone();
        assert_eq!(info["start"], sidecar(shard)["shard"]["start"], "the CSR shard holds the transport shard's rows");
        assert_ne!(info["content_hash"], sidecar(shard)["shard"]["content_hash"], "its own file's digest");
        encoded.push(out);
    }
    let merged_npz = dir.join("merged.npz");
    merge(&encoded, &merged_npz);
    assert_same_bytes(&merged_npz, &whole_npz, "wavelet-encoded shards");
    assert_eq!(sidecar(&merged_npz)["kind"], "wavelet-transport");
    assert_eq!(sidecar(&merged_npz)["shape"], sidecar(&whole_npz)["shape"]);
}
