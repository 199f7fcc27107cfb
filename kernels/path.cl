/* Reference path tracing (`forestcl reference`, src/pathtrace): unbiased Monte Carlo light
 * transport over the same triangles, materials, alpha cut-outs and trace kernels as rendering,
 * as ground truth for the lattice lighting. One bounce per launch over a batch of paths:
 *
 *   rt_closest (trace.cl) -> pt_bounce -> rt_occluded on the shadow rays -> pt_gather
 *
 * pt_bounce adds the sky for paths that escaped, sets up next-event estimation of the sun (a
 * shadow ray and the contribution it carries if unblocked), and samples the next direction:
 * leaves are two-sided Lambertian, reflecting kd and transmitting kt (the bake's band optics,
 * modulated by textures as in rendering); bark and the ground are diffuse. The sun at the
 * first hit is the render's direct term exactly (rt_sun_direct, specular lobe included), so the
 * direct layers of the two agree by definition; later bounces are Lambertian.
 * Random numbers are a hash of (path key, dimension), so a sample depends only on its pixel,
 * pass, bounce and the seed: images do not depend on tiling or rank count.
 * The plain-Rust twin is src/pathtrace/twin.rs. PtParams comes from the prelude
 * (src/pathtrace/layout.rs). */

inline uint pt_hash(uint x) {
    x ^= x >> 16;
    x *= 0x7feb352du;
    x ^= x >> 15;
    x *= 0x846ca68bu;
    x ^= x >> 16;
    return x;
}

/* Uniform in [0, 1) for dimension `dim` of path `key`. */
inline float pt_uniform(uint key, uint dim) {
    return (float)(pt_hash(key ^ pt_hash(dim * 0x9e3779b9u + 0x632be5abu)) >> 8) * (1.0f / 16777216.0f);
}

/* Cosine-weighted direction about unit n (orthonormal basis of Duff et al. 2017). */
inline float3 pt_cosine(float3 n, float u1, float u2) {
    const float sg = n.z >= 0.0f ? 1.0f : -1.0f;
    const float a = -1.0f / (sg + n.z), b = n.x * n.y * a;
    const float3 t = (float3)(1.0f + sg * n.x * n.x * a, sg * b, -sg * n.x);
    const float3 s = (float3)(b, sg + n.y * n.y * a, -n.y);
    const float r = sqrt(u1), phi = 2.0f * M_PI_F * u2;
    return normalize(r * cos(phi) * t + r * sin(phi) * s + sqrt(max(0.0f, 1.0f - u1)) * n);
}

inline float pt_mean(float3 c) { return (c.x + c.y + c.z) * (1.0f / 3.0f); }


inline float3 pt_get3(global const float *v, uint n, uint i) { return (float3)(v[i], v[n + i], v[2 * n + i]); }

inline void pt_set3(global float *v, uint n, uint i, float3 x) {
    v[i] = x.x;
    v[n + i] = x.y;
    v[2 * n + i] = x.z;
}

kernel void pt_bounce(global const float *restrict rays, const uint n, global const float *restrict hit_f,
                      global const uint *restrict hit_u, global const RtTri *restrict tris,
                      global const RtTriAttr *restrict attrs, global const RtMaterial *restrict mats,
                      global const uint *restrict texels, global const RtInstance *restrict insts,
                      constant RtFrame *fr, constant PtParams *pp, global const uint *restrict keys,
                      global float *restrict thr, global float *restrict acc, global float *restrict nee,
                      global float *restrict next, global float *restrict shadow, global float *restrict first) {
    const uint i = get_global_id(0);
    const uint depth = pp->depth;
    const float3 o = rt_ray_o(rays, n, i), d = rt_ray_d(rays, n, i);
    rt_set_ray(next, n, i, o, d, 0.0f);
    rt_set_ray(shadow, n, i, o, d, 0.0f);
    pt_set3(nee, n, i, (float3)(0.0f));
    if (!(rays[RT_RAY_TMAX * n + i] > 0.0f)) return; /* a finished path */
    const uint inst = hit_u[RT_HIT_INST * n + i];
    const uint key = keys[i];
    float3 w = pt_get3(thr, n, i);
    /* What the camera ray met: -1 the sky, 0 the ground, else the scene instance + 1. */
    if (depth == 0) first[i] = inst == RT_MISS ? -1.0f : inst == RT_GROUND ? 0.0f : (float)insts[inst].id + 1.0f;
    if (inst == RT_MISS) {
        /* The camera sees the sky colour itself; light arriving at a surface is sky times the
         * ambient scale, as in rendering. */
        const float3 sky = fr->sky_rgb.xyz * (depth == 0 ? 1.0f : pp->sky_scale);
        pt_set3(acc, n, i, pt_get3(acc, n, i) + w * sky);
        return;
    }
    RtSurface sf;
    if (inst == RT_GROUND) {
        sf.kd = fr->ground_rgb.xyz;
        sf.kt = (float3)(0.0f);
        sf.ks = (float4)(0.0f, 0.0f, 0.0f, 1.0f);
        sf.leaf = 0;
        sf.nw = (float3)(0.0f, 0.0f, d.z > 0.0f ? -1.0f : 1.0f);
    } else {
        const uint k = hit_u[RT_HIT_PRIM * n + i];
        sf = rt_surface(tris + k, attrs + k, mats, texels, insts + inst, hit_f[RT_HIT_U * n + i], hit_f[RT_HIT_V * n + i], d);
    }
    const float3 p = o + hit_f[RT_HIT_T * n + i] * d;
    const float eps = 1e-4f * (1.0f + fabs(p.x) + fabs(p.y) + fabs(p.z));
    /* Next-event estimation of the sun (irradiance pi x sun_rgb on a surface facing it). */
    const float3 l = fr->sun_dir.xyz;
    if (fr->sun_dir.w > 0.0f) {
        float3 c;
        if (depth == 0) {
            c = rt_sun_direct(&sf, l, d, fr->sun_rgb.xyz);
        } else {
            const float ndl = dot(sf.nw, l);
            c = (ndl > 0.0f ? sf.kd * ndl : sf.kt * (-ndl)) * fr->sun_rgb.xyz * pp->sun_scale;
        }
        c *= w;
        if (c.x > 0.0f || c.y > 0.0f || c.z > 0.0f) {
            pt_set3(nee, n, i, c);
            rt_set_ray(shadow, n, i, p + (dot(sf.nw, l) >= 0.0f ? eps : -eps) * sf.nw, l, 1e30f);
        }
    }
    /* The next direction: reflect or (leaves) transmit, chosen by their mean albedo. */
    const uint dim = 4 * depth;
    const float pr = pt_mean(sf.kd), pt = pt_mean(sf.kt);
    if (!(pr + pt > 0.0f)) return;
    const float q = pr / (pr + pt);
    const int refl = pt_uniform(key, dim + 2) < q;
    const float3 side = refl ? sf.nw : -sf.nw;
    const float3 dir = pt_cosine(side, pt_uniform(key, dim), pt_uniform(key, dim + 1));
    w *= refl ? sf.kd / q : sf.kt / (1.0f - q);
    /* Russian roulette from rr_depth on; a path ends at max_depth bounces. */
    int alive = depth + 1 < pp->max_depth;
    if (alive && depth + 1 >= pp->rr_depth) {
        const float keep = min(max(w.x, max(w.y, w.z)), 0.95f);
        alive = pt_uniform(key, dim + 3) < keep;
        if (alive) w /= keep;
    }
    pt_set3(thr, n, i, w);
    if (alive) rt_set_ray(next, n, i, p + eps * side, dir, 1e30f);
}

/* Adds each unblocked sun contribution to the radiance, and at the first hit to the direct
 * layer. */
kernel void pt_gather(const uint n, constant PtParams *pp, global const uint *restrict occluded,
                      global const float *restrict nee, global float *restrict acc, global float *restrict dir) {
    const uint i = get_global_id(0);
    if (occluded[i] != 0) return;
    const float3 c = pt_get3(nee, n, i);
    pt_set3(acc, n, i, pt_get3(acc, n, i) + c);
    if (pp->depth == 0) pt_set3(dir, n, i, pt_get3(dir, n, i) + c);
}
