//! Stream identity: ties a `.npy` streamed through a pipe (`-o - --sidecar X`) to the sidecar
//! its producer wrote to the file X.
//!
//! A pipe carries only the data, so the reader of `-` must find the sidecar by name, and a file
//! of that name may be left over from an earlier run. The producer therefore draws a random
//! [`StreamId`] per run, writes it into the sidecar (the JSON field `stream_id`, written
//! atomically before the first byte of the stream) and into the stream's `.npy` header, as a
//! Python comment after the header dict (`{...} # relume-stream <id>`): numpy evaluates the
//! header with `ast.literal_eval`, which skips comments, so the stream stays an ordinary `.npy`
//! for `numpy.load`. The reader reads the stream's header first — that blocks until the producer
//! has started, so the sidecar is there by then — and then accepts the sidecar only if it
//! carries the same id ([`check_belongs`]). Outputs written to files carry no id, so their
//! bytes are what they always were.

use crate::atomic::is_stdio;
use crate::FormatError;
use std::fmt;
use std::path::Path;
use std::str::FromStr;

/// The marker of the header comment that carries a stream id: `# relume-stream <id>`.
pub const HEADER_MARK: &str = "relume-stream";

/// A random 128-bit identifier of one streamed output, written as 32 lowercase hex digits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct StreamId(u128);

impl StreamId {
    /// A fresh id, different in every run.
    ///
    /// Each half is SipHash (std's `RandomState`, whose keys come from the operating system's
    /// random source, fresh per instance) of the time, the process id and a per-process
    /// counter. `formats` sits below `rng` in the crate graph, and an id needs no
    /// reproducibility, only uniqueness across runs: the time and pid make two runs differ
    /// even if the keys did not, the keys make two runs at the same instant differ.
    pub fn fresh() -> StreamId {
        use std::hash::{BuildHasher, Hasher};
        use std::sync::atomic::{AtomicU64, Ordering};
        static COUNTER: AtomicU64 = AtomicU64::new(0);
        let count = COUNTER.fetch_add(1, Ordering::Relaxed);
        let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos());
        let half = |lane: u64| {
            let mut h = std::collections::hash_map::RandomState::new().build_hasher();
            h.write_u64(lane);
            h.write_u128(nanos);
            h.write_u32(std::process::id());
            h.write_u64(count);
            h.finish()
        };
        StreamId((u128::from(half(0)) << 64) | u128::from(half(1)))
    }

    /// The id of a 128-bit value (tests, and ids read back).
    pub const fn from_u128(value: u128) -> StreamId {
        StreamId(value)
    }
}

impl fmt::Display for StreamId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:032x}", self.0)
    }
}

impl FromStr for StreamId {
    type Err = String;
    /// Exactly 32 hex digits.
    fn from_str(s: &str) -> Result<StreamId, String> {
        if s.len() != 32 || !s.bytes().all(|b| b.is_ascii_hexdigit()) {
            return Err(format!("stream id '{s}' is not 32 hex digits"));
        }
        u128::from_str_radix(s, 16).map(StreamId).map_err(|e| format!("stream id '{s}': {e}"))
    }
}

impl serde::Serialize for StreamId {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_str(self)
    }
}

impl<'de> serde::Deserialize<'de> for StreamId {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<StreamId, D::Error> {
        let text = String::deserialize(deserializer)?;
        text.parse().map_err(serde::de::Error::custom)
    }
}

/// Checks that the sidecar `sidecar` (carrying `sidecar_id`) describes the matrix `data`
/// (whose header carried `data_id`); `data` is `-` for stdin.
///
/// Ids must agree where either side has one. Where neither has one, a file and the sidecar
/// beside it (or named by `--sidecar`) are trusted as they always were; a stream on stdin
/// without an id (`cat T.npy | tool -`) is refused: nothing shows that the sidecar describes
/// it, and a stale sidecar would be used silently, so the user is told to give the file name.
pub fn check_belongs(
    sidecar: &Path,
    sidecar_id: Option<StreamId>,
    data: &Path,
    data_id: Option<StreamId>,
) -> crate::Result<()> {
    let on = if is_stdio(data) { "the stream on stdin".to_string() } else { data.display().to_string() };
    let refuse = |what: String| Err(FormatError::mismatch(sidecar, what));
    match (sidecar_id, data_id) {
        (Some(s), Some(d)) if s == d => Ok(()),
        (Some(s), Some(d)) => refuse(format!("from another run (stream id {s}, {on} has {d})")),
        (None, Some(d)) => refuse(format!(
            "from another run (it carries no stream id, {on} has {d}): give the --sidecar file its producer wrote"
        )),
        (Some(s), None) => refuse(format!(
            "the sidecar of a streamed run (stream id {s}), but {on} carries no stream id: it was not written by \
             that run"
        )),
        (None, None) if is_stdio(data) => refuse(
            "the stream on stdin carries no relume stream id (it was not written by a relume tool with -o -), so \
             nothing shows that this sidecar describes it: give the .npy file's name instead of `-`"
                .to_string(),
        ),
        (None, None) => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_are_32_hex_digits_and_round_trip() {
        let id = StreamId::from_u128(0x0123_4567_89ab_cdef_0011_2233_4455_6677);
        assert_eq!(id.to_string(), "0123456789abcdef0011223344556677");
        assert_eq!(id.to_string().parse::<StreamId>().unwrap(), id);
        assert_eq!(StreamId::from_u128(1).to_string(), "00000000000000000000000000000001");
        for bad in [
            "",
            "0123",
            "0123456789abcdef0011223344556677ff",
            "0123456789abcdef001122334455667g",
            "+123456789abcdef0011223344556677",
        ] {
            assert!(bad.parse::<StreamId>().is_err(), "{bad}");
        }
        let json = serde_json::to_string(&id).unwrap();
        assert_eq!(json, "\"0123456789abcdef0011223344556677\"");
        assert_eq!(serde_json::from_str::<StreamId>(&json).unwrap(), id);
    }

    #[test]
    fn fresh_ids_differ() {
        let ids: std::collections::HashSet<StreamId> = (0..1000).map(|_| StreamId::fresh()).collect();
        assert_eq!(ids.len(), 1000);
    }

    #[test]
    fn a_sidecar_belongs_only_to_its_own_stream() {
        let (x, stdin, file) = (Path::new("X.json"), Path::new("-"), Path::new("T.npy"));
        let (a, b) = (StreamId::from_u128(0xa), StreamId::from_u128(0xb));
        assert!(check_belongs(x, Some(a), stdin, Some(a)).is_ok());
        assert!(check_belongs(x, Some(a), file, Some(a)).is_ok());
        assert!(check_belongs(x, None, file, None).is_ok(), "a file and its sidecar, as always");
        let message = |s, d, data| check_belongs(x, s, data, d).unwrap_err().to_string();
        let e = message(Some(a), Some(b), stdin);
        assert!(e.starts_with("X.json: mismatch: from another run (stream id 0000"), "{e}");
        assert!(e.contains(&format!("the stream on stdin has {b}")), "{e}");
        assert!(message(None, Some(b), stdin).contains("carries no stream id, the stream on stdin has"));
        assert!(message(Some(a), None, file).contains("T.npy carries no stream id"));
        assert!(message(None, None, stdin).contains("give the .npy file's name instead of `-`"));
    }
}
