//! Display encodings of scene-linear values.

/// sRGB encoding of a linear value in [0, 1], to 8 bits.
pub fn srgb(v: f32) -> u8 {
    let v = v.clamp(0.0, 1.0);
    let e = if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    };
    (e * 255.0 + 0.5) as u8
}

/// Rec. 709 luminance of linear `rgb`.
pub fn luminance(rgb: &[f32]) -> f64 {
    luminance_rgb([rgb[0] as f64, rgb[1] as f64, rgb[2] as f64])
}

/// [`luminance`] of f64 values (sums, albedos).
pub fn luminance_rgb(rgb: [f64; 3]) -> f64 {
    0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2]
}

#[cfg(test)]
mod tests {
    #[test]
    fn srgb_ends_and_midpoint() {
        assert_eq!(super::srgb(0.0), 0);
        assert_eq!(super::srgb(1.0), 255);
        // Linear 0.2140 is sRGB 0.5 (127.5 of 255).
        assert!((127..=128).contains(&super::srgb(0.214)));
        assert_eq!(super::srgb(2.0), 255);
        assert!((super::luminance(&[1.0, 1.0, 1.0]) - 1.0).abs() < 1e-12);
    }
}
