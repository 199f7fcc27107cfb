//! A landscape (scenes/landscape100k.toml: about 100,000 trees and shrubs of four models over
//! 1 km2) from an empty cache, as a new user's first `render` meets it: the first frame (scene
//! load, BVH, the four plant bakes, the global grid, and a 960 x 540 frame at 1 spp, the
//! scene's sun), then relit frames (suns that select the same coarse solutions, after baking
//! the plant solutions they add) from the forest edge and from above the canopy (the scene's
//! `[views.above]`), and the
//! process's peak resident memory and grid cache. Targets (issue 32): first frame <= 120 s,
//! relit frame <= 1 s, peak resident <= 4 GB, grid cache <= 200 MB.
//!
//! Run: `cargo bench --bench landscape` (about 3 minutes on 2 cores). Writes
//! target/bench/landscape.csv, landscape.svg (the first frame's progress: coarse solves done
//! against time) and the two views as PNG.

mod common;

use std::path::Path;
use std::time::Instant;

use common::median;
use forestcl::bake::jobs::LocalRunner;
use forestcl::io::svg::{log_plot, Series};
use forestcl::lattice::sun::sun_direction;
use forestcl::pipeline::{Cache, Reach};
use forestcl::render::camera::Camera;
use forestcl::render::global::coarse_blend;
use forestcl::render::job::{prepare_for, tiles, FrameSpec};
use forestcl::render::output::write_png;
use forestcl::scene::Scene;

const SUN: (f64, f64) = (160.0, 40.0);
const SIZE: (u32, u32) = (960, 540);

fn frame(sun: (f64, f64)) -> FrameSpec {
    FrameSpec {
        width: SIZE.0,
        height: SIZE.1,
        spp: 1,
        seed: 1,
        sun_azimuth: sun.0,
        sun_elevation: sun.1,
    }
}

/// Up to five suns near `SUN` (the first included) whose world-frame coarse blend selects the
/// same three solutions: relighting them needs no new coarse solve.
fn relit_suns() -> Vec<(f64, f64)> {
    let slots = |s: (f64, f64)| coarse_blend(sun_direction(s.0, s.1), true).unwrap().0;
    let first = slots(SUN);
    let mut out = vec![SUN];
    for da in [-8.0, 8.0, -4.0, 4.0, -12.0, 12.0] {
        for de in [0.0, -4.0, 4.0] {
            let s = (SUN.0 + da, SUN.1 + de);
            if out.len() < 5 && slots(s) == first && !out.contains(&s) {
                out.push(s);
            }
        }
    }
    out
}

fn main() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/landscape100k.toml");
    let out = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/bench");
    std::fs::create_dir_all(&out).unwrap();
    let cache =
        std::env::temp_dir().join(format!("forestcl-landscape-bench-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&cache);
    std::fs::create_dir_all(&cache).unwrap();
    let rt = common::runtime();
    common::warm_up_solvers();

    // The first frame from an empty cache, one sun.
    let t = Instant::now();
    let scene = Scene::load(&path).unwrap();
    let instances = scene.instances.len();
    let mut curve = Vec::new();
    let mut last = 0;
    let mut p = prepare_for(
        &rt,
        scene,
        &Reach::Suns(vec![SUN]),
        &Cache::at(&cache),
        &mut LocalRunner::new(&rt),
        &mut |label, done, _| {
            if label == "global grid" && done >= last + 2000 {
                last = done;
                curve.push((t.elapsed().as_secs_f64(), done as f64));
            }
        },
    )
    .unwrap();
    let (build_s, bake_s) = p.seconds();
    let list = tiles(SIZE.0, SIZE.1, 128);
    let (img, _) = p.render(&frame(SUN), &list, |_| {}).unwrap();
    let first = t.elapsed().as_secs_f64();
    write_png(&out.join("landscape-edge.png"), &img).unwrap();
    let grid = p
        .global()
        .map(|g| (g.seconds, g.solves))
        .unwrap_or((0.0, 0));
    let grid_bytes: u64 = std::fs::read_dir(&cache)
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with("coarse-grid"))
        .map(|e| e.metadata().unwrap().len())
        .sum();
    println!(
        "landscape100k: {instances} instances; first frame from an empty cache {first:.1} s (BVH {build_s:.1} s, bakes {bake_s:.1} s of which the global grid {:.1} s for {} coarse solves)",
        grid.0, grid.1
    );
    let scene = p.into_scene();

    // Relit frames: suns with the same coarse solutions; the plant solutions they add are
    // baked first (reported, not timed as frames).
    let suns = relit_suns();
    let t = Instant::now();
    let mut p = prepare_for(
        &rt,
        scene,
        &Reach::Suns(suns.clone()),
        &Cache::at(&cache),
        &mut LocalRunner::new(&rt),
        &mut |_, _, _| {},
    )
    .unwrap();
    let relight_prepare = t.elapsed().as_secs_f64();
    p.render(&frame(SUN), &list, |_| {}).unwrap();
    let mut views = Vec::new();
    let above = Camera::from_def(&p.scene().config.views["above"]);
    for (name, camera) in [("edge", None), ("above", Some(above))] {
        if let Some(c) = camera {
            p.set_camera(c);
        }
        let mut times = Vec::new();
        for _ in 0..2 {
            for &s in &suns {
                let t = Instant::now();
                let (img, _) = p.render(&frame(s), &list, |_| {}).unwrap();
                times.push(t.elapsed().as_secs_f64());
                p.recycle(img);
            }
        }
        if name == "above" {
            let (img, _) = p.render(&frame(SUN), &list, |_| {}).unwrap();
            write_png(&out.join("landscape-above.png"), &img).unwrap();
        }
        views.push((name, median(times)));
    }
    let peak = forestcl::budget::peak_resident().unwrap_or(0) as f64;
    let _ = std::fs::remove_dir_all(&cache);
    // After the peak is read: the triad's arrays would count in it.
    drop(p);
    let triad = common::stream_triad();

    let ok = |b: bool| if b { "met" } else { "MISSED" };
    println!(
        "relit frames ({} suns, plant solutions they add baked in {relight_prepare:.1} s): {}",
        suns.len(),
        views
            .iter()
            .map(|(n, s)| format!("{n} {s:.3} s"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let relit = views.iter().map(|v| v.1).fold(0.0, f64::max);
    println!(
        "targets: first frame <= 120 s: {first:.1} s {}; relit frame <= 1 s: {relit:.3} s {}; peak resident <= 4 GB: {:.2} GB {}; grid cache <= 200 MB: {:.1} MB {}",
        ok(first <= 120.0),
        ok(relit <= 1.0),
        peak / 1e9,
        ok(peak <= 4e9),
        grid_bytes as f64 / 1e6,
        ok(grid_bytes <= 200_000_000),
    );
    println!(
        "machine: STREAM triad {triad:.1} GB/s (the coarse solves are bound by launches and memory, not flops)"
    );
    let mut csv = String::from("what,value,unit,target\n");
    csv += &format!("instances,{instances},count,\n");
    csv += &format!("first_frame,{first:.2},s,120\n");
    csv += &format!("bvh,{build_s:.2},s,\n");
    csv += &format!("bakes,{bake_s:.2},s,\n");
    csv += &format!("global_grid,{:.2},s,\n", grid.0);
    csv += &format!("coarse_solves,{},count,\n", grid.1);
    for (n, s) in &views {
        csv += &format!("relit_frame_{n},{s:.4},s,1\n");
    }
    csv += &format!("peak_resident,{:.0},bytes,4000000000\n", peak);
    csv += &format!("grid_cache,{grid_bytes},bytes,200000000\n");
    csv += &format!("stream_triad,{triad:.2},GB/s,\n");
    std::fs::write(out.join("landscape.csv"), csv).unwrap();
    let svg = log_plot(
        "landscape100k, first frame from an empty cache: coarse solves done",
        "seconds since the scene load began",
        "coarse solves done",
        &[Series {
            label: "global grid",
            colour: "#1f77b4",
            points: curve,
            dots: false,
        }],
    );
    std::fs::write(out.join("landscape.svg"), svg).unwrap();
}
