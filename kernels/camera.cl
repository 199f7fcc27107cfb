/* The camera's ends of a frame on the device: a tile's primary rays, and its shaded samples
 * averaged into pixels. Host references: render::camera::primary_rays and
 * render::pixels::accumulate. Rays are ordered so that each packet of 8 holds neighbouring
 * pixels: 4 x 2 pixels at 1 spp, 2 x 1 pixels of 4 stratified samples at 4 spp. RtCamera comes
 * from the generated prelude (src/render/layout.rs). */

/* Pixels per packet across and down: 4 x 2 at 1 spp, 2 x 1 at 4. */
inline uint rt_block_w(uint spp) { return spp == 1 ? 4u : 2u; }
inline uint rt_block_h(uint spp) { return spp == 1 ? 2u : 1u; }

/* splitmix64, as crate::random::SplitMix64::next_u64. */
inline ulong rt_splitmix(ulong *s) {
    *s += 0x9E3779B97F4A7C15UL;
    ulong z = *s;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9UL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBUL;
    return z ^ (z >> 31);
}

/* Uniform in [0, 1) from the top 24 bits (the host's f64 uniform, to within 2^-24). */
inline float rt_uniform(ulong *s) { return (float)(rt_splitmix(s) >> 40) * 0x1.0p-24f; }

/* Tile pixel (tx, ty) of ray i of a tile tw pixels wide at spp; 0 where it lies beyond the
 * tile's width (padding; a pixel with ty >= the tile's height is padding too). */
inline int rt_sample_pixel(uint i, uint tw, uint spp, uint *tx, uint *ty) {
    const uint bw = rt_block_w(spp), bh = rt_block_h(spp), nbx = (tw + bw - 1) / bw;
    const uint b = i / 8, p = (i % 8) / spp;
    *tx = (b % nbx) * bw + p % bw;
    *ty = (b / nbx) * bh + p / bw;
    return *tx < tw;
}

/* Ray i of tile (x0, y0, tw, th): n rays SoA (rt_set_ray); padding beyond the tile gets a
 * zero ray (tmax 0: inactive). */
kernel void rt_camera_rays(global float *restrict rays, const uint n, constant RtCamera *cam, const uint x0,
                           const uint y0, const uint tw, const uint th, const ulong seed) {
    const uint i = get_global_id(0);
    if (i >= n) return;
    const uint spp = cam->image[2], k = cam->image[3], s = i % spp;
    uint tx, ty;
    if (!rt_sample_pixel(i, tw, spp, &tx, &ty) || ty >= th) {
        rt_set_ray(rays, n, i, (float3)(0.0f), (float3)(0.0f), 0.0f);
        return;
    }
    const uint px = x0 + tx, py = y0 + ty;
    /* The jitter of sample s of pixel (px, py), as render::camera::jitter. */
    ulong g = seed ^ ((ulong)px << 40) ^ ((ulong)py << 16) ^ (ulong)s;
    rt_splitmix(&g);
    const float jx = rt_uniform(&g), jy = rt_uniform(&g);
    const float fx = (float)px + ((float)(s % k) + jx) / (float)k;
    const float fy = (float)py + ((float)(s / k) + jy) / (float)k;
    const float sx = (2.0f * fx / (float)cam->image[0] - 1.0f) * cam->scale.x;
    const float sy = (1.0f - 2.0f * fy / (float)cam->image[1]) * cam->scale.y;
    const float3 d = normalize(cam->forward.xyz + cam->right.xyz * sx + cam->up.xyz * sy);
    rt_set_ray(rays, n, i, cam->position.xyz, d, 1e30f);
}

/* Tile pixel g (row-major, tw x th) from its spp shaded samples (RT_SHADE_CHANNELS floats
 * each, kernels/shade.cl): the mean of each channel, except the nearest depth, the last sample's
 * instance, and the mean normal renormalised. Pixels are written RT_SHADE_CHANNELS floats each,
 * as render::frame::Pixels holds them. */
kernel void rt_accumulate(global const float *restrict samples, const uint tw, const uint th,
                          const uint spp, global float *restrict px) {
    const uint g = get_global_id(0);
    if (g >= tw * th) return;
    const uint tx = g % tw, ty = g / tw;
    const uint bw = rt_block_w(spp), bh = rt_block_h(spp), nbx = (tw + bw - 1) / bw;
    const uint i0 = ((ty / bh) * nbx + tx / bw) * 8 + ((ty % bh) * bw + tx % bw) * spp;
    const float inv = 1.0f / (float)spp;
    float acc[RT_SHADE_CHANNELS];
    for (int c = 0; c < RT_SHADE_CHANNELS; c++) acc[c] = 0.0f;
    acc[RT_CH_DEPTH] = INFINITY;
    for (uint s = 0; s < spp; s++) {
        const uint i = i0 + s;
        for (int c = 0; c < RT_SHADE_CHANNELS; c++) {
            const float v = samples[(size_t)i * RT_SHADE_CHANNELS + c];
            if (c == RT_CH_DEPTH) acc[c] = min(acc[c], v);
            else if (c == RT_CH_INSTANCE) acc[c] = v;
            else acc[c] += v * inv;
        }
    }
    const float l = sqrt(acc[RT_CH_NORMAL] * acc[RT_CH_NORMAL] + acc[RT_CH_NORMAL + 1] * acc[RT_CH_NORMAL + 1] +
                         acc[RT_CH_NORMAL + 2] * acc[RT_CH_NORMAL + 2]);
    if (l > 0.0f)
        for (int c = RT_CH_NORMAL; c < RT_CH_NORMAL + 3; c++) acc[c] /= l;
    global float *dst = px + (size_t)g * RT_SHADE_CHANNELS;
    for (int c = 0; c < RT_SHADE_CHANNELS; c++) dst[c] = acc[c];
}
