/* Sampling a model's bake at a lattice point: plain trilinear from the payload, or from
 * Haar-compressed blocks (src/compress), reconstructing only what the sample needs. The
 * plain-Rust twins are compress::blocks::sample_plain and compress::CompressedBake::sample.
 * RtBake and the RT_CODEC_*, RT_BLOCK_EDGE, RT_NOT_STORED, RT_ENTRY_WORDS and RT_HAAR_*
 * constants come from the generated prelude (src/render/layout.rs, src/compress/mod.rs). */

/* A plain bake on the device (render::lighting::plain_device_layout): per base solution, its
 * nodes one after another (x fastest), each node's rt_plain_per(b) floats together: the
 * solution's bands, then with moments its flux vector's x, y and z bands. A fragment's sample
 * of one solution then reads 8 short runs, not 8 corners per field from separate fields. */
inline uint rt_plain_per(global const RtBake *b) { return b->bands * (b->moments != 0u ? 4u : 1u); }

/* Payload slot `slot` (the bake file's order: solutions, then flux axes at
 * bake::file::flux_slot) -> (its solution's group, its first float within a node). */
inline uint2 rt_plain_place(global const RtBake *b, uint slot) {
    if (b->moments == 0u || slot < b->moments) return (uint2)(slot, 0u);
    const uint k = slot - b->moments;
    return (uint2)(k / 3u, b->bands * (1u + k % 3u));
}

/* A sample's trilinear cell in a plain bake, shared by all the fields it reads. */
typedef struct {
    uint base;
    float3 f;
} RtPCell;

inline RtPCell rt_pcell(global const RtBake *b, float3 q) {
    const float3 hi = (float3)((float)b->dims[0] - 1.0f, (float)b->dims[1] - 1.0f, (float)b->dims[2] - 1.0f);
    q = clamp(q, (float3)(0.0f), hi);
    const uint x0 = min((uint)q.x, b->dims[0] - 2), y0 = min((uint)q.y, b->dims[1] - 2), z0 = min((uint)q.z, b->dims[2] - 2);
    RtPCell c;
    c.f = q - (float3)((float)x0, (float)y0, (float)z0);
    c.base = x0 + b->dims[0] * (y0 + b->dims[1] * z0);
    return c;
}

/* Float `comp` of solution group `group` of a plain bake, trilinear at cell c. */
inline float rt_plain_at(global const RtBake *b, global const float *restrict payload, const RtPCell *c, uint group,
                         uint comp) {
    const uint per = rt_plain_per(b), sx = per, sy = b->dims[0] * per, sz = b->dims[0] * b->dims[1] * per;
    global const float *g = payload + b->offset + (group * b->dims[3] + c->base) * per + comp;
    const float c00 = mix(g[0], g[sx], c->f.x), c10 = mix(g[sy], g[sy + sx], c->f.x);
    const float c01 = mix(g[sz], g[sz + sx], c->f.x), c11 = mix(g[sz + sy], g[sz + sy + sx], c->f.x);
    return mix(mix(c00, c10, c->f.y), mix(c01, c11, c->f.y), c->f.z);
}

/* Trilinear sample of field `field` ([slot][band], the file's order) of a plain bake at q. */
inline float rt_plain_field(global const RtBake *b, global const float *restrict payload, uint field, float3 q) {
    const uint2 at = rt_plain_place(b, field / b->bands);
    const RtPCell c = rt_pcell(b, q);
    return rt_plain_at(b, payload, &c, at.x, at.y + field % b->bands);
}

/* A sample's place in a compressed bake, shared by all the fields it reads: its block's first
 * entry (stored = 0: the block is not stored), the coefficients whose basis reaches its 2^3
 * nodes, and per axis the six 1D basis functions lerped at its fraction. */
typedef struct {
    uint stored, entry;
    ulong support;
    float w[3][RT_HAAR_FUNCS];
} RtCCell;

/* Level-1 positions along one axis non-zero on nodes l, l + 1 (compress::haar::axis_support). */
inline uint rt_haar_axis_support(uint l) { return (l <= 1 ? 0x5u : 0u) | (l >= 1 ? 0xAu : 0u); }

inline RtCCell rt_ccell(global const RtBake *b, global const uint *restrict ctable, float3 q) {
    RtCCell c;
    const float qa[3] = {q.x, q.y, q.z};
    uint base[3], l[3];
    for (int a = 0; a < 3; a++) {
        const float v = clamp(qa[a], 0.0f, (float)b->dims[a] - 1.0f);
        base[a] = min((uint)v, b->dims[a] - 2);
        l[a] = base[a] % RT_BLOCK_EDGE;
        const float t = v - (float)base[a];
        for (int f = 0; f < RT_HAAR_FUNCS; f++)
            c.w[a][f] = mix(RT_HAAR_AXIS[f * 4 + l[a]], RT_HAAR_AXIS[f * 4 + l[a] + 1], t);
    }
    const uint blk = base[0] / RT_BLOCK_EDGE + b->blocks[0] * (base[1] / RT_BLOCK_EDGE + b->blocks[1] * (base[2] / RT_BLOCK_EDGE));
    const uint s = ctable[b->offset + blk];
    c.stored = s != RT_NOT_STORED;
    c.entry = b->entries + (c.stored ? s : 0u) * b->blocks[3] * RT_ENTRY_WORDS;
    /* compress::haar::support: separable level-1 support, plus the level-2 cube. */
    const ulong sx = rt_haar_axis_support(l[0]), sy = rt_haar_axis_support(l[1]), sz = rt_haar_axis_support(l[2]);
    ulong row = 0, zs = 0;
    for (uint k = 0; k < 4; k++) {
        if ((sy >> k) & 1) row |= 0xFUL << (4 * k);
        if ((sz >> k) & 1) zs |= 0xFFFFUL << (16 * k);
    }
    c.support = ((sx * 0x1111111111111111UL) & (row * 0x0001000100010001UL) & zs) | RT_HAAR_LEVEL2;
    return c;
}

/* f16 value k of the words, as an integer decode (faster than vload_half on CPU devices): the
 * encoder stores only normal numbers and zeros (compress::bake, subnormals flushed). */
inline float rt_half(global const uint *restrict w, uint k) {
    const uint h = (w[k >> 1] >> ((k & 1u) << 4)) & 0xFFFFu;
    const uint e = h & 0x7FFFu;
    return as_float(((h & 0x8000u) << 16) | (e != 0u ? (e << 13) + 0x38000000u : 0u));
}

/* Slot `slot` at the cell, in bands `band` (one per channel): per kept coefficient position
 * whose basis reaches the cell, its separable weight times its value in each band (the bands'
 * values follow each other). */
inline float3 rt_cslot(global const RtBake *b, global const uint *restrict ctable, global const uint *restrict cvals,
                       const RtCCell *c, uint slot, uint br, uint bg, uint bb) {
    if (!c->stored) return (float3)(0.0f);
    global const uint *e = ctable + c->entry + RT_ENTRY_WORDS * slot;
    const ulong mask = (ulong)e[0] | ((ulong)e[1] << 32);
    ulong m = mask & c->support;
    const uint start = b->values + e[2], nb = b->bands;
    float3 v = (float3)(0.0f);
    while (m != 0) {
        const uint i = 63u - (uint)clz(m & (~m + 1UL));  /* lowest set bit */
        m &= m - 1UL;
        const uint at = start + nb * (uint)popcount(mask & ((1UL << i) - 1UL));
        const uint lv = (uint)((RT_HAAR_LEVEL2 >> i) & 1UL) ? 0u : 2u;
        const float w = c->w[0][lv + (i & 3u)] * c->w[1][lv + ((i >> 2) & 3u)] * c->w[2][lv + (i >> 4)];
        float3 coef;
        if (b->codec == RT_CODEC_HAAR16) {
            coef = (float3)(rt_half(cvals, at + br), rt_half(cvals, at + bg), rt_half(cvals, at + bb));
        } else {
            coef = (float3)(as_float(cvals[at + br]), as_float(cvals[at + bg]), as_float(cvals[at + bb]));
        }
        v += coef * w;
    }
    return v;
}

/* Slot `slot` (r, g, b bands) of model bake b, plain (cell pc) or compressed (cell c); the
 * cells are computed once per fragment by the caller. */
inline float3 rt_bake_rgb(global const RtBake *b, global const float *restrict payload, global const uint *restrict ctable,
                          global const uint *restrict cvals, const RtPCell *pc, const RtCCell *c, int slot) {
    if (slot < 0) return (float3)(0.0f);
    const uint3 band = (uint3)(b->rgb_band[0], b->rgb_band[1], b->rgb_band[2]);
    if (b->codec == RT_CODEC_PLAIN) {
        const uint2 at = rt_plain_place(b, (uint)slot);
        return (float3)(rt_plain_at(b, payload, pc, at.x, at.y + band.x), rt_plain_at(b, payload, pc, at.x, at.y + band.y),
                        rt_plain_at(b, payload, pc, at.x, at.y + band.z));
    }
    return rt_cslot(b, ctable, cvals, c, (uint)slot, band.x, band.y, band.z);
}

/* For tests: field `field` of model `model` at lattice points q (xyz of each float4). */
kernel void rt_bake_probe(global const RtBake *restrict bakes, const uint model, global const float *restrict payload,
                          global const uint *restrict ctable, global const uint *restrict cvals,
                          global const float4 *restrict q, const uint field, global float *restrict out) {
    const uint i = get_global_id(0);
    global const RtBake *b = bakes + model;
    const float3 p = q[i].xyz;
    if (b->codec == RT_CODEC_PLAIN) {
        out[i] = rt_plain_field(b, payload, field, p);
    } else {
        const RtCCell c = rt_ccell(b, ctable, p);
        out[i] = rt_cslot(b, ctable, cvals, &c, field / b->bands, field % b->bands, 0, 0).x;
    }
}
