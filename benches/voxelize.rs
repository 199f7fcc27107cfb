//! Voxelisation benchmark: the procedural catalpa (about 300K triangles, the size of the
//! paper's single-tree scene) clipped exactly onto its 128-node lattice. Target: under 1 s.
//!
//! Beside it, the roofline: the per-thread accumulators (leaf and wood area, f64, one lattice
//! each) must be zeroed and summed, which the STREAM-like triad bounds from below, and the
//! clip itself scales with the number of cell pieces, reported per second.
//!
//! Run: `cargo bench --bench voxelize`. Writes target/bench/voxelize.csv.

mod common;

use std::time::Instant;

use common::{median, stream_triad};
use forestcl::scene::plant::{generate, presets};
use forestcl::voxels::voxelize::voxelize;

fn main() {
    let gbs = stream_triad();
    let t = Instant::now();
    let plant = generate(&presets::preset("catalpa").unwrap(), 1);
    let gen_s = t.elapsed().as_secs_f64();
    let mesh = plant.to_mesh();
    let threads = rayon::current_num_threads();
    let mut times = Vec::new();
    let mut clip = Vec::new();
    let mut dims = None;
    for _ in 0..7 {
        let t = Instant::now();
        let v = voxelize(&mesh, 128).unwrap();
        times.push(t.elapsed().as_secs_f64());
        clip.push(v.clip_seconds);
        dims = Some(v.frame.dims);
        std::hint::black_box(&v.nu);
    }
    let d = dims.unwrap();
    // Accumulators: 2 chunks per thread, each 2 f64 lattices written when zeroed and read when
    // reduced, plus the density pass (read 2 f64, write 2 f32 per node).
    let bytes = (2 * threads * 2 * 8 * 2 + 24) as f64 * d.nodes() as f64;
    let floor = bytes / (gbs * 1e9);
    let first = times[0];
    let (med, clip_med) = (median(times), median(clip));
    println!(
        "catalpa: {} triangles ({} leaf), generated in {gen_s:.3} s",
        mesh.triangles.len(),
        plant.leaf_triangles()
    );
    println!(
        "lattice {}x{}x{}, {threads} threads; triad {gbs:.1} GB/s",
        d.nx, d.ny, d.nz
    );
    println!(
        "voxelize: median {med:.3} s of 7 (clip {clip_med:.3} s; first run, cold pages, {first:.3} s), {:.2} M triangles/s; target < 1 s: {}",
        mesh.triangles.len() as f64 / med / 1e6,
        if med < 1.0 { "met" } else { "MISSED" }
    );
    println!(
        "memory floor of the accumulators: {floor:.3} s ({:.1} x floor)",
        med / floor
    );
    let csv = format!(
        "what,value,unit\ntriangles,{},count\nvoxelize,{med:.4},s\nclip,{clip_med:.4},s\nfirst,{first:.4},s\nfloor,{floor:.4},s\ntriad,{gbs:.2},GB/s\n",
        mesh.triangles.len()
    );
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("target/bench");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("voxelize.csv"), csv).unwrap();
}
