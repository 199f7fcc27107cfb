//! `forestcl eval [SCENE] -o DIR`: the relit image's error against the reference path tracer,
//! against bake and frame time, over a grid of configurations (report::eval); CSV, SVG with
//! the Pareto front, and a Markdown summary.

use std::path::PathBuf;

use clap::Args;
use forestcl::report::eval::{default_grid, evaluate, opt3, write, EvalPlan};

#[derive(Args)]
pub struct EvalArgs {
    /// Scene TOML; default: the built-in default forest.
    scene: Option<PathBuf>,
    /// Output folder: eval.csv, instances.csv, eval.svg, eval.md, the references and the
    /// bake cache of the configurations.
    #[arg(short, long, default_value = "eval")]
    out: PathBuf,
    /// Image size of references and renders.
    #[arg(long, allow_hyphen_values = true, value_parser = super::values::size, default_value = "240x136")]
    size: (u32, u32),
    /// Sun elevations, degrees.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "20,50,80",
        allow_negative_numbers = true
    )]
    elevations: Vec<f64>,
    /// Reference paths per pixel.
    #[arg(long, value_parser = super::values::count::<u32>, default_value_t = 64)]
    spp: u32,
    /// Reference bounces.
    #[arg(long, value_parser = super::values::count::<u32>, default_value_t = 12)]
    max_depth: u32,
    /// Frames per timing (median).
    #[arg(long, value_parser = super::values::count::<usize>, default_value_t = 3)]
    repeat: usize,
    /// Only these configurations of the grid (labels, comma-separated; default all).
    #[arg(long, value_delimiter = ',')]
    only: Option<Vec<String>>,
}

pub fn run(a: EvalArgs) -> anyhow::Result<()> {
    let scene = forestcl::pipeline::load_scene(a.scene.as_deref())?;
    for &el in &a.elevations {
        anyhow::ensure!(
            el.is_finite() && el > 0.0 && el <= 90.0,
            "invalid --elevations {el}: the sun must be above the horizon (0, 90]"
        );
    }
    anyhow::ensure!(a.spp >= 2, "invalid --spp {}: at least 2", a.spp);
    anyhow::ensure!(
        (1..=64).contains(&a.max_depth),
        "invalid --max-depth {}: 1 to 64",
        a.max_depth
    );
    forestcl::render::request::FrameRequest {
        size: Some(a.size),
        ..Default::default()
    }
    .resolve(&scene)?;
    let mut grid = default_grid(&scene);
    if let Some(only) = &a.only {
        let labels: Vec<String> = grid.iter().map(|c| c.label.clone()).collect();
        for o in only {
            anyhow::ensure!(
                labels.contains(o),
                "unknown configuration {o:?}: the grid has {}",
                labels.join(", ")
            );
        }
        grid.retain(|c| only.contains(&c.label));
    }
    let plan = EvalPlan {
        width: a.size.0,
        height: a.size.1,
        elevations: a.elevations.clone(),
        spp: a.spp,
        max_depth: a.max_depth,
        repeat: a.repeat.max(1),
    };
    println!(
        "{}: {} configurations x {} sun elevations against a {}-spp reference at {}x{}",
        scene.headline(),
        grid.len(),
        plan.elevations.len(),
        plan.spp,
        plan.width,
        plan.height
    );
    // References: two seeds at 1 ray per pixel, one for each other rays-per-pixel count.
    let mut rpps: Vec<u32> = grid.iter().map(|c| c.spp).filter(|&s| s != 1).collect();
    rpps.sort();
    rpps.dedup();
    let refs = (2 + rpps.len()) * plan.elevations.len();
    let steps = (refs + grid.len() * (1 + plan.elevations.len())) as u64;
    let bar = forestcl::progress::bar(steps, "eval");
    let title = format!("Error against run time: {}", scene.source);
    let rt = forestcl::kernels::runtime()?;
    let (rows, noise) = evaluate(&rt, scene, &grid, &plan, &a.out, &mut |what| {
        bar.inc(1);
        bar.set_message(what.to_string());
        if !std::io::IsTerminal::is_terminal(&std::io::stderr()) {
            eprintln!("eval: {what}");
        }
    })?;
    bar.finish_and_clear();
    let csv = write(&a.out, &title, &rows, &noise, &plan)?;
    println!(
        "{:<20} {:>6} {:>8} {:>8} {:>8} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9}",
        "config",
        "sun el",
        "bake s",
        "frame s",
        "direct",
        "ind ratio",
        "leaf",
        "bark",
        "lit",
        "shaded",
        "ind 8x8",
        "beauty",
        "bty 8x8"
    );
    for r in &rows {
        println!(
            "{:<20} {:>6} {:>8.1} {:>8.3} {:>8.3} {:>9.3} {:>9} {:>9} {:>9} {:>9} {:>9.3} {:>9.3} {:>9.3}",
            r.config,
            r.elevation,
            r.bake_s,
            r.frame_s,
            r.m.direct_ratio,
            r.m.indirect_ratio,
            opt3(r.m.leaf_indirect_ratio),
            opt3(r.m.bark_indirect_ratio),
            opt3(r.m.lit_indirect_ratio),
            opt3(r.m.shaded_indirect_ratio),
            r.m.indirect_rmse_8x8,
            r.m.beauty_rmse,
            r.m.beauty_rmse_8x8
        );
    }
    for (el, n) in &noise {
        println!(
            "{:<20} {:>6} {:>8} {:>8} {:>8.3} {:>9.3} {:>9} {:>9} {:>9} {:>9} {:>9.3} {:>9.3} {:>9.3}",
            "reference noise",
            el,
            "",
            "",
            n.direct_ratio,
            n.indirect_ratio,
            opt3(n.leaf_indirect_ratio),
            opt3(n.bark_indirect_ratio),
            opt3(n.lit_indirect_ratio),
            opt3(n.shaded_indirect_ratio),
            n.indirect_rmse_8x8,
            n.beauty_rmse,
            n.beauty_rmse_8x8
        );
    }
    println!(
        "wrote {}, {}, {}, {}",
        csv.display(),
        a.out.join("instances.csv").display(),
        a.out.join("eval.svg").display(),
        a.out.join("eval.md").display()
    );
    Ok(())
}
