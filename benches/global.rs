//! Global-grid benchmark on the canopy scene (scenes/canopy.toml: five models, 42 instances;
//! plant bakes at lattice 64 to keep the first run short): the coarse bake time (forest grid
//! plus every instance alone, from scratch, in a fresh cache folder), and the per-frame cost of
//! the global term as a fraction of frame time (960 x 540, 1 spp, medians of 5 interleaved
//! runs with the grid on and off). Target: <= 10 %.
//!
//! Run: `cargo bench --bench global`. Plant bakes come from the bake cache (FORESTCL_CACHE or
//! ~/.cache/forestcl). Writes target/bench/global.csv.

mod common;

use std::path::Path;
use std::time::Instant;

use common::median;
use forestcl::render::job::prepare;

fn main() {
    let load = || {
        let mut s = common::canopy(64);
        s.config.lighting.global = Some(true);
        s
    };
    let scene = load();
    // Coarse bake from scratch.
    let fresh = tempfile_dir();
    let t = Instant::now();
    let inputs: Vec<_> = scene
        .models
        .iter()
        .map(|m| forestcl::pipeline::plain::model_input(m).unwrap())
        .collect();
    // All 19 coarse solutions (a render bakes only its sun's and B_0: Reach::coarse).
    let g = forestcl::pipeline::coarse::build(
        &scene,
        &inputs,
        &forestcl::pipeline::Reach::All.coarse(&scene),
        &forestcl::pipeline::Cache::at(&fresh),
        &mut forestcl::bake::jobs::LocalRunner::new(&common::runtime()),
        &mut |_, _, _| {},
    )
    .unwrap();
    let coarse_s = t.elapsed().as_secs_f64();
    let d = g.grid.dims;
    let window_nodes: usize = g.windows.iter().map(|(r, _)| r.dims.nodes()).sum();
    println!(
        "canopy: {} instances; coarse grid {}x{}x{} cells of {:.2} m, {} window nodes; coarse bake {coarse_s:.1} s ({} solves, {:.0} ms each)",
        scene.instances.len(), d.nx, d.ny, d.nz, g.grid.cell, window_nodes, g.solves, coarse_s / g.solves as f64 * 1e3
    );
    let _ = std::fs::remove_dir_all(&fresh);
    let mut p = prepare(
        &common::runtime(),
        load(),
        &forestcl::pipeline::Cache::locate(None).dir,
        |_, _, _| {},
    )
    .unwrap();
    p.set_keep_camera_hits(false); // the global term's share of a frame that traces everything
    let (spec, list) = common::canopy_frame();
    p.render(&spec, &list, |_| {}).unwrap();
    let (mut on, mut off) = (Vec::new(), Vec::new());
    for _ in 0..5 {
        for (flag, v) in [(true, &mut on), (false, &mut off)] {
            p.set_global_enabled(flag);
            let t = Instant::now();
            p.render(&spec, &list, |_| {}).unwrap();
            v.push(t.elapsed().as_secs_f64());
        }
    }
    let (on, off) = (median(on), median(off));
    let frac = (on - off) / on;
    println!(
        "frame 960x540: {on:.3} s with the grid, {off:.3} s without; the global term is {:.1} % of frame time (target <= 10 %: {})",
        frac * 100.0,
        if frac <= 0.10 { "met" } else { "MISSED" }
    );
    let csv = format!("what,value,unit\ncoarse_bake,{coarse_s:.3},s\nframe_on,{on:.4},s\nframe_off,{off:.4},s\nglobal_fraction,{frac:.4},ratio\n");
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/bench");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("global.csv"), csv).unwrap();
}

fn tempfile_dir() -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("forestcl-global-bench-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}
