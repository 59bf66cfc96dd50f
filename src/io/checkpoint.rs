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
    let bytes = std::fs::read(path)
        .map_err(|e| io::Error::new(e.kind(), format!("{}: {e}", path.display())))?;
    parse(&bytes).map_err(|m| {
        io::Error::new(
            io::ErrorKind::InvalidData,
            format!("{}: {m}", path.display()),
        )
    })
}

/// A checkpoint's header and payload from its bytes, or why they are not one: any
/// bytes give one or the other (the lengths are checked before they are used).
pub fn parse(bytes: &[u8]) -> Result<(serde_json::Value, Vec<u8>), String> {
    if bytes.len() < 28 || &bytes[..8] != MAGIC {
        return Err("not a ddpm checkpoint".into());
    }
    let (body, crc) = bytes.split_at(bytes.len() - 4);
    let word = |at: usize| u32::from_le_bytes([body[at], body[at + 1], body[at + 2], body[at + 3]]);
    if crc32fast::hash(body) != u32::from_le_bytes([crc[0], crc[1], crc[2], crc[3]]) {
        return Err("damaged (CRC mismatch)".into());
    }
    let version = word(8);
    if version != VERSION {
        return Err(format!(
            "version {version}, this ddpm reads version {VERSION}"
        ));
    }
    let hl = word(12) as usize;
    let (Some(head), Some(len)) = (body.get(16..16 + hl), body.get(16 + hl..24 + hl)) else {
        return Err("header length past the end of the file".into());
    };
    let header = serde_json::from_slice(head).map_err(|e| format!("its header: {e}"))?;
    let pl = u64::from_le_bytes(len.try_into().expect("eight bytes"));
    if (24 + hl) as u64 + pl != body.len() as u64 {
        return Err("payload length mismatch".into());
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
