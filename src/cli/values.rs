//! Value parsers for the command line: numbers are finite, counts are whole and not negative,
//! and every refusal names what was wrong. A leading minus is accepted everywhere (the commands
//! allow negative numbers), so a negative count reaches these parsers and gets a plain answer.

use std::str::FromStr;

/// A finite number (NaN and infinity refused).
pub fn finite(s: &str) -> Result<f64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("{s:?} is not a number"))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("{s:?} is not a finite number"))
    }
}

/// A finite number greater than zero.
pub fn positive(s: &str) -> Result<f64, String> {
    let v = finite(s)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(format!("{v} must be greater than 0"))
    }
}

/// A whole number >= 0 of type `T`.
pub fn whole<T: FromStr>(s: &str) -> Result<T, String> {
    let t = s.trim();
    if t.starts_with('-') && t[1..].chars().all(|c| c.is_ascii_digit()) && t.len() > 1 {
        return Err(format!("{t} is negative: a whole number >= 0 is needed"));
    }
    t.parse::<T>()
        .map_err(|_| format!("{s:?} is not a whole number >= 0 (or is too large)"))
}

/// A whole number >= 1 of type `T`.
pub fn count<T: FromStr + PartialEq + From<u8>>(s: &str) -> Result<T, String> {
    let v: T = whole(s).map_err(|e| e.replace(">= 0", ">= 1"))?;
    if v == T::from(0) {
        Err("0 is not allowed: a whole number >= 1 is needed".into())
    } else {
        Ok(v)
    }
}

/// Two finite numbers `A,B`, e.g. a sun azimuth and elevation.
pub fn pair(s: &str) -> Result<(f64, f64), String> {
    let (a, b) = s
        .split_once(',')
        .ok_or_else(|| format!("expected A,B, got {s:?}"))?;
    Ok((finite(a)?, finite(b)?))
}

/// Three finite numbers `X,Y,Z`.
pub fn triple(s: &str) -> Result<[f64; 3], String> {
    let v: Vec<&str> = s.split(',').collect();
    if v.len() != 3 {
        return Err(format!("expected X,Y,Z, got {s:?}"));
    }
    Ok([finite(v[0])?, finite(v[1])?, finite(v[2])?])
}

/// An image size `WxH` in pixels, each at least 1.
pub fn size(s: &str) -> Result<(u32, u32), String> {
    let (a, b) = s
        .split_once('x')
        .ok_or_else(|| format!("expected WxH, got {s:?}"))?;
    let p = |v: &str| count::<u32>(v).map_err(|e| format!("{e} (pixels, in {s:?})"));
    Ok((p(a)?, p(b)?))
}

/// Every subcommand accepts negative numbers as values, so `--sun -30,40` and `--g -0.5` reach
/// their parsers instead of being taken for flags.
pub fn allow_negative_everywhere(cmd: clap::Command) -> clap::Command {
    cmd.allow_negative_numbers(true)
        .mut_subcommands(allow_negative_everywhere)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refusals_say_why() {
        assert!(whole::<u32>("-5").unwrap_err().contains("negative"));
        assert!(count::<u32>("0").unwrap_err().contains(">= 1"));
        assert!(count::<usize>("-3").unwrap_err().contains(">= 1"));
        assert!(finite("nan").unwrap_err().contains("finite"));
        assert!(positive("-1e-3").unwrap_err().contains("greater than 0"));
        assert_eq!(pair("-30,40"), Ok((-30.0, 40.0)));
        assert_eq!(triple("-1,0,0"), Ok([-1.0, 0.0, 0.0]));
        assert!(size("-5x5").unwrap_err().contains("negative"));
        assert_eq!(size("8x6"), Ok((8, 6)));
    }
}
