//! FNV-1a 64 (Fowler, Noll and Vo, IETF draft "The FNV Non-Cryptographic Hash Algorithm"):
//! the one digest relume records in sidecars, for scene contents, shard jobs and shard data.
//! Not cryptographic: it tells inputs apart and catches truncated or altered files, it does
//! not resist forgery.

use std::io::Read;
use std::path::Path;

/// An FNV-1a 64 digest in progress.
#[derive(Clone, Copy, Debug)]
pub struct Fnv1a64(u64);

impl Default for Fnv1a64 {
    fn default() -> Self {
        Fnv1a64::new()
    }
}

impl Fnv1a64 {
    const OFFSET_BASIS: u64 = 0xcbf2_9ce4_8422_2325;
    const PRIME: u64 = 0x0000_0100_0000_01b3;

    pub fn new() -> Fnv1a64 {
        Fnv1a64(Self::OFFSET_BASIS)
    }
    pub fn bytes(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(Self::PRIME);
        }
    }
    pub fn u64(&mut self, x: u64) {
        self.bytes(&x.to_le_bytes());
    }
    pub fn f32s(&mut self, xs: &[f32]) {
        for x in xs {
            self.bytes(&x.to_bits().to_le_bytes());
        }
    }
    pub fn f64(&mut self, x: f64) {
        self.u64(x.to_bits());
    }
    /// A length-prefixed section, so that moving data between sections changes the digest.
    pub fn section(&mut self, tag: &str, len: usize) {
        self.bytes(tag.as_bytes());
        self.u64(len as u64);
    }
    pub fn value(&self) -> u64 {
        self.0
    }
    /// The digest as sidecars record it: 16 lower-case hex digits.
    pub fn hex(&self) -> String {
        format!("{:016x}", self.0)
    }
}

/// The digest of a file's bytes ([`Fnv1a64::hex`]); errors name the file.
pub fn file_digest(path: &Path) -> crate::Result<String> {
    let mut file = std::fs::File::open(path).map_err(|e| crate::FormatError::io(path, e))?;
    let mut h = Fnv1a64::new();
    let mut buf = vec![0u8; 1 << 20];
    loop {
        let n = file.read(&mut buf).map_err(|e| crate::FormatError::io(path, e))?;
        if n == 0 {
            return Ok(h.hex());
        }
        h.bytes(&buf[..n]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The published FNV-1a 64 test vectors (draft-eastlake-fnv, appendix C).
    #[test]
    fn matches_the_published_vectors() {
        let digest = |s: &str| {
            let mut h = Fnv1a64::new();
            h.bytes(s.as_bytes());
            h.value()
        };
        assert_eq!(digest(""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(digest("a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(digest("foobar"), 0x8594_4171_f739_67e8);
    }
}
