//! `forestcl global grid|compare`: the coarse global grid for plant-plant occlusion. `grid`
//! builds and bakes it and writes its density for inspection; `compare` renders one frame
//! without and with it, side by side (the paper's Figure 2), and prints each instance's mean
//! indirect-light ratio.

use std::path::PathBuf;

use clap::{Args, Subcommand};
use forestcl::io::npy::write_f32;
use forestcl::io::srgb::luminance;
use forestcl::pipeline::Cache;
use forestcl::render::job::{default_tiles, prepare};
use forestcl::render::layout::{CH_INDIRECT, CH_INSTANCE, SHADE_CHANNELS};
use forestcl::render::output::{stage_frame, to_png};
use forestcl::render::request::FrameRequest;
use forestcl::scene::Scene;

#[derive(Subcommand)]
pub enum GlobalCommand {
    /// Build and bake the grid; write its density (nu.npy) and a summary (grid.json).
    Grid(GridArgs),
    /// Render local-only and local+global images of one frame side by side into one PNG.
    Compare(CompareArgs),
}

#[derive(Args)]
pub struct GridArgs {
    /// Scene TOML; default: the built-in default forest.
    scene: Option<PathBuf>,
    #[arg(long)]
    out: PathBuf,
    /// Bake cache folder (default: $FORESTCL_CACHE, else ~/.cache/forestcl).
    #[arg(long)]
    cache: Option<PathBuf>,
}

#[derive(Args)]
pub struct CompareArgs {
    /// Scene TOML; default: the built-in default forest.
    scene: Option<PathBuf>,
    /// Output PNG (left: local only, right: local + global); the two EXRs and ratios.csv are
    /// written beside it.
    #[arg(short, long, default_value = "global-compare.png")]
    out: PathBuf,
    /// Sun azimuth and elevation in degrees (default: the scene's).
    #[arg(long, allow_hyphen_values = true, value_parser = super::values::pair)]
    sun: Option<(f64, f64)>,
    /// Image size (default: the scene's).
    #[arg(long, allow_hyphen_values = true, value_parser = super::values::size)]
    size: Option<(u32, u32)>,
    #[arg(long)]
    cache: Option<PathBuf>,
}

/// The scene, with the global grid on whatever its `[lighting]` says.
fn load(p: &Option<PathBuf>) -> anyhow::Result<Scene> {
    let mut s = forestcl::pipeline::load_scene(p.as_deref())?;
    s.config.lighting.global = Some(true);
    Ok(s)
}

pub fn run(c: GlobalCommand) -> anyhow::Result<()> {
    match c {
        GlobalCommand::Grid(a) => grid(a),
        GlobalCommand::Compare(a) => compare(a),
    }
}

fn grid(a: GridArgs) -> anyhow::Result<()> {
    let scene = load(&a.scene)?;
    let cache = Cache::locate(a.cache.as_deref());
    let bar = forestcl::progress::bar(19 * (1 + scene.instances.len() as u64), "global grid");
    let rt = forestcl::kernels::runtime()?;
    let mut runner = forestcl::bake::jobs::LocalRunner::new(&rt);
    let inputs = scene
        .models
        .iter()
        .map(forestcl::pipeline::plain::model_input)
        .collect::<forestcl::error::Result<Vec<_>>>()?;
    let g = forestcl::pipeline::coarse::build(
        &scene,
        &inputs,
        &forestcl::pipeline::Reach::All.coarse(&scene),
        &cache,
        &mut runner,
        &mut |_, done, total| {
            bar.set_length(total as u64);
            bar.set_position(done as u64);
        },
    )?;
    bar.finish_and_clear();
    super::warn_solves(&[], &forestcl::pipeline::grid_unconverged(&g));
    let d = g.grid.dims;
    write_f32(&a.out.join("nu.npy"), &d.as_array(), &g.nu)?;
    let summary = serde_json::json!({
        "scene": scene.source,
        "dims": d.as_array(),
        "cell_m": g.grid.cell,
        "origin_m": g.grid.origin.to_array(),
        "instances": scene.instances.len(),
        "alone_windows": g.windows.len(),
        "seconds": g.seconds,
        "coarse_solves_run": g.solves,
        "world_steps": g.world.header.stats.iter().map(|s| s.steps).collect::<Vec<_>>(),
    });
    forestcl::io::atomic::write_atomic(
        &a.out.join("grid.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    println!(
        "global grid of {}: {}x{}x{} cells of {:.2} m; {} coarse solves run in {:.1} s ({} instances, {} alone windows); wrote {}",
        scene.source,
        d.nx,
        d.ny,
        d.nz,
        g.grid.cell,
        g.solves,
        g.seconds,
        scene.instances.len(),
        g.windows.len(),
        a.out.join("nu.npy").display()
    );
    Ok(())
}

fn compare(a: CompareArgs) -> anyhow::Result<()> {
    let scene = load(&a.scene)?;
    let spec = FrameRequest {
        size: a.size,
        sun: a.sun,
        ..Default::default()
    }
    .resolve(&scene)?;
    let cache = Cache::locate(a.cache.as_deref());
    let bar = forestcl::progress::bar(1, "bake");
    let rt = forestcl::kernels::runtime()?;
    let prep = prepare(&rt, scene, &cache.dir, |m, done, total| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
        bar.set_message(m.to_string());
    });
    bar.finish_and_clear();
    let mut prep = prep?;
    super::warn_unconverged(prep.baked());
    anyhow::ensure!(
        prep.global().is_some(),
        "the global grid was not built: {}",
        prep.global_decision()
    );
    let list = default_tiles(spec.width, spec.height);
    prep.set_global_enabled(false);
    let (local, _) = prep.render(&spec, &list, |_| {})?;
    prep.set_global_enabled(true);
    let (global, _) = prep.render(&spec, &list, |_| {})?;
    let (l, g) = (to_png(&local), to_png(&global));
    let mut pair = image::RgbImage::new(2 * spec.width + 8, spec.height);
    image::imageops::replace(&mut pair, &l, 0, 0);
    image::imageops::replace(&mut pair, &g, (spec.width + 8) as i64, 0);
    // The pair, both EXRs and the ratios are committed together.
    let mut files = forestcl::io::atomic::Outputs::default();
    files.stage(&a.out, &forestcl::io::png::encode(&a.out, &pair)?)?;
    for (name, px) in [("local.exr", &local), ("global.exr", &global)] {
        let path = a.out.with_extension(name);
        let layers = [forestcl::config::Layer::Indirect];
        stage_frame(&mut files, &path, px, &layers, &[], false)?;
    }
    // Mean indirect light (luminance) per instance, over the pixels showing it.
    let n = prep.scene().instances.len();
    let (mut sl, mut sg, mut count) = (vec![0.0f64; n], vec![0.0f64; n], vec![0usize; n]);
    let lum = |p: &[f32]| luminance(&p[CH_INDIRECT..CH_INDIRECT + 3]);
    for (p, q) in local
        .data
        .chunks(SHADE_CHANNELS)
        .zip(global.data.chunks(SHADE_CHANNELS))
    {
        let id = p[CH_INSTANCE] as usize;
        if id > 0 && q[CH_INSTANCE] as usize == id {
            sl[id - 1] += lum(p);
            sg[id - 1] += lum(q);
            count[id - 1] += 1;
        }
    }
    let mut csv = String::from("instance,origin,pixels,indirect_local,indirect_global,ratio\n");
    println!("mean indirect light, global / local, per instance in view:");
    for k in (0..n).filter(|&k| count[k] > 0) {
        let r = sg[k] / sl[k].max(1e-12);
        let origin = &prep.scene().instances[k].origin;
        println!("  {origin}: {r:.3} over {} px", count[k]);
        csv += &format!(
            "{k},\"{origin}\",{},{:.6},{:.6},{r:.4}\n",
            count[k],
            sl[k] / count[k] as f64,
            sg[k] / count[k] as f64
        );
    }
    files.stage(&a.out.with_extension("ratios.csv"), csv.as_bytes())?;
    files.commit()?;
    println!("wrote {} (left: local only, right: local + global), its .local.exr, .global.exr and .ratios.csv", a.out.display());
    Ok(())
}
