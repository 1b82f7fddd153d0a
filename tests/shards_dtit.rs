//! Sharded precompute end to end (issue 13) for `mc-render` (rows: scanlines) and `dtit-build`
//! (rows: F's pixel rows, then K's gather rows): K = 1, 2, 7 and 16 shards at 1 and 2 threads,
//! given to `shard-merge` in reverse order, merge into the bytes of the unsharded run; a whole
//! run's sidecar has no `shard` field; a missing shard is refused naming its range.

use relume_e2e::*;
use std::path::{Path, PathBuf};
use std::process::Command;

const KS: [usize; 4] = [1, 2, 7, 16];
const THREADS: [&str; 2] = ["1", "2"];

/// 16 × 16 pixels at 4 paths, depth 3, under the Cornell box's own light: 16 scanlines.
fn mc_render(out: &Path, threads: &str, extra: &[&str]) {
    run_ok(
        cmd("mc-render")
            .arg(asset("cornell/cornell_box.gltf"))
            .args(["--width", "16", "--height", "16", "--spp", "4", "--max-depth", "3", "--seed", "5"])
            .args(["--threads", threads, "-o"])
            .arg(out)
            .args(extra),
    );
}

/// 16 gathers, 8 × 8 view, 2 bounces: 64 pixel rows + 16 gather rows.
fn dtit_build(out: &Path, threads: &str, extra: &[&str]) {
    run_ok(
        cmd("dtit-build")
            .arg(asset("cornell/cornell_box.gltf"))
            .args(["--gathers", "16", "--width", "8", "--height", "8", "--bounces", "2", "--keep-top", "8"])
            .args(["--seed", "5", "--threads", threads, "-o"])
            .arg(out)
            .args(extra),
    );
}

fn merge(shards: &[PathBuf], out: &Path) -> std::process::Output {
    let mut c = cmd("shard-merge");
    c.args(shards.iter().rev()).arg("-o").arg(out);
    run_raw(&mut c)
}

/// Runs `build` for every shard of K into `dir`, merges them, and checks the bytes.
fn check_merges(dir: &Path, ext: &str, expected: &[u8], build: impl Fn(&Path, &str, &[&str])) {
    for threads in THREADS {
        for k in KS {
            let shards: Vec<PathBuf> = (0..k)
                .map(|i| {
                    let p = dir.join(format!("shard_{i}of{k}_t{threads}.{ext}"));
                    build(&p, threads, &["--shard", &format!("{i}/{k}")]);
                    p
                })
                .collect();
            let out = dir.join(format!("merged_{k}_t{threads}.{ext}"));
            let o = merge(&shards, &out);
            assert!(o.status.success(), "K = {k}: {}", String::from_utf8_lossy(&o.stderr));
            assert!(
                std::fs::read(&out).unwrap() == expected,
                "{ext}: K = {k} at {threads} thread(s) differs from whole"
            );
            if k == 7 && threads == "1" {
                let missing = merge(&[shards[..3].to_vec(), shards[4..].to_vec()].concat(), &dir.join("gap.out"));
                let err = String::from_utf8_lossy(&missing.stderr);
                assert_eq!(missing.status.code(), Some(2), "{err}");
                assert!(err.contains("missing"), "{err}");
                assert!(!dir.join("gap.out").exists());
            }
        }
    }
}

fn has_shard_field(data: &Path) -> bool {
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(formats::sidecar::sidecar_path(data)).unwrap()).unwrap();
    json.get("shard").is_some()
}

#[test]
fn mc_render_scanline_shards_merge_into_the_whole_image() {
    let dir = scratch("shards_mc_render");
    let whole = dir.join("whole.exr");
    mc_render(&whole, "2", &[]);
    assert!(!has_shard_field(&whole));
    let expected = std::fs::read(&whole).unwrap();
    check_merges(&dir, "exr", &expected, mc_render);
    // A shard's scanlines are the whole image's rows, and its sidecar says which.
    let part = dir.join("rows.exr");
    mc_render(&part, "1", &["--row-range", "5..9"]);
    assert!(has_shard_field(&part));
    let (a, b) = (formats::image::read_rgb(&whole).unwrap(), formats::image::read_rgb(&part).unwrap());
    assert_eq!((b.width, b.height), (16, 4));
    assert!(a.pixels[5 * 16..9 * 16] == b.pixels[..]);
}

#[test]
fn dtit_shards_merge_into_the_whole_model() {
    let dir = scratch("shards_dtit");
    let whole = dir.join("whole.npz");
    dtit_build(&whole, "2", &[]);
    assert!(!has_shard_field(&whole));
    let expected = std::fs::read(&whole).unwrap();
    check_merges(&dir, "npz", &expected, dtit_build);
}

#[test]
fn more_scanline_shards_than_scanlines_are_refused_before_the_work() {
    let dir = scratch("shards_mc_render_empty");
    let out = dir.join("empty.exr");
    let o = run_raw(
        Command::new(tool("mc-render"))
            .arg(asset("cornell/cornell_box.gltf"))
            .args(["--width", "4", "--height", "4", "--spp", "1", "--quiet", "--shard", "1/16", "-o"])
            .arg(&out),
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("--shard 1/16") && err.contains("4 scanlines"), "{err}");
    assert!(std::fs::read_dir(&dir).unwrap().next().is_none(), "nothing written");
}
