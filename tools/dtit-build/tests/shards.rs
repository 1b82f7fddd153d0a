//! Sharded precompute: the shards of `dtit-build --shard I/K` (and `--row-range`), joined by
//! `dtit_build::shard::merge`, are byte for byte the whole run's model at any K and thread
//! count; a shard set with a gap, an overlap, another job's shard or a damaged file is refused
//! naming the shard, and writes nothing.

use dtit_build::shard::{merge, DtitShard};
use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_dtit-build");

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("dtit-build-shards").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// 64 pixels + 16 gather rows (bounces 2): 80 rows.
fn build(out: &Path, seed: &str, threads: &str, extra: &[&str]) {
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/cornell/cornell_box.gltf");
    let o = Command::new(BIN)
        .arg(scene)
        .args(["--gathers", "16", "--width", "8", "--height", "8", "--bounces", "2", "--keep-top", "8"])
        .args(["--seed", seed, "--threads", threads, "--quiet", "-o"])
        .arg(out)
        .args(extra)
        .output()
        .unwrap();
    assert!(o.status.success(), "{extra:?}: {}", String::from_utf8_lossy(&o.stderr));
}

fn shards(dir: &Path, k: usize, seed: &str, threads: &str) -> Vec<PathBuf> {
    (0..k)
        .map(|i| {
            let p = dir.join(format!("s{seed}_{i}of{k}_t{threads}.npz"));
            build(&p, seed, threads, &["--shard", &format!("{i}/{k}")]);
            p
        })
        .collect()
}

fn refs(paths: &[PathBuf]) -> Vec<&Path> {
    paths.iter().map(PathBuf::as_path).collect()
}

#[test]
fn merged_shards_are_the_whole_model_byte_for_byte_at_any_k_and_thread_count() {
    let dir = scratch("identity");
    let whole = dir.join("whole.npz");
    build(&whole, "3", "2", &[]);
    let expected = std::fs::read(&whole).unwrap();
    for threads in ["1", "2"] {
        for k in [1, 2, 7, 16] {
            let parts = shards(&dir, k, "3", threads);
            let out = dir.join(format!("merged_{k}_t{threads}.npz"));
            let merged = merge(&refs(&parts), &out).unwrap();
            assert_eq!(merged.rows, 80);
            assert!(
                std::fs::read(&out).unwrap() == expected,
                "K = {k}, {threads} thread(s): merged differs from whole"
            );
        }
    }
    // Explicit ranges, one inside the pixels, one across pixels and gathers, one of gathers.
    let ranges: Vec<PathBuf> = ["0..30", "30..70", "70..80"]
        .iter()
        .map(|r| {
            let p = dir.join(format!("range_{r}.npz"));
            build(&p, "3", "1", &["--row-range", r]);
            p
        })
        .collect();
    let out = dir.join("merged_ranges.npz");
    merge(&refs(&ranges), &out).unwrap();
    assert!(std::fs::read(&out).unwrap() == expected, "--row-range shards differ from whole");
    let mid = DtitShard::load(&ranges[1]).unwrap();
    assert_eq!((mid.final_gather.rows, mid.bounce.as_ref().unwrap().rows), (34, 6));
    let sidecar: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("range_30..70.npz.json")).unwrap()).unwrap();
    let info = &sidecar["shard"];
    assert_eq!((info["start"].as_u64(), info["end"].as_u64(), info["total"].as_u64()), (Some(30), Some(70), Some(80)));
    assert_eq!(info["unit"], "rows");
    let whole_sidecar: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("whole.npz.json")).unwrap()).unwrap();
    assert!(whole_sidecar.get("shard").is_none(), "a whole run's sidecar has no shard field");
}

#[test]
fn a_single_bounce_model_has_pixel_rows_only() {
    let dir = scratch("one_bounce");
    let whole = dir.join("whole.npz");
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/cornell/cornell_box.gltf");
    let run = |out: &Path, extra: &[&str]| {
        let o = Command::new(BIN)
            .arg(&scene)
            .args(["--gathers", "16", "--width", "8", "--height", "4", "--keep-top", "4", "--quiet", "-o"])
            .arg(out)
            .args(extra)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    run(&whole, &[]);
    let parts: Vec<PathBuf> = (0..3)
        .map(|i| {
            let p = dir.join(format!("s{i}.npz"));
            run(&p, &["--shard", &format!("{i}/3")]);
            p
        })
        .collect();
    let last = DtitShard::load(&parts[2]).unwrap();
    assert_eq!((last.rows.clone(), last.total_rows, last.bounce.is_none()), (21..32, 32, true));
    let out = dir.join("merged.npz");
    merge(&refs(&parts), &out).unwrap();
    assert!(std::fs::read(&out).unwrap() == std::fs::read(&whole).unwrap());
}

#[test]
fn bad_shard_sets_are_refused_naming_the_shard_and_write_nothing() {
    let dir = scratch("bad");
    let parts = shards(&dir, 4, "3", "2");
    let other = shards(&dir, 4, "4", "2");
    let truncated = dir.join("truncated.npz");
    let bytes = std::fs::read(&parts[2]).unwrap();
    std::fs::write(&truncated, &bytes[..bytes.len() / 2]).unwrap();
    let p = |i: usize| parts[i].as_path();
    let name = |q: &Path| q.display().to_string();
    let cases: Vec<(Vec<&Path>, String, &str)> = vec![
        (vec![p(0), p(1), p(3)], name(p(3)), "rows 40..60 are missing"),
        (vec![p(0), p(1), p(1), p(2), p(3)], name(p(1)), "held twice"),
        (vec![p(1), p(2), p(3)], name(p(1)), "rows 0..20 are missing"),
        (vec![p(0), p(1), p(2)], name(p(2)), "rows 60..80 are missing"),
        (vec![p(0), other[1].as_path(), p(2), p(3)], name(&other[1]), "not the same job"),
        (vec![p(0), p(1), &truncated, p(3)], name(&truncated), ""),
        (vec![], String::new(), "no DTIT shard"),
    ];
    for (set, blamed, why) in cases {
        let out = dir.join("merged.npz");
        let err = merge(&set, &out).unwrap_err().to_string();
        assert!(err.contains(&blamed) && err.contains(why), "{set:?}: {err:?} should name {blamed} and say {why:?}");
        let left: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with("merged") || n.contains(".tmp"))
            .collect();
        assert!(left.is_empty(), "{set:?}: left {left:?}");
    }
}
