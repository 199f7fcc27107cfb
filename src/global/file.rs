//! A scene's global grid in the cache as one file: the coarse bakes of the forest and of every
//! alone window, their headers as JSON and their fields as half floats. Half precision (11
//! significant bits, 2.4e-4 relative on average) is far inside the grid's own error and halves
//! the cache; the scale factors divide two such values, so they move by under 1e-3. Every
//! process reads the grid back from this file, so a first render and a cached one see the
//! same values.

use std::path::Path;

use half::f16;
use serde::{Deserialize, Serialize};

use crate::bake::file::{read_container, write_container, BakeHeader};
use crate::bake::Bake;
use crate::error::{Error, Result};

pub const MAGIC: &[u8; 8] = b"FCLGRID\0";
pub const FORMAT_VERSION: u32 = 1;

#[derive(Serialize, Deserialize)]
struct Header {
    bakes: Vec<BakeHeader>,
}

/// Writes `bakes` to `path` (atomically); values must be finite and within half range.
pub fn write(path: &Path, bakes: &[&Bake]) -> Result<()> {
    let mut bytes = Vec::new();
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
        bytes.extend(
            b.payload
                .iter()
                .flat_map(|&v| f16::from_f32(v).to_le_bytes()),
        );
    }
    let header = Header {
        bakes: bakes.iter().map(|b| b.header.clone()).collect(),
    };
    let json = serde_json::to_vec(&header).expect("grid header serialises");
    write_container(path, MAGIC, FORMAT_VERSION, &json, &[&bytes])
}

/// Reads the bakes of a grid file.
pub fn read(path: &Path) -> Result<Vec<Bake>> {
    let (header, bytes) = read_container(path, MAGIC, FORMAT_VERSION, "global grid", |json| {
        let h: Header = serde_json::from_slice(json).map_err(|e| format!("corrupt header: {e}"))?;
        let floats = h
            .bakes
            .iter()
            .try_fold(0usize, |n, b| n.checked_add(b.checked_payload_floats()?))
            .and_then(|f| f.checked_mul(2))
            .ok_or("corrupt header: its sizes overflow")?;
        Ok((h, floats))
    })?;
    let mut values = bytes
        .chunks_exact(2)
        .map(|c| f16::from_le_bytes([c[0], c[1]]).to_f32());
    let mut out = Vec::with_capacity(header.bakes.len());
    for h in header.bakes {
        let payload: Vec<f32> = values.by_ref().take(h.payload_floats()).collect();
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
        let mut big = small();
        big.payload[3] = 1e6;
        let e = write(&p, &[&big]).unwrap_err().to_string();
        assert!(e.contains("half-float range"), "{e}");
    }
}
