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

use std::collections::BTreeSet;
use std::path::Path;

#[path = "architecture/imports.rs"]
mod imports;
#[path = "architecture/layers.rs"]
mod layers;
#[path = "architecture/lexer.rs"]
mod lexer;

use imports::Crate;
use layers::{check, layer_table};
use lexer::blank;

pub type ModPath = Vec<String>;

/// One reference from a file to a module.
#[derive(Clone, Debug)]
pub struct Edge {
    pub file: String,
    pub line: usize,
    pub from: ModPath,
    pub to: ModPath,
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
