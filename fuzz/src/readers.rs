//! The readers under test: for each, the file name the input is written as (the extension
//! picks the parser), fixed companion files beside it (the `.bin` of a glTF, the `.mtl` of an
//! OBJ), its seeds, and the calls that consume the file as a relume stage would — the reader
//! and then the accessors a stage uses on what it returned (sizes, counts), since a value
//! that a reader accepts but a stage cannot use is a bug of the reader.

use crate::seeds;
use formats::npy::{decode_array, MatrixReader};
use std::path::{Path, PathBuf};

/// How inputs of a reader are derived from the corpus.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mutation {
    /// Byte-level mutations of the whole file.
    Bytes,
    /// Half the time, one member of the `.npz` (a zip) is mutated and the archive re-packed
    /// uncompressed, so that the mutations reach the `.npy` members and the schema checks.
    NpzMembers,
}

/// Files written beside a reader's input: (name, bytes).
pub type Companions = Vec<(&'static str, Vec<u8>)>;

/// One reader under test.
pub struct Reader {
    pub name: &'static str,
    /// The name the input file gets (its extension chooses the parser).
    pub file_name: &'static str,
    /// Files written once beside the input.
    pub companions: fn(&Path) -> Companions,
    /// Small valid files of the format; `scratch` is an empty directory for the writers.
    pub seeds: fn(&Path) -> Vec<Vec<u8>>,
    pub mutation: Mutation,
    /// Reads the file at the path (its bytes are given too); `true` if the reader accepted it.
    pub run: fn(&Path, &[u8]) -> bool,
}

fn no_companions(_: &Path) -> Companions {
    Vec::new()
}

/// Every reader, in the order they are fuzzed and reported.
pub fn all() -> Vec<Reader> {
    vec![
        Reader {
            name: "npy",
            file_name: "input.npy",
            companions: no_companions,
            seeds: |_| seeds::npy(),
            mutation: Mutation::Bytes,
            run: run_npy,
        },
        Reader {
            name: "npz-csr",
            file_name: "input.npz",
            companions: no_companions,
            seeds: seeds::csr,
            mutation: Mutation::NpzMembers,
            run: |path, _| formats::npz::read_csr(path).map(|m| m.nnz() + m.rows + m.cols).is_ok(),
        },
        Reader {
            name: "pca-model",
            file_name: "input.npz",
            companions: no_companions,
            seeds: seeds::pca,
            mutation: Mutation::NpzMembers,
            run: run_pca,
        },
        Reader {
            name: "dtit-model",
            file_name: "input.npz",
            companions: no_companions,
            seeds: seeds::dtit,
            mutation: Mutation::NpzMembers,
            run: |path, _| models::dtit::DtitModel::load(path).is_ok(),
        },
        Reader {
            name: "sidecar",
            file_name: "input.npy.json",
            companions: no_companions,
            seeds: |_| seeds::sidecar(),
            mutation: Mutation::Bytes,
            run: run_sidecar,
        },
        Reader {
            name: "lights",
            file_name: "LIGHTS.json",
            companions: no_companions,
            seeds: |_| seeds::lights(),
            mutation: Mutation::Bytes,
            run: |path, _| formats::lights::read_lights(path).is_ok(),
        },
        Reader {
            name: "gltf",
            file_name: "scene.gltf",
            companions: |scratch| vec![("scene.bin", seeds::gltf_bin()), ("tex.png", seeds::png(scratch).remove(0))],
            seeds: |_| vec![seeds::gltf_text(), seeds::gltf_plain()],
            mutation: Mutation::Bytes,
            run: run_scene,
        },
        Reader {
            name: "gltf-bin",
            file_name: "scene.bin",
            companions: |scratch| vec![("scene.gltf", seeds::gltf_text()), ("tex.png", seeds::png(scratch).remove(0))],
            seeds: |_| vec![seeds::gltf_bin()],
            mutation: Mutation::Bytes,
            run: |path, _| run_scene(&path.with_file_name("scene.gltf"), &[]),
        },
        Reader {
            name: "glb",
            file_name: "scene.glb",
            companions: no_companions,
            seeds: seeds::glb,
            mutation: Mutation::Bytes,
            run: run_scene,
        },
        Reader {
            name: "png-texture",
            file_name: "tex.png",
            companions: |_| vec![("scene.gltf", seeds::gltf_text()), ("scene.bin", seeds::gltf_bin())],
            seeds: seeds::png,
            mutation: Mutation::Bytes,
            run: |path, _| run_scene(&path.with_file_name("scene.gltf"), &[]),
        },
        Reader {
            name: "obj",
            file_name: "scene.obj",
            companions: |_| vec![("scene.mtl", seeds::mtl().remove(0))],
            seeds: |_| seeds::obj(),
            mutation: Mutation::Bytes,
            run: run_scene,
        },
        Reader {
            name: "mtl",
            file_name: "scene.mtl",
            companions: |_| vec![("scene.obj", seeds::obj().remove(0))],
            seeds: |_| seeds::mtl(),
            mutation: Mutation::Bytes,
            run: |path, _| run_scene(&path.with_file_name("scene.obj"), &[]),
        },
        Reader {
            name: "exr",
            file_name: "env.exr",
            companions: no_companions,
            seeds: |_| seeds::exr(),
            mutation: Mutation::Bytes,
            run: run_exr,
        },
        Reader {
            name: "hdr",
            file_name: "env.hdr",
            companions: no_companions,
            seeds: |_| seeds::hdr(),
            mutation: Mutation::Bytes,
            run: |path, _| formats::envmap::LatLongMap::read(path).is_ok(),
        },
    ]
}

/// The reader called `name`, including the supervisor's self-test readers.
pub fn by_name(name: &str) -> Option<Reader> {
    all().into_iter().chain(self_tests()).find(|r| r.name == name)
}

/// Readers that crash on purpose, which only the harness's own tests name: one aborts the
/// process and one hangs on any input longer than its seed, so that the tests can check that
/// the supervisor survives both and keeps the input.
pub fn self_tests() -> Vec<Reader> {
    vec![
        Reader {
            name: "selftest-abort",
            file_name: "input.bin",
            companions: no_companions,
            seeds: |_| vec![b"ok".to_vec()],
            mutation: Mutation::Bytes,
            run: |_, bytes| if bytes.len() > 2 { std::process::abort() } else { true },
        },
        Reader {
            name: "selftest-hang",
            file_name: "input.bin",
            companions: no_companions,
            seeds: |_| vec![b"ok".to_vec()],
            mutation: Mutation::Bytes,
            run: |_, bytes| loop {
                if bytes.len() <= 2 {
                    return true;
                }
                std::thread::sleep(std::time::Duration::from_millis(50));
            },
        },
    ]
}

/// Bytes and file readers of `.npy`, every element type the project reads, and the row stream.
fn run_npy(path: &Path, bytes: &[u8]) -> bool {
    let name = Path::new("input.npy");
    let mut accepted = decode_array::<f32>(name, bytes).is_ok();
    accepted |= decode_array::<i64>(name, bytes).is_ok();
    accepted |= decode_array::<u8>(name, bytes).is_ok();
    accepted |= formats::npy::read_array::<f64>(path).is_ok();
    accepted |= formats::npy::read_matrix(path).is_ok();
    // A stream of unknown length, read in chunks of two rows, as `relight -` reads stdin.
    if let Ok(mut stream) = MatrixReader::from_reader("-", Box::new(std::io::Cursor::new(bytes.to_vec()))) {
        // A stage sizes its row buffer from the header; one wider than the whole input
        // cannot hold real data and the reader fails on the first row anyway.
        let cols = stream.cols().clamp(1, bytes.len().max(1));
        let mut buf = vec![0.0f32; 2 * cols];
        loop {
            match stream.read_rows(&mut buf) {
                Ok(0) => {
                    accepted = true;
                    break;
                }
                Ok(_) => {}
                Err(_) => break,
            }
        }
    }
    accepted
}

fn run_pca(path: &Path, _: &[u8]) -> bool {
    let Ok(model) = models::PcaModel::read(path) else { return false };
    // What pca-fit's report and relight do with a model: its size, and rows rebuilt.
    let _ = model.storage_bytes();
    let mut row = vec![0.0f32; model.cols];
    for i in 0..model.rows.min(4) {
        model.reconstruct_row(i, &mut row);
    }
    true
}

fn run_sidecar(path: &Path, _: &[u8]) -> bool {
    let Ok(sidecar) = formats::sidecar::read(path) else { return false };
    // What stages compute from a sidecar before comparing it with their inputs.
    let _ = sidecar.basis.map(|b| (b.len(), b.validate().is_ok()));
    let _ = sidecar.rows.as_ref().map(|r| r.outputs());
    let _ = formats::sidecar::read_for_matrix(&path.with_extension(""), 36, 384);
    true
}

fn run_scene(path: &Path, _: &[u8]) -> bool {
    match formats::scene::Scene::load(path) {
        Ok(scene) => {
            // What every tracing stage computes first.
            let _ = (scene.extent(), scene.referenced_vertices(), scene.albedo_is_grey());
            true
        }
        Err(_) => false,
    }
}

fn run_exr(path: &Path, _: &[u8]) -> bool {
    let latlong = formats::envmap::LatLongMap::read(path).is_ok();
    let cube = formats::cubemap::CubeMap::read(path).is_ok();
    let alpha = formats::image::read_alpha(path).is_ok();
    latlong || cube || alpha
}

/// The directory a reader's inputs are written into: `work/<reader>`.
pub fn input_dir(work: &Path, reader: &Reader) -> PathBuf {
    work.join(reader.name)
}
