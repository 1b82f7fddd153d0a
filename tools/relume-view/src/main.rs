//! `relume-view`: a local web viewer of a transport model. Thin CLI over the `relume_view`
//! library: everything is read and checked before the server binds (exit 2 on a bad input,
//! nothing written), then the URL is printed on stdout and the server runs until stopped.

use anyhow::{Context, Result};
use clap::Parser;
use relume_view::content::{Inputs, Viewer};
use std::net::{IpAddr, Ipv4Addr, SocketAddr, TcpListener};
use std::path::PathBuf;
use std::process::ExitCode;

const TOOL: cli::Tool = cli::tool!("relume-view");

/// Shown after --help.
const EXAMPLES: &str = "Examples (after raytrace-transport's and wavelet-encode's):
  relume-view T.npz --env assets/envmaps/courtyard.exr --env assets/envmaps/sunrise.exr
  # any free port, the URL on stdout; a script then fetches frames
  relume-view V.npy --env assets/envmaps/courtyard.exr --port 0
  curl -o f.png 'http://127.0.0.1:PORT/frame.png?rotate=90&map=0&exposure=0'";

/// Show a transport model relighting in the browser: a local web server and one page.
///
/// Pixel-row models (dense cube, Haar with K terms, (C)PCA, DTIT) are relit by the server with
/// relight's kernels and streamed to the page; vertex-row SH models (dense or CPCA) are sent
/// once as a glTF with per-vertex transfer attributes (_PRT_SH_n) and relit by the page's
/// WebGL2 shader. Drag the canvas to turn the map (DTIT: to move the first light; shift-drag
/// aims a spot); the page shows ms/frame and frames/s.
///
/// For scripts: GET /frame.png?rotate=DEG&map=I&exposure=EV (&terms=K for Haar models;
/// &light=x,y,z and &aim=x,y,z for DTIT models, which move and aim the scene's first light)
/// is the PNG relight writes for the same arguments. /info.json describes the model. The
/// server reads only the files given here; nothing from the page names a path.
#[derive(Parser, Debug)]
#[command(name = TOOL.name, version, after_help = EXAMPLES)]
struct Args {
    /// Transport model with its sidecar MODEL.json: a dense `.npy`, a wavelet-encode `.npz`, a
    /// pca-fit `.npz` (pixel rows; or vertex rows in sh:1 to sh:4) or a dtit-build `.npz`.
    model: PathBuf,
    /// Environment map(s), lat-long EXR or HDR; the page lists them, chosen by index. Required
    /// for every kind but `dtit`.
    #[arg(long = "env", value_name = "MAP", num_args = 1..)]
    envs: Vec<PathBuf>,
    /// Scene of vertex rows and of DTIT models (default: the path in the model's sidecar);
    /// its content hash must match the sidecar's.
    #[arg(long, value_name = "SCENE")]
    scene: Option<PathBuf>,
    // The image of vertex rows, drawn by the page (pixel rows and DTIT models fix their own:
    // the flags must agree with it).
    #[command(flatten)]
    size: cli::ImageSize,
    /// DTIT models: E extra jittered camera rays at each frame's edge pixels (a square, at most
    /// 4096), as relight's --edge-samples, so that a frame is relight's image for the same E.
    /// 0 relights faster (about 1.6× at 256² under the scene's point light), from the stored
    /// view samples only [default: 9 for DTIT models].
    #[arg(long, value_name = "E")]
    edge_samples: Option<usize>,
    /// TCP port; 0 picks a free one.
    #[arg(long, value_name = "P", default_value_t = 8080)]
    port: u16,
    /// Address to listen on (another than 127.0.0.1 exposes the viewer to the network).
    #[arg(long, value_name = "ADDR", default_value_t = IpAddr::V4(Ipv4Addr::LOCALHOST))]
    bind: IpAddr,
    // `--seed` (a DTIT model's edge samples, as relight's), `--threads` (relighting), `--quiet`.
    #[command(flatten)]
    common: cli::CommonArgs,
}

fn main() -> ExitCode {
    let args = Args::parse();
    TOOL.main(|| run(&args))
}

fn run(args: &Args) -> Result<()> {
    let max_edges = models::dtit::relight::MAX_EDGE_SAMPLES as u64;
    cli::budget::at_most(
        "--edge-samples",
        args.edge_samples.unwrap_or(0) as u64,
        max_edges,
        "extra camera rays per edge pixel",
    )?;
    let pool: &'static rayon::ThreadPool = Box::leak(Box::new(args.common.thread_pool()?));
    let mut files = cli::RunFiles::new().input(&args.model);
    for input in args.envs.iter().chain(&args.scene) {
        files = files.input(input);
    }
    files.check()?;
    // What the server holds: the model, about four times its file once inflated and indexed
    // (relight's estimate), and the maps.
    let model_bytes = std::fs::metadata(&args.model).map_or(0, |m| m.len()).saturating_mul(4);
    let map_bytes = args.envs.iter().map(|p| std::fs::metadata(p).map_or(0, |m| m.len()).saturating_mul(4)).sum();
    let estimate =
        cli::Estimate::new(format!("the model {} or the maps", args.model.display())).hold(model_bytes).hold(map_bytes);
    TOOL.check_budget(&args.common, None, &estimate)?;
    let inputs = Inputs {
        model: &args.model,
        envs: &args.envs,
        scene: args.scene.as_deref(),
        size: args.size,
        seed: args.common.seed,
        edge_samples: args.edge_samples,
    };
    let viewer: &'static Viewer = Box::leak(Box::new(pool.install(|| Viewer::load(&inputs))?));
    let address = SocketAddr::new(args.bind, args.port);
    let listener = TcpListener::bind(address).with_context(|| format!("--port/--bind: cannot listen on {address}"))?;
    let local = listener.local_addr().context("the listening address")?;
    TOOL.info(args.common.quiet, format_args!("{}, {} thread(s)", viewer.info["model"], pool.current_num_threads()));
    // The URL is the one line on stdout (scripts read it); flushed before serving.
    println!("http://{local}/");
    use std::io::Write;
    std::io::stdout().flush().context("writing the URL")?;
    relume_view::server::serve(viewer, pool, listener)
}
