//! `forestcl bake [SCENE]`: a scene's bakes into the cache (its plant models, and the global
//! grid when the scene uses it), spread over MPI ranks under mpirun; without a scene, the
//! built-in crown into one file.

use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use forestcl::bake::{bake, plan, preview::write_preview, BakeInput};
use forestcl::config::Config;
use forestcl::kernels::runtime;
use forestcl::solve::{Backend, TimeStepping};

#[derive(Args)]
pub struct BakeArgs {
    /// Scene TOML: bake its models (and global grid) into the cache.
    scene: Option<PathBuf>,
    /// Bake cache folder for a scene (default: $FORESTCL_CACHE, else ~/.cache/forestcl).
    #[arg(long)]
    cache: Option<PathBuf>,
    /// Nodes on the longest edge (default from the config: 128).
    #[arg(long)]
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
}

pub fn run(a: BakeArgs) -> anyhow::Result<()> {
    if let Some(scene) = a.scene.clone() {
        return super::ranks::with_ranks(|comm| bake_scene(&scene, &a, comm));
    }
    let mut cfg = match &a.config {
        Some(p) => Config::load(p)?,
        None => Config::default(),
    };
    if let Some(n) = a.size {
        cfg.bake.size = n;
    }
    let settings = cfg.bake;
    settings.validate()?;
    let input = BakeInput::crown(settings.size);
    let p = plan(&settings);
    let units = p.solutions.len() * p.bands;
    let backend = if a.reference {
        Backend::Reference
    } else {
        Backend::OpenCl
    };
    let device = if a.reference {
        "plain-Rust reference".to_string()
    } else {
        runtime()?.info.name.clone()
    };
    println!(
        "baking builtin:crown at {}^3: {} solutions x {} band(s) = {units} solves on {device}",
        settings.size,
        p.solutions.len(),
        p.bands
    );
    let bar = forestcl::progress::bar(units as u64, "bake");
    let t = Instant::now();
    let mut solver = TimeStepping::new(backend);
    let names: Vec<String> = settings.bands.iter().map(|b| b.name.clone()).collect();
    let result = bake(&input, &settings, &mut solver, |s| {
        bar.inc(1);
        bar.set_message(format!(
            "B_{} {}: {} steps",
            s.solution, names[s.band], s.steps
        ));
        if !s.converged {
            bar.println(format!(
                "warning: B_{} {} hit the step cap (residual {:.2e})",
                s.solution, names[s.band], s.residual
            ));
        }
    })?;
    bar.finish_and_clear();
    let total = t.elapsed().as_secs_f64();
    result.save(&a.out)?;
    let png = a.out.with_extension("preview.png");
    write_preview(&result, &png)?;
    let stats = a.out.with_extension("stats.csv");
    let mut csv = String::from("solution,band,steps,residual,converged,seconds\n");
    for s in &result.header.stats {
        csv += &format!(
            "{},{},{},{:.3e},{},{:.4}\n",
            s.solution, names[s.band], s.steps, s.residual, s.converged, s.seconds
        );
    }
    forestcl::io::atomic::write_atomic(&stats, csv.as_bytes())?;
    let st = &result.header.stats;
    let steps: usize = st.iter().map(|s| s.steps).sum();
    let solve_s: f64 = st.iter().map(|s| s.seconds).sum();
    let unconverged = st.iter().filter(|s| !s.converged).count();
    println!(
        "{units} solves in {total:.1} s: mean {:.0} steps and {:.2} s per base solution per band, {:.1} MLUPs/s; {}",
        steps as f64 / units as f64,
        solve_s / units as f64,
        (steps * input.dims.nodes()) as f64 / solve_s / 1e6,
        if unconverged == 0 { "all converged".to_string() } else { format!("{unconverged} hit the step cap") }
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
    use forestcl::bake::cache::{cache_dir, plan_model};
    use forestcl::bake::jobs::{Job, JobRunner, LocalRunner};
    let mut scene = forestcl::scene::Scene::load(path)?;
    if let Some(n) = a.size {
        for m in &mut scene.models {
            m.bake.size = n;
        }
    }
    let cache = cache_dir(a.cache.as_deref());
    let root = comm.is_root();
    let t = Instant::now();
    let ambient = scene.config.lighting.ambient > 0.0;
    let plans: Vec<_> = scene
        .models
        .iter()
        .map(|m| plan_model(m, ambient, &cache))
        .collect::<forestcl::error::Result<_>>()?;
    let jobs: Vec<Job> = plans.iter().filter_map(|p| p.job.clone()).collect();
    let units: usize = jobs.iter().map(|j| j.units().len()).sum();
    if root {
        println!(
            "{}: {} of {} models to bake ({units} solves) on {} rank(s), cache {}",
            scene.source,
            jobs.len(),
            scene.models.len(),
            comm.size,
            cache.display()
        );
    }
    let bar = forestcl::progress::bar_on(root, units.max(1) as u64, "bake");
    let mut runner: Box<dyn JobRunner + '_> = if comm.size > 1 {
        Box::new(forestcl::dist::bake::MpiRunner::new(comm))
    } else {
        Box::new(LocalRunner::default())
    };
    let mut progress = |label: &str, done: usize, total: usize| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
        bar.set_message(label.to_string());
    };
    runner.run(&jobs, &mut progress)?;
    super::ranks::injected_failure(comm, "bake")?;
    let (global, reason) = forestcl::global::decide(&scene);
    let grid = if global {
        let inputs: Vec<_> = plans.iter().map(|p| p.input.clone()).collect();
        Some(forestcl::global::build(
            &scene,
            &inputs,
            &cache,
            runner.as_mut(),
            &mut progress,
        )?)
    } else {
        None
    };
    // Where the scene's renders will compress its bakes, compress them now, into the cache.
    let raw: usize = scene
        .models
        .iter()
        .zip(&plans)
        .map(|(m, p)| {
            let plan = forestcl::bake::plan(&m.bake);
            4 * plan.solutions.len() * plan.bands * p.input.dims.nodes()
        })
        .sum();
    let (compress, why) = forestcl::compress::budget::describe(raw, &scene.config.compression);
    let compressed = if compress {
        let f =
            forestcl::render::bakes::frame_bakes(&scene, &cache, runner.as_mut(), &mut progress)?;
        Some(f.summary)
    } else {
        None
    };
    bar.finish_and_clear();
    if root {
        for (m, p) in scene.models.iter().zip(&plans) {
            println!(
                "  {}: {} {}",
                m.name,
                if p.job.is_some() { "baked" } else { "cached" },
                p.path.display()
            );
        }
        match grid {
            Some(g) => println!(
                "  global grid: {} coarse solves run, {} instances ({reason})",
                g.solves,
                scene.instances.len()
            ),
            None => println!("  global grid: not needed ({reason})"),
        }
        match compressed {
            Some(s) => println!("  compression: {s}"),
            None => println!("  compression: {why}"),
        }
        println!("done in {:.1} s", t.elapsed().as_secs_f64());
    }
    Ok(())
}
