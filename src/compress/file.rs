//! Compressed bakes on disk: the bake file's container (magic, version, JSON header, payload,
//! xxh3 checksum; bake::file) with its own magic and version. The header is the bake's header
//! plus the codec and the counts; the payload is the block index, the entries (per stored
//! block and slot) and the
//! coefficient words, each little-endian u32.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::bake::{dims_of, Codec, CompressedBake, ENTRY_WORDS, NOT_STORED};
use super::blocks;
use crate::bake::file::{read_container, write_container};
use crate::bake::BakeHeader;
use crate::error::Result;

pub const MAGIC: &[u8; 8] = b"FCLHAAR\0";
pub const FORMAT_VERSION: u32 = 3;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Header {
    bake: BakeHeader,
    codec: Codec,
    stored_blocks: usize,
    values: usize,
    words: usize,
}

impl CompressedBake {
    /// "N non-finite coefficients (of M)" if any kept coefficient is NaN or infinite.
    fn non_finite(&self) -> Option<String> {
        let bad = (0..self.values)
            .filter(|&k| !self.value(k).is_finite())
            .count();
        (bad > 0).then(|| format!("{bad} non-finite coefficients (of {})", self.values))
    }

    pub fn save(&self, path: &Path) -> Result<()> {
        if let Some(detail) = self.non_finite() {
            return Err(crate::error::Error::NotFinite {
                path: path.into(),
                detail: format!("{detail}: the compressed bake was not written"),
            });
        }
        self.write(path)
    }

    /// Writes without the finiteness check: tests make the damage `load` must refuse.
    pub(crate) fn write(&self, path: &Path) -> Result<()> {
        let header = Header {
            bake: self.header.clone(),
            codec: self.codec,
            stored_blocks: self.stored_blocks(),
            values: self.values,
            words: self.words.len(),
        };
        let json = serde_json::to_vec(&header).expect("header serialises");
        let parts: [&[u8]; 3] = [
            bytemuck::cast_slice(&self.index),
            bytemuck::cast_slice(&self.entries),
            bytemuck::cast_slice(&self.words),
        ];
        write_container(path, MAGIC, FORMAT_VERSION, &json, &parts)
    }

    pub fn load(path: &Path) -> Result<Self> {
        let (h, payload) =
            read_container(path, MAGIC, FORMAT_VERSION, "compressed bake", |json| {
                let h: Header =
                    serde_json::from_slice(json).map_err(|e| format!("corrupt header: {e}"))?;
                let dims = dims_of(&h.bake).map_err(|e| e.to_string())?;
                let slots = h.bake.slots();
                if h.words != h.values.div_ceil(h.codec.precision.per_word()) {
                    return Err(format!("{} words cannot hold {} values", h.words, h.values));
                }
                let words = h
                    .stored_blocks
                    .checked_mul(slots * ENTRY_WORDS)
                    .and_then(|e| e.checked_add(blocks::count(dims)))
                    .and_then(|w| w.checked_add(h.words))
                    .and_then(|w| w.checked_mul(4))
                    .ok_or("corrupt header: its sizes overflow")?;
                Ok((h, words))
            })?;
        let words: Vec<u32> = payload
            .chunks_exact(4)
            .map(|c| u32::from_le_bytes(c.try_into().unwrap()))
            .collect();
        let dims = dims_of(&h.bake)?;
        let nb = blocks::count(dims);
        let slots = h.bake.slots();
        let (index, rest) = words.split_at(nb);
        let (entries, coeffs) = rest.split_at(h.stored_blocks * slots * ENTRY_WORDS);
        let c = CompressedBake {
            header: h.bake,
            codec: h.codec,
            blocks: blocks::grid(dims),
            index: index.to_vec(),
            entries: entries.to_vec(),
            words: coeffs.to_vec(),
            values: h.values,
        };
        // The checksum catches damage; this catches a writer's bug before a kernel reads
        // out of bounds.
        let bad = |what: String| crate::error::Error::bad_file(path, what);
        let stored = c.index.iter().filter(|&&i| i != NOT_STORED).count();
        if stored != h.stored_blocks
            || c.index
                .iter()
                .any(|&i| i != NOT_STORED && i as usize >= stored)
        {
            return Err(bad(format!(
                "block index does not match its {} stored blocks",
                h.stored_blocks
            )));
        }
        for e in c.entries.chunks_exact(ENTRY_WORDS) {
            let kept = (e[0].count_ones() + e[1].count_ones()) as usize * c.bands();
            if e[2] as usize + kept > c.values {
                return Err(bad(format!(
                    "an entry reaches past the {} values",
                    c.values
                )));
            }
        }
        // Under a valid checksum, a writer's NaN would otherwise reach every frame.
        if let Some(detail) = c.non_finite() {
            return Err(crate::error::Error::NotFinite {
                path: path.into(),
                detail: format!("{detail}; it is made again"),
            });
        }
        Ok(c)
    }
}
