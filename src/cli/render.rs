//! `forestcl render [SCENE] [--sun AZ,EL] [--size WxH] [--spp 1|4] [-o out.exr]`: bakes what
//! is missing (cached), renders the frame and writes the EXR and an sRGB PNG beside it.

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Args;
use forestcl::config::Layer;
use forestcl::dist::tiles::{render_frame, Schedule};
use forestcl::dist::Comm;
use forestcl::pipeline::Cache;
use forestcl::pipeline::Reach;
use forestcl::render::job::{tiles, FrameSpec};
use forestcl::render::output::write_frame;
use forestcl::render::request::FrameRequest;
use forestcl::scene::Scene;

#[derive(Args)]
pub struct RenderArgs {
    /// Scene TOML; default: the built-in default forest.
    pub scene: Option<PathBuf>,
    /// Sun azimuth and elevation in degrees, e.g. 135,40 (default: the scene's [sun]).
    #[arg(long, allow_hyphen_values = true, value_parser = super::values::pair)]
    pub sun: Option<(f64, f64)>,
    /// Image size, e.g. 960x540 (default: the scene's [output] size).
    #[arg(long, allow_hyphen_values = true, value_parser = super::values::size)]
    pub size: Option<(u32, u32)>,
    /// Samples per pixel: 1 or 4 (stratified).
    #[arg(long, value_parser = super::values::count::<u32>)]
    pub spp: Option<u32>,
    /// Output EXR; a PNG preview is written beside it (default: the scene's [output] path).
    #[arg(short, long)]
    pub out: Option<PathBuf>,
    /// The scene's view NAME (`[views.NAME]`) instead of its [camera].
    #[arg(long)]
    pub view: Option<String>,
    /// Extra EXR layers, comma-separated: direct, indirect, depth, normal.
    #[arg(long, value_enum, value_delimiter = ',')]
    pub layers: Option<Vec<Layer>>,
    /// Bake cache folder (default: $FORESTCL_CACHE, else ~/.cache/forestcl).
    #[arg(long)]
    pub cache: Option<PathBuf>,
    /// Tile edge in pixels (default: the largest of 256, 128 and 64 that gives every MPI rank
    /// at least 4 tiles).
    #[arg(long, value_parser = super::values::count::<u32>)]
    pub tile: Option<u32>,
    /// Sampling seed.
    #[arg(long, value_parser = super::values::whole::<u64>, default_value_t = 1)]
    pub seed: u64,
    /// The coarse global grid for plant-plant occlusion: on or off (default: the scene's
    /// [lighting] global, else on when instances are close enough to shade each other).
    #[arg(long, value_enum)]
    pub global: Option<OnOff>,
    /// Compress the bakes on the device: auto (when they exceed [compression] budget_mb),
    /// on or off (default: the scene's [compression] mode, else auto).
    #[arg(long, value_enum)]
    pub compress: Option<forestcl::config::CompressMode>,
    /// Skip the PNG preview.
    #[arg(long)]
    pub no_preview: bool,
    /// Render the frame this many times and report the median frame time (benchmarks).
    #[arg(long, value_parser = super::values::count::<usize>, default_value_t = 1)]
    pub repeat: usize,
    /// Keep the camera rays' hits on the device for the next frame of the same camera, size,
    /// samples and seed (they do not depend on the sun): on (default) or off, to time frames
    /// that trace their camera rays every time (`--repeat`).
    #[arg(long, value_enum, default_value = "on")]
    pub keep_camera_hits: OnOff,
    /// How tiles are shared among MPI ranks: static (interleaved; the default, measured faster
    /// here: docs/distributed.md) or dynamic (handed out by rank 0). Without mpirun there is
    /// one rank.
    #[arg(long, value_enum, default_value = "static")]
    pub schedule: Schedule,
    /// After the frame, trace its camera and shadow rays again with the counting kernel and
    /// print what the traversal visited per packet of 8 rays (why a scene traces slowly).
    #[arg(long)]
    pub trace_stats: bool,
}

/// A switch on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum OnOff {
    On,
    Off,
}

/// "SCENE: M models, I instances; WxH at S spp, sun azimuth A elevation E".
pub fn frame_line(scene: &Scene, spec: &FrameSpec) -> String {
    format!(
        "{}; {}x{} at {} spp, sun azimuth {:.1} elevation {:.1}",
        scene.headline(),
        spec.width,
        spec.height,
        spec.spp,
        spec.sun_azimuth,
        spec.sun_elevation
    )
}

pub fn run(a: RenderArgs) -> anyhow::Result<()> {
    super::ranks::with_ranks(|comm| render(a, comm))
}

fn render(a: RenderArgs, comm: &Comm) -> anyhow::Result<()> {
    let t_all = Instant::now();
    let root = comm.is_root();
    let mut scene = forestcl::pipeline::load_scene(a.scene.as_deref())?;
    let load_s = t_all.elapsed().as_secs_f64();
    if let Some(g) = a.global {
        scene.config.lighting.global = Some(g == OnOff::On);
    }
    if let Some(m) = a.compress {
        scene.config.compression.mode = m;
    }
    if let Some(v) = &a.view {
        scene.config.use_view(v)?;
    }
    let request = FrameRequest {
        size: a.size,
        spp: a.spp,
        sun: a.sun,
        seed: Some(a.seed),
        tile: a.tile,
    };
    let spec = request.resolve(&scene)?;
    let tile = request.tile(&spec, comm.size)?;
    anyhow::ensure!(a.repeat >= 1, "invalid --repeat 0: at least 1");
    let layers = a
        .layers
        .clone()
        .unwrap_or_else(|| scene.config.output.layers.clone());
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| scene.resolve(&scene.config.output.path));
    let cache = Cache::locate(a.cache.as_deref());
    if root {
        forestcl::io::atomic::clean_stale(out.parent().unwrap_or(Path::new(".")));
        println!("{}; {} rank(s)", frame_line(&scene, &spec), comm.size);
        super::warn_scene(&scene);
    }
    let bar = forestcl::progress::bar_on(root, 1, "bake");
    let mut current = String::new();
    // Only the base solutions this frame's sun selects are baked (a later sun bakes the rest).
    let reach = Reach::Suns(vec![(spec.sun_azimuth, spec.sun_elevation)]);
    let prep = super::prepare_on_ranks(scene, &reach, &cache, comm, &mut |model, done, total| {
        if model != current {
            current = model.to_string();
            bar.set_length(total as u64);
            bar.set_position(0);
        }
        bar.set_position(done as u64);
        bar.set_message(format!("{model}: solve {done}/{total}"));
    });
    bar.finish_and_clear();
    let mut prep = prep?;
    prep.set_keep_camera_hits(a.keep_camera_hits == OnOff::On);
    super::ranks::injected_failure(comm, "render")?;
    if root {
        match prep.global() {
            Some(g) => println!(
                "  global grid: {}x{}x{} cells of {:.2} m, {} ({:.1} s, {} coarse solves run)",
                g.grid.dims.nx,
                g.grid.dims.ny,
                g.grid.dims.nz,
                g.grid.cell,
                prep.global_decision(),
                g.seconds,
                g.solves
            ),
            None => println!("  global grid: off ({})", prep.global_decision()),
        }
        println!(
            "  compression: {}",
            super::compression_line(prep.compression())
        );
        super::warn_unconverged(prep.baked());
        for (m, b) in prep.scene().models.iter().zip(prep.bakes()) {
            if let Some(b) = b {
                println!(
                    "  {}: {} {}",
                    m.name,
                    if b.baked { "baked into" } else { "loaded" },
                    b.path.display()
                );
            }
        }
    }
    let list = tiles(spec.width, spec.height, tile);
    let bar = forestcl::progress::bar_on(root, list.len() as u64, "render");
    // With --repeat K the frame is rendered K times (same image) and the median time reported:
    // the first render of a process also compiles kernels for new work sizes.
    let mut times = Vec::new();
    let mut last = None;
    for _ in 0..a.repeat {
        bar.set_position(0);
        if let Some((img, _)) = last.take() {
            prep.recycle(img);
        }
        let t = Instant::now();
        last = render_frame(comm, &mut prep, &spec, &list, a.schedule, &mut |_| {
            bar.inc(1)
        })?;
        times.push(t.elapsed().as_secs_f64());
    }
    let Some((img, timing)) = last else {
        return Ok(());
    };
    times.sort_by(|x, y| x.partial_cmp(y).unwrap());
    let frame_s = times[times.len() / 2];
    bar.finish_and_clear();
    let t_write = Instant::now();
    let wrote: Vec<String> = write_frame(&out, &img, &layers, !a.no_preview)?
        .iter()
        .map(|p| p.display().to_string())
        .collect();
    let write_s = t_write.elapsed().as_secs_f64();
    let tris = prep.instanced_triangles();
    let (build_s, bake_s) = prep.seconds();
    let global_s = prep.global().map_or(0.0, |g| g.seconds);
    println!(
        "timing: load {:.2} s, build {:.2} s (BLAS {:.2}, TLAS {:.3}), bakes {:.1} s (global grid {:.1}), upload {:.2} s, frame {:.4} s x {} (rank 0: trace {:.2}, shade {:.2}, {:.2} Mrays/s{}) over {:.1} M instanced triangles, write {:.2} s; total {:.1} s; rank 0 {}",
        load_s,
        build_s,
        prep.accel().blas_seconds,
        prep.accel().tlas_seconds,
        bake_s,
        global_s,
        prep.upload_seconds(),
        frame_s,
        a.repeat,
        timing.trace,
        timing.shade,
        timing.rays as f64 / timing.trace.max(1e-9) / 1e6,
        if timing.kept > 0 {
            "; camera hits kept from the first frame"
        } else {
            ""
        },
        tris as f64 / 1e6,
        write_s,
        t_all.elapsed().as_secs_f64(),
        forestcl::budget::peak_line()
    );
    println!("wrote {}", wrote.join(", "));
    if a.trace_stats && root {
        let (camera, shadow) = prep.count(&spec)?;
        println!("trace stats: camera rays: {}", camera.summary());
        println!("trace stats: shadow rays: {}", shadow.summary());
    }
    Ok(())
}
