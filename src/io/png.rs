//! PNG output, written atomically.

use std::path::Path;

use super::atomic::write_atomic;
use crate::error::{Error, Result};

/// Encodes any `image` buffer as PNG and writes it to `path` atomically.
pub fn write_png<P, C>(path: &Path, img: &image::ImageBuffer<P, C>) -> Result<()>
where
    P: image::PixelWithColorType,
    [P::Subpixel]: image::EncodableLayout,
    C: std::ops::Deref<Target = [P::Subpixel]>,
{
    write_atomic(path, &encode(path, img)?)
}

/// The PNG file's bytes (`path` only names it in errors).
pub fn encode<P, C>(path: &Path, img: &image::ImageBuffer<P, C>) -> Result<Vec<u8>>
where
    P: image::PixelWithColorType,
    [P::Subpixel]: image::EncodableLayout,
    C: std::ops::Deref<Target = [P::Subpixel]>,
{
    let mut bytes = Vec::new();
    img.write_to(
        &mut std::io::Cursor::new(&mut bytes),
        image::ImageFormat::Png,
    )
    .map_err(|e| Error::bad_file(path, format!("PNG encoding failed: {e}")))?;
    Ok(bytes)
}
