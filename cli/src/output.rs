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
    fn files_beside_the_output() {
        assert_eq!(
            beside(Path::new("out/labels.npy"), ".npy", ".centroids.npy"),
            Path::new("out/labels.centroids.npy")
        );
        assert_eq!(beside(Path::new("m.npz"), ".npz", ".report.json"), Path::new("m.report.json"));
        assert_eq!(beside(Path::new("m"), ".npz", ".report.json"), Path::new("m.report.json"));
    }
}
