//! A plant model's geometry, wherever it came from (an OBJ file or a procedural preset), and
//! loading it from its `[[model]]` definition.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use super::obj::{load_obj, ObjOptions};
use super::plant::{generate, presets, Params};
use crate::config::{MaterialKind, ModelDef};
use crate::error::{Error, Result};
use crate::voxels::mesh::Mesh;

/// Per material: what it was taken for, and how much of the model it is.
#[derive(Clone, Debug, serde::Serialize)]
pub struct MaterialInfo {
    pub name: String,
    pub leaf: bool,
    pub triangles: usize,
    pub alpha_texture: Option<PathBuf>,
}

pub struct ModelGeometry {
    pub mesh: Mesh,
    pub materials: Vec<MaterialInfo>,
}

impl ModelGeometry {
    /// Leaf and wood triangles of a procedural plant, as materials.
    fn from_plant(p: &Params, seed: u64) -> Self {
        let plant = generate(p, seed);
        let leaves = plant.leaf_triangles();
        let info = |name: &str, leaf: bool, triangles: usize| MaterialInfo {
            name: name.into(),
            leaf,
            triangles,
            alpha_texture: None,
        };
        ModelGeometry {
            materials: vec![
                info("bark", false, plant.triangles.len() - leaves),
                info(p.leaf_material(), true, leaves),
            ],
            mesh: plant.to_mesh(),
        }
    }
}

/// Loads or generates model `def`; OBJ paths are relative to `dir` (the scene file's folder).
pub fn load_model(def: &ModelDef, dir: &Path) -> Result<ModelGeometry> {
    match (&def.obj, &def.preset) {
        (Some(obj), None) => {
            let path = dir.join(obj);
            let opts = ObjOptions {
                up: def.up,
                scale: def.scale,
                leaf_override: def
                    .materials
                    .iter()
                    .map(|(k, v)| (k.clone(), *v == MaterialKind::Leaf))
                    .collect::<HashMap<_, _>>(),
            };
            load_obj(&path, &opts)
        }
        (None, Some(name)) => {
            let mut g = ModelGeometry::from_plant(&presets::preset(name)?, def.seed);
            if def.scale != 1.0 {
                g.mesh = g.mesh.transformed(|p| p * def.scale);
            }
            Ok(g)
        }
        _ => Err(Error::invalid(
            &format!("model {:?}", def.name),
            "obj and preset",
            "give exactly one of `obj` or `preset`",
        )),
    }
}
