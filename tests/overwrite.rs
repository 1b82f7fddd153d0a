//! No output may destroy an input (issue 11, class 1): every tool refuses, before any work,
//! an output (data, sidecar, PNG, timings, report) that is one of its inputs — by the same
//! path, another spelling of it, or a hard link — or that another output of the same run also
//! names. Each case must exit 2, say which output and which input, and leave every input
//! byte-identical (a regression of `wavelet-encode T.npy -o T.npy` replacing the transport and
//! its sidecar with exit 0).

use relume_e2e::*;
use std::path::{Path, PathBuf};

/// A scratch directory holding copies of everything a tool may read: the bunny scene, the
/// courtyard map, a small cube:4 pixel-row transport with its sidecar, and two images.
fn fixtures(name: &str) -> PathBuf {
    let dir = scratch(name);
    for f in ["bunny_on_plane.gltf", "bunny_on_plane.bin"] {
        std::fs::copy(asset(&format!("bunny/{f}")), dir.join(f)).unwrap();
    }
    std::fs::copy(asset("envmaps/courtyard.exr"), dir.join("env.exr")).unwrap();
    let golden = repo().join("tests/golden");
    std::fs::copy(golden.join("transport_cube4_pixels.npy"), dir.join("T.npy")).unwrap();
    std::fs::copy(golden.join("transport_cube4_pixels.npy.json"), dir.join("T.npy.json")).unwrap();
    std::fs::copy(golden.join("relight_cube4_pixels.exr"), dir.join("a.exr")).unwrap();
    std::fs::copy(golden.join("relight_cube4_pixels.exr"), dir.join("b.exr")).unwrap();
    std::fs::create_dir_all(dir.join("sub")).unwrap();
    let _ = std::fs::remove_file(dir.join("link.npy"));
    std::fs::hard_link(dir.join("T.npy"), dir.join("link.npy")).unwrap();
    dir
}

/// Every file in `dir` with its bytes, to check that a refused run changed nothing.
fn snapshot(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .map(|p| {
            let bytes = std::fs::read(&p).unwrap();
            (p, bytes)
        })
        .collect();
    files.sort();
    files
}

/// Runs `tool args…` in `dir` and checks that it is refused for `why` with nothing changed.
fn refused(dir: &Path, tool_name: &str, args: &[&str], why: &str) {
    let before = snapshot(dir);
    let out = run_raw(cmd(tool_name).current_dir(dir).args(args));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{tool_name} {args:?}: exit {:?}, stderr:\n{stderr}", out.status);
    assert!(stderr.contains(why), "{tool_name} {args:?}: expected «{why}» in:\n{stderr}");
    assert!(!stderr.contains("panicked"), "{tool_name} {args:?} panicked:\n{stderr}");
    let after = snapshot(dir);
    assert_eq!(
        before.iter().map(|(p, _)| p).collect::<Vec<_>>(),
        after.iter().map(|(p, _)| p).collect::<Vec<_>>(),
        "{tool_name} {args:?} created or removed files"
    );
    for ((p, a), (_, b)) in before.iter().zip(&after) {
        assert!(a == b, "{tool_name} {args:?} changed {}", p.display());
    }
}

const INPUT: &str = "would destroy the input";
const TWICE: &str = "another output of the same run";

#[test]
fn no_tool_writes_over_its_input() {
    let d = fixtures("overwrite");
    let scene = "bunny_on_plane.gltf";
    let cases: &[(&str, &[&str], &str)] = &[
        // The transport itself, under its own name, another spelling and a hard link.
        ("wavelet-encode", &["T.npy", "--keep-top", "4", "-o", "T.npy"], INPUT),
        ("wavelet-encode", &["T.npy", "--keep-top", "4", "-o", "sub/../T.npy"], INPUT),
        ("wavelet-encode", &["T.npy", "--keep-top", "4", "-o", "link.npy"], INPUT),
        ("relight", &["T.npy", "--env", "env.exr", "-o", "T.npy"], INPUT),
        ("relight", &["T.npy", "--env", "env.exr", "-o", "out.exr", "--png", "env.exr"], INPUT),
        ("relight", &["T.npy", "--env", "env.exr", "-o", "out.exr", "--timings", "T.npy.json"], INPUT),
        ("relight", &["T.npy", "--env", "env.exr", "-o", "out.exr", "--timings", "out.exr"], TWICE),
        ("relight", &["T.npy", "--env", "env.exr", "-o", "out.exr", "--png", "out.exr.json"], TWICE),
        ("cluster", &["T.npy", "--k", "2", "-o", "T.npy"], INPUT),
        ("cluster", &["T.npy", "--k", "2", "-o", "link.npy"], INPUT),
        ("pca-fit", &["T.npy", "--mode", "pca", "--rank", "2", "-o", "T.npy"], INPUT),
        ("raytrace-transport", &[scene, "--rows", "vertices", "--basis", "cube:4", "-o", scene], INPUT),
        (
            "raytrace-transport",
            &[scene, "--rows", "vertices", "--basis", "cube:4", "-o", "./bunny_on_plane.gltf"],
            INPUT,
        ),
        ("mc-render", &[scene, "--env", "env.exr", "--width", "8", "--height", "8", "-o", "env.exr"], INPUT),
        (
            "mc-render",
            &[scene, "--env", "env.exr", "--width", "8", "--height", "8", "-o", "o.exr", "--png", "o.exr"],
            TWICE,
        ),
        ("dtit-build", &[scene, "--gathers", "16", "--keep-top", "4", "-o", scene], INPUT),
        ("img-compare", &["a.exr", "b.exr", "--json", "b.exr"], INPUT),
        ("img-compare", &["a.exr", "b.exr", "--side-by-side", "a.exr"], INPUT),
    ];
    for (tool_name, args, why) in cases {
        refused(&d, tool_name, args, why);
    }
}

#[test]
fn dtit_images_beside_the_output_are_checked_too() {
    let d = fixtures("overwrite_dtit");
    for f in ["cornell_box.gltf", "cornell_box.bin", "moving_lights.json"] {
        std::fs::copy(asset(&format!("cornell/{f}")), d.join(f)).unwrap();
    }
    let built = run_raw(cmd("dtit-build").current_dir(&d).args([
        "cornell_box.gltf",
        "--gathers",
        "16",
        "--keep-top",
        "4",
        "--width",
        "8",
        "--height",
        "8",
        "-o",
        "m.npz",
    ]));
    assert!(built.status.success(), "dtit-build: {}", String::from_utf8_lossy(&built.stderr));
    // Frame 0's direct image of OUT.exr is OUT.000.direct.exr: here the lights file under that name.
    std::fs::copy(d.join("moving_lights.json"), d.join("o.000.direct.exr")).unwrap();
    refused(&d, "relight", &["m.npz", "--lights", "o.000.direct.exr", "-o", "o.exr"], INPUT);
    // A frame's PNG would replace the model.
    std::fs::copy(d.join("m.npz"), d.join("f.png")).unwrap();
    refused(&d, "relight", &["f.png", "-o", "f.exr", "--sidecar", "m.npz.json"], INPUT);
    // The timings file is one of the images.
    refused(&d, "relight", &["m.npz", "-o", "t.exr", "--timings", "t.indirect.png"], TWICE);
}

#[test]
fn sidecars_and_reports_beside_an_output_are_outputs_too() {
    let d = fixtures("overwrite_beside");
    // pca-fit writes OUT.report.json beside OUT.npz: an input of that name is protected.
    std::fs::copy(d.join("T.npy"), d.join("m.report.json")).unwrap();
    refused(&d, "pca-fit", &["m.report.json", "--mode", "pca", "--rank", "2", "-o", "m.npz"], INPUT);
    // cluster writes OUT.centroids.npy beside OUT.npy.
    std::fs::copy(d.join("T.npy"), d.join("l.centroids.npy")).unwrap();
    refused(&d, "cluster", &["l.centroids.npy", "--k", "2", "-o", "l.npy"], INPUT);
    // wavelet-encode writes OUT.json: the input's own sidecar when OUT is the input's name.
    std::fs::copy(d.join("T.npy"), d.join("X.npz")).unwrap();
    refused(&d, "wavelet-encode", &["T.npy", "--keep-top", "4", "--sidecar", "X.npz.json", "-o", "X.npz"], INPUT);
}
