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

use super::{Hash64, Quantity};
use crate::config::SolverSettings;
use crate::error::{Error, Result};
use crate::io::atomic::Outputs;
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
    /// xxh3-64 of the model's lattice input (dims, density, transform).
    pub content_hash: Hash64,
    /// xxh3-64 of everything that determines the result (content hash and settings): the
    /// cache key.
    pub key: Hash64,
    pub dims: [usize; 3],
    /// Model-to-lattice transform, column-major 4x4 (lattice units: node centres at integers).
    pub model_to_lattice: [f32; 16],
    pub solver: SolverSettings,
    pub bands: Vec<Band>,
    /// Albedo per band of the ground baked into the lattice's bottom face; None: open sky.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ground: Option<Vec<f64>>,
    /// Whether each solution's flux vector follows the densities (BakeSettings::moments).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub moments: bool,
    /// Bands solved; with grey optics one field serves every band.
    pub solved_bands: usize,
    /// Base solution indices stored, in payload order (0 = ambient).
    pub solutions: Vec<usize>,
    /// What each field holds (see bake/mod.rs).
    pub quantity: Quantity,
    pub stats: Vec<SolveStat>,
}

impl BakeHeader {
    pub fn nodes(&self) -> usize {
        self.dims.iter().product()
    }

    /// Payload slots, each `solved_bands` fields ([`slot_count`]).
    pub fn slots(&self) -> usize {
        slot_count(self.solutions.len(), self.moments)
    }

    pub fn payload_floats(&self) -> usize {
        self.slots() * self.solved_bands * self.nodes()
    }

    /// [`BakeHeader::payload_floats`] of a header read from a file, None where its sizes
    /// overflow (a damaged or hostile header must be refused, not wrap around).
    pub fn checked_payload_floats(&self) -> Option<usize> {
        let nodes = self
            .dims
            .iter()
            .try_fold(1usize, |n, &d| n.checked_mul(d))?;
        self.solutions
            .len()
            .checked_mul(if self.moments { 4 } else { 1 })?
            .checked_mul(self.solved_bands)?
            .checked_mul(nodes)
    }

    /// Bytes of the uncompressed payload.
    pub fn payload_bytes(&self) -> usize {
        4 * self.payload_floats()
    }
}

/// Payload slots of `solutions` base solutions: their densities, then with `moments` the
/// flux vector of each, three slots per solution ([`flux_slot`]).
pub const fn slot_count(solutions: usize, moments: bool) -> usize {
    solutions * if moments { 4 } else { 1 }
}

/// The slot of axis `axis` of density slot `s`'s flux vector, of `solutions` solutions.
pub const fn flux_slot(solutions: usize, s: usize, axis: usize) -> usize {
    solutions + 3 * s + axis
}

pub fn write(path: &Path, header: &BakeHeader, payload: &[f32]) -> Result<()> {
    let mut out = Outputs::default();
    stage(&mut out, path, header, payload)?;
    out.commit()
}

/// [`write`] without the sync to disk (Outputs::unsynced): for staged parts a merge consumes.
pub fn write_unsynced(path: &Path, header: &BakeHeader, payload: &[f32]) -> Result<()> {
    let mut out = Outputs::unsynced();
    stage(&mut out, path, header, payload)?;
    out.commit()
}

/// [`write`] staged into `out`, to be committed with the command's other files.
pub fn stage(out: &mut Outputs, path: &Path, header: &BakeHeader, payload: &[f32]) -> Result<()> {
    assert_eq!(payload.len(), header.payload_floats());
    if let Some(detail) = non_finite(payload) {
        return Err(Error::NotFinite {
            path: path.into(),
            detail: format!("the bake holds {detail}: nothing was written"),
        });
    }
    let json = serde_json::to_vec(header).expect("bake header serialises");
    let chunks: Vec<&[u8]> = payload.chunks(1 << 16).map(bytemuck::cast_slice).collect();
    stage_container(out, path, MAGIC, FORMAT_VERSION, &json, &chunks)
}

pub fn read(path: &Path) -> Result<(BakeHeader, Vec<f32>)> {
    let (header, payload) = read_container(path, MAGIC, FORMAT_VERSION, "bake", |json| {
        let h: BakeHeader =
            serde_json::from_slice(json).map_err(|e| format!("corrupt header: {e}"))?;
        let n = h
            .checked_payload_floats()
            .and_then(|f| f.checked_mul(4))
            .ok_or("corrupt header: its sizes overflow")?;
        Ok((h, n))
    })?;
    let payload: Vec<f32> = payload
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    if let Some(detail) = non_finite(&payload) {
        return Err(Error::NotFinite {
            path: path.into(),
            detail: format!("the bake holds {detail}: bake again"),
        });
    }
    Ok((header, payload))
}

/// "N non-finite values (of M)" if any value is NaN or infinite.
pub fn non_finite(v: &[f32]) -> Option<String> {
    let bad = v.iter().filter(|x| !x.is_finite()).count();
    (bad > 0).then(|| format!("{bad} non-finite values (of {})", v.len()))
}

/// Writes the container every forestcl data file shares: magic, version, a JSON header, the
/// payload bytes and an xxh3 checksum of everything before it; atomically.
pub fn write_container(
    path: &Path,
    magic: &[u8; 8],
    version: u32,
    json: &[u8],
    payload: &[&[u8]],
) -> Result<()> {
    let mut out = Outputs::default();
    stage_container(&mut out, path, magic, version, json, payload)?;
    out.commit()
}

/// [`write_container`] staged into `out`.
pub fn stage_container(
    out: &mut Outputs,
    path: &Path,
    magic: &[u8; 8],
    version: u32,
    json: &[u8],
    payload: &[&[u8]],
) -> Result<()> {
    out.stage_with(path, |w| {
        let mut h = Xxh3::new();
        let mut put = |w: &mut dyn std::io::Write, b: &[u8]| -> std::io::Result<()> {
            h.update(b);
            w.write_all(b)
        };
        put(w, magic)?;
        put(w, &version.to_le_bytes())?;
        put(w, &(json.len() as u32).to_le_bytes())?;
        put(w, json)?;
        for chunk in payload {
            put(w, chunk)?;
        }
        w.write_all(&h.digest().to_le_bytes())
    })
}

/// Reads a container written by [`write_container`]. `parse` turns the JSON header into the
/// caller's header and the payload length it implies; truncated, padded, corrupt, foreign and
/// other-version files are refused with a message naming the file.
pub fn read_container<H>(
    path: &Path,
    magic: &[u8; 8],
    version: u32,
    what: &str,
    parse: impl FnOnce(&[u8]) -> std::result::Result<(H, usize), String>,
) -> Result<(H, Vec<u8>)> {
    let bad = |d: String| Error::bad_file(path, d);
    if path.is_dir() {
        return Err(bad(format!("is a folder, not a forestcl {what} file")));
    }
    let mut bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    if bytes.len() < 16 || &bytes[..8] != magic {
        return Err(bad(format!("not a forestcl {what} file (bad magic)")));
    }
    let v = u32::from_le_bytes(bytes[8..12].try_into().unwrap());
    if v != version {
        return Err(bad(format!(
            "{what} format version {v}, this forestcl reads version {version}: make it again"
        )));
    }
    let hlen = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let json = bytes
        .get(16..16 + hlen)
        .ok_or_else(|| bad("truncated: the header is cut off".into()))?;
    let (header, len) = parse(json).map_err(bad)?;
    let start = 16 + hlen;
    let (want, have) = (len + 8, bytes.len() - start);
    if have != want {
        let kind = if have < want {
            "truncated"
        } else {
            "has trailing bytes"
        };
        return Err(bad(format!(
            "{kind}: expected {want} bytes after the header, found {have}"
        )));
    }
    let end = bytes.len() - 8;
    let stored = u64::from_le_bytes(bytes[end..].try_into().unwrap());
    if xxhash_rust::xxh3::xxh3_64(&bytes[..end]) != stored {
        return Err(bad("checksum mismatch: the file is corrupt".into()));
    }
    // The payload in place (no second allocation of a file that may be hundreds of MB).
    bytes.truncate(end);
    bytes.drain(..start);
    Ok((header, bytes))
}
