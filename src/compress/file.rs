//! Compressed bakes on disk: the bake file's container (magic, version, JSON header, payload,
//! xxh3 checksum; bake::file), with its own magic and version. The header is the bake's header
//! plus the threshold and each field's block counts; the payload holds, per field, the block
//! masks (u64), starts (u32) and kept coefficients (f32).

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::field::CompressedField;
use crate::bake::file::{read_container, write_container};
use crate::bake::{Bake, BakeHeader};
use crate::error::Result;
use crate::lattice::grid::Dims;

pub const MAGIC: &[u8; 8] = b"FCLHAAR\0";
pub const FORMAT_VERSION: u32 = 1;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Header {
    bake: BakeHeader,
    /// Absolute threshold used for every field.
    threshold: f32,
    /// Per field, in payload order: kept coefficients.
    values: Vec<usize>,
}

/// A bake with every field Haar-compressed.
#[derive(Clone, Debug, PartialEq)]
pub struct CompressedBake {
    pub header: BakeHeader,
    pub threshold: f32,
    /// [solution][band], as the bake's payload.
    pub fields: Vec<CompressedField>,
}

fn blocks(d: Dims) -> usize {
    use super::field::B;
    d.nx.div_ceil(B) * d.ny.div_ceil(B) * d.nz.div_ceil(B)
}

impl CompressedBake {
    /// Compresses every field of `b`, dropping coefficients below `threshold` (absolute).
    pub fn new(b: &Bake, threshold: f32) -> Result<Self> {
        let h = &b.header;
        let dims = Dims::new(h.dims[0], h.dims[1], h.dims[2])?;
        let n = dims.nodes();
        let fields = b
            .payload
            .chunks_exact(n)
            .map(|f| CompressedField::new(f, dims, threshold))
            .collect();
        Ok(CompressedBake {
            header: h.clone(),
            threshold,
            fields,
        })
    }

    pub fn bytes(&self) -> usize {
        self.fields.iter().map(|f| f.bytes()).sum()
    }

    pub fn save(&self, path: &Path) -> Result<()> {
        let header = Header {
            bake: self.header.clone(),
            threshold: self.threshold,
            values: self.fields.iter().map(|f| f.values.len()).collect(),
        };
        let json = serde_json::to_vec(&header).expect("header serialises");
        let mut parts: Vec<&[u8]> = Vec::new();
        for f in &self.fields {
            parts.push(bytemuck::cast_slice(&f.mask));
            parts.push(bytemuck::cast_slice(&f.start));
            parts.push(bytemuck::cast_slice(&f.values));
        }
        write_container(path, MAGIC, FORMAT_VERSION, &json, &parts)
    }

    pub fn load(path: &Path) -> Result<Self> {
        let (header, payload) =
            read_container(path, MAGIC, FORMAT_VERSION, "compressed bake", |json| {
                let h: Header =
                    serde_json::from_slice(json).map_err(|e| format!("corrupt header: {e}"))?;
                let d = h.bake.dims;
                let dims = Dims::new(d[0], d[1], d[2]).map_err(|e| e.to_string())?;
                let fields = h.bake.solutions.len() * h.bake.solved_bands;
                if h.values.len() != fields {
                    return Err(format!(
                        "header lists {} fields, the bake has {fields}",
                        h.values.len()
                    ));
                }
                let len = h.values.iter().map(|v| 12 * blocks(dims) + 4 * v).sum();
                Ok((h, len))
            })?;
        let d = header.bake.dims;
        let dims = Dims::new(d[0], d[1], d[2])?;
        let nb = blocks(dims);
        let grid = [
            dims.nx.div_ceil(super::field::B),
            dims.ny.div_ceil(super::field::B),
            dims.nz.div_ceil(super::field::B),
        ];
        let mut at = 0;
        let mut take = |len: usize| {
            let s = &payload[at..at + len];
            at += len;
            s
        };
        let mut fields = Vec::new();
        for &v in &header.values {
            let mask = take(8 * nb)
                .chunks_exact(8)
                .map(|c| u64::from_le_bytes(c.try_into().unwrap()))
                .collect();
            let start = take(4 * nb)
                .chunks_exact(4)
                .map(|c| u32::from_le_bytes(c.try_into().unwrap()))
                .collect();
            let values = take(4 * v)
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
                .collect();
            fields.push(CompressedField {
                dims,
                blocks: grid,
                mask,
                start,
                values,
            });
        }
        Ok(CompressedBake {
            header: header.bake,
            threshold: header.threshold,
            fields,
        })
    }
}
