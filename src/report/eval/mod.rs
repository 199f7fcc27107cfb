//! `forestcl eval`: the relit image's error against the reference path tracer, against run
//! time. Each light is judged on its own (the sun alone at each elevation, the sky alone, and
//! both as the scene mixes them), so that errors of one cannot hide those of the other. The
//! references (and a second seed per case, for their own noise) are cached in the output folder
//! by their state files; then each configuration of the grid is baked (cached too), rendered
//! under every light and compared per band on plant pixels, their classes and the ground. The
//! ground's part of the light is the difference of the scene with the ground and without it,
//! in render and reference alike.
//!
//! The grid varies one factor at a time around the scene's own settings (a star design: the
//! factors' effects are what a user chooses between, and a full factorial of 3 x 2 x 2 x 2 x
//! 2 x 2 bakes would take hours on a small machine): lattice size, transport, solver tolerance,
//! global grid, compression threshold, rays per pixel.

pub mod metrics;
pub mod write;

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use crate::cl::Runtime;
use crate::config::CompressMode;
use crate::error::{Error, Result};
use crate::io::atomic::write_atomic;
use crate::lattice::omega::Transport;
use crate::pathtrace::accum::{Accum, RunKey};
use crate::pathtrace::progressive::{run_here, RunPlan};
use crate::pathtrace::{CameraSampling, PathSettings, PathTracer};
use crate::pipeline::Cache;
use crate::render::camera::Camera;
use crate::render::job::{default_tiles, frame_lights, prepare, FrameSpec};
use crate::render::pixels::Pixels;
use crate::scene::Scene;

pub use metrics::{compare, Classes, Metrics, Sums};
pub use write::{opt3, pareto, write};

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
    /// Take the ground out of the scene (render and reference): with the scene's own rows,
    /// this gives the ground's part of the light.
    pub no_ground: bool,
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
            if let Some(g) = self.ground.or(self.no_ground.then_some(false)) {
                b.ground = g;
                if !g {
                    b.ground_albedo = None;
                }
            }
        }
        if self.no_ground {
            s.config.ground.enabled = false;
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

/// Which light a case is lit by. The bakes serve all three: only the frame's scales change.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Light {
    /// The sun alone: its direct light and what it scatters (`ambient` 0).
    Sun,
    /// The sky alone (`indirect` 0, no direct sun); one case, whatever the sun's elevation.
    Sky,
    /// Both, at the scene's own scales.
    Mixed,
}

impl Light {
    pub const ALL: [Light; 3] = [Light::Sun, Light::Sky, Light::Mixed];

    pub fn label(self) -> &'static str {
        match self {
            Light::Sun => "sun",
            Light::Sky => "sky",
            Light::Mixed => "sun+sky",
        }
    }

    /// The light a label names (`sun`, `sky`, `sun+sky` or `mixed`).
    pub fn parse(s: &str) -> Option<Light> {
        match s {
            "sun" => Some(Light::Sun),
            "sky" => Some(Light::Sky),
            "sun+sky" | "mixed" => Some(Light::Mixed),
            _ => None,
        }
    }

    /// (ambient, indirect, sun intensity) of this light, from the scene's own.
    pub fn scales(self, c: &crate::config::Config) -> (f64, f64, f64) {
        let (a, i, s) = (c.lighting.ambient, c.lighting.indirect, c.sun.intensity);
        match self {
            Light::Sun => (0.0, i, s),
            Light::Sky => (a, 0.0, 0.0),
            Light::Mixed => (a, i, s),
        }
    }

    /// Whether the scene has this light as a case of its own: the sun needs indirect
    /// sunlight, the sky ambient light, and the mix both (else it is one of the others).
    fn present(self, c: &crate::config::Config) -> bool {
        let (a, i) = (c.lighting.ambient > 0.0, c.lighting.indirect > 0.0);
        match self {
            Light::Sun => i,
            Light::Sky => a,
            Light::Mixed => a && i,
        }
    }

    fn set(self, s: &mut Scene, base: &crate::config::Config) {
        let (a, i, sun) = self.scales(base);
        s.config.set_light_scales(a, i, sun);
    }
}

/// One light at one sun elevation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Case {
    pub light: Light,
    pub elevation: f64,
}

impl Case {
    /// "sun, elevation 50", "sky".
    pub fn label(&self) -> String {
        match self.light {
            Light::Sky => "sky".into(),
            l => format!("{}, elevation {}", l.label(), self.elevation),
        }
    }
}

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
    /// The lights judged, each on its own.
    pub lights: Vec<Light>,
    /// Also render and reference the first configuration without the ground, for the ground's
    /// part of the light (when the scene has a ground).
    pub ground_part: bool,
}

impl EvalPlan {
    /// The cases of `scene`: per light it has, every elevation (the sky once, at the first).
    pub fn cases(&self, scene: &Scene) -> Vec<Case> {
        let mut out = Vec::new();
        for &light in &self.lights {
            if !light.present(&scene.config) {
                continue;
            }
            let els: &[f64] = match light {
                Light::Sky => &self.elevations[..self.elevations.len().min(1)],
                _ => &self.elevations,
            };
            out.extend(els.iter().map(|&elevation| Case { light, elevation }));
        }
        out
    }
}

#[derive(Clone, Debug)]
pub struct EvalRow {
    pub config: String,
    pub case: Case,
    pub bake_s: f64,
    /// Whether `bake_s` was measured now (false: recalled from an earlier run's log).
    pub bake_measured: bool,
    pub frame_s: f64,
    pub bake_mb: f64,
    /// A split of another configuration's light (the scene without the ground, or the ground's
    /// part), not a configuration a user would choose: left out of the Pareto front.
    pub split: bool,
    pub m: Metrics,
}

/// The references' own error in one case: a second seed against the first.
#[derive(Clone, Debug)]
pub struct Noise {
    pub case: Case,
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

/// The reference of `scene` (lit as it is set) at elevation `el` with path seed `seed`,
/// through the camera samples of a render at `rpp` rays per pixel (seed 1), rendered or
/// resumed from `dir`.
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

/// A reference's identity: without the ground, case index, rays per pixel, path seed.
type RefKey = (bool, usize, u32, u64);

/// The references the grid needs, in the order they are made.
fn needed(grid: &[EvalConfig], cases: usize) -> Vec<RefKey> {
    let mut v: Vec<RefKey> = (0..cases).map(|k| (false, k, 1, 2)).collect();
    for c in grid {
        v.extend((0..cases).map(|k| (c.no_ground, k, c.spp, 1)));
    }
    v.extend((0..cases).map(|k| (false, k, 1, 1)));
    v.sort();
    v.dedup();
    v
}

/// The steps `evaluate` reports through `on_step` for this grid and plan over `scene`.
pub fn steps(scene: &Scene, grid: &[EvalConfig], p: &EvalPlan) -> usize {
    let cases = p.cases(scene).len();
    let grid = with_splits(scene, grid, p);
    needed(&grid, cases).len() + grid.len() * (1 + cases)
}

/// The grid with the first configuration again without the ground, when the plan asks for the
/// ground's part and the scene has a ground.
fn with_splits(scene: &Scene, grid: &[EvalConfig], p: &EvalPlan) -> Vec<EvalConfig> {
    let mut g = grid.to_vec();
    if let Some(first) = grid.first() {
        if p.ground_part && scene.config.ground.enabled && !first.no_ground {
            g.push(EvalConfig {
                label: format!("{} (no ground)", first.label),
                no_ground: true,
                ..first.clone()
            });
        }
    }
    g
}

/// The world x-y boxes of the instances: ground under them is "near plants".
fn footprints(scene: &Scene) -> Vec<([f64; 2], [f64; 2])> {
    scene
        .instances
        .iter()
        .map(|i| {
            let (lo, hi) = scene.instance_bounds(i);
            ([lo.x, lo.y], [hi.x, hi.y])
        })
        .collect()
}

/// Runs the grid on `scene` (given back as it came), every configuration under every case of
/// the plan; `on_step(what)` is told as each step starts.
pub fn evaluate(
    rt: &Arc<Runtime>,
    scene: Scene,
    grid: &[EvalConfig],
    p: &EvalPlan,
    dir: &Path,
    on_step: &mut dyn FnMut(&str),
) -> Result<(Vec<EvalRow>, Vec<Noise>)> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let cases = p.cases(&scene);
    if cases.is_empty() {
        let asked: Vec<&str> = p.lights.iter().map(|l| l.label()).collect();
        return Err(Error::invalid(
            "lights",
            asked.join(","),
            "none of these lights is on in the scene ([lighting] ambient and indirect)",
        ));
    }
    let grid = with_splits(&scene, grid, p);
    let base = Settings::of(&scene);
    let feet = footprints(&scene);
    let mut scene = scene;
    // References: one acceleration build per ground variant (bake settings do not change the
    // geometry), the scene lit by each case's light.
    let mut refs: BTreeMap<RefKey, Pixels> = BTreeMap::new();
    let mut accel: [Option<crate::accel::Accel>; 2] = [None, None];
    for key @ (no_ground, k, rpp, seed) in needed(&grid, cases.len()) {
        let case = cases[k];
        on_step(&format!(
            "reference{}{}, {}{}",
            if no_ground { " without the ground" } else { "" },
            if rpp > 1 {
                format!(" at {rpp} rays per pixel")
            } else {
                String::new()
            },
            case.label(),
            if seed == 2 {
                " (second seed, for its noise)"
            } else {
                ""
            },
        ));
        scene.config = base.config.clone();
        scene.config.ground.enabled = base.config.ground.enabled && !no_ground;
        case.light.set(&mut scene, &base.config);
        let a = match &mut accel[no_ground as usize] {
            Some(a) => a,
            slot => slot.insert(crate::accel::build(&scene)?),
        };
        let img = reference(rt, &scene, a, p, case.elevation, rpp, seed, dir)?
            .image()
            .0;
        refs.insert(key, img);
    }
    scene.config = base.config.clone();
    drop(accel);
    let mut log = bake_log(dir);
    let mut rows = Vec::new();
    // The first configuration's renders and classes per case: the ground's part is theirs
    // minus its no-ground twin's, and the references' noise is judged on their classes.
    let mut first: Vec<(Pixels, Classes, Metrics)> = Vec::new();
    let mut scene = Some(scene);
    for (ci, c) in grid.iter().enumerate() {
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
        for (k, &case) in cases.iter().enumerate() {
            on_step(&format!("{}: {}", c.label, case.label()));
            let (a, i, sun) = case.light.scales(&base.config);
            prep.set_light_scales(a, i, sun);
            let f = frame(prep.scene(), p, case.elevation, 1, c.spp);
            let list = default_tiles(f.width, f.height);
            let mut times = Vec::new();
            let mut img = None;
            for _ in 0..p.repeat.max(1) {
                let t = Instant::now();
                img = Some(prep.render(&f, &list, |_| {})?.0);
                times.push(t.elapsed().as_secs_f64());
            }
            times.sort_by(|a, b| a.total_cmp(b));
            let img = img.expect("rendered");
            let r = &refs[&(c.no_ground, k, c.spp, 1)];
            let row = |config: String, split: bool, m: Metrics| EvalRow {
                config,
                case,
                bake_s,
                bake_measured: baked,
                frame_s: times[times.len() / 2],
                bake_mb,
                split,
                m,
            };
            let cl = Classes::of(&img, prep.camera(), &feet);
            let m = compare(&img, r, &cl);
            rows.push(row(c.label.clone(), c.no_ground, m.clone()));
            if ci == 0 {
                first.push((img, cl, m));
            } else if c.no_ground && ci + 1 == grid.len() && !first.is_empty() {
                // The ground's part: with the ground minus without, in render and reference,
                // on the classes of the render with the ground.
                let (with, cl, whole) = &first[k];
                let with_ref = &refs[&(false, k, grid[0].spp, 1)];
                let part = metrics::compare_relative(
                    &metrics::difference(with, &img),
                    &metrics::difference(with_ref, r),
                    cl,
                    Some(whole),
                );
                rows.push(row(format!("{} (ground part)", grid[0].label), true, part));
            }
        }
        scene = Some(prep.into_scene());
    }
    let json = serde_json::to_vec_pretty(&log).expect("bake log serialises");
    write_atomic(&dir.join("bake-seconds.json"), &json)?;
    // The references' noise, on the first configuration's classes (seen through one ray per
    // pixel, as the references are).
    let noise = cases
        .iter()
        .enumerate()
        .map(|(k, &case)| {
            let (a, b) = (&refs[&(false, k, 1, 1)], &refs[&(false, k, 1, 2)]);
            let cl = match (grid.first().map(|c| c.spp), first.get(k)) {
                (Some(1), Some((_, cl, _))) => cl.clone(),
                _ => Classes::of(a, &Camera::for_scene(scene.as_ref().expect("kept")), &feet),
            };
            Noise {
                case,
                m: compare(b, a, &cl),
            }
        })
        .collect();
    Ok((rows, noise))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(lights: &[Light]) -> EvalPlan {
        EvalPlan {
            width: 8,
            height: 8,
            elevations: vec![20.0, 50.0],
            spp: 2,
            max_depth: 2,
            repeat: 1,
            lights: lights.to_vec(),
            ground_part: true,
        }
    }

    #[test]
    fn cases_are_the_lights_a_scene_has_the_sky_once() {
        let text = "[[model]]\nname = \"t\"\npreset = \"small\"\n[[instance]]\nmodel = \"t\"\n";
        let mut c = crate::config::Config::parse(text, std::path::Path::new("t.toml")).unwrap();
        let scene_with = |c: &crate::config::Config| {
            Scene::from_config(c.clone(), "t", std::path::Path::new(".")).unwrap()
        };
        let s = scene_with(&c);
        let labels: Vec<String> = plan(&Light::ALL)
            .cases(&s)
            .iter()
            .map(|k| k.label())
            .collect();
        assert_eq!(
            labels,
            [
                "sun, elevation 20",
                "sun, elevation 50",
                "sky",
                "sun+sky, elevation 20",
                "sun+sky, elevation 50"
            ]
        );
        // Without ambient light there is no sky case, and the mix is the sun alone.
        c.lighting.ambient = 0.0;
        let s = scene_with(&c);
        assert_eq!(plan(&Light::ALL).cases(&s).len(), 2);
        assert!(plan(&[Light::Sky]).cases(&s).is_empty());
        assert_eq!(Light::parse("mixed"), Some(Light::Mixed));
        assert_eq!(Light::parse("moon"), None);
        assert_eq!(
            Light::Sky.scales(&c).2,
            0.0,
            "no direct sun under the sky alone"
        );
    }
}
