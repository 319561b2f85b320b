//! Where an output came from: the cavsim version and a hash of each input
//! file, so that a result can be traced to the exact bytes it read
//! (README, "Machine-readable results").

use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::io::Read;
use std::path::Path;
use std::sync::Mutex;

/// Every input file this process has read, by the path it was given, with
/// its hash: the readers record what they open, the JSON writers report it.
static INPUTS: Mutex<BTreeMap<String, String>> = Mutex::new(BTreeMap::new());

/// Record an input file (hashed once per path; a file that cannot be read
/// is left to its reader's error).
pub fn record_file(path: &Path) {
    let _ = hash_of(path);
}

/// The hash of an input file, as recorded when it was read (or now).
pub fn hash_of(path: &Path) -> Result<String, String> {
    let key = path.display().to_string();
    let mut m = INPUTS.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(h) = m.get(&key) {
        return Ok(h.clone());
    }
    let h = sha256_file(path)?;
    m.insert(key, h.clone());
    Ok(h)
}

/// Record an input that is not a file on disk (the embedded scenario, a
/// scenario text edited by an option), under `name`.
pub fn record_bytes(name: &str, bytes: &[u8]) {
    let mut m = INPUTS.lock().unwrap_or_else(|e| e.into_inner());
    m.insert(name.to_string(), sha256_bytes(bytes));
}

/// What every JSON output carries: the version that wrote it and the hash
/// of each input read so far.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize, PartialEq)]
pub struct Provenance {
    pub cavsim_version: String,
    pub inputs: BTreeMap<String, String>,
}

pub fn now() -> Provenance {
    Provenance {
        cavsim_version: version().to_string(),
        inputs: INPUTS.lock().unwrap_or_else(|e| e.into_inner()).clone(),
    }
}

/// `sha256:` and the lowercase hex SHA-256 of the file's bytes, read in
/// blocks (inputs may be large trajectory files).
pub fn sha256_file(path: &Path) -> Result<String, String> {
    let mut f =
        std::fs::File::open(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 1 << 16];
    loop {
        let n = f
            .read(&mut buf)
            .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        if n == 0 {
            break;
        }
        h.update(&buf[..n]);
    }
    Ok(hex(&h.finalize()))
}

/// The same hash of bytes in memory.
pub fn sha256_bytes(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

fn hex(d: &[u8]) -> String {
    let mut s = String::with_capacity(7 + 2 * d.len());
    s.push_str("sha256:");
    for b in d {
        s.push_str(&format!("{b:02x}"));
    }
    s
}

/// The cavsim version that wrote an output.
pub fn version() -> &'static str {
    env!("CARGO_PKG_VERSION")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_digests() {
        // FIPS 180-2 test vectors
        assert_eq!(
            sha256_bytes(b"abc"),
            "sha256:ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
        assert_eq!(
            sha256_bytes(b""),
            "sha256:e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"
        );
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("x");
        let big: Vec<u8> = (0..200_000u32).map(|i| (i % 251) as u8).collect();
        std::fs::write(&p, &big).unwrap();
        assert_eq!(sha256_file(&p).unwrap(), sha256_bytes(&big));
        let e = sha256_file(&dir.path().join("missing")).unwrap_err();
        assert!(e.contains("missing"), "{e}");
    }
}
