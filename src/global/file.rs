//! A scene's global grid in the cache as one file: the coarse bakes of the forest and of every
//! alone window, their fields as half floats. Half precision (11 significant bits, 2.4e-4
//! relative on average) is far inside the grid's own error and halves the cache; the scale
//! factors divide two such values, so they move by under 1e-3. Every process reads the grid
//! back from this file, so a first render and a cached one see the same values.
//!
//! A landscape holds 100,000 windows of a few hundred nodes, so the file stays small per bake:
//! - what the bakes share (solver, bands, ground, quantity) is written once per kind, and each
//!   bake's own part (model, hashes, dims, transform, solutions, statistics) as one short
//!   JSON array;
//! - the layers below the scene's ground (world z = 0) are left out: the grid's lattices reach
//!   two cells below it, and nothing samples there (leaves, wood and the ground's own sample
//!   half a cell up all lie at z >= 0; a point below is clamped to the lowest layer kept). They
//!   read back as copies of the lowest layer kept. On a 1 km2 forest of 92,729 trees this took
//!   the file from 272 MB to 159 MB, and its images are byte for byte those of the full file.

use std::path::Path;

use half::f16;
use serde::{Deserialize, Serialize};

use crate::bake::file::{read_container, write_container, BakeHeader, SolveStat};
use crate::bake::{Bake, Hash64};
use crate::error::{Error, Result};

pub const MAGIC: &[u8; 8] = b"FCLGRID\0";
pub const FORMAT_VERSION: u32 = 2;

/// One bake's own header fields: kind, model, content hash, key, dims, model to lattice,
/// solutions, statistics (solution, band, steps, residual, converged), and the layers left out
/// at the bottom.
#[derive(Serialize, Deserialize)]
struct Entry(
    usize,
    String,
    u64,
    u64,
    [usize; 3],
    [f32; 16],
    Vec<usize>,
    Vec<(usize, usize, usize, f32, bool)>,
    usize,
);

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Header {
    /// Headers with their per-bake fields cleared, one per distinct rest.
    kinds: Vec<BakeHeader>,
    bakes: Vec<Entry>,
}

/// `h` with the fields an [`Entry`] holds cleared.
fn kind_of(h: &BakeHeader) -> BakeHeader {
    BakeHeader {
        model: String::new(),
        content_hash: Hash64(0),
        key: Hash64(0),
        dims: [0; 3],
        model_to_lattice: [0.0; 16],
        solutions: Vec::new(),
        stats: Vec::new(),
        ..h.clone()
    }
}

/// Whole layers of a lattice of `nz` layers (world to lattice `m`, axis-aligned) below world
/// z = 0, at most all but one: what the file leaves out (global::predict counts the same).
pub fn layers_below_ground(m: &glam::Mat4, nz: usize) -> usize {
    let z = m.transform_point3(glam::Vec3::ZERO).z;
    if !(z.is_finite() && z >= 1.0) || m.z_axis.z <= 0.0 {
        return 0;
    }
    (z.floor() as usize).min(nz.saturating_sub(1))
}

fn below_ground(h: &BakeHeader) -> usize {
    layers_below_ground(&glam::Mat4::from_cols_array(&h.model_to_lattice), h.dims[2])
}

/// Writes `bakes` to `path` (atomically); values must be finite and within half range.
pub fn write(path: &Path, bakes: &[&Bake]) -> Result<()> {
    let mut bytes = Vec::new();
    let mut kinds: Vec<BakeHeader> = Vec::new();
    let mut entries = Vec::with_capacity(bakes.len());
    for b in bakes {
        if let Some(v) = b
            .payload
            .iter()
            .find(|v| !v.is_finite() || v.abs() > f16::MAX.to_f32())
        {
            return Err(Error::NotFinite {
                path: path.into(),
                detail: format!(
                    "coarse bake {} holds {v}, outside half-float range: nothing was written",
                    b.header.model
                ),
            });
        }
        let h = &b.header;
        let kind = kind_of(h);
        let k = match kinds.iter().position(|x| *x == kind) {
            Some(k) => k,
            None => {
                kinds.push(kind);
                kinds.len() - 1
            }
        };
        let crop = below_ground(h);
        let layer = h.dims[0] * h.dims[1];
        let field = layer * h.dims[2];
        for f in b.payload.chunks_exact(field.max(1)) {
            bytes.extend(
                f[crop * layer..]
                    .iter()
                    .flat_map(|&v| f16::from_f32(v).to_le_bytes()),
            );
        }
        entries.push(Entry(
            k,
            h.model.clone(),
            h.content_hash.0,
            h.key.0,
            h.dims,
            h.model_to_lattice,
            h.solutions.clone(),
            h.stats
                .iter()
                .map(|s| (s.solution, s.band, s.steps, s.residual as f32, s.converged))
                .collect(),
            crop,
        ));
    }
    let header = Header {
        kinds,
        bakes: entries,
    };
    let json = serde_json::to_vec(&header).expect("grid header serialises");
    write_container(path, MAGIC, FORMAT_VERSION, &json, &[&bytes])
}

/// The full header of entry `e`, or why it cannot be one.
fn header_of(e: Entry, kinds: &[BakeHeader]) -> std::result::Result<(BakeHeader, usize), String> {
    let Entry(k, model, content, key, dims, m2l, solutions, stats, crop) = e;
    let kind = kinds
        .get(k)
        .ok_or_else(|| format!("corrupt header: bake kind {k} of {}", kinds.len()))?;
    if crop > 0 && crop >= dims[2] {
        return Err(format!(
            "corrupt header: {crop} layers left out of {}",
            dims[2]
        ));
    }
    let h = BakeHeader {
        model,
        content_hash: Hash64(content),
        key: Hash64(key),
        dims,
        model_to_lattice: m2l,
        solutions,
        stats: stats
            .into_iter()
            .map(|(solution, band, steps, residual, converged)| SolveStat {
                solution,
                band,
                steps,
                residual: residual as f64,
                converged,
                seconds: 0.0,
            })
            .collect(),
        ..kind.clone()
    };
    Ok((h, crop))
}

/// Reads the bakes of a grid file.
pub fn read(path: &Path) -> Result<Vec<Bake>> {
    read_solutions(path, None)
}

/// Reads the bakes of a grid file with only the base solutions in `keep` (all of them where
/// None, or where a bake has flux vectors): what a render samples, without decoding the rest
/// (a scene's day path stores 11 solutions per window where one sun samples 4).
pub fn read_solutions(path: &Path, keep: Option<&[usize]>) -> Result<Vec<Bake>> {
    let (headers, bytes) = read_container(path, MAGIC, FORMAT_VERSION, "global grid", |json| {
        let h: Header = serde_json::from_slice(json).map_err(|e| format!("corrupt header: {e}"))?;
        let mut halves = 0usize;
        let mut out = Vec::with_capacity(h.bakes.len());
        for e in h.bakes {
            let (b, crop) = header_of(e, &h.kinds)?;
            let stored = b
                .checked_payload_floats()
                .map(|f| f - f / b.dims[2].max(1) * crop)
                .ok_or("corrupt header: its sizes overflow")?;
            halves = halves
                .checked_add(stored)
                .ok_or("corrupt header: its sizes overflow")?;
            out.push((b, crop));
        }
        Ok((
            out,
            halves
                .checked_mul(2)
                .ok_or("corrupt header: its sizes overflow")?,
        ))
    })?;
    let mut at = 0usize;
    let mut out = Vec::with_capacity(headers.len());
    for (mut h, crop) in headers {
        let layer = h.dims[0] * h.dims[1];
        let stored = layer * (h.dims[2] - crop);
        let nodes = layer * h.dims[2];
        let fields = h.payload_floats() / nodes.max(1);
        // Payload order [solution][band]; flux slots follow all the densities, so a bake with
        // them is read whole.
        let keep = keep.filter(|_| !h.moments);
        let mut payload = Vec::new();
        for f in 0..fields {
            if keep.is_none_or(|k| k.contains(&h.solutions[f / h.solved_bands])) {
                let values: Vec<f32> = bytes[2 * at..2 * (at + stored)]
                    .chunks_exact(2)
                    .map(|c| f16::from_le_bytes([c[0], c[1]]).to_f32())
                    .collect();
                for _ in 0..crop {
                    payload.extend_from_slice(&values[..layer]);
                }
                payload.extend(values);
            }
            at += stored;
        }
        if let Some(k) = keep {
            h.solutions.retain(|s| k.contains(s));
            h.stats.retain(|s| k.contains(&s.solution));
        }
        if let Some(detail) = crate::bake::file::non_finite(&payload) {
            return Err(Error::NotFinite {
                path: path.into(),
                detail: format!("the grid holds {detail}: bake again"),
            });
        }
        out.push(Bake { header: h, payload });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bake::{bake_quantity, BakeInput, Quantity};
    use crate::config::BakeSettings;
    use crate::lattice::grid::Dims;
    use crate::solve::{Backend, TimeStepping};

    fn small() -> Bake {
        let s = BakeSettings {
            size: 6,
            bands: vec![super::super::luminance_band(&BakeSettings::default().bands)],
            ..Default::default()
        };
        let mut input = BakeInput::empty(Dims::new(6, 5, 4).unwrap());
        input.nu[40] = 0.6;
        let mut solver = TimeStepping::new(Backend::Reference);
        bake_quantity(&input, &s, &mut solver, Quantity::Total, |_| {}).unwrap()
    }

    #[test]
    fn a_grid_file_reads_back_to_half_precision_and_refuses_damage() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("g.fclg");
        let b = small();
        write(&p, &[&b, &b]).unwrap();
        let back = read(&p).unwrap();
        assert_eq!(back.len(), 2);
        assert_eq!(back[1].header, b.header);
        for (x, y) in b.payload.iter().zip(&back[0].payload) {
            assert!(
                (x - y).abs() <= 5e-4 * x.abs() + 1e-7,
                "{x} read back as {y}"
            );
        }
        let mut bytes = std::fs::read(&p).unwrap();
        bytes.truncate(bytes.len() - 9);
        std::fs::write(&p, &bytes).unwrap();
        let e = read(&p)
            .err()
            .expect("a truncated file is refused")
            .to_string();
        assert!(e.contains("g.fclg") && e.contains("truncated"), "{e}");
        // A lattice whose world z = 0 lies at layer 2 keeps layers 2 and up; the two below
        // read back as copies of layer 2.
        let mut low = small();
        low.header.model_to_lattice[14] = 2.3;
        write(&p, &[&low, &b]).unwrap();
        let back = read(&p).unwrap();
        assert_eq!(back[0].header, low.header);
        let [nx, ny, nz] = low.header.dims;
        let layer = nx * ny;
        for (f, (want, got)) in low
            .payload
            .chunks_exact(layer * nz)
            .zip(back[0].payload.chunks_exact(layer * nz))
            .enumerate()
        {
            for z in 0..nz {
                for i in 0..layer {
                    let w = want[layer * z.max(2) + i];
                    let g = got[layer * z + i];
                    assert!(
                        (w - g).abs() <= 5e-4 * w.abs() + 1e-7,
                        "field {f} z {z}: {w} vs {g}"
                    );
                }
            }
        }
        // Only some solutions: the others are not decoded, and the header says which remain.
        let want = [b.header.solutions[1]];
        let part = read_solutions(&p, Some(&want)).unwrap();
        assert_eq!(part[1].header.solutions, want);
        let nodes = b.header.nodes() * b.header.solved_bands;
        assert_eq!(part[1].payload.len(), nodes);
        assert_eq!(part[1].payload, back[1].payload[nodes..2 * nodes]);
        assert!(part[1].header.stats.iter().all(|s| s.solution == want[0]));
        let mut big = small();
        big.payload[3] = 1e6;
        let e = write(&p, &[&big]).unwrap_err().to_string();
        assert!(e.contains("half-float range"), "{e}");
    }
}
