//! Strong scaling of bake and render under mpirun, on two workloads:
//! - **canopy** (scenes/canopy.toml: 42 instances of five models, plant lattices of 40, and
//!   the global grid): the small case, a few seconds of bake; 1, 2 and 4 ranks (4
//!   oversubscribed on this 2-core machine and marked as such);
//! - **canopy100m** (scenes/canopy100m.toml at lattice 128: 410 instances, 102.5 M instanced
//!   triangles, and its global grid of 4521 coarse solves): the case users distribute, about a
//!   minute of bake on one rank; 1 and 2 ranks.
//!
//! Each rank gets one core's worth of threads (POCL_MAX_PTHREAD_COUNT=1, RAYON_NUM_THREADS=1,
//! each rank bound to its own core), so efficiency measures the distribution, not threading.
//! - Bake: from an empty cache, the wall time of `mpirun forestcl bake` (start-up, kernel
//!   builds, voxelising, solves, gathering and writing: everything a user waits for).
//! - Render: 512 x 512 at 1 spp in 64-pixel tiles at every rank count (`--tile 64`), the median
//!   frame time of 5 in one process (`render --repeat 5`), static and dynamic schedules.
//! - A warm-up bake at each rank count first (PoCL's kernel cache), then interleaved rounds;
//!   each figure is the median of its rounds.
//!
//! Output: per workload a table like the paper's Table 1 (seconds, speedup, efficiency, and
//! the ideal speedup beside it), then target/bench/scaling.csv and scaling.svg. Target: >= 90 %
//! efficiency from 1 to 2 ranks. Run: `cargo bench --bench scaling` (needs mpirun); set
//! `FORESTCL_SCALING=canopy` for the small workload alone, `FORESTCL_SCALING_ROUNDS=N` for
//! more rounds (default 3).

mod common;

use std::path::Path;
use std::process::Command;
use std::time::Instant;

use common::median;

struct Workload {
    name: &'static str,
    /// The scene file under scenes/ and the lattice size put over it.
    scene: &'static str,
    size: usize,
    ranks: &'static [usize],
    what: &'static str,
}

const WORKLOADS: [Workload; 2] = [
    Workload {
        name: "canopy",
        scene: "canopy.toml",
        size: 40,
        ranks: &[1, 2, 4],
        what: "42 instances of 5 models, lattice 40, global grid",
    },
    Workload {
        name: "canopy100m",
        scene: "canopy100m.toml",
        size: 128,
        ranks: &[1, 2],
        what: "410 instances, 102.5 M triangles, lattice 128, global grid",
    },
];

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

/// Per rank count: bake seconds, and frame seconds with static and dynamic tiles (medians).
struct Measured {
    bake: Vec<f64>,
    frame: Vec<[f64; 2]>,
}

fn measure(w: &Workload, work: &Path, rounds: usize) -> Measured {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("scenes").join(w.scene)).unwrap();
    // Resized in the scene's own [bake] table (a second [bake] would be an error).
    let text = match text.find("[bake]\nsize = ") {
        Some(at) => {
            let from = at + "[bake]\nsize = ".len();
            let to = from + text[from..].find('\n').unwrap();
            format!("{}{}{}", &text[..from], w.size, &text[to..])
        }
        None => format!("{text}\n[bake]\nsize = {}\n", w.size),
    };
    let scene = work.join(format!("{}{}.toml", w.name, w.size));
    std::fs::write(&scene, text).unwrap();
    let scene = scene.to_str().unwrap();
    // Warm-up at every rank count: PoCL compiles a kernel for every new work-group shape on
    // first launch and caches it on disk, and each rank count batches the coarse windows into
    // its own shapes; without this, each rank count's first run would pay for its compiles.
    // The last cache serves the renders.
    let warm = work.join(format!("warm-{}", w.name));
    for &np in w.ranks {
        let _ = std::fs::remove_dir_all(&warm);
        mpirun(
            np,
            &["bake", scene, "--cache", warm.to_str().unwrap()],
            &warm,
        );
    }
    let n = w.ranks.len();
    let mut bake = vec![Vec::new(); n];
    let mut frame = vec![[Vec::new(), Vec::new()]; n];
    for round in 0..rounds {
        for (i, &np) in w.ranks.iter().enumerate() {
            let cache = work.join(format!("bake-{}-{np}-{round}", w.name));
            let (s, _) = mpirun(
                np,
                &["bake", scene, "--cache", cache.to_str().unwrap()],
                &cache,
            );
            println!("{} round {round}: bake on {np} rank(s): {s:.1} s", w.name);
            bake[i].push(s);
            let _ = std::fs::remove_dir_all(&cache);
        }
        for (i, &np) in w.ranks.iter().enumerate() {
            for (k, sched) in ["static", "dynamic"].iter().enumerate() {
                let out = work.join(format!("r{np}{sched}.exr"));
                let (_, text) = mpirun(
                    np,
                    &[
                        "render",
                        scene,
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
                frame[i][k].push(frame_seconds(&text));
            }
            println!(
                "{} round {round}: frame on {np} rank(s): static {:.3} s, dynamic {:.3} s",
                w.name,
                frame[i][0].last().unwrap(),
                frame[i][1].last().unwrap()
            );
        }
    }
    Measured {
        bake: bake.into_iter().map(median).collect(),
        frame: frame
            .into_iter()
            .map(|[a, b]| [median(a), median(b)])
            .collect(),
    }
}

fn main() {
    let only = std::env::var("FORESTCL_SCALING").ok();
    let rounds: usize = std::env::var("FORESTCL_SCALING_ROUNDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(3);
    let work = std::env::temp_dir().join(format!("forestcl-scaling-{}", std::process::id()));
    std::fs::create_dir_all(&work).unwrap();
    let mut csv = String::from("workload,ranks,oversubscribed,ideal_speedup,bake_s,bake_speedup,bake_eff,static_s,static_speedup,static_eff,dynamic_s,dynamic_speedup,dynamic_eff\n");
    let mut series = Vec::new();
    let mut summary = Vec::new();
    for w in WORKLOADS
        .iter()
        .filter(|w| only.as_deref().is_none_or(|o| o == w.name))
    {
        let m = measure(w, &work, rounds);
        println!(
            "\nStrong scaling, {} ({}), this machine: 2 cores, median of {rounds} rounds",
            w.name, w.what
        );
        println!(
            "{:>6} {:>6} | {:>8} {:>8} {:>7} | {:>11} {:>8} {:>7} | {:>11} {:>8} {:>7}",
            "ranks",
            "ideal",
            "bake s",
            "speedup",
            "eff",
            "static s",
            "speedup",
            "eff",
            "dynamic s",
            "speedup",
            "eff"
        );
        for (i, &np) in w.ranks.iter().enumerate() {
            // Ideal speedup: one core per rank, and no more cores than the machine has.
            let ideal = np.min(2) as f64;
            let sp = |base: f64, v: f64| (base / v, base / v / np as f64);
            let (bs, be) = sp(m.bake[0], m.bake[i]);
            let (ss, se) = sp(m.frame[0][0], m.frame[i][0]);
            let (ds, de) = sp(m.frame[0][1], m.frame[i][1]);
            let over = if np > 2 {
                " (oversubscribed: 2 cores)"
            } else {
                ""
            };
            println!(
                "{np:>6} {ideal:>6.2} | {:>8.1} {bs:>8.2} {:>6.0}% | {:>11.3} {ss:>8.2} {:>6.0}% | {:>11.3} {ds:>8.2} {:>6.0}%{over}",
                m.bake[i], be * 100.0, m.frame[i][0], se * 100.0, m.frame[i][1], de * 100.0
            );
            csv += &format!(
                "{},{np},{},{ideal},{:.3},{bs:.3},{be:.3},{:.4},{ss:.3},{se:.3},{:.4},{ds:.3},{de:.3}\n",
                w.name,
                np > 2,
                m.bake[i],
                m.frame[i][0],
                m.frame[i][1]
            );
        }
        let e2 = |v: &[f64]| v[0] / v[1] / 2.0 * 100.0;
        summary.push(format!(
            "{}: efficiency 1 -> 2 ranks: bake {:.0} %, frame static {:.0} %, dynamic {:.0} % (target >= 90 %)",
            w.name,
            e2(&m.bake),
            e2(&m.frame.iter().map(|f| f[0]).collect::<Vec<_>>()),
            e2(&m.frame.iter().map(|f| f[1]).collect::<Vec<_>>())
        ));
        let pts = |v: Vec<f64>| -> Vec<(f64, f64)> {
            w.ranks.iter().zip(v).map(|(&n, y)| (n as f64, y)).collect()
        };
        series.push((w.name, "bake (s)", pts(m.bake.clone())));
        series.push((
            w.name,
            "frame, static (s)",
            pts(m.frame.iter().map(|f| f[0]).collect()),
        ));
        series.push((
            w.name,
            "frame, dynamic (s)",
            pts(m.frame.iter().map(|f| f[1]).collect()),
        ));
    }
    println!();
    for s in &summary {
        println!("{s}");
    }
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/bench");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("scaling.csv"), &csv).unwrap();
    let colours = [
        "#1b7837", "#2166ac", "#b2182b", "#5aae61", "#67a9cf", "#ef8a62",
    ];
    let labels: Vec<String> = series
        .iter()
        .map(|(w, what, _)| format!("{w}: {what}"))
        .collect();
    let plotted: Vec<forestcl::io::svg::Series> = series
        .into_iter()
        .zip(&labels)
        .zip(colours.iter().cycle())
        .map(
            |(((_, _, points), label), colour)| forestcl::io::svg::Series {
                dots: false,
                label,
                colour,
                points,
            },
        )
        .collect();
    let svg = forestcl::io::svg::log_plot(
        "strong scaling on 2 cores (4 ranks: oversubscribed)",
        "MPI ranks",
        "seconds",
        &plotted,
    );
    std::fs::write(dir.join("scaling.svg"), svg).unwrap();
    let _ = std::fs::remove_dir_all(&work);
}
