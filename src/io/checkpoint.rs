//! Checkpoint files: a versioned, self-checking container for the state of a run.
//!
//! ```text
//! b"DDPMCKPT" | version u32 | header length u32 | header (JSON) |
//! payload length u64 | payload (raw little-endian state) | CRC-32 of all before u32
//! ```
//!
//! Files are written atomically, so the previous checkpoint stays until a new one is
//! complete: a run that fails keeps its last good checkpoint.

use std::io;
use std::path::Path;

use crate::io::output::write_atomic;

const MAGIC: &[u8; 8] = b"DDPMCKPT";
const VERSION: u32 = 1;

/// Writes a checkpoint.
pub fn write(path: &Path, header: &serde_json::Value, payload: &[u8]) -> io::Result<()> {
    let head = serde_json::to_vec(header).map_err(io::Error::other)?;
    let mut out = Vec::with_capacity(payload.len() + head.len() + 32);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&VERSION.to_le_bytes());
    out.extend_from_slice(&(head.len() as u32).to_le_bytes());
    out.extend_from_slice(&head);
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(payload);
    let crc = crc32fast::hash(&out);
    out.extend_from_slice(&crc.to_le_bytes());
    write_atomic(path, &out)
}

/// Reads a checkpoint: its header and payload, after checking magic, version and CRC.
pub fn read(path: &Path) -> io::Result<(serde_json::Value, Vec<u8>)> {
    let bytes = std::fs::read(path)?;
    let bad = |m: &str| {
        io::Error::new(
            io::ErrorKind::InvalidData,
            format!("{}: {m}", path.display()),
        )
    };
    if bytes.len() < 28 || &bytes[..8] != MAGIC {
        return Err(bad("not a ddpm checkpoint"));
    }
    let (body, crc) = bytes.split_at(bytes.len() - 4);
    if crc32fast::hash(body) != u32::from_le_bytes(crc.try_into().unwrap()) {
        return Err(bad("damaged (CRC mismatch)"));
    }
    let version = u32::from_le_bytes(body[8..12].try_into().unwrap());
    if version != VERSION {
        return Err(bad(&format!(
            "version {version}, this ddpm reads version {VERSION}"
        )));
    }
    let hl = u32::from_le_bytes(body[12..16].try_into().unwrap()) as usize;
    let header = serde_json::from_slice(&body[16..16 + hl]).map_err(|e| bad(&e.to_string()))?;
    let pl = u64::from_le_bytes(body[16 + hl..24 + hl].try_into().unwrap()) as usize;
    if 24 + hl + pl != body.len() {
        return Err(bad("payload length mismatch"));
    }
    Ok((header, body[24 + hl..].to_vec()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_damage_detection() {
        let tmp = tempfile::tempdir().unwrap();
        let p = tmp.path().join("c.bin");
        write(&p, &serde_json::json!({"step": 7}), &[1, 2, 3, 4]).unwrap();
        let (h, payload) = read(&p).unwrap();
        assert_eq!(h["step"], 7);
        assert_eq!(payload, vec![1, 2, 3, 4]);
        let mut bytes = std::fs::read(&p).unwrap();
        bytes[20] ^= 1;
        std::fs::write(&p, &bytes).unwrap();
        assert!(read(&p).unwrap_err().to_string().contains("CRC"));
    }
}
