//! `forestcl scene check [FILE]`: loads a scene (the built-in default without a file) and
//! prints its models, instances, lattice memory and warnings.

use std::path::PathBuf;

use clap::{Args, Subcommand};
use forestcl::report::scene_check::summarize;

#[derive(Subcommand)]
pub enum SceneCommand {
    /// Check a scene file and summarise it.
    Check(CheckArgs),
}

#[derive(Args)]
pub struct CheckArgs {
    /// Scene TOML; default: the built-in default scene.
    file: Option<PathBuf>,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
}

pub fn run(c: SceneCommand) -> anyhow::Result<()> {
    let SceneCommand::Check(a) = c;
    let t = std::time::Instant::now();
    let scene = forestcl::pipeline::load_scene(a.file.as_deref())?;
    let load_s = t.elapsed().as_secs_f64();
    let s = summarize(&scene)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&s)?);
        return Ok(());
    }
    let mb = |b: u64| b as f64 / 1e6;
    println!("scene: {} (loaded in {load_s:.2} s)", s.source);
    println!("models ({}):", s.models.len());
    println!(
        "  {:<14} {:<22} {:>10} {:>10} {:>8} {:>13} {:>8} {:>6} {:>10} {:>10}",
        "name",
        "source",
        "triangles",
        "leaf",
        "height",
        "lattice",
        "cell",
        "uses",
        "bake MB",
        "solve MB"
    );
    for m in &s.models {
        println!(
            "  {:<14} {:<22} {:>10} {:>10} {:>6.1} m {:<14} {:>13} {:>6.3} m {:>6} {:>10.1} {:>10.1}",
            m.name,
            m.source,
            m.triangles,
            m.leaf_triangles,
            m.height_m,
            m.optics,
            format!("{}x{}x{}", m.lattice[0], m.lattice[1], m.lattice[2]),
            m.cell_m,
            m.instances,
            mb(m.bake_bytes),
            mb(m.solve_bytes)
        );
    }
    let bake: u64 = s.models.iter().map(|m| m.bake_bytes).sum();
    let solve = s.models.iter().map(|m| m.solve_bytes).max().unwrap_or(0);
    println!("instances: {}", s.instances);
    println!(
        "instanced triangles: {} ({:.2} M)",
        s.instanced_triangles,
        s.instanced_triangles as f64 / 1e6
    );
    println!(
        "lattice memory: {:.1} MB of bakes in all (uncompressed); one solve at a time needs at most {:.1} MB on the device",
        mb(bake),
        mb(solve)
    );
    let (lo, hi) = (s.bounds_min, s.bounds_max);
    println!(
        "world bounds: [{:.1}, {:.1}, {:.1}] .. [{:.1}, {:.1}, {:.1}] m",
        lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]
    );
    let sun = &scene.config.sun;
    println!(
        "sun: azimuth {:.1}, elevation {:.1} degrees ({})",
        sun.azimuth,
        sun.elevation,
        if s.sun_above_horizon {
            "above the horizon"
        } else {
            "below the horizon"
        }
    );
    println!(
        "global grid: {} ({})",
        if s.global_grid { "used" } else { "left out" },
        s.global_reason
    );
    if let Some(g) = &s.global_cost {
        println!(
            "  predicted: {}x{}x{} cells of {:.2} m; {} coarse problems (the forest and {} alone windows for {} instances), {} solves (of {}: the solutions the [sun] and [animation] path select, and B_0) over {:.1} M nodes; about {:.0} s on a 2-core CPU, {} of cache",
            g.cells[0],
            g.cells[1],
            g.cells[2],
            g.cell_m,
            g.problems,
            g.problems - 1,
            g.instances,
            g.solves,
            g.solves_all,
            g.nodes as f64 / 1e6,
            g.seconds,
            forestcl::budget::gb(g.cache_bytes as f64)
        );
    }
    if let Some(g) = &s.global_render_cost {
        println!(
            "  a render of the [sun] alone: {} solves, about {:.0} s, {} of cache",
            g.solves,
            g.seconds,
            forestcl::budget::gb(g.cache_bytes as f64)
        );
    }
    println!(
        "bake plan (the base solutions the scene's [sun] and [animation] path reach; render bakes only its own sun's): {} of {} solves, {:.0} % left out",
        s.solves,
        s.solves_all,
        100.0 * (1.0 - s.solves as f64 / s.solves_all.max(1) as f64)
    );
    for m in &s.models {
        let p = &m.plan;
        println!(
            "  {}: {} of {} solves ({} band(s)), about {:.0} s of {:.0} s, {:.1} of {:.1} MB; kept {}",
            m.name,
            p.solves,
            p.solves_all,
            p.bands,
            p.seconds,
            p.seconds_all,
            mb(p.bytes),
            mb(p.bytes_all),
            p.kept_list()
        );
        if !p.left_out.is_empty() {
            println!("      left out: {}", p.left_out_list());
        }
    }
    if let (true, Some(g)) = (s.global_grid, &s.global_cost) {
        println!(
            "  global grid: {} of {} coarse solves (each problem: B_0 and the world-frame solutions the suns select; render bakes its own sun's)",
            g.solves, g.solves_all
        );
    }
    println!("compression: {}", s.compression_reason);
    println!(
        "memory: largest single allocation {} of a {} budget (${})",
        forestcl::budget::gb(s.memory_largest as f64),
        forestcl::budget::gb(s.memory_budget as f64),
        forestcl::budget::ENV
    );
    if s.warnings.is_empty() {
        println!("no warnings");
    } else {
        println!("warnings ({}):", s.warnings.len());
        for w in &s.warnings {
            println!("  - {w}");
        }
    }
    Ok(())
}
