/* Packet ray tracing: each work-item traces 8 rays as float8 lanes through the TLAS (BVH2,
 * obvhs layout) and the instances' BLASes (4-wide nodes, accel::wide), so traversal is vector
 * code whatever PoCL's work-item vectoriser does with loops (docs/platform.md). A node is
 * entered when any active lane hits its box; the packet descends into the child nearest
 * along its summed direction.
 *
 * Rays (SoA, n a multiple of 8; the field order is accel::layout's RAYS, HITS_F and HITS_U, as the
 * generated RT_RAY_* and RT_HIT_*): rays[c * n + i] for c = ox, oy, oz, dx, dy, dz, tmax; a ray with
 * tmax <= 0 is inactive. Closest hits: hit_f[0 n + i] = t, [1 n + i] = u, [2 n + i] = v;
 * hit_u[0 n + i] = instance (index into the instance array, RT_GROUND or RT_MISS),
 * [1 n + i] = triangle (flat BVH order). Barycentrics: p = v0 + u e1 + v e2. */

/* RT_STACK, RT_WIDE_STACK (generated): the host refuses BVHs deeper than the stacks hold. */
/* Traversal counters of the counting kernel (rt_trace_count): `cnt` is a private array of
 * RT_NCOUNT (RT_C_* indices, generated from accel::layout::TRACE_COUNTERS), or 0 in the
 * rendering kernels, where the counting folds away when inlined. */
#define RT_COUNT(k, v) do { if (cnt) cnt[k] += (v); } while (0)
inline uint rt_lanes(int8 m) {
    const int8 one = m & (int8)(1);
    return (uint)(one.s0 + one.s1 + one.s2 + one.s3 + one.s4 + one.s5 + one.s6 + one.s7);
}
/* Whether any lane of a mask (lanes 0 or -1) is set, as one OR-reduction: PoCL compiled any()
 * into a branch per lane here (perf annotate), and the kernels call it at every box and
 * triangle (canopy camera rays 15 % faster, same hits). */
inline __attribute__((always_inline)) int rt_any(int8 m) {
    const int4 a = m.lo | m.hi;
    const int2 b = a.lo | a.hi;
    return (b.x | b.y) < 0;
}
#define RT_MIN(a, b) ((a) < (b) ? (a) : (b))
#define RT_MAX(a, b) ((a) > (b) ? (a) : (b))

typedef struct {
    float8 ox, oy, oz, dx, dy, dz, ix, iy, iz;
} RtRays8;

inline float8 rt_safe_inv(float8 d) {
    const float8 tiny = (float8)(1e-20f);
    return 1.0f / (fabs(d) > tiny ? d : copysign(tiny, d));
}

inline RtRays8 rt_rays(float8 ox, float8 oy, float8 oz, float8 dx, float8 dy, float8 dz) {
    RtRays8 r;
    r.ox = ox; r.oy = oy; r.oz = oz; r.dx = dx; r.dy = dy; r.dz = dz;
    r.ix = rt_safe_inv(dx); r.iy = rt_safe_inv(dy); r.iz = rt_safe_inv(dz);
    return r;
}

/* Lanes (of `active`) whose ray meets the box [lo, hi] before `tmax` (slab test). */
inline __attribute__((always_inline)) int8 rt_slab(float3 lo, float3 hi, const RtRays8 *r, float8 tmax, int8 active) {
    const float8 ax = (lo.x - r->ox) * r->ix, bx = (hi.x - r->ox) * r->ix;
    const float8 ay = (lo.y - r->oy) * r->iy, by = (hi.y - r->oy) * r->iy;
    const float8 az = (lo.z - r->oz) * r->iz, bz = (hi.z - r->oz) * r->iz;
    const float8 tn = RT_MAX(RT_MAX(RT_MIN(ax, bx), RT_MIN(ay, by)), RT_MAX(RT_MIN(az, bz), (float8)(0.0f)));
    const float8 tf = RT_MIN(RT_MIN(RT_MAX(ax, bx), RT_MAX(ay, by)), RT_MIN(RT_MAX(az, bz), tmax));
    return active & (tn <= tf);
}

/* rt_slab of a BVH2 node's box. */
inline int8 rt_box(global const RtNode *n, const RtRays8 *r, float8 tmax, int8 active) {
    return rt_slab(n->min.xyz, n->max.xyz, r, tmax, active);
}

/* Sum of a packet's lanes (its mean direction, up to scale). */
inline float rt_hsum(float8 v) {
    const float4 a = v.lo + v.hi;
    return a.x + a.y + a.z + a.w;
}

/* 1 if the second of two sibling boxes lies nearer along direction `d` than the first. */
inline int rt_behind(global const RtNode *c, float3 d) {
    const float4 s = (c[1].min + c[1].max) - (c[0].min + c[0].max);
    return s.x * d.x + s.y * d.y + s.z * d.z < 0.0f;
}

/* Traversal is bound by the latency of fetching nodes and triangles (the BVH outgrows the
 * L2 cache): a child whose box the packet enters gets its node (or its triangles) requested
 * now, a step before it is read. */
#if defined(__clang__) && defined(__x86_64__)
#define RT_PREFETCH(p) __builtin_prefetch(p) /* PoCL's prefetch() emits nothing */
#else
#define RT_PREFETCH(p) prefetch((global const char *)(p), 64)
#endif
/* Requests `bytes` from p on. */
inline __attribute__((always_inline)) void rt_prefetch_run(global const char *p, uint bytes) {
    if (bytes == 0u) return;
    for (uint k = 0; k < bytes; k += 64) RT_PREFETCH(p + k);
    RT_PREFETCH(p + bytes - 1);
}

/* Hit state of a packet. */
typedef struct {
    float8 t, u, v;
    int8 inst, prim;
} RtHits8;

/* Drops lanes of `m` whose hit on triangle `tri` (of an alpha-tested material: RtTri v0.w)
 * falls on a transparent texel. */
inline int8 rt_alpha(int8 m, float8 u, float8 v, global const RtTriAttr *attr, global const RtMaterial *mats,
                     global const uint *texels) {
    global const RtMaterial *mat = mats + attr->material;
    int b[8];
    float uu[8], vv[8];
    vstore8(m, 0, b);
    vstore8(u, 0, uu);
    vstore8(v, 0, vv);
    for (int k = 0; k < 8; k++) {
        if (!b[k]) continue;
        const float w = 1.0f - uu[k] - vv[k];
        const float2 uv = w * attr->uv[0] + uu[k] * attr->uv[1] + vv[k] * attr->uv[2];
        if (rt_texel(mat, texels, uv.x, uv.y).w < 0.5f) b[k] = 0;
    }
    return vload8(0, b);
}

/* rt_slab of slot s of a wide node (bounds lo, hi: one float4 per axis across the slots). */
inline __attribute__((always_inline)) int8 rt_wide_box(global const float *lo, global const float *hi, int s,
                                                       const RtRays8 *r, float8 tmax, int8 active) {
    return rt_slab((float3)(lo[s], lo[4 + s], lo[8 + s]), (float3)(hi[s], hi[4 + s], hi[8 + s]), r, tmax, active);
}

/* Triangles [first, first + count) against the packet's lanes `*active`: closest hits update
 * `h`; with `anyhit`, hit lanes leave `*active`, and 1 is returned once none is left. */
inline __attribute__((always_inline)) int rt_leaf(global const RtTri *tris, global const RtTriAttr *attrs,
                                                  global const RtMaterial *mats, global const uint *texels,
                                                  const RtRays8 *r, uint first, uint count, int inst, int8 *active,
                                                  RtHits8 *h, int anyhit, uint *cnt) {
    RT_COUNT(RT_C_TRIS, count);
    for (uint k = first; k < first + count; k++) {
        global const RtTri *tri = tris + k;
        const float4 e1 = tri->e1, e2 = tri->e2, v0 = tri->v0;
        const float8 px = r->dy * e2.z - r->dz * e2.y;
        const float8 py = r->dz * e2.x - r->dx * e2.z;
        const float8 pz = r->dx * e2.y - r->dy * e2.x;
        const float8 det = e1.x * px + e1.y * py + e1.z * pz;
        const float8 inv = 1.0f / det;
        const float8 sx = r->ox - v0.x, sy = r->oy - v0.y, sz = r->oz - v0.z;
        const float8 u = (sx * px + sy * py + sz * pz) * inv;
        const float8 qx = sy * e1.z - sz * e1.y;
        const float8 qy = sz * e1.x - sx * e1.z;
        const float8 qz = sx * e1.y - sy * e1.x;
        const float8 v = (r->dx * qx + r->dy * qy + r->dz * qz) * inv;
        const float8 t = (e2.x * qx + e2.y * qy + e2.z * qz) * inv;
        int8 m = *active & (det != 0.0f) & (u >= 0.0f) & (v >= 0.0f) & (u + v <= 1.0f) & (t > 0.0f) & (t < h->t);
        if (!rt_any(m)) continue;
        if (v0.w != 0.0f) m = rt_alpha(m, u, v, attrs + k, mats, texels); /* cut-out cards only */
        h->t = m ? t : h->t;
        h->u = m ? u : h->u;
        h->v = m ? v : h->v;
        h->inst = m ? (int8)(inst) : h->inst;
        h->prim = m ? (int8)((int)k) : h->prim;
        if (anyhit) {
            *active &= ~m;
            if (!rt_any(*active)) return 1;
        }
    }
    return 0;
}

/* Inserts inner child `c` with sort key `k` among the first `*nn` of (key, next), ascending
 * (both shapes' wide-node step). */
inline __attribute__((always_inline)) void rt_insert_child(float *key, uint *next, int *nn, float k, uint c) {
    int j = (*nn)++;
    while (j > 0 && key[j - 1] > k) {
        key[j] = key[j - 1];
        next[j] = next[j - 1];
        j--;
    }
    key[j] = k;
    next[j] = c;
}

/* The next wide node: the first of the `nn` sorted children, the others pushed nearest-last;
 * without children, the top of the stack (RT_WIDE_EMPTY when it is empty). */
inline __attribute__((always_inline)) uint rt_descend(uint *stack, int *sp, const uint *next, int nn) {
    if (nn > 0) {
        for (int j = nn - 1; j > 0; j--)
            if (*sp < RT_WIDE_STACK) stack[(*sp)++] = next[j];
        return next[0];
    }
    return *sp > 0 ? stack[--(*sp)] : RT_WIDE_EMPTY;
}

/* Traverses one BLAS (accel::wide) from wide node `root` with object-space rays, updating `h`
 * (closest hits) or, with `anyhit`, marking hit lanes in `h->inst` and stopping when every
 * active lane is occluded. At each node the packet tests up to four children and descends into
 * the inner child nearest along its summed direction (closest hits) or the first (any hit,
 * measured faster than either distance order), deferring the others. The leaves it enters
 * there are tested at the start of the next step, once their prefetch has had a node's work to
 * arrive (measured 12-30 % faster than testing them at once). Inlined by force: PoCL otherwise
 * left the call, with the packet's rays and hits behind pointers. */
inline __attribute__((always_inline)) void rt_blas(global const RtWide *wide, global const RtTri *tris,
                                                    global const RtTriAttr *attrs, global const RtMaterial *mats,
                                                    global const uint *texels, const RtRays8 *r, uint root, int inst,
                                                    int8 active, RtHits8 *h, int anyhit, uint *cnt) {
    uint stack[RT_WIDE_STACK];
    int sp = 0;
    uint node = root;
    uint leaf_first[4], leaf_count[4];
    int leaves = 0;
    const float3 pd = (float3)(rt_hsum(r->dx), rt_hsum(r->dy), rt_hsum(r->dz));
    for (;;) {
        for (int j = 0; j < leaves; j++)
            if (rt_leaf(tris, attrs, mats, texels, r, leaf_first[j], leaf_count[j], inst, &active, h, anyhit, cnt)) return;
        leaves = 0;
        if (node == RT_WIDE_EMPTY) return;
        global const RtWide *w = wide + node;
        global const float *lo = (global const float *)w->lo, *hi = (global const float *)w->hi;
        global const uint *ch = (global const uint *)&w->child, *ct = (global const uint *)&w->count;
        uint next[4];
        float key[4];
        int nn = 0;
        int8 any_lane = (int8)(0);
        for (int s = 0; s < 4; s++) {
            if (ch[s] == RT_WIDE_EMPTY) continue;
            const int8 m = rt_wide_box(lo, hi, s, r, h->t, active);
            if (!rt_any(m)) continue;
            any_lane |= m;
            /* Requested now: a leaf's triangles, or an inner child's node (two lines) and the
             * run of triangles its own leaf slots hold (the hint in its count, accel::wide),
             * which are then a whole step ahead of their test. */
            const uint cs = ct[s];
            const int inner = (cs & RT_WIDE_INNER) != 0u;
            if (inner) {
                RT_PREFETCH(wide + ch[s]);
                RT_PREFETCH((global const char *)(wide + ch[s]) + 64);
            }
            const uint first = inner ? cs & ((1u << RT_WIDE_HINT_SHIFT) - 1u) : ch[s];
            const uint ntri = inner ? (cs & ~RT_WIDE_INNER) >> RT_WIDE_HINT_SHIFT : cs;
            rt_prefetch_run((global const char *)(tris + first), min(ntri * (uint)sizeof(RtTri), RT_PREFETCH_TRI_BYTES));
            if (!inner) {
                leaf_first[leaves] = ch[s];
                leaf_count[leaves++] = ct[s];
                continue;
            }
            const float kk = anyhit ? (float)s
                                    : (lo[s] + hi[s]) * pd.x + (lo[4 + s] + hi[4 + s]) * pd.y + (lo[8 + s] + hi[8 + s]) * pd.z;
            rt_insert_child(key, next, &nn, kk, ch[s]);
        }
        RT_COUNT(RT_C_BLAS_NODES, 1);
        RT_COUNT(RT_C_BLAS_LANES, rt_lanes(any_lane));
        node = rt_descend(stack, &sp, next, nn);
    }
}

/* The TLAS's next node below an inner node whose children (first, first + 1) are entered as
 * a0, a1: the nearer one (near1: the second) now and the other pushed, or the one entered.
 * 0 when neither is (both shapes). */
inline __attribute__((always_inline)) int rt_tlas_next(int a0, int a1, int near1, uint first, uint *stack, int *sp,
                                                       uint *node) {
    if (a0 && a1) {
        if (*sp < RT_STACK) stack[(*sp)++] = first + (near1 ? 0 : 1);
        *node = first + (near1 ? 1 : 0);
        return 1;
    }
    if (a0 || a1) {
        *node = first + (a0 ? 0 : 1);
        return 1;
    }
    return 0;
}

/* Two-level traversal of 8 world-space rays (tmax <= 0: inactive lane). */
inline RtHits8 rt_trace8_rays(float8 ox, float8 oy, float8 oz, float8 dx, float8 dy, float8 dz, float8 tmax,
                              global const RtNode *nodes, global const RtWide *wide, global const RtTri *tris, global const RtTriAttr *attrs,
                              global const RtMaterial *mats, global const uint *texels, global const RtInstance *insts,
                              constant RtScene *sc, int anyhit, uint *cnt) {
    const RtRays8 w = rt_rays(ox, oy, oz, dx, dy, dz);
    RtHits8 h;
    h.t = tmax > 0.0f ? tmax : (float8)(0.0f);
    h.u = h.v = (float8)(0.0f);
    h.inst = h.prim = (int8)((int)RT_MISS);
    int8 active = tmax > 0.0f;
    RT_COUNT(RT_C_RAYS, rt_lanes(active));
    uint stack[RT_STACK];
    int sp = 0;
    uint node = sc->tlas_root;
    const float3 pd = (float3)(rt_hsum(dx), rt_hsum(dy), rt_hsum(dz));
    if (rt_any(active) && rt_any(rt_box(nodes + node, &w, h.t, active))) {
        for (;;) {
            global const RtNode *nd = nodes + node;
            if (nd->prim_count == 0) {
                const int8 m0 = rt_box(nodes + nd->first_index, &w, h.t, active);
                const int8 m1 = rt_box(nodes + nd->first_index + 1, &w, h.t, active);
                RT_COUNT(RT_C_TLAS_NODES, 1);
                RT_COUNT(RT_C_TLAS_LANES, rt_lanes(m0 | m1));
                const int a0 = rt_any(m0), a1 = rt_any(m1);
                /* Child order as in rt_blas. */
                const int near1 = (a0 && a1 && !anyhit) ? rt_behind(nodes + nd->first_index, pd) : 0;
                if (rt_tlas_next(a0, a1, near1, nd->first_index, stack, &sp, &node)) continue;
            } else {
                for (uint k = nd->first_index; k < nd->first_index + nd->prim_count; k++) {
                    global const RtInstance *in = insts + k;
                    /* Object-space rays: same t, since the direction is not renormalised. */
                    const float4 a = in->world_to_object[0], b = in->world_to_object[1], c = in->world_to_object[2];
                    const RtRays8 o = rt_rays(a.x * ox + a.y * oy + a.z * oz + a.w, b.x * ox + b.y * oy + b.z * oz + b.w,
                                              c.x * ox + c.y * oy + c.z * oz + c.w, a.x * dx + a.y * dy + a.z * dz,
                                              b.x * dx + b.y * dy + b.z * dz, c.x * dx + c.y * dy + c.z * dz);
                    const int8 in_box = rt_box(nodes + in->node_offset, &o, h.t, active);
                    RT_COUNT(RT_C_INST_TESTS, 1);
                    if (!rt_any(in_box)) continue;
                    RT_COUNT(RT_C_INST_ENTERED, 1);
                    rt_blas(wide, tris, attrs, mats, texels, &o, in->wide_root, (int)k, in_box, &h, anyhit, cnt);
                    if (anyhit) {
                        active &= h.inst == (int8)((int)RT_MISS);
                        if (!rt_any(active)) break;
                    }
                }
                if (anyhit && !rt_any(active)) break;
            }
            if (sp == 0) break;
            node = stack[--sp];
        }
    }
    if (sc->ground) {
        const float8 tg = -oz / dz;
        const int8 g = active & (dz < 0.0f) & (oz > 0.0f) & (tg < h.t);
        h.t = g ? tg : h.t;
        h.inst = g ? (int8)((int)RT_GROUND) : h.inst;
    }
    return h;
}

/* rt_trace8_rays of the 8 rays from `ray0` of the SoA buffer. */
inline RtHits8 rt_trace8(global const float *rays, uint n, uint ray0, global const RtNode *nodes, global const RtWide *wide,
                         global const RtTri *tris, global const RtTriAttr *attrs, global const RtMaterial *mats,
                         global const uint *texels, global const RtInstance *insts, constant RtScene *sc,
                         int anyhit, uint *cnt) {
    return rt_trace8_rays(vload8(0, rays + RT_RAY_OX * n + ray0), vload8(0, rays + RT_RAY_OY * n + ray0), vload8(0, rays + RT_RAY_OZ * n + ray0),
                          vload8(0, rays + RT_RAY_DX * n + ray0), vload8(0, rays + RT_RAY_DY * n + ray0), vload8(0, rays + RT_RAY_DZ * n + ray0),
                          vload8(0, rays + RT_RAY_TMAX * n + ray0), nodes, wide, tris, attrs, mats, texels, insts, sc, anyhit, cnt);
}

#define RT_TRACE_ARGS                                                                             \
    global const float *restrict rays, const uint n, global const RtNode *restrict nodes,        \
        global const RtWide *restrict wide,                                                       \
        global const RtTri *restrict tris, global const RtTriAttr *restrict attrs,               \
        global const RtMaterial *restrict mats, global const uint *restrict texels,              \
        global const RtInstance *restrict insts, constant RtScene *sc

/* Closest hits of rays [8 g, 8 g + 8) for work-item g. */
kernel void rt_closest(RT_TRACE_ARGS, global float *restrict hit_f, global uint *restrict hit_u) {
    const uint ray0 = get_global_id(0) * 8;
    const RtHits8 h = rt_trace8(rays, n, ray0, nodes, wide, tris, attrs, mats, texels, insts, sc, 0, 0);
    vstore8(h.t, 0, hit_f + RT_HIT_T * n + ray0);
    vstore8(h.u, 0, hit_f + RT_HIT_U * n + ray0);
    vstore8(h.v, 0, hit_f + RT_HIT_V * n + ray0);
    vstore8(as_uint8(h.inst), 0, hit_u + RT_HIT_INST * n + ray0);
    vstore8(as_uint8(h.prim), 0, hit_u + RT_HIT_PRIM * n + ray0);
}

/* Any hit (shadow rays): occluded[i] = 1 if something lies within (0, tmax]. */
kernel void rt_occluded(RT_TRACE_ARGS, global uint *restrict occluded) {
    const uint ray0 = get_global_id(0) * 8;
    const RtHits8 h = rt_trace8(rays, n, ray0, nodes, wide, tris, attrs, mats, texels, insts, sc, 1, 0);
    vstore8(as_uint8(h.inst != (int8)((int)RT_MISS)) & 1u, 0, occluded + ray0);
}

/* The counting build of both: closest (anyhit = 0) or any hits of the same rays, each work-item
 * writing its RT_NCOUNT counters to counts[g * RT_NCOUNT + k] (the benchmark's measurements). */
kernel void rt_trace_count(RT_TRACE_ARGS, const uint anyhit, global uint *restrict counts) {
    const uint g = get_global_id(0);
    uint cnt[RT_NCOUNT];
    for (int k = 0; k < RT_NCOUNT; k++) cnt[k] = 0;
    rt_trace8(rays, n, g * 8, nodes, wide, tris, attrs, mats, texels, insts, sc, anyhit, cnt);
    for (int k = 0; k < RT_NCOUNT; k++) counts[g * RT_NCOUNT + k] = cnt[k];
}
