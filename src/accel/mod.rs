//! Acceleration structures: one BVH2 (obvhs) per plant model over its triangles, and a TLAS
//! over the instances' world bounds with full affine transforms, flattened into the buffers the
//! trace kernels read (layout.rs). Also the materials and an RGBA8 texel buffer for alpha tests
//! and texture colour.
//!
//! Flattening: every model's nodes and its triangles (reordered into BVH leaf order) are
//! concatenated; child and leaf indices are rebased so the kernels need no per-model offsets
//! apart from each instance's root node. TLAS leaves index the instance array, which is stored
//! in TLAS order; each instance keeps its original id.

pub mod layout;
pub mod reference;
pub mod textures;

use std::time::{Duration, Instant};

use glam::{DMat4, Vec3A};
use obvhs::aabb::Aabb;
use obvhs::bvh2::builder::{build_bvh2, build_bvh2_from_tris};
use obvhs::bvh2::Bvh2;
use obvhs::triangle::Triangle;
use obvhs::BvhBuildParams;

use crate::error::Result;
use crate::scene::Scene;
use layout::*;

/// One model's BVH with its triangles in leaf order.
pub struct Blas {
    pub bvh: Bvh2,
    /// Triangles in BVH order (model space).
    pub tris: Vec<Triangle>,
    /// Original triangle index of each BVH-order triangle.
    pub original: Vec<u32>,
}

/// Everything the trace kernels need, plus the CPU structures the reference traverses.
pub struct Accel {
    pub blas: Vec<Blas>,
    pub tlas: Bvh2,
    pub nodes: Vec<RtNode>,
    pub tris: Vec<RtTri>,
    pub attrs: Vec<RtTriAttr>,
    pub materials: Vec<RtMaterial>,
    pub texels: Vec<u32>,
    /// Instances in TLAS order; `RtInstance::id` is the scene's instance index.
    pub instances: Vec<RtInstance>,
    pub scene: RtScene,
    /// Triangle offset of each model in the flat buffers.
    pub model_tris: Vec<u32>,
    pub blas_seconds: f64,
    pub tlas_seconds: f64,
}

fn a4(v: Vec3A, w: f32) -> [f32; 4] {
    [v.x, v.y, v.z, w]
}

/// The rows of instance `p`'s world-to-object transform as the device holds them (f32): the
/// one source of the rotation that picks an instance's base solutions (render::lighting and
/// pipeline::reach must agree to the bit).
pub fn world_to_object_rows(p: &crate::scene::Placement) -> [[f32; 4]; 3] {
    rows(p.to_world().inverse())
}

fn rows(m: DMat4) -> [[f32; 4]; 3] {
    let r = |i: usize| {
        let row = m.row(i);
        [row.x as f32, row.y as f32, row.z as f32, row.w as f32]
    };
    [r(0), r(1), r(2)]
}

/// BVH2 build quality: obvhs's medium preset (about 0.1 s for 300K triangles on 2 cores).
const PARAMS: BvhBuildParams = BvhBuildParams::medium_build();

pub fn build_blas(geom: &crate::scene::model::ModelGeometry) -> Blas {
    let m = &geom.mesh;
    let tris: Vec<Triangle> = (0..m.triangles.len())
        .map(|t| {
            let [a, b, c] = m.triangle(t).map(|p| p.as_vec3().into());
            Triangle {
                v0: a,
                v1: b,
                v2: c,
            }
        })
        .collect();
    let mut dt = Duration::ZERO;
    let bvh = build_bvh2_from_tris(&tris, PARAMS, &mut dt);
    let original = bvh.primitive_indices.clone();
    let sorted = original.iter().map(|&i| tris[i as usize]).collect();
    Blas {
        bvh,
        tris: sorted,
        original,
    }
}

/// Levels of a BVH2 (a lone leaf: 1).
pub fn depth(nodes: &[obvhs::bvh2::node::Bvh2Node]) -> usize {
    if nodes.is_empty() {
        return 0;
    }
    let mut deepest = 0;
    let mut stack = vec![(0usize, 1usize)];
    while let Some((i, d)) = stack.pop() {
        deepest = deepest.max(d);
        let n = &nodes[i];
        if n.prim_count == 0 {
            stack.push((n.first_index as usize, d + 1));
            stack.push((n.first_index as usize + 1, d + 1));
        }
    }
    deepest
}

/// Refuses a BVH the trace kernels' stack cannot hold: the traversal keeps one far child per
/// level below the root, so depth - 1 entries.
pub fn check_depth(what: &str, nodes: &[obvhs::bvh2::node::Bvh2Node]) -> Result<()> {
    let d = depth(nodes);
    if d > layout::TRACE_STACK + 1 {
        return Err(crate::error::Error::Unsupported {
            detail: format!(
                "{what}: its BVH is {d} levels deep, more than the trace kernels' stack of {} entries holds",
                layout::TRACE_STACK
            ),
        });
    }
    Ok(())
}

/// Builds every model's BLAS, the TLAS over the scene's instances, and the flat buffers.
pub fn build(scene: &Scene) -> Result<Accel> {
    let t = Instant::now();
    let blas: Vec<Blas> = {
        use rayon::prelude::*;
        scene
            .models
            .par_iter()
            .map(|m| build_blas(&m.geometry))
            .collect()
    };
    let blas_seconds = t.elapsed().as_secs_f64();
    for (b, m) in blas.iter().zip(&scene.models) {
        check_depth(&format!("model {:?}", m.name), &b.bvh.nodes)?;
    }
    let mut nodes = Vec::new();
    let mut tris = Vec::new();
    let mut attrs = Vec::new();
    let (mut model_nodes, mut model_tris, mut material_base) = (Vec::new(), Vec::new(), Vec::new());
    let mut tex = textures::Atlas::default();
    let mut materials = Vec::new();
    for (k, (b, m)) in blas.iter().zip(&scene.models).enumerate() {
        let (no, to) = (nodes.len() as u32, tris.len() as u32);
        model_nodes.push(no);
        model_tris.push(to);
        material_base.push(materials.len() as u32);
        for info in &m.geometry.materials {
            materials.push(textures::material(info, &m.bake.bands, &mut tex)?);
        }
        for n in &b.bvh.nodes {
            let mut n = *n;
            n.first_index += if n.prim_count == 0 { no } else { to };
            nodes.push(n);
        }
        let g = &m.geometry;
        for (tri, &orig) in b.tris.iter().zip(&b.original) {
            let material = material_base[k] + g.material[orig as usize];
            let cut = materials[material as usize].flags & MAT_ALPHA_TEST != 0;
            tris.push(RtTri {
                v0: a4(tri.v0, cut as u32 as f32),
                e1: a4(tri.v1 - tri.v0, 0.0),
                e2: a4(tri.v2 - tri.v0, 0.0),
            });
            let idx = g.mesh.triangles[orig as usize];
            attrs.push(RtTriAttr {
                uv: idx.map(|i| g.uvs[i as usize]),
                material,
                _pad: 0,
            });
        }
    }
    let t = Instant::now();
    let bounds: Vec<Aabb> = scene
        .instances
        .iter()
        .map(|i| {
            let (lo, hi) = scene.instance_bounds(i);
            Aabb {
                min: lo.as_vec3().into(),
                max: hi.as_vec3().into(),
            }
        })
        .collect();
    let mut dt = Duration::ZERO;
    let tlas = build_bvh2(&bounds, PARAMS, &mut dt);
    let tlas_seconds = t.elapsed().as_secs_f64();
    check_depth("the instances' TLAS", &tlas.nodes)?;
    let instances: Vec<RtInstance> = tlas
        .primitive_indices
        .iter()
        .map(|&id| {
            let p = &scene.instances[id as usize];
            let w = p.to_world();
            RtInstance {
                world_to_object: world_to_object_rows(p),
                object_to_world: rows(w),
                node_offset: model_nodes[p.model],
                tri_offset: model_tris[p.model],
                model: p.model as u32,
                id,
            }
        })
        .collect();
    let root = nodes.len() as u32;
    for n in &tlas.nodes {
        let mut n = *n;
        if n.prim_count == 0 {
            n.first_index += root;
        }
        nodes.push(n);
    }
    Ok(Accel {
        blas,
        tlas,
        nodes,
        tris,
        attrs,
        materials,
        texels: tex.texels,
        instances,
        scene: RtScene {
            tlas_root: root,
            ground: scene.config.ground.enabled as u32,
            _pad: [0; 2],
        },
        model_tris,
        blas_seconds,
        tlas_seconds,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use obvhs::bvh2::node::Bvh2Node;

    /// A chain: every inner node's first child a leaf, its second the next inner node.
    fn chain(levels: usize) -> Vec<Bvh2Node> {
        let mut nodes = vec![Bvh2Node::default(); 2 * levels - 1];
        for k in 0..levels - 1 {
            nodes[2 * k].prim_count = 0;
            nodes[2 * k].first_index = 2 * k as u32 + 1;
            nodes[2 * k + 1].prim_count = 1;
        }
        let last = nodes.len() - 1;
        nodes[last].prim_count = 1;
        nodes
    }

    #[test]
    fn bvhs_deeper_than_the_trace_stack_are_refused() {
        assert_eq!(depth(&chain(1)), 1);
        assert_eq!(depth(&chain(5)), 5);
        assert!(check_depth("x", &chain(layout::TRACE_STACK + 1)).is_ok());
        let e = check_depth("model \"deep\"", &chain(layout::TRACE_STACK + 2))
            .unwrap_err()
            .to_string();
        assert!(e.contains("deep") && e.contains("66 levels"), "{e}");
    }
}
