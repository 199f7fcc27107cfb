//! The plain-Rust twin of `pt_bounce` and `pt_gather` (kernels/path.cl), operation for
//! operation in f32, for the tests that hold the kernel to it. It takes the same SoA buffers.

use glam::Vec3;

use super::layout::PtParams;
use crate::accel::layout::{
    write_ray, RtMaterial, HIT_INST, HIT_PRIM, HIT_T, HIT_U, HIT_V, MAT_LEAF, MAT_TEXTURE, RAY_DX,
    RAY_DY, RAY_DZ, RAY_OX, RAY_OY, RAY_OZ, RAY_TMAX,
};
use crate::accel::reference::{GROUND, MISS};
use crate::accel::textures::texel;
use crate::accel::Accel;
use crate::render::layout::RtFrame;

pub fn pt_hash(mut x: u32) -> u32 {
    x ^= x >> 16;
    x = x.wrapping_mul(0x7feb_352d);
    x ^= x >> 15;
    x = x.wrapping_mul(0x846c_a68b);
    x ^= x >> 16;
    x
}

pub fn pt_uniform(key: u32, dim: u32) -> f32 {
    let h = pt_hash(key ^ pt_hash(dim.wrapping_mul(0x9e37_79b9).wrapping_add(0x632b_e5ab)));
    (h >> 8) as f32 * (1.0 / 16_777_216.0)
}

pub fn pt_cosine(n: Vec3, u1: f32, u2: f32) -> Vec3 {
    let sg = if n.z >= 0.0 { 1.0 } else { -1.0 };
    let a = -1.0 / (sg + n.z);
    let b = n.x * n.y * a;
    let t = Vec3::new(1.0 + sg * n.x * n.x * a, sg * b, -sg * n.x);
    let s = Vec3::new(b, sg + n.y * n.y * a, -n.y);
    let (r, phi) = (u1.sqrt(), 2.0 * std::f32::consts::PI * u2);
    (r * phi.cos() * t + r * phi.sin() * s + (1.0 - u1).max(0.0).sqrt() * n).normalize()
}

/// Buffers of one bounce, as the kernel sees them (SoA, `n` paths).
pub struct Bounce<'a> {
    pub n: usize,
    pub rays: &'a [f32],
    pub hit_f: &'a [f32],
    pub hit_u: &'a [u32],
    pub keys: &'a [u32],
    pub thr: &'a mut [f32],
    pub acc: &'a mut [f32],
    pub nee: &'a mut [f32],
    pub next: &'a mut [f32],
    pub shadow: &'a mut [f32],
    pub first: &'a mut [f32],
}

struct Surface {
    kd: Vec3,
    kt: Vec3,
    nw: Vec3,
    ks: [f32; 4],
    leaf: bool,
}

fn v3(a: [f32; 4]) -> Vec3 {
    Vec3::new(a[0], a[1], a[2])
}

fn get3(v: &[f32], n: usize, i: usize) -> Vec3 {
    Vec3::new(v[i], v[n + i], v[2 * n + i])
}

fn set3(v: &mut [f32], n: usize, i: usize, x: Vec3) {
    (v[i], v[n + i], v[2 * n + i]) = (x.x, x.y, x.z);
}

fn set_ray(r: &mut [f32], n: usize, i: usize, o: Vec3, d: Vec3, tmax: f32) {
    write_ray(r, n, i, o.to_array(), d.to_array(), tmax);
}

fn surface(a: &Accel, inst: usize, k: usize, u: f32, v: f32, d: Vec3) -> Surface {
    let at = &a.attrs[k];
    let m: &RtMaterial = &a.materials[at.material as usize];
    let w = 1.0 - u - v;
    let uv = [0, 1].map(|c| w * at.uv[0][c] + u * at.uv[1][c] + v * at.uv[2][c]);
    let tex = if m.flags & MAT_TEXTURE != 0 {
        texel(m, &a.texels, uv[0], uv[1])
    } else {
        [1.0; 4]
    };
    let tex = Vec3::new(tex[0], tex[1], tex[2]);
    let leaf = m.flags & MAT_LEAF != 0;
    let tri = &a.tris[k];
    let no = v3(tri.e1).cross(v3(tri.e2));
    let r = &a.instances[inst].world_to_object;
    let mut nw = (v3(r[0]) * no.x + v3(r[1]) * no.y + v3(r[2]) * no.z).normalize();
    if nw.dot(d) > 0.0 {
        nw = -nw;
    }
    Surface {
        kd: v3(m.kd) * tex,
        kt: if leaf { v3(m.kt) * tex } else { Vec3::ZERO },
        nw,
        ks: m.ks,
        leaf,
    }
}

fn sun_direct(s: &Surface, l: Vec3, d: Vec3, sun: Vec3) -> Vec3 {
    let ndl = s.nw.dot(l);
    if ndl > 0.0 {
        let r = 2.0 * ndl * s.nw - l;
        let spec = (-d).dot(r).max(0.0).powf(s.ks[3]);
        return (s.kd * ndl + Vec3::new(s.ks[0], s.ks[1], s.ks[2]) * spec) * sun;
    }
    if s.leaf {
        s.kt * (-ndl) * sun
    } else {
        Vec3::ZERO
    }
}

/// `pt_bounce` for every path. (`!(x > 0)` on purpose: NaN counts as not positive, as in
/// the kernel.)
#[allow(clippy::neg_cmp_op_on_partial_ord)]
pub fn bounce(a: &Accel, fr: &RtFrame, pp: &PtParams, b: &mut Bounce) {
    let n = b.n;
    for i in 0..n {
        let ray = |c: usize| b.rays[c * n + i];
        let o = Vec3::new(ray(RAY_OX), ray(RAY_OY), ray(RAY_OZ));
        let d = Vec3::new(ray(RAY_DX), ray(RAY_DY), ray(RAY_DZ));
        set_ray(b.next, n, i, o, d, 0.0);
        set_ray(b.shadow, n, i, o, d, 0.0);
        set3(b.nee, n, i, Vec3::ZERO);
        if !(ray(RAY_TMAX) > 0.0) {
            continue;
        }
        let (inst, key, depth) = (b.hit_u[HIT_INST * n + i], b.keys[i], pp.depth);
        let mut w = get3(b.thr, n, i);
        if depth == 0 {
            b.first[i] = match inst {
                MISS => -1.0,
                GROUND => 0.0,
                _ => a.instances[inst as usize].id as f32 + 1.0,
            };
        }
        if inst == MISS {
            let scale = if depth == 0 { 1.0 } else { pp.sky_scale };
            let acc = get3(b.acc, n, i) + w * (v3(fr.sky_rgb) * scale);
            set3(b.acc, n, i, acc);
            continue;
        }
        let sf = if inst == GROUND {
            Surface {
                kd: v3(fr.ground_rgb),
                kt: Vec3::ZERO,
                nw: Vec3::new(0.0, 0.0, if d.z > 0.0 { -1.0 } else { 1.0 }),
                ks: [0.0, 0.0, 0.0, 1.0],
                leaf: false,
            }
        } else {
            let k = b.hit_u[HIT_PRIM * n + i] as usize;
            let (u, v) = (b.hit_f[HIT_U * n + i], b.hit_f[HIT_V * n + i]);
            surface(a, inst as usize, k, u, v, d)
        };
        let p = o + b.hit_f[HIT_T * n + i] * d;
        let eps = 1e-4 * (1.0 + p.x.abs() + p.y.abs() + p.z.abs());
        let l = v3(fr.sun_dir);
        if fr.sun_dir[3] > 0.0 {
            let sun = v3(fr.sun_rgb);
            let c = if depth == 0 {
                sun_direct(&sf, l, d, sun)
            } else {
                let ndl = sf.nw.dot(l);
                let f = if ndl > 0.0 {
                    sf.kd * ndl
                } else {
                    sf.kt * (-ndl)
                };
                f * sun * pp.sun_scale
            } * w;
            if c.max_element() > 0.0 {
                set3(b.nee, n, i, c);
                let off = if sf.nw.dot(l) >= 0.0 { eps } else { -eps };
                set_ray(b.shadow, n, i, p + off * sf.nw, l, 1e30);
            }
        }
        let dim = 4 * depth;
        let mean = |c: Vec3| (c.x + c.y + c.z) * (1.0 / 3.0);
        let (pr, pt) = (mean(sf.kd), mean(sf.kt));
        if !(pr + pt > 0.0) {
            continue;
        }
        let q = pr / (pr + pt);
        let refl = pt_uniform(key, dim + 2) < q;
        let side = if refl { sf.nw } else { -sf.nw };
        let dir = pt_cosine(side, pt_uniform(key, dim), pt_uniform(key, dim + 1));
        w *= if refl { sf.kd / q } else { sf.kt / (1.0 - q) };
        let mut alive = depth + 1 < pp.max_depth;
        if alive && depth + 1 >= pp.rr_depth {
            let keep = w.max_element().min(0.95);
            alive = pt_uniform(key, dim + 3) < keep;
            if alive {
                w /= keep;
            }
        }
        set3(b.thr, n, i, w);
        if alive {
            set_ray(b.next, n, i, p + eps * side, dir, 1e30);
        }
    }
}

/// `pt_gather` for every path.
pub fn gather(
    n: usize,
    depth: u32,
    occluded: &[u32],
    nee: &[f32],
    acc: &mut [f32],
    dir: &mut [f32],
) {
    for i in (0..n).filter(|&i| occluded[i] == 0) {
        let c = get3(nee, n, i);
        set3(acc, n, i, get3(acc, n, i) + c);
        if depth == 0 {
            set3(dir, n, i, get3(dir, n, i) + c);
        }
    }
}
