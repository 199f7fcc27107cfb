//! Wavefront OBJ plant models (through tobj): objects and groups, MTL materials, leaf or wood by
//! material name, and the opaque fraction of alpha-cut leaf cards (map_d, or the alpha of a PNG
//! map_Kd; palette PNGs with transparency included).
//!
//! Opaque fraction: each textured leaf triangle is rasterised in texel space and the area of
//! its opaque texels (alpha >= 0.5, nearest texel, as the renderer tests it) is summed exactly
//! (scene::coverage). The opaque area is spread evenly over the triangle when voxelised.

use std::collections::HashMap;
use std::path::Path;

use glam::DVec3;

use super::coverage::OpaqueMask as Alpha;
use super::model::{ClassRule, ColourSource, MaterialInfo, ModelGeometry};
use super::obj_text::{check_mtl, check_obj};
use crate::error::{Error, Result};
use crate::voxels::mesh::Mesh;

pub use crate::config::UpAxis;

#[derive(Clone, Debug)]
pub struct ObjOptions {
    pub up: UpAxis,
    /// Model units to metres.
    pub scale: f64,
    /// Material name -> leaf (true) or wood, overriding the name rule.
    pub leaf_override: HashMap<String, bool>,
}

impl Default for ObjOptions {
    fn default() -> Self {
        ObjOptions {
            up: UpAxis::Y,
            scale: 1.0,
            leaf_override: HashMap::new(),
        }
    }
}

/// Words in leaf material names (case-insensitive): tree generators name their cards so.
pub const LEAF_WORDS: [&str; 11] = [
    "leaf", "leaves", "needle", "foliage", "frond", "petal", "twig", "card", "blade", "canopy",
    "sprig",
];
/// Words in wood material names.
pub const WOOD_WORDS: [&str; 6] = ["bark", "trunk", "branch", "stem", "wood", "root"];

/// Leaf by material name: any of [`LEAF_WORDS`].
pub fn is_leaf_name(name: &str) -> bool {
    let n = name.to_lowercase();
    LEAF_WORDS.iter().any(|w| n.contains(w))
}

/// Wood by material name: any of [`WOOD_WORDS`] (and no leaf word).
pub fn is_wood_name(name: &str) -> bool {
    let n = name.to_lowercase();
    !is_leaf_name(name) && WOOD_WORDS.iter().any(|w| n.contains(w))
}

/// Largest OBJ or MTL file read (text is held in memory while it is checked and parsed).
pub const MAX_MODEL_FILE_BYTES: u64 = 8 << 30;

fn read_text(path: &Path) -> Result<String> {
    let len = std::fs::metadata(path)
        .map_err(|e| Error::io(path, e))?
        .len();
    if len > MAX_MODEL_FILE_BYTES {
        return Err(Error::bad_file(
            path,
            format!(
                "{:.1} GB is more than the {} GB a model file may have",
                len as f64 / 1e9,
                MAX_MODEL_FILE_BYTES >> 30
            ),
        ));
    }
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    String::from_utf8(bytes).or_else(|e| Ok(String::from_utf8_lossy(e.as_bytes()).into_owned()))
}

pub fn load_obj(path: &Path, opts: &ObjOptions) -> Result<ModelGeometry> {
    let load = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ..Default::default()
    };
    let checked = check_obj(path, &read_text(path)?)?;
    if checked.polylines + checked.points > 0 {
        eprintln!(
            "warning: {}: {} polyline(s) and {} point(s) left out: they are not surfaces",
            path.display(),
            checked.polylines,
            checked.points
        );
    }
    let dir = path.parent().unwrap_or(Path::new("."));
    // The MTL is read and checked here so that its errors name its own path and line.
    let mtl_error: std::cell::RefCell<Option<Error>> = Default::default();
    let (models, materials) = tobj::load_obj_buf(
        &mut std::io::Cursor::new(checked.text.as_bytes()),
        &load,
        |name| {
            let mtl = dir.join(name);
            let read = read_text(&mtl)
                .map_err(|e| match e {
                    Error::Io { source, .. } => {
                        let at = checked
                            .mtllib_line(&name.to_string_lossy())
                            .map(|l| format!("line {l}: "))
                            .unwrap_or_default();
                        Error::bad_file(
                            path,
                            format!(
                                "{at}mtllib {}: cannot read {}: {source}",
                                name.display(),
                                mtl.display()
                            ),
                        )
                    }
                    e => e,
                })
                .and_then(|t| check_mtl(&mtl, &t, dir));
            match read {
                Ok(t) => tobj::load_mtl_buf(&mut std::io::Cursor::new(t.as_bytes())),
                Err(e) => {
                    mtl_error.borrow_mut().get_or_insert(e);
                    Err(tobj::LoadError::OpenFileFailed)
                }
            }
        },
    )
    .map_err(|e| Error::bad_file(path, format!("cannot read OBJ: {e}")))?;
    if let Some(e) = mtl_error.into_inner() {
        return Err(e);
    }
    let materials =
        materials.map_err(|e| Error::bad_file(path, format!("cannot read its MTL: {e}")))?;
    if let Some(name) = opts
        .leaf_override
        .keys()
        .find(|n| !materials.iter().any(|m| &m.name == *n))
    {
        let names: Vec<&str> = materials.iter().map(|m| m.name.as_str()).collect();
        return Err(Error::bad_file(
            path,
            format!(
                "the materials override names {name:?}, which the model lacks (its materials: {}; names are case-sensitive)",
                if names.is_empty() { "none".to_string() } else { names.join(", ") }
            ),
        ));
    }
    let mut alphas: Vec<Option<Alpha>> = Vec::new();
    let mut infos: Vec<MaterialInfo> = Vec::new();
    for m in &materials {
        let tex = m
            .dissolve_texture
            .as_ref()
            .or(m.diffuse_texture.as_ref())
            .map(|t| dir.join(t));
        let alpha = match &tex {
            Some(t) => {
                let a = Alpha::load(t)?;
                // A map_Kd without alpha, or whose alpha is opaque everywhere, is a colour
                // texture, not a cut-out.
                (m.dissolve_texture.is_some() || (a.from_alpha && a.has_holes())).then_some(a)
            }
            None => None,
        };
        // Override, then the name, then a cut-out alpha map (twig and leaf cards), else wood.
        let (leaf, rule) = match opts.leaf_override.get(&m.name) {
            Some(&l) => (l, ClassRule::Override),
            None if is_leaf_name(&m.name) => (true, ClassRule::Name),
            None if is_wood_name(&m.name) => (false, ClassRule::Name),
            None if alpha.is_some() => (true, ClassRule::AlphaMap),
            None => (false, ClassRule::Default),
        };
        let alpha_mapped = alpha.is_some();
        let alpha = alpha.filter(|_| leaf);
        let colour = |c: Option<[f32; 3]>, d: [f32; 3]| c.unwrap_or(d).map(|v| v.clamp(0.0, 1.0));
        infos.push(MaterialInfo {
            name: m.name.clone(),
            leaf,
            rule,
            alpha_mapped,
            colour: ColourSource::Mtl,
            triangles: 0,
            area: 0.0,
            alpha_texture: alpha.as_ref().and(tex),
            diffuse_texture: m.diffuse_texture.as_ref().map(|t| dir.join(t)),
            kd: colour(m.diffuse, [0.5; 3]),
            ks: colour(m.specular, [0.0; 3]),
            shininess: m.shininess.unwrap_or(10.0).max(1.0),
        });
        alphas.push(alpha);
    }
    // Triangles without a material are wood.
    let default_slot = infos.len();
    infos.push(MaterialInfo {
        name: "(none)".into(),
        leaf: false,
        rule: ClassRule::Default,
        alpha_mapped: false,
        colour: ColourSource::Mtl,
        triangles: 0,
        area: 0.0,
        alpha_texture: None,
        diffuse_texture: None,
        kd: [crate::scene::optics::BARK_ALBEDO as f32; 3],
        ks: [0.0; 3],
        shininess: 10.0,
    });
    alphas.push(None);

    let to_z_up = |p: DVec3| match opts.up {
        UpAxis::Z => p,
        UpAxis::Y => DVec3::new(p.x, -p.z, p.y),
    };
    let mut mesh = Mesh::default();
    let mut uvs: Vec<[f32; 2]> = Vec::new();
    let mut material: Vec<u32> = Vec::new();
    for model in &models {
        let m = &model.mesh;
        let base = mesh.positions.len() as u32;
        for p in m.positions.chunks_exact(3) {
            mesh.positions
                .push(to_z_up(DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)) * opts.scale);
        }
        let has_uv = m.texcoords.len() >= 2 * m.positions.len() / 3;
        for k in 0..m.positions.len() / 3 {
            uvs.push(if has_uv {
                [m.texcoords[2 * k], m.texcoords[2 * k + 1]]
            } else {
                [0.0; 2]
            });
        }
        let slot = m
            .material_id
            .filter(|&i| i < materials.len())
            .unwrap_or(default_slot);
        for tri in m.indices.chunks_exact(3) {
            let idx = [tri[0], tri[1], tri[2]];
            if idx.iter().any(|&i| i as usize * 3 + 2 >= m.positions.len()) {
                return Err(Error::bad_file(
                    path,
                    format!("object {}: face index out of range", model.name),
                ));
            }
            let opacity = match (
                &alphas[slot],
                m.texcoords.len() >= 2 * m.positions.len() / 3,
            ) {
                (Some(a), true) => a.coverage(idx.map(|i| {
                    [
                        m.texcoords[2 * i as usize] as f64,
                        m.texcoords[2 * i as usize + 1] as f64,
                    ]
                })),
                _ => 1.0,
            };
            mesh.triangles.push(idx.map(|i| base + i));
            mesh.leaf.push(infos[slot].leaf);
            mesh.opacity.push(opacity);
            material.push(slot as u32);
            infos[slot].triangles += 1;
            let t = mesh.triangles.len() - 1;
            infos[slot].area += crate::voxels::clip::polygon_area(&mesh.triangle(t)) * opacity;
        }
    }
    if mesh.triangles.is_empty() {
        return Err(Error::bad_file(path, "no triangles"));
    }
    let area: f64 = (0..mesh.triangles.len())
        .map(|t| crate::voxels::clip::polygon_area(&mesh.triangle(t)))
        .sum();
    if area <= 0.0 {
        return Err(Error::bad_file(
            path,
            format!(
                "all {} triangles have zero area: nothing to light",
                mesh.triangles.len()
            ),
        ));
    }
    // Keep the materials in use, and renumber the triangles' material indices.
    let mut renumber = vec![u32::MAX; infos.len()];
    let mut kept = Vec::new();
    for (k, i) in infos.into_iter().enumerate() {
        if i.triangles > 0 {
            renumber[k] = kept.len() as u32;
            kept.push(i);
        }
    }
    material.iter_mut().for_each(|m| *m = renumber[*m as usize]);
    Ok(ModelGeometry {
        mesh,
        materials: kept,
        material,
        uvs,
    })
}
