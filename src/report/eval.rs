//! `forestcl eval`: the relit image's error against the reference path tracer, against run
//! time. The reference is rendered once per sun elevation (and a second seed, for its own
//! noise), cached in the output folder by its state file; then each configuration of the grid
//! is baked (cached too) and rendered, and compared on plant pixels.
//!
//! The grid varies one factor at a time around the scene's own settings (a star design: the
//! factors' effects are what a user chooses between, and a full factorial of 3 x 2 x 2 x 2 x
//! 2 x 2 bakes would take hours on a small machine): lattice size, transport, solver tolerance,
//! global grid, compression threshold, rays per pixel.

use std::collections::BTreeMap;
use std::fmt::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use crate::cl::Runtime;
use crate::config::CompressMode;
use crate::error::{Error, Result};
use crate::io::atomic::write_atomic;
use crate::io::srgb::luminance;
use crate::io::svg::{log_plot, Series};
use crate::lattice::omega::Transport;
use crate::pathtrace::accum::{Accum, RunKey};
use crate::pathtrace::progressive::{run_here, RunPlan};
use crate::pathtrace::{CameraSampling, PathSettings, PathTracer};
use crate::pipeline::Cache;
use crate::render::camera::Camera;
use crate::render::job::{default_tiles, frame_lights, prepare, FrameSpec};
use crate::render::layout::{CH_DIRECT, CH_INDIRECT, CH_INSTANCE, CH_LEAF, CH_RGB, SHADE_CHANNELS};
use crate::render::pixels::Pixels;
use crate::scene::Scene;

/// One configuration: the scene's settings with these changed (None: the scene's).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EvalConfig {
    pub label: String,
    pub size: Option<usize>,
    pub transport: Option<Transport>,
    pub tolerance: Option<f64>,
    pub global: Option<bool>,
    /// Bake the ground into the lattices (`[bake] ground`).
    pub ground: Option<bool>,
    /// Store and shade with flux vectors (`[bake] moments`).
    pub moments: Option<bool>,
    /// Compress every bake at this threshold.
    pub threshold: Option<f32>,
    pub spp: u32,
}

impl EvalConfig {
    fn named(label: &str) -> Self {
        EvalConfig {
            label: label.into(),
            spp: 1,
            ..Default::default()
        }
    }

    /// Sets `s` to `base` (its models' bake settings and its config) with this configuration
    /// applied.
    pub fn apply(&self, s: &mut Scene, base: &Settings) {
        s.config = base.config.clone();
        for (m, b) in s.models.iter_mut().zip(&base.bakes) {
            m.bake = b.clone();
        }
        for b in s
            .models
            .iter_mut()
            .map(|m| &mut m.bake)
            .chain([&mut s.config.bake])
        {
            if let Some(n) = self.size {
                b.size = n;
            }
            if let Some(t) = self.transport {
                b.solver.transport = t;
            }
            if let Some(t) = self.tolerance {
                b.solver.tolerance = t;
            }
            if let Some(m) = self.moments {
                b.moments = m;
            }
            if let Some(g) = self.ground {
                b.ground = g;
                if !g {
                    b.ground_albedo = None;
                }
            }
        }
        if let Some(g) = self.global {
            s.config.lighting.global = Some(g);
        }
        if let Some(t) = self.threshold {
            s.config.compression.mode = CompressMode::On;
            s.config.compression.threshold = t as f64;
        }
    }
}

/// What [`EvalConfig::apply`] changes, as the scene had it.
pub struct Settings {
    pub config: crate::config::Config,
    pub bakes: Vec<crate::config::BakeSettings>,
}

impl Settings {
    pub fn of(s: &Scene) -> Self {
        Settings {
            config: s.config.clone(),
            bakes: s.models.iter().map(|m| m.bake.clone()).collect(),
        }
    }
}

/// The default grid: the scene as it is, then one factor changed at a time.
pub fn default_grid(base: &Scene) -> Vec<EvalConfig> {
    let size = base.config.bake.size;
    let tol = base.config.bake.solver.tolerance;
    let mut g = vec![EvalConfig::named("scene")];
    for n in [32, 64, 128].into_iter().filter(|&n| n != size) {
        g.push(EvalConfig {
            size: Some(n),
            ..EvalConfig::named(&format!("lattice {n}"))
        });
    }
    g.push(EvalConfig {
        transport: Some(match base.config.bake.solver.transport {
            Transport::Absorbing => Transport::Seed,
            Transport::Seed => Transport::Absorbing,
        }),
        ..EvalConfig::named("other transport")
    });
    g.push(EvalConfig {
        tolerance: Some(tol * 10.0),
        ..EvalConfig::named("tolerance x10")
    });
    g.push(EvalConfig {
        global: Some(false),
        ..EvalConfig::named("global grid off")
    });
    if base.config.bake.ground && base.config.ground.enabled {
        g.push(EvalConfig {
            ground: Some(false),
            ..EvalConfig::named("ground not baked")
        });
    }
    g.push(EvalConfig {
        moments: Some(!base.config.bake.moments),
        ..EvalConfig::named(if base.config.bake.moments {
            "no flux vectors"
        } else {
            "flux vectors"
        })
    });
    g.push(EvalConfig {
        threshold: Some(0.02),
        ..EvalConfig::named("compressed 0.02")
    });
    g.push(EvalConfig {
        spp: 4,
        ..EvalConfig::named("4 rays per pixel")
    });
    g
}

/// Errors of an image against the reference, on pixels where both see a plant.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Metrics {
    /// Sum of indirect luminance over the reference's.
    pub indirect_ratio: f64,
    /// RMSE of indirect luminance per pixel, relative to the reference's mean.
    pub indirect_rmse: f64,
    /// The same on sums over 8 x 8 blocks of pixels.
    pub indirect_rmse_8x8: f64,
    /// RMSE of beauty luminance per pixel, relative to the reference's mean.
    pub beauty_rmse: f64,
    /// The same on sums over 8 x 8 blocks.
    pub beauty_rmse_8x8: f64,
    /// Sum of direct luminance over the reference's (1 when camera, sun and units agree).
    pub direct_ratio: f64,
    pub plant_pixels: usize,
    /// The indirect ratio on pixels whose samples mostly hit leaves, and on the rest (bark);
    /// None where no such pixel is in view.
    pub leaf_indirect_ratio: Option<f64>,
    pub bark_indirect_ratio: Option<f64>,
    /// Plant pixels that are mostly bark.
    pub bark_pixels: usize,
    /// The indirect ratio on sunlit plant pixels (render's direct layer > 0) and on shaded
    /// ones: how well the lit/shaded contrast of indirect light is kept.
    pub lit_indirect_ratio: Option<f64>,
    pub shaded_indirect_ratio: Option<f64>,
    /// Per scene instance in view: its indirect ratio.
    pub per_instance: BTreeMap<usize, f64>,
}

/// Compares `img` with `reference` (same size).
pub fn compare(img: &Pixels, reference: &Pixels) -> Metrics {
    let (w, h) = (img.w as usize, img.h as usize);
    let lum = |p: &Pixels, k: usize, c: usize| luminance(&p.data[k * SHADE_CHANNELS + c..][..3]);
    let (mut si, mut sr, mut e2i, mut e2b, mut sb, mut n) = (0.0, 0.0, 0.0, 0.0, 0.0, 0usize);
    let (mut sdf, mut sdr) = (0.0, 0.0);
    let mut blocks: BTreeMap<(usize, usize), (f64, f64, f64, f64)> = BTreeMap::new();
    let mut inst: BTreeMap<usize, (f64, f64)> = BTreeMap::new();
    // [leaf, bark] and [lit, shaded]: render and reference indirect sums, pixels.
    let mut class = [(0.0, 0.0, 0usize); 2];
    let mut light = [(0.0, 0.0, 0usize); 2];
    for k in 0..w * h {
        let id = reference.data[k * SHADE_CHANNELS + CH_INSTANCE];
        if id <= 0.0 || img.data[k * SHADE_CHANNELS + CH_INSTANCE] != id {
            continue;
        }
        let (fi, ri) = (lum(img, k, CH_INDIRECT), lum(reference, k, CH_INDIRECT));
        let (fb, rb) = (lum(img, k, CH_RGB), lum(reference, k, CH_RGB));
        si += fi;
        sr += ri;
        e2i += (fi - ri).powi(2);
        e2b += (fb - rb).powi(2);
        sb += rb;
        sdf += lum(img, k, CH_DIRECT);
        sdr += lum(reference, k, CH_DIRECT);
        n += 1;
        let b = blocks.entry(((k % w) / 8, (k / w) / 8)).or_default();
        (b.0, b.1, b.2, b.3) = (b.0 + fi, b.1 + ri, b.2 + fb, b.3 + rb);
        let e = inst.entry(id as usize - 1).or_default();
        (e.0, e.1) = (e.0 + fi, e.1 + ri);
        // Through render's camera samples both see the same first hits.
        let c = &mut class[usize::from(img.data[k * SHADE_CHANNELS + CH_LEAF] < 0.5)];
        (c.0, c.1, c.2) = (c.0 + fi, c.1 + ri, c.2 + 1);
        let c = &mut light[usize::from(lum(img, k, CH_DIRECT) <= 0.0)];
        (c.0, c.1, c.2) = (c.0 + fi, c.1 + ri, c.2 + 1);
    }
    let class_ratio = |c: (f64, f64, usize)| (c.2 > 0).then(|| c.0 / c.1.max(1e-30));
    let nf = n.max(1) as f64;
    let nb = blocks.len().max(1) as f64;
    let block_rmse = |e2: f64, total: f64| (e2 / nb).sqrt() / (total / nb).max(1e-30);
    let ind_e2: f64 = blocks.values().map(|b| (b.0 - b.1).powi(2)).sum();
    let beauty_e2: f64 = blocks.values().map(|b| (b.2 - b.3).powi(2)).sum();
    Metrics {
        indirect_ratio: si / sr.max(1e-30),
        indirect_rmse: (e2i / nf).sqrt() / (sr / nf).max(1e-30),
        indirect_rmse_8x8: block_rmse(ind_e2, sr),
        beauty_rmse: (e2b / nf).sqrt() / (sb / nf).max(1e-30),
        beauty_rmse_8x8: block_rmse(beauty_e2, sb),
        direct_ratio: sdf / sdr.max(1e-30),
        plant_pixels: n,
        leaf_indirect_ratio: class_ratio(class[0]),
        bark_indirect_ratio: class_ratio(class[1]),
        bark_pixels: class[1].2,
        lit_indirect_ratio: class_ratio(light[0]),
        shaded_indirect_ratio: class_ratio(light[1]),
        per_instance: inst
            .into_iter()
            .map(|(k, (f, r))| (k, f / r.max(1e-30)))
            .collect(),
    }
}

/// The reference's own error at a sun elevation: a second seed against the first.
pub type Noise = (f64, Metrics);

/// What to evaluate.
#[derive(Clone, Debug, PartialEq)]
pub struct EvalPlan {
    pub width: u32,
    pub height: u32,
    pub elevations: Vec<f64>,
    /// Reference samples per pixel.
    pub spp: u32,
    pub max_depth: u32,
    /// Frames rendered per measurement (median time).
    pub repeat: usize,
}

#[derive(Clone, Debug)]
pub struct EvalRow {
    pub config: String,
    pub elevation: f64,
    pub bake_s: f64,
    /// Whether `bake_s` was measured now (false: recalled from an earlier run's log).
    pub bake_measured: bool,
    pub frame_s: f64,
    pub bake_mb: f64,
    pub m: Metrics,
}

fn frame(scene: &Scene, p: &EvalPlan, el: f64, seed: u64, spp: u32) -> FrameSpec {
    FrameSpec {
        width: p.width,
        height: p.height,
        spp,
        seed,
        sun_azimuth: scene.config.sun.azimuth,
        sun_elevation: el,
    }
}

/// The reference at elevation `el` with path seed `seed`, through the camera samples of a
/// render at `rpp` rays per pixel (seed 1), rendered or resumed from `dir`.
#[allow(clippy::too_many_arguments)]
pub fn reference(
    rt: &Arc<Runtime>,
    scene: &Scene,
    accel: &crate::accel::Accel,
    p: &EvalPlan,
    el: f64,
    rpp: u32,
    seed: u64,
    dir: &Path,
) -> Result<Accum> {
    let f = frame(scene, p, el, seed, 1);
    let s = PathSettings::for_scene(
        scene,
        p.max_depth,
        seed,
        CameraSampling::Render { spp: rpp, seed: 1 },
    );
    let key = RunKey::new(scene, accel, &f, &s);
    let out = dir.join(format!(
        "reference-el{el}-rpp{rpp}-seed{seed}-{}.exr",
        key.scene
    ));
    let mut pt = PathTracer::new(rt, accel, &frame_lights(scene, &f))?;
    // eval's own cache: a state it cannot resume (another version's) is made again.
    let stale = crate::pathtrace::accum::Accum::resume(
        &crate::pathtrace::progressive::state_path(&out),
        &key,
    )
    .is_err();
    let plan = RunPlan {
        spp: p.spp,
        checkpoint: p.spp.min(32),
        time_budget: None,
        tile: 64,
        restart: stale,
    };
    run_here(&mut pt, &Camera::for_scene(scene), key, &s, &plan, &out)
}

/// Bake seconds measured by earlier runs, per configuration (bakes are cached, so a later run
/// would otherwise report only the load).
fn bake_log(dir: &Path) -> BTreeMap<String, f64> {
    std::fs::read(dir.join("bake-seconds.json"))
        .ok()
        .and_then(|b| serde_json::from_slice(&b).ok())
        .unwrap_or_default()
}

/// Runs the grid on `scene` (given back as it came); `on_step(what)` is told as each step
/// starts.
pub fn evaluate(
    rt: &Arc<Runtime>,
    scene: Scene,
    grid: &[EvalConfig],
    p: &EvalPlan,
    dir: &Path,
    on_step: &mut dyn FnMut(&str),
) -> Result<(Vec<EvalRow>, Vec<Noise>)> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let mut refs = Vec::new();
    let mut noise = Vec::new();
    let base = Settings::of(&scene);
    // One build serves every reference (bake settings do not change the geometry).
    let accel = crate::accel::build(&scene)?;
    for &el in &p.elevations {
        on_step(&format!("reference, sun elevation {el}"));
        let a = reference(rt, &scene, &accel, p, el, 1, 1, dir)?.image().0;
        on_step(&format!(
            "reference noise (second seed), sun elevation {el}"
        ));
        let b = reference(rt, &scene, &accel, p, el, 1, 2, dir)?.image().0;
        // The leaf share comes from render's samples; two references have none to split by.
        let m = Metrics {
            leaf_indirect_ratio: None,
            bark_indirect_ratio: None,
            bark_pixels: 0,
            ..compare(&b, &a)
        };
        noise.push((el, m));
        refs.push(a);
    }
    // Configurations at other rays per pixel are compared through their own camera samples.
    let mut refs_at: BTreeMap<u32, Vec<Pixels>> = BTreeMap::new();
    refs_at.insert(1, refs);
    for c in grid.iter().filter(|c| c.spp != 1) {
        if refs_at.contains_key(&c.spp) {
            continue;
        }
        let mut v = Vec::new();
        for &el in &p.elevations {
            on_step(&format!(
                "reference at {} rays per pixel, sun elevation {el}",
                c.spp
            ));
            v.push(
                reference(rt, &scene, &accel, p, el, c.spp, 1, dir)?
                    .image()
                    .0,
            );
        }
        refs_at.insert(c.spp, v);
    }
    let mut log = bake_log(dir);
    let mut rows = Vec::new();
    let mut scene = Some(scene);
    for c in grid {
        on_step(&format!("{}: bake", c.label));
        let mut s = scene.take().expect("given back below");
        c.apply(&mut s, &base);
        // Each configuration bakes into a cache of its own, so its bake seconds are what it
        // costs from scratch (a shared cache would let it load another's files).
        let cache = Cache::at(
            dir.join("cache")
                .join(crate::pipeline::cache::safe_name(&c.label)),
        );
        let mut prep = prepare(rt, s, &cache.dir, |_, _, _| {})?;
        // Frame seconds here are a frame's whole cost: its camera rays traced each time.
        prep.set_keep_camera_hits(false);
        let baked = prep.bakes().iter().flatten().any(|b| b.baked)
            || prep.global().is_some_and(|g| g.solves > 0);
        let (_, bake_now) = prep.seconds();
        if baked {
            log.insert(c.label.clone(), bake_now);
        }
        let bake_s = log.get(&c.label).copied().unwrap_or(bake_now);
        let bake_mb = prep
            .bakes()
            .iter()
            .flatten()
            .map(|b| b.bake.bytes())
            .sum::<usize>() as f64
            / (1024.0 * 1024.0);
        for (&el, r) in p.elevations.iter().zip(&refs_at[&c.spp]) {
            on_step(&format!("{}: sun elevation {el}", c.label));
            let f = frame(prep.scene(), p, el, 1, c.spp);
            let list = default_tiles(f.width, f.height);
            let mut times = Vec::new();
            let mut img = None;
            for _ in 0..p.repeat.max(1) {
                let t = Instant::now();
                img = Some(prep.render(&f, &list, |_| {})?.0);
                times.push(t.elapsed().as_secs_f64());
            }
            times.sort_by(|a, b| a.total_cmp(b));
            rows.push(EvalRow {
                config: c.label.clone(),
                elevation: el,
                bake_s,
                bake_measured: baked,
                frame_s: times[times.len() / 2],
                bake_mb,
                m: compare(img.as_ref().expect("rendered"), r),
            });
        }
        scene = Some(prep.into_scene());
    }
    let json = serde_json::to_vec_pretty(&log).expect("bake log serialises");
    write_atomic(&dir.join("bake-seconds.json"), &json)?;
    Ok((rows, noise))
}

/// Per configuration: mean over elevations of (bake + frame seconds, 8 x 8 indirect error).
fn cost_and_error(rows: &[EvalRow]) -> Vec<(String, f64, f64)> {
    // Per configuration, in grid order: sums and the count of its rows.
    let mut out: Vec<(String, f64, f64, usize)> = Vec::new();
    for r in rows {
        let i = match out.iter().position(|o| o.0 == r.config) {
            Some(i) => i,
            None => {
                out.push((r.config.clone(), 0.0, 0.0, 0));
                out.len() - 1
            }
        };
        let o = &mut out[i];
        (o.1, o.2, o.3) = (
            o.1 + r.bake_s + r.frame_s,
            o.2 + r.m.indirect_rmse_8x8,
            o.3 + 1,
        );
    }
    out.into_iter()
        .map(|(name, cost, err, k)| (name, cost / k as f64, err / k as f64))
        .collect()
}

/// The configurations no other beats in both run time and error.
pub fn pareto(points: &[(String, f64, f64)]) -> Vec<String> {
    points
        .iter()
        .filter(|a| {
            !points
                .iter()
                .any(|b| b.1 <= a.1 && b.2 <= a.2 && (b.1 < a.1 || b.2 < a.2))
        })
        .map(|a| a.0.clone())
        .collect()
}

/// Writes eval.csv, instances.csv, eval.svg and eval.md into `dir`.
pub fn write(
    dir: &Path,
    title: &str,
    rows: &[EvalRow],
    noise: &[Noise],
    p: &EvalPlan,
) -> Result<PathBuf> {
    let noise_at = |el: f64| noise.iter().find(|n| n.0 == el).map(|n| &n.1);
    let mut csv = String::from("config,elevation,bake_s,bake_measured,frame_s,bake_mb,plant_pixels,direct_ratio,indirect_ratio,indirect_rmse,indirect_rmse_8x8,beauty_rmse,beauty_rmse_8x8,ratio_below_noise,rmse_8x8_below_noise,leaf_indirect_ratio,bark_indirect_ratio,bark_pixels,lit_indirect_ratio,shaded_indirect_ratio\n");
    let mut inst = String::from("config,elevation,instance,indirect_ratio\n");
    for r in rows {
        let nz = noise_at(r.elevation);
        let below_ratio =
            nz.is_some_and(|n| (r.m.indirect_ratio - 1.0).abs() <= (n.indirect_ratio - 1.0).abs());
        let below_rmse = nz.is_some_and(|n| r.m.indirect_rmse_8x8 <= n.indirect_rmse_8x8);
        let _ = writeln!(
            csv,
            "{},{},{:.3},{},{:.4},{:.2},{},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{},{},{},{},{},{},{}",
            r.config,
            r.elevation,
            r.bake_s,
            r.bake_measured,
            r.frame_s,
            r.bake_mb,
            r.m.plant_pixels,
            r.m.direct_ratio,
            r.m.indirect_ratio,
            r.m.indirect_rmse,
            r.m.indirect_rmse_8x8,
            r.m.beauty_rmse,
            r.m.beauty_rmse_8x8,
            below_ratio,
            below_rmse,
            opt4(r.m.leaf_indirect_ratio),
            opt4(r.m.bark_indirect_ratio),
            r.m.bark_pixels,
            opt4(r.m.lit_indirect_ratio),
            opt4(r.m.shaded_indirect_ratio)
        );
        for (k, v) in &r.m.per_instance {
            let _ = writeln!(inst, "{},{},{k},{v:.4}", r.config, r.elevation);
        }
    }
    for (el, n) in noise {
        let _ = writeln!(
            csv,
            "reference noise (seed 2 vs 1),{el},0,false,0,0,{},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},,,{},{},{},{},{}",
            n.plant_pixels,
            n.direct_ratio,
            n.indirect_ratio,
            n.indirect_rmse,
            n.indirect_rmse_8x8,
            n.beauty_rmse,
            n.beauty_rmse_8x8,
            opt4(n.leaf_indirect_ratio),
            opt4(n.bark_indirect_ratio),
            n.bark_pixels,
            opt4(n.lit_indirect_ratio),
            opt4(n.shaded_indirect_ratio)
        );
    }
    let csv_path = dir.join("eval.csv");
    write_atomic(&csv_path, csv.as_bytes())?;
    write_atomic(&dir.join("instances.csv"), inst.as_bytes())?;
    let pts = cost_and_error(rows);
    let front = pareto(&pts);
    let mut on: Vec<(f64, f64)> = pts
        .iter()
        .filter(|p| front.contains(&p.0))
        .map(|p| (p.1, p.2))
        .collect();
    on.sort_by(|a, b| a.0.total_cmp(&b.0));
    let svg = log_plot(
        title,
        "seconds: bake + one frame (mean over sun elevations)",
        "indirect RMSE on 8 x 8 blocks / mean",
        &[
            Series {
                label: "configurations",
                colour: "#2471a3",
                points: pts.iter().map(|p| (p.1, p.2)).collect(),
                dots: true,
            },
            Series {
                label: "Pareto front",
                colour: "#c0392b",
                points: on,
                dots: false,
            },
        ],
    );
    write_atomic(&dir.join("eval.svg"), svg.as_bytes())?;
    let mut md = format!(
        "# {title}\n\nReference: {} paths per pixel, at most {} bounces, {} x {}, sun elevations {:?}. Errors on pixels where render and reference see the same plant.\n\n| config | bake s | frame s | direct ratio | indirect ratio | leaf / bark indirect ratio | lit / shaded indirect ratio | indirect RMSE | indirect RMSE 8x8 | beauty RMSE | beauty RMSE 8x8 | Pareto |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n",
        p.spp, p.max_depth, p.width, p.height, p.elevations
    );
    for (name, _, err) in &pts {
        let mine: Vec<&EvalRow> = rows.iter().filter(|r| &r.config == name).collect();
        let k = mine.len().max(1) as f64;
        let avg = |f: fn(&EvalRow) -> f64| mine.iter().map(|r| f(r)).sum::<f64>() / k;
        let _ = writeln!(
            md,
            "| {name} | {:.1} | {:.3} | {:.3} | {:.3} | {} / {} | {} / {} | {:.3} | {err:.3} | {:.3} | {:.3} | {} |",
            avg(|r| r.bake_s),
            avg(|r| r.frame_s),
            avg(|r| r.m.direct_ratio),
            avg(|r| r.m.indirect_ratio),
            opt3(mean_of(&mine, |r| r.m.leaf_indirect_ratio)),
            opt3(mean_of(&mine, |r| r.m.bark_indirect_ratio)),
            opt3(mean_of(&mine, |r| r.m.lit_indirect_ratio)),
            opt3(mean_of(&mine, |r| r.m.shaded_indirect_ratio)),
            avg(|r| r.m.indirect_rmse),
            avg(|r| r.m.beauty_rmse),
            avg(|r| r.m.beauty_rmse_8x8),
            if front.contains(name) { "yes" } else { "" }
        );
    }
    md += "\n| reference noise (seed 2 vs seed 1) | sun elevation | indirect ratio | indirect RMSE 8x8 | beauty RMSE | beauty RMSE 8x8 |\n|---|---|---|---|---|---|\n";
    for (el, n) in noise {
        let _ = writeln!(
            md,
            "| | {el} | {:.3} | {:.3} | {:.3} | {:.3} |",
            n.indirect_ratio, n.indirect_rmse_8x8, n.beauty_rmse, n.beauty_rmse_8x8
        );
    }
    md += "\nErrors at or below the reference noise are flagged in eval.csv (`*_below_noise`): they cannot be told from zero at this sample count.\n";
    write_atomic(&dir.join("eval.md"), md.as_bytes())?;
    Ok(csv_path)
}

/// Mean of the rows' values that exist.
fn mean_of(rows: &[&EvalRow], f: fn(&EvalRow) -> Option<f64>) -> Option<f64> {
    let v: Vec<f64> = rows.iter().filter_map(|r| f(r)).collect();
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

fn opt4(v: Option<f64>) -> String {
    v.map(|v| format!("{v:.4}")).unwrap_or_default()
}

/// A ratio to three decimals, "-" where there is none.
pub fn opt3(v: Option<f64>) -> String {
    v.map(|v| format!("{v:.3}")).unwrap_or_else(|| "-".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pareto_keeps_only_the_undominated() {
        let p = |n: &str, c: f64, e: f64| (n.to_string(), c, e);
        let pts = [
            p("a", 1.0, 0.5),
            p("b", 2.0, 0.2),
            p("c", 3.0, 0.3),
            p("d", 0.5, 0.9),
        ];
        assert_eq!(pareto(&pts), ["a", "b", "d"]);
    }

    #[test]
    fn an_image_compared_with_itself_is_exact() {
        let mut px = Pixels::new(16, 8);
        for (k, p) in px.data.chunks_mut(SHADE_CHANNELS).enumerate() {
            p[CH_INDIRECT..CH_INDIRECT + 3].copy_from_slice(&[0.1; 3]);
            p[CH_RGB] = 0.5;
            p[CH_INSTANCE] = 1.0 + (k % 2) as f32;
        }
        let m = compare(&px, &px);
        assert_eq!(
            (m.indirect_ratio, m.indirect_rmse, m.indirect_rmse_8x8),
            (1.0, 0.0, 0.0)
        );
        assert_eq!(m.plant_pixels, 128);
        let mut twice = px.clone();
        for p in twice.data.chunks_mut(SHADE_CHANNELS) {
            p[CH_INDIRECT..CH_INDIRECT + 3]
                .iter_mut()
                .for_each(|v| *v *= 2.0);
        }
        let m = compare(&twice, &px);
        assert!((m.indirect_ratio - 2.0).abs() < 1e-9, "{m:?}");
        // Twice the light everywhere: an error of one mean, per pixel and per block.
        assert!((m.indirect_rmse - 1.0).abs() < 1e-6 && (m.indirect_rmse_8x8 - 1.0).abs() < 1e-6);
        assert_eq!(m.per_instance.len(), 2);
    }
}
