//! The global grid of a 2,251-tree plot (scenes/plot2251.toml) from an empty coarse cache for
//! the scene's sun, with one exact alone window per instance (the default) and with windows
//! shared at three quantisation steps, and the error sharing makes: each instance's leaf-area
//! mean of the scale factors S_sun and S_sky (global::ratio, the shading kernel's formula),
//! shared against exact. Targets (issue 16): <= 30 s, <= 50 MB of cache, per-instance ratios
//! within 1 % of the exact windows'.
//!
//! Run: `cargo bench --bench grid`. The two plant bakes come from the bake cache
//! (FORESTCL_CACHE or ~/.cache/forestcl). Writes target/bench/grid.csv and grid.svg.

mod common;

use std::path::{Path, PathBuf};
use std::time::Instant;

use forestcl::bake::jobs::LocalRunner;
use forestcl::global::{density::leaf_points, ratio::instance_means, GlobalGrid};
use forestcl::io::svg::{log_plot, Series};
use forestcl::lattice::sun::sun_direction;
use forestcl::pipeline::{coarse, plain::model_input, Cache, Reach};
use forestcl::render::global::coarse_blend;
use forestcl::render::job::prepare;
use forestcl::scene::Scene;

/// The scene's sun: a render's grid solves B_0 and the three solutions it selects.
const SUN: (f64, f64) = (160.0, 40.0);

struct Run {
    grid: GlobalGrid,
    seconds: f64,
    files: usize,
    bytes: u64,
}

fn run(path: &Path, share: Option<(f64, f64, u32)>) -> Run {
    let mut s = Scene::load(path).unwrap();
    s.config.lighting.share_windows = share.is_some();
    if let Some((y, sc, p)) = share {
        s.config.lighting.share_yaw_step = y;
        s.config.lighting.share_scale_step = sc;
        s.config.lighting.share_phase_bins = p;
    }
    let inputs: Vec<_> = s.models.iter().map(|m| model_input(m).unwrap()).collect();
    let need = Reach::Suns(vec![SUN]).coarse(&s);
    let dir = fresh(if share.is_some() { "shared" } else { "exact" });
    let t = Instant::now();
    let grid = coarse::build(
        &s,
        &inputs,
        &need,
        &Cache::at(&dir),
        &mut LocalRunner::new(&common::runtime()),
        &mut |_, _, _| {},
    )
    .unwrap();
    let seconds = t.elapsed().as_secs_f64();
    let (mut files, mut bytes) = (0, 0);
    for e in std::fs::read_dir(&dir).unwrap().flatten() {
        if e.file_name().to_string_lossy().starts_with("coarse") {
            files += 1;
            bytes += e.metadata().unwrap().len();
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    Run {
        grid,
        seconds,
        files,
        bytes,
    }
}

fn fresh(what: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("forestcl-grid-bench-{what}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn main() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/plot2251.toml");
    // The plant bakes, from the cache (baked once if missing), so that only the grid is timed.
    let mut warm = Scene::load(&path).unwrap();
    warm.config.lighting.global = Some(false);
    drop(
        prepare(
            &common::runtime(),
            warm,
            &Cache::locate(None).dir,
            |_, _, _| {},
        )
        .unwrap(),
    );
    common::warm_up_solvers();
    let scene = Scene::load(&path).unwrap();
    let points: Vec<_> = scene
        .models
        .iter()
        .map(|m| leaf_points(&model_input(m).unwrap()))
        .collect();
    let (slot, w) = coarse_blend(sun_direction(SUN.0, SUN.1), true).unwrap();
    let means = |g: &GlobalGrid| instance_means(&scene, g, &points, 400, &slot, &w).unwrap();
    let mut csv = String::from("windows,yaw_step,scale_step,phase_bins,count,solves,seconds,files,cache_bytes,sun_median,sun_p99,sun_worst,sky_median,sky_p99,sky_worst\n");
    let exact = run(&path, None);
    let reference = means(&exact.grid);
    let line = |name: &str, r: &Run, err: [[f64; 3]; 2], steps: (f64, f64, u32)| {
        let q = |e: [f64; 3]| format!("median {:.2e}, p99 {:.2e}, worst {:.2e}", e[0], e[1], e[2]);
        println!(
            "{name}: {} windows for {} instances, {} solves in {:.1} s; {} cache file(s), {:.1} MB; per-instance mean against exact: S_sun {}; S_sky {}",
            r.grid.windows.len(),
            scene.instances.len(),
            r.grid.solves,
            r.seconds,
            r.files,
            r.bytes as f64 / 1e6,
            q(err[0]),
            q(err[1])
        );
        let [a, b] = err;
        format!(
            "{},{},{},{},{},{},{:.3},{},{},{:.3e},{:.3e},{:.3e},{:.3e},{:.3e},{:.3e}\n",
            name.split(' ').next().unwrap_or(name),
            steps.0,
            steps.1,
            steps.2,
            r.grid.windows.len(),
            r.grid.solves,
            r.seconds,
            r.files,
            r.bytes,
            a[0],
            a[1],
            a[2],
            b[0],
            b[1],
            b[2]
        )
    };
    csv += &line("exact", &exact, [[0.0; 3]; 2], (0.0, 0.0, 0));
    let mut dots = Vec::new();
    for steps in [(15.0, 0.1, 2), (5.0, 0.05, 2), (15.0, 0.1, 1)] {
        let r = run(&path, Some(steps));
        let m = means(&r.grid);
        let mut q = [[0.0; 3]; 2];
        for (c, q) in q.iter_mut().enumerate() {
            let mut err: Vec<f64> = m
                .iter()
                .zip(&reference)
                .map(|(s, e)| (s[c] - e[c]).abs() / e[c].max(1e-6))
                .collect();
            if c == 0 && dots.is_empty() {
                dots = reference
                    .iter()
                    .zip(&err)
                    .map(|(e, r)| (e[0], *r))
                    .collect();
            }
            err.sort_by(|a, b| a.partial_cmp(b).unwrap());
            *q = [
                err[err.len() / 2],
                err[err.len() * 99 / 100],
                err[err.len() - 1],
            ];
        }
        csv += &line(&format!("shared {steps:?}"), &r, q, steps);
    }
    let ok = |b: bool| if b { "met" } else { "MISSED" };
    println!(
        "targets (exact windows, the default): <= 30 s: {:.1} s {}; <= 50 MB: {:.1} MB {}; ratios within 1 % of exact: exact by construction",
        exact.seconds,
        ok(exact.seconds <= 30.0),
        exact.bytes as f64 / 1e6,
        ok(exact.bytes <= 50_000_000),
    );
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/bench");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("grid.csv"), csv).unwrap();
    let limit = vec![(0.0, 0.01), (1.0, 0.01)];
    let svg = log_plot(
        "Shared (15 deg, 10 %, 2 phases) against exact alone windows, 2,251-tree plot",
        "exact per-instance mean S_sun",
        "relative difference, shared",
        &[
            Series {
                label: "instances",
                colour: "#1f77b4",
                points: dots,
                dots: true,
            },
            Series {
                label: "1 %",
                colour: "#d62728",
                points: limit,
                dots: false,
            },
        ],
    );
    std::fs::write(dir.join("grid.svg"), svg).unwrap();
}
