//! Command definitions; each subcommand's work lives in its own file.

mod animate;
mod bake;
mod compress;
mod eval;
mod global;
mod info;
mod lattice;
mod plant;
mod ranks;
mod reference;
mod render;
mod scene;
mod values;
mod voxelize;

use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "forestcl",
    version,
    about = "Relight forest scenes with lattice-Boltzmann lighting on OpenCL"
)]
struct Cli {
    /// OpenCL device: index from `forestcl info`, PLATFORM:DEVICE, or part of its name.
    #[arg(long, global = true, env = "FORESTCL_DEVICE")]
    device: Option<String>,
    /// Memory budget in GB for what the scene sizes (lattices, bakes, the global grid,
    /// forests, frames); default 80 % of the available memory.
    #[arg(long, global = true, env = "FORESTCL_MEMORY_GB", value_parser = values::positive)]
    memory_gb: Option<f64>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// List OpenCL platforms and devices.
    Info(info::InfoArgs),
    /// Experiments on a single lattice: solves and basis lookups.
    #[command(subcommand)]
    Lattice(lattice::LatticeCommand),
    /// Bake the base solutions B_0..B_18 of a plant (default: the built-in crown).
    Bake(bake::BakeArgs),
    /// Generate a procedural plant (catalpa, conifer, shrub, sapling, small) as OBJ + MTL.
    Plant(plant::PlantArgs),
    /// Render a frame (default: the built-in forest): bakes what is missing, writes EXR + PNG.
    Render(render::RenderArgs),
    /// The coarse global grid for plant-plant occlusion: build it, or compare frames with it.
    #[command(subcommand)]
    Global(global::GlobalCommand),
    /// Render a sun animation along the scene's [animation] path (farm friendly).
    Animate(animate::AnimateArgs),
    /// Error of the relit image against the reference path tracer, against run time, over a
    /// grid of configurations (CSV, SVG with the Pareto front, Markdown).
    Eval(eval::EvalArgs),
    /// Reference path tracing of a scene: ground truth for the lattice lighting (EXR with
    /// direct, indirect and standard-error layers; progressive and resumable).
    Reference(reference::ReferenceArgs),
    /// Sweep the bake compression threshold: ratio, field and image RMSE, frame time (CSV, SVG).
    CompressReport(compress::CompressReportArgs),
    /// Scene files: check and summarise.
    #[command(subcommand)]
    Scene(scene::SceneCommand),
    /// Voxelise an OBJ plant model: density and per-band optics as .npy files.
    Voxelize(voxelize::VoxelizeArgs),
}

/// Prints the warnings `scene check` would give (leafless models, cut-out cards taken for wood,
/// models below the ground, ...), so a render never hides them.
fn warn_scene(scene: &forestcl::scene::Scene) {
    if let Ok(s) = forestcl::report::scene_check::summarize(scene) {
        for w in s.warnings.iter().take(12) {
            eprintln!("warning: {w}");
        }
        if s.warnings.len() > 12 {
            eprintln!(
                "warning: ... and {} more (forestcl scene check)",
                s.warnings.len() - 12
            );
        }
    }
}

/// Warns of every model solve that stopped at its step cap (at most 12 lines, then a count),
/// and of the global grid's in one line.
fn warn_unconverged(baked: &forestcl::pipeline::SceneBakes) {
    warn_solves(&baked.unconverged, &baked.grid_unconverged);
}

fn warn_solves(
    models: &[forestcl::pipeline::Unconverged],
    grid: &[forestcl::pipeline::Unconverged],
) {
    let mut lines: Vec<String> = models.iter().map(|u| u.to_string()).collect();
    if let Some(first) = grid.first() {
        lines.push(format!(
            "global grid: {} coarse solve(s) did not converge, e.g. {first}",
            grid.len()
        ));
    }
    for l in lines.iter().take(12) {
        eprintln!("warning: {l}");
    }
    if lines.len() > 12 {
        eprintln!(
            "warning: ... and {} more solves did not converge",
            lines.len() - 12
        );
    }
}

/// The scene prepared for the suns of `reach`: this command's OpenCL runtime created, and what
/// the cache lacks baked over the ranks of `comm`.
fn prepare_on_ranks(
    scene: forestcl::scene::Scene,
    reach: &forestcl::pipeline::Reach,
    cache: &forestcl::pipeline::Cache,
    comm: &forestcl::dist::Comm,
    on_bake: &mut dyn FnMut(&str, usize, usize),
) -> forestcl::Result<forestcl::render::job::Prepared> {
    let rt = forestcl::kernels::runtime()?;
    let mut runner = forestcl::dist::bake::runner(comm, &rt);
    forestcl::render::job::prepare_for(&rt, scene, reach, cache, runner.as_mut(), on_bake)
}

/// The compression line: what it did and why, or that the frames need no bakes.
fn compression_line(c: Option<&forestcl::pipeline::CompressionOutcome>) -> String {
    match c {
        Some(c) => c.to_string(),
        None => "off: the frame uses no baked light".to_string(),
    }
}

pub fn run() -> anyhow::Result<()> {
    let matches = values::allow_negative_everywhere(Cli::command()).get_matches();
    let cli = Cli::from_arg_matches(&matches).unwrap_or_else(|e| e.exit());
    if let Some(d) = &cli.device {
        // The runtime reads the selector when it is first used.
        std::env::set_var(forestcl::cl::runtime::DEVICE_ENV, d);
    }
    if let Some(gb) = cli.memory_gb {
        std::env::set_var(forestcl::budget::ENV, gb.to_string());
    }
    match cli.command {
        Command::Info(a) => info::run(a),
        Command::Lattice(c) => lattice::run(c),
        Command::Bake(a) => bake::run(a),
        Command::Plant(a) => plant::run(a),
        Command::Render(a) => render::run(a),
        Command::Scene(c) => scene::run(c),
        Command::Animate(a) => animate::run(a),
        Command::Global(c) => global::run(c),
        Command::Voxelize(a) => voxelize::run(a),
        Command::CompressReport(a) => compress::run(a),
        Command::Reference(a) => reference::run_command(a),
        Command::Eval(a) => eval::run(a),
    }
}
