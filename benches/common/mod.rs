//! Shared by the benchmarks: medians and the machine's memory-bandwidth roofline.
#![allow(dead_code, clippy::needless_range_loop)]

use std::time::Instant;

use rayon::prelude::*;

pub fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

/// Triad a = b + s c over arrays far larger than the caches: GB/s counting 3 streams.
pub fn stream_triad() -> f64 {
    let n = 32 << 20;
    let b = vec![1.0f32; n];
    let c = vec![2.0f32; n];
    let mut a = vec![0.0f32; n];
    let mut t = Vec::new();
    for _ in 0..7 {
        let s = Instant::now();
        a.par_chunks_mut(1 << 16)
            .zip(b.par_chunks(1 << 16))
            .zip(c.par_chunks(1 << 16))
            .for_each(|((a, b), c)| {
                for i in 0..a.len() {
                    a[i] = b[i] + 3.0 * c[i];
                }
            });
        t.push(s.elapsed().as_secs_f64());
        std::hint::black_box(&a);
    }
    3.0 * 4.0 * n as f64 / median(t) / 1e9
}

/// The canopy scene (scenes/canopy.toml) with every plant bake at lattice `size`.
pub fn canopy(size: usize) -> forestcl::scene::Scene {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/canopy.toml");
    let mut s = forestcl::scene::Scene::load(&path).unwrap();
    s.config.bake.size = size;
    for m in &mut s.models {
        m.bake.size = size;
    }
    s
}

/// The canopy benchmarks' frame: 960 x 540 at 1 spp, the scene's sun, 64-pixel tiles.
pub fn canopy_frame() -> (
    forestcl::render::job::FrameSpec,
    Vec<forestcl::render::camera::Tile>,
) {
    let spec = forestcl::render::job::FrameSpec {
        width: 960,
        height: 540,
        spp: 1,
        seed: 1,
        sun_azimuth: 160.0,
        sun_elevation: 35.0,
    };
    (spec, forestcl::render::job::tiles(960, 540, 64))
}

/// PoCL compiles a kernel at its first launch (seconds, after a kernel change): a step and a
/// pass of both steady solvers from the uncollided start (as bakes and the coarse grid solve),
/// alone and in a batch, on a small lattice, with and without a ground, before timing.
#[allow(dead_code)]
pub fn warm_up_solvers() {
    use forestcl::config::{Method, SolverSettings};
    use forestcl::lattice::grid::{Boundary, Dims};
    use forestcl::lattice::omega::{Medium, Omega, Transport};
    use forestcl::solve::{ConfiguredSolver, Problem, SteadySolver};
    let d = Dims::cube(16).unwrap();
    let medium = Medium::new(0.3, 0.7, 0.0).unwrap();
    let omega = Omega::new(medium, Transport::Absorbing, 1.0).unwrap();
    for method in [Method::TimeStepping, Method::Sweep] {
        for boundary in [Boundary::base(6), Boundary::base_over_ground(6, 0.2)] {
            let nu = vec![0.5; d.nodes()];
            let p = Problem::from_beams(d, nu, omega.clone(), boundary, 1.0, Some(6)).unwrap();
            let s = SolverSettings {
                method,
                max_steps: 1,
                max_passes: 1,
                ..SolverSettings::default()
            };
            let mut solver = ConfiguredSolver::new(opencl());
            solver.solve(&p, &s, None).unwrap();
            // Batches (the coarse grid's windows) launch over larger ranges.
            solver.solve_batch(&[p.clone(), p], &s).unwrap();
        }
    }
}

/// CPU time the hypervisor gave other guests (steal, /proc/stat) since `Steal::start`, as a
/// share of this machine's CPU time: on a shared host it says how far a run's times are to be
/// trusted. None where the kernel does not report it.
pub struct Steal {
    start: Option<(u64, u64)>,
}

fn cpu_ticks() -> Option<(u64, u64)> {
    let stat = std::fs::read_to_string("/proc/stat").ok()?;
    let line = stat.lines().next()?.strip_prefix("cpu ")?;
    let v: Vec<u64> = line
        .split_whitespace()
        .filter_map(|x| x.parse().ok())
        .collect();
    // user nice system idle iowait irq softirq steal ...
    (v.len() >= 8).then(|| (v[7], v.iter().take(8).sum()))
}

impl Steal {
    pub fn start() -> Self {
        Steal { start: cpu_ticks() }
    }

    pub fn share(&self) -> Option<f64> {
        let (s0, t0) = self.start?;
        let (s1, t1) = cpu_ticks()?;
        (t1 > t0).then(|| (s1 - s0) as f64 / (t1 - t0) as f64)
    }
}

#[path = "../../tests/common/device.rs"]
mod device;
#[allow(unused_imports)]
pub use device::*;
