//! `forestcl bake [SCENE]`: a scene's bakes into the cache (its plant models, and the global
//! grid when the scene uses it), spread over MPI ranks under mpirun; without a scene, the
//! built-in crown into one file.

use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use forestcl::bake::{bake, plan, preview::stage_preview, BakeInput};
use forestcl::config::{BakeSettings, Method};
use forestcl::pipeline::{scene_bakes, Cache, Reach};
use forestcl::solve::{Backend, ConfiguredSolver};

#[derive(Args)]
pub struct BakeArgs {
    /// Scene TOML: bake its models (and global grid) into the cache.
    scene: Option<PathBuf>,
    /// Bake cache folder for a scene (default: $FORESTCL_CACHE, else ~/.cache/forestcl).
    #[arg(long)]
    cache: Option<PathBuf>,
    /// Nodes on the longest edge (default from the config: 128).
    #[arg(long, value_parser = super::values::count::<usize>)]
    size: Option<usize>,
    /// A TOML file with `[bake]` settings (see README).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Output bake file; a PNG preview and a CSV of solve statistics are written beside it.
    #[arg(short, long, default_value = "out/crown.bake")]
    out: PathBuf,
    /// Run the plain-Rust reference instead of the OpenCL kernel (slow; for checking).
    #[arg(long)]
    reference: bool,
    /// How steady states are found (overrides `[bake.solver] method`).
    #[arg(long, value_enum)]
    method: Option<Method>,
    /// Instead of baking: error against run time of both solvers on the built-in crown's
    /// B_0, B_6 (straight down) and B_13 (an oblique downward edge) in its most scattering
    /// band, each against one tightly converged reference (CSV, SVG beside it).
    #[arg(long, conflicts_with = "scene")]
    report: Option<PathBuf>,
}

pub fn run(a: BakeArgs) -> anyhow::Result<()> {
    if let Some(scene) = a.scene.clone() {
        return super::ranks::with_ranks(|comm| bake_scene(&scene, &a, comm));
    }
    let mut settings = BakeSettings::requested(a.config.as_deref(), a.size)?;
    if let Some(m) = a.method {
        settings.solver.method = m;
    }
    let input = BakeInput::crown(settings.size);
    if let Some(csv) = &a.report {
        return report(&input, &settings, csv);
    }
    let p = plan(&settings);
    let units = p.fields();
    let backend = if a.reference {
        Backend::Reference
    } else {
        Backend::OpenCl(forestcl::kernels::runtime()?)
    };
    let device = match &backend {
        Backend::OpenCl(rt) => rt.info.name.clone(),
        Backend::Reference => "plain-Rust reference".to_string(),
    };
    println!(
        "baking builtin:crown at {}^3: {} solutions x {} band(s) = {units} solves on {device}",
        settings.size,
        p.solutions.len(),
        p.bands
    );
    let bar = forestcl::progress::bar(units as u64, "bake");
    let t = Instant::now();
    let mut solver = ConfiguredSolver::new(backend);
    let names: Vec<String> = settings.bands.iter().map(|b| b.name.clone()).collect();
    let result = bake(&input, &settings, &mut solver, |s| {
        bar.inc(1);
        bar.set_message(format!(
            "B_{} {}: {} steps",
            s.solution, names[s.band], s.steps
        ));
        if !s.converged {
            bar.println(format!(
                "warning: B_{} {} did not converge (residual {:.2e})",
                s.solution, names[s.band], s.residual
            ));
        }
    })?;
    bar.finish_and_clear();
    let total = t.elapsed().as_secs_f64();
    // The bake, its preview and its statistics are committed together.
    let mut out = forestcl::io::atomic::Outputs::default();
    result.stage(&mut out, &a.out)?;
    let png = a.out.with_extension("preview.png");
    stage_preview(&mut out, &result, &png)?;
    let stats = a.out.with_extension("stats.csv");
    let mut csv = String::from("solution,band,steps,residual,converged,seconds\n");
    for s in &result.header.stats {
        csv += &format!(
            "{},{},{},{:.3e},{},{:.4}\n",
            s.solution, names[s.band], s.steps, s.residual, s.converged, s.seconds
        );
    }
    out.stage(&stats, csv.as_bytes())?;
    out.commit()?;
    let st = &result.header.stats;
    let steps: usize = st.iter().map(|s| s.steps).sum();
    let solve_s: f64 = st.iter().map(|s| s.seconds).sum();
    let unconverged = st.iter().filter(|s| !s.converged).count();
    println!(
        "{units} solves in {total:.1} s ({}): mean {:.1} {} and {:.2} s per base solution per band, {:.1} MLUPs/s; {}",
        settings.solver.method.name(),
        steps as f64 / units as f64,
        settings.solver.method.unit(),
        solve_s / units as f64,
        (steps * input.dims.nodes()) as f64 / solve_s / 1e6,
        if unconverged == 0 { "all converged".to_string() } else { format!("{unconverged} did not converge") }
    );
    println!(
        "wrote {} ({:.1} MB), {}, {}",
        a.out.display(),
        std::fs::metadata(&a.out).map(|m| m.len()).unwrap_or(0) as f64 / 1e6,
        png.display(),
        stats.display()
    );
    Ok(())
}

fn bake_scene(
    path: &std::path::Path,
    a: &BakeArgs,
    comm: &forestcl::dist::Comm,
) -> anyhow::Result<()> {
    let mut scene = forestcl::pipeline::load_scene(Some(path))?;
    for m in &mut scene.models {
        if let Some(n) = a.size {
            m.bake.size = n;
        }
        if let Some(method) = a.method {
            m.bake.solver.method = method;
        }
    }
    let cache = Cache::locate(a.cache.as_deref());
    let root = comm.is_root();
    let t = Instant::now();
    if root {
        println!(
            "{}; baking what the cache lacks on {} rank(s), cache {}",
            scene.headline(),
            comm.size,
            cache.dir.display()
        );
    }
    let bar = forestcl::progress::bar_on(root, 1, "bake");
    let mut progress = |label: &str, done: usize, total: usize| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
        bar.set_message(label.to_string());
    };
    let rt = forestcl::kernels::runtime()?;
    let mut runner = forestcl::dist::bake::runner(comm, &rt);
    // Everything the scene's [sun] and [animation] path can select.
    let baked = scene_bakes(
        &scene,
        &Reach::Scene,
        &cache,
        runner.as_mut(),
        &mut progress,
    )?;
    super::ranks::injected_failure(comm, "bake")?;
    bar.finish_and_clear();
    if root {
        for (m, b) in scene.models.iter().zip(&baked.bakes) {
            if let Some(b) = b {
                let how = if b.baked { "baked" } else { "cached" };
                println!("  {}: {how} {}", m.name, b.path.display());
            }
        }
        match &baked.global {
            Some(g) => println!(
                "  global grid: {} coarse solves run, {} instances ({})",
                g.solves,
                scene.instances.len(),
                baked.global_decision
            ),
            None => println!("  global grid: not needed ({})", baked.global_decision),
        }
        println!(
            "  compression: {}",
            super::compression_line(baked.compression.as_ref())
        );
        super::warn_unconverged(&baked);
        println!("done in {:.1} s", t.elapsed().as_secs_f64());
    }
    Ok(())
}

/// `bake --report`: both solvers on three units of the crown's bake.
fn report(input: &BakeInput, settings: &BakeSettings, csv: &std::path::Path) -> anyhow::Result<()> {
    use forestcl::report::convergence as conv;
    let rt = forestcl::kernels::runtime()?;
    // The band that scatters most converges slowest.
    let band = (0..settings.bands.len())
        .max_by(|&a, &b| {
            let s = |k: usize| settings.bands[k].medium().map(|m| m.sigma_s).unwrap_or(0.0);
            s(a).total_cmp(&s(b))
        })
        .unwrap_or(0);
    let name = &settings.bands[band].name;
    let mut traces = Vec::new();
    for j in [0, 6, 13] {
        let unit = forestcl::bake::Unit { j, band };
        let problem = forestcl::bake::unit_problem(input, settings, unit)?;
        let t = conv::trace(&problem, &settings.solver, Backend::OpenCl(rt.clone()))?;
        let label = format!("B_{j} {name}");
        println!("{label}:");
        super::lattice::print_traces(csv, &t);
        traces.push((label, t));
    }
    let cases: Vec<(String, &conv::Traces)> = traces.iter().map(|(l, t)| (l.clone(), t)).collect();
    let title = format!("builtin:crown {}^3: error against run time", settings.size);
    conv::write(csv, &cases, &title)?;
    Ok(())
}
