//! Structs the ray-tracing and shading kernels read, each described once with
//! `kernel_struct!` (cl/layout.rs): the C typedefs, their asserts and the start-up probe come
//! from here. Rules: `#[repr(C)]`, Pod, no `float3`.

use bytemuck::{Pod, Zeroable};

use crate::cl::prelude::Parts;
use crate::kernel_struct;

/// `instance` of a ray that hit the ground plane.
pub const GROUND: u32 = u32::MAX - 1;
/// `instance` of a ray that hit nothing.
pub const MISS: u32 = u32::MAX;

/// A structure-of-arrays buffer the kernels share with the host: `fields` words per element,
/// stored field-major (field f of element i of n at f * n + i). The kernels index it with the
/// generated `#define`s (each field's name is its define, `words` the count), so the stride
/// and the field order have this one source.
pub struct SoaLayout {
    pub words: &'static str,
    pub fields: &'static [&'static str],
}

impl SoaLayout {
    /// Words per element.
    pub const fn stride(&self) -> usize {
        self.fields.len()
    }

    /// Words of a buffer of `n` elements.
    pub const fn len(&self, n: usize) -> usize {
        self.stride() * n
    }

    /// The index of `field` (its define's name), found at compile time: the host's named
    /// indices ([`RAY_DX`] and the rest) come from the same list as the kernels' defines.
    pub const fn index(&self, field: &str) -> usize {
        let mut k = 0;
        while k < self.fields.len() {
            if eq(self.fields[k].as_bytes(), field.as_bytes()) {
                return k;
            }
            k += 1;
        }
        panic!("no such field in this layout");
    }

    /// The field indices and the count as prelude `#define`s.
    pub fn defines(&self, parts: Parts) -> Parts {
        self.fields
            .iter()
            .enumerate()
            .fold(parts.define(self.words, self.stride()), |p, (k, f)| {
                p.define(f, k)
            })
    }
}

/// A batch of rays: origin, direction, tmax (0: inactive).
pub const RAYS: SoaLayout = SoaLayout {
    words: "RT_RAY_WORDS",
    fields: &[
        "RT_RAY_OX",
        "RT_RAY_OY",
        "RT_RAY_OZ",
        "RT_RAY_DX",
        "RT_RAY_DY",
        "RT_RAY_DZ",
        "RT_RAY_TMAX",
    ],
};
/// Closest hits, float part: distance and barycentrics.
pub const HITS_F: SoaLayout = SoaLayout {
    words: "RT_HIT_F_WORDS",
    fields: &["RT_HIT_T", "RT_HIT_U", "RT_HIT_V"],
};
/// Closest hits, integer part: instance (or RT_GROUND, RT_MISS) and triangle.
pub const HITS_U: SoaLayout = SoaLayout {
    words: "RT_HIT_U_WORDS",
    fields: &["RT_HIT_INST", "RT_HIT_PRIM"],
};

pub const RAY_OX: usize = RAYS.index("RT_RAY_OX");
pub const RAY_OY: usize = RAYS.index("RT_RAY_OY");
pub const RAY_OZ: usize = RAYS.index("RT_RAY_OZ");
pub const RAY_DX: usize = RAYS.index("RT_RAY_DX");
pub const RAY_DY: usize = RAYS.index("RT_RAY_DY");
pub const RAY_DZ: usize = RAYS.index("RT_RAY_DZ");
pub const RAY_TMAX: usize = RAYS.index("RT_RAY_TMAX");
pub const HIT_T: usize = HITS_F.index("RT_HIT_T");
pub const HIT_U: usize = HITS_F.index("RT_HIT_U");
pub const HIT_V: usize = HITS_F.index("RT_HIT_V");
pub const HIT_INST: usize = HITS_U.index("RT_HIT_INST");
pub const HIT_PRIM: usize = HITS_U.index("RT_HIT_PRIM");

/// Writes ray `i` of a batch of `n` in the [`RAYS`] layout (host-made rays, the twins).
pub fn write_ray(r: &mut [f32], n: usize, i: usize, o: [f32; 3], d: [f32; 3], tmax: f32) {
    let fields = [
        (RAY_OX, o[0]),
        (RAY_OY, o[1]),
        (RAY_OZ, o[2]),
        (RAY_DX, d[0]),
        (RAY_DY, d[1]),
        (RAY_DZ, d[2]),
        (RAY_TMAX, tmax),
    ];
    for (c, v) in fields {
        r[c * n + i] = v;
    }
}

const fn eq(a: &[u8], b: &[u8]) -> bool {
    if a.len() != b.len() {
        return false;
    }
    let mut i = 0;
    while i < a.len() {
        if a[i] != b[i] {
            return false;
        }
        i += 1;
    }
    true
}

/// Pushes per wide level: at most 3 deferred slots, over half the BVH2's depth.
pub const fn wide_stack(bvh2_depth: usize) -> usize {
    3 * bvh2_depth.div_ceil(2)
}

/// A BVH2 node, exactly obvhs's `Bvh2Node` (48 bytes): bounds as two float4 (w unused), then
/// `prim_count` (0: inner node) and `first_index` (first child, or first primitive of a leaf),
/// both rebased when the trees are concatenated.
pub type RtNode = obvhs::bvh2::node::Bvh2Node;

/// A triangle as the intersection test wants it: a vertex and two edges (model space). v0's w
/// is 1 where the triangle's material alpha-tests, else 0: a hit on an opaque triangle then
/// needs no look-up of its attributes and material.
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

/// One instance: world-to-object and object-to-world as three float4 rows each, its model's
/// root box (in the node buffer) and triangles, its model, its index in the scene, and its
/// model's wide tree.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct RtInstance {
    pub world_to_object: [[f32; 4]; 3],
    pub object_to_world: [[f32; 4]; 3],
    pub node_offset: u32,
    pub tri_offset: u32,
    pub model: u32,
    pub id: u32,
    /// Root of its model's wide BLAS in the wide-node buffer.
    pub wide_root: u32,
    pub _pad: [u32; 3],
}

/// A 4-wide BLAS node (accel::wide): its up to four children's boxes, one axis per float4
/// across the slots (so a packet tests a child with scalar bounds), then per slot in `child`
/// the child's wide node, the first of its `count` triangles (a leaf), or WIDE_EMPTY. An inner
/// slot's `count` is WIDE_INNER plus a prefetch hint: the child's own leaf slots' run of
/// triangles, its first below WIDE_HINT_SHIFT and its length above.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct RtWide {
    pub lo: [[f32; 4]; 3],
    pub hi: [[f32; 4]; 3],
    pub child: [u32; 4],
    pub count: [u32; 4],
}

/// A wide node's unused slot.
pub const WIDE_EMPTY: u32 = u32::MAX;
/// Flag in `RtWide::count` of an inner slot (a leaf's count stays below it).
pub const WIDE_INNER: u32 = 1 << 31;
/// An inner slot's hint: triangles of the run below this bit, their number (5 bits) above.
pub const WIDE_HINT_SHIFT: u32 = 26;
/// Bytes of a slot's triangles that a packet entering it requests at most (about 5 triangles,
/// measured best of 128-1024 for the hint).
pub const PREFETCH_TRI_BYTES: u32 = 256;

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

kernel_struct!(RtNode as "RtNode" {
    "float4 min" => aabb.min, "float4 max" => aabb.max,
    "uint prim_count" => prim_count, "uint first_index" => first_index,
});
kernel_struct!(RtTri as "RtTri" { "float4 v0" => v0, "float4 e1" => e1, "float4 e2" => e2 });
kernel_struct!(RtTriAttr as "RtTriAttr" { "float2 uv[3]" => uv, "uint material" => material });
kernel_struct!(RtMaterial as "RtMaterial" {
    "float4 kd" => kd, "float4 ks" => ks, "float4 kt" => kt,
    "uint tex_offset" => tex_offset, "uint tex_w" => tex_w, "uint tex_h" => tex_h,
    "uint flags" => flags,
});
kernel_struct!(RtInstance as "RtInstance" {
    "float4 world_to_object[3]" => world_to_object, "float4 object_to_world[3]" => object_to_world,
    "uint node_offset" => node_offset, "uint tri_offset" => tri_offset,
    "uint model" => model, "uint id" => id, "uint wide_root" => wide_root,
});
kernel_struct!(RtWide as "RtWide" {
    "float4 lo[3]" => lo, "float4 hi[3]" => hi, "uint4 child" => child, "uint4 count" => count,
});
kernel_struct!(RtScene as "RtScene" { "uint tlas_root" => tlas_root, "uint ground" => ground });

/// Entries of the trace kernels' traversal stacks (TLAS and BLAS each). A BVH whose depth
/// needs more is refused when built (accel::check_depth), so no subtree is ever dropped.
pub const TRACE_STACK: usize = 64;

/// The counters of the counting trace kernel (`rt_trace_count`), per packet of 8 rays, in the
/// order it writes them (generated as RT_C_*; RT_NCOUNT of them).
pub const TRACE_COUNTERS: [(&str, &str); 8] = [
    ("RT_C_TLAS_NODES", "TLAS interior nodes visited"),
    (
        "RT_C_TLAS_LANES",
        "lanes hitting a child, summed over TLAS visits",
    ),
    ("RT_C_INST_TESTS", "instance boxes tested"),
    ("RT_C_INST_ENTERED", "instances entered"),
    ("RT_C_BLAS_NODES", "BLAS interior nodes visited"),
    (
        "RT_C_BLAS_LANES",
        "lanes hitting a child, summed over BLAS visits",
    ),
    ("RT_C_TRIS", "triangles tested"),
    ("RT_C_RAYS", "active rays"),
];

// obvhs's node must keep the size the kernels index by.
const _: () = assert!(std::mem::size_of::<RtNode>() == 48);
// Two cache lines: the kernels prefetch a wide node as 128 bytes.
const _: () = assert!(std::mem::size_of::<RtWide>() == 128);

/// The ray-tracing layer's share of the program.
pub fn kernel_parts() -> Parts {
    let counters = TRACE_COUNTERS
        .iter()
        .enumerate()
        .fold(Parts::default(), |p, (k, (name, _))| p.define(name, k));
    let parts = counters
        .shared::<RtNode>()
        .shared::<RtTri>()
        .shared::<RtTriAttr>()
        .shared::<RtMaterial>()
        .shared::<RtInstance>()
        .shared::<RtScene>()
        .shared::<RtWide>()
        .define("RT_MAT_LEAF", format!("{MAT_LEAF}u"))
        .define("RT_MAT_ALPHA_TEST", format!("{MAT_ALPHA_TEST}u"))
        .define("RT_MAT_TEXTURE", format!("{MAT_TEXTURE}u"))
        .define("RT_GROUND", format!("0x{GROUND:08X}u"))
        .define("RT_MISS", format!("0x{MISS:08X}u"))
        .define("RT_STACK", TRACE_STACK.to_string())
        .define("RT_WIDE_STACK", wide_stack(TRACE_STACK + 1).to_string())
        .define("RT_WIDE_EMPTY", format!("0x{WIDE_EMPTY:08X}u"))
        .define("RT_WIDE_INNER", format!("0x{WIDE_INNER:08X}u"))
        .define("RT_WIDE_HINT_SHIFT", format!("{WIDE_HINT_SHIFT}u"))
        .define("RT_PREFETCH_TRI_BYTES", format!("{PREFETCH_TRI_BYTES}u"))
        .define("RT_NCOUNT", TRACE_COUNTERS.len().to_string());
    let parts = [&RAYS, &HITS_F, &HITS_U]
        .iter()
        .fold(parts, |p, l| l.defines(p));
    parts
        .source("rt_types.cl", include_str!("../../kernels/rt_types.cl"))
        .source("trace.cl", include_str!("../../kernels/trace.cl"))
        .source("trace1.cl", include_str!("../../kernels/trace1.cl"))
}
