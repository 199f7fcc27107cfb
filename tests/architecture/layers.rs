//! The checks: edges against docs/architecture.md's table (order and "uses" column, both
//! ways), and circles of files within a folder, each named by its shortest loop.

use std::collections::{BTreeMap, BTreeSet, HashMap};

use super::{Edge, ModPath};

/// The module table of docs/architecture.md: rows in order (lowest layer first), each with the
/// modules its "uses" column names.
pub fn layer_table(doc: &str) -> Vec<(String, BTreeSet<String>)> {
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
pub fn check(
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
