//! Named plants. Sizes are typical of the species; triangle counts are what the presets are
//! tuned for (tests check them).

use super::{Envelope, LeafShape, Level, Params};
use crate::error::{Error, Result};

/// Preset names, for help texts and errors.
pub const NAMES: [&str; 5] = ["catalpa", "conifer", "shrub", "sapling", "small"];

const fn level(
    children: usize,
    angle: f64,
    length_ratio: f64,
    start: f64,
    sides: usize,
    segments: usize,
) -> Level {
    Level {
        children,
        angle,
        length_ratio,
        start,
        sides,
        segments,
    }
}

pub fn preset(name: &str) -> Result<Params> {
    Ok(match name {
        // A broadleaf in the spirit of the paper's Catalpa: 10 m, a broad round crown of big
        // heart-shaped leaves, about 300K triangles.
        "catalpa" => Params {
            name: "catalpa",
            stems: 1,
            stem_spread: 0.0,
            height: 7.0,
            trunk_radius: 0.22,
            radius_ratio: 0.55,
            levels: vec![
                level(9, 55.0, 0.62, 0.35, 12, 14),
                level(8, 45.0, 0.5, 0.2, 8, 8),
                level(7, 45.0, 0.5, 0.15, 5, 5),
                level(5, 40.0, 0.55, 0.2, 3, 3),
                level(0, 0.0, 0.0, 0.0, 3, 2),
            ],
            envelope: Envelope::Round,
            up_bias: 0.12,
            wiggle: 0.08,
            leaves_per_m: 19.5,
            leaf_level: 3,
            leaf_length: 0.2,
            leaf_width: 0.17,
            leaf_angle: 50.0,
            leaf_shape: LeafShape::Heart { n: 7 },
            cup: 0.12,
        },
        // A spruce-like conifer: 12 m, whorled drooping branches in a cone, needles.
        "conifer" => Params {
            name: "conifer",
            stems: 1,
            stem_spread: 0.0,
            height: 12.0,
            trunk_radius: 0.16,
            radius_ratio: 0.3,
            levels: vec![
                level(56, 78.0, 0.28, 0.1, 10, 24),
                level(12, 55.0, 0.35, 0.1, 4, 5),
                level(4, 45.0, 0.45, 0.2, 3, 2),
                level(0, 0.0, 0.0, 0.0, 3, 2),
            ],
            envelope: Envelope::Cone,
            up_bias: -0.04,
            wiggle: 0.05,
            leaves_per_m: 60.0,
            leaf_level: 1,
            leaf_length: 0.07,
            leaf_width: 0.018,
            leaf_angle: 55.0,
            leaf_shape: LeafShape::Needle,
            cup: 0.0,
        },
        // A multi-stemmed shrub, 1.8 m, ovate leaves.
        "shrub" => Params {
            name: "shrub",
            stems: 6,
            stem_spread: 35.0,
            height: 1.8,
            trunk_radius: 0.025,
            radius_ratio: 0.6,
            levels: vec![
                level(6, 45.0, 0.45, 0.3, 6, 6),
                level(4, 40.0, 0.5, 0.2, 4, 3),
                level(0, 0.0, 0.0, 0.0, 3, 2),
            ],
            envelope: Envelope::Round,
            up_bias: 0.2,
            wiggle: 0.1,
            leaves_per_m: 30.0,
            leaf_level: 1,
            leaf_length: 0.07,
            leaf_width: 0.04,
            leaf_angle: 55.0,
            leaf_shape: LeafShape::Ovate { n: 3 },
            cup: 0.1,
        },
        // A young broadleaf, 3 m.
        "sapling" => Params {
            name: "sapling",
            stems: 1,
            stem_spread: 0.0,
            height: 3.0,
            trunk_radius: 0.04,
            radius_ratio: 0.5,
            levels: vec![
                level(10, 45.0, 0.4, 0.4, 8, 10),
                level(5, 40.0, 0.5, 0.2, 4, 4),
                level(0, 0.0, 0.0, 0.0, 3, 2),
            ],
            envelope: Envelope::Round,
            up_bias: 0.15,
            wiggle: 0.08,
            leaves_per_m: 22.0,
            leaf_level: 1,
            leaf_length: 0.08,
            leaf_width: 0.06,
            leaf_angle: 50.0,
            leaf_shape: LeafShape::Ovate { n: 3 },
            cup: 0.1,
        },
        // A tiny tree for tests: 2 m, a few thousand triangles.
        "small" => Params {
            name: "small",
            stems: 1,
            stem_spread: 0.0,
            height: 2.0,
            trunk_radius: 0.05,
            radius_ratio: 0.5,
            levels: vec![
                level(8, 55.0, 0.6, 0.35, 6, 6),
                level(5, 45.0, 0.55, 0.2, 4, 3),
                level(0, 0.0, 0.0, 0.0, 3, 2),
            ],
            envelope: Envelope::Round,
            up_bias: 0.25,
            wiggle: 0.08,
            leaves_per_m: 16.0,
            leaf_level: 1,
            leaf_length: 0.12,
            leaf_width: 0.08,
            leaf_angle: 50.0,
            leaf_shape: LeafShape::Ovate { n: 3 },
            cup: 0.1,
        },
        _ => {
            return Err(Error::invalid(
                "plant preset",
                name,
                &format!("known presets: {}", NAMES.join(", ")),
            ))
        }
    })
}
