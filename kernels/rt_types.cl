/* Helpers shared by trace.cl and shade.cl. The ray-tracing structs (RtNode, RtTri,
 * RtTriAttr, RtMaterial, RtInstance, RtScene) and the RT_* constants come from the generated
 * prelude (src/accel/layout.rs). */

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

/* Ray i of an SoA batch of n (accel::layout::RAYS): origin, direction, tmax (0: inactive). */
inline void rt_set_ray(global float *r, uint n, uint i, float3 o, float3 d, float tmax) {
    r[RT_RAY_OX * n + i] = o.x;
    r[RT_RAY_OY * n + i] = o.y;
    r[RT_RAY_OZ * n + i] = o.z;
    r[RT_RAY_DX * n + i] = d.x;
    r[RT_RAY_DY * n + i] = d.y;
    r[RT_RAY_DZ * n + i] = d.z;
    r[RT_RAY_TMAX * n + i] = tmax;
}

inline float3 rt_apply(global const float4 *rows, float3 p, float w) {
    const float4 q = (float4)(p, w);
    return (float3)(dot(rows[0], q), dot(rows[1], q), dot(rows[2], q));
}
