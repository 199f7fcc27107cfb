/* Shading (the paper's sections 3.1 and 4): direct sunlight with shadow rays, and indirect
 * light from the baked base solutions, blended per instance in its own lattice frame.
 *
 *   direct   = kd (n.l) sun + ks (v.r)^s sun, if the shadow ray is clear; a leaf lit from
 *              behind transmits kt |n.l| sun instead
 *   indirect = kd E_front + kt E_back, each side's irradiance from the blend
 *              sun sum_k w_k B_jk(x) + sky w_0 B_0(x) and, with moments, its flux J:
 *              E = e -+ RT_MOMENT_SCALE J.n (n toward the viewer; both e without moments)
 * The host folds into w_k the blend weights, 1/|c_j| (an edge beam of unit density carries
 * sqrt 2 the flux of an axial one: docs/lighting-model.md) and 5/18, the irradiance on a plane of an
 * isotropic lattice field per unit density; w_0 = ambient scale / 18 (1 under open sky).
 * kt is 0 for bark. The ground is lit by the sun (with shadows) and the sky. With the global
 * grid (src/global), the two indirect terms are scaled by forest-over-alone coarse ratios, and
 * the ground's sky by the coarse B_0 over open sky. RtFrame, RtCoarse, RtLight, the RT_CH_*
 * output channels and the other RT_* constants come from the generated prelude
 * (src/render/layout.rs). */

/* Output channels c, c + 1, c + 2 of a sample. */
inline void rt_put3(global float *res, uint c, float3 v) {
    res[c] = v.x;
    res[c + 1] = v.y;
    res[c + 2] = v.z;
}

inline float3 rt_ray_o(global const float *r, uint n, uint i) {
    return (float3)(r[RT_RAY_OX * n + i], r[RT_RAY_OY * n + i], r[RT_RAY_OZ * n + i]);
}
inline float3 rt_ray_d(global const float *r, uint n, uint i) {
    return (float3)(r[RT_RAY_DX * n + i], r[RT_RAY_DY * n + i], r[RT_RAY_DZ * n + i]);
}

/* World-space geometric normal of triangle `tri` of instance `in`. */
inline float3 rt_normal(global const RtTri *tri, global const RtInstance *in) {
    const float3 no = cross(tri->e1.xyz, tri->e2.xyz);
    const float3 nw = in->world_to_object[0].xyz * no.x + in->world_to_object[1].xyz * no.y + in->world_to_object[2].xyz * no.z;
    return normalize(nw);
}

/* A fragment's material at a hit: diffuse and leaf-transmitted colour (textured; kt = 0 for
 * bark), the specular lobe, whether it is a leaf, and the geometric normal turned toward the
 * viewer (leaves are two-sided). Shared by rendering and the reference path tracer. */
typedef struct {
    float3 kd, kt, nw;
    float4 ks;            /* specular rgb, w = Phong exponent */
    int leaf;
} RtSurface;

inline RtSurface rt_surface(global const RtTri *tri, global const RtTriAttr *at, global const RtMaterial *mats,
                            global const uint *texels, global const RtInstance *in, float u, float v, float3 d) {
    RtSurface s;
    global const RtMaterial *m = mats + at->material;
    const float w = 1.0f - u - v;
    const float2 uv = w * at->uv[0] + u * at->uv[1] + v * at->uv[2];
    const float4 tex = (m->flags & RT_MAT_TEXTURE) ? rt_texel(m, texels, uv.x, uv.y) : (float4)(1.0f);
    s.kd = m->kd.xyz * tex.xyz;
    s.leaf = (m->flags & RT_MAT_LEAF) != 0;
    s.kt = s.leaf ? m->kt.xyz * tex.xyz : (float3)(0.0f);
    s.ks = m->ks;
    s.nw = rt_normal(tri, in);
    if (dot(s.nw, d) > 0.0f) s.nw = -s.nw;
    return s;
}

/* Sunlight `sun` from direction l reflected toward -d, the direct layer's definition:
 * kd (n.l) + ks (v.r)^s lit from the front, kt |n.l| through a leaf lit from behind. */
inline float3 rt_sun_direct(const RtSurface *s, float3 l, float3 d, float3 sun) {
    const float ndl = dot(s->nw, l);
    if (ndl > 0.0f) {
        const float3 r = 2.0f * ndl * s->nw - l;
        const float spec = pow(max(dot(-d, r), 0.0f), s->ks.w);
        return (s->kd * ndl + s->ks.xyz * spec) * sun;
    }
    return s->leaf ? s->kt * (-ndl) * sun : (float3)(0.0f);
}

/* The shadow ray toward the sun from camera ray i's closest hit: its origin so[0..3], offset
 * off the surface on the sun's side, and (returned) tmax: 0, inactive, for a miss or a sun
 * below the horizon. */
inline float rt_sun_origin(global const float *restrict rays, uint n, uint i, global const float *restrict hit_f,
                           global const uint *restrict hit_u, global const RtTri *restrict tris,
                           global const RtInstance *restrict insts, constant RtFrame *fr, float *so) {
    const uint inst = hit_u[RT_HIT_INST * n + i];
    const float3 o = rt_ray_o(rays, n, i), d = rt_ray_d(rays, n, i);
    const float t = hit_f[RT_HIT_T * n + i];
    const float3 l = fr->sun_dir.xyz;
    float3 nw = (float3)(0.0f, 0.0f, 1.0f);
    if (inst != RT_GROUND && inst != RT_MISS) nw = rt_normal(tris + hit_u[RT_HIT_PRIM * n + i], insts + inst);
    const float3 p = o + t * d;
    const float eps = 1e-4f * (1.0f + fabs(p.x) + fabs(p.y) + fabs(p.z));
    const float3 s = p + (dot(nw, l) >= 0.0f ? eps : -eps) * nw;
    so[0] = s.x;
    so[1] = s.y;
    so[2] = s.z;
    const int live = inst != RT_MISS && fr->sun_dir.w > 0.0f;
    return live ? 1e30f : 0.0f;
}

/* Shadow rays toward the sun from each hit (the counting kernel's input; frames trace them
 * with rt_sun_occluded). */
kernel void rt_shadow_rays(global const float *restrict rays, const uint n, global const float *restrict hit_f,
                           global const uint *restrict hit_u, global const RtTri *restrict tris,
                           global const RtInstance *restrict insts, constant RtFrame *fr,
                           global float *restrict out) {
    const uint i = get_global_id(0);
    float s[3];
    const float tmax = rt_sun_origin(rays, n, i, hit_f, hit_u, tris, insts, fr, s);
    rt_set_ray(out, n, i, (float3)(s[0], s[1], s[2]), fr->sun_dir.xyz, tmax);
}

/* occluded[i] = 1 if the sun is blocked from camera ray i's closest hit: rt_shadow_rays and
 * rt_occluded in one, the shadow rays never leaving registers. */
kernel void rt_sun_occluded(RT_TRACE_ARGS, global const float *restrict hit_f, global const uint *restrict hit_u,
                            constant RtFrame *fr, global uint *restrict occluded) {
    const uint ray0 = get_global_id(0) * 8;
    float ox[8], oy[8], oz[8], tmax[8];
    for (int k = 0; k < 8; k++) {
        float s[3];
        tmax[k] = rt_sun_origin(rays, n, ray0 + k, hit_f, hit_u, tris, insts, fr, s);
        ox[k] = s[0];
        oy[k] = s[1];
        oz[k] = s[2];
    }
    const float3 l = fr->sun_dir.xyz;
    const RtHits8 h = rt_trace8_rays(vload8(0, ox), vload8(0, oy), vload8(0, oz), (float8)(l.x), (float8)(l.y),
                                     (float8)(l.z), vload8(0, tmax), nodes, wide, tris, attrs, mats, texels, insts, sc, 1, 0);
    vstore8(as_uint8(h.inst != (int8)((int)RT_MISS)) & 1u, 0, occluded + ray0);
}

/* rt_sun_occluded in the GPU shape (trace1.cl): one camera ray's hit per work-item. */
kernel void rt_sun_occluded1(RT_TRACE_ARGS, global const float *restrict hit_f, global const uint *restrict hit_u,
                             constant RtFrame *fr, global uint *restrict occluded) {
    const uint i = get_global_id(0);
    if (i >= n) return;
    float s[3];
    const float tmax = rt_sun_origin(rays, n, i, hit_f, hit_u, tris, insts, fr, s);
    const RtHit1 h = rt_trace1_ray((float3)(s[0], s[1], s[2]), fr->sun_dir.xyz, tmax, nodes, wide, tris, attrs, mats,
                                   texels, insts, sc, 1);
    occluded[i] = h.inst != (int)RT_MISS ? 1u : 0u;
}

/* Trilinear sample of coarse solution `slot` (one band) of lattice `c` at world point p. */
inline float rt_coarse_sample(global const RtCoarse *c, global const float *restrict g, int slot, float3 p) {
    const float3 hi = (float3)((float)c->dims[0] - 1.0f, (float)c->dims[1] - 1.0f, (float)c->dims[2] - 1.0f);
    float3 q = clamp(rt_apply(c->w2l, p, 1.0f), (float3)(0.0f), hi);
    /* Over a ground the bottom layer holds what the ground received (src/bake/ground.rs; the
     * grid file stores a copy of the first layer there): sample from the first layer up. */
    if (c->ground >= 0.0f) q.z = max(q.z, 1.0f);
    const float3 f0 = floor(q), f = q - f0;
    const uint x0 = (uint)f0.x, y0 = (uint)f0.y, z0 = (uint)f0.z;
    const uint x1 = min(x0 + 1, c->dims[0] - 1), y1 = min(y0 + 1, c->dims[1] - 1), z1 = min(z0 + 1, c->dims[2] - 1);
    const uint nx = c->dims[0], nxy = c->dims[0] * c->dims[1];
    global const float *v = g + c->offset + (uint)slot * c->dims[3];
    const float c00 = mix(v[x0 + nx * y0 + nxy * z0], v[x1 + nx * y0 + nxy * z0], f.x);
    const float c10 = mix(v[x0 + nx * y1 + nxy * z0], v[x1 + nx * y1 + nxy * z0], f.x);
    const float c01 = mix(v[x0 + nx * y0 + nxy * z1], v[x1 + nx * y0 + nxy * z1], f.x);
    const float c11 = mix(v[x0 + nx * y1 + nxy * z1], v[x1 + nx * y1 + nxy * z1], f.x);
    return mix(mix(c00, c10, f.y), mix(c01, c11, f.y), f.z);
}

/* The frame's sun blend (s = 0) or B_0 (s = 1) of coarse lattice c at p. */
inline float rt_coarse_light(constant RtFrame *fr, global const RtCoarse *c, global const float *restrict g, int s, float3 p) {
    if (s == 1) return fr->gslot[3] >= 0 ? rt_coarse_sample(c, g, fr->gslot[3], p) : 0.0f;
    float e = 0.0f;
    for (int k = 0; k < 3; k++)
        if (fr->gw[k] != 0.0f && fr->gslot[k] >= 0) e += fr->gw[k] * rt_coarse_sample(c, g, fr->gslot[k], p);
    return e;
}

/* The sky the ground at p sees under coarse lattice c, 1 in the open: its B_0 half a cell up
 * over the open field's 9 + 5 a' (the coarse lattices stand on the scene's ground, in
 * luminance). Leaving out the horizon's 4 as the fine ground does over-darkened the dense
 * stand's ground (0.77 of the reference): at coarse cells the trunks shade the horizon too.
 * The coarse lattices have a ground whenever the scene has one (src/global), and only then is
 * there a ground to shade. */
inline float rt_coarse_ground_sky(constant RtFrame *fr, global const RtCoarse *c, global const float *restrict g,
                                  float3 p) {
    const float up = 0.5f / length(c->w2l[0].xyz);
    const float b0 = rt_coarse_light(fr, c, g, 1, p + (float3)(0.0f, 0.0f, up));
    return max(b0, 0.0f) / (9.0f + 5.0f * max(c->ground, 0.0f));
}

/* The sun's global scale factor for instance at TLAS position k at world point p: forest over
 * the instance alone, on the same coarse cells (src/global/mod.rs). */
inline float rt_global_sun_scale(constant RtFrame *fr, global const RtCoarse *coarse, global const float *restrict g,
                                 uint k, float3 p) {
    const float fs = rt_coarse_light(fr, coarse, g, 0, p), as = rt_coarse_light(fr, coarse + 1 + k, g, 0, p);
    return clamp((fs + RT_SCALE_EPS_SUN) / (as + RT_SCALE_EPS_SUN), 0.0f, RT_SCALE_MAX);
}

/* Global scale factors (sun, sky), as rt_global_sun_scale for the sun and likewise from B_0. */
inline float2 rt_global_scale(constant RtFrame *fr, global const RtCoarse *coarse, global const float *restrict g,
                              uint k, float3 p) {
    const float fa = rt_coarse_light(fr, coarse, g, 1, p), aa = rt_coarse_light(fr, coarse + 1 + k, g, 1, p);
    return (float2)(rt_global_sun_scale(fr, coarse, g, k, p),
                    clamp((fa + RT_SCALE_EPS_SKY) / (aa + RT_SCALE_EPS_SKY), 0.0f, RT_SCALE_MAX));
}

/* The ground at world point p under a plant's lattice (render::ground: the map's cell lists the
 * instances whose lattice footprint overlaps it): the first whose lattice interior holds p
 * lights it from its bake's bottom layer, the downward flux the ground received there
 * (src/bake/ground.rs). `sky` (per band, 1 under the open sky) is B_0's over the open sky's 5
 * (five downward directions at 1). `scattered` is the crown's scattered sunlight that reached
 * the ground, in the sun's units (the beam is left out: the ground's direct sun is traced);
 * 18/5 undoes the 5/18 of shading's read that the blend weights fold in. With the global grid
 * both take the forest-over-alone scales, as leaves do. Returns 0 where no lattice holds p. */
inline int rt_ground_light(constant RtFrame *fr, global const RtInstance *restrict insts,
                           global const RtLight *restrict lights, global const RtBake *restrict bakes,
                           global const float *restrict payload, global const uint *restrict ctable,
                           global const uint *restrict cvals, global const RtCoarse *restrict coarse,
                           global const float *restrict gpayload, global const uint *restrict gcells,
                           global const uint *restrict gitems, float3 p, float3 *sky, float3 *scattered) {
    const float fx = (p.x - fr->gmap.x) * fr->gmap.z, fy = (p.y - fr->gmap.y) * fr->gmap.z;
    if (!(fx >= 0.0f && fy >= 0.0f && fx < (float)fr->gmap_dims[0] && fy < (float)fr->gmap_dims[1])) return 0;
    const uint c = (uint)fx + fr->gmap_dims[0] * (uint)fy;
    for (uint e = gcells[c]; e < gcells[c + 1]; e++) {
        const uint k = gitems[e];
        global const RtInstance *in = insts + k;
        global const RtBake *b = bakes + in->model;
        if (b->ground[0] < 0.0f) continue;
        const float3 q = rt_apply(b->m2l, rt_apply(in->world_to_object, p, 1.0f), 1.0f);
        const float xm = (float)b->dims[0] - 2.0f, ym = (float)b->dims[1] - 2.0f;
        if (!(q.x >= 1.0f && q.y >= 1.0f && q.x <= xm && q.y <= ym && fabs(q.z - 0.5f) <= 1.0f)) continue;
        const float3 q0 = (float3)(q.x, q.y, 0.0f);
        RtCCell cc;
        RtPCell pc;
        if (b->codec != RT_CODEC_PLAIN) cc = rt_ccell(b, ctable, q0);
        else pc = rt_pcell(b, q0);
        global const RtLight *li = lights + k;
        float3 down = (float3)(0.0f);
        for (int s = 0; s < 3; s++) {
            if (li->w[s] == 0.0f || li->slot[s] < 0) continue;
            down += li->w[s] * max(rt_bake_rgb(b, payload, ctable, cvals, &pc, &cc, li->slot[s]), 0.0f);
        }
        *scattered = down * (18.0f / 5.0f);
        if (li->slot[3] >= 0)
            *sky = max(rt_bake_rgb(b, payload, ctable, cvals, &pc, &cc, li->slot[3]), 0.0f) / 5.0f;
        if (fr->flags & RT_FRAME_GLOBAL) {
            /* The sky's scale on the ground: the two coarse ground skies, forest over alone. */
            const float fa = rt_coarse_ground_sky(fr, coarse, gpayload, p);
            const float aa = rt_coarse_ground_sky(fr, coarse + 1 + k, gpayload, p);
            *scattered *= rt_global_sun_scale(fr, coarse, gpayload, k, p);
            *sky *= clamp((fa + RT_SCALE_EPS_SKY / RT_OPEN_SKY) / (aa + RT_SCALE_EPS_SKY / RT_OPEN_SKY), 0.0f, RT_SCALE_MAX);
        }
        return 1;
    }
    return 0;
}

/* How many samples ahead rt_shade requests a hit's triangle and attributes (8 and 16 measured
 * alike; further prefetching the bake's corners gained nothing). */
#define RT_SHADE_AHEAD 8

kernel void rt_shade(global const float *restrict rays, const uint n, global const float *restrict hit_f,
                     global const uint *restrict hit_u, global const uint *restrict occluded,
                     global const RtTri *restrict tris, global const RtTriAttr *restrict attrs,
                     global const RtMaterial *restrict mats, global const uint *restrict texels,
                     global const RtInstance *restrict insts, constant RtFrame *fr,
                     global const RtLight *restrict lights, global const RtBake *restrict bakes,
                     global const float *restrict payload, global const uint *restrict ctable,
                     global const uint *restrict cvals, global const RtCoarse *restrict coarse,
                     global const float *restrict gpayload, global const uint *restrict gcells,
                     global const uint *restrict gitems, const uint tw, const uint th, const uint spp,
                     global float *restrict out) {
    const uint i = get_global_id(0);
    /* A CPU core runs the work-items one after another, each waiting on its hit's triangle
     * and attributes: those of the sample RT_SHADE_AHEAD on are requested now. */
    if (i + RT_SHADE_AHEAD < n) {
        const uint ia = i + RT_SHADE_AHEAD, ua = hit_u[RT_HIT_INST * n + ia];
        if (ua != RT_GROUND && ua != RT_MISS) {
            const uint ka = hit_u[RT_HIT_PRIM * n + ia];
            RT_PREFETCH(tris + ka);
            RT_PREFETCH((global const char *)(tris + ka) + sizeof(RtTri) - 1);
            RT_PREFETCH(attrs + ka);
            RT_PREFETCH((global const char *)(attrs + ka) + sizeof(RtTriAttr) - 1);
        }
    }
    const uint inst = hit_u[RT_HIT_INST * n + i];
    const float3 o = rt_ray_o(rays, n, i), d = rt_ray_d(rays, n, i);
    const float t = hit_f[RT_HIT_T * n + i];
    float3 direct = (float3)(0.0f), indirect = (float3)(0.0f), nw = (float3)(0.0f);
    float3 colour = fr->sky_rgb.xyz;
    float alpha = 0.0f, depth = INFINITY, leaf = 0.0f;
    const float3 l = fr->sun_dir.xyz;
    const int sun = fr->sun_dir.w > 0.0f && occluded[i] == 0;
    if (inst == RT_GROUND) {
        nw = (float3)(0.0f, 0.0f, 1.0f);
        const float3 kd = fr->ground_rgb.xyz;
        const float3 p = o + t * d;
        if (sun) direct = kd * max(l.z, 0.0f) * fr->sun_rgb.xyz;
        float3 sky = (float3)(1.0f), scattered = (float3)(0.0f);
        const int under = (fr->flags & RT_FRAME_GROUND) && (fr->flags & RT_FRAME_BAKED) &&
                          rt_ground_light(fr, insts, lights, bakes, payload, ctable, cvals, coarse, gpayload, gcells,
                                          gitems, p, &sky, &scattered);
        if (!under && (fr->flags & RT_FRAME_GLOBAL))
            sky = (float3)(clamp(rt_coarse_ground_sky(fr, coarse, gpayload, p), 0.0f, 1.0f));
        indirect = kd * (fr->ground_rgb.w * fr->sky_rgb.xyz * sky + fr->sun_rgb.xyz * scattered);
    } else if (inst != RT_MISS) {
        const uint k = hit_u[RT_HIT_PRIM * n + i];
        global const RtTri *tri = tris + k;
        global const RtInstance *in = insts + inst;
        const float u = hit_f[RT_HIT_U * n + i], v = hit_f[RT_HIT_V * n + i];
        const RtSurface sf = rt_surface(tri, attrs + k, mats, texels, in, u, v, d);
        const float3 kd = sf.kd, kt = sf.kt;
        nw = sf.nw;
        leaf = sf.leaf ? 1.0f : 0.0f;
        if (sun) direct = rt_sun_direct(&sf, l, d, fr->sun_rgb.xyz);
        if (fr->flags & RT_FRAME_BAKED) {
            global const RtLight *li = lights + inst;
            global const RtBake *b = bakes + in->model;
            const float3 po = tri->v0.xyz + u * tri->e1.xyz + v * tri->e2.xyz;
            float3 q = rt_apply(b->m2l, po, 1.0f);
            /* A bake with a ground keeps what the ground received below the floor
             * (src/bake/ground.rs): fragments read from the first layer up. */
            if (b->ground[0] >= 0.0f) q.z = max(q.z, 1.0f);
            RtCCell cc;
            RtPCell pc;
            if (b->codec != RT_CODEC_PLAIN) cc = rt_ccell(b, ctable, q);
            else pc = rt_pcell(b, q);
            /* Model-space normal on the viewer's side: the lattice's axes are the model's. */
            float3 nm = normalize(cross(tri->e1.xyz, tri->e2.xyz));
            if (dot(rt_normal(tri, in), nw) < 0.0f) nm = -nm;
            /* Per term (0: sun blend, 1: sky), the isotropic irradiance e and the flux J.nm
             * (0 without moments); each side gets e -+ RT_MOMENT_SCALE J.nm. */
            float3 e[2] = {(float3)(0.0f), (float3)(0.0f)}, jn[2] = {(float3)(0.0f), (float3)(0.0f)};
            for (int s = 0; s < 4; s++) {
                const float w = li->w[s];
                if (w == 0.0f || li->slot[s] < 0) continue;
                const int term = s == 3 ? 1 : 0;
                e[term] += w * rt_bake_rgb(b, payload, ctable, cvals, &pc, &cc, li->slot[s]);
                if (b->moments) {
                    const int m = (int)b->moments + 3 * li->slot[s];
                    jn[term] += w * (nm.x * rt_bake_rgb(b, payload, ctable, cvals, &pc, &cc, m) +
                                     nm.y * rt_bake_rgb(b, payload, ctable, cvals, &pc, &cc, m + 1) +
                                     nm.z * rt_bake_rgb(b, payload, ctable, cvals, &pc, &cc, m + 2));
                }
            }
            float2 sc = (float2)(1.0f);
            if (fr->flags & RT_FRAME_GLOBAL) sc = rt_global_scale(fr, coarse, gpayload, inst, o + t * d);
            const float3 sun_l = sc.x * fr->sun_rgb.xyz, sky_l = sc.y * fr->sky_rgb.xyz;
            const float3 front = max(e[0] - RT_MOMENT_SCALE * jn[0], 0.0f) * sun_l + max(e[1] - RT_MOMENT_SCALE * jn[1], 0.0f) * sky_l;
            const float3 back = max(e[0] + RT_MOMENT_SCALE * jn[0], 0.0f) * sun_l + max(e[1] + RT_MOMENT_SCALE * jn[1], 0.0f) * sky_l;
            indirect = kd * front + kt * back;
        }
    }
    const float id = (inst != RT_MISS && inst != RT_GROUND) ? (float)insts[inst].id + 1.0f : 0.0f;
    if (inst != RT_MISS) {
        colour = direct + indirect;
        alpha = 1.0f;
        depth = t * length(d);
    }
    /* One sample's channels lie together (a cache line): channel-major stores were scattered
     * across sixteen planes. At 1 spp the sample is its pixel (row-major in the tile of tw x th,
     * rt_accumulate's output; padding is dropped); more samples are averaged by rt_accumulate. */
    size_t at = i;
    if (spp == 1) {
        uint tx, ty;
        if (!rt_sample_pixel(i, tw, 1, &tx, &ty) || ty >= th) return;
        at = (size_t)ty * tw + tx;
    }
    global float *res = out + at * RT_SHADE_CHANNELS;
    rt_put3(res, RT_CH_RGB, colour);
    res[RT_CH_ALPHA] = alpha;
    rt_put3(res, RT_CH_DIRECT, direct);
    rt_put3(res, RT_CH_INDIRECT, indirect);
    res[RT_CH_DEPTH] = depth;
    rt_put3(res, RT_CH_NORMAL, nw);
    res[RT_CH_INSTANCE] = id;
    res[RT_CH_LEAF] = leaf;
}
