//! Wavelength bands and the leaf optics a bake uses in each: the built-in default is three
//! PROSPECT-D band averages (scene::optics has the named sets and how (r, t) become lattice
//! parameters).

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::lattice::omega::Medium;

/// One wavelength band with the leaf optics the bake uses for it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Band {
    pub name: String,
    /// Band limits in nm.
    pub nm: [f64; 2],
    /// Leaf reflectance and transmittance in this band.
    pub reflectance: f64,
    pub transmittance: f64,
}

impl Band {
    pub fn medium(&self) -> Result<Medium> {
        let (r, t) = (self.reflectance, self.transmittance);
        if !(0.0..=1.0).contains(&r) || !(0.0..=1.0).contains(&t) || r + t > 1.0 {
            return Err(Error::invalid(
                &format!("band {} optics", self.name),
                format!("r = {r}, t = {t}"),
                "need r, t >= 0 and r + t <= 1",
            ));
        }
        let g = if r + t > 0.0 {
            4.0 / 9.0 * (t - r) / (t + r)
        } else {
            0.0
        };
        Medium::new(r + t, 1.0 - r - t, g)
    }
}

pub fn default_bands() -> Vec<Band> {
    let band = |name: &str, nm: [f64; 2], r: f64, t: f64| Band {
        name: name.into(),
        nm,
        reflectance: r,
        transmittance: t,
    };
    vec![
        band("red", [630.0, 690.0], 0.04419, 0.02146),
        band("green", [520.0, 560.0], 0.14535, 0.14259),
        band("blue", [450.0, 490.0], 0.04206, 0.00504),
    ]
}

impl Band {
    /// This band's value of a linear RGB colour: by name (red, green, blue), else by the band's
    /// centre wavelength (blue below 490 nm, red from 580 nm).
    pub fn of_rgb(&self, rgb: [f64; 3]) -> f64 {
        match self.name.as_str() {
            "red" => rgb[0],
            "green" => rgb[1],
            "blue" => rgb[2],
            _ => {
                let centre = 0.5 * (self.nm[0] + self.nm[1]);
                rgb[if centre < 490.0 {
                    2
                } else if centre < 580.0 {
                    1
                } else {
                    0
                }]
            }
        }
    }
}

/// True if every band has the same optics: one solve then serves all of them.
pub fn is_grey(bands: &[Band]) -> bool {
    bands
        .windows(2)
        .all(|w| w[0].reflectance == w[1].reflectance && w[0].transmittance == w[1].transmittance)
}
