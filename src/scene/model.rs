//! A plant model's geometry, wherever it came from (an OBJ file or a procedural preset):
//! its mesh, materials and how each was classified (scene::load reads one).

use std::path::PathBuf;

use super::plant::{generate, Params};
use crate::config::{LeafColour, ModelDef};
use crate::error::{Error, Result};
use crate::voxels::mesh::Mesh;

/// Why a material was taken for leaf or wood.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ClassRule {
    /// `[model.materials]` or `voxelize --materials`.
    Override,
    /// Its name holds a leaf or wood word (scene::obj::LEAF_WORDS, WOOD_WORDS).
    Name,
    /// A cut-out alpha map (map_d, or a map_Kd with transparent texels): a leaf card.
    AlphaMap,
    /// None of these: wood.
    Default,
}

/// Where a material's diffuse colour comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ColourSource {
    /// The MTL (or a preset's bark): `kd` as it is.
    Mtl,
    /// Leaves: the model's leaf optics per band, so that direct light and the bake agree; a
    /// colour texture keeps its pattern, scaled to the optics' mean.
    Optics,
    /// The scene's `[model.shading]`.
    Scene,
}

/// Specular colour and exponent of leaves coloured by their optics: a waxy cuticle's few
/// percent of Fresnel reflection, broad.
pub const LEAF_KS: f32 = 0.03;
pub const LEAF_SHININESS: f32 = 20.0;

/// Per material: what it was taken for, and how much of the model it is.
#[derive(Clone, Debug, serde::Serialize)]
pub struct MaterialInfo {
    pub name: String,
    pub leaf: bool,
    pub rule: ClassRule,
    /// It has a cut-out alpha map (used only if it is a leaf).
    pub alpha_mapped: bool,
    pub colour: ColourSource,
    pub triangles: usize,
    /// One-sided area in m^2 (opaque part only for alpha-cut leaves).
    pub area: f64,
    pub alpha_texture: Option<PathBuf>,
    /// Colour texture (map_Kd), for shading.
    pub diffuse_texture: Option<PathBuf>,
    /// Diffuse and specular colours and the Phong exponent (MTL Kd, Ks, Ns).
    pub kd: [f32; 3],
    pub ks: [f32; 3],
    pub shininess: f32,
}

pub struct ModelGeometry {
    pub mesh: Mesh,
    pub materials: Vec<MaterialInfo>,
    /// Per triangle: index into `materials`.
    pub material: Vec<u32>,
    /// Per position: texture coordinates ([0, 0] where the model has none).
    pub uvs: Vec<[f32; 2]>,
}

impl ModelGeometry {
    /// The scene's colour rules for an OBJ model: leaves coloured by their optics unless
    /// `leaf_colour = "mtl"`, then the per-material `[model.shading]` overrides.
    pub(super) fn apply_shading(&mut self, def: &ModelDef) -> Result<()> {
        if def.leaf_colour == LeafColour::Optics {
            for m in self.materials.iter_mut().filter(|m| m.leaf) {
                m.colour = ColourSource::Optics;
                m.ks = [LEAF_KS; 3];
                m.shininess = LEAF_SHININESS;
            }
        }
        for (name, s) in &def.shading {
            let names: Vec<&str> = self.materials.iter().map(|m| m.name.as_str()).collect();
            let list = names.join(", ");
            let m = self
                .materials
                .iter_mut()
                .find(|m| &m.name == name)
                .ok_or_else(|| {
                    Error::invalid(
                        &format!("shading.{name}"),
                        format!("{name:?}"),
                        &format!("the model has no material of that name (materials: {list})"),
                    )
                })?;
            let unit = |what: &str, c: [f64; 3]| -> Result<[f32; 3]> {
                if c.iter().all(|v| (0.0..=1.0).contains(v)) {
                    Ok(c.map(|v| v as f32))
                } else {
                    Err(Error::invalid(
                        &format!("shading.{name}.{what}"),
                        format!("{c:?}"),
                        "each component must lie in [0, 1]",
                    ))
                }
            };
            if let Some(c) = s.colour {
                m.kd = unit("colour", c)?;
                m.colour = ColourSource::Scene;
            }
            if let Some(c) = s.specular {
                m.ks = unit("specular", c)?;
            }
            if let Some(n) = s.shininess {
                if !(n.is_finite() && n >= 1.0) {
                    return Err(Error::invalid(
                        &format!("shading.{name}.shininess"),
                        n,
                        "must be a number >= 1",
                    ));
                }
                m.shininess = n as f32;
            }
        }
        Ok(())
    }

    /// What a user probably did not mean: no leaves at all, or a cut-out card taken for wood
    /// (it would be opaque and count at full area).
    pub fn warnings(&self, model: &str) -> Vec<String> {
        let mut w = Vec::new();
        let names: Vec<&str> = self.materials.iter().map(|i| i.name.as_str()).collect();
        if !self.materials.iter().any(|i| i.leaf) {
            w.push(format!(
                "model {model:?} has no leaf material (materials: {}); mark leaves with [model.materials] or voxelize --materials NAME=leaf",
                names.join(", ")
            ));
        }
        for i in self.materials.iter().filter(|i| i.alpha_mapped && !i.leaf) {
            w.push(format!(
                "model {model:?}: material {:?} has a cut-out alpha map but is taken for wood ({}): it renders opaque and counts at full area; mark it {:?} = \"leaf\" if it is foliage",
                i.name,
                match i.rule {
                    ClassRule::Override => "by the override",
                    _ => "by its name",
                },
                i.name
            ));
        }
        w
    }

    /// Leaf and wood triangles of a procedural plant, as materials.
    pub(super) fn from_plant(p: &Params, seed: u64) -> Self {
        let plant = generate(p, seed);
        let mesh = plant.to_mesh();
        let bands = crate::scene::optics::default_bands();
        let r = |n: &str| {
            bands
                .iter()
                .find(|b| b.name == n)
                .map(|b| b.reflectance as f32)
                .unwrap_or(0.1)
        };
        let bark = crate::scene::optics::BARK_ALBEDO as f32;
        let info = |name: &str, leaf: bool| MaterialInfo {
            name: name.into(),
            leaf,
            rule: ClassRule::Name,
            alpha_mapped: false,
            colour: if leaf {
                ColourSource::Optics
            } else {
                ColourSource::Mtl
            },
            diffuse_texture: None,
            kd: if leaf {
                [r("red"), r("green"), r("blue")]
            } else {
                [bark; 3]
            },
            ks: if leaf { [0.02; 3] } else { [0.0; 3] },
            shininess: 20.0,
            triangles: mesh.leaf.iter().filter(|&&l| l == leaf).count(),
            area: (0..mesh.triangles.len())
                .filter(|&t| mesh.leaf[t] == leaf)
                .map(|t| crate::voxels::clip::polygon_area(&mesh.triangle(t)))
                .sum(),
            alpha_texture: None,
        };
        ModelGeometry {
            materials: vec![info("bark", false), info(p.leaf_material(), true)],
            material: mesh.leaf.iter().map(|&l| l as u32).collect(),
            uvs: plant
                .uvs
                .iter()
                .map(|t| [t[0] as f32, t[1] as f32])
                .collect(),
            mesh,
        }
    }
}
