//! Frames and animations as a command asks for them: the scene's `[output]`, `[sun]` and
//! `[animation]` with the command line's overrides, checked here once, so every command that
//! renders accepts and refuses the same values with the same message.

use super::spec::FrameSpec;
use crate::config::AnimationDef;
use crate::error::{Error, Result};
use crate::render::layout::SHADE_CHANNELS;
use crate::scene::Scene;

/// Largest image side, in pixels.
pub const MAX_SIDE: u32 = 16384;
/// Smallest tile edge: a tile holds whole 4 x 2 ray packets.
pub const MIN_TILE: u32 = 8;

/// Overrides of a scene's frame; None keeps the scene's value.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrameRequest {
    pub size: Option<(u32, u32)>,
    pub spp: Option<u32>,
    /// Sun azimuth and elevation, degrees.
    pub sun: Option<(f64, f64)>,
    pub seed: Option<u64>,
    /// Tile edge in pixels (default: `job::default_tile`).
    pub tile: Option<u32>,
}

impl FrameRequest {
    /// The scene's frame with the overrides, checked.
    pub fn resolve(&self, scene: &Scene) -> Result<FrameSpec> {
        let mut spec = FrameSpec::from_scene(scene);
        if let Some(seed) = self.seed {
            spec.seed = seed;
        }
        if let Some((w, h)) = self.size {
            for v in [w, h] {
                if !(1..=MAX_SIDE).contains(&v) {
                    return Err(Error::invalid(
                        "--size",
                        format!("{w}x{h}"),
                        &format!("each side must be 1..{MAX_SIDE} pixels"),
                    ));
                }
            }
            (spec.width, spec.height) = (w, h);
        }
        if let Some(s) = self.spp {
            if !matches!(s, 1 | 4) {
                return Err(Error::invalid("--spp", s, "must be 1 or 4"));
            }
            spec.spp = s;
        }
        if let Some((az, el)) = self.sun {
            if !(az.is_finite() && el.is_finite() && (-90.0..=90.0).contains(&el)) {
                return Err(Error::invalid(
                    "--sun",
                    format!("{az},{el}"),
                    "the azimuth must be finite and the elevation lie in [-90, 90] degrees",
                ));
            }
            (spec.sun_azimuth, spec.sun_elevation) = (az, el);
        }
        // The frame's channels on the host and the device.
        crate::budget::check(
            &format!("a frame of {}x{} pixels", spec.width, spec.height),
            2.0 * (spec.width as f64 * spec.height as f64) * (SHADE_CHANNELS * 4) as f64,
            "render fewer pixels (--size or output.size)",
        )?;
        Ok(spec)
    }

    /// The tile edge, checked, for `spec`'s frame shared by `ranks` (default:
    /// `job::default_tile`).
    pub fn tile(&self, spec: &FrameSpec, ranks: usize) -> Result<u32> {
        let t = self
            .tile
            .unwrap_or_else(|| super::job::default_tile(spec.width, spec.height, ranks));
        if t < MIN_TILE {
            return Err(Error::invalid(
                "--tile",
                t,
                &format!("at least {MIN_TILE} pixels"),
            ));
        }
        Ok(t)
    }
}

/// Which frames of the scene's animation to render: a range, one frame, or (neither) all.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct AnimationRequest {
    pub frames: Option<(u32, u32)>,
    pub frame: Option<u32>,
}

impl AnimationRequest {
    /// First and last frame (inclusive, from 1), checked against the animation's length.
    pub fn resolve(&self, anim: &AnimationDef) -> Result<(u32, u32)> {
        let (first, last) = self
            .frame
            .map(|n| (n, n))
            .or(self.frames)
            .unwrap_or((1, anim.frames));
        let what = if self.frame.is_some() {
            "--frame"
        } else {
            "--frames"
        };
        if first < 1 || first > last {
            return Err(Error::invalid(
                what,
                format!("{first}-{last}"),
                "frames count from 1 and a range runs forwards",
            ));
        }
        if last > anim.frames {
            return Err(Error::invalid(
                what,
                last,
                &format!(
                    "past the animation's {} frames ([animation] frames)",
                    anim.frames
                ),
            ));
        }
        Ok((first, last))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_are_checked_alike_everywhere() {
        let s = Scene::builtin().unwrap();
        let ok = FrameRequest {
            size: Some((64, 32)),
            spp: Some(4),
            sun: Some((-30.0, 40.0)),
            ..Default::default()
        }
        .resolve(&s)
        .unwrap();
        assert_eq!((ok.width, ok.height, ok.spp), (64, 32, 4));
        assert_eq!((ok.sun_azimuth, ok.sun_elevation), (-30.0, 40.0));
        for bad in [
            FrameRequest {
                spp: Some(2),
                ..Default::default()
            },
            FrameRequest {
                size: Some((0, 4)),
                ..Default::default()
            },
            FrameRequest {
                sun: Some((0.0, 91.0)),
                ..Default::default()
            },
            FrameRequest {
                sun: Some((f64::NAN, 10.0)),
                ..Default::default()
            },
        ] {
            assert!(bad.resolve(&s).is_err(), "{bad:?}");
        }
        assert!(FrameRequest {
            tile: Some(4),
            ..Default::default()
        }
        .tile(&ok, 1)
        .is_err());
        let auto = |w, h, ranks| {
            let spec = FrameSpec {
                width: w,
                height: h,
                ..ok
            };
            FrameRequest::default().tile(&spec, ranks).unwrap()
        };
        // The largest tiles that leave every rank at least four.
        assert_eq!(auto(512, 512, 1), 256);
        assert_eq!(auto(512, 512, 2), 128);
        assert_eq!(auto(512, 512, 4), 128);
        assert_eq!(auto(512, 512, 8), 64);
        assert_eq!(auto(1920, 1080, 8), 256);
        assert_eq!(auto(64, 32, 1), 64);
    }

    #[test]
    fn frame_zero_and_frames_past_the_end_are_refused() {
        let anim = AnimationDef::default();
        let all = AnimationRequest::default().resolve(&anim).unwrap();
        assert_eq!(all, (1, anim.frames));
        let one = AnimationRequest {
            frame: Some(3),
            frames: None,
        };
        assert_eq!(one.resolve(&anim).unwrap(), (3, 3));
        for bad in [
            AnimationRequest {
                frame: Some(0),
                frames: None,
            },
            AnimationRequest {
                frame: None,
                frames: Some((0, 2)),
            },
            AnimationRequest {
                frame: Some(anim.frames + 1),
                frames: None,
            },
        ] {
            assert!(bad.resolve(&anim).is_err(), "{bad:?}");
        }
    }
}
