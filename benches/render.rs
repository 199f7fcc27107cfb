//! Renderer benchmark, the paper's protocol: 512 x 512 at 1 and 4 rays per pixel, the mean over
//! the 24 sun positions spanning 90 degrees about the zenith, for the single tree (procedural
//! catalpa, ~300K triangles) and the >= 100 M instanced-triangle canopy
//! (scenes/canopy100m.toml, with its global grid): seconds per frame split into trace and
//! shade, Mrays/s (camera + shadow rays), and the canopy's rays per second against the single
//! tree's. Beside it, obvhs's own CPU
//! traversal of the same camera rays with its BVH2 and CWBVH (rayon, all cores), which decides
//! the structure and shows what the OpenCL packet kernel reaches against native code. The
//! paper's Catalpa took 0.072 s (1 ray/pixel) and 0.258 s (4) on one Tesla GPU.
//!
//! Run: `cargo bench --bench render` (FORESTCL_BENCH_QUICK=1: traversal counts and 1 spp only,
//! written to render-quick.csv, for trying a change). Uses the bake cache (FORESTCL_CACHE or ~/.cache/forestcl)
//! at lattice 64 (the canopy's first run bakes for a few minutes). Writes target/bench/render.csv
//! and render.svg (seconds per frame along the sun path).

mod common;

use std::path::Path;
use std::time::{Duration, Instant};

use common::{median, stream_triad, Steal};
use forestcl::config::Config;
use forestcl::pipeline::Reach;
use forestcl::render::camera::{primary_rays, Tile};
use forestcl::render::job::{default_tiles, prepare_for, FrameSpec, Prepared};
use forestcl::scene::Scene;
use obvhs::ray::{Ray, RayHit};
use rayon::prelude::*;

const SCENE: &str = "[bake]\nsize = 64\n[[model]]\nname = \"catalpa\"\npreset = \"catalpa\"\n[[instance]]\nmodel = \"catalpa\"\n\
    [camera]\nposition = [0.0, -14.0, 4.2]\nlook_at = [0.0, 0.0, 4.2]\nfov = 40.0\n[sun]\nazimuth = 150.0\nelevation = 50.0\n";

/// A uniform grid over a model's triangles (about `density` cells per triangle), traversed by
/// 3D DDA (Amanatides & Woo): the baseline for the BVH choice.
struct Grid {
    lo: glam::Vec3A,
    cell: glam::Vec3A,
    res: [usize; 3],
    start: Vec<u32>,
    items: Vec<u32>,
}

impl Grid {
    fn build(tris: &[obvhs::triangle::Triangle], density: f32) -> Grid {
        let (mut lo, mut hi) = (glam::Vec3A::splat(f32::MAX), glam::Vec3A::splat(f32::MIN));
        for t in tris {
            for v in [t.v0, t.v1, t.v2] {
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
        let ext = (hi - lo).max(glam::Vec3A::splat(1e-6));
        let k = (density * tris.len() as f32 / (ext.x * ext.y * ext.z)).cbrt();
        let res = [0, 1, 2].map(|a| ((ext[a] * k).ceil() as usize).clamp(1, 512));
        let cell = ext / glam::Vec3A::new(res[0] as f32, res[1] as f32, res[2] as f32);
        let idx = |p: glam::Vec3A| {
            [0, 1, 2].map(|a| (((p[a] - lo[a]) / cell[a]) as usize).min(res[a] - 1))
        };
        let mut lists: Vec<Vec<u32>> = vec![Vec::new(); res[0] * res[1] * res[2]];
        for (i, t) in tris.iter().enumerate() {
            let (a, b) = (idx(t.v0.min(t.v1).min(t.v2)), idx(t.v0.max(t.v1).max(t.v2)));
            for z in a[2]..=b[2] {
                for y in a[1]..=b[1] {
                    for x in a[0]..=b[0] {
                        lists[x + res[0] * (y + res[1] * z)].push(i as u32);
                    }
                }
            }
        }
        let mut start = vec![0u32];
        let mut items = Vec::new();
        for l in lists {
            items.extend(l);
            start.push(items.len() as u32);
        }
        Grid {
            lo,
            cell,
            res,
            start,
            items,
        }
    }

    fn trace(&self, tris: &[obvhs::triangle::Triangle], r: &Ray) -> f32 {
        let hi = self.lo
            + self.cell
                * glam::Vec3A::new(self.res[0] as f32, self.res[1] as f32, self.res[2] as f32);
        let (t0, t1) = (
            (self.lo - r.origin) * r.inv_direction,
            (hi - r.origin) * r.inv_direction,
        );
        let (tn, tf) = (
            t0.min(t1).max_element().max(0.0),
            t0.max(t1).min_element().min(r.tmax),
        );
        if tn > tf {
            return f32::INFINITY;
        }
        let p = r.origin + r.direction * tn;
        let mut c = [0, 1, 2].map(|a| {
            (((p[a] - self.lo[a]) / self.cell[a]) as i64).clamp(0, self.res[a] as i64 - 1)
        });
        let step = [0, 1, 2].map(|a| if r.direction[a] >= 0.0 { 1i64 } else { -1 });
        let mut next = [0, 1, 2].map(|a| {
            let b = self.lo[a] + (c[a] + (step[a] > 0) as i64) as f32 * self.cell[a];
            (b - r.origin[a]) * r.inv_direction[a]
        });
        let delta = [0, 1, 2].map(|a| (self.cell[a] * r.inv_direction[a]).abs());
        let mut best = f32::INFINITY;
        loop {
            let k = c[0] as usize + self.res[0] * (c[1] as usize + self.res[1] * c[2] as usize);
            for &i in &self.items[self.start[k] as usize..self.start[k + 1] as usize] {
                best = best.min(tris[i as usize].intersect(r));
            }
            let a = if next[0] < next[1] {
                if next[0] < next[2] {
                    0
                } else {
                    2
                }
            } else if next[1] < next[2] {
                1
            } else {
                2
            };
            if best <= next[a] || next[a] > tf {
                return best;
            }
            c[a] += step[a];
            if c[a] < 0 || c[a] >= self.res[a] as i64 {
                return best;
            }
            next[a] += delta[a];
        }
    }
}

/// The paper's protocol on one prepared scene: 512 x 512 at `spp`, one frame per sun of the
/// 24 positions spanning 90 degrees about the zenith (after a warm-up frame); per sun the
/// frame, trace and shade seconds and the rays traced (camera + shadow). `keep`: frames reuse
/// the camera rays' hits of the warm-up frame (relighting a fixed shot: only shadow rays are
/// traced); otherwise every frame traces its camera rays.
fn protocol(prep: &mut Prepared, spp: u32, keep: bool) -> PathRun {
    prep.set_keep_camera_hits(keep);
    // The tiles `render` and `animate` use by default on one process (256 px here).
    let list = default_tiles(512, 512);
    let spec = |(az, el): (f64, f64)| FrameSpec {
        width: 512,
        height: 512,
        spp,
        seed: 1,
        sun_azimuth: az,
        sun_elevation: el,
    };
    let (warm, _) = prep.render(&spec(suns()[0]), &list, |_| {}).unwrap(); // kernel compiles
    prep.recycle(warm);
    suns()
        .into_iter()
        .map(|sun| {
            let t = Instant::now();
            let (img, tm) = prep.render(&spec(sun), &list, |_| {}).unwrap();
            let s = t.elapsed().as_secs_f64();
            // As an animation does: each frame's image is handed back for the next.
            prep.recycle(img);
            (s, tm.trace, tm.shade, tm.rays)
        })
        .collect()
}

/// The counting build's traversal statistics of one frame (1 spp, the middle of the sun path):
/// per packet of 8 rays, TLAS and BLAS nodes visited, instance boxes tested and entered,
/// triangles tested (each an 8-wide test), and the share of lanes active where a node is
/// visited, for the camera rays and their shadow rays. Printed and added to the CSV.
fn traversal_counts(name: &str, prep: &mut Prepared, csv: &mut String) {
    let (az, el) = suns()[11];
    let f = FrameSpec {
        width: 512,
        height: 512,
        spp: 1,
        seed: 1,
        sun_azimuth: az,
        sun_elevation: el,
    };
    let (camera, shadow) = prep.count(&f).unwrap();
    for (kind, c) in [("camera", camera), ("shadow", shadow)] {
        println!("  {name:>6} {kind}: {}", c.summary());
        let row = [
            ("tlas nodes", c.per_packet("RT_C_TLAS_NODES"), "per packet"),
            ("tlas lanes", c.lane_share("TLAS"), "share"),
            (
                "instance tests",
                c.per_packet("RT_C_INST_TESTS"),
                "per packet",
            ),
            (
                "instances entered",
                c.per_packet("RT_C_INST_ENTERED"),
                "per packet",
            ),
            ("blas nodes", c.per_packet("RT_C_BLAS_NODES"), "per packet"),
            ("blas lanes", c.lane_share("BLAS"), "share"),
            ("triangle tests", c.per_packet("RT_C_TRIS"), "per packet"),
        ];
        for (what, v, unit) in row {
            *csv += &format!("count {what},{name} {kind},{v:.4},{unit}\n");
        }
    }
}

/// The trace kernels alone on one frame's rays (1 spp, sun 12 of 24), median of 7 runs each,
/// beside obvhs's native two-level CPU traversal of the same rays with rayon
/// (accel::reference: obvhs's BVH2 traversal of the same TLAS and BLASes, same alpha test):
/// closest hits of the camera rays, then any hits toward the sun from those hits (host-built
/// shadow rays; a miss's lane is left inactive). Steadier than frame times for comparing
/// kernel changes; the kernel's hits are checked to agree with obvhs's.
struct TraceRow {
    kernel: [f64; 2],
    obvhs: [f64; 2],
    rays: [usize; 2],
}

fn trace_comparison(prep: &Prepared) -> TraceRow {
    use forestcl::accel::reference::{self, GROUND, MISS};
    let a = prep.accel();
    let tracer = forestcl::render::tracer::Tracer::new(&common::runtime(), a).unwrap();
    let (cam, _) = primary_rays(prep.camera(), Tile::whole(512, 512), 512, 512, 1, 1);
    let hits = tracer.closest(&cam).unwrap();
    let (az, el) = suns()[11];
    let sun: glam::Vec3A = forestcl::lattice::sun::sun_direction(az, el)
        .as_vec3()
        .into();
    let mut shadow = forestcl::render::tracer::RayBatch::new(cam.n);
    let mut live = Vec::new();
    for i in 0..cam.n {
        let (o, d, _) = cam.get(i);
        let t = hits.t[i];
        if hits.inst[i] != MISS && t < 1e29 {
            shadow.set(i, o + d * (t * (1.0 - 1e-4)), sun, 1e4);
            live.push(i);
        }
    }
    fn time(f: impl Fn()) -> f64 {
        f();
        median(
            (0..7)
                .map(|_| {
                    let t = Instant::now();
                    f();
                    t.elapsed().as_secs_f64()
                })
                .collect(),
        )
    }
    let kc = time(|| {
        std::hint::black_box(tracer.closest(&cam).unwrap());
    });
    let ks = time(|| {
        std::hint::black_box(tracer.occluded(&shadow).unwrap());
    });
    let camera: Vec<usize> = (0..512 * 512).collect();
    let oc = time(|| {
        let n = camera
            .par_iter()
            .filter(|&&i| {
                let (o, d, t) = cam.get(i);
                reference::closest(a, o, d, t).instance != MISS
            })
            .count();
        std::hint::black_box(n);
    });
    let os = time(|| {
        let n = live
            .par_iter()
            .filter(|&&i| {
                let (o, d, t) = shadow.get(i);
                reference::occluded(a, o, d, t)
            })
            .count();
        std::hint::black_box(n);
    });
    // Agreement: same instance (or ground / miss) and t within 1e-4; same occlusion.
    let same = camera
        .par_iter()
        .filter(|&&i| {
            let (o, d, t) = cam.get(i);
            let r = reference::closest(a, o, d, t);
            let k = match hits.inst[i] {
                GROUND => GROUND,
                MISS => MISS,
                k => a.instances[k as usize].id,
            };
            k == r.instance && (k == MISS || (hits.t[i] - r.t).abs() <= 1e-4 * r.t.max(1.0))
        })
        .count();
    let occ = tracer.occluded(&shadow).unwrap();
    let same_occ = live
        .par_iter()
        .filter(|&&i| {
            let (o, d, t) = shadow.get(i);
            reference::occluded(a, o, d, t) == occ[i]
        })
        .count();
    for (what, n, of) in [
        ("camera", same, camera.len()),
        ("shadow", same_occ, live.len()),
    ] {
        assert!(
            n * 1000 >= of * 998,
            "{what} rays: the kernel and obvhs disagree on {} of {of}",
            of - n
        );
    }
    TraceRow {
        kernel: [kc, ks],
        obvhs: [oc, os],
        rays: [camera.len(), live.len()],
    }
}

/// A protocol run's frame, trace, shade seconds and rays per sun.
type PathRun = Vec<(f64, f64, f64, u64)>;

/// The mean over the suns of one of a run's figures.
fn mean_of(r: &PathRun, f: fn(&(f64, f64, f64, u64)) -> f64) -> f64 {
    r.iter().map(f).sum::<f64>() / r.len() as f64
}

/// A plot series: seconds per frame against the sun's position along the path.
fn along_path(label: String, r: &PathRun) -> (String, Vec<(f64, f64)>) {
    let points = r.iter().enumerate().map(|(i, x)| ((i + 1) as f64, x.0));
    (label, points.collect())
}

/// The 24 sun positions (azimuth, elevation) of the paper's benchmark.
fn suns() -> Vec<(f64, f64)> {
    let a = forestcl::config::AnimationDef::default();
    (1..=24).map(|n| a.sun_at(n)).collect()
}

/// Prepares `scene` with bakes for the 24 suns (lattice 64, the shared bake cache).
fn prepared(scene: Scene) -> Prepared {
    let cache = forestcl::pipeline::Cache::locate(None);
    let mut on = |m: &str, d: usize, t: usize| {
        if d == t {
            eprintln!("  baked {m}: {t} units");
        }
    };
    prepare_for(
        &common::runtime(),
        scene,
        &Reach::Suns(suns()),
        &cache,
        &mut forestcl::bake::jobs::LocalRunner::new(&common::runtime()),
        &mut on,
    )
    .unwrap()
}

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let single = Scene::from_config(
        Config::parse(SCENE, Path::new("bench.toml")).unwrap(),
        "bench",
        Path::new("."),
    )
    .unwrap();
    let mut canopy = Scene::load(&root.join("scenes/canopy100m.toml")).unwrap();
    canopy.config.lighting.global = Some(true);
    println!(
        "device {}; machine: triad {:.1} GB/s, 2 cores (FP32 peak ~220 GFLOP/s with the 256-bit vectors PoCL emits, docs/platform.md)",
        common::runtime().info.name,
        stream_triad()
    );
    let steal = Steal::start();
    let mut csv = String::from("what,config,value,unit\n");
    // FORESTCL_BENCH_QUICK: counts and 1 spp only, no CPU comparison (for trying changes).
    let quick = std::env::var_os("FORESTCL_BENCH_QUICK").is_some();
    let mut series = Vec::new();
    let mut relit = Vec::new();
    let mut rate = [[0.0f64; 2]; 2];
    let mut prep = prepared(single);
    let mut runs: Vec<(String, Prepared)> = Vec::new();
    let tris = prep.instanced_triangles();
    println!("single catalpa: {tris} triangles");
    runs.push(("single".into(), prep));
    prep = prepared(canopy);
    println!(
        "canopy (scenes/canopy100m.toml): {} instances, {:.1} M instanced triangles, global grid on",
        prep.scene().instances.len(),
        prep.instanced_triangles() as f64 / 1e6
    );
    runs.push(("canopy".into(), prep));
    println!("traversal counts (counting kernel, 512 x 512, 1 spp, sun 12 of 24):");
    for (name, prep) in runs.iter_mut() {
        traversal_counts(name, prep, &mut csv);
    }
    println!("trace alone, the same rays (1 spp, sun 12; median of 7): the OpenCL packet kernel (with ray upload and hit read-back) against obvhs's two-level CPU traversal (rayon, all cores); hits agree:");
    let mut speedup = Vec::new();
    for (name, prep) in runs.iter() {
        let r = trace_comparison(prep);
        for (k, kind) in ["camera", "shadow"].into_iter().enumerate() {
            let m = |s: f64| r.rays[k] as f64 / s / 1e6;
            let x = r.obvhs[k] / r.kernel[k];
            println!(
                "  {name:>6} {kind}: kernel {:.4} s ({:.2} Mrays/s), obvhs {:.4} s ({:.2} Mrays/s): kernel {x:.2}x",
                r.kernel[k],
                m(r.kernel[k]),
                r.obvhs[k],
                m(r.obvhs[k])
            );
            csv += &format!(
                "kernel trace,{name} {kind},{:.5},s\nobvhs two-level trace,{name} {kind},{:.5},s\nkernel/obvhs speed,{name} {kind},{x:.3},1\n",
                r.kernel[k], r.obvhs[k]
            );
        }
        let both = (r.obvhs[0] + r.obvhs[1]) / (r.kernel[0] + r.kernel[1]);
        println!("  {name:>6} camera + shadow: kernel {both:.2}x obvhs (target >= 1.5 for the single tree)");
        csv += &format!("kernel/obvhs speed,{name} camera+shadow,{both:.3},1\n");
        speedup.push(both);
    }
    println!("512 x 512, mean over the 24 suns of the paper's path (frame, trace, shade seconds; Mrays/s of camera + shadow rays over trace time):");
    for (k, (name, prep)) in runs.iter_mut().enumerate() {
        for (s, spp) in [1u32, 4]
            .into_iter()
            .enumerate()
            .take(if quick { 1 } else { 2 })
        {
            // Relit: the camera's hits kept from the warm-up frame, shadow rays traced per sun.
            let r = protocol(prep, spp, true);
            let (f, tr) = (mean_of(&r, |x| x.0), mean_of(&r, |x| x.1));
            println!("  {name:>6} {spp} spp, relit (camera hits kept, shadow rays traced): frame {f:.3} s (trace {tr:.3})");
            csv += &format!(
                "relit frame,{name} {spp} spp,{f:.4},s\nrelit trace,{name} {spp} spp,{tr:.4},s\n"
            );
            relit.push(along_path(format!("{name} {spp} spp relit (s)"), &r));
            let r = protocol(prep, spp, false);
            let (f, tr, sh) = (
                mean_of(&r, |x| x.0),
                mean_of(&r, |x| x.1),
                mean_of(&r, |x| x.2),
            );
            let rays: u64 = r.iter().map(|x| x.3).sum();
            let trace_total: f64 = r.iter().map(|x| x.1).sum();
            rate[k][s] = rays as f64 / trace_total / 1e6;
            let (lo, hi) = r
                .iter()
                .fold((f64::MAX, 0.0f64), |(a, b), x| (a.min(x.0), b.max(x.0)));
            let paper = match (k, spp) {
                (0, 1) => "0.072",
                (0, _) => "0.258",
                (_, 1) => "0.259",
                _ => "-",
            };
            println!(
                "  {name:>6} {spp} spp: frame {f:.3} s (min {lo:.3}, max {hi:.3}; trace {tr:.3}, shade {sh:.3}); {:.2} Mrays/s; paper (Tesla) {paper} s",
                rate[k][s]
            );
            csv += &format!(
                "frame,{name} {spp} spp,{f:.4},s\ntrace,{name} {spp} spp,{tr:.4},s\nshade,{name} {spp} spp,{sh:.4},s\nmrays,{name} {spp} spp,{:.3},Mrays/s\n",
                rate[k][s]
            );
            series.push(along_path(format!("{name} {spp} spp (s)"), &r));
        }
    }
    for (s, spp) in [1, 4]
        .into_iter()
        .enumerate()
        .take(if quick { 1 } else { 2 })
    {
        let ratio = rate[1][s] / rate[0][s];
        println!("  canopy / single tree rays per second at {spp} spp: {ratio:.2} (target >= 0.5)");
        csv += &format!("ratio,canopy/single Mrays {spp} spp,{ratio:.3},1\n");
    }
    let dir = root.join("target/bench");
    std::fs::create_dir_all(&dir).unwrap();
    if quick {
        report_steal(&steal, &mut csv);
        std::fs::write(dir.join("render-quick.csv"), csv).unwrap();
        return;
    }
    series.extend(relit);
    let colours = [
        "#2166ac", "#67a9cf", "#b2182b", "#ef8a62", "#1b7837", "#7fbf7b", "#762a83", "#c2a5cf",
    ];
    let plot: Vec<forestcl::io::svg::Series> = series
        .iter()
        .zip(colours)
        .map(|((label, points), colour)| forestcl::io::svg::Series {
            label,
            colour,
            points: points.clone(),
            dots: false,
        })
        .collect();
    let svg = forestcl::io::svg::log_plot(
        "seconds per 512 x 512 frame along the paper's 24-sun path",
        "sun position",
        "seconds",
        &plot,
    );
    std::fs::write(dir.join("render.svg"), svg).unwrap();
    let prep = runs.swap_remove(0).1;
    // obvhs native traversal of the same camera rays (1 spp), BVH2 and CWBVH.
    let (batch, _) = primary_rays(prep.camera(), Tile::whole(512, 512), 512, 512, 1, 1);
    let rays: Vec<Ray> = (0..batch.n)
        .map(|i| {
            let (o, d, t) = batch.get(i);
            Ray::new(o, d, 0.0, t)
        })
        .collect();
    let m = &prep.scene().models[0].geometry.mesh;
    let otris: Vec<obvhs::triangle::Triangle> = (0..m.triangles.len())
        .map(|t| {
            let [a, b, c] = m.triangle(t).map(|p| p.as_vec3().into());
            obvhs::triangle::Triangle {
                v0: a,
                v1: b,
                v2: c,
            }
        })
        .collect();
    let mut dt = Duration::ZERO;
    let t = Instant::now();
    let bvh2 = obvhs::bvh2::builder::build_bvh2_from_tris(
        &otris,
        obvhs::BvhBuildParams::medium_build(),
        &mut dt,
    );
    let b2_build = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let cw = obvhs::cwbvh::builder::build_cwbvh_from_tris(
        &otris,
        obvhs::BvhBuildParams::medium_build(),
        &mut dt,
    );
    let cw_build = t.elapsed().as_secs_f64();
    let time = |f: &(dyn Fn(&Ray) -> f32 + Sync)| {
        let mut v = Vec::new();
        for _ in 0..5 {
            let t = Instant::now();
            let s: f32 = rays.par_iter().map(f).filter(|t| t.is_finite()).sum();
            std::hint::black_box(s);
            v.push(t.elapsed().as_secs_f64());
        }
        median(v)
    };
    let b2 = time(&|r| {
        let mut h = RayHit::none();
        bvh2.ray_traverse(*r, &mut h, |r, i| {
            otris[bvh2.primitive_indices[i] as usize].intersect(r)
        });
        h.t
    });
    let cwt = time(&|r| {
        let mut h = RayHit::none();
        cw.ray_traverse(*r, &mut h, |r, i| {
            otris[cw.primitive_indices[i] as usize].intersect(r)
        });
        h.t
    });
    let t = Instant::now();
    let grid = Grid::build(&otris, 2.0);
    let grid_build = t.elapsed().as_secs_f64();
    let gt = time(&|r| grid.trace(&otris, r));
    let agree = rays
        .par_iter()
        .filter(|r| {
            let mut h = RayHit::none();
            bvh2.ray_traverse(**r, &mut h, |r, i| {
                otris[bvh2.primitive_indices[i] as usize].intersect(r)
            });
            let g = grid.trace(&otris, r);
            // obvhs leaves t at the ray's tmax (1e30) on a miss.
            let miss = |t: f32| t >= 1e29;
            (miss(g) && miss(h.t)) || (g - h.t).abs() <= 1e-4 * h.t.max(1.0)
        })
        .count();
    assert!(
        agree * 1000 >= rays.len() * 999,
        "grid and BVH disagree on {} rays",
        rays.len() - agree
    );
    let n = rays.len() as f64;
    println!(
        "  uniform grid (the paper's per-model structure), same rays, CPU: {:.3} s ({:.2} Mrays/s, {}x{}x{} cells, build {grid_build:.2} s)",
        gt,
        n / gt / 1e6,
        grid.res[0],
        grid.res[1],
        grid.res[2]
    );
    csv += &format!("uniform grid,camera,{:.3},Mrays/s\n", n / gt / 1e6);
    println!("  obvhs CPU, camera rays only: BVH2 {:.3} s ({:.2} Mrays/s, build {b2_build:.2} s), CWBVH {:.3} s ({:.2} Mrays/s, build {cw_build:.2} s)", b2, n / b2 / 1e6, cwt, n / cwt / 1e6);
    csv += &format!(
        "obvhs bvh2,camera,{:.3},Mrays/s\nobvhs cwbvh,camera,{:.3},Mrays/s\n",
        n / b2 / 1e6,
        n / cwt / 1e6
    );
    report_steal(&steal, &mut csv);
    std::fs::write(dir.join("render.csv"), csv).unwrap();
}

/// Prints and records the CPU share the host took for other guests during the run.
fn report_steal(steal: &Steal, csv: &mut String) {
    if let Some(s) = steal.share() {
        println!(
            "  CPU time stolen by the host during the run: {:.1} % (times above are slower by about that much or more)",
            100.0 * s
        );
        *csv += &format!("machine,cpu steal,{:.4},1\n", s);
    }
}
