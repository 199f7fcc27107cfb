/* Transport sweep (source iteration) toward the steady state of eq. (2) on a fixed boundary:
 *   f_i(r + c_i) = a_i(r) f_i(r) + s_i(r),  a_i = 1 + nu_i Omega_ii,  s_i = sum_{j != i} nu_j Omega_ij f_j.
 * One pass: lb_sweep_source turns the state into the scattering sources s_i (and f_0 into its
 * local fixed point), then lb_sweep_rows or lb_sweep_lanes carries each moving direction
 * along its lines in upwind order with the newest f_i, so uncollided light crosses the
 * lattice in one pass.
 * Storage is the padded SoA layout of the time-stepping kernels (lb_store, LB_LANES rows). */

#define LB_SW_LOAD(i) vload8(0, f + (i) * S + s)
#define LB_SW_EMIT(i, v)                                        \
    do {                                                        \
        if ((i) == 0) vstore8((v), 0, f + s);                   \
        else vstore8((v), 0, src + (i) * S + s);                \
    } while (0)

/* Sources of every moving direction and f_0's fixed point, from the state as it is. Also
 * writes rho = sum_{i >= rho_first} f_i of the state it read (f_0 before its update), which
 * lb_sweep_change compares between passes. Global size as lb_aa_even (LB_LANES x nodes);
 * the wood arguments are lb_step_aa.cl's (LB_WOOD_ARG, LB_WOOD_LOAD; one lattice, no shift). */
#define LB_SWEEP_SOURCE(NAME, WOOD_ARG, WOOD_LOAD, KF)                                           \
    kernel void NAME(global float *restrict f, global float *restrict src,                       \
                     global const float *restrict nu WOOD_ARG(), constant float *restrict k,     \
                     constant LbParams *p, global float *restrict rho, const uint rho_first) {   \
        const long x = get_global_id(0) * LB_LANES, y = get_global_id(1), z = get_global_id(2);  \
        const long S = p->stride;                                                                \
        const long s = lb_store(p, x, y, z);                                                     \
        float8 r = (float8)(0.0f);                                                               \
        for (uint i = rho_first; i < LB_Q; i++) r += LB_SW_LOAD(i);                              \
        vstore8(r, 0, rho + s);                                                                  \
        const float8 n = vload8(0, nu + s);                                                      \
        WOOD_LOAD(float8, LB_LD8)                                                                \
        LB_SCATTER(float8, LB_SW_LOAD, n, KF, LB_SW_EMIT)                                        \
    }
LB_SWEEP_SOURCE(lb_sweep_source, LB_NO_ARG, LB_NO_WOOD, LB_K_UNIFORM)
LB_SWEEP_SOURCE(lb_sweep_source_mixed, LB_WOOD_ARG, LB_WOOD_LOAD, LB_K_MIXED)

/* What a node passes on along an axial and an edge direction, a_i = 1 + n Omega_ii (n: nu,
 * or its edge density), with the wood's entries mixed in by the node's share where `mixed`
 * (solve/sweep/mod.rs, diagonals, is the f64 reference). k: the leaf's axial and edge entries,
 * then the wood's. Global size: storage nodes (padding holds nu = 0, so a = 1 there). */
kernel void lb_sweep_diagonals(global const float *restrict nu, global const float *restrict nu_edge,
                               global const float *restrict share, global float *restrict axial,
                               global float *restrict edge, const float4 k, const uint mixed) {
    const long s = get_global_id(0);
    const float w = mixed ? share[s] : 0.0f;
    axial[s] = 1.0f + nu[s] * ((1.0f - w) * k.x + w * k.z);
    edge[s] = 1.0f + nu_edge[s] * ((1.0f - w) * k.y + w * k.w);
}

/* Lines of direction i go in groups of LB_LANES parallel lines, next to each other along an
 * axis c_i does not move on, so they have the same length and kind. Group word: the first
 * lane's start (storage index of an upstream boundary node, held), then moves | LB_SW_LAST
 * (the last node is a ground node taking a downward direction, updated; otherwise held and
 * left). Every node between is updated from its upstream neighbour: a_i f_i + s_i, with
 * `diag` the a_i of i's class. */

/* c_i has no x component: lanes are consecutive x, as in the time-stepping rows (padded to
 * whole lane groups). Lanes on the x faces meet only held values with a = 1 and s = 0 there,
 * lanes in the padding only zeros, so both store what is already there. Global size (groups
 * of x lanes, count). */
kernel void lb_sweep_rows(global float *restrict f, global const float *restrict src,
                          global const float *restrict diag, global const uint *restrict lines,
                          const uint count, const uint i, constant LbParams *p) {
    const long x = get_global_id(0) * LB_LANES;
    const uint w = get_global_id(1);
    if (w >= count) return;
    const long S = p->stride, px = p->px, py = p->py;
    const long off = LB_CX[i] + px * (LB_CY[i] + py * LB_CZ[i]);
    long at = lines[2 * w] + x;
    const uint word = lines[2 * w + 1];
    const uint moves = word & LB_SW_LEN, stored = (word & LB_SW_LAST) ? moves : moves - 1;
    global float *fi = f + i * S;
    global const float *si = src + i * S;
    float8 v = vload8(0, fi + at);
    for (uint t = 0; t < stored; t++) {
        v = lb_pos(vload8(0, diag + at) * v + vload8(0, si + at));
        at += off;
        vstore8(v, 0, fi + at);
    }
}

/* c_i moves along x: lanes are lines `step` apart along y or z (a still axis), gathered. A
 * group's third word is its valid lanes; the others repeat the last valid one, so a
 * work-item only ever writes its own lines. Global size: count. */
#define LB_SW_AT(k) (at + min((uint)(k), valid - 1) * lane_step)
#define LB_SW_GATHER(a) (float8)(a[LB_SW_AT(0)], a[LB_SW_AT(1)], a[LB_SW_AT(2)], a[LB_SW_AT(3)], \
                                 a[LB_SW_AT(4)], a[LB_SW_AT(5)], a[LB_SW_AT(6)], a[LB_SW_AT(7)])
#define LB_SW_SCATTER(a, v)                                                                \
    do {                                                                                   \
        a[LB_SW_AT(0)] = v.s0; a[LB_SW_AT(1)] = v.s1; a[LB_SW_AT(2)] = v.s2;               \
        a[LB_SW_AT(3)] = v.s3; a[LB_SW_AT(4)] = v.s4; a[LB_SW_AT(5)] = v.s5;               \
        a[LB_SW_AT(6)] = v.s6; a[LB_SW_AT(7)] = v.s7;                                      \
    } while (0)
kernel void lb_sweep_lanes(global float *restrict f, global const float *restrict src,
                           global const float *restrict diag, global const uint *restrict lines,
                           const uint count, const uint i, const uint lane_step,
                           constant LbParams *p) {
    const uint w = get_global_id(0);
    if (w >= count) return;
    const long S = p->stride, px = p->px, py = p->py;
    const long off = LB_CX[i] + px * (LB_CY[i] + py * LB_CZ[i]);
    long at = lines[3 * w];
    const uint word = lines[3 * w + 1], valid = lines[3 * w + 2];
    const uint moves = word & LB_SW_LEN, stored = (word & LB_SW_LAST) ? moves : moves - 1;
    global float *fi = f + i * S;
    global const float *si = src + i * S;
    float8 v = LB_SW_GATHER(fi);
    for (uint t = 0; t < stored; t++) {
        v = lb_pos(LB_SW_GATHER(diag) * v + LB_SW_GATHER(si));
        at += off;
        LB_SW_SCATTER(fi, v);
    }
}

/* c_i moves along y or z: planes in upwind order along the march axis m (z where c_i moves
 * along z, else y). Along a line the id k = t - c_t c_m m over the tile axis t (y for m = z,
 * z for m = y) stays the same, so a work-item that owns `tile` ids owns whole lines and needs
 * nothing another writes; at each plane it updates its rows whole along x from the previous
 * plane. Rows are contiguous, so every access streams (the line kernels step 60 KB apart on a
 * 128^3 lattice, where prefetchers give up). Updated: interior nodes, and the ground's nodes
 * for a downward i where `ground_lo` = 1 (the march then reaches z = 0). UPDATE(LD, u) is the
 * new value from upstream storage index u (LD: vload8 or a scalar load). Global size:
 * ceil(ids / tile) (`plane_ids` in solve/sweep/opencl.rs). */
#define LB_SW_SCALAR(o, ptr) (ptr)[o]
#define LB_SW_PLANES(NAME, ARGS, UPDATE)                                                         \
    kernel void NAME(global float *restrict f, ARGS, const uint i, const uint tile,              \
                     const uint ground_lo, constant LbParams *p) {                               \
        const int cx = LB_CX[i], cy = LB_CY[i], cz = LB_CZ[i];                                   \
        const int mz = cz != 0;                                                                  \
        const long nx = p->nx, nm = mz ? p->nz : p->ny, nt = mz ? p->ny : p->nz;                 \
        const long cm = mz ? cz : cy, s = mz ? (long)cy * cz : 0;                                \
        const long lo = (mz && cz < 0 && ground_lo) ? 0 : 1, hi = nm - 2;                        \
        const long k0 = 1 - max(s * lo, s * hi) + (long)get_global_id(0) * tile;                 \
        const long S = p->stride;                                                                \
        const long off = cx + (long)p->px * (cy + (long)p->py * cz);                             \
        global float *fi = f + i * S;                                                            \
        for (long n = 0; n <= hi - lo; n++) {                                                    \
            const long m = cm > 0 ? lo + n : hi - n;                                             \
            const long t0 = max(1L, k0 + s * m), t1 = min(nt - 2, k0 + (long)tile - 1 + s * m);  \
            for (long t = t0; t <= t1; t++) {                                                    \
                const long at = mz ? lb_store(p, 0, t, m) : lb_store(p, 0, m, t);                \
                long x = 1;                                                                      \
                for (; x + LB_LANES <= nx - 1; x += LB_LANES)                                    \
                    vstore8(lb_pos(UPDATE(vload8, at - off + x)), 0, fi + at + x);               \
                for (; x < nx - 1; x++) fi[at + x] = lb_pos(UPDATE(LB_SW_SCALAR, at - off + x)); \
            }                                                                                    \
        }                                                                                        \
    }

/* The sweep: a_i f_i + s_i, `diag` the a_i of i's class. */
#define LB_SW_PLANE_SWEEP(LD, u) (LD(0, diag + (u)) * LD(0, fi + (u)) + LD(0, src + i * S + (u)))
#define LB_SW_SWEEP_ARGS global const float *restrict src, global const float *restrict diag
LB_SW_PLANES(lb_sweep_planes, LB_SW_SWEEP_ARGS, LB_SW_PLANE_SWEEP)

/* The start state's uncollided beam (solve/uncollided.rs): f_i (1 - n sigma_t), n the density
 * for i's step (nu, or the edge density for an edge direction; 0 on held nodes). */
#define LB_SW_PLANE_BEAM(LD, u) (LD(0, fi + (u)) * (1.0f - sigma_t * LD(0, dens + (u))))
#define LB_SW_BEAM_ARGS global const float *restrict dens, const float sigma_t
LB_SW_PLANES(lb_sweep_beam_planes, LB_SW_BEAM_ARGS, LB_SW_PLANE_BEAM)

/* The uncollided beam along c_i = (+-1, 0, 0): one interior row per work-item, serial along
 * x (one direction, once a solve). Global size (ny - 2, nz - 2). */
kernel void lb_sweep_beam_x(global float *restrict f, global const float *restrict dens,
                            const float sigma_t, const uint i, constant LbParams *p) {
    const long nx = p->nx, cx = LB_CX[i];
    const long at = lb_store(p, 0, get_global_id(0) + 1, get_global_id(1) + 1);
    global float *fi = f + i * p->stride + at;
    global const float *n = dens + at;
    for (long k = 1; k < nx - 1; k++) {
        const long x = cx > 0 ? k : nx - 1 - k;
        fi[x] = lb_pos(fi[x - cx] * (1.0f - sigma_t * n[x - cx]));
    }
}

/* Before the beams: held values on the faces (the ground's nodes 0, as no beam leaves them),
 * zeros everywhere else, ghosts and padding included: LB_LANES consecutive storage nodes per
 * work-item, stored as vectors (the store bandwidth is the cost). Global size:
 * ceil(stride / LB_LANES). */
inline float lb_sw_held_at(constant LbParams *p, const long s) {
    const long px = p->px, py = p->py;
    const long x = s % px - LB_GHOST, y = (s / px) % py - LB_GHOST, z = s / (px * py) - LB_GHOST;
    const long nx = p->nx, ny = p->ny, nz = p->nz;
    const int real = x >= 0 && x < nx && y >= 0 && y < ny && z >= 0 && z < nz;
    const int face = x == 0 || y == 0 || z == 0 || x == nx - 1 || y == ny - 1 || z == nz - 1;
    const int ground = p->ground >= 0.0f && z == 0 && x > 0 && y > 0 && x < nx - 1 && y < ny - 1;
    return (real && face && !ground) ? 1.0f : 0.0f;
}
kernel void lb_sweep_beam_start(global float *restrict f, constant LbParams *p) {
    const long S = p->stride, s = get_global_id(0) * LB_LANES;
    if (s + LB_LANES <= S) {
        const float8 held = (float8)(lb_sw_held_at(p, s), lb_sw_held_at(p, s + 1),
                                     lb_sw_held_at(p, s + 2), lb_sw_held_at(p, s + 3),
                                     lb_sw_held_at(p, s + 4), lb_sw_held_at(p, s + 5),
                                     lb_sw_held_at(p, s + 6), lb_sw_held_at(p, s + 7));
        for (int i = 0; i < LB_Q; i++) vstore8(held * p->bc[i], 0, f + i * S + s);
    } else {
        for (long k = s; k < S; k++)
            for (int i = 0; i < LB_Q; i++) f[i * S + k] = lb_sw_held_at(p, k) * p->bc[i];
    }
}

/* After the beams: the ground's nodes take their held values (`held`, lattice/grid.rs
 * ground_held: what the ground reflects of the held downward values). Global size
 * (nx - 2, ny - 2). */
kernel void lb_sweep_beam_ground(global float *restrict f, global const float *restrict held,
                                 constant LbParams *p) {
    const long b = lb_store(p, get_global_id(0) + 1, get_global_id(1) + 1, 0);
    for (int i = 0; i < LB_Q; i++) f[i * p->stride + b] = held[i];
}

/* After the downward directions: each ground node (off the side faces) sends up 4 a F w_i
 * for the downward flux F it now holds (lattice/grid.rs, ground_emission). Global size
 * (nx - 2, ny - 2). */
kernel void lb_sweep_ground(global float *restrict f, constant LbParams *p) {
    const long S = p->stride;
    const long b = lb_store(p, get_global_id(0) + 1, get_global_id(1) + 1, 0);
    float flux = 0.0f;
    for (int i = 1; i < LB_Q; i++)
        if (LB_CZ[i] < 0) flux += f[i * S + b];
    for (int i = 1; i < LB_Q; i++)
        if (LB_CZ[i] > 0) f[i * S + b] = 4.0f * p->ground * flux * LB_W[i];
}

/* Per row (y, z), over the row's sampled nodes (mask != 0): max |rho - prev|, max |rho| and
 * max |rho - start| (the light scattered since the start state), written to out[3 row ..];
 * prev then takes rho, and on the first call (`first`) start does too. The host reduces the
 * rows: the field itself is never read back. Global size (ny, nz). */
kernel void lb_sweep_change(global const float *restrict rho, global float *restrict prev,
                            global float *restrict start, global const uchar *restrict mask,
                            global float *restrict out, constant LbParams *p, const uint first) {
    const long y = get_global_id(0), z = get_global_id(1);
    const long s = lb_store(p, 0, y, z);
    float d = 0.0f, m = 0.0f, sc = 0.0f;
    for (long x = 0; x < (long)p->nx; x++) {
        const float v = rho[s + x], o = prev[s + x];
        if (first) start[s + x] = v;
        if (mask[s + x]) {
            d = fmax(d, fabs(v - o));
            m = fmax(m, fabs(v));
            sc = fmax(sc, fabs(v - start[s + x]));
        }
        prev[s + x] = v;
    }
    const long row = y + (long)p->ny * z;
    out[3 * row] = d;
    out[3 * row + 1] = m;
    out[3 * row + 2] = sc;
}
