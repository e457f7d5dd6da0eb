//! SHA-256 (FIPS 180-4) for the provenance manifest: hashes of the config,
//! cycles, maps and written rows. A file's hash equals what `sha256sum`
//! prints, so a user can check a manifest entry without this program. The
//! `sha2` crate computes it (with the CPU's SHA extensions where it has them,
//! detected at run time); this module keeps the manifest's hex interface.

use sha2::Digest as _;
use std::fmt::Write as _;

/// Incremental SHA-256.
#[derive(Clone, Default)]
pub struct Sha256(sha2::Sha256);

impl Sha256 {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn update(&mut self, data: &[u8]) {
        self.0.update(data);
    }

    /// The digest as 64 lower-case hex digits.
    pub fn hex(self) -> String {
        let mut s = String::with_capacity(64);
        for b in self.0.finalize() {
            let _ = write!(s, "{b:02x}");
        }
        s
    }
}

/// SHA-256 of `data` as hex.
pub fn sha256_hex(data: &[u8]) -> String {
    let mut h = Sha256::new();
    h.update(data);
    h.hex()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_the_fips_test_vectors() {
        assert_eq!(
            sha256_hex(b""),
            "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"
        );
        assert_eq!(
            sha256_hex(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
        assert_eq!(
            sha256_hex(b"abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1"
        );
        // FIPS 180-2 appendix B.3: a million 'a'.
        assert_eq!(
            sha256_hex(&[b'a'; 1_000_000]),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0"
        );
        // Fed in pieces that straddle block boundaries.
        let data: Vec<u8> = (0..1000u32).map(|i| (i % 251) as u8).collect();
        let mut h = Sha256::new();
        for piece in data.chunks(37) {
            h.update(piece);
        }
        let hex = "4e4c294b331f7a2099a379bec34b9f9fc03dc46ab465d998f4d683da53487e6d";
        assert_eq!(h.hex(), hex);
        assert_eq!(sha256_hex(&data), hex);
    }
}
