//! The layer order of docs/architecture.md, kept by the code: every `crate::` and `super::`
//! path in src/ is an edge from the module that names it to the module it names. An edge
//! between two top-level modules must run down the table (to a module listed above) and be
//! named in the "uses" column, and every name in that column must be an edge the code has.
//! Inside any folder, the files (and sub-folders) must not import each other in a circle.
//!
//! The reader is a small Rust lexer: comments, strings and character literals are blanked
//! first, so a path in a doc comment is not an edge; `use` trees (`crate::a::{b, c::d}`) are
//! expanded; a name a parent module re-exports from a child (`pub use child::X`) resolves to
//! the child; `crate::name!` resolves to the file that defines the macro.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::{Path, PathBuf};

type ModPath = Vec<String>;

/// One reference from a file to a module.
#[derive(Clone, Debug)]
struct Edge {
    file: String,
    line: usize,
    from: ModPath,
    to: ModPath,
}

/// Comments, strings and char literals replaced by spaces (newlines kept, so lines count).
fn blank(src: &str) -> String {
    let b: Vec<char> = src.chars().collect();
    let mut out = String::with_capacity(src.len());
    let mut i = 0;
    let keep = |c: char| if c == '\n' { '\n' } else { ' ' };
    while i < b.len() {
        let c = b[i];
        let next = b.get(i + 1).copied().unwrap_or('\0');
        if c == '/' && next == '/' {
            while i < b.len() && b[i] != '\n' {
                out.push(' ');
                i += 1;
            }
        } else if c == '/' && next == '*' {
            let mut depth = 0;
            while i < b.len() {
                if b[i] == '/' && b.get(i + 1) == Some(&'*') {
                    depth += 1;
                    out.push_str("  ");
                    i += 2;
                } else if b[i] == '*' && b.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    out.push_str("  ");
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    out.push(keep(b[i]));
                    i += 1;
                }
            }
        } else if (c == 'r' || (c == 'b' && next == 'r'))
            && !prev_is_ident(&b, i)
            && raw_string_start(&b, i + usize::from(c == 'b')).is_some()
        {
            let start = i + usize::from(c == 'b');
            let hashes = raw_string_start(&b, start).unwrap();
            let mut j = start + 2 + hashes;
            let closes =
                |j: usize| b[j] == '"' && (0..hashes).all(|h| b.get(j + 1 + h) == Some(&'#'));
            while j < b.len() && !closes(j) {
                j += 1;
            }
            let end = (j + 1 + hashes).min(b.len());
            for &ch in &b[i..end] {
                out.push(keep(ch));
            }
            i = end;
        } else if c == '"' {
            out.push(' ');
            i += 1;
            while i < b.len() && b[i] != '"' {
                if b[i] == '\\' {
                    out.push(' ');
                    i += 1;
                }
                if i < b.len() {
                    out.push(keep(b[i]));
                    i += 1;
                }
            }
            out.push(' ');
            i += 1;
        } else if c == '\'' && char_literal_len(&b, i).is_some() {
            let n = char_literal_len(&b, i).unwrap();
            for _ in 0..n {
                out.push(' ');
            }
            i += n;
        } else {
            out.push(c);
            i += 1;
        }
    }
    out
}

fn prev_is_ident(b: &[char], i: usize) -> bool {
    i > 0 && (b[i - 1].is_alphanumeric() || b[i - 1] == '_')
}

/// At `r` of `r"` or `r#"`: the number of hashes.
fn raw_string_start(b: &[char], i: usize) -> Option<usize> {
    if b.get(i) != Some(&'r') {
        return None;
    }
    let mut h = 0;
    while b.get(i + 1 + h) == Some(&'#') {
        h += 1;
    }
    (b.get(i + 1 + h) == Some(&'"')).then_some(h)
}

/// At a quote: the length of a char literal (`'a'`, `'\n'`, `'\u{1F}'`), or None for a
/// lifetime or label.
fn char_literal_len(b: &[char], i: usize) -> Option<usize> {
    if b.get(i + 1) == Some(&'\\') {
        let mut j = i + 2;
        while j < b.len() && b[j] != '\'' && j < i + 12 {
            j += 1;
        }
        return (b.get(j) == Some(&'\'')).then_some(j - i + 1);
    }
    (b.get(i + 2) == Some(&'\'')).then_some(3)
}

#[derive(Clone, Debug, PartialEq)]
enum Tok {
    Ident(String),
    Sep,
    Punct(char),
}

/// Identifiers, `::` and single punctuation, each with its line.
fn tokens(text: &str) -> Vec<(Tok, usize)> {
    let b: Vec<char> = text.chars().collect();
    let (mut out, mut line, mut i) = (Vec::new(), 1, 0);
    while i < b.len() {
        let c = b[i];
        if c == '\n' {
            line += 1;
            i += 1;
        } else if c.is_whitespace() {
            i += 1;
        } else if c.is_alphabetic() || c == '_' {
            let s = i;
            while i < b.len() && (b[i].is_alphanumeric() || b[i] == '_') {
                i += 1;
            }
            out.push((Tok::Ident(b[s..i].iter().collect()), line));
        } else if c.is_ascii_digit() {
            while i < b.len() && (b[i].is_alphanumeric() || b[i] == '_' || b[i] == '.') {
                i += 1;
            }
        } else if c == ':' && b.get(i + 1) == Some(&':') {
            out.push((Tok::Sep, line));
            i += 2;
        } else {
            out.push((Tok::Punct(c), line));
            i += 1;
        }
    }
    out
}

fn ident(t: Option<&(Tok, usize)>) -> Option<&str> {
    match t {
        Some((Tok::Ident(s), _)) => Some(s),
        _ => None,
    }
}

/// Parses the rest of a path or use tree after `start::` at `toks[i]`; appends every full
/// path (segments after the start) to `out` and returns the index after it.
fn path_tree(
    toks: &[(Tok, usize)],
    mut i: usize,
    prefix: &[String],
    out: &mut Vec<ModPath>,
) -> usize {
    let mut segs = prefix.to_vec();
    loop {
        match toks.get(i).map(|t| &t.0) {
            Some(Tok::Ident(s)) => {
                segs.push(s.clone());
                i += 1;
                if toks.get(i).map(|t| &t.0) == Some(&Tok::Sep) {
                    i += 1;
                    continue;
                }
                if toks.get(i).map(|t| &t.0) == Some(&Tok::Punct('!')) {
                    segs.last_mut().unwrap().push('!');
                }
                out.push(segs);
                return i;
            }
            Some(Tok::Punct('{')) => {
                i += 1;
                loop {
                    match toks.get(i).map(|t| &t.0) {
                        Some(Tok::Punct('}')) => return i + 1,
                        Some(Tok::Punct(',')) => i += 1,
                        Some(Tok::Ident(s)) if s == "self" => {
                            out.push(segs.clone());
                            i += 1;
                        }
                        None => return i,
                        _ => {
                            let before = i;
                            i = path_tree(toks, i, &segs, out);
                            // `as name` and anything else up to the next item.
                            while let Some(t) = toks.get(i) {
                                if matches!(t.0, Tok::Punct(',') | Tok::Punct('}')) {
                                    break;
                                }
                                i += 1;
                            }
                            if i == before {
                                i += 1;
                            }
                        }
                    }
                }
            }
            Some(Tok::Punct('*')) => {
                out.push(segs);
                return i + 1;
            }
            _ => {
                out.push(segs);
                return i;
            }
        }
    }
}

/// Every file of the crate, by module path.
struct Crate {
    root: PathBuf,
    files: BTreeMap<ModPath, PathBuf>,
    /// Per module: names it re-exports from below it, and the module they come from.
    reexports: HashMap<ModPath, HashMap<String, ModPath>>,
    /// Macro name -> the module that defines it.
    macros: HashMap<String, ModPath>,
}

fn module_of(root: &Path, file: &Path) -> ModPath {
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
    fn read(root: &Path) -> Crate {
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
    fn edges(&self) -> Vec<Edge> {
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

/// The module table of docs/architecture.md: rows in order (lowest layer first), each with the
/// modules its "uses" column names.
fn layer_table(doc: &str) -> Vec<(String, BTreeSet<String>)> {
    let mut rows = Vec::new();
    let mut in_table = false;
    for line in doc.lines() {
        let cells: Vec<&str> = line
            .trim()
            .trim_matches('|')
            .split('|')
            .map(str::trim)
            .collect();
        if cells.len() >= 3 && cells[0] == "module" && cells[2] == "uses" {
            in_table = true;
            continue;
        }
        if !in_table {
            continue;
        }
        if !line.trim_start().starts_with('|') {
            break;
        }
        let name = cells[0].trim_matches('`');
        if name.starts_with('-') || name.contains(' ') {
            continue;
        }
        let uses = cells[2]
            .split(',')
            .map(|u| {
                u.split_whitespace()
                    .next()
                    .unwrap_or("")
                    .trim_matches('`')
                    .to_string()
            })
            .filter(|u| !u.is_empty() && u != "-")
            .collect();
        rows.push((name.to_string(), uses));
    }
    rows
}

/// Problems with `edges` against the table: back edges, edges the table does not name, names
/// the code does not have, and circles of files within a folder.
fn check(
    edges: &[Edge],
    table: &[(String, BTreeSet<String>)],
    modules: &BTreeSet<ModPath>,
) -> Vec<String> {
    let mut problems = Vec::new();
    let rank: HashMap<&str, usize> = table
        .iter()
        .enumerate()
        .map(|(i, (n, _))| (n.as_str(), i))
        .collect();
    let mut seen: BTreeMap<(String, String), &Edge> = BTreeMap::new();
    for top in modules.iter().filter(|m| m.len() == 1) {
        if !rank.contains_key(top[0].as_str()) {
            problems.push(format!(
                "module {} has no row in docs/architecture.md's table",
                top[0]
            ));
        }
    }
    for e in edges {
        let (Some(a), Some(b)) = (e.from.first(), e.to.first()) else {
            continue;
        };
        if a == b {
            continue;
        }
        seen.entry((a.clone(), b.clone())).or_insert(e);
        let (Some(&ra), Some(&rb)) = (rank.get(a.as_str()), rank.get(b.as_str())) else {
            continue;
        };
        let listed = table[ra].1.contains(b);
        if rb > ra {
            problems.push(format!(
                "{}:{}: back edge {a} -> {b} ({}): {b} is a layer above {a} in docs/architecture.md",
                e.file,
                e.line,
                e.to.join("::")
            ));
        } else if !listed {
            problems.push(format!(
                "{}:{}: edge {a} -> {b} ({}) is not in {a}'s \"uses\" column of docs/architecture.md",
                e.file,
                e.line,
                e.to.join("::")
            ));
        }
    }
    for (a, uses) in table {
        for b in uses {
            if !seen.contains_key(&(a.clone(), b.clone())) && rank.contains_key(b.as_str()) {
                problems.push(format!(
                    "docs/architecture.md says {a} uses {b}, but no file of {a} does"
                ));
            }
        }
    }
    problems.extend(folder_circles(edges));
    problems
}

/// Circles between the files (and sub-folders) of one folder: per folder, the strongly
/// connected components of its children's graph with more than one member.
fn folder_circles(edges: &[Edge]) -> Vec<String> {
    // folder -> child -> child -> first edge that ties them
    let mut graph: BTreeMap<ModPath, BTreeMap<String, BTreeMap<String, &Edge>>> = BTreeMap::new();
    for e in edges {
        let common = e.from.iter().zip(&e.to).take_while(|(x, y)| x == y).count();
        if common >= e.from.len() || common >= e.to.len() {
            continue; // within one module, or a module using its own ancestor
        }
        let folder = e.from[..common].to_vec();
        let (a, b) = (e.from[common].clone(), e.to[common].clone());
        graph
            .entry(folder)
            .or_default()
            .entry(a)
            .or_default()
            .entry(b)
            .or_insert(e);
    }
    let mut out = Vec::new();
    for (folder, g) in &graph {
        for scc in components(g) {
            if scc.len() < 2 {
                continue;
            }
            let place = if folder.is_empty() {
                "src".to_string()
            } else {
                format!("src/{}", folder.join("/"))
            };
            let ties: Vec<String> = shortest_cycle(g, &scc)
                .iter()
                .map(|(a, b, e)| format!("{a} -> {b} at {}:{}", e.file, e.line))
                .collect();
            out.push(format!(
                "circle in {place} between {}, e.g. {}",
                scc.join(", "),
                ties.join("; ")
            ));
        }
    }
    out
}

/// The shortest circle through the members of `scc` (breadth first from each), as its edges.
fn shortest_cycle<'e>(
    g: &BTreeMap<String, BTreeMap<String, &'e Edge>>,
    scc: &[String],
) -> Vec<(String, String, &'e Edge)> {
    let mut best: Vec<(String, String, &Edge)> = Vec::new();
    for start in scc {
        let mut prev: BTreeMap<&String, (&String, &Edge)> = BTreeMap::new();
        let mut queue = std::collections::VecDeque::from([start]);
        'search: while let Some(a) = queue.pop_front() {
            for (b, e) in g.get(a).into_iter().flatten() {
                if !scc.contains(b) || prev.contains_key(b) {
                    continue;
                }
                prev.insert(b, (a, *e));
                if b == start {
                    break 'search;
                }
                queue.push_back(b);
            }
        }
        let mut path = Vec::new();
        let mut at = start;
        while let Some(&(from, e)) = prev.get(at) {
            path.push((from.clone(), at.clone(), e));
            at = from;
            if at == start {
                break;
            }
        }
        path.reverse();
        if !path.is_empty() && (best.is_empty() || path.len() < best.len()) {
            best = path;
        }
    }
    best
}

/// Strongly connected components (Tarjan), each sorted.
fn components(g: &BTreeMap<String, BTreeMap<String, &Edge>>) -> Vec<Vec<String>> {
    let nodes: BTreeSet<&String> = g.keys().chain(g.values().flat_map(|m| m.keys())).collect();
    let nodes: Vec<&String> = nodes.into_iter().collect();
    let idx: HashMap<&String, usize> = nodes.iter().enumerate().map(|(i, n)| (*n, i)).collect();
    let adj: Vec<Vec<usize>> = nodes
        .iter()
        .map(|n| {
            g.get(*n)
                .map(|m| m.keys().map(|k| idx[k]).collect())
                .unwrap_or_default()
        })
        .collect();
    struct T {
        index: Vec<Option<usize>>,
        low: Vec<usize>,
        on: Vec<bool>,
        stack: Vec<usize>,
        next: usize,
        out: Vec<Vec<usize>>,
    }
    fn visit(v: usize, adj: &[Vec<usize>], t: &mut T) {
        t.index[v] = Some(t.next);
        t.low[v] = t.next;
        t.next += 1;
        t.stack.push(v);
        t.on[v] = true;
        for &w in &adj[v] {
            match t.index[w] {
                None => {
                    visit(w, adj, t);
                    t.low[v] = t.low[v].min(t.low[w]);
                }
                Some(iw) if t.on[w] => t.low[v] = t.low[v].min(iw),
                _ => {}
            }
        }
        if Some(t.low[v]) == t.index[v] {
            let mut c = Vec::new();
            while let Some(w) = t.stack.pop() {
                t.on[w] = false;
                c.push(w);
                if w == v {
                    break;
                }
            }
            t.out.push(c);
        }
    }
    let n = nodes.len();
    let mut t = T {
        index: vec![None; n],
        low: vec![0; n],
        on: vec![false; n],
        stack: vec![],
        next: 0,
        out: vec![],
    };
    for v in 0..n {
        if t.index[v].is_none() {
            visit(v, &adj, &mut t);
        }
    }
    t.out
        .into_iter()
        .map(|c| {
            let mut names: Vec<String> = c.into_iter().map(|i| nodes[i].clone()).collect();
            names.sort();
            names
        })
        .collect()
}

fn problems_of(root: &Path, doc: &str) -> Vec<String> {
    let krate = Crate::read(root);
    let modules: BTreeSet<ModPath> = krate.files.keys().cloned().collect();
    check(&krate.edges(), &layer_table(doc), &modules)
}

#[test]
fn imports_keep_the_documented_layer_order() {
    let here = Path::new(env!("CARGO_MANIFEST_DIR"));
    let doc = std::fs::read_to_string(here.join("docs/architecture.md")).unwrap();
    let table = layer_table(&doc);
    assert!(
        table.len() > 15,
        "docs/architecture.md's module table not found: {table:?}"
    );
    let problems = problems_of(&here.join("src"), &doc);
    assert!(
        problems.is_empty(),
        "{} problem(s):\n{}",
        problems.len(),
        problems.join("\n")
    );
}

/// A small crate written out here, for checks that must fail.
fn planted(files: &[(&str, &str)]) -> (tempfile::TempDir, Vec<String>) {
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path().join("src");
    for (name, text) in files {
        let p = src.join(name);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, text).unwrap();
    }
    let doc = "| module | owns | uses |\n|---|---|---|\n| `low` | a | - |\n| `high` | b | low |\n";
    let problems = problems_of(&src, doc);
    (dir, problems)
}

#[test]
fn a_planted_back_edge_is_named_with_its_file_and_line() {
    let (_d, p) = planted(&[
        ("lib.rs", "pub mod low;\npub mod high;\n"),
        ("low.rs", "//! crate::high in a comment is no edge\nconst S: &str = \"crate::high::X\";\n\nuse crate::high::Thing;\n"),
        ("high.rs", "use crate::low;\npub struct Thing;\n"),
    ]);
    assert_eq!(p.len(), 2, "{p:?}");
    assert!(
        p[0].starts_with("src/low.rs:4: back edge low -> high"),
        "{p:?}"
    );
    // The same planted edge closes a circle of the two files.
    assert!(
        p[1].starts_with("circle in src between high, low, e.g. "),
        "{p:?}"
    );
    assert!(
        p[1].contains("low -> high at src/low.rs:4")
            && p[1].contains("high -> low at src/high.rs:1"),
        "{p:?}"
    );
}

#[test]
fn an_unlisted_edge_and_an_unused_listing_are_both_named() {
    let (_d, p) = planted(&[
        ("lib.rs", "pub mod low;\npub mod high;\n"),
        ("low.rs", "pub struct A;\n"),
        ("high.rs", "pub struct B;\n"),
    ]);
    assert_eq!(
        p,
        ["docs/architecture.md says high uses low, but no file of high does"]
    );
}

#[test]
fn a_circle_between_files_of_one_folder_fails_through_reexports_and_super() {
    let (_d, p) = planted(&[
        ("lib.rs", "pub mod low;\npub mod high;\n"),
        ("low/mod.rs", "mod a;\nmod b;\npub use b::B;\n"),
        ("low/a.rs", "pub struct A;\nfn f(_: super::B) {}\n#[cfg(test)]\nmod tests {\n    use super::*;\n}\n"),
        ("low/b.rs", "pub struct B;\nuse crate::low::{a::{self, A}};\n"),
        ("high.rs", "use crate::low::B;\n"),
    ]);
    assert_eq!(p.len(), 1, "{p:?}");
    assert_eq!(
        p[0],
        "circle in src/low between a, b, e.g. a -> b at src/low/a.rs:2; b -> a at src/low/b.rs:2"
    );
}

#[test]
fn the_lexer_blanks_strings_chars_and_comments_but_not_lifetimes() {
    let t =
        blank("let c = '\"'; fn f<'a>(x: &'a str) {} /* crate::x /* nested */ */ r#\"crate::y\"#");
    assert!(!t.contains("crate"), "{t}");
    assert!(t.contains("f<'a>(x: &'a str)"), "{t}");
}
