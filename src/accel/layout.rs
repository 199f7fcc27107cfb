//! Structs the ray-tracing and shading kernels read (kernels/rt_types.cl). Same rules as
//! cl/layout.rs: `#[repr(C)]`, Pod, no `float3`; sizes and offsets asserted here, in the kernel
//! (`_Static_assert` against the prelude's values) and by the start-up probe.

use bytemuck::{Pod, Zeroable};
use std::mem::{offset_of, size_of};

/// A BVH2 node, exactly obvhs's `Bvh2Node` (48 bytes): bounds as two float4 (w unused), then
/// `prim_count` (0: inner node) and `first_index` (first child, or first primitive of a leaf),
/// both rebased when the trees are concatenated.
pub type RtNode = obvhs::bvh2::node::Bvh2Node;

/// A triangle as the intersection test wants it: a vertex and two edges (model space).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct RtTri {
    pub v0: [f32; 4],
    pub e1: [f32; 4],
    pub e2: [f32; 4],
}

/// Per triangle: texture coordinates of its vertices and its (global) material.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct RtTriAttr {
    pub uv: [[f32; 2]; 3],
    pub material: u32,
    pub _pad: u32,
}

/// Material flags.
pub const MAT_LEAF: u32 = 1;
pub const MAT_ALPHA_TEST: u32 = 2;
pub const MAT_TEXTURE: u32 = 4;

/// A material: diffuse (`kd`, w unused), specular (`ks`, w = Phong exponent), leaf
/// transmittance (`kt`, rgb), and an RGBA8 texture in the texel buffer.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct RtMaterial {
    pub kd: [f32; 4],
    pub ks: [f32; 4],
    pub kt: [f32; 4],
    pub tex_offset: u32,
    pub tex_w: u32,
    pub tex_h: u32,
    pub flags: u32,
}

/// One instance: world-to-object and object-to-world as three float4 rows each, where its
/// model's nodes and triangles start, its model, and its index in the scene.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct RtInstance {
    pub world_to_object: [[f32; 4]; 3],
    pub object_to_world: [[f32; 4]; 3],
    pub node_offset: u32,
    pub tri_offset: u32,
    pub model: u32,
    pub id: u32,
}

/// Scene-wide trace parameters.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct RtScene {
    /// Root of the TLAS in the node buffer.
    pub tlas_root: u32,
    /// 1 if the ground plane z = 0 takes part.
    pub ground: u32,
    pub _pad: [u32; 2],
}

const _: () = {
    assert!(size_of::<RtNode>() == 48);
    assert!(size_of::<RtTri>() == 48);
    assert!(size_of::<RtTriAttr>() == 32);
    assert!(offset_of!(RtTriAttr, material) == 24);
    assert!(size_of::<RtMaterial>() == 64);
    assert!(offset_of!(RtMaterial, tex_offset) == 48);
    assert!(size_of::<RtInstance>() == 112);
    assert!(offset_of!(RtInstance, node_offset) == 96);
    assert!(size_of::<RtScene>() == 16);
};

/// `(name, value)` pairs for the prelude's `#define`s and the probe.
pub fn layout_defines() -> Vec<(&'static str, usize)> {
    vec![
        ("RT_NODE_SIZE", size_of::<RtNode>()),
        ("RT_TRI_SIZE", size_of::<RtTri>()),
        ("RT_TRI_ATTR_SIZE", size_of::<RtTriAttr>()),
        (
            "RT_TRI_ATTR_OFFSET_MATERIAL",
            offset_of!(RtTriAttr, material),
        ),
        ("RT_MATERIAL_SIZE", size_of::<RtMaterial>()),
        ("RT_MATERIAL_OFFSET_TEX", offset_of!(RtMaterial, tex_offset)),
        ("RT_INSTANCE_SIZE", size_of::<RtInstance>()),
        (
            "RT_INSTANCE_OFFSET_NODE",
            offset_of!(RtInstance, node_offset),
        ),
        ("RT_SCENE_SIZE", size_of::<RtScene>()),
        ("RT_MAT_LEAF", MAT_LEAF as usize),
        ("RT_MAT_ALPHA_TEST", MAT_ALPHA_TEST as usize),
        ("RT_MAT_TEXTURE", MAT_TEXTURE as usize),
    ]
}
