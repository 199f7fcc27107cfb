//! Sun paths for animations (the `[animation]` table), frame numbers and output names.

use crate::error::{Error, Result};

/// Frames "A-B" or "N", inclusive, from 1.
pub fn parse_frames(s: &str) -> std::result::Result<(u32, u32), String> {
    let p = |v: &str| {
        v.trim()
            .parse::<u32>()
            .ok()
            .filter(|&n| n >= 1)
            .ok_or_else(|| format!("{v:?} is not a frame number (from 1)"))
    };
    match s.split_once('-') {
        Some((a, b)) => {
            let (a, b) = (p(a)?, p(b)?);
            if a > b {
                return Err(format!("frame range {s:?} runs backwards"));
            }
            Ok((a, b))
        }
        None => p(s).map(|n| (n, n)),
    }
}

/// `pattern` with its run of `#` replaced by `n`, zero-padded to the run's length.
pub fn frame_path(pattern: &str, n: u32) -> Result<String> {
    let start = pattern.find('#').ok_or_else(|| {
        Error::invalid(
            "output pattern",
            pattern,
            "needs a run of # for the frame number, e.g. out/frame.####.exr",
        )
    })?;
    let len = pattern[start..].chars().take_while(|&c| c == '#').count();
    Ok(format!(
        "{}{:0len$}{}",
        &pattern[..start],
        n,
        &pattern[start + len..]
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::AnimationDef;

    #[test]
    fn paper_path_spans_90_degrees_about_the_zenith() {
        let a = AnimationDef::default();
        assert_eq!(a.sun_at(1), (270.0, 45.0));
        assert_eq!(a.sun_at(24), (90.0, 45.0));
        let mid = a.sun_at(12);
        assert!(mid.1 > 85.0, "{mid:?}");
    }

    #[test]
    fn keyframes_interpolate_the_short_way_and_names_pad() {
        let a = AnimationDef {
            frames: 10,
            azimuth: 0.0,
            keyframes: vec![
                crate::config::SunKey {
                    frame: 1,
                    azimuth: 350.0,
                    elevation: 10.0,
                },
                crate::config::SunKey {
                    frame: 3,
                    azimuth: 10.0,
                    elevation: 30.0,
                },
            ],
        };
        assert_eq!(a.sun_at(2), (0.0, 20.0));
        assert_eq!(a.sun_at(9), (10.0, 30.0));
        assert_eq!(frame_path("out/f.####.exr", 7).unwrap(), "out/f.0007.exr");
        assert!(frame_path("out/f.exr", 7).is_err());
        assert_eq!(parse_frames("3-12"), Ok((3, 12)));
        assert!(parse_frames("5-2").is_err() && parse_frames("0").is_err());
    }
}
