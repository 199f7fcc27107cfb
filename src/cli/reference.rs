//! `forestcl reference [SCENE] --spp N [--max-depth D] [--time SECONDS] -o ref.exr`: the
//! reference path tracer (src/pathtrace), progressive and resumable, over MPI ranks under
//! mpirun. It needs no bakes.

use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use forestcl::dist::Comm;
use forestcl::pathtrace::accum::RunKey;
use forestcl::pathtrace::progressive::{run, state_path, RunPlan};
use forestcl::pathtrace::{CameraSampling, PathSettings, PathTracer};
use forestcl::render::camera::Camera;
use forestcl::render::job::frame_lights;
use forestcl::render::request::FrameRequest;

#[derive(Args)]
#[command(allow_negative_numbers = true)]
pub struct ReferenceArgs {
    /// Scene TOML; default: the built-in default forest.
    scene: Option<PathBuf>,
    /// Samples (paths) per pixel.
    #[arg(long, value_parser = super::values::count::<u32>, default_value_t = 64)]
    spp: u32,
    /// Bounces before a path ends (Russian roulette ends most sooner).
    #[arg(long, value_parser = super::values::count::<u32>, default_value_t = 12)]
    max_depth: u32,
    /// Time budget in seconds: stop before the batch that would pass it.
    #[arg(long, value_parser = super::values::positive)]
    time: Option<f64>,
    /// Output EXR (beauty, direct, indirect, stderr layers); a PNG and the resumable state
    /// (NAME.state) go beside it.
    #[arg(short, long, default_value = "reference.exr")]
    out: PathBuf,
    /// Image size, e.g. 512x512 (default: the scene's).
    #[arg(long, allow_hyphen_values = true, value_parser = super::values::size)]
    size: Option<(u32, u32)>,
    /// Sun azimuth and elevation in degrees (default: the scene's).
    #[arg(long, allow_hyphen_values = true, value_parser = super::values::pair)]
    sun: Option<(f64, f64)>,
    /// Sampling seed.
    #[arg(long, value_parser = super::values::whole::<u64>, default_value_t = 1)]
    seed: u64,
    /// Samples per pixel between checkpoints (state, EXR and PNG written).
    #[arg(long, value_parser = super::values::count::<u32>, default_value_t = 16)]
    checkpoint: u32,
    /// Tile edge in pixels.
    #[arg(long, value_parser = super::values::count::<u32>, default_value_t = 64)]
    tile: u32,
    /// Start afresh even if a state of the same run exists.
    #[arg(long)]
    restart: bool,
    /// Trace from exactly the camera samples of `render --spp N --seed S` (N = 1 or 4, S this
    /// run's --seed) instead of averaging over each pixel's area: a per-pixel comparison with
    /// such a render then measures lighting, not aliasing.
    #[arg(long, value_parser = super::values::count::<u32>)]
    match_render: Option<u32>,
}

pub fn run_command(a: ReferenceArgs) -> anyhow::Result<()> {
    super::ranks::with_ranks(|comm| reference(a, comm))
}

fn reference(a: ReferenceArgs, comm: &Comm) -> anyhow::Result<()> {
    let t = Instant::now();
    anyhow::ensure!(
        (1..=1 << 20).contains(&a.spp),
        "invalid --spp {}: 1 to 1048576",
        a.spp
    );
    anyhow::ensure!(
        (1..=64).contains(&a.max_depth),
        "invalid --max-depth {}: 1 to 64",
        a.max_depth
    );
    anyhow::ensure!(
        a.time.is_none_or(|s| s.is_finite() && s > 0.0),
        "invalid --time {:?}: a positive number of seconds",
        a.time
    );
    anyhow::ensure!(a.checkpoint >= 1, "invalid --checkpoint 0: at least 1");
    let scene = forestcl::pipeline::load_scene(a.scene.as_deref())?;
    let request = FrameRequest {
        size: a.size,
        sun: a.sun,
        seed: Some(a.seed),
        tile: Some(a.tile),
        ..Default::default()
    };
    let spec = request.resolve(&scene)?;
    let tile = request.tile(&spec, 1)?;
    let accel = forestcl::accel::build(&scene)?;
    let camera = match a.match_render {
        None => CameraSampling::Area,
        Some(n) => {
            anyhow::ensure!(
                matches!(n, 1 | 4),
                "invalid --match-render {n}: render takes 1 or 4 rays per pixel"
            );
            CameraSampling::Render {
                spp: n,
                seed: a.seed,
            }
        }
    };
    let settings = PathSettings::for_scene(&scene, a.max_depth, a.seed, camera);
    let key = RunKey::new(&scene, &accel, &spec, &settings);
    let root = comm.is_root();
    if root {
        println!(
            "{}; reference path tracing: {} spp, at most {} bounces, {} rank(s)",
            super::render::frame_line(&scene, &spec),
            a.spp,
            a.max_depth,
            comm.size
        );
    }
    let rt = forestcl::kernels::runtime()?;
    let mut pt = PathTracer::new(&rt, &accel, &frame_lights(&scene, &spec))?;
    let cam = Camera::for_scene(&scene);
    let plan = RunPlan {
        spp: a.spp,
        checkpoint: a.checkpoint,
        time_budget: a.time,
        tile,
        restart: a.restart,
    };
    let bar = forestcl::progress::bar_on(root, a.spp as u64, "reference spp");
    let done = run(
        comm,
        &mut pt,
        &cam,
        key,
        &settings,
        &plan,
        &a.out,
        &mut |d, _| {
            bar.set_position(d as u64);
            if !std::io::IsTerminal::is_terminal(&std::io::stderr()) {
                eprintln!("reference: {d}/{} spp", a.spp);
            }
        },
    )?;
    bar.finish_and_clear();
    let Some(acc) = done else { return Ok(()) };
    let (px, se) = acc.image();
    let (mut mean, mut err, mut count) = (0.0f64, 0.0f64, 0usize);
    let ch = forestcl::render::layout::SHADE_CHANNELS;
    for (k, p) in px.data.chunks(ch).enumerate() {
        if p[forestcl::render::layout::CH_INSTANCE] > 0.0 {
            mean += forestcl::io::srgb::luminance(&p[..3]);
            err += forestcl::io::srgb::luminance(&[se[0][k], se[1][k], se[2][k]]);
            count += 1;
        }
    }
    println!(
        "{} spp in {:.1} s; plant pixels: {count}, mean luminance {:.4}, mean standard error {:.2} %",
        acc.passes,
        t.elapsed().as_secs_f64(),
        mean / count.max(1) as f64,
        100.0 * err / mean.max(1e-12)
    );
    println!(
        "wrote {}, {}, {}",
        a.out.display(),
        a.out.with_extension("png").display(),
        state_path(&a.out).display()
    );
    Ok(())
}
