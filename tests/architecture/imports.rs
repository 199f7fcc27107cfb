//! The crate's files by module path, their re-exports and macros, and every `crate::` and
//! `super::` reference in them as an edge from one module to another.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use super::lexer::{blank, ident, path_tree, tokens, Tok};
use super::{Edge, ModPath};

/// Every file of the crate, by module path.
pub struct Crate {
    root: PathBuf,
    pub files: BTreeMap<ModPath, PathBuf>,
    /// Per module: names it re-exports from below it, and the module they come from.
    reexports: HashMap<ModPath, HashMap<String, ModPath>>,
    /// Macro name -> the module that defines it.
    macros: HashMap<String, ModPath>,
}

pub fn module_of(root: &Path, file: &Path) -> ModPath {
    let rel = file.strip_prefix(root).unwrap();
    let mut segs: ModPath = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    let last = segs.pop().unwrap();
    let stem = last.trim_end_matches(".rs");
    if stem != "mod" && stem != "lib" {
        segs.push(stem.to_string());
    }
    segs
}

fn rs_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rs_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

impl Crate {
    /// The library crate under `root` (src/): main.rs and the binary's cli/ are not part of it.
    pub fn read(root: &Path) -> Crate {
        let mut paths = Vec::new();
        rs_files(root, &mut paths);
        paths.retain(|p| {
            let rel = p.strip_prefix(root).unwrap();
            rel != Path::new("main.rs") && !rel.starts_with("cli")
        });
        let files: BTreeMap<ModPath, PathBuf> = paths
            .into_iter()
            .map(|p| (module_of(root, &p), p))
            .collect();
        let mut c = Crate {
            root: root.to_path_buf(),
            files,
            reexports: HashMap::new(),
            macros: HashMap::new(),
        };
        for (m, p) in c.files.clone() {
            let toks = tokens(&blank(&std::fs::read_to_string(&p).unwrap()));
            for w in toks.windows(3) {
                if ident(Some(&w[0])) == Some("macro_rules") && w[1].0 == Tok::Punct('!') {
                    if let Some(name) = ident(Some(&w[2])) {
                        c.macros.insert(format!("{name}!"), m.clone());
                    }
                }
            }
            for k in 0..toks.len() {
                if ident(toks.get(k)) != Some("pub") {
                    continue;
                }
                let mut j = k + 1;
                if toks.get(j).map(|t| &t.0) == Some(&Tok::Punct('(')) {
                    while toks.get(j).is_some_and(|t| t.0 != Tok::Punct(')')) {
                        j += 1;
                    }
                    j += 1;
                }
                if ident(toks.get(j)) != Some("use") {
                    continue;
                }
                let mut found = Vec::new();
                path_tree(&toks, j + 1, &[], &mut found);
                for full in found {
                    let Some(name) = full.last().cloned() else {
                        continue;
                    };
                    let abs = match full.first().map(String::as_str) {
                        Some("crate") => full[1..].to_vec(),
                        Some("self") => [m.clone(), full[1..].to_vec()].concat(),
                        Some("super") => {
                            [m[..m.len().saturating_sub(1)].to_vec(), full[1..].to_vec()].concat()
                        }
                        _ => [m.clone(), full.clone()].concat(),
                    };
                    let target = c.longest_module(&abs);
                    if target.len() > m.len() && target.starts_with(&m) {
                        c.reexports
                            .entry(m.clone())
                            .or_default()
                            .insert(name, target);
                    }
                }
            }
        }
        c
    }

    /// The longest prefix of `segs` that is a module of the crate.
    fn longest_module(&self, segs: &[String]) -> ModPath {
        let mut best = Vec::new();
        for n in 1..=segs.len() {
            if self.files.contains_key(&segs[..n]) {
                best = segs[..n].to_vec();
            } else {
                break;
            }
        }
        best
    }

    /// The module an absolute path (segments after `crate`) names: its longest module prefix,
    /// then through re-exports of the following name.
    fn resolve(&self, segs: &[String]) -> ModPath {
        if segs.len() == 1 {
            if let Some(m) = self.macros.get(&segs[0]) {
                return m.clone();
            }
        }
        let mut m = self.longest_module(segs);
        while let Some(next) = segs.get(m.len()) {
            match self
                .reexports
                .get(&m)
                .and_then(|r| r.get(next.trim_end_matches('!')))
            {
                Some(t) if t != &m => m = t.clone(),
                _ => break,
            }
        }
        m
    }

    /// Every `crate::` and `super::` reference in the crate's files.
    pub fn edges(&self) -> Vec<Edge> {
        let mut out = Vec::new();
        for (m, p) in &self.files {
            let toks = tokens(&blank(&std::fs::read_to_string(p).unwrap()));
            let file = format!("src/{}", p.strip_prefix(&self.root).unwrap().display());
            // Inline modules (`mod tests { .. }`) shift what `super` means.
            let mut inline: Vec<(String, usize)> = Vec::new();
            let mut depth = 0usize;
            let mut k = 0;
            while k < toks.len() {
                let (t, line) = (&toks[k].0, toks[k].1);
                match t {
                    Tok::Punct('{') => depth += 1,
                    Tok::Punct('}') => {
                        depth = depth.saturating_sub(1);
                        if inline.last().is_some_and(|&(_, d)| d == depth) {
                            inline.pop();
                        }
                    }
                    Tok::Ident(s) if s == "mod" => {
                        if let (Some(name), Some((Tok::Punct('{'), _))) =
                            (ident(toks.get(k + 1)), toks.get(k + 2))
                        {
                            inline.push((name.to_string(), depth));
                        }
                    }
                    Tok::Ident(s)
                        if (s == "crate" || s == "super")
                            && toks.get(k + 1).map(|t| &t.0) == Some(&Tok::Sep) =>
                    {
                        let dollar = k > 0 && toks[k - 1].0 == Tok::Punct('$');
                        let here: ModPath = m
                            .iter()
                            .cloned()
                            .chain(inline.iter().map(|(n, _)| n.clone()))
                            .collect();
                        let mut base = if s == "crate" {
                            Vec::new()
                        } else {
                            here[..here.len().saturating_sub(1)].to_vec()
                        };
                        let mut j = k + 2;
                        while s == "super"
                            && ident(toks.get(j)) == Some("super")
                            && toks.get(j + 1).map(|t| &t.0) == Some(&Tok::Sep)
                        {
                            base.pop();
                            j += 2;
                        }
                        let mut found = Vec::new();
                        let end = path_tree(&toks, j, &[], &mut found);
                        if !dollar {
                            for f in found {
                                let abs = [base.clone(), f].concat();
                                // A path into an inline module of this file is this file.
                                let to = self.resolve(&abs);
                                out.push(Edge {
                                    file: file.clone(),
                                    line,
                                    from: m.clone(),
                                    to,
                                });
                            }
                        }
                        k = end;
                        continue;
                    }
                    _ => {}
                }
                k += 1;
            }
        }
        out
    }
}
