//! Output-safety checks made before the work, so that a long run does not end in an error an
//! argument check could have given at once. (Outputs themselves are written atomically by
//! `formats::atomic`.)

use crate::error::CliError;
use std::path::{Path, PathBuf};

/// Refuses `-o -` for outputs that cannot stream (`why`: what the output is).
pub fn refuse_stdout(path: &Path, why: &'static str) -> Result<(), CliError> {
    if formats::atomic::is_stdio(path) {
        return Err(CliError::NotStreamable { why });
    }
    Ok(())
}

/// Fails when `path`'s directory does not exist (the file could not be written anyway).
pub fn check_dir(path: &Path) -> Result<(), CliError> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        return Err(CliError::NoOutputDir { path: path.to_path_buf(), dir: dir.to_path_buf() });
    }
    Ok(())
}

/// The files a run reads and writes, checked before any work: no output may be an input (by
/// canonical path, or by device and inode for hard links), and no two outputs may be one file.
/// A long precompute's transport must not be replaced by a mistyped `-o`, with exit 0.
#[derive(Default)]
pub struct RunFiles {
    inputs: Vec<PathBuf>,
    outputs: Vec<PathBuf>,
}

impl RunFiles {
    pub fn new() -> RunFiles {
        RunFiles::default()
    }

    /// A file the run reads (`-`, stdin, is not a file and is skipped).
    pub fn input(mut self, path: impl AsRef<Path>) -> RunFiles {
        if !formats::atomic::is_stdio(path.as_ref()) {
            self.inputs.push(path.as_ref().to_path_buf());
        }
        self
    }

    /// A data file the run reads and the sidecar beside it, which it reads too.
    pub fn input_with_sidecar(self, path: impl AsRef<Path>) -> RunFiles {
        let sidecar = formats::sidecar::sidecar_path(path.as_ref());
        self.input(path).input(sidecar)
    }

    /// A scene the run reads, with the buffers, images and material libraries it refers to.
    pub fn input_scene(self, scene: impl AsRef<Path>) -> RunFiles {
        let referenced = formats::scene::referenced_files(scene.as_ref());
        referenced.into_iter().fold(self.input(scene), RunFiles::input)
    }

    /// A file the run writes (`-`, stdout, is skipped).
    pub fn output(mut self, path: impl AsRef<Path>) -> RunFiles {
        if !formats::atomic::is_stdio(path.as_ref()) {
            self.outputs.push(path.as_ref().to_path_buf());
        }
        self
    }

    /// Refuses an output that is an input, that another output also names, or whose directory
    /// does not exist (found before the work, not when the first file is written after it).
    pub fn check(&self) -> Result<(), CliError> {
        for output in &self.outputs {
            check_dir(output)?;
        }
        let inputs: Vec<(FileIdentity, &PathBuf)> =
            self.inputs.iter().filter_map(|p| FileIdentity::of(p).map(|id| (id, p))).collect();
        let mut outputs: Vec<(FileIdentity, &PathBuf)> = Vec::new();
        for output in &self.outputs {
            let Some(id) = FileIdentity::of(output) else { continue };
            if let Some((_, input)) = inputs.iter().find(|(i, _)| i.same_file(&id)) {
                return Err(CliError::OutputIsInput { output: output.clone(), input: (*input).clone() });
            }
            if let Some((_, first)) = outputs.iter().find(|(o, _)| o.same_file(&id)) {
                return Err(CliError::OutputTwice { first: (*first).clone(), second: output.clone() });
            }
            outputs.push((id, output));
        }
        Ok(())
    }
}

/// What makes two names one file: the canonical path (of the file, or of its directory plus
/// its name when it does not exist yet) and, for an existing file, its device and inode.
struct FileIdentity {
    path: PathBuf,
    inode: Option<(u64, u64)>,
}

impl FileIdentity {
    fn of(path: &Path) -> Option<FileIdentity> {
        if let Ok(canonical) = std::fs::canonicalize(path) {
            return Some(FileIdentity { inode: inode(&canonical), path: canonical });
        }
        // Not there yet: its directory, canonicalised, and its name.
        let name = path.file_name()?;
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        let dir = std::fs::canonicalize(dir).ok()?;
        Some(FileIdentity { path: dir.join(name), inode: None })
    }

    fn same_file(&self, other: &FileIdentity) -> bool {
        self.path == other.path || matches!((self.inode, other.inode), (Some(a), Some(b)) if a == b)
    }
}

#[cfg(unix)]
fn inode(path: &Path) -> Option<(u64, u64)> {
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata(path).ok().map(|m| (m.dev(), m.ino()))
}

#[cfg(not(unix))]
fn inode(_path: &Path) -> Option<(u64, u64)> {
    None
}

/// `out/labels.npy` with `.npy` and `.report.json` → `out/labels.report.json`: a file named
/// after the main output, its extension `ext` replaced by `suffix`.
pub fn beside(output: &Path, ext: &str, suffix: &str) -> PathBuf {
    let name = output.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let stem = name.strip_suffix(ext).unwrap_or(&name);
    output.with_file_name(format!("{stem}{suffix}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stdout_is_refused_where_it_cannot_stream() {
        let e = refuse_stdout(Path::new("-"), "the model is a .npz archive").unwrap_err();
        assert_eq!(e.to_string(), "-o -: the model is a .npz archive; give a file name");
        assert!(refuse_stdout(Path::new("m.npz"), "").is_ok());
    }

    #[test]
    fn a_missing_output_directory_is_named() {
        assert!(check_dir(Path::new("here.exr")).is_ok());
        let e = check_dir(Path::new("no/such/dir/out.exr")).unwrap_err();
        assert_eq!(e.to_string(), "no/such/dir/out.exr: output directory no/such/dir does not exist");
    }

    #[test]
    fn an_output_that_is_an_input_is_refused() {
        let dir = std::env::temp_dir().join(format!("relume-cli-runfiles-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let t = dir.join("T.npy");
        std::fs::write(&t, b"x").unwrap();
        // The same file by another spelling of its path.
        let other = dir.join(".").join("T.npy");
        let e = RunFiles::new().input(&t).output(&other).check().unwrap_err();
        assert!(matches!(e, CliError::OutputIsInput { .. }), "{e}");
        assert!(e.to_string().contains("would destroy the input"), "{e}");
        // The input's sidecar is an input too.
        let e = RunFiles::new().input_with_sidecar(&t).output(dir.join("T.npy.json")).check().unwrap_err();
        assert!(matches!(e, CliError::OutputIsInput { .. }), "{e}");
        // A hard link is the same file under another name.
        let link = dir.join("link.npy");
        let _ = std::fs::remove_file(&link);
        std::fs::hard_link(&t, &link).unwrap();
        assert!(RunFiles::new().input(&t).output(&link).check().is_err());
        // Two outputs that are one file, even before either exists.
        let e = RunFiles::new().output(dir.join("a.exr")).output(dir.join("./a.exr")).check().unwrap_err();
        assert!(matches!(e, CliError::OutputTwice { .. }), "{e}");
        // Distinct files, and stdio, pass.
        assert!(RunFiles::new().input(&t).input("-").output(dir.join("b.exr")).output("-").output("-").check().is_ok());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn files_beside_the_output() {
        assert_eq!(
            beside(Path::new("out/labels.npy"), ".npy", ".centroids.npy"),
            Path::new("out/labels.centroids.npy")
        );
        assert_eq!(beside(Path::new("m.npz"), ".npz", ".report.json"), Path::new("m.report.json"));
        assert_eq!(beside(Path::new("m"), ".npz", ".report.json"), Path::new("m.report.json"));
    }
}
