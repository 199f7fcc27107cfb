//! Stem-map CSV files: a header row, then one stem per row. Fields may be quoted; blank lines
//! are skipped. Errors name the file and line.

use std::collections::BTreeMap;
use std::path::Path;

use crate::config::StemColumn;
use crate::error::{Error, Result};

/// One stem: position in metres, and what the map says about it.
#[derive(Clone, Debug, PartialEq)]
pub struct Stem {
    pub x: f64,
    pub y: f64,
    pub species: Option<String>,
    pub dbh_cm: Option<f64>,
    pub height_m: Option<f64>,
    /// 1-based line in the file.
    pub line: usize,
}

/// Common header names of each column, tried when the scene does not name it.
fn candidates(c: StemColumn) -> &'static [&'static str] {
    match c {
        StemColumn::X => &["x", "x_m"],
        StemColumn::Y => &["y", "y_m"],
        StemColumn::Species => &["species", "sp", "spp"],
        StemColumn::Dbh => &["dbh", "dbh_cm", "diameter_cm"],
        StemColumn::Height => &["height", "height_m", "h"],
    }
}

fn fields(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut quoted = false;
    for ch in line.chars() {
        match ch {
            '"' => quoted = !quoted,
            ',' if !quoted => out.push(std::mem::take(&mut cur)),
            _ => cur.push(ch),
        }
    }
    out.push(cur);
    out.into_iter().map(|f| f.trim().to_string()).collect()
}

/// The stems, and which optional columns the file has.
pub struct StemMap {
    pub stems: Vec<Stem>,
    /// The header row's column names.
    pub header: Vec<String>,
    pub has: BTreeMap<StemColumn, String>,
}

pub fn read_stem_map(path: &Path, named: &BTreeMap<StemColumn, String>) -> Result<StemMap> {
    let len = std::fs::metadata(path)
        .map_err(|e| Error::io(path, e))?
        .len();
    // The text, and a placement per line (about 60 bytes of text each).
    crate::budget::check(
        &format!("stem map {}", path.display()),
        len as f64 * (1.0 + super::BYTES_PER_INSTANCE / 60.0),
        "split the map",
    )?;
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let bad = |line: usize, what: String| Error::bad_file(path, format!("line {line}: {what}"));
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let (_, head) = lines.next().ok_or_else(|| bad(1, "no header row".into()))?;
    let header = fields(head);
    let mut col: BTreeMap<StemColumn, (usize, String)> = BTreeMap::new();
    for c in [
        StemColumn::X,
        StemColumn::Y,
        StemColumn::Species,
        StemColumn::Dbh,
        StemColumn::Height,
    ] {
        let found = match named.get(&c) {
            Some(n) => Some(header.iter().position(|h| h == n).ok_or_else(|| {
                bad(
                    1,
                    format!("no column {n:?} (columns: {})", header.join(", ")),
                )
            })?),
            None => candidates(c)
                .iter()
                .find_map(|n| header.iter().position(|h| h.eq_ignore_ascii_case(n))),
        };
        if let Some(i) = found {
            col.insert(c, (i, header[i].clone()));
        }
    }
    for c in [StemColumn::X, StemColumn::Y] {
        if !col.contains_key(&c) {
            return Err(bad(
                1,
                format!(
                    "no {} column: expected one of {:?} or name it in [forest.stem_map.columns] (columns: {})",
                    format!("{c:?}").to_lowercase(),
                    candidates(c),
                    header.join(", ")
                ),
            ));
        }
    }
    let mut stems = Vec::new();
    for (i, l) in lines {
        let f = fields(l);
        let get = |c: StemColumn| {
            col.get(&c)
                .map(|(k, name)| (f.get(*k).map(String::as_str).unwrap_or(""), name))
        };
        let num = |c: StemColumn| -> Result<Option<f64>> {
            match get(c) {
                None => Ok(None),
                Some(("" | "NA", _)) if !matches!(c, StemColumn::X | StemColumn::Y) => Ok(None),
                Some((v, name)) => v
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .map(Some)
                    .ok_or_else(|| bad(i + 1, format!("column {name}: {v:?} is not a number"))),
            }
        };
        stems.push(Stem {
            x: num(StemColumn::X)?.expect("x column"),
            y: num(StemColumn::Y)?.expect("y column"),
            species: get(StemColumn::Species)
                .map(|(v, _)| v.to_string())
                .filter(|v| !v.is_empty()),
            dbh_cm: num(StemColumn::Dbh)?,
            height_m: num(StemColumn::Height)?,
            line: i + 1,
        });
    }
    Ok(StemMap {
        stems,
        header,
        has: col.into_iter().map(|(c, (_, n))| (c, n)).collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quoted_headers_common_names_and_errors_with_lines() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("stems.csv");
        std::fs::write(
            &p,
            "\"x_m\",\"y_m\",\"diameter_cm\",\"height_m\"\n1.5,2,10,4.1\n\n-3,0.5,NA,2\n",
        )
        .unwrap();
        let m = read_stem_map(&p, &BTreeMap::new()).unwrap();
        assert_eq!(m.stems.len(), 2);
        assert_eq!(
            (m.stems[0].x, m.stems[0].dbh_cm, m.stems[0].height_m),
            (1.5, Some(10.0), Some(4.1))
        );
        assert_eq!((m.stems[1].dbh_cm, m.stems[1].line), (None, 4));
        assert!(
            m.has.contains_key(&StemColumn::Height) && !m.has.contains_key(&StemColumn::Species)
        );
        std::fs::write(&p, "x,y\n1,2\n3,oops\n").unwrap();
        let e = read_stem_map(&p, &BTreeMap::new())
            .err()
            .unwrap()
            .to_string();
        assert!(
            e.contains("stems.csv") && e.contains("line 3") && e.contains("oops"),
            "{e}"
        );
        std::fs::write(&p, "east,north\n1,2\n").unwrap();
        let e = read_stem_map(&p, &BTreeMap::new())
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("line 1") && e.contains("east"), "{e}");
        let named = BTreeMap::from([
            (StemColumn::X, "east".to_string()),
            (StemColumn::Y, "north".to_string()),
        ]);
        assert_eq!(read_stem_map(&p, &named).unwrap().stems[0].y, 2.0);
    }
}
