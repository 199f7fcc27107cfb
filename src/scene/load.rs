//! A `[[model]]` definition to its geometry: an OBJ file read with the scene's options, or a
//! procedural preset generated and scaled.

use std::collections::HashMap;
use std::path::Path;

use super::model::ModelGeometry;
use super::obj::{load_obj, ObjOptions};
use super::plant::presets;
use crate::config::{MaterialKind, ModelDef};
use crate::error::{Error, Result};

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
            let mut g = load_obj(&path, &opts)?;
            g.apply_shading(def)?;
            Ok(g)
        }
        (None, Some(name)) => {
            if let Some(m) = def.materials.keys().next() {
                return Err(Error::invalid(
                    "materials",
                    format!("{m:?}"),
                    "overrides apply to OBJ models; presets already know their leaves",
                ));
            }
            let mut g = ModelGeometry::from_plant(&presets::preset(name)?, def.seed);
            if def.scale != 1.0 {
                g.mesh = g.mesh.transformed(|p| p * def.scale);
                g.materials
                    .iter_mut()
                    .for_each(|m| m.area *= def.scale * def.scale);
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
