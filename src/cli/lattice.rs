//! `forestcl lattice run` and `forestcl lattice basis`: the model on one lattice, for people
//! studying it and for the tests.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{bail, Context};
use clap::{Args, Subcommand, ValueEnum};
use forestcl::config::{Method, SolverSettings};
use forestcl::lattice::basis::select;
use forestcl::lattice::d3q19::Q;
use forestcl::lattice::grid::{point_source, uniform, Boundary, Dims};
use forestcl::lattice::omega::{Medium, Omega, Transport};
use forestcl::report::convergence as report;
use forestcl::solve::opencl::{ClStepper, Collision};
use forestcl::solve::steady::{new_stepper, run_to_steady, Backend};
use forestcl::solve::sweep::opencl::{ClSweeper, LineKernels};
use forestcl::solve::sweep::{new_sweeper, run_sweeps, Sweeper};
use forestcl::solve::Problem;

#[derive(Subcommand)]
pub enum LatticeCommand {
    /// Run the LB update on an N^3 lattice of uniform density and write the total density.
    Run(RunArgs),
    /// The three base solutions and weights for a direction photons travel.
    Basis(BasisArgs),
}

#[derive(Clone, Copy, ValueEnum)]
enum BoundaryKind {
    Periodic,
    Fixed,
}

/// Which stepper runs the update: the OpenCL kernels, on the device the command creates, or
/// the plain-Rust reference (slow; for checking).
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum BackendArg {
    #[value(name = "opencl")]
    OpenCl,
    Reference,
}

impl BackendArg {
    fn create(self) -> anyhow::Result<Backend> {
        Ok(match self {
            BackendArg::OpenCl => Backend::OpenCl(forestcl::kernels::runtime()?),
            BackendArg::Reference => Backend::Reference,
        })
    }
}

/// Which OpenCL kernels update the lattice.
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Layout {
    /// What bakes use: in place for fixed boundaries, push for periodic ones.
    Auto,
    /// Collide and push into a second buffer (`lb_step_*`, `lb_hold_faces`).
    Push,
    /// Push with the dense 19 x 19 collision (the benchmark's baseline; fixed boundaries).
    PushDense,
    /// Sweep: a work-item per group of parallel lines (the default on GPUs).
    Lines,
    /// Sweep: plane by plane along y or z, streaming whole rows (the default on CPUs).
    Planes,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Start {
    /// Nothing inside the lattice at t = 0 (the literal time evolution).
    Zero,
    /// The uncollided beams already in place (what bakes use: fewer steps).
    Uncollided,
}

#[derive(Args)]
#[command(allow_negative_numbers = true)]
pub struct RunArgs {
    /// Nodes per edge.
    #[arg(long, value_parser = super::values::count::<usize>, default_value_t = 64)]
    size: usize,
    #[arg(value_parser = super::values::finite, long = "sigma-s")]
    sigma_s: f64,
    #[arg(value_parser = super::values::finite, long = "sigma-a")]
    sigma_a: f64,
    /// Henyey-Greenstein asymmetry in [-1, 1].
    #[arg(long, value_parser = super::values::finite, default_value_t = 0.0)]
    g: f64,
    /// Uniform density nu in [0, 1].
    #[arg(long, value_parser = super::values::finite, default_value_t = 1.0)]
    nu: f64,
    #[arg(long, value_enum, default_value = "absorbing")]
    transport: Transport,
    /// point (f_i = w_i at the centre), ambient (boundary all ones) or beam:J (boundary
    /// f_i = delta_iJ, J = 1..18).
    #[arg(long, default_value = "point")]
    source: String,
    #[arg(long, value_enum, default_value = "fixed")]
    boundary: BoundaryKind,
    /// A Lambertian ground of this albedo in [0, 1] as the bottom face (fixed boundary, with
    /// `ambient` or `beam:J`: the held faces get the open field's ground reflection).
    #[arg(long, value_parser = super::values::finite)]
    ground: Option<f64>,
    /// A second, isotropic material (wood) of SIGMA_S,SIGMA_A mixed into every node at
    /// `--wood-share` (the leaf-and-bark collision of the bakes).
    #[arg(long, value_parser = super::values::pair)]
    wood: Option<(f64, f64)>,
    /// Share of each node's interactions that meet the wood, in [0, 1].
    #[arg(long, value_parser = super::values::finite, default_value_t = 0.5, requires = "wood")]
    wood_share: f64,
    /// Run exactly K steps.
    #[arg(long, value_parser = super::values::whole::<usize>, conflicts_with = "until_converged")]
    steps: Option<usize>,
    /// Run to steady state (the default when --steps is not given).
    #[arg(long)]
    until_converged: bool,
    #[arg(long, value_parser = super::values::positive, default_value_t = SolverSettings::default().tolerance)]
    tolerance: f64,
    /// How the steady state is found (`sweep` needs a fixed boundary and runs to steady state).
    #[arg(long, value_enum, default_value = "time-stepping")]
    method: Method,
    /// Sweep: stop at this estimated relative error of the density.
    #[arg(long, value_parser = super::values::positive, default_value_t = SolverSettings::default().sweep_tolerance)]
    sweep_tolerance: f64,
    /// Step cap for --until-converged (0: 8 x size).
    #[arg(long, value_parser = super::values::whole::<usize>, default_value_t = 0)]
    max_steps: usize,
    #[arg(long, value_enum, default_value = "zero")]
    start: Start,
    #[arg(long, value_enum, default_value = "opencl")]
    backend: BackendArg,
    /// OpenCL kernel layout (with `--backend opencl`): push or push-dense for time stepping,
    /// lines or planes for the sweep.
    #[arg(long, value_enum, default_value = "auto")]
    layout: Layout,
    /// Total density rho = sum of all 19 f_i, float32 .npy of shape (N, N, N) indexed [x, y, z].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Error against run time: residual and error against a converged run per step (CSV, with
    /// an SVG plot beside it).
    #[arg(long)]
    report: Option<PathBuf>,
}

#[derive(Args)]
pub struct BasisArgs {
    /// Direction photons travel, X,Y,Z in the model's lattice frame.
    #[arg(long, allow_hyphen_values = true, value_parser = super::values::triple)]
    dir: [f64; 3],
}

pub fn run(c: LatticeCommand) -> anyhow::Result<()> {
    match c {
        LatticeCommand::Run(a) => run_lattice(a),
        LatticeCommand::Basis(a) => basis(a),
    }
}

fn basis(a: BasisArgs) -> anyhow::Result<()> {
    let [x, y, z] = a.dir;
    let b = select([x, y, z])?;
    println!(
        "{}",
        serde_json::json!({ "dir": [x, y, z], "face": b.face, "indices": b.indices, "weights": b.weights })
    );
    Ok(())
}

fn periodic_or_point(a: &RunArgs) -> bool {
    matches!(a.boundary, BoundaryKind::Periodic) || a.source == "point"
}

fn run_lattice(a: RunArgs) -> anyhow::Result<()> {
    // Validate everything before any work, so bad input writes nothing.
    let dims = Dims::cube(a.size)?;
    if !(0.0..=1.0).contains(&a.nu) {
        bail!("invalid nu = {}: must lie in [0, 1]", a.nu);
    }
    let medium = Medium::new(a.sigma_s, a.sigma_a, a.g)?;
    let omega = Omega::new(medium, a.transport, a.nu)?;
    let settings = SolverSettings {
        tolerance: a.tolerance,
        max_steps: a.max_steps,
        check_every: 8,
        transport: a.transport,
        method: a.method,
        sweep_tolerance: a.sweep_tolerance,
        max_passes: a.max_steps,
    };
    if a.method == Method::Sweep && (periodic_or_point(&a) || a.steps.is_some()) {
        bail!("--method sweep needs --boundary fixed, --source ambient or beam:J, and no --steps");
    }
    let sweep_layout = matches!(a.layout, Layout::Lines | Layout::Planes);
    if a.layout != Layout::Auto && sweep_layout != (a.method == Method::Sweep) {
        bail!("--layout lines and planes are the sweep's, push and push-dense time stepping's");
    }
    settings.validate()?;
    let periodic = matches!(a.boundary, BoundaryKind::Periodic);
    if let Some(albedo) = a.ground {
        if periodic || a.source == "point" {
            bail!("--ground needs --boundary fixed and --source ambient or beam:J");
        }
        if !(0.0..=1.0).contains(&albedo) {
            bail!("invalid --ground {albedo}: the albedo must lie in [0, 1]");
        }
    }
    if !(0.0..=1.0).contains(&a.wood_share) {
        bail!("invalid --wood-share {}: must lie in [0, 1]", a.wood_share);
    }
    let (boundary, initial) = match a.source.as_str() {
        "point" => (
            if periodic {
                Boundary::Periodic
            } else {
                Boundary::vacuum()
            },
            point_source(dims),
        ),
        "ambient" => match (periodic, a.ground) {
            (true, _) => (Boundary::Periodic, uniform(dims, &[1.0; Q])),
            (false, None) => (Boundary::base(0), vec![0.0; Q * dims.nodes()]),
            (false, Some(albedo)) => (
                Boundary::base_over_ground(0, albedo as f32),
                vec![0.0; Q * dims.nodes()],
            ),
        },
        s => {
            let j: usize = s
                .strip_prefix("beam:")
                .and_then(|j| j.parse().ok())
                .filter(|j| (1..Q).contains(j))
                .with_context(|| format!("invalid --source {s:?}: expected point, ambient or beam:J with J in 1..=18"))?;
            let bc = match a.ground {
                Some(albedo) => Boundary::base_over_ground(j, albedo as f32),
                None => Boundary::base(j),
            };
            match periodic {
                true => (Boundary::Periodic, uniform(dims, bc.values().unwrap())),
                false => (bc, vec![0.0; Q * dims.nodes()]),
            }
        }
    };
    let nu = vec![a.nu as f32; dims.nodes()];
    let backend = a.backend.create()?;
    // The uncollided start as bakes build it (on the device, for the OpenCL sweep).
    let mut problem = match a.start == Start::Uncollided && boundary.values().is_some() {
        true => Problem::from_beams(dims, nu, omega, boundary, medium.sigma_t(), None)?,
        false => Problem::new(dims, nu, omega, boundary, initial),
    };
    if let Some((sigma_s, sigma_a)) = a.wood {
        let wood = Omega::new(Medium::new(sigma_s, sigma_a, 0.0)?, a.transport, a.nu)?;
        problem = problem.with_mixture(vec![a.wood_share as f32; dims.nodes()], wood)?;
    }

    if let Some(csv) = &a.report {
        let t = report::trace(&problem, &settings, backend.clone())?;
        let title = format!(
            "LB solve {}^3, sigma_s {}, sigma_a {}, g {}",
            a.size, a.sigma_s, a.sigma_a, a.g
        );
        report::write(csv, &[("lattice".into(), &t)], &title)?;
        print_traces(csv, &t);
    }

    if a.method == Method::Sweep {
        return run_sweep(&a, &backend, &problem, &settings);
    }
    let mut stepper: Box<dyn forestcl::solve::Stepper> = match (&backend, a.layout) {
        (Backend::OpenCl(rt), Layout::Push) => Box::new(ClStepper::new(rt, &problem)?),
        (Backend::OpenCl(rt), Layout::PushDense) => Box::new(ClStepper::with_options(
            rt,
            &problem,
            None,
            Collision::Dense,
        )?),
        _ => new_stepper(&backend, &problem)?,
    };
    let t = Instant::now();
    let (steps, residual, converged) = match a.steps {
        Some(k) => {
            let bar = forestcl::progress::bar(k as u64, "steps");
            let chunk = 16;
            while stepper.steps_taken() < k {
                stepper.step(chunk.min(k - stepper.steps_taken()))?;
                stepper.finish()?;
                bar.set_position(stepper.steps_taken() as u64);
            }
            bar.finish_and_clear();
            (k, f64::NAN, None)
        }
        None => {
            let bar = forestcl::progress::bar(settings.step_cap(dims) as u64, "solve");
            let (s, _) = run_to_steady(stepper.as_mut(), &problem, &settings, Some(&bar), None)?;
            bar.finish_and_clear();
            (s.steps, s.residual, Some(s.converged))
        }
    };
    let secs = t.elapsed().as_secs_f64();
    let rho = stepper.density(0)?;
    write_density(a.out.as_deref(), dims, &rho)?;
    let mlups = (dims.nodes() * steps) as f64 / secs / 1e6;
    let status = match converged {
        Some(true) => format!("converged, residual {residual:.2e}"),
        Some(false) => format!(
            "NOT converged: step cap {} reached, residual {residual:.2e}",
            settings.step_cap(dims)
        ),
        None => "fixed step count".into(),
    };
    println!(
        "{steps} steps, {status}, {secs:.3} s, {mlups:.1} MLUPs/s, total density {:.6e}",
        rho.iter().map(|&v| v as f64).sum::<f64>()
    );
    if converged == Some(false) {
        // Still a valid result, but a script must be able to tell.
        eprintln!("forestcl: warning: steady state not reached within the step cap");
    }
    Ok(())
}

/// Refuses a non-finite density, else writes it to `out` (if given) as .npy.
fn write_density(out: Option<&std::path::Path>, dims: Dims, rho: &[f32]) -> anyhow::Result<()> {
    if rho.iter().any(|v| !v.is_finite()) {
        bail!("the solve produced a non-finite density; nothing written");
    }
    if let Some(out) = out {
        forestcl::io::npy::write_f32(out, &dims.as_array(), rho)?;
    }
    Ok(())
}

/// `lattice run --method sweep`: transport sweeps to steady state.
fn run_sweep(
    a: &RunArgs,
    backend: &Backend,
    problem: &Problem,
    settings: &SolverSettings,
) -> anyhow::Result<()> {
    let dims = problem.dims;
    let mut sweeper: Box<dyn Sweeper> = match (backend, a.layout) {
        (Backend::OpenCl(rt), Layout::Lines) => {
            Box::new(ClSweeper::with_kernels(rt, problem, LineKernels::Lines)?)
        }
        (Backend::OpenCl(rt), Layout::Planes) => {
            Box::new(ClSweeper::with_kernels(rt, problem, LineKernels::Planes)?)
        }
        _ => new_sweeper(backend, problem)?,
    };
    let bar = forestcl::progress::bar(settings.pass_cap(dims) as u64, "sweep");
    let t = Instant::now();
    let (s, _) = run_sweeps(sweeper.as_mut(), problem, settings, Some(&bar), None)?;
    bar.finish_and_clear();
    let secs = t.elapsed().as_secs_f64();
    let rho = sweeper.density(0)?;
    write_density(a.out.as_deref(), dims, &rho)?;
    let status = match s.converged {
        true => format!("converged, estimated error {:.2e}", s.residual),
        false => format!(
            "NOT converged (pass cap {} or float rounding), estimated error {:.2e}",
            settings.pass_cap(dims),
            s.residual
        ),
    };
    println!(
        "{} passes, {status}, {secs:.3} s, total density {:.6e}",
        s.steps,
        rho.iter().map(|&v| v as f64).sum::<f64>()
    );
    if !s.converged {
        eprintln!("forestcl: warning: steady state not reached (pass cap or float rounding)");
    }
    Ok(())
}

/// What `--report` prints: the reference and each solver's run.
pub fn print_traces(csv: &std::path::Path, t: &report::Traces) {
    println!(
        "report: {} (reference: {} to {:.1e}, {} {}); svg beside it",
        csv.display(),
        t.reference_method.name(),
        t.reference.residual,
        t.reference.steps,
        t.reference_method.unit()
    );
    for r in &t.runs {
        let err = r.rows.last().and_then(|x| x.error).unwrap_or(f64::NAN);
        println!(
            "  {}: {} {}, {:.3} s, error {err:.2e}{}",
            r.method.name(),
            r.state.steps,
            r.method.unit(),
            r.state.seconds,
            if r.state.converged {
                ""
            } else {
                " (not converged)"
            }
        );
    }
}
