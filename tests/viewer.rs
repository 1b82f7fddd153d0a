//! relume-view in a real headless browser (issue 15): Debian's chromium driven over WebDriver
//! (chromedriver; a minimal client in `viewer/webdriver.rs`), WebGL2 on SwiftShader.
//!
//! On a Haar model of pixel rows (relit by the server, streamed to the page) and a vertex-row
//! SH model of the bunny (sent once as the glTF export, relit by the page's shader):
//! - `GET /frame.png` is byte for byte relight's PNG for the same rotation, map, K and exposure;
//! - the page loads and shows a first frame; a scripted pointer drag turns the map and changes
//!   the canvas;
//! - the canvas at two rotations, read back through a 2D canvas, matches relight's image: the
//!   streamed Haar frames exactly, the WebGL frames within idiff-like thresholds (the page
//!   samples each pixel on a regular 2×2 grid, relight's G-buffer on 4 jittered strata, so the
//!   silhouette pixels differ; the interiors, dot products of the same transfer with the same
//!   rotated SH lighting, agree to 8-bit rounding);
//! - frames/s as the page counts them while the map spins (printed).
//!
//! Without chromium and chromedriver, the test installs Debian's `chromium` and
//! `chromium-driver` when it runs as root (apt-get), and is skipped with one line saying why
//! otherwise or when apt-get fails. Every process it starts is killed when it ends, failing or
//! not (the guards of `viewer/webdriver.rs`).

#[path = "viewer/webdriver.rs"]
mod webdriver;

use relume_e2e::*;
use serde_json::{json, Value};
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use webdriver::{http, Browser, Killed};

/// Haar lighting terms of the streamed model's frames.
const TERMS: &str = "40";

/// Chromium and chromedriver on PATH, installed as root if missing; `Err(why)` to skip.
fn chromium_ready() -> Result<(), String> {
    let have = |name: &str| {
        Command::new("sh").arg("-c").arg(format!("command -v {name}")).output().is_ok_and(|o| o.status.success())
    };
    if have("chromium") && have("chromedriver") {
        return Ok(());
    }
    let uid = Command::new("id").arg("-u").output().map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string());
    if uid.ok().as_deref() != Some("0") {
        return Err("chromium or chromedriver missing and not root to apt-get install them".into());
    }
    let install = || {
        Command::new("apt-get")
            .args(["install", "-y", "-qq", "chromium", "chromium-driver"])
            .env("DEBIAN_FRONTEND", "noninteractive")
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success())
    };
    if !install() {
        let _ = Command::new("apt-get").args(["update", "-qq"]).stdout(Stdio::null()).stderr(Stdio::null()).status();
        if !install() {
            return Err("apt-get install chromium chromium-driver failed".into());
        }
    }
    if have("chromium") && have("chromedriver") {
        Ok(())
    } else {
        Err("chromium-driver installed no chromedriver on PATH".into())
    }
}

/// A running relume-view and its URL.
struct Server {
    url: String,
    _child: Killed,
}

fn start_viewer(args: &[&std::ffi::OsStr]) -> Server {
    let mut child = Command::new(tool("relume-view"))
        .arg("--quiet")
        .args(args)
        .args(["--port", "0", "--threads", "2"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("cannot start relume-view");
    let stdout = child.stdout.take().unwrap();
    let mut stderr = child.stderr.take().unwrap();
    let child = Killed(child);
    let mut url = String::new();
    BufReader::new(stdout).read_line(&mut url).unwrap();
    if url.trim().is_empty() {
        let mut text = String::new();
        std::io::Read::read_to_string(&mut stderr, &mut text).unwrap();
        panic!("relume-view printed no URL:\n{text}");
    }
    Server { url: url.trim().to_string(), _child: child }
}

fn courtyard() -> PathBuf {
    asset("envmaps/courtyard.exr")
}

/// relight's image of `model` at `rotate` degrees (and `extra` flags): the 8-bit sRGB pixels
/// of its PNG (formats::image::srgb8 of its EXR, which is what the PNG stores) and the PNG.
fn relight_reference(dir: &Path, model: &Path, name: &str, rotate: &str, extra: &[&str]) -> (Vec<u8>, Vec<u8>, usize) {
    let exr = dir.join(format!("{name}.exr"));
    let png = dir.join(format!("{name}.png"));
    run_ok(
        cmd("relight")
            .arg(model)
            .arg("--env")
            .arg(courtyard())
            .args(["--rotate-y", rotate])
            .args(extra)
            .arg("-o")
            .arg(&exr)
            .arg("--png")
            .arg(&png),
    );
    let image = formats::image::read_rgb(&exr).unwrap();
    (formats::image::srgb8(&image, 0.0), std::fs::read(&png).unwrap(), image.width)
}

/// The canvas's pixels as RGB bytes (drawn into a 2D canvas and read back; alpha dropped).
fn canvas_rgb(browser: &Browser, selector: &str) -> Vec<u8> {
    let script = "const c = document.querySelector(arguments[0]);
        const t = document.createElement('canvas'); t.width = c.width; t.height = c.height;
        const x = t.getContext('2d'); x.drawImage(c, 0, 0);
        return Array.from(x.getImageData(0, 0, c.width, c.height).data);";
    let rgba = browser.eval(script, json!([selector]));
    let rgba: Vec<u8> = rgba.as_array().unwrap().iter().map(|v| v.as_u64().unwrap() as u8).collect();
    rgba.chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect()
}

/// Sets the page's controls and waits until the canvas shows a frame of exactly them.
fn show(browser: &Browser, state: Value) {
    browser.eval("window.relumeView.set(arguments[0]);", json!([state]));
    browser.wait_for(
        "window.relumeView.shown === JSON.stringify(window.relumeView.state)",
        &format!("a frame of {state}"),
        20.0,
    );
}

/// idiff's per-pixel test on 8-bit images: a pixel fails when a channel differs by more
/// than `fail` (of 1); returns (failing fraction, largest difference, mean difference).
fn differences(test: &[u8], reference: &[u8]) -> (f64, f64, f64) {
    assert_eq!(test.len(), reference.len(), "image sizes differ");
    let (mut failing, mut largest, mut sum) = (0usize, 0.0f64, 0.0f64);
    for (a, b) in test.chunks_exact(3).zip(reference.chunks_exact(3)) {
        let d = (0..3).map(|c| (f64::from(a[c]) - f64::from(b[c])).abs() / 255.0).fold(0.0, f64::max);
        failing += usize::from(d > 0.02);
        largest = largest.max(d);
        sum += d;
    }
    let pixels = (test.len() / 3) as f64;
    (failing as f64 / pixels, largest, sum / pixels)
}

/// An 8-bit RGB image as binary PPM, for looking at a failure.
fn write_ppm(path: &Path, rgb: &[u8], width: usize) {
    let mut bytes = format!("P6 {width} {} 255\n", rgb.len() / 3 / width).into_bytes();
    bytes.extend_from_slice(rgb);
    std::fs::write(path, bytes).unwrap();
}

#[test]
fn the_page_relights_like_relight_in_headless_chromium() {
    let started = std::time::Instant::now();
    let dir = scratch("viewer");
    // The two models: Haar pixel rows (48², cube:8) and bunny vertex rows (sh:3).
    let t = dir.join("T.npy");
    run_ok(
        cmd("raytrace-transport")
            .arg(asset("bunny/bunny_on_plane.gltf"))
            .args([
                "--rows",
                "pixels",
                "--basis",
                "cube:8",
                "--width",
                "48",
                "--height",
                "48",
                "--pixel-samples",
                "1",
                "--texel-samples",
                "1",
                "-o",
            ])
            .arg(&t),
    );
    let haar = dir.join("W.npz");
    run_ok(cmd("wavelet-encode").arg(&t).args(["--keep-energy", "0.999", "-o"]).arg(&haar));
    let vertex = dir.join("V.npy");
    run_ok(
        cmd("raytrace-transport")
            .arg(asset("bunny/bunny_on_plane.gltf"))
            .args(["--rows", "vertices", "--basis", "sh:3", "--texel-samples", "1", "-o"])
            .arg(&vertex),
    );

    // GET /frame.png is relight's PNG, byte for byte (the server needs no browser).
    let haar_server = start_viewer(&[haar.as_os_str(), "--env".as_ref(), courtyard().as_os_str()]);
    let mut haar_refs = Vec::new();
    for rotate in ["0", "120"] {
        let (pixels, png, width) =
            relight_reference(&dir, &haar, &format!("haar_{rotate}"), rotate, &["--terms", TERMS]);
        let (status, served) =
            http("GET", &format!("{}frame.png?rotate={rotate}&map=0&terms={TERMS}", haar_server.url), None);
        assert_eq!(status, 200, "{}", String::from_utf8_lossy(&served));
        assert!(served == png, "/frame.png?rotate={rotate} differs from relight's PNG");
        haar_refs.push((rotate.parse::<f64>().unwrap(), pixels, width));
    }
    let vertex_server = start_viewer(&[
        vertex.as_os_str(),
        "--env".as_ref(),
        courtyard().as_os_str(),
        "--width".as_ref(),
        "64".as_ref(),
    ]);
    let (status, _) = http("GET", &format!("{}frame.png", vertex_server.url), None);
    assert_eq!(status, 400, "vertex models have no server frame");
    // The page's mesh is relight's glTF export of the same model, byte for byte.
    let exported = dir.join("V.gltf");
    run_ok(
        cmd("relight")
            .arg(&vertex)
            .arg("--env")
            .arg(courtyard())
            .args(["--width", "8"])
            .arg("--export-gltf")
            .arg(&exported)
            .arg("-o")
            .arg(dir.join("export.exr")),
    );
    let (status, served) = http("GET", &format!("{}model.gltf", vertex_server.url), None);
    assert_eq!(status, 200);
    assert!(served == std::fs::read(&exported).unwrap(), "/model.gltf differs from relight --export-gltf");

    // A clustered-PCA model of the same rows: its mesh is relight's export of it too (the
    // transfer read back through the CPCA synthesis).
    let labels = dir.join("labels.npy");
    run_ok(cmd("cluster").arg(&vertex).args(["--k", "4", "-o"]).arg(&labels));
    let cpca = dir.join("cpca.npz");
    run_ok(
        cmd("pca-fit")
            .arg(&vertex)
            .args(["--mode", "cpca", "--rank", "3", "--labels"])
            .arg(&labels)
            .arg("-o")
            .arg(&cpca),
    );
    let cpca_gltf = dir.join("cpca.gltf");
    run_ok(
        cmd("relight")
            .arg(&cpca)
            .arg("--env")
            .arg(courtyard())
            .args(["--width", "8", "--export-gltf"])
            .arg(&cpca_gltf)
            .arg("-o")
            .arg(dir.join("cpca.exr")),
    );
    let cpca_server = start_viewer(&[cpca.as_os_str(), "--env".as_ref(), courtyard().as_os_str()]);
    let (status, served) = http("GET", &format!("{}model.gltf", cpca_server.url), None);
    assert_eq!(status, 200);
    assert!(served == std::fs::read(&cpca_gltf).unwrap(), "CPCA /model.gltf differs from relight --export-gltf");
    drop(cpca_server);

    if let Err(why) = chromium_ready() {
        println!("viewer browser test skipped: {why}");
        return;
    }
    let browser = Browser::start((1100, 660));

    // The streamed Haar model: first frame, the drag, then two rotations exactly as relight.
    browser.open(&haar_server.url);
    browser.wait_for("window.relumeView && window.relumeView.framesDrawn > 0", "the first streamed frame", 20.0);
    show(&browser, json!({"rotate": 0, "terms": TERMS.parse::<u32>().unwrap(), "exposure": 0}));
    let before = canvas_rgb(&browser, "#frame2d");
    let canvas = browser.element("#frame2d");
    browser.drag(&canvas, 80, 0);
    browser.wait_for("window.relumeView.state.rotate > 10", "the drag turned the map", 10.0);
    browser.wait_for("window.relumeView.shown === JSON.stringify(window.relumeView.state)", "the dragged frame", 20.0);
    let dragged = canvas_rgb(&browser, "#frame2d");
    let (changed, _, _) = differences(&dragged, &before);
    assert!(changed > 0.05, "the drag changed only {:.1} % of the pixels", 100.0 * changed);
    for (rotate, reference, _) in &haar_refs {
        show(&browser, json!({"rotate": rotate}));
        let shown = canvas_rgb(&browser, "#frame2d");
        assert!(shown == *reference, "streamed Haar frame at {rotate}° differs from relight's");
    }
    browser.eval("document.getElementById('spin').checked = true; document.getElementById('spin').dispatchEvent(new Event('change'));", json!([]));
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let fps = browser.eval("return document.getElementById('fps').textContent;", json!([]));
    let ms = browser.eval("return document.getElementById('ms').textContent;", json!([]));
    println!("streamed Haar 48², K = {TERMS}: {fps} frames/s on the page, {ms} ms/frame relight");
    assert!(fps.as_str().and_then(|f| f.parse::<u32>().ok()).unwrap_or(0) >= 1, "no frames while spinning: {fps}");
    browser.eval("document.getElementById('spin').checked = false;", json!([]));

    // The vertex SH model in WebGL2: first frame, the drag, two rotations against relight.
    browser.open(&vertex_server.url);
    browser.wait_for("window.relumeView && window.relumeView.framesDrawn > 0", "the first WebGL frame", 30.0);
    let mode = browser.eval("return document.getElementById('mode').textContent;", json!([]));
    println!("vertex model: {mode}");
    show(&browser, json!({"rotate": 0, "exposure": 0}));
    let before = canvas_rgb(&browser, "#frame3d");
    let canvas = browser.element("#frame3d");
    browser.drag(&canvas, 80, 0);
    browser.wait_for("window.relumeView.state.rotate > 10", "the drag turned the map", 10.0);
    browser.wait_for("window.relumeView.shown === JSON.stringify(window.relumeView.state)", "the dragged frame", 20.0);
    let (changed, _, _) = differences(&canvas_rgb(&browser, "#frame3d"), &before);
    assert!(changed > 0.05, "the drag changed only {:.1} % of the WebGL pixels", 100.0 * changed);
    for rotate in ["0", "120"] {
        let (reference, _, _) =
            relight_reference(&dir, &vertex, &format!("vertex_{rotate}"), rotate, &["--width", "64"]);
        show(&browser, json!({"rotate": rotate.parse::<f64>().unwrap()}));
        let shown = canvas_rgb(&browser, "#frame3d");
        write_ppm(&dir.join(format!("webgl_{rotate}.ppm")), &shown, 64);
        let (failing, largest, mean) = differences(&shown, &reference);
        println!(
            "WebGL vs relight at {rotate}°: {:.2} % of pixels off by > 0.02, largest {largest:.3}, mean {mean:.4}",
            100.0 * failing
        );
        assert!(
            failing <= 0.06 && mean <= 0.008,
            "WebGL frame at {rotate}° vs relight: {:.2} % failing, mean {mean:.4}",
            100.0 * failing
        );
    }
    std::fs::write(dir.join("page.png"), browser.screenshot()).unwrap();
    println!("({:.1} s)", started.elapsed().as_secs_f64());
}

/// Frames/s delivered to the page, as the page counts them (frames received in the last
/// second), while the map spins (environment models) or the light orbits (DTIT): the issue's
/// figure for server-side relighting. Not part of `make test` (it needs a 256² model); run as
///   RELUME_VIEW_MODEL=W.npz RELUME_VIEW_ARGS="--env assets/envmaps/courtyard.exr" \
///   RELUME_VIEW_STATE='{"terms":200}' cargo test --profile ci -p relume-e2e --test viewer -- --ignored --nocapture
#[test]
#[ignore]
fn page_frame_rate() {
    let model = std::env::var("RELUME_VIEW_MODEL").expect("RELUME_VIEW_MODEL=MODEL");
    let extra = std::env::var("RELUME_VIEW_ARGS").unwrap_or_default();
    let state: Value = serde_json::from_str(&std::env::var("RELUME_VIEW_STATE").unwrap_or("{}".into())).unwrap();
    chromium_ready().expect("chromium");
    let mut args: Vec<std::ffi::OsString> = vec![model.into()];
    args.extend(extra.split_whitespace().map(Into::into));
    let server = start_viewer(&args.iter().map(|a| a.as_os_str()).collect::<Vec<_>>());
    let browser = Browser::start((1100, 700));
    browser.open(&server.url);
    browser.wait_for("window.relumeView && window.relumeView.framesDrawn > 0", "the first frame", 60.0);
    show(&browser, state);
    browser.eval(
        "for (const id of ['spin', 'orbit']) { const b = document.getElementById(id); b.checked = true; \
         b.dispatchEvent(new Event('change')); }",
        json!([]),
    );
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let mut rates = Vec::new();
    let drawn_before = browser.eval("return window.relumeView.framesDrawn;", json!([])).as_u64().unwrap();
    let start = std::time::Instant::now();
    for _ in 0..8 {
        std::thread::sleep(std::time::Duration::from_secs(1));
        let fps = browser.eval("return Number(document.getElementById('fps').textContent);", json!([]));
        rates.push(fps.as_f64().unwrap());
    }
    let drawn = browser.eval("return window.relumeView.framesDrawn;", json!([])).as_u64().unwrap() - drawn_before;
    let ms = browser.eval("return document.getElementById('ms').textContent;", json!([]));
    std::fs::create_dir_all(repo().join("target/e2e")).unwrap();
    std::fs::write(repo().join("target/e2e/viewer_frame_rate.png"), browser.screenshot()).unwrap();
    rates.sort_by(f64::total_cmp);
    println!(
        "{}: page frames/s median {:.1} (min {:.1}, max {:.1}); {drawn} frames in {:.1} s; last relight {ms} ms",
        server.url,
        rates[rates.len() / 2],
        rates[0],
        rates[rates.len() - 1],
        start.elapsed().as_secs_f64()
    );
}

/// A DTIT model's `/frame.png?light=…&aim=…` is relight's PNG, byte for byte, for the scene's
/// lights with the first one moved and aimed there (written as a LIGHTS.json); and the
/// parameters of environment maps are refused for it (400).
#[test]
fn dtit_frames_equal_relight_with_the_moved_light() {
    let dir = scratch("viewer_dtit");
    let scene = asset("cornell/cornell_box_spot.gltf");
    let model = dir.join("D.npz");
    run_ok(
        cmd("dtit-build")
            .arg(&scene)
            .args(["--gathers", "64", "--keep-top", "16", "--width", "24", "--height", "24", "-o"])
            .arg(&model),
    );
    let server = start_viewer(&[model.as_os_str()]);
    let (_, info) = http("GET", &format!("{}info.json", server.url), None);
    let info: Value = serde_json::from_slice(&info).unwrap();
    let light = &info["lights"][0];
    assert_eq!(light["type"], "spot", "{info}");
    for (position, aim) in [("0.3,0.5,0.25", "0,-1,0"), ("0.2,0.45,0.35", "0,0,-1")] {
        let parse = |t: &str| t.split(',').map(|v| v.parse::<f64>().unwrap()).collect::<Vec<_>>();
        let moved = json!([{
            "type": "spot",
            "position": parse(position),
            "direction": parse(aim),
            "color": light["color"],
            "intensity": light["intensity"],
            "innerConeAngle": light["inner_cone_angle"],
            "outerConeAngle": light["outer_cone_angle"],
        }]);
        let lights = dir.join("L.json");
        std::fs::write(&lights, moved.to_string()).unwrap();
        let out = dir.join(format!("relit_{position}.exr"));
        run_ok(cmd("relight").arg(&model).arg("--lights").arg(&lights).arg("-o").arg(&out));
        let (status, served) = http("GET", &format!("{}frame.png?light={position}&aim={aim}", server.url), None);
        assert_eq!(status, 200, "{}", String::from_utf8_lossy(&served));
        assert!(
            served == std::fs::read(out.with_extension("png")).unwrap(),
            "DTIT frame at {position} differs from relight's"
        );
    }
    let (status, _) = http("GET", &format!("{}frame.png?rotate=10", server.url), None);
    assert_eq!(status, 400);
    // `--edge-samples 0`: relight's frame from the stored view samples only, not the default's.
    let plain_server = start_viewer(&[model.as_os_str(), "--edge-samples".as_ref(), "0".as_ref()]);
    let out = dir.join("plain.exr");
    run_ok(cmd("relight").arg(&model).args(["--edge-samples", "0", "-o"]).arg(&out));
    let (status, served) = http("GET", &format!("{}frame.png", plain_server.url), None);
    assert_eq!(status, 200, "{}", String::from_utf8_lossy(&served));
    let plain = std::fs::read(out.with_extension("png")).unwrap();
    assert!(served == plain, "the --edge-samples 0 frame differs from relight's");
    let (_, default) = http("GET", &format!("{}frame.png", server.url), None);
    assert!(default != plain, "the default frame has edge samples");
    drop(plain_server);

    // In the page: a drag moves the light, and the canvas is relight's image for where it went.
    if let Err(why) = chromium_ready() {
        println!("viewer DTIT browser check skipped: {why}");
        return;
    }
    let browser = Browser::start((1100, 700));
    browser.open(&server.url);
    browser.wait_for("window.relumeView && window.relumeView.framesDrawn > 0", "the first DTIT frame", 20.0);
    let canvas = browser.element("#frame2d");
    browser.drag(&canvas, 60, -40);
    let dragged = format!(
        "window.relumeView.shown === JSON.stringify(window.relumeView.state) && window.relumeView.state.light[0] !== {}",
        light["position"][0]
    );
    browser.wait_for(&dragged, "the dragged light's frame", 20.0);
    let moved = browser.eval("return window.relumeView.state.light;", json!([]));
    let lights = json!([{
        "type": "spot",
        "position": moved,
        "direction": light["direction"],
        "color": light["color"],
        "intensity": light["intensity"],
        "innerConeAngle": light["inner_cone_angle"],
        "outerConeAngle": light["outer_cone_angle"],
    }]);
    let path = dir.join("dragged.json");
    std::fs::write(&path, lights.to_string()).unwrap();
    let out = dir.join("dragged.exr");
    run_ok(cmd("relight").arg(&model).arg("--lights").arg(&path).arg("-o").arg(&out));
    let reference = formats::image::srgb8(&formats::image::read_rgb(&out).unwrap(), 0.0);
    assert!(canvas_rgb(&browser, "#frame2d") == reference, "the page's DTIT frame at {moved} differs from relight's");
}
