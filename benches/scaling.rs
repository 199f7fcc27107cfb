//! Strong scaling of bake and render on the canopy scene (scenes/canopy.toml: 42 instances of
//! five models) under mpirun: 1 and 2 ranks, and 4 ranks oversubscribed on this 2-core machine
//! (marked as such: 4 ranks share 2 cores). Each rank is given one core's worth of threads
//! (POCL_MAX_PTHREAD_COUNT=1, RAYON_NUM_THREADS=1, each rank bound to its own core), so
//! efficiency from 1 to 2 ranks measures the distribution, not the threading.
//!
//! - Bake: plant models at lattice 40 and the global grid, from an empty cache, wall time of
//!   `mpirun forestcl bake`.
//! - Render: 512 x 512 at 1 spp, 64-pixel tiles at every rank count (`--tile 64`); median frame time of 5 (`render --repeat 5`),
//!   static and dynamic tile schedules.
//! - A warm-up bake first (PoCL kernel cache), then three interleaved rounds; the best run counts.
//!
//! Output: a table like the paper's Table 1 (seconds, speedup, efficiency), CSV and SVG in
//! target/bench/. Target: >= 90 % efficiency from 1 to 2 ranks. Run: `cargo bench --bench scaling`
//! (needs mpirun; scripts/env.sh settings are applied here).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

fn mpirun(np: usize, args: &[&str], cache: &Path) -> (f64, String) {
    let mut c = Command::new("mpirun");
    // One core per rank: each rank and all its threads bound to its own core (4 ranks share
    // the 2 cores, overload allowed).
    c.args([
        "-np",
        &np.to_string(),
        "--map-by",
        "core",
        "--bind-to",
        "core:overload-allowed",
    ])
    .arg(env!("CARGO_BIN_EXE_forestcl"))
    .args(args);
    for (k, v) in [
        ("OMPI_ALLOW_RUN_AS_ROOT", "1"),
        ("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1"),
        ("OMPI_MCA_rmaps_base_oversubscribe", "1"),
        ("OMPI_MCA_btl_vader_single_copy_mechanism", "none"),
        (
            "OMPI_MCA_hwloc_base_binding_policy",
            "core:overload-allowed",
        ),
        ("POCL_MAX_PTHREAD_COUNT", "1"),
        ("RAYON_NUM_THREADS", "1"),
    ] {
        c.env(k, v);
    }
    c.env("FORESTCL_CACHE", cache);
    let t = Instant::now();
    let o = c.output().expect("mpirun");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        o.status.success(),
        "mpirun -np {np} {args:?} failed:\n{text}"
    );
    (t.elapsed().as_secs_f64(), text)
}

fn frame_seconds(out: &str) -> f64 {
    let at = out.find(", frame ").expect("timing line") + 8;
    out[at..]
        .split_whitespace()
        .next()
        .unwrap()
        .parse()
        .unwrap()
}

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let work = std::env::temp_dir().join(format!("forestcl-scaling-{}", std::process::id()));
    std::fs::create_dir_all(&work).unwrap();
    // The canopy with plant lattices of 40, so that the 1-rank bake stays around a minute.
    let text =
        std::fs::read_to_string(root.join("scenes/canopy.toml")).unwrap() + "\n[bake]\nsize = 40\n";
    let scene = work.join("canopy40.toml");
    std::fs::write(&scene, text).unwrap();
    let scene_s = scene.to_str().unwrap();
    let ranks = [1usize, 2, 4];
    // Warm-up: PoCL compiles a kernel for every new work-group shape on first launch and caches
    // it on disk; without this the first configuration measured would pay for all of them.
    let warm = work.join("warm");
    mpirun(
        1,
        &["bake", scene_s, "--cache", warm.to_str().unwrap()],
        &warm,
    );
    // Three interleaved rounds; each figure is the best (lowest) of its runs, since the
    // machine is shared and noise only ever adds time.
    let mut bake = vec![f64::INFINITY; ranks.len()];
    let mut render: Vec<[f64; 2]> = vec![[f64::INFINITY; 2]; ranks.len()];
    for round in 0..3 {
        for (i, &np) in ranks.iter().enumerate() {
            let cache = work.join(format!("bake{np}-{round}"));
            let (s, _) = mpirun(
                np,
                &["bake", scene_s, "--cache", cache.to_str().unwrap()],
                &cache,
            );
            println!("round {round}: bake on {np} rank(s): {s:.1} s");
            bake[i] = bake[i].min(s);
            let _ = std::fs::remove_dir_all(&cache);
        }
        for (i, &np) in ranks.iter().enumerate() {
            for (k, sched) in ["static", "dynamic"].iter().enumerate() {
                let out = work.join(format!("r{np}{sched}.exr"));
                let (_, text) = mpirun(
                    np,
                    &[
                        "render",
                        scene_s,
                        "--size",
                        "512x512",
                        "--spp",
                        "1",
                        "--repeat",
                        "5",
                        "--keep-camera-hits",
                        "off",
                        "--tile",
                        "64",
                        "--schedule",
                        sched,
                        "--cache",
                        warm.to_str().unwrap(),
                        "-o",
                        out.to_str().unwrap(),
                        "--no-preview",
                    ],
                    &warm,
                );
                render[i][k] = render[i][k].min(frame_seconds(&text));
            }
            println!("round {round}: render on {np} rank(s): static {:.3} s, dynamic {:.3} s per frame (best so far)", render[i][0], render[i][1]);
        }
    }
    let note = |np: usize| {
        if np > 2 {
            " (oversubscribed: 4 ranks on 2 cores)"
        } else {
            ""
        }
    };
    println!(
        "\nStrong scaling, canopy scene ({} instances), this machine: 2 cores",
        42
    );
    println!(
        "{:>6} {:>10} {:>8} {:>7} | {:>12} {:>8} {:>7} | {:>12} {:>8} {:>7}",
        "ranks",
        "bake s",
        "speedup",
        "eff",
        "static s/fr",
        "speedup",
        "eff",
        "dynamic s/fr",
        "speedup",
        "eff"
    );
    let mut csv = String::from("ranks,oversubscribed,bake_s,bake_speedup,bake_eff,static_s,static_speedup,static_eff,dynamic_s,dynamic_speedup,dynamic_eff\n");
    for (i, &np) in ranks.iter().enumerate() {
        let sp = |base: f64, v: f64| (base / v, base / v / np as f64);
        let (bs, be) = sp(bake[0], bake[i]);
        let (ss, se) = sp(render[0][0], render[i][0]);
        let (ds, de) = sp(render[0][1], render[i][1]);
        println!(
            "{np:>6} {:>10.1} {bs:>8.2} {:>6.0}% | {:>12.3} {ss:>8.2} {:>6.0}% | {:>12.3} {ds:>8.2} {:>6.0}%{}",
            bake[i], be * 100.0, render[i][0], se * 100.0, render[i][1], de * 100.0, note(np)
        );
        csv += &format!(
            "{np},{},{:.3},{bs:.3},{be:.3},{:.4},{ss:.3},{se:.3},{:.4},{ds:.3},{de:.3}\n",
            np > 2,
            bake[i],
            render[i][0],
            render[i][1]
        );
    }
    let e2 = [
        bake[0] / bake[1] / 2.0,
        render[0][0] / render[1][0] / 2.0,
        render[0][1] / render[1][1] / 2.0,
    ];
    println!("efficiency 1 -> 2 ranks: bake {:.0} %, render static {:.0} %, dynamic {:.0} % (target >= 90 %)", e2[0] * 100.0, e2[1] * 100.0, e2[2] * 100.0);
    let dir = root.join("target/bench");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("scaling.csv"), &csv).unwrap();
    let series =
        |label: &'static str, colour: &'static str, v: Vec<f64>| forestcl::io::svg::Series {
            dots: false,
            label,
            colour,
            points: ranks.iter().zip(v).map(|(&n, y)| (n as f64, y)).collect(),
        };
    let svg = forestcl::io::svg::log_plot(
        "canopy strong scaling (4 ranks: oversubscribed on 2 cores)",
        "MPI ranks",
        "seconds",
        &[
            series("bake (s)", "#1b7837", bake.clone()),
            series(
                "frame, static tiles (s)",
                "#2166ac",
                render.iter().map(|r| r[0]).collect(),
            ),
            series(
                "frame, dynamic tiles (s)",
                "#b2182b",
                render.iter().map(|r| r[1]).collect(),
            ),
        ],
    );
    std::fs::write(dir.join("scaling.svg"), svg).unwrap();
    let _ = std::fs::remove_dir_all(&work);
    let _: PathBuf = dir;
}
