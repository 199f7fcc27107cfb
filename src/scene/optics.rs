//! Leaf optics and the lattice parameters that follow from them.
//!
//! Built-in leaves: PROSPECT-D band averages (prosail 2.0.5; N = 1.5, Cab = 40, Car = 8,
//! Cbrown = 0, Cw = 0.01, Cm = 0.009, Ant = 0), reflectance r and transmittance t averaged
//! over blue 450-490, green 520-560 and red 630-690 nm.
//!
//! From (r, t) per band, per interaction (nu gives the chance of one per step):
//! - `sigma_s = r + t` (leaf albedo), `sigma_a = 1 - r - t`, so `sigma_t = 1`;
//! - `g = (4/9) (t - r) / (t + r)`, the mean scattering cosine of bi-Lambertian leaves with
//!   uniformly random orientation (the naive `(t - r)/(t + r)` is far too strong).

pub use crate::config::band::{default_bands, is_grey, Band};
use crate::error::{Error, Result};
use crate::lattice::omega::Medium;

/// A named leaf: (name, what it is, (reflectance, transmittance) for red, green, blue).
pub type LeafOptics = (&'static str, &'static str, [(f64, f64); 3]);

/// Built-in leaf optics, by name: (name, what it is, (r, t) for red, green, blue).
///
/// - `prospect-d` (the default) and `prospect-5`: modelled leaves, as [`default_bands`].
/// - `birch`, `birch-senesced`: Betula ermanii, summer flush and senesced leaves;
///   `goldenrod`: Solidago altissima, upper leaves. Measured spectra (JaLTER Noda ERDP-2013-02,
///   via the R package photobiologyPlants), band averages over the same nm ranges, and the mean
///   of the adaxial and abaxial faces: leaves in random orientation are lit from both sides.
pub const LEAF_OPTICS: [LeafOptics; 5] = [
    (
        "prospect-d",
        "PROSPECT-D model leaf (default)",
        [(0.04419, 0.02146), (0.14535, 0.14259), (0.04206, 0.00504)],
    ),
    (
        "prospect-5",
        "PROSPECT-5 model leaf",
        [(0.04452, 0.02367), (0.1085, 0.11818), (0.04484, 0.00363)],
    ),
    (
        "birch",
        "Betula ermanii, summer flush (measured)",
        [(0.076075, 0.046075), (0.12946, 0.1199), (0.06474, 0.024085)],
    ),
    (
        "birch-senesced",
        "Betula ermanii, senesced (measured)",
        [(0.35226, 0.36787), (0.27441, 0.26671), (0.085335, 0.041665)],
    ),
    (
        "goldenrod",
        "Solidago altissima, upper leaves (measured)",
        [
            (0.10073, 0.113755),
            (0.193545, 0.22338),
            (0.081035, 0.06787),
        ],
    ),
];

/// The bands of `bands` with their leaf optics replaced by the built-in set `name`; bands are
/// matched by name (red, green, blue).
pub fn with_leaf_optics(bands: &[Band], name: &str) -> Result<Vec<Band>> {
    let names: Vec<&str> = LEAF_OPTICS.iter().map(|o| o.0).collect();
    let (_, _, rt) = LEAF_OPTICS.iter().find(|o| o.0 == name).ok_or_else(|| {
        Error::invalid(
            "leaf optics",
            name,
            &format!("known optics: {}", names.join(", ")),
        )
    })?;
    bands
        .iter()
        .map(|b| {
            let k = ["red", "green", "blue"]
                .iter()
                .position(|n| *n == b.name)
                .ok_or_else(|| {
                    Error::invalid(
                        &format!("leaf optics {name}"),
                        &b.name,
                        "built-in optics cover the bands red, green and blue only",
                    )
                })?;
            Ok(Band {
                reflectance: rt[k].0,
                transmittance: rt[k].1,
                ..b.clone()
            })
        })
        .collect()
}

/// Area-weighted mean of several leaf materials' bands (each a full set, same band names):
/// one leaf medium per model, exact when a model has one leaf material.
pub fn area_weighted(sets: &[(f64, Vec<Band>)]) -> Option<Vec<Band>> {
    let total: f64 = sets.iter().map(|s| s.0).sum();
    let first = &sets.first()?.1;
    if total <= 0.0 {
        return Some(first.clone());
    }
    Some(
        first
            .iter()
            .enumerate()
            .map(|(k, b)| Band {
                reflectance: sets.iter().map(|(a, s)| a * s[k].reflectance).sum::<f64>() / total,
                transmittance: sets
                    .iter()
                    .map(|(a, s)| a * s[k].transmittance)
                    .sum::<f64>()
                    / total,
                ..b.clone()
            })
            .collect(),
    )
}

/// Bark albedo (grey): visible bark reflectance is typically 0.1-0.3; nothing measured in the
/// project's data, so a middle value. Wood is opaque: it reflects, never transmits.
pub const BARK_ALBEDO: f64 = 0.2;

/// Bark as a lattice medium (the same in every band): albedo [`BARK_ALBEDO`], and the mean
/// cosine of an opaque Lambertian reflector in random orientation, (4/9)(0 - r)/r = -4/9.
pub fn bark_medium() -> Medium {
    Medium::new(BARK_ALBEDO, 1.0 - BARK_ALBEDO, -4.0 / 9.0).expect("valid bark optics")
}

/// Effective per-interaction optics of a cell whose interactions meet wood with chance
/// `wood_share` (voxels::voxelize): albedo and mean cosine are the interaction-weighted means.
/// The bake does not use an effective g; it mixes the two phase functions exactly (the
/// `_mixed` kernels). Returns (sigma_s, sigma_a, g), the values `forestcl voxelize` writes.
pub fn mix(band: &Band, wood_share: f64) -> Result<(f64, f64, f64)> {
    let (l, w) = (band.medium()?, bark_medium());
    let (wl, ww) = (1.0 - wood_share, wood_share);
    let s = wl * l.sigma_s + ww * w.sigma_s;
    let g = if s > 0.0 {
        (wl * l.sigma_s * l.g + ww * w.sigma_s * w.g) / s
    } else {
        0.0
    };
    Ok((s, wl * l.sigma_a + ww * w.sigma_a, g))
}
