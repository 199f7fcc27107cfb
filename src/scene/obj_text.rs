//! Line-by-line checks of OBJ and MTL text before tobj parses it, so that a damaged or odd file
//! is refused naming its line, instead of loading as something else: a face cut short, a
//! coordinate that is not a finite number, an index past the vertices read so far, a colour
//! outside [0, 1]. Polylines (`l`) and points (`p`) are not surfaces: they are left out and
//! counted (tobj would otherwise fill them in as triangles).

use std::path::Path;

use crate::error::{Error, Result};

/// The OBJ text tobj should parse (same lines, polylines and points blanked), and what was
/// left out.
pub struct CheckedObj {
    pub text: String,
    pub polylines: usize,
    pub points: usize,
    /// Each `mtllib` name (as tobj reads it) and its line, so that an MTL that cannot be read
    /// is refused at the line that names it.
    pub mtllibs: Vec<(String, usize)>,
}

impl CheckedObj {
    /// The line of the `mtllib` that names `name`.
    pub fn mtllib_line(&self, name: &str) -> Option<usize> {
        self.mtllibs
            .iter()
            .find(|(n, _)| n == name)
            .map(|&(_, l)| l)
    }
}

fn at(path: &Path, line: usize, detail: String) -> Error {
    Error::bad_file(path, format!("line {line}: {detail}"))
}

fn number(path: &Path, line: usize, what: &str, tok: &str) -> Result<f64> {
    match tok.parse::<f64>() {
        // Models are stored in f32: a value past its range would be read as infinity.
        Ok(v) if v.is_finite() && v.abs() > f32::MAX as f64 => Err(at(
            path,
            line,
            format!("{what} {tok} exceeds the f32 range (|v| <= {:e})", f32::MAX),
        )),
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(at(
            path,
            line,
            format!("{what} {tok:?} is not a finite number"),
        )),
        Err(_) => Err(at(path, line, format!("{what} {tok:?} is not a number"))),
    }
}

/// One index of a face (1-based, or negative: counted back from the last one read), checked
/// against the `count` read so far.
fn index(path: &Path, line: usize, what: &str, tok: &str, count: usize) -> Result<()> {
    let i: i64 = tok.parse().map_err(|_| {
        at(
            path,
            line,
            format!("{what} index {tok:?} is not a whole number"),
        )
    })?;
    let ok = (i > 0 && i as usize <= count) || (i < 0 && i.unsigned_abs() as usize <= count);
    if ok {
        Ok(())
    } else {
        Err(at(
            path,
            line,
            format!("{what} index {i} refers past the {count} {what}s read so far"),
        ))
    }
}

/// The name an `mtllib` or `usemtl` line gives, as tobj reads it: after the first space
/// (tobj refuses an empty one).
fn name_of(raw: &str) -> &str {
    raw.trim_start()
        .split_once(' ')
        .map_or("", |(_, n)| n.trim())
}

pub fn check_obj(path: &Path, text: &str) -> Result<CheckedObj> {
    let (mut nv, mut nvt, mut nvn) = (0usize, 0usize, 0usize);
    let (mut polylines, mut points) = (0, 0);
    let mut mtllibs = Vec::new();
    let mut out = String::with_capacity(text.len());
    for (k, raw) in text.lines().enumerate() {
        let line = k + 1;
        let mut words = raw.split_whitespace();
        let keep = match words.next() {
            Some("v") => {
                let v: Vec<&str> = words.collect();
                if !matches!(v.len(), 3 | 4 | 6) {
                    return Err(at(
                        path,
                        line,
                        format!(
                            "a vertex needs 3 coordinates (with an optional w or an RGB colour), found {}",
                            v.len()
                        ),
                    ));
                }
                for t in &v {
                    number(path, line, "vertex coordinate", t)?;
                }
                if v.len() == 4 && number(path, line, "w", v[3])? == 0.0 {
                    return Err(at(path, line, "vertex weight w = 0".into()));
                }
                nv += 1;
                // Vertex colours are not read; tobj refuses a file where only some vertices
                // have them, so they are dropped.
                if v.len() == 6 {
                    out.push_str(&format!("v {} {} {}\n", v[0], v[1], v[2]));
                    continue;
                }
                true
            }
            Some("vt") => {
                let v: Vec<&str> = words.collect();
                if v.is_empty() || v.len() > 3 {
                    return Err(at(
                        path,
                        line,
                        "a texture coordinate needs 1 to 3 numbers".into(),
                    ));
                }
                for t in &v {
                    number(path, line, "texture coordinate", t)?;
                }
                nvt += 1;
                // `vt u` (v omitted, as the format allows) spelt out: tobj needs two numbers.
                if v.len() == 1 {
                    out.push_str(&format!("vt {} 0\n", v[0]));
                    continue;
                }
                true
            }
            Some("mtllib") => {
                let name = name_of(raw);
                if name.is_empty() {
                    return Err(at(path, line, "mtllib names no file".into()));
                }
                mtllibs.push((name.to_string(), line));
                true
            }
            Some("usemtl") => {
                if name_of(raw).is_empty() {
                    return Err(at(path, line, "usemtl names no material".into()));
                }
                true
            }
            Some("vn") => {
                let v: Vec<&str> = words.collect();
                if v.len() != 3 {
                    return Err(at(path, line, "a normal needs 3 numbers".into()));
                }
                for t in &v {
                    number(path, line, "normal", t)?;
                }
                nvn += 1;
                true
            }
            Some("f") => {
                let refs: Vec<&str> = words.collect();
                if refs.len() < 3 {
                    return Err(at(
                        path,
                        line,
                        format!(
                            "a face needs at least 3 vertices, found {} (is the file cut short?)",
                            refs.len()
                        ),
                    ));
                }
                for r in refs {
                    if r.split('/').count() > 3 {
                        return Err(at(
                            path,
                            line,
                            format!("face vertex {r:?} has more than 3 indices (v/vt/vn)"),
                        ));
                    }
                    let mut parts = r.split('/');
                    index(path, line, "vertex", parts.next().unwrap_or(""), nv)?;
                    if let Some(t) = parts.next().filter(|t| !t.is_empty()) {
                        index(path, line, "texture coordinate", t, nvt)?;
                    }
                    if let Some(n) = parts.next().filter(|n| !n.is_empty()) {
                        index(path, line, "normal", n, nvn)?;
                    }
                }
                true
            }
            Some("l") => {
                polylines += 1;
                false
            }
            Some("p") => {
                points += 1;
                false
            }
            _ => true,
        };
        if keep {
            out.push_str(raw);
        }
        out.push('\n');
    }
    Ok(CheckedObj {
        text: out,
        polylines,
        points,
        mtllibs,
    })
}

/// Colours (Kd, Ka, Ks, Tf) in [0, 1], Ns >= 0, d and Tr in [0, 1], every number finite.
/// Returns the text as tobj is to read it: a colour (Kd, Ka, Ks, Ke, Tf) given as one value
/// (`Ka r`, which the MTL format allows for a grey) spelt out as three, since tobj's reader
/// panics on fewer; two values are refused. Lines keep their numbers.
pub fn check_mtl(path: &Path, text: &str, textures: &Path) -> Result<String> {
    let mut out = String::with_capacity(text.len() + 16);
    for (k, raw) in text.lines().enumerate() {
        let line = k + 1;
        if k > 0 {
            out.push('\n');
        }
        out.push_str(raw);
        let mut words = raw.split_whitespace();
        let Some(key) = words.next() else { continue };
        // The value after the key, as tobj takes it for names and maps.
        let rest = raw.trim_start().get(key.len()..).unwrap_or("").trim();
        match key {
            "newmtl" if rest.is_empty() => {
                return Err(at(path, line, "newmtl names no material".into()))
            }
            "illum"
                if rest
                    .split_whitespace()
                    .next()
                    .and_then(|w| w.parse::<u8>().ok())
                    .is_none() =>
            {
                return Err(at(
                    path,
                    line,
                    format!("illum {rest:?} is not an illumination model number (0 to 10)"),
                ))
            }
            "map_Ka" | "map_Kd" | "map_Ks" | "map_Bump" | "map_bump" | "map_Ns" | "map_ns"
            | "map_NS" | "bump" | "map_d"
                if rest.is_empty() =>
            {
                return Err(at(path, line, format!("{key} names no texture")))
            }
            // The two maps forestcl reads: a missing one is refused here, with its line.
            "map_Kd" | "map_d" if !textures.join(rest).is_file() => {
                return Err(at(
                    path,
                    line,
                    format!(
                        "{key} {rest}: no such texture file ({})",
                        textures.join(rest).display()
                    ),
                ))
            }
            _ => {}
        }
        let range: Option<(f64, f64)> = match key {
            "Kd" | "Ka" | "Ks" | "Tf" => Some((0.0, 1.0)),
            "d" | "Tr" => Some((0.0, 1.0)),
            "Ns" => Some((0.0, f64::MAX)),
            "Ke" | "Ni" => Some((f64::MIN, f64::MAX)),
            _ => None,
        };
        let Some((lo, hi)) = range else { continue };
        let vals: Vec<&str> = words.collect();
        // "Kd spectral file.rfl" and "Kd xyz x y z" are other forms, which tobj cannot read.
        if let Some(form @ ("spectral" | "xyz")) = vals.first().copied() {
            return Err(at(
                path,
                line,
                format!("{key} {form} is not read: give {key} as numbers (r g b)"),
            ));
        }
        if vals.is_empty() {
            return Err(at(path, line, format!("{key} has no value")));
        }
        if matches!(key, "Kd" | "Ka" | "Ks" | "Ke" | "Tf") {
            match vals.len() {
                3 => {}
                1 => {
                    out.truncate(out.len() - raw.len());
                    out.push_str(&format!("{key} {0} {0} {0}", vals[0]));
                }
                n => {
                    return Err(at(
                        path,
                        line,
                        format!("{key} takes three numbers (r g b) or one (grey), found {n}"),
                    ))
                }
            }
        }
        for t in vals {
            let v = number(path, line, key, t)?;
            if v < lo || v > hi {
                return Err(at(
                    path,
                    line,
                    format!(
                        "{key} {v} lies outside [{lo}, {}]",
                        if hi == f64::MAX {
                            "inf".to_string()
                        } else {
                            hi.to_string()
                        }
                    ),
                ));
            }
        }
    }
    out.push('\n');
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn obj(t: &str) -> Result<CheckedObj> {
        check_obj(Path::new("m.obj"), t)
    }

    #[test]
    fn damaged_obj_lines_are_named() {
        let v = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
        assert!(obj(&format!("{v}f 1 2 3\n")).is_ok());
        let e = obj(&format!("{v}f 1 2\n")).err().unwrap().to_string();
        assert!(e.contains("line 4") && e.contains("cut short"), "{e}");
        let e = obj("v 0 nan 0\n").err().unwrap().to_string();
        assert!(e.contains("line 1") && e.contains("finite"), "{e}");
        assert!(obj("v 0 inf 0\n").is_err());
        let e = obj("v 0 1e39 0\n").err().unwrap().to_string();
        assert!(
            e.contains("line 1: vertex coordinate 1e39 exceeds the f32 range"),
            "{e}"
        );
        assert!(obj("v 0 -3e38 0\n").is_ok(), "inside the f32 range");
        let e = obj(&format!("{v}f 1 2 4\n")).err().unwrap().to_string();
        assert!(e.contains("index 4"), "{e}");
        assert!(obj(&format!("{v}f -1 -2 -3\n")).is_ok());
        assert!(
            obj(&format!("{v}f 1/1 2 3\n")).is_err(),
            "no texture coordinates read"
        );
        // OBJ lines tobj would refuse without a line number.
        for (t, needle) in [
            ("usemtl\n", "usemtl"),
            ("mtllib\n", "mtllib"),
            ("f 1/1/1/1 2 3\n", "more than 3 indices"),
        ] {
            let e = obj(&format!("{v}{t}"))
                .err()
                .map(|e| e.to_string())
                .unwrap_or_default();
            assert!(e.contains("line 4") && e.contains(needle), "{t:?}: {e}");
        }
        // What the format allows and tobj does not read is spelt out, line for line.
        let c = obj("v 0 0 0 1 0 0\nvt 0.5\nmtllib a b.mtl\n").unwrap();
        assert_eq!(c.text, "v 0 0 0\nvt 0.5 0\nmtllib a b.mtl\n");
        assert_eq!(c.mtllib_line("a b.mtl"), Some(3));
        let c = obj(&format!("{v}l 1 2 3\np 1\nf 1 2 3\n")).unwrap();
        assert_eq!((c.polylines, c.points), (1, 1));
        assert_eq!(c.text.lines().count(), 6, "lines keep their numbers");
        assert!(!c.text.contains("l 1"));
    }

    #[test]
    fn mtl_values_are_checked() {
        let m = |t: &str| check_mtl(Path::new("m.mtl"), t, Path::new("."));
        assert!(m("newmtl a\nKd 0.2 0.5 0.1\nNs 360\nd 1\n").is_ok());
        let e = m("newmtl a\nKd nan 0 0\n").err().unwrap().to_string();
        assert!(e.contains("line 2") && e.contains("Kd"), "{e}");
        assert!(m("Ks inf 0 0\n").is_err());
        assert!(m("Kd 1.5 0 0\n").is_err());
        assert!(m("Ns -1\n").is_err());
        // Forms tobj cannot read, values it parses as numbers, and maps: refused at their line.
        for (t, needle) in [
            ("Kd spectral leaf.rfl\n", "spectral"),
            ("newmtl a\nNs high\n", "line 2"),
            ("newmtl a\nillum x\n", "illum"),
            ("newmtl\n", "newmtl"),
            ("newmtl a\nmap_Kd\n", "names no texture"),
            ("newmtl a\nmap_Kd missing.png\n", "no such texture"),
        ] {
            let e = m(t).err().map(|e| e.to_string()).unwrap_or_default();
            assert!(e.contains("line ") && e.contains(needle), "{t:?}: {e}");
        }
        assert!(
            m("newmtl a\nmap_Bump missing.png\nillum 2\n").is_ok(),
            "maps forestcl does not read"
        );
        // A grey given as one value is spelt out for tobj; two values are refused.
        assert_eq!(
            m("newmtl a\nKs 0.5\nNs 4\n").unwrap(),
            "newmtl a\nKs 0.5 0.5 0.5\nNs 4\n"
        );
        assert_eq!(m("Ke 2\n").unwrap(), "Ke 2 2 2\n");
        let e = m("newmtl a\nKd 0.3 0.1\n").err().unwrap().to_string();
        assert!(
            e.contains("line 2") && e.contains("Kd takes three numbers"),
            "{e}"
        );
    }
}
