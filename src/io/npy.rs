//! NumPy .npy (format 1.0) for float32 fields. Lattice fields are x-fastest, so they are
//! written in Fortran order with shape (nx, ny, nz): numpy then indexes them `[x, y, z]`.

use std::path::Path;

use crate::error::{Error, Result};

pub fn npy_bytes_header(shape: &[usize]) -> Vec<u8> {
    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    let shape = if dims.len() == 1 {
        format!("({},)", dims[0])
    } else {
        format!("({})", dims.join(", "))
    };
    let mut dict = format!("{{'descr': '<f4', 'fortran_order': True, 'shape': {shape}, }}");
    // Magic (6) + version (2) + length (2) + dict + '\n' is padded to a multiple of 64.
    let total = 10 + dict.len() + 1;
    dict.push_str(&" ".repeat((64 - total % 64) % 64));
    dict.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend_from_slice(&(dict.len() as u16).to_le_bytes());
    out.extend_from_slice(dict.as_bytes());
    out
}

/// Writes `data` (first axis fastest) with `shape`, atomically.
pub fn write_f32(path: &Path, shape: &[usize], data: &[f32]) -> Result<()> {
    let mut out = super::atomic::Outputs::default();
    stage_f32(&mut out, path, shape, data)?;
    out.commit()
}

/// Stages `data` with `shape` in `out` (committed with the command's other files).
pub fn stage_f32(
    out: &mut super::atomic::Outputs,
    path: &Path,
    shape: &[usize],
    data: &[f32],
) -> Result<()> {
    if shape.iter().product::<usize>() != data.len() {
        return Err(Error::invalid(
            "npy shape",
            format!("{shape:?}"),
            "does not match the data length",
        ));
    }
    out.stage_with(path, |w| {
        w.write_all(&npy_bytes_header(shape))?;
        w.write_all(bytemuck::cast_slice(data))
    })
}

/// Reads a float32 .npy written by [`write_f32`] (for tests and tools): `(shape, data)`.
pub fn read_f32(path: &Path) -> Result<(Vec<usize>, Vec<f32>)> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let bad = |d: &str| Error::bad_file(path, d.to_string());
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return Err(bad("not a .npy file"));
    }
    let hlen = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    let header = std::str::from_utf8(
        bytes
            .get(10..10 + hlen)
            .ok_or_else(|| bad("truncated header"))?,
    )
    .map_err(|_| bad("header is not text"))?;
    if !header.contains("'<f4'") || !header.contains("'fortran_order': True") {
        return Err(bad("expected little-endian float32 in Fortran order"));
    }
    let s = header
        .split("'shape': (")
        .nth(1)
        .and_then(|r| r.split(')').next())
        .ok_or_else(|| bad("no shape"))?;
    let shape: Vec<usize> = s
        .split(',')
        .filter(|t| !t.trim().is_empty())
        .map(|t| t.trim().parse().unwrap_or(0))
        .collect();
    let payload = &bytes[10 + hlen..];
    if payload.len() != 4 * shape.iter().product::<usize>() {
        return Err(bad("payload length does not match the shape"));
    }
    Ok((
        shape,
        payload
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect(),
    ))
}
