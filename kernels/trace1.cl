/* Ray tracing in the GPU shape (cl::shape, TraceShape::Rays): one ray per work-item, the same
 * two-level structure as trace.cl's packets (TLAS BVH2, 4-wide BLAS nodes) and the same
 * per-ray arithmetic, so a ray meets the same triangle at the same t whichever shape traces it
 * (tests/trace.rs compares them). Traversal is while-while in the manner of Aila and Laine
 * (2009): at each wide node the ray tests its four children, keeps the leaves it enters and
 * pushes the inner ones nearest-last on a short private stack; the kept leaves' triangles are
 * tested before the next node is fetched. No local memory and no barriers: work-groups of any
 * size the device allows. Buffers and constants as trace.cl. */

typedef struct {
    float3 o, d, inv;
} RtRay1;

typedef struct {
    float t, u, v;
    int inst, prim;
} RtHit1;

inline float rt_safe_inv1(float d) { return 1.0f / (fabs(d) > 1e-20f ? d : copysign(1e-20f, d)); }

inline RtRay1 rt_ray1(float3 o, float3 d) {
    RtRay1 r;
    r.o = o;
    r.d = d;
    r.inv = (float3)(rt_safe_inv1(d.x), rt_safe_inv1(d.y), rt_safe_inv1(d.z));
    return r;
}

/* Whether the ray meets the box [lo, hi] before `tmax` (trace.cl's rt_slab, one lane). */
inline int rt_slab1(float3 lo, float3 hi, const RtRay1 *r, float tmax) {
    const float ax = (lo.x - r->o.x) * r->inv.x, bx = (hi.x - r->o.x) * r->inv.x;
    const float ay = (lo.y - r->o.y) * r->inv.y, by = (hi.y - r->o.y) * r->inv.y;
    const float az = (lo.z - r->o.z) * r->inv.z, bz = (hi.z - r->o.z) * r->inv.z;
    const float tn = RT_MAX(RT_MAX(RT_MIN(ax, bx), RT_MIN(ay, by)), RT_MAX(RT_MIN(az, bz), 0.0f));
    const float tf = RT_MIN(RT_MIN(RT_MAX(ax, bx), RT_MAX(ay, by)), RT_MIN(RT_MAX(az, bz), tmax));
    return tn <= tf;
}

/* Triangles [first, first + count) against the ray (trace.cl's rt_leaf, one lane); with
 * `anyhit`, returns 1 at the first hit. */
inline int rt_leaf1(global const RtTri *tris, global const RtTriAttr *attrs, global const RtMaterial *mats,
                    global const uint *texels, const RtRay1 *r, uint first, uint count, int inst, RtHit1 *h,
                    int anyhit) {
    for (uint k = first; k < first + count; k++) {
        global const RtTri *tri = tris + k;
        const float4 e1 = tri->e1, e2 = tri->e2, v0 = tri->v0;
        const float px = r->d.y * e2.z - r->d.z * e2.y;
        const float py = r->d.z * e2.x - r->d.x * e2.z;
        const float pz = r->d.x * e2.y - r->d.y * e2.x;
        const float det = e1.x * px + e1.y * py + e1.z * pz;
        const float inv = 1.0f / det;
        const float sx = r->o.x - v0.x, sy = r->o.y - v0.y, sz = r->o.z - v0.z;
        const float u = (sx * px + sy * py + sz * pz) * inv;
        const float qx = sy * e1.z - sz * e1.y;
        const float qy = sz * e1.x - sx * e1.z;
        const float qz = sx * e1.y - sy * e1.x;
        const float v = (r->d.x * qx + r->d.y * qy + r->d.z * qz) * inv;
        const float t = (e2.x * qx + e2.y * qy + e2.z * qz) * inv;
        if (!(det != 0.0f && u >= 0.0f && v >= 0.0f && u + v <= 1.0f && t > 0.0f && t < h->t)) continue;
        if (v0.w != 0.0f) {
            /* Cut-out cards: a transparent texel lets the ray through. */
            global const RtTriAttr *at = attrs + k;
            const float w = 1.0f - u - v;
            const float2 uv = w * at->uv[0] + u * at->uv[1] + v * at->uv[2];
            if (rt_texel(mats + at->material, texels, uv.x, uv.y).w < 0.5f) continue;
        }
        h->t = t;
        h->u = u;
        h->v = v;
        h->inst = inst;
        h->prim = (int)k;
        if (anyhit) return 1;
    }
    return 0;
}

/* One BLAS from wide node `root` with an object-space ray; 1 once an any-hit ray is blocked. */
inline int rt_blas1(global const RtWide *wide, global const RtTri *tris, global const RtTriAttr *attrs,
                    global const RtMaterial *mats, global const uint *texels, const RtRay1 *r, uint root, int inst,
                    RtHit1 *h, int anyhit) {
    uint stack[RT_WIDE_STACK];
    int sp = 0;
    uint node = root;
    while (node != RT_WIDE_EMPTY) {
        global const RtWide *w = wide + node;
        global const float *lo = (global const float *)w->lo, *hi = (global const float *)w->hi;
        global const uint *ch = (global const uint *)&w->child, *ct = (global const uint *)&w->count;
        uint next[4], leaf_first[4], leaf_count[4];
        float key[4];
        int nn = 0, leaves = 0;
        for (int s = 0; s < 4; s++) {
            if (ch[s] == RT_WIDE_EMPTY) continue;
            const float3 blo = (float3)(lo[s], lo[4 + s], lo[8 + s]), bhi = (float3)(hi[s], hi[4 + s], hi[8 + s]);
            if (!rt_slab1(blo, bhi, r, h->t)) continue;
            if ((ct[s] & RT_WIDE_INNER) == 0u) {
                leaf_first[leaves] = ch[s];
                leaf_count[leaves++] = ct[s];
                continue;
            }
            rt_insert_child(key, next, &nn, anyhit ? (float)s : dot(blo + bhi, r->d), ch[s]);
        }
        for (int j = 0; j < leaves; j++)
            if (rt_leaf1(tris, attrs, mats, texels, r, leaf_first[j], leaf_count[j], inst, h, anyhit)) return 1;
        node = rt_descend(stack, &sp, next, nn);
    }
    return 0;
}

/* Two-level traversal of one world-space ray (tmax <= 0: inactive), then the ground plane. */
inline RtHit1 rt_trace1_ray(float3 o, float3 d, float tmax, global const RtNode *nodes, global const RtWide *wide,
                            global const RtTri *tris, global const RtTriAttr *attrs, global const RtMaterial *mats,
                            global const uint *texels, global const RtInstance *insts, constant RtScene *sc,
                            int anyhit) {
    RtHit1 h;
    h.t = tmax > 0.0f ? tmax : 0.0f;
    h.u = h.v = 0.0f;
    h.inst = h.prim = (int)RT_MISS;
    if (!(tmax > 0.0f)) return h;
    const RtRay1 w = rt_ray1(o, d);
    uint stack[RT_STACK];
    int sp = 0;
    uint node = sc->tlas_root;
    int blocked = 0;
    if (rt_slab1(nodes[node].min.xyz, nodes[node].max.xyz, &w, h.t)) {
        for (;;) {
            global const RtNode *nd = nodes + node;
            if (nd->prim_count == 0) {
                global const RtNode *c = nodes + nd->first_index;
                const int a0 = rt_slab1(c[0].min.xyz, c[0].max.xyz, &w, h.t);
                const int a1 = rt_slab1(c[1].min.xyz, c[1].max.xyz, &w, h.t);
                const int near1 = (a0 && a1 && !anyhit) ? rt_behind(c, d) : 0;
                if (rt_tlas_next(a0, a1, near1, nd->first_index, stack, &sp, &node)) continue;
            } else {
                for (uint k = nd->first_index; k < nd->first_index + nd->prim_count && !blocked; k++) {
                    global const RtInstance *in = insts + k;
                    /* Object-space ray: same t, since the direction is not renormalised. */
                    const float4 a = in->world_to_object[0], b = in->world_to_object[1], c = in->world_to_object[2];
                    const RtRay1 r = rt_ray1((float3)(a.x * o.x + a.y * o.y + a.z * o.z + a.w,
                                                      b.x * o.x + b.y * o.y + b.z * o.z + b.w,
                                                      c.x * o.x + c.y * o.y + c.z * o.z + c.w),
                                             (float3)(a.x * d.x + a.y * d.y + a.z * d.z, b.x * d.x + b.y * d.y + b.z * d.z,
                                                      c.x * d.x + c.y * d.y + c.z * d.z));
                    global const RtNode *root = nodes + in->node_offset;
                    if (!rt_slab1(root->min.xyz, root->max.xyz, &r, h.t)) continue;
                    blocked = rt_blas1(wide, tris, attrs, mats, texels, &r, in->wide_root, (int)k, &h, anyhit);
                }
                if (blocked) break;
            }
            if (sp == 0) break;
            node = stack[--sp];
        }
    }
    if (sc->ground && !blocked) {
        const float tg = -o.z / d.z;
        if (d.z < 0.0f && o.z > 0.0f && tg < h.t) {
            h.t = tg;
            h.inst = (int)RT_GROUND;
        }
    }
    return h;
}

inline RtHit1 rt_trace1(global const float *rays, uint n, uint i, global const RtNode *nodes, global const RtWide *wide,
                        global const RtTri *tris, global const RtTriAttr *attrs, global const RtMaterial *mats,
                        global const uint *texels, global const RtInstance *insts, constant RtScene *sc, int anyhit) {
    const float3 o = (float3)(rays[RT_RAY_OX * n + i], rays[RT_RAY_OY * n + i], rays[RT_RAY_OZ * n + i]);
    const float3 d = (float3)(rays[RT_RAY_DX * n + i], rays[RT_RAY_DY * n + i], rays[RT_RAY_DZ * n + i]);
    return rt_trace1_ray(o, d, rays[RT_RAY_TMAX * n + i], nodes, wide, tris, attrs, mats, texels, insts, sc, anyhit);
}

/* Closest hit of ray i for work-item i (coalesced SoA reads and writes). */
kernel void rt_closest1(RT_TRACE_ARGS, global float *restrict hit_f, global uint *restrict hit_u) {
    const uint i = get_global_id(0);
    if (i >= n) return;
    const RtHit1 h = rt_trace1(rays, n, i, nodes, wide, tris, attrs, mats, texels, insts, sc, 0);
    hit_f[RT_HIT_T * n + i] = h.t;
    hit_f[RT_HIT_U * n + i] = h.u;
    hit_f[RT_HIT_V * n + i] = h.v;
    hit_u[RT_HIT_INST * n + i] = (uint)h.inst;
    hit_u[RT_HIT_PRIM * n + i] = (uint)h.prim;
}

/* Any hit of ray i: occluded[i] = 1 if something lies within (0, tmax]. */
kernel void rt_occluded1(RT_TRACE_ARGS, global uint *restrict occluded) {
    const uint i = get_global_id(0);
    if (i >= n) return;
    const RtHit1 h = rt_trace1(rays, n, i, nodes, wide, tris, attrs, mats, texels, insts, sc, 1);
    occluded[i] = h.inst != (int)RT_MISS ? 1u : 0u;
}
