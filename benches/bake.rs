//! The catalpa's whole bake (scenes/single.toml's model at lattice 128: 19 base solutions x 3
//! bands, leaf and bark) with each steady solver, in one run, beside the machine's roofline:
//! seconds, passes or steps, and each unit's error against a reference converged about 1000 x
//! tighter (the sweep's: it holds the f64 fixed point to 2e-7, tests/sweep.rs), over the
//! sampled nodes (matter grown by one node) as max-norm relative to the field's maximum.
//!
//! Run: `cargo bench --bench bake` (about 5 minutes; `-- --quick` skips the reference and the
//! errors). Writes target/bench/bake.csv and bake.svg (error against seconds per unit).

mod common;

use std::time::Instant;

use forestcl::bake::{bake, Bake};
use forestcl::config::{Method, SolverSettings};
use forestcl::io::svg::{log_plot, Series};
use forestcl::solve::steady::relative_error_in;
use forestcl::solve::ConfiguredSolver;

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let scene = forestcl::scene::Scene::load(&root.join("scenes/single.toml")).unwrap();
    let model = &scene.models[0];
    let input = forestcl::pipeline::plain::model_input(model).unwrap();
    let gbs = common::stream_triad();
    let rt = common::runtime();
    let d = input.dims;
    println!(
        "device: {}; roofline: triad {gbs:.1} GB/s; model {} on {}x{}x{} nodes{}",
        rt.info.name,
        model.name,
        d.nx,
        d.ny,
        d.nz,
        if input.wood_share.is_some() {
            " (leaf and bark)"
        } else {
            ""
        }
    );
    let region = forestcl::solve::Problem::new(
        d,
        input.nu.clone(),
        forestcl::lattice::omega::Omega::new(
            forestcl::lattice::omega::Medium::new(0.3, 0.7, 0.0).unwrap(),
            model.bake.solver.transport,
            1.0,
        )
        .unwrap(),
        forestcl::lattice::grid::Boundary::base(0),
        vec![0.0; forestcl::lattice::d3q19::Q * d.nodes()],
    )
    .sampled_region();
    let run = |solver: SolverSettings| -> (Bake, f64) {
        let mut s = model.bake.clone();
        s.solver = solver;
        let mut sv = ConfiguredSolver::new(common::opencl());
        let t = Instant::now();
        let b = bake(&input, &s, &mut sv, |_| {}).unwrap();
        (b, t.elapsed().as_secs_f64())
    };
    // Warm-up: kernels are compiled at first launch.
    let mut tiny = model.bake.solver.clone();
    tiny.max_passes = 1;
    tiny.max_steps = 1;
    for m in [Method::TimeStepping, Method::Sweep] {
        let mut s = model.bake.clone();
        s.solver = SolverSettings {
            method: m,
            ..tiny.clone()
        };
        let p = forestcl::bake::unit_problem(&input, &s, forestcl::bake::Unit { j: 6, band: 0 })
            .unwrap();
        let mut sv = ConfiguredSolver::new(common::opencl());
        forestcl::solve::SteadySolver::solve(&mut sv, &p, &s.solver, None).unwrap();
    }
    let mut csv = String::from("method,what,value,unit\n");
    csv += &format!("roofline,triad,{gbs:.2},GB/s\n");
    let mut bakes = Vec::new();
    for m in [Method::TimeStepping, Method::Sweep] {
        let (b, secs) = run(SolverSettings {
            method: m,
            ..model.bake.solver.clone()
        });
        let work: usize = b.header.stats.iter().map(|s| s.steps).sum();
        let units = b.header.stats.len();
        let unit = m.unit();
        println!(
            "{:>14}: {units} solves in {secs:.1} s ({:.2} s a solve), mean {:.1} {unit}",
            m.name(),
            secs / units as f64,
            work as f64 / units as f64
        );
        csv += &format!(
            "{},bake,{secs:.2},s\n{},{unit} per solve,{:.2},count\n",
            m.name(),
            m.name(),
            work as f64 / units as f64
        );
        bakes.push((m, b, secs));
    }
    let (ts, sw) = (&bakes[0], &bakes[1]);
    let ratio = |b: &Bake| b.header.stats.iter().map(|s| s.steps).sum::<usize>() as f64;
    println!(
        "sweep / time stepping: {:.2} x the time, {:.1} x fewer passes than steps; target 20 s",
        sw.2 / ts.2,
        ratio(&ts.1) / ratio(&sw.1)
    );
    csv += &format!(
        "ratio,sweep time / time-stepping time,{:.3},ratio\nratio,steps / passes,{:.2},ratio\n",
        sw.2 / ts.2,
        ratio(&ts.1) / ratio(&sw.1)
    );
    csv += &pass_breakdown(&input, model);
    if quick {
        write(&csv, None);
        return;
    }
    let (reference, _) = run(SolverSettings {
        method: Method::Sweep,
        sweep_tolerance: 5e-7,
        ..model.bake.solver.clone()
    });
    let mut series = Vec::new();
    for (m, b, _) in &bakes {
        let mut worst: f64 = 0.0;
        let mut points = Vec::new();
        for st in &b.header.stats {
            let (f, r) = (
                b.field(st.solution, st.band).unwrap(),
                reference.field(st.solution, st.band).unwrap(),
            );
            let e = relative_error_in(f, r, region.as_deref());
            worst = worst.max(e);
            points.push((st.seconds, e));
            csv += &format!(
                "{},error B_{} band {} ({} {:.3} s),{e:.3e},relative\n",
                m.name(),
                st.solution,
                st.band,
                st.steps,
                st.seconds
            );
        }
        println!(
            "{:>14}: largest unit error against the reference {worst:.2e} (target <= 1e-3)",
            m.name()
        );
        csv += &format!("{},largest unit error,{worst:.3e},relative\n", m.name());
        series.push((m.name(), points));
    }
    write(&csv, Some(series));
}

/// Where a sweep pass spends its time: B_6 in the second band, each launch timed with the
/// queue drained after it, the median of five passes per launch kind.
fn pass_breakdown(
    input: &forestcl::bake::BakeInput,
    model: &forestcl::scene::SceneModel,
) -> String {
    use forestcl::lattice::d3q19::C;
    use forestcl::solve::sweep::opencl::{ClSweeper, LineKernels};
    use forestcl::solve::sweep::Sweeper;
    let p =
        forestcl::bake::unit_problem(input, &model.bake, forestcl::bake::Unit { j: 6, band: 1 })
            .unwrap();
    let mut sw = ClSweeper::new(&common::runtime(), &p).unwrap();
    sw.pass().unwrap();
    let planes = sw.kernels() == LineKernels::Planes;
    let kinds = match planes {
        true => ["source", "planes", "x lanes", "ground", "pass"],
        false => ["source", "rows", "gathered", "ground", "pass"],
    };
    let mut samples: Vec<Vec<f64>> = vec![Vec::new(); kinds.len()];
    for _ in 0..5 {
        let mut sums = [0.0f64; 5];
        for ((what, i), secs) in sw.timed_pass().unwrap() {
            let k = match what {
                "sweep" if planes && sw.kernels().by_planes(i) => 1,
                "sweep" if !planes && C[i][0] == 0 => 1,
                "sweep" => 2,
                "ground" => 3,
                _ => 0,
            };
            sums[k] += secs;
            sums[4] += secs;
        }
        for (s, v) in samples.iter_mut().zip(sums) {
            s.push(v);
        }
    }
    let mut csv = String::new();
    print!("sweep pass on this lattice (median of 5, ms):");
    for (kind, s) in kinds.iter().zip(samples) {
        let ms = common::median(s) * 1e3;
        print!(" {kind} {ms:.1}");
        csv += &format!("sweep pass,{kind},{ms:.2},ms\n");
    }
    match planes {
        true => println!(" (planes: the 16 directions along y or z; x lanes: +-x)"),
        false => {
            println!(" (rows: the 8 directions without an x component; gathered: the other 10)")
        }
    }
    csv
}

/// Per solver: its name and (seconds, error) per unit.
type Errors<'a> = Vec<(&'a str, Vec<(f64, f64)>)>;

fn write(csv: &str, series: Option<Errors>) {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("target/bench");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("bake.csv"), csv).unwrap();
    if let Some(series) = series {
        let colours = ["#c0392b", "#2471a3"];
        let s: Vec<Series> = series
            .iter()
            .zip(colours)
            .map(|((label, points), colour)| Series {
                label,
                colour,
                points: points.clone(),
                dots: true,
            })
            .collect();
        let svg = log_plot(
            "catalpa bake at 128: each unit's error against seconds",
            "seconds per solve",
            "error, relative max-norm (sampled nodes)",
            &s,
        );
        std::fs::write(dir.join("bake.svg"), svg).unwrap();
    }
    println!("wrote {}", dir.join("bake.csv").display());
}
