//! Finds the line of a key in TOML text, so that a value refused after parsing (out of range,
//! not finite) is reported with its line like a syntax error. Keys are written as the
//! validation names them: `instance[3].position`, `forest[0].poisson.min_distance`,
//! `camera.up`; a segment without an index matches any element of an array of tables.

/// One step of a key path: a name and, for arrays of tables, the element.
#[derive(Clone, Debug, PartialEq)]
struct Seg {
    name: String,
    index: Option<usize>,
}

fn parse_key(key: &str) -> Vec<Seg> {
    key.split('.')
        .map(|s| match s.split_once('[') {
            Some((n, rest)) => Seg {
                name: n.trim().into(),
                index: rest.trim_end_matches(']').parse().ok(),
            },
            None => Seg {
                name: s.trim().into(),
                index: None,
            },
        })
        .collect()
}

/// How many leading segments of `want` the path `have` matches.
fn matched(want: &[Seg], have: &[Seg]) -> usize {
    want.iter()
        .zip(have)
        .take_while(|(w, h)| w.name == h.name && (w.index.is_none() || w.index == h.index))
        .count()
}

/// "line N: " for the line where `key` is set (as [`line_of`]), or "" when it is not found:
/// the prefix of a refusal's detail.
pub fn line_prefix(text: &str, key: &str) -> String {
    line_of(text, key)
        .map(|l| format!("line {l}: "))
        .unwrap_or_default()
}

/// The 1-based line where `key` is set, else where its nearest enclosing table or inline
/// table starts; `None` when nothing of it is in the text (a default was refused).
pub fn line_of(text: &str, key: &str) -> Option<usize> {
    let want = parse_key(key);
    let mut table: Vec<Seg> = Vec::new();
    let mut counts: std::collections::HashMap<String, usize> = Default::default();
    let mut best: Option<(usize, usize)> = None;
    let consider = |path: &[Seg], line: usize, best: &mut Option<(usize, usize)>| {
        let m = matched(&want, path);
        // A partial match counts only if it covers the whole path seen here.
        if m > 0 && (m == path.len() || m == want.len()) && best.is_none_or(|b| m > b.0) {
            *best = Some((m, line));
        }
    };
    for (k, raw) in text.lines().enumerate() {
        let line = k + 1;
        let l = raw.split('#').next().unwrap_or("").trim();
        if let Some(name) = l.strip_prefix("[[").and_then(|r| r.strip_suffix("]]")) {
            let name = name.trim().to_string();
            let c = counts.entry(name.clone()).or_insert(0);
            table = vec![Seg {
                name: name.clone(),
                index: Some(*c),
            }];
            *c += 1;
            consider(&table, line, &mut best);
        } else if let Some(name) = l.strip_prefix('[').and_then(|r| r.strip_suffix(']')) {
            table = name
                .split('.')
                .map(|n| {
                    let n = n.trim().to_string();
                    // A sub-table of an array of tables belongs to its last element.
                    let index = counts.get(&n).map(|c| c.saturating_sub(1));
                    Seg { name: n, index }
                })
                .collect();
            consider(&table, line, &mut best);
        } else if let Some((k, v)) = l.split_once('=') {
            let mut path = table.clone();
            path.extend(parse_key(k.trim()));
            consider(&path, line, &mut best);
            // Inline tables: `poisson = { min_distance = 5.0, ... }`.
            if v.trim_start().starts_with('{') {
                for part in v.trim().trim_matches(|c| c == '{' || c == '}').split(',') {
                    if let Some((ik, _)) = part.split_once('=') {
                        let mut p = path.clone();
                        p.extend(parse_key(ik.trim()));
                        consider(&p, line, &mut best);
                    }
                }
            }
        }
    }
    best.map(|b| b.1)
}

#[cfg(test)]
mod tests {
    use super::*;

    const T: &str = "[[model]]\nname = \"a\"\n\n[[instance]]\nmodel = \"a\"\n\n[[instance]]\nmodel = \"a\"\nscale = -1\n\n[camera]\nposition = [0, 0, 1]\nup = [nan, 0, 1]\n\n[[forest]]\nmodels = [\"a\"]\npoisson = { area = [[0, 0], [1, 1]], min_distance = 0.0 }\n\n[forest.stem_map]\nreference_dbh_cm = -3\n";

    #[test]
    fn keys_are_found_on_their_lines() {
        assert_eq!(line_of(T, "instance[1].scale"), Some(9));
        assert_eq!(line_of(T, "instance[0].scale"), Some(4), "its table");
        assert_eq!(line_of(T, "camera.up"), Some(13));
        assert_eq!(line_of(T, "forest[0].poisson.min_distance"), Some(17));
        assert_eq!(
            line_of(T, "stem_map.reference_dbh_cm"),
            None,
            "needs its table"
        );
        assert_eq!(line_of(T, "forest.stem_map.reference_dbh_cm"), Some(20));
        assert_eq!(line_of(T, "sun.elevation"), None);
    }
}
