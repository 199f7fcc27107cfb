//! The bake file: a versioned binary holding the stored fields of every base solution.
//!
//! Layout (little-endian):
//! `b"FCLBAKE\0"` | format version u32 | header length u32 | header (JSON, UTF-8) |
//! payload: f32 fields ordered [solution][band][node] (compact, x fastest) |
//! checksum u64: xxh3-64 of every byte before it.
//! Written to a temporary name and renamed; truncated, corrupt, foreign or mismatched files are
//! refused with the reason.

use std::path::Path;

use serde::{Deserialize, Serialize};
use xxhash_rust::xxh3::Xxh3;

use crate::config::SolverSettings;
use crate::error::{Error, Result};
use crate::io::atomic::write_atomic_with;
use crate::scene::optics::Band;

pub const MAGIC: &[u8; 8] = b"FCLBAKE\0";
pub const FORMAT_VERSION: u32 = 1;

/// Per-solve statistics kept with the bake. The wall time is not stored: a bake file depends
/// only on its inputs, so bakes made by any number of ranks are byte-identical (and equality
/// ignores it).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SolveStat {
    pub solution: usize,
    pub band: usize,
    pub steps: usize,
    pub residual: f64,
    pub converged: bool,
    #[serde(skip)]
    pub seconds: f64,
}

impl PartialEq for SolveStat {
    fn eq(&self, o: &Self) -> bool {
        (self.solution, self.band, self.steps, self.converged)
            == (o.solution, o.band, o.steps, o.converged)
            && self.residual.to_bits() == o.residual.to_bits()
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BakeHeader {
    /// What the model is (a file name or `builtin:crown`).
    pub model: String,
    /// xxh3-64 of the model's lattice input (dims, density, transform), hex.
    pub content_hash: String,
    /// xxh3-64 of everything that determines the result (content hash and settings), hex:
    /// the cache key.
    pub key: String,
    pub dims: [usize; 3],
    /// Model-to-lattice transform, column-major 4x4 (lattice units: node centres at integers).
    pub model_to_lattice: [f32; 16],
    pub solver: SolverSettings,
    pub bands: Vec<Band>,
    /// Bands solved; with grey optics one field serves every band.
    pub solved_bands: usize,
    /// Base solution indices stored, in payload order (0 = ambient).
    pub solutions: Vec<usize>,
    /// What each field holds (see bake/mod.rs).
    pub quantity: String,
    pub stats: Vec<SolveStat>,
}

impl BakeHeader {
    pub fn nodes(&self) -> usize {
        self.dims.iter().product()
    }

    pub fn payload_floats(&self) -> usize {
        self.solutions.len() * self.solved_bands * self.nodes()
    }
}

pub fn write(path: &Path, header: &BakeHeader, payload: &[f32]) -> Result<()> {
    assert_eq!(payload.len(), header.payload_floats());
    let json = serde_json::to_vec(header).expect("bake header serialises");
    write_atomic_with(path, |w| {
        let mut h = Xxh3::new();
        let mut put = |w: &mut dyn std::io::Write, b: &[u8]| -> std::io::Result<()> {
            h.update(b);
            w.write_all(b)
        };
        put(w, MAGIC)?;
        put(w, &FORMAT_VERSION.to_le_bytes())?;
        put(w, &(json.len() as u32).to_le_bytes())?;
        put(w, &json)?;
        for chunk in payload.chunks(1 << 16) {
            put(w, bytemuck::cast_slice(chunk))?;
        }
        w.write_all(&h.digest().to_le_bytes())
    })
}

pub fn read(path: &Path) -> Result<(BakeHeader, Vec<f32>)> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let bad = |d: String| Error::bad_file(path, d);
    if bytes.len() < 16 || &bytes[..8] != MAGIC {
        return Err(bad("not a forestcl bake file (bad magic)".into()));
    }
    let version = u32::from_le_bytes(bytes[8..12].try_into().unwrap());
    if version != FORMAT_VERSION {
        return Err(bad(format!("bake format version {version}, this forestcl reads version {FORMAT_VERSION}: bake again")));
    }
    let hlen = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let json = bytes
        .get(16..16 + hlen)
        .ok_or_else(|| bad("truncated: the header is cut off".into()))?;
    let header: BakeHeader =
        serde_json::from_slice(json).map_err(|e| bad(format!("corrupt header: {e}")))?;
    let start = 16 + hlen;
    let want = header.payload_floats() * 4 + 8;
    let have = bytes.len() - start;
    if have != want {
        let what = if have < want {
            "truncated"
        } else {
            "has trailing bytes"
        };
        return Err(bad(format!(
            "{what}: expected {want} bytes after the header, found {have}"
        )));
    }
    let end = bytes.len() - 8;
    let stored = u64::from_le_bytes(bytes[end..].try_into().unwrap());
    if xxhash_rust::xxh3::xxh3_64(&bytes[..end]) != stored {
        return Err(bad("checksum mismatch: the file is corrupt".into()));
    }
    let payload = bytes[start..end]
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    Ok((header, payload))
}
