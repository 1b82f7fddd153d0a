//! What a sidecar says of the run that made a file: the command line, and the parameters and
//! statistics, serialised from `#[derive(Serialize)]` structs of the libraries.
//!
//! Sidecar maps go through `serde_json::Value`, whose maps keep their keys sorted (serde_json
//! without `preserve_order`): the bytes do not depend on a struct's field order.

use crate::error::CliError;
use serde::Serialize;
use serde_json::{Map, Value};
use std::path::{Path, PathBuf};

/// The command line of this run (arguments that are not UTF-8 made lossy).
pub fn command_line() -> Vec<String> {
    std::env::args_os().map(|a| a.to_string_lossy().into_owned()).collect()
}

/// A path as recorded in sidecars: absolute, or as given when it cannot be made so.
pub fn absolute(path: &Path) -> PathBuf {
    std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf())
}

/// `value` (a struct or map) as a sidecar's `parameters` or `statistics`: keys sorted.
pub fn to_map<T: Serialize + ?Sized>(what: &'static str, value: &T) -> Result<Map<String, Value>, CliError> {
    match serde_json::to_value(value).map_err(|source| CliError::Json { what, source })? {
        Value::Object(map) => Ok(map),
        other => Err(CliError::NotAnObject { what, found: other.to_string() }),
    }
}

/// Writes `value` as pretty JSON with sorted keys and a final newline, atomically (reports
/// beside an output, such as `LABELS.report.json`).
pub fn write_json<T: Serialize + ?Sized>(path: &Path, what: &'static str, value: &T) -> Result<(), CliError> {
    let value = serde_json::to_value(value).map_err(|source| CliError::Json { what, source })?;
    let mut bytes = serde_json::to_vec_pretty(&value).map_err(|source| CliError::Json { what, source })?;
    bytes.push(b'\n');
    Ok(formats::atomic::write_atomic(path, &bytes)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Serialize)]
    struct Parameters {
        zeta: u32,
        alpha: Option<f64>,
        exposure: f32,
    }

    #[test]
    fn maps_have_sorted_keys_and_the_values_json_gives() {
        let p = Parameters { zeta: 3, alpha: None, exposure: 0.1 };
        let map = to_map("parameters", &p).unwrap();
        assert_eq!(map.keys().collect::<Vec<_>>(), ["alpha", "exposure", "zeta"]);
        // The same bytes as the hand-built `json!` the tools used to write.
        let by_hand = serde_json::json!({ "zeta": 3, "alpha": null, "exposure": 0.1f32 });
        assert_eq!(serde_json::to_string(&map).unwrap(), serde_json::to_string(&by_hand).unwrap());
        assert!(matches!(to_map("a number", &3), Err(CliError::NotAnObject { .. })));
    }

    #[test]
    fn json_reports_are_pretty_sorted_and_end_in_a_newline() {
        let dir = std::env::temp_dir().join(format!("relume-cli-provenance-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("report.json");
        write_json(&path, "report", &Parameters { zeta: 1, alpha: Some(0.5), exposure: 2.0 }).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(text, "{\n  \"alpha\": 0.5,\n  \"exposure\": 2.0,\n  \"zeta\": 1\n}\n");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
