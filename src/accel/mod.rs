//! Acceleration structures: one BVH2 (obvhs) per plant model over its triangles, and a TLAS
//! over the instances' world bounds with full affine transforms, flattened into the buffers the
//! trace kernels read (layout.rs). Also the materials and an RGBA8 texel buffer for alpha tests
//! and texture colour.
//!
//! Flattening: every model's BVH2 is collapsed into 4-wide nodes laid out depth first
//! (wide.rs), which the kernels traverse; its triangles (reordered into BVH leaf order) are
//! concatenated, and child and leaf indices rebased, so the kernels need no per-model offsets
//! apart from each instance's roots. The node buffer holds the TLAS (BVH2, laid out depth
//! first) and each model's BVH2 root, whose box an instance's rays test before entering its
//! wide tree. TLAS leaves index the instance array, which is stored in TLAS order; each
//! instance keeps its original id.

pub mod layout;
pub mod reference;
pub mod textures;
pub mod wide;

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
    /// The TLAS, and each model's BVH2 root (its box; `first_index` is its wide root).
    pub nodes: Vec<RtNode>,
    /// The models' BLASes as 4-wide nodes (what the kernels traverse below the TLAS).
    pub wide: Vec<RtWide>,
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

/// BVH2 build quality: obvhs's slow preset (spatial pre-splits of large triangles, so a
/// triangle may sit in several leaves; about 0.25 s for 300K triangles on 2 cores). With the
/// wide nodes it traced the canopy's camera rays 5-10 % faster than the medium preset (0.1 s),
/// which the kernels used until then (docs/renderer.md).
const PARAMS: BvhBuildParams = BvhBuildParams::slow_build();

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
    let mut bvh = build_bvh2_from_tris(&tris, PARAMS, &mut dt);
    wide::group_leaves(&mut bvh);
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

/// Appends one tree's nodes in depth-first order and returns its root's index: every sibling
/// pair stays together and in its order (so traversal, and every hit, is unchanged), and a
/// node's first child's subtree follows it in memory, so a descent reads nearby lines instead of
/// wherever obvhs's builder left them. Leaves' primitive indices are rebased by `leaf_base`.
fn flatten(out: &mut Vec<RtNode>, tree: &[RtNode], leaf_base: u32) -> u32 {
    let base = out.len() as u32;
    // Never empty: scenes refuse models without triangles and lists without instances.
    if tree.is_empty() {
        return base;
    }
    // order[k]: the tree's node at position base + k; at[i]: position of tree node i.
    let mut order = vec![0usize];
    let mut at = vec![0u32; tree.len()];
    let mut todo = vec![0usize];
    while let Some(i) = todo.pop() {
        if tree[i].prim_count == 0 {
            let c = tree[i].first_index as usize;
            for s in [c, c + 1] {
                at[s] = order.len() as u32;
                order.push(s);
            }
            todo.push(c + 1);
            todo.push(c);
        }
    }
    out.extend(order.iter().map(|&i| {
        let mut n = tree[i];
        n.first_index = if n.prim_count == 0 {
            base + at[n.first_index as usize]
        } else {
            n.first_index + leaf_base
        };
        n
    }));
    base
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
    let mut wide_nodes = Vec::new();
    let mut tris = Vec::new();
    let mut attrs = Vec::new();
    let (mut model_nodes, mut model_tris, mut material_base) = (Vec::new(), Vec::new(), Vec::new());
    let mut model_wide = Vec::new();
    let mut tex = textures::Atlas::default();
    let mut materials = Vec::new();
    for (k, (b, m)) in blas.iter().zip(&scene.models).enumerate() {
        let to = tris.len() as u32;
        model_tris.push(to);
        material_base.push(materials.len() as u32);
        for info in &m.geometry.materials {
            materials.push(textures::material(info, &m.bake.bands, &mut tex)?);
        }
        // The kernels traverse the wide tree; of the BVH2 they keep only the root, whose box
        // an instance's rays test before entering.
        let wide_root = wide::widen(&mut wide_nodes, &b.bvh.nodes, to);
        model_wide.push(wide_root);
        model_nodes.push(nodes.len() as u32);
        nodes.push(RtNode {
            first_index: wide_root,
            ..b.bvh.nodes[0]
        });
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
                wide_root: model_wide[p.model],
                _pad: [0; 3],
            }
        })
        .collect();
    let root = flatten(&mut nodes, &tlas.nodes, 0);
    Ok(Accel {
        blas,
        tlas,
        nodes,
        wide: wide_nodes,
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

    /// Leaves of a tree from `root`, depth first, first child first: (box, prims, first).
    fn leaves(nodes: &[Bvh2Node], root: usize) -> Vec<([f32; 6], u32, u32)> {
        let (mut out, mut todo) = (Vec::new(), vec![root]);
        while let Some(i) = todo.pop() {
            let n = &nodes[i];
            if n.prim_count == 0 {
                todo.push(n.first_index as usize + 1);
                todo.push(n.first_index as usize);
            } else {
                let (a, b) = (n.aabb.min, n.aabb.max);
                out.push(([a.x, a.y, a.z, b.x, b.y, b.z], n.prim_count, n.first_index));
            }
        }
        out
    }

    #[test]
    fn flattening_keeps_every_pair_and_leaf_in_order_and_puts_children_after_parents() {
        let tris: Vec<Triangle> = (0..500)
            .map(|k| {
                let p = Vec3A::new(
                    (k % 10) as f32,
                    (k / 10 % 10) as f32,
                    (k / 100) as f32 * 0.7,
                );
                Triangle {
                    v0: p,
                    v1: p + Vec3A::new(0.5, 0.1, 0.0),
                    v2: p + Vec3A::new(0.0, 0.4, 0.3),
                }
            })
            .collect();
        let mut dt = Duration::ZERO;
        let bvh = build_bvh2_from_tris(&tris, PARAMS, &mut dt);
        let mut out = vec![Bvh2Node::default(); 3];
        let root = flatten(&mut out, &bvh.nodes, 7) as usize;
        assert_eq!((root, out.len()), (3, 3 + bvh.nodes.len()));
        let firsts: std::collections::HashSet<u32> = out[3..]
            .iter()
            .filter(|n| n.prim_count == 0)
            .map(|n| n.first_index)
            .collect();
        for (k, n) in out.iter().enumerate().skip(3) {
            if n.prim_count == 0 {
                assert!(n.first_index as usize > k, "children after their parent");
                if firsts.contains(&(k as u32)) {
                    // Depth first: a first child's own children follow its pair.
                    assert_eq!(n.first_index as usize, k + 2);
                }
            }
        }
        let want: Vec<_> = leaves(&bvh.nodes, 0)
            .into_iter()
            .map(|(b, c, f)| (b, c, f + 7))
            .collect();
        assert_eq!(leaves(&out, root), want);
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
