//! What one frame is, apart from the scene: image size, samples per pixel, seed and sun. A
//! request (render::request) resolves to one; frames, tiles and the reference take it.

use crate::scene::Scene;

/// What one frame is: image size, samples, seed and sun.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameSpec {
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    pub seed: u64,
    pub sun_azimuth: f64,
    pub sun_elevation: f64,
}

impl FrameSpec {
    pub fn from_scene(s: &Scene) -> Self {
        let c = &s.config;
        FrameSpec {
            width: c.output.size[0],
            height: c.output.size[1],
            spp: c.output.spp,
            seed: 1,
            sun_azimuth: c.sun.azimuth,
            sun_elevation: c.sun.elevation,
        }
    }
}
