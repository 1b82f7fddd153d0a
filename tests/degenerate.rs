//! Degenerate input and the messages about it (issue 11, classes 7 and 8): NaN/Inf geometry and
//! attributes, out-of-range indices, NaN/Inf flags of every tool, lights too bright for an f32
//! image, negative or too-large cluster labels, NaN model values and missing files. Each refused
//! case exits 2 with a message naming the file (or flag) and the problem, leaves no output and
//! no temp file, and does not panic; repaired cases (degenerate triangles, vertices left without
//! a triangle) exit 0 with a warning and the counts in the sidecar; no message says an OS error
//! twice; negative radiance is reported by relight.

use formats::npy::{self, NpyArray};
use relume_e2e::*;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A floor quad (two triangles facing +Y) and a small triangle above it, with `extra` lines
/// (vertices, normals, faces) after them; vertices 1–7 are valid.
fn obj(extra: &str) -> String {
    format!(
        "v -1 0 -1\nv 1 0 -1\nv 1 0 1\nv -1 0 1\nv -0.2 0.5 0\nv 0.2 0.5 0\nv 0 0.5 0.2\n\
         f 1 3 2\nf 1 4 3\nf 5 7 6\n{extra}"
    )
}

/// Every file of `dir` (names), for checking that a refused run wrote nothing, temp files included.
fn listing(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> =
        std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    names
}

/// Runs `tool` (without `--quiet`, so that warnings show) in `dir`.
fn run_in(dir: &Path, tool_name: &str, args: &[&str]) -> Output {
    run_raw(Command::new(tool(tool_name)).current_dir(dir).args(args))
}

/// Checks that `tool args…` in `dir` exits 2 with every one of `needles` in its message, adds no
/// file to `dir` (no output, no temp file), does not panic, and says no OS error twice.
fn refused(dir: &Path, tool_name: &str, args: &[&str], needles: &[&str]) -> String {
    let before = listing(dir);
    let out = run_in(dir, tool_name, args);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(2), "{tool_name} {args:?}: exit {:?}, stderr:\n{stderr}", out.status);
    for needle in needles {
        assert!(stderr.contains(needle), "{tool_name} {args:?}: expected «{needle}» in:\n{stderr}");
    }
    assert!(!stderr.contains("panicked"), "{tool_name} {args:?} panicked:\n{stderr}");
    assert_eq!(listing(dir), before, "{tool_name} {args:?} left files behind");
    says_each_os_error_once(&stderr);
    stderr
}

/// No OS error text ("… (os error N)") appears twice in one message.
fn says_each_os_error_once(stderr: &str) {
    for (at, _) in stderr.match_indices("(os error ") {
        // The OS text is the clause ending at this "(os error N)".
        let start = stderr[..at].rfind(": ").map_or(0, |i| i + 2);
        let end = at + stderr[at..].find(')').unwrap() + 1;
        let text = &stderr[start..end];
        assert_eq!(stderr.matches(text).count(), 1, "«{text}» said twice in:\n{stderr}");
    }
}

/// Writes `text` to `dir/name` and returns the name.
fn write(dir: &Path, name: &str, text: &str) -> String {
    std::fs::write(dir.join(name), text).unwrap();
    name.to_string()
}

const TRANSPORT: [&str; 8] = ["--rows", "vertices", "--basis", "sh:2", "--texel-samples", "1", "-o", "T.npy"];

fn transport_args(scene: &str) -> Vec<&str> {
    let mut args = vec![scene];
    args.extend(TRANSPORT);
    args
}

#[test]
fn non_finite_geometry_and_bad_indices_are_refused_naming_the_file_and_vertex() {
    let dir = scratch("degenerate_geometry");
    for (name, extra, needles) in [
        (
            "nan_position.obj",
            "v nan 0 0\nf 1 2 8\n",
            &["nan_position.obj", "1 of 8 vertices", "NaN or infinite position", "vertex 7"][..],
        ),
        (
            "inf_position.obj",
            "v 0 inf 0\nv 0 -inf 1\nf 8 9 1\n",
            &["inf_position.obj", "2 of 9 vertices", "position", "vertex 7"],
        ),
        ("bad_index.obj", "f 1 2 99\n", &["bad_index.obj"]),
    ] {
        let scene = write(&dir, name, &obj(extra));
        refused(&dir, "raytrace-transport", &transport_args(&scene), needles);
    }
    // Normals: every vertex has one, the last one NaN.
    let mut normals = String::new();
    for _ in 0..7 {
        normals.push_str("vn 0 1 0\n");
    }
    normals.push_str("vn nan 1 0\n");
    let faces = "v 0 0.2 0\nf 1//1 3//3 2//2\nf 1//1 4//4 3//3\nf 5//5 7//7 6//6\nf 1//1 2//2 8//8\n";
    let text =
        format!("v -1 0 -1\nv 1 0 -1\nv 1 0 1\nv -1 0 1\nv -0.2 0.5 0\nv 0.2 0.5 0\nv 0 0.5 0.2\n{normals}{faces}");
    let scene = write(&dir, "nan_normal.obj", &text);
    refused(&dir, "raytrace-transport", &transport_args(&scene), &["nan_normal.obj", "NaN or infinite normal"]);
    // Albedo: a material whose Kd is NaN.
    write(&dir, "nan.mtl", "newmtl bad\nKd nan 0.5 0.5\n");
    let scene = write(&dir, "nan_albedo.obj", &format!("mtllib nan.mtl\nusemtl bad\n{}", obj("")));
    refused(&dir, "raytrace-transport", &transport_args(&scene), &["nan_albedo.obj", "albedo"]);
    // The same refusal from every tool that loads a scene.
    let scene = write(&dir, "nan_mc.obj", &obj("v nan 0 0\nf 1 2 8\n"));
    refused(
        &dir,
        "mc-render",
        &[&scene, "--env", &asset("envmaps/courtyard.exr").to_string_lossy(), "-o", "out.exr"],
        &["nan_mc.obj", "NaN or infinite position"],
    );
}

#[test]
fn degenerate_triangles_are_dropped_with_a_warning_and_counted_and_lone_vertices_are_black() {
    let dir = scratch("degenerate_repair");
    // Vertex 8 is used only by a zero-area triangle (collinear with 1 and 2). (An OBJ vertex
    // that no face names is not loaded at all: tobj numbers the vertices the faces use.)
    let scene = write(&dir, "repair.obj", &obj("v 3 0 -1\nv 5 5 5\nf 1 2 8\n"));
    let out = run_in(&dir, "raytrace-transport", &transport_args(&scene));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("warning: repair.obj: 1 degenerate triangle(s)"), "{stderr}");
    assert!(stderr.contains("repair.obj: 1 vertex/vertices belong to no triangle"), "{stderr}");
    let sidecar: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("T.npy.json")).unwrap()).unwrap();
    let repairs = &sidecar["scene"]["repairs"];
    assert_eq!(repairs["degenerate_triangles"], 1, "{sidecar}");
    assert_eq!(repairs["vertices_without_triangles"], 1, "{sidecar}");
    assert_eq!(repairs["normals_recomputed"], 0, "{sidecar}");
    // The lone vertex's row is zero (not lit as an upward-facing point); the others are lit.
    let t = npy::read_matrix(&dir.join("T.npy")).unwrap();
    assert_eq!(t.rows, 8);
    let row = |r: usize| &t.data[r * t.cols..(r + 1) * t.cols];
    assert!(row(7).iter().all(|&v| v == 0.0), "row 7: {:?}", row(7));
    for r in 0..7 {
        assert!(row(r)[0] > 0.0, "row {r} should see the sky: {:?}", row(r));
    }
    // A clean scene's sidecar has no repairs entry, and its run says nothing of repairs.
    let clean = write(&dir, "clean.obj", &obj(""));
    let out = run_in(&dir, "raytrace-transport", &transport_args(&clean));
    assert!(out.status.success());
    assert!(!String::from_utf8_lossy(&out.stderr).contains("warning"));
    let text = std::fs::read_to_string(dir.join("T.npy.json")).unwrap();
    assert!(!text.contains("repairs"), "{text}");
}

#[test]
fn nan_and_infinite_float_flags_are_refused_naming_the_flag() {
    let dir = scratch("degenerate_flags");
    // Every f32/f64 flag of the eight tools; the rest of each command line need not be valid:
    // the value is refused while parsing, before anything is read.
    let cases: [(&str, &[&str], &str); 13] = [
        ("relight", &["m.npy", "--env", "e.exr", "-o", "o.exr", "--rotate-y", "NaN"], "--rotate-y"),
        ("relight", &["m.npy", "--env", "e.exr", "-o", "o.exr", "--exposure", "inf"], "--exposure"),
        ("mc-render", &["s.gltf", "--env", "e.exr", "-o", "o.exr", "--rotate-y", "nan"], "--rotate-y"),
        ("mc-render", &["s.gltf", "--env", "e.exr", "-o", "o.exr", "--exposure", "1e39"], "--exposure"),
        ("img-compare", &["a.exr", "b.exr", "--exposure=-inf"], "--exposure"),
        ("img-compare", &["a.exr", "b.exr", "--max-rel-rmse", "NaN"], "--max-rel-rmse"),
        ("cluster", &["T.npy", "--k", "2", "-o", "L.npy", "--tol", "NaN"], "--tol"),
        ("pca-fit", &["T.npy", "--mode", "pca", "--energy", "nan", "-o", "M.npz"], "--energy"),
        ("pca-fit", &["T.npy", "--mode", "pca", "--rank", "1", "--tol", "inf", "-o", "M.npz"], "--tol"),
        ("wavelet-encode", &["T.npy", "--keep-energy", "NaN", "-o", "W.npz"], "--keep-energy"),
        ("wavelet-encode", &["T.npy", "--threshold", "inf", "-o", "W.npz"], "--threshold"),
        ("dtit-build", &["s.gltf", "--gathers", "16", "--keep-energy", "NaN", "-o", "D.npz"], "--keep-energy"),
        (
            "raytrace-transport",
            &["s.obj", "--rows", "vertices", "--basis", "sh:2", "-o", "T.npy", "--bounce-tolerance", "1e400"],
            "--bounce-tolerance",
        ),
    ];
    for (tool_name, args, flag) in cases {
        let stderr = refused(&dir, tool_name, args, &[flag]);
        assert!(
            stderr.contains("NaN is not") || stderr.contains("infinity is not") || stderr.contains("out of range"),
            "{tool_name} {args:?}: {stderr}"
        );
    }
}

#[test]
fn lights_too_bright_for_an_image_are_refused_naming_the_light() {
    let dir = scratch("degenerate_lights");
    write(&dir, "LIGHTS.json", r#"[{"type": "point", "position": [0, 1, 0], "intensity": 1e38}]"#);
    let scene = asset("cornell/cornell_box.gltf");
    let scene = scene.to_string_lossy();
    refused(
        &dir,
        "mc-render",
        &[&scene, "--lights", "LIGHTS.json", "-o", "out.exr", "--width", "8", "--height", "8"],
        &["LIGHTS.json", "light 0", "intensity 1.000e38", "exceeds the largest radiant intensity"],
    );
    // The same light in the glTF itself (KHR_lights_punctual): the scene file is named.
    let text = std::fs::read_to_string(asset("cornell/cornell_box.gltf")).unwrap();
    assert!(text.contains("\"intensity\": 0.5"));
    std::fs::copy(asset("cornell/cornell_box.bin"), dir.join("cornell_box.bin")).unwrap();
    write(&dir, "bright.gltf", &text.replacen("\"intensity\": 0.5", "\"intensity\": 1e38", 1));
    refused(
        &dir,
        "dtit-build",
        &["bright.gltf", "--gathers", "16", "--keep-top", "4", "--width", "8", "--height", "8", "-o", "D.npz"],
        &["bright.gltf", "exceeds the largest radiant intensity"],
    );
}

/// A 4 × 3 matrix with a sidecar-less `.npy`, and `labels` as int32 labels beside it.
fn matrix_and_labels(dir: &Path, labels: &[i32]) {
    let data: Vec<f32> = (0..12).map(|i| (i as f32).sin()).collect();
    npy::write_array(&dir.join("X.npy"), &NpyArray { shape: vec![4, 3], data }).unwrap();
    npy::write_array(&dir.join("L.npy"), &NpyArray { shape: vec![labels.len()], data: labels.to_vec() }).unwrap();
}

#[test]
fn bad_labels_are_blamed_on_the_labels_file() {
    let dir = scratch("degenerate_labels");
    for (labels, needle) in [
        (&[0, -1, 0, 1][..], "label -1 at row 1 is negative"),
        (&[0, 1, 2_000_000_000, 1], "not below the row count 4"),
    ] {
        matrix_and_labels(&dir, labels);
        let stderr = refused(
            &dir,
            "pca-fit",
            &["X.npy", "--mode", "cpca", "--labels", "L.npy", "--rank", "1", "-o", "M.npz"],
            &["--labels L.npy", needle],
        );
        assert!(!stderr.contains("X.npy: cannot fit"), "the matrix is not to blame: {stderr}");
    }
}

/// A copy of the golden cube:4 pixel-row transport (16 × 16 pixels) in `dir`, with `edit`
/// applied to its values.
fn transport_copy(dir: &Path, edit: impl FnOnce(&mut [f32])) -> PathBuf {
    let golden = repo().join("tests/golden/transport_cube4_pixels.npy");
    let mut t = npy::read_matrix(&golden).unwrap();
    edit(&mut t.data);
    let path = dir.join("T.npy");
    npy::write_array(&path, &NpyArray { shape: vec![t.rows, t.cols], data: t.data }).unwrap();
    std::fs::copy(repo().join("tests/golden/transport_cube4_pixels.npy.json"), dir.join("T.npy.json")).unwrap();
    path
}

#[test]
fn a_nan_model_value_is_refused_at_load_naming_the_file_and_index() {
    let dir = scratch("degenerate_model");
    transport_copy(&dir, |data| data[5 * 96 + 7] = f32::NAN);
    let env = asset("envmaps/courtyard.exr");
    refused(
        &dir,
        "relight",
        &["T.npy", "--env", &env.to_string_lossy(), "-o", "out.exr"],
        &["model T.npy", "row 5, column 7 is NaN"],
    );
}

#[test]
fn negative_radiance_is_reported_in_the_summary_and_the_sidecar() {
    let dir = scratch("degenerate_negative");
    let env = asset("envmaps/courtyard.exr");
    let env = env.to_string_lossy();
    let stats = |dir: &Path| -> serde_json::Value {
        let text = std::fs::read_to_string(dir.join("out.exr.json")).unwrap();
        serde_json::from_str::<serde_json::Value>(&text).unwrap()["statistics"]["negative_radiance"].clone()
    };
    // The transport as computed: no negative value.
    transport_copy(&dir, |_| {});
    let out = run_ok(Command::new(tool("relight")).current_dir(&dir).args(["T.npy", "--env", &env, "-o", "out.exr"]));
    // The summary states the count also when it is zero (issue 14: the relight summary counts
    // negative pixels in every run).
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("; 0 negative pixel(s)") && !stderr.contains("negative value"), "{stderr}");
    assert_eq!(stats(&dir)["values"], 0);
    // Negated (a stand-in for SH ringing): every lit pixel is negative, and relight says so.
    let mut lit_rows = 0;
    transport_copy(&dir, |data| {
        lit_rows = data.chunks(96).filter(|r| r.iter().any(|&v| v > 0.0)).count();
        data.iter_mut().for_each(|v| *v = -*v);
    });
    let out = run_ok(Command::new(tool("relight")).current_dir(&dir).args(["T.npy", "--env", &env, "-o", "out.exr"]));
    let stderr = String::from_utf8_lossy(&out.stderr);
    let expected = format!("{} negative value(s) in {lit_rows} pixel(s), most negative", 3 * lit_rows);
    assert!(lit_rows > 0 && stderr.contains(&expected), "expected «{expected}» in:\n{stderr}");
    let found = stats(&dir);
    assert_eq!(found["pixels"], lit_rows, "{found}");
    assert!(found["most_negative"].as_f64().unwrap() < 0.0, "{found}");
}

#[test]
fn a_missing_file_is_named_once_with_one_os_error() {
    let dir = scratch("degenerate_missing");
    for (tool_name, args) in [
        ("relight", &["missing.npy", "--env", "e.exr", "-o", "o.exr"][..]),
        ("cluster", &["missing.npy", "--k", "2", "-o", "L.npy"]),
        ("img-compare", &["missing.exr", "other.exr"]),
        ("wavelet-encode", &["missing.npy", "--keep-top", "4", "-o", "W.npz"]),
        ("pca-fit", &["missing.npy", "--mode", "pca", "--rank", "1", "-o", "M.npz"]),
        ("raytrace-transport", &["missing.gltf", "--rows", "vertices", "--basis", "sh:2", "-o", "T.npy"]),
    ] {
        let stderr = refused(&dir, tool_name, args, &["missing."]);
        assert!(stderr.contains("No such file or directory"), "{tool_name}: {stderr}");
    }
}
