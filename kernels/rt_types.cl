/* Ray-tracing structs shared with the host (src/accel/layout.rs), checked against the
 * prelude's RT_* sizes, and helpers used by trace.cl and shade.cl. */

typedef struct {
    float4 min;           /* w unused */
    float4 max;
    uint prim_count;      /* 0: inner node */
    uint first_index;     /* first child (inner) or first primitive (leaf), rebased */
    uint meta1, meta2;
} RtNode;

typedef struct {
    float4 v0, e1, e2;    /* vertex and edges, model space */
} RtTri;

typedef struct {
    float2 uv[3];
    uint material;
    uint pad;
} RtTriAttr;

typedef struct {
    float4 kd;            /* diffuse rgb */
    float4 ks;            /* specular rgb, w = Phong exponent */
    float4 kt;            /* leaf transmittance rgb */
    uint tex_offset, tex_w, tex_h, flags;
} RtMaterial;

typedef struct {
    float4 w2o[3];        /* world to object, rows */
    float4 o2w[3];        /* object to world, rows */
    uint node_offset, tri_offset, model, id;
} RtInstance;

typedef struct {
    uint tlas_root, ground, pad0, pad1;
} RtScene;

_Static_assert(sizeof(RtNode) == RT_NODE_SIZE, "RtNode size differs from the host");
_Static_assert(sizeof(RtTri) == RT_TRI_SIZE, "RtTri size differs from the host");
_Static_assert(sizeof(RtTriAttr) == RT_TRI_ATTR_SIZE, "RtTriAttr size differs from the host");
_Static_assert(__builtin_offsetof(RtTriAttr, material) == RT_TRI_ATTR_OFFSET_MATERIAL, "RtTriAttr.material offset");
_Static_assert(sizeof(RtMaterial) == RT_MATERIAL_SIZE, "RtMaterial size differs from the host");
_Static_assert(__builtin_offsetof(RtMaterial, tex_offset) == RT_MATERIAL_OFFSET_TEX, "RtMaterial.tex_offset offset");
_Static_assert(sizeof(RtInstance) == RT_INSTANCE_SIZE, "RtInstance size differs from the host");
_Static_assert(__builtin_offsetof(RtInstance, node_offset) == RT_INSTANCE_OFFSET_NODE, "RtInstance.node_offset offset");
_Static_assert(sizeof(RtScene) == RT_SCENE_SIZE, "RtScene size differs from the host");

#define RT_GROUND 0xFFFFFFFEu
#define RT_MISS 0xFFFFFFFFu

/* Texel (RGBA in 0..1) at (u, v), nearest, wrapping; v = 0 is the bottom row (as
 * accel::textures::texel). */
inline float4 rt_texel(global const RtMaterial *m, global const uint *texels, float u, float v) {
    if (m->tex_w == 0) return (float4)(1.0f);
    const float fu = u - floor(u), fv = 1.0f - (v - floor(v));
    const uint x = min((uint)(fu * (float)m->tex_w), m->tex_w - 1);
    const uint y = min((uint)(fv * (float)m->tex_h), m->tex_h - 1);
    const uint p = texels[m->tex_offset + y * m->tex_w + x];
    return (float4)((float)(p & 255u), (float)((p >> 8) & 255u), (float)((p >> 16) & 255u), (float)(p >> 24)) / 255.0f;
}

inline float3 rt_apply(global const float4 *rows, float3 p, float w) {
    const float4 q = (float4)(p, w);
    return (float3)(dot(rows[0], q), dot(rows[1], q), dot(rows[2], q));
}
