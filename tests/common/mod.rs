#![allow(clippy::needless_range_loop)]
//! Helpers shared by the integration tests.
#![allow(dead_code)]

use forestcl::lattice::d3q19::Q;
use forestcl::lattice::grid::{Boundary, Dims};
use forestcl::lattice::omega::{Medium, Omega, Transport};
use forestcl::solve::Problem;

pub use forestcl::random::SplitMix64 as Rng;

/// `len` values uniform in [lo, hi).
pub fn field(rng: &mut Rng, len: usize, lo: f64, hi: f64) -> Vec<f32> {
    (0..len)
        .map(|_| (lo + (hi - lo) * rng.uniform()) as f32)
        .collect()
}

pub fn omega(s: f64, a: f64, g: f64, t: Transport) -> Omega {
    Omega::new(Medium::new(s, a, g).unwrap(), t, 1.0).unwrap()
}

/// A heterogeneous problem: random density (some empty nodes) and random start state.
pub fn random_problem(dims: Dims, omega: Omega, boundary: Boundary, seed: u64) -> Problem {
    let mut rng = Rng(seed);
    let nu: Vec<f32> = (0..dims.nodes())
        .map(|_| {
            if rng.uniform() < 0.2 {
                0.0
            } else {
                rng.uniform() as f32
            }
        })
        .collect();
    let f = field(&mut rng, Q * dims.nodes(), 0.0, 1.0);
    Problem::new(dims, nu, omega, boundary, f)
}

/// Max |a - b| / max |b|.
pub fn rel_max_diff(a: &[f32], b: &[f32]) -> f64 {
    assert_eq!(a.len(), b.len());
    let scale = b.iter().fold(0.0f64, |m, &v| m.max(v.abs() as f64));
    let d = a
        .iter()
        .zip(b)
        .fold(0.0f64, |m, (&x, &y)| m.max((x as f64 - y as f64).abs()));
    d / scale.max(f64::MIN_POSITIVE)
}

/// Runs the built `forestcl` in `dir` and waits for it.
pub fn forestcl(args: &[&str], dir: &std::path::Path) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_forestcl"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run forestcl")
}

/// A finished command's stdout and stderr together.
pub fn text(o: &std::process::Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// A 64 x 64 leaf-card texture whose left half (u < 0.5) is transparent, saved as `path`.
pub fn half_cut_card_png(path: &std::path::Path) {
    let mut img = image::RgbaImage::new(64, 64);
    for (x, _, p) in img.enumerate_pixels_mut() {
        *p = image::Rgba([40, 120, 30, if x < 32 { 0 } else { 255 }]);
    }
    img.save(path).unwrap();
}

mod device;
#[allow(unused_imports)]
pub use device::*;
