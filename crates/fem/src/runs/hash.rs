//! The content hash of a run's inputs: 64-bit FNV-1a (Fowler–Noll–Vo),
//! stable across platforms and Rust versions, and the running executable's
//! digest, so that a rebuilt solver's runs are not taken for this one's.

use std::sync::OnceLock;

/// The 64-bit FNV-1a hash.
pub struct Fnv1a(pub u64);

impl Default for Fnv1a {
    fn default() -> Self {
        Fnv1a(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv1a {
    /// Plain FNV-1a over `bytes`.
    fn update(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3);
        }
    }

    /// One input: its length, then its bytes, so that ("ab", "c") and ("a", "bc") differ.
    pub fn write(&mut self, bytes: &[u8]) {
        self.update(&(bytes.len() as u64).to_le_bytes());
        self.update(bytes);
    }
}

/// FNV-1a of the running executable's bytes, read once per process: results
/// of another build of the solver (whose curves may differ at the same
/// version number) are not reused. The error names the executable.
pub fn executable_digest() -> Result<u64, String> {
    static DIGEST: OnceLock<Result<u64, String>> = OnceLock::new();
    DIGEST
        .get_or_init(|| {
            let exe = std::env::current_exe()
                .map_err(|e| format!("cannot locate the densify executable: {e}"))?;
            let bytes = std::fs::read(&exe).map_err(|e| format!("{}: {e}", exe.display()))?;
            let mut h = Fnv1a::default();
            h.write(&bytes);
            Ok(h.0)
        })
        .clone()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a_matches_the_reference_values() {
        // FNV-1a 64 test vectors published with the algorithm.
        let raw = |bytes: &[u8]| {
            let mut h = Fnv1a::default();
            h.update(bytes);
            h.0
        };
        assert_eq!(raw(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(raw(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(raw(b"foobar"), 0x8594_4171_f739_67e8);
    }

    #[test]
    fn hash_separates_inputs() {
        let hash = |parts: &[&[u8]]| {
            let mut h = Fnv1a::default();
            parts.iter().for_each(|p| h.write(p));
            h.0
        };
        assert_ne!(hash(&[b"ab", b"c"]), hash(&[b"a", b"bc"]));
        assert_eq!(hash(&[b"ab", b"c"]), hash(&[b"ab", b"c"]));
    }

    /// The digest is the executable's, the same at every call.
    #[test]
    fn the_executable_digest_is_read_once() {
        let a = executable_digest().unwrap();
        assert_eq!(a, executable_digest().unwrap());
        let mut h = Fnv1a::default();
        h.write(&std::fs::read(std::env::current_exe().unwrap()).unwrap());
        assert_eq!(a, h.0);
    }
}
