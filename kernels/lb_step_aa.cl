/* In-place ("AA pattern") update of eq. (2) on one buffer, fixed boundary. Two kinds of step
 * alternate, and each node reads and then writes the same 19 locations, so a store always hits
 * the cache line its load brought in: no write-allocate traffic, and half the memory of two
 * buffers.
 *   even step: read own f_i at (i, r), collide, write the result for direction i to (opp i, r);
 *   odd step:  read f_i at (opp i, r - c_i) (the neighbour's swapped post-collision value),
 *              collide, write the result for direction i to (i, r + c_i).
 * After an odd step lb_aa_hold() restores the held boundary: each boundary node's own slots
 * and what it streams into its neighbours. After an even step nothing is needed: boundary nodes
 * hold no matter, so their collision returns their held values exactly.
 * Same float8 lanes and padding as the push kernels (lb_step.cl).
 * Batches (solve/inplace.rs): members of equal dims one after another in every buffer, each
 * with its own LbParams (p[m]): member m's state starts m Q S floats in, its node fields m S,
 * its compact densities m nodes. The step kernels take m from the global z (m nz + z), the
 * face kernels from their third global index; one member is the plain lattice. */

#define LB_OFF(i) (LB_CX[i] + px * (LB_CY[i] + py * LB_CZ[i]))
#define LB_AA_LOAD_EVEN(i) vload8(0, a + (i) * S + s)
#define LB_AA_EMIT_EVEN(i, v) vstore8((v), 0, a + LB_OPP[i] * S + s)
#define LB_AA_LOAD_ODD(i) vload8(0, a + LB_OPP[i] * S + s - LB_OFF(i))
#define LB_AA_EMIT_ODD(i, v) vstore8((v), 0, a + (i) * S + s + LB_OFF(i))

/* With rho_first < LB_Q the step also writes rho = sum_{i >= rho_first} f_i of the state it
 * reads (storage layout). After an odd step's read, boundary nodes' sums are meaningless (they
 * gathered from the ghost shell); the host replaces them with the held values.
 * T, XW, LD, ST: the value type, nodes per work-item along x, and its load and store (float8 in
 * LB_LANES lanes: the CPU shape; float, one node per work-item: the GPU shape, whose global x
 * covers the padded lanes as the float8 kernels' do, so both write the same nodes and
 * neighbouring work-items read neighbouring floats of each direction's SoA run).
 * WOOD_ARG/WOOD_LOAD/KF: LB_NO_ARG/LB_NO_WOOD/LB_K_UNIFORM for one material; for leaf and wood, the
 * node's wood share of interactions and LB_K_MIXED (k holds 2 x LB_NCOEF coefficients). */
#define LB_LD8(ptr) vload8(0, (ptr))
#define LB_ST8(v, ptr) vstore8((v), 0, (ptr))
#define LB_LD1(ptr) (*(ptr))
#define LB_ST1(v, ptr) (*(ptr) = (v))
#define LB_AA_LOAD_EVEN(i) vload8(0, a + (i) * S + s)
#define LB_AA_EMIT_EVEN(i, v) vstore8((v), 0, a + LB_OPP[i] * S + s)
#define LB_AA_LOAD_ODD(i) vload8(0, a + LB_OPP[i] * S + s - LB_OFF(i))
#define LB_AA_EMIT_ODD(i, v) vstore8((v), 0, a + (i) * S + s + LB_OFF(i))
#define LB_AA1_LOAD_EVEN(i) a[(i) * S + s]
#define LB_AA1_EMIT_EVEN(i, v) a[LB_OPP[i] * S + s] = (v)
#define LB_AA1_LOAD_ODD(i) a[LB_OPP[i] * S + s - LB_OFF(i)]
#define LB_AA1_EMIT_ODD(i, v) a[(i) * S + s + LB_OFF(i)] = (v)
#define LB_WOOD_ARG() , global const float *restrict wood_share
#define LB_NO_ARG()
#define LB_WOOD_LOAD(T, LD) const T wood = LD(wood_share + s);
#define LB_NO_WOOD(T, LD)
#define LB_WOOD_SHIFT wood_share += m * S;
#define LB_AA_KERNEL(NAME, T, XW, LD, ST, LOAD, EMIT, WOOD_ARG, WOOD_SHIFT, WOOD_LOAD, KF)        \
    kernel void NAME(global float *a, global const float *restrict nu WOOD_ARG(),                \
                     constant float *restrict k, constant LbParams *p,                           \
                     global float *restrict rho, const uint rho_first) {                         \
        const long m = get_global_id(2) / (long)p->nz;                                           \
        const long x = get_global_id(0) * (XW), y = get_global_id(1);                            \
        const long z = get_global_id(2) - m * (long)p->nz;                                       \
        const long S = p->stride, px = p->px, py = p->py;                                        \
        p += m;                                                                                  \
        a += m * LB_Q * S;                                                                       \
        nu += m * S;                                                                             \
        rho += m * S;                                                                            \
        WOOD_SHIFT                                                                               \
        const long s = lb_store(p, x, y, z);                                                     \
        if (rho_first < LB_Q) {                                                                  \
            T r = (T)(0.0f);                                                                     \
            for (uint i = rho_first; i < LB_Q; i++) r += LOAD(i);                                \
            ST(r, rho + s);                                                                      \
        }                                                                                        \
        const T n = LD(nu + s);                                                                  \
        WOOD_LOAD(T, LD)                                                                         \
        LB_COLLIDE(T, LOAD, n, KF, EMIT)                                                         \
    }
#define LB_AA8(NAME, LOAD, EMIT, WA, WS, WL, KF) \
    LB_AA_KERNEL(NAME, float8, LB_LANES, LB_LD8, LB_ST8, LOAD, EMIT, WA, WS, WL, KF)
#define LB_AA1(NAME, LOAD, EMIT, WA, WS, WL, KF) \
    LB_AA_KERNEL(NAME, float, 1, LB_LD1, LB_ST1, LOAD, EMIT, WA, WS, WL, KF)
LB_AA8(lb_aa_even, LB_AA_LOAD_EVEN, LB_AA_EMIT_EVEN, LB_NO_ARG, , LB_NO_WOOD, LB_K_UNIFORM)
LB_AA8(lb_aa_odd, LB_AA_LOAD_ODD, LB_AA_EMIT_ODD, LB_NO_ARG, , LB_NO_WOOD, LB_K_UNIFORM)
LB_AA8(lb_aa_even_mixed, LB_AA_LOAD_EVEN, LB_AA_EMIT_EVEN, LB_WOOD_ARG, LB_WOOD_SHIFT, LB_WOOD_LOAD,
       LB_K_MIXED)
LB_AA8(lb_aa_odd_mixed, LB_AA_LOAD_ODD, LB_AA_EMIT_ODD, LB_WOOD_ARG, LB_WOOD_SHIFT, LB_WOOD_LOAD,
       LB_K_MIXED)
LB_AA1(lb_aa1_even, LB_AA1_LOAD_EVEN, LB_AA1_EMIT_EVEN, LB_NO_ARG, , LB_NO_WOOD, LB_K_UNIFORM)
LB_AA1(lb_aa1_odd, LB_AA1_LOAD_ODD, LB_AA1_EMIT_ODD, LB_NO_ARG, , LB_NO_WOOD, LB_K_UNIFORM)
LB_AA1(lb_aa1_even_mixed, LB_AA1_LOAD_EVEN, LB_AA1_EMIT_EVEN, LB_WOOD_ARG, LB_WOOD_SHIFT,
       LB_WOOD_LOAD, LB_K_MIXED)
LB_AA1(lb_aa1_odd_mixed, LB_AA1_LOAD_ODD, LB_AA1_EMIT_ODD, LB_WOOD_ARG, LB_WOOD_SHIFT,
       LB_WOOD_LOAD, LB_K_MIXED)

/* After an odd step: on the two faces normal to `axis`, set each boundary node's own slots and
 * the slots it streams into (i, b + c_i) to the held values. */
kernel void lb_aa_hold(global float *restrict a, constant LbParams *p, const uint axis) {
    const long S = p->stride, px = p->px, py = p->py;
    p += get_global_id(2);
    a += (long)get_global_id(2) * LB_Q * S;
    long b[2];
    lb_face_pair(p, axis, b);
    /* A ground bottom face is lb_aa_ground's (its edges are held by the side faces). */
    const int first = (axis == 2 && p->ground >= 0.0f) ? 1 : 0;
    for (int side = first; side < 2; side++)
        for (int i = 0; i < LB_Q; i++) {
            a[i * S + b[side]] = p->bc[i];
            a[i * S + b[side] + LB_OFF(i)] = p->bc[i];
        }
}

/* After an odd step, on a ground bottom face (boundary.rs, Boundary::Ground), at each node b
 * off the side faces: the odd step pushed into the ghost below what b gathered from above, and
 * left in b's own slots what arrived from above after it. From each downward flux F the ground
 * sends up f_i = 4 a F w_i: into (i, b + c_i), what b + c_i receives now, and into (i, b), what
 * it receives at the next odd step. Global size: (nx - 2, ny - 2, members). */
kernel void lb_aa_ground(global float *restrict a, constant LbParams *p) {
    const long S = p->stride, px = p->px, py = p->py;
    p += get_global_id(2);
    a += (long)get_global_id(2) * LB_Q * S;
    const long x = get_global_id(0) + 1, y = get_global_id(1) + 1;
    const long b = lb_store(p, x, y, 0);
    float gathered = 0.0f, arrived = 0.0f;
    for (int i = 1; i < LB_Q; i++)
        if (LB_CZ[i] < 0) {
            gathered += a[i * S + b + LB_OFF(i)];
            arrived += a[i * S + b];
        }
    const float k = 4.0f * p->ground;
    for (int i = 1; i < LB_Q; i++)
        if (LB_CZ[i] > 0) {
            /* A held side node keeps its values (lb_aa_hold). */
            const long tx = x + LB_CX[i], ty = y + LB_CY[i];
            if (tx > 0 && ty > 0 && tx < (long)p->nx - 1 && ty < (long)p->ny - 1)
                a[i * S + b + LB_OFF(i)] = k * gathered * LB_W[i];
            a[i * S + b] = k * arrived * LB_W[i];
        }
}

/* rho of the state after an even number of in-place steps is a plain sum (lb_density); after
 * an odd number the values sit swapped at the upstream neighbour. Boundary nodes: held values. */
kernel void lb_aa_density_odd(global const float *restrict a, global float *restrict rho,
                              constant LbParams *p, const uint first) {
    const long m = get_global_id(2) / (long)p->nz;
    const long x = get_global_id(0), y = get_global_id(1), z = get_global_id(2) - m * (long)p->nz;
    const long S = p->stride, px = p->px, py = p->py;
    p += m;
    a += m * LB_Q * S;
    rho += m * (long)p->nx * p->ny * p->nz;
    const long s = lb_store(p, x, y, z);
    const int held = x == 0 || y == 0 || z == 0 || x == (long)p->nx - 1 || y == (long)p->ny - 1 || z == (long)p->nz - 1;
    float sum = 0.0f;
    for (uint i = first; i < LB_Q; i++) sum += held ? p->bc[i] : a[LB_OPP[i] * S + s - LB_OFF(i)];
    rho[x + (long)p->nx * (y + (long)p->ny * z)] = sum;
}
