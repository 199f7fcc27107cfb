//! The CPU reference of the trace kernels: obvhs's own traversal of the same TLAS and BLASes,
//! with the same alpha test and ground plane. Tests compare the kernels' hits with it.

use glam::Vec3A;
use obvhs::ray::{Ray, RayHit};

use super::layout::{RtInstance, MAT_ALPHA_TEST};
use super::textures::texel;
use super::Accel;

pub use super::layout::{GROUND, MISS};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub t: f32,
    /// Scene instance index, [`GROUND`] or [`MISS`].
    pub instance: u32,
    /// The model's original triangle index.
    pub prim: u32,
    /// Barycentrics: the hit is v0 + u (v1 - v0) + v (v2 - v0).
    pub u: f32,
    pub v: f32,
}

impl Hit {
    pub const NONE: Hit = Hit {
        t: f32::INFINITY,
        instance: MISS,
        prim: u32::MAX,
        u: 0.0,
        v: 0.0,
    };
}

/// `rows` (a 3 x 4 affine matrix, as RtInstance holds it) applied to `p` with weight `w` (1: a
/// point, 0: a direction): kernels/rt_types.cl's rt_apply.
pub fn apply(rows: &[[f32; 4]; 3], p: Vec3A, w: f32) -> Vec3A {
    let r = |k: usize| rows[k][0] * p.x + rows[k][1] * p.y + rows[k][2] * p.z + rows[k][3] * w;
    Vec3A::new(r(0), r(1), r(2))
}

/// Barycentrics (u, v) of the ray's hit on a triangle (Moller-Trumbore, as the kernel).
fn barycentrics(v0: Vec3A, e1: Vec3A, e2: Vec3A, o: Vec3A, d: Vec3A) -> (f32, f32) {
    let p = d.cross(e2);
    let inv = 1.0 / e1.dot(p);
    let s = o - v0;
    let q = s.cross(e1);
    (s.dot(p) * inv, d.dot(q) * inv)
}

/// Whether the alpha mask keeps the hit at (u, v) of BVH-order triangle `k`.
fn opaque(a: &Accel, k: usize, u: f32, v: f32) -> bool {
    let attr = &a.attrs[k];
    let m = &a.materials[attr.material as usize];
    if m.flags & MAT_ALPHA_TEST == 0 {
        return true;
    }
    let w = 1.0 - u - v;
    let uv = |c: usize| w * attr.uv[0][c] + u * attr.uv[1][c] + v * attr.uv[2][c];
    texel(m, &a.texels, uv(0), uv(1))[3] >= 0.5
}

/// Closest hit within (tmin, tmax]; `any` stops at the first hit found (shadow rays).
fn trace(a: &Accel, o: Vec3A, d: Vec3A, tmin: f32, tmax: f32, any: bool) -> Hit {
    let mut best = Hit::NONE;
    let ray = Ray::new(o, d, tmin, tmax);
    let mut tlas_hit = RayHit::none();
    let mut per_instance = |ray: &Ray, k: usize| -> f32 {
        if any && best.instance != MISS {
            return f32::INFINITY;
        }
        let inst: &RtInstance = &a.instances[k];
        let blas = &a.blas[inst.model as usize];
        let (oo, od) = (
            apply(&inst.world_to_object, ray.origin, 1.0),
            apply(&inst.world_to_object, ray.direction, 0.0),
        );
        let oray = Ray::new(oo, od, ray.tmin, ray.tmax);
        let base = inst.tri_offset as usize;
        let mut found: Option<(u32, f32, f32)> = None;
        let mut test = |r: &Ray, p: usize| -> f32 {
            let tri = &blas.tris[p];
            let t = tri.intersect(r);
            if t.is_finite() {
                let (u, v) = barycentrics(
                    tri.v0,
                    tri.v1 - tri.v0,
                    tri.v2 - tri.v0,
                    r.origin,
                    r.direction,
                );
                if opaque(a, base + p, u, v) {
                    found = Some((p as u32, u, v));
                    return t;
                }
            }
            f32::INFINITY
        };
        let mut bhit = RayHit::none();
        let t = if any {
            if blas.bvh.ray_traverse_miss(oray, &mut test) {
                f32::INFINITY
            } else {
                ray.tmin
            }
        } else if blas.bvh.ray_traverse(oray, &mut bhit, &mut test) {
            bhit.t
        } else {
            f32::INFINITY
        };
        if let (true, Some((p, u, v))) = (t <= ray.tmax, found) {
            best = Hit {
                t: if any { t } else { bhit.t },
                instance: inst.id,
                prim: blas.original[p as usize],
                u,
                v,
            };
        }
        if any && best.instance != MISS {
            ray.tmin
        } else {
            t
        }
    };
    a.tlas.ray_traverse(ray, &mut tlas_hit, &mut per_instance);
    if a.scene.ground != 0 && d.z < 0.0 && o.z > 0.0 {
        let t = -o.z / d.z;
        if t > tmin && t <= tmax && t < best.t && (!any || best.instance == MISS) {
            best = Hit {
                t,
                instance: GROUND,
                prim: 0,
                u: 0.0,
                v: 0.0,
            };
        }
    }
    best
}

pub fn closest(a: &Accel, o: Vec3A, d: Vec3A, tmax: f32) -> Hit {
    trace(a, o, d, 0.0, tmax, false)
}

pub fn occluded(a: &Accel, o: Vec3A, d: Vec3A, tmax: f32) -> bool {
    trace(a, o, d, 0.0, tmax, true).instance != MISS
}
