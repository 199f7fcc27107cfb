//! Scenes: plant models (OBJ or procedural) and their optics, placed as instances and forests,
//! with ground, camera, sun and sky. A scene file is TOML (config::Config); [`Scene`] is the
//! checked, resolved form the commands use.

pub mod coverage;
pub mod forest;
pub mod load;
pub mod model;
pub mod obj;
pub mod obj_text;
pub mod optics;
pub mod plant;
pub mod poisson;
pub mod stem_map;

use std::path::{Path, PathBuf};

use glam::{DMat4, DQuat, DVec3};

use crate::config::{AxisAngle, BakeSettings, Config, ModelDef};
use crate::error::{Error, Result};
use load::load_model;
use model::ModelGeometry;
use optics::{area_weighted, with_leaf_optics};

/// The built-in default scene (scenes/default.toml, compiled in): the main job runs it when
/// no scene is given.
pub const BUILTIN: &str = include_str!("../../scenes/default.toml");

/// One placed copy of a model.
#[derive(Clone, Debug, PartialEq)]
pub struct Placement {
    /// Index into [`Scene::models`].
    pub model: usize,
    pub position: DVec3,
    /// Degrees about +z.
    pub yaw: f64,
    pub rotation: Option<AxisAngle>,
    pub scale: f64,
    /// Where it came from, for messages ("instance[2]", "forest[0], stems.csv line 14").
    pub origin: String,
}

impl Placement {
    /// Model space to world space: translate * yaw * rotation * uniform scale.
    pub fn to_world(&self) -> DMat4 {
        let rot = self
            .rotation
            .as_ref()
            .map(|r| DQuat::from_axis_angle(DVec3::from(r.axis).normalize(), r.angle.to_radians()))
            .unwrap_or(DQuat::IDENTITY);
        let q = DQuat::from_rotation_z(self.yaw.to_radians()) * rot;
        DMat4::from_scale_rotation_translation(DVec3::splat(self.scale), q, self.position)
    }
}

pub struct SceneModel {
    pub name: String,
    /// What its bake computes: the scene's `[bake]` with this model's leaf optics.
    pub bake: BakeSettings,
    pub geometry: ModelGeometry,
    /// Model-space bounds.
    pub bounds: (DVec3, DVec3),
}

/// Host memory per placed instance, over its life: the placement, the sampler's entry, the
/// renderer's instance record and TLAS share, and scene-check's summaries.
pub const BYTES_PER_INSTANCE: f64 = 512.0;

pub struct Scene {
    /// The scene file, or "built-in default".
    pub source: String,
    /// Folder that relative paths in the file start from.
    pub dir: PathBuf,
    pub config: Config,
    pub models: Vec<SceneModel>,
    pub instances: Vec<Placement>,
    /// What loading noticed and let pass (e.g. unused stem-map species): `scene check` and
    /// `render` print them.
    pub warnings: Vec<String>,
    /// The file and its text, so that a later stage's refusal of a value names its line
    /// ([`Scene::locate`]); empty text for scenes built from a `Config` in code.
    file: PathBuf,
    text: String,
}

impl Scene {
    pub fn load(path: &Path) -> Result<Self> {
        Self::load_checked(Some(path), |_| Ok(()))
    }

    /// The built-in default scene; relative paths (its output) start from the current folder.
    pub fn builtin() -> Result<Self> {
        Self::load_checked(None, |_| Ok(()))
    }

    /// The scene at `path`, or the built-in default without one, with `check` run on it
    /// before it is handed back: a later stage's own limits on the scene's values (the global
    /// grid's cell, pipeline::load_scene) are refused naming the file's line, like the
    /// scene's own.
    pub fn load_checked(
        path: Option<&Path>,
        check: impl FnOnce(&Scene) -> Result<()>,
    ) -> Result<Self> {
        let (text, file, source, dir) = match path {
            Some(p) => (
                std::fs::read_to_string(p).map_err(|e| Error::io(p, e))?,
                p,
                p.display().to_string(),
                p.parent().unwrap_or(Path::new(".")).to_path_buf(),
            ),
            None => (
                BUILTIN.to_string(),
                Path::new("<built-in default scene>"),
                "built-in default".to_string(),
                PathBuf::from("."),
            ),
        };
        let config = Config::parse(&text, file)?;
        let mut scene =
            Self::from_config(config, &source, &dir).map_err(|e| in_file(file, &text, e))?;
        scene.file = file.to_path_buf();
        scene.text = text;
        check(&scene).map_err(|e| scene.locate(e))?;
        Ok(scene)
    }

    /// A refusal of one of the scene's values as an error of its file: `Invalid { name }`
    /// with the line that sets `name` (a key path such as `bake.size` or `model[1].lattice`).
    pub fn locate(&self, e: Error) -> Error {
        in_file(&self.file, &self.text, e)
    }

    /// "SOURCE: M models, I instances", for the commands' first line.
    pub fn headline(&self) -> String {
        format!(
            "{}: {} models, {} instances",
            self.source,
            self.models.len(),
            self.instances.len()
        )
    }

    pub fn from_config(config: Config, source: &str, dir: &Path) -> Result<Self> {
        validate(&config)?;
        let mut models = Vec::new();
        for (k, def) in config.models.iter().enumerate() {
            // A refused model key is named within its table, for its line.
            let geometry = load_model(def, dir).map_err(|e| match e {
                Error::Invalid { name, value, why } => Error::Invalid {
                    name: format!("model[{k}].{name}"),
                    value,
                    why,
                },
                e => e,
            })?;
            let bounds = geometry
                .mesh
                .bounds()
                .expect("loaded models have triangles");
            let mut bake = model_bake_settings(&config.bake, k, def, &geometry)?;
            if bake.ground && config.ground.enabled {
                let rgb = config.ground.albedo;
                bake.ground_albedo = Some(bake.bands.iter().map(|b| b.of_rgb(rgb)).collect());
            }
            models.push(SceneModel {
                name: def.name.clone(),
                bake,
                geometry,
                bounds,
            });
        }
        let index = |n: &str| config.models.iter().position(|m| m.name == n);
        let mut warnings = Vec::new();
        let mut instances = Vec::new();
        for (k, i) in config.instances.iter().enumerate() {
            instances.push(Placement {
                model: index(&i.model).expect("validated"),
                position: DVec3::from(i.position),
                yaw: i.yaw,
                rotation: i.rotation.clone(),
                scale: i.scale,
                origin: format!("instance[{k}]"),
            });
        }
        let height = |m: usize| {
            let (lo, hi) = models[m].bounds;
            (hi.z - lo.z).max(1e-9)
        };
        for (k, f) in config.forests.iter().enumerate() {
            instances.extend(forest::forest_placements(
                f,
                k,
                dir,
                &index,
                &height,
                &mut warnings,
            )?);
        }
        if instances.is_empty() {
            return Err(Error::invalid(
                "instances",
                0,
                "place models with [[instance]] or [[forest]]",
            ));
        }
        let scene = Scene {
            warnings,
            source: source.into(),
            dir: dir.to_path_buf(),
            config,
            models,
            instances,
            file: PathBuf::from(source),
            text: String::new(),
        };
        Ok(scene)
    }

    /// World-space bounds of instance `i`.
    pub fn instance_bounds(&self, i: &Placement) -> (DVec3, DVec3) {
        let (lo, hi) = self.models[i.model].bounds;
        let m = i.to_world();
        (0..8).fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(a, b), c| {
            let p = DVec3::new(
                if c & 1 == 0 { lo.x } else { hi.x },
                if c & 2 == 0 { lo.y } else { hi.y },
                if c & 4 == 0 { lo.z } else { hi.z },
            );
            let w = m.transform_point3(p);
            (a.min(w), b.max(w))
        })
    }

    /// World-space bounds of every instance.
    pub fn bounds(&self) -> (DVec3, DVec3) {
        self.instances
            .iter()
            .map(|i| self.instance_bounds(i))
            .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(a, b), (l, h)| {
                (a.min(l), b.max(h))
            })
    }

    /// Path of an output named in the scene, relative to the scene's folder.
    pub fn resolve(&self, p: &Path) -> PathBuf {
        self.dir.join(p)
    }
}

/// The scene's bake settings with a model's leaf optics: each leaf material's optics (its own,
/// the model's, or the scene's bands), averaged by opaque leaf area.
fn model_bake_settings(
    base: &BakeSettings,
    k: usize,
    def: &ModelDef,
    g: &ModelGeometry,
) -> Result<BakeSettings> {
    for m in def.material_optics.keys() {
        if !g.materials.iter().any(|i| i.leaf && &i.name == m) {
            let leaves: Vec<&str> = g
                .materials
                .iter()
                .filter(|i| i.leaf)
                .map(|i| i.name.as_str())
                .collect();
            return Err(Error::invalid(
                &format!("model[{k}].material_optics"),
                format!("{m:?}"),
                &format!(
                    "not a leaf material of the model (leaf materials: {})",
                    leaves.join(", ")
                ),
            ));
        }
    }
    let size = def.lattice.unwrap_or(base.size);
    if def.optics.is_none() && def.material_optics.is_empty() {
        return Ok(BakeSettings {
            size,
            ..base.clone()
        });
    }
    let mut sets = Vec::new();
    for m in g.materials.iter().filter(|m| m.leaf) {
        let bands = match def.material_optics.get(&m.name).or(def.optics.as_ref()) {
            Some(name) => with_leaf_optics(&base.bands, name)?,
            None => base.bands.clone(),
        };
        sets.push((m.area, bands));
    }
    let bands = match area_weighted(&sets) {
        Some(b) => b,
        // No leaves: the optics are unused, but a named set must still exist.
        None => with_leaf_optics(&base.bands, def.optics.as_deref().unwrap_or("prospect-d"))?,
    };
    Ok(BakeSettings {
        size,
        bands,
        ..base.clone()
    })
}

/// A refused value as an error of the scene file, with the line that sets it.
fn in_file(path: &Path, text: &str, e: Error) -> Error {
    let key = match &e {
        Error::Invalid { name, .. } => name.as_str(),
        // A budget refusal of a key's value ("forest[0].poisson: about ...").
        Error::OverBudget { what, .. } => what.split(':').next().unwrap_or(""),
        _ => return e,
    };
    Error::Config {
        path: path.into(),
        detail: format!("{}{e}", crate::config::locate::line_prefix(text, key)),
    }
}

/// A lattice size set by scene key `key`, refused under that key (so that its line is found).
fn lattice_size(key: &str, n: usize) -> Result<()> {
    crate::lattice::grid::Dims::cube(n)
        .map(|_| ())
        .map_err(|e| match e {
            Error::Invalid { why, .. } => Error::Invalid {
                name: key.into(),
                value: n.to_string(),
                why,
            },
            e => e,
        })
}

/// Checks what serde cannot: references between tables and value ranges.
fn validate(c: &Config) -> Result<()> {
    let names: Vec<&str> = c.models.iter().map(|m| m.name.as_str()).collect();
    for (k, m) in c.models.iter().enumerate() {
        if m.name.is_empty() || names[..k].contains(&m.name.as_str()) {
            return Err(Error::invalid(
                &format!("model[{k}].name"),
                format!("{:?}", m.name),
                "model names must be non-empty and unique",
            ));
        }
        positive(&format!("model[{k}].scale"), m.scale)?;
        if let Some(n) = m.lattice {
            lattice_size(&format!("model[{k}].lattice"), n)?;
        }
    }
    let known = |what: String, n: &str| {
        if names.contains(&n) {
            Ok(())
        } else {
            Err(Error::invalid(
                &what,
                format!("{n:?}"),
                &format!("no model of that name (models: {})", names.join(", ")),
            ))
        }
    };
    for (k, i) in c.instances.iter().enumerate() {
        known(format!("instance[{k}].model"), &i.model)?;
        finite(&format!("instance[{k}].position"), &i.position)?;
        finite(&format!("instance[{k}].yaw"), &[i.yaw])?;
        positive(&format!("instance[{k}].scale"), i.scale)?;
        if let Some(r) = &i.rotation {
            finite(
                &format!("instance[{k}].rotation"),
                &[r.axis[0], r.axis[1], r.axis[2], r.angle],
            )?;
            if DVec3::from(r.axis).length() == 0.0 {
                return Err(Error::invalid(
                    &format!("instance[{k}].rotation.axis"),
                    "[0, 0, 0]",
                    "needs a direction",
                ));
            }
        }
    }
    for (k, f) in c.forests.iter().enumerate() {
        for m in &f.models {
            known(format!("forest[{k}].models"), m)?;
        }
    }
    unit_range("ground.albedo", &c.ground.albedo)?;
    let s = &c.sun;
    finite("sun.azimuth", &[s.azimuth])?;
    if !(-90.0..=90.0).contains(&s.elevation) {
        return Err(Error::invalid(
            "sun.elevation",
            s.elevation,
            "must lie in [-90, 90] degrees",
        ));
    }
    // Radiance scales: far past any real light, values overflow the half-float EXR.
    bounded("sun.colour", &s.colour, MAX_RADIANCE)?;
    bounded("sun.intensity", &[s.intensity], MAX_RADIANCE)?;
    bounded("sky.colour", &c.sky.colour, MAX_RADIANCE)?;
    non_negative("lighting.ambient", &[c.lighting.ambient])?;
    non_negative("lighting.indirect", &[c.lighting.indirect])?;
    if let Some(g) = c.lighting.grid_cell {
        positive("lighting.grid_cell", g)?;
    }
    let l = &c.lighting;
    if !(l.share_yaw_step > 0.0 && l.share_yaw_step <= 360.0) {
        return Err(Error::invalid(
            "lighting.share_yaw_step",
            l.share_yaw_step,
            "must be more than 0 and at most 360 degrees",
        ));
    }
    positive("lighting.share_scale_step", l.share_scale_step)?;
    if !(1..=64).contains(&l.share_phase_bins) {
        return Err(Error::invalid(
            "lighting.share_phase_bins",
            l.share_phase_bins,
            "must be 1 to 64",
        ));
    }
    if c.lighting.ambient > 0.0 && !c.bake.ambient {
        return Err(Error::invalid(
            "lighting.ambient",
            c.lighting.ambient,
            "needs the ambient solution: set [bake] ambient = true, or lighting.ambient = 0",
        ));
    }
    if let Some(cam) = &c.camera {
        check_camera("camera", cam)?;
    }
    for (name, cam) in &c.views {
        check_camera(&format!("views.{name}"), cam)?;
    }
    let a = &c.animation;
    if a.frames == 0 {
        return Err(Error::invalid(
            "animation.frames",
            0,
            "need at least one frame",
        ));
    }
    finite("animation.azimuth", &[a.azimuth])?;
    for (k, key) in a.keyframes.iter().enumerate() {
        finite(
            &format!("animation.keyframes[{k}]"),
            &[key.azimuth, key.elevation],
        )?;
        if !(-90.0..=90.0).contains(&key.elevation) || key.frame == 0 {
            return Err(Error::invalid(
                &format!("animation.keyframes[{k}]"),
                format!("frame {}, elevation {}", key.frame, key.elevation),
                "frames start at 1 and elevations lie in [-90, 90]",
            ));
        }
        if k > 0 && key.frame <= a.keyframes[k - 1].frame {
            return Err(Error::invalid(
                &format!("animation.keyframes[{k}].frame"),
                key.frame,
                "keyframes must be in increasing frame order",
            ));
        }
    }
    let o = &c.output;
    if o.size.iter().any(|&v| v == 0 || v > 16384) {
        return Err(Error::invalid(
            "output.size",
            format!("{:?}", o.size),
            "each side must be 1..16384 pixels",
        ));
    }
    if !matches!(o.spp, 1 | 4) {
        return Err(Error::invalid("output.spp", o.spp, "must be 1 or 4"));
    }
    Ok(())
}

/// A number as a person would write it: 1e300, not three hundred digits.
fn num(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-4..1e6).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        x.to_string()
    }
}

/// A camera table (`key`: `camera` or `views.NAME`) that gives a view.
fn check_camera(key: &str, cam: &crate::config::CameraDef) -> Result<()> {
    finite(&format!("{key}.position"), &cam.position)?;
    finite(&format!("{key}.look_at"), &cam.look_at)?;
    finite(&format!("{key}.up"), &cam.up)?;
    let view = DVec3::from(cam.look_at) - DVec3::from(cam.position);
    if view.length() == 0.0 || view.cross(DVec3::from(cam.up)).length() < 1e-9 * view.length() {
        return Err(Error::invalid(
            key,
            format!("{:?} -> {:?}, up {:?}", cam.position, cam.look_at, cam.up),
            "look_at must differ from position and the view must not be parallel to up",
        ));
    }
    if !(cam.fov > 0.0 && cam.fov < 180.0) {
        return Err(Error::invalid(
            &format!("{key}.fov"),
            cam.fov,
            "must lie in (0, 180) degrees",
        ));
    }
    Ok(())
}

fn finite(name: &str, v: &[f64]) -> Result<()> {
    match v.iter().find(|x| !x.is_finite()) {
        Some(x) => Err(Error::invalid(name, num(*x), "must be a finite number")),
        None => Ok(()),
    }
}

fn positive(name: &str, v: f64) -> Result<()> {
    if v > 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(Error::invalid(name, num(v), "must be a positive number"))
    }
}

fn non_negative(name: &str, v: &[f64]) -> Result<()> {
    match v.iter().find(|x| !(**x >= 0.0 && x.is_finite())) {
        Some(x) => Err(Error::invalid(name, num(*x), "must be >= 0")),
        None => Ok(()),
    }
}

/// The largest sun or sky scale accepted: a frame's values must stay far below the 65504 of a
/// half float.
pub const MAX_RADIANCE: f64 = 1e3;

fn bounded(name: &str, v: &[f64], max: f64) -> Result<()> {
    non_negative(name, v)?;
    match v.iter().find(|x| **x > max) {
        Some(x) => Err(Error::invalid(
            name,
            num(*x),
            &format!("must be at most {max}"),
        )),
        None => Ok(()),
    }
}

fn unit_range(name: &str, v: &[f64]) -> Result<()> {
    match v.iter().find(|x| !(0.0..=1.0).contains(*x)) {
        Some(x) => Err(Error::invalid(name, num(*x), "must lie in [0, 1]")),
        None => Ok(()),
    }
}
