//! The stability table of docs/accuracy.md: every stiff and extreme case (report::stability),
//! lattices up to 512 nodes on a side, with its outcome. Writes target/bench/stability.md.

mod common;

use forestcl::report::stability::{cases, run_case, scene_cases, table, Outcome};

fn main() {
    let rows: Vec<_> = cases(512)
        .into_iter()
        .map(|c| {
            let t = std::time::Instant::now();
            let o = run_case(&common::runtime(), &c);
            eprintln!("{} ({:.1} s): {o:?}", c.what, t.elapsed().as_secs_f64());
            (c, o)
        })
        .collect();
    let mut md = table(&rows);
    let dir =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("target/bench/stability-scenes");
    std::fs::create_dir_all(&dir).unwrap();
    md += "\n| scene case | outcome |\n|---|---|\n";
    for (what, o) in scene_cases(&common::runtime(), &dir) {
        eprintln!("{what}: {o}");
        assert!(!o.contains("broken"), "{what}: {o}");
        md += &format!("| {what} | {} |\n", o.replace('|', "/").replace('\n', " "));
    }
    println!("{md}");
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("target/bench");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("stability.md"), &md).unwrap();
    let broken = rows
        .iter()
        .filter(|(_, o)| matches!(o, Outcome::Broken(_)))
        .count();
    assert_eq!(broken, 0, "cases gave NaN, Inf or negative densities");
}
