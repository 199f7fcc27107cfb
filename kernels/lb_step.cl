/* D3Q19 lattice-Boltzmann lighting update, eq. (2) of Steele & Geist (2009):
 *   f_i(r + c_i, t + 1) = f_i(r, t) + nu(r) sum_j Omega_ij f_j(r, t)
 * Fused collide-and-push: each work-item reads its own 19 values (contiguous across x, so
 * vector loads) and writes each result to its neighbour r + c_i by a constant linear offset on
 * the ghost-padded storage. Every (node, direction) of the destination has exactly one writer,
 * so no synchronisation is needed. Omega's diagonal is applied as f_i (1 + nu Omega_ii), with
 * the non-negative off-diagonal terms summed apart, so the update stays non-negative in f32
 * whenever the host's positivity check passed.
 * LB_Q, LB_CX/CY/CZ and the LbParams layout constants come from the generated prelude. */

typedef struct {
    uint nx, ny, nz, _pad0;   /* real lattice nodes */
    uint px, py, pz, _pad1;   /* storage extents, ghost shell included */
    ulong stride;             /* storage nodes per direction (SoA stride) */
    ulong _pad2;
    float bc[20];             /* fixed boundary value per direction */
} LbParams;

_Static_assert(sizeof(LbParams) == LB_PARAMS_SIZE, "LbParams size differs from the host");
_Static_assert(__builtin_offsetof(LbParams, nx) == LB_PARAMS_OFFSET_NX, "LbParams.nx offset");
_Static_assert(__builtin_offsetof(LbParams, px) == LB_PARAMS_OFFSET_PX, "LbParams.px offset");
_Static_assert(__builtin_offsetof(LbParams, stride) == LB_PARAMS_OFFSET_STRIDE, "LbParams.stride offset");
_Static_assert(__builtin_offsetof(LbParams, bc) == LB_PARAMS_OFFSET_BC, "LbParams.bc offset");

/* Storage index of real node (x, y, z); 64-bit math keeps PoCL's loads vectorised. */
inline ulong lb_store(constant LbParams *p, long x, long y, long z) {
    return (ulong)(x + LB_GHOST) + (ulong)p->px * ((ulong)(y + LB_GHOST) + (ulong)p->py * (ulong)(z + LB_GHOST));
}

inline void lb_step(global const float *restrict f, global float *restrict g,
                    global const float *restrict nu, constant float *restrict omega,
                    constant LbParams *p, const int periodic) {
    const long x = get_global_id(0), y = get_global_id(1), z = get_global_id(2);
    const ulong S = p->stride;
    const ulong s = lb_store(p, x, y, z);
    const long px = p->px, pxy = (long)p->px * (long)p->py;
    float fi[LB_Q];
#pragma unroll
    for (int i = 0; i < LB_Q; i++) fi[i] = f[i * S + s];
    const float n = nu[s];
    const long nx = p->nx, ny = p->ny, nz = p->nz;
#pragma unroll
    for (int i = 0; i < LB_Q; i++) {
        float acc = 0.0f;
#pragma unroll
        for (int j = 0; j < LB_Q; j++)
            if (j != i) acc += omega[i * LB_Q + j] * fi[j];
        float out = fi[i] * (1.0f + n * omega[i * LB_Q + i]) + n * acc;
        long dx = x + LB_CX[i], dy = y + LB_CY[i], dz = z + LB_CZ[i];
        ulong d;
        if (periodic) {
            dx = dx < 0 ? nx - 1 : (dx >= nx ? 0 : dx);
            dy = dy < 0 ? ny - 1 : (dy >= ny ? 0 : dy);
            dz = dz < 0 ? nz - 1 : (dz >= nz ? 0 : dz);
            d = lb_store(p, dx, dy, dz);
        } else {
            /* Held boundary: a destination on the outer layer gets its fixed value back;
             * pushes into the ghost shell land in memory nobody reads. */
            const int held = dx == 0 || dx == nx - 1 || dy == 0 || dy == ny - 1 || dz == 0 || dz == nz - 1;
            out = held ? p->bc[i] : out;
            d = s + (ulong)(LB_CX[i] + px * LB_CY[i] + pxy * LB_CZ[i]);
        }
        g[i * S + d] = out;
    }
}

kernel void lb_step_fixed(global const float *restrict f, global float *restrict g,
                          global const float *restrict nu, constant float *restrict omega,
                          constant LbParams *p) {
    lb_step(f, g, nu, omega, p, 0);
}

kernel void lb_step_periodic(global const float *restrict f, global float *restrict g,
                             global const float *restrict nu, constant float *restrict omega,
                             constant LbParams *p) {
    lb_step(f, g, nu, omega, p, 1);
}

/* rho(r) = sum_{i = first..LB_Q-1} f_i(r) into a compact (ghost-free) field. */
kernel void lb_density(global const float *restrict f, global float *restrict rho,
                       constant LbParams *p, const uint first) {
    const long x = get_global_id(0), y = get_global_id(1), z = get_global_id(2);
    const ulong s = lb_store(p, x, y, z);
    float sum = 0.0f;
    for (uint i = first; i < LB_Q; i++) sum += f[i * p->stride + s];
    rho[x + (long)p->nx * (y + (long)p->ny * z)] = sum;
}

/* Reports the layout this compiler gave the shared structs, for the host's start-up check. */
kernel void layout_probe(global uint *out) {
    out[0] = sizeof(LbParams);
    out[1] = __builtin_offsetof(LbParams, nx);
    out[2] = __builtin_offsetof(LbParams, px);
    out[3] = __builtin_offsetof(LbParams, stride);
    out[4] = __builtin_offsetof(LbParams, bc);
}
