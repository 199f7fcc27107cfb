//! `forestcl eval [SCENE] -o DIR`: the relit image's error against the reference path tracer,
//! against bake and frame time, over a grid of configurations (report::eval); CSV, SVG with
//! the Pareto front, and a Markdown summary.

use std::path::PathBuf;

use clap::Args;
use forestcl::report::eval::write::bands;
use forestcl::report::eval::{default_grid, evaluate, opt3, steps, write, EvalPlan, Light};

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
    /// The lights judged, each on its own: sun (the sun alone at every elevation), sky (the
    /// sky alone), sun+sky (both, as the scene mixes them).
    #[arg(long, value_delimiter = ',', value_parser = light, default_value = "sun,sky,sun+sky")]
    lights: Vec<Light>,
    /// Skip the first configuration's twin without the ground (the ground's part of the
    /// light, and the plant alone).
    #[arg(long)]
    no_ground_part: bool,
}

fn light(s: &str) -> Result<Light, String> {
    Light::parse(s).ok_or_else(|| format!("unknown light {s:?}: sun, sky or sun+sky"))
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
        lights: a.lights.clone(),
        ground_part: !a.no_ground_part,
    };
    let cases = plan.cases(&scene);
    println!(
        "{}: {} configurations x {} cases ({}) against a {}-spp reference at {}x{}",
        scene.headline(),
        grid.len(),
        cases.len(),
        cases
            .iter()
            .map(|c| c.label())
            .collect::<Vec<_>>()
            .join("; "),
        plan.spp,
        plan.width,
        plan.height
    );
    let bar = forestcl::progress::bar(steps(&scene, &grid, &plan) as u64, "eval");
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
        "{:<28} {:<8} {:>5} {:>7} {:>7} {:>28} {:>7} {:>15} {:>28} {:>7}",
        "config",
        "light",
        "el",
        "bake s",
        "frame s",
        "indirect ratio (R / G / B)",
        "ind 8x8",
        "lit / shaded",
        "ground near plants",
        "beauty"
    );
    for r in &rows {
        println!(
            "{:<28} {:<8} {:>5} {:>7.1} {:>7.3} {:>28} {:>7.3} {:>15} {:>28} {:>7.3}",
            r.config,
            r.case.light.label(),
            r.case.elevation,
            r.bake_s,
            r.frame_s,
            bands(&r.m.indirect),
            r.m.indirect_rmse_8x8,
            format!("{} / {}", opt3(r.m.lit.ratio()), opt3(r.m.shaded.ratio())),
            bands(&r.m.ground_near),
            r.m.beauty_rmse
        );
    }
    for n in &noise {
        println!(
            "{:<28} {:<8} {:>5} {:>7} {:>7} {:>28} {:>7.3} {:>15} {:>28} {:>7.3}",
            "reference noise",
            n.case.light.label(),
            n.case.elevation,
            "",
            "",
            bands(&n.m.indirect),
            n.m.indirect_rmse_8x8,
            "",
            bands(&n.m.ground_near),
            n.m.beauty_rmse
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
