//! The trace kernels in both shapes (packets of 8 rays per work-item, the CPU shape; one ray
//! per work-item, the GPU shape, forced here on PoCL) against obvhs's CPU traversal
//! (accel::reference) and against a brute-force scan of every triangle, on instanced
//! procedural plants and on the shared OBJ models (alpha-cut leaf cards). Same instance and
//! triangle, t within 1e-4 relative; a few rays grazing shared edges may pick the
//! neighbouring triangle (allowed: 0.2 % of rays). The two shapes do the same arithmetic per
//! ray: they agree bit for bit but for ties.

mod common;

use std::path::Path;

use forestcl::accel::reference::{self, GROUND, MISS};
use forestcl::accel::{build, Accel};
use forestcl::cl::shape::TraceShape;
use forestcl::config::Config;
use forestcl::random::SplitMix64;
use forestcl::render::tracer::{RayBatch, Tracer};
use forestcl::scene::Scene;
use glam::{DVec3, Vec3A};

const SHAPES: [TraceShape; 2] = [TraceShape::Packets, TraceShape::Rays];

/// A tracer of `a` in `shape`.
fn tracer(a: &Accel, shape: TraceShape) -> Tracer {
    let mut t = Tracer::new(&common::runtime(), a).unwrap();
    t.set_shape(shape);
    t
}

fn scene(text: &str, dir: &Path) -> Scene {
    Scene::from_config(Config::parse(text, Path::new("t.toml")).unwrap(), "t", dir).unwrap()
}

const FOREST: &str = "[[model]]\nname = \"a\"\npreset = \"small\"\n[[model]]\nname = \"b\"\npreset = \"sapling\"\nseed = 3\n\
    [[instance]]\nmodel = \"a\"\n[[instance]]\nmodel = \"b\"\nposition = [3, 1, 0]\nyaw = 70\nscale = 1.3\n\
    [[instance]]\nmodel = \"a\"\nposition = [-2, 2.5, 0.2]\nrotation = { axis = [1, 1, 0], angle = 25 }\nscale = 0.8\n";

/// Rays from around the scene toward random points inside its bounds.
fn rays(s: &Scene, count: usize, seed: u64) -> RayBatch {
    let (lo, hi) = s.bounds();
    let (c, r) = ((lo + hi) * 0.5, (hi - lo).length());
    let mut g = SplitMix64(seed);
    let mut b = RayBatch::new(count);
    for i in 0..count {
        let mut u = || g.uniform();
        let target = lo + (hi - lo) * DVec3::new(u(), u(), u());
        let dir = DVec3::new(u() - 0.5, u() - 0.5, u() * 0.8 - 0.2).normalize();
        let o = c - dir * r;
        let d = (target - o).normalize();
        b.set(i, o.as_vec3().into(), d.as_vec3().into(), 1e4);
    }
    b
}

/// Brute force: every triangle of every instance, in f64.
fn brute(s: &Scene, o: DVec3, d: DVec3) -> (f64, u32, u32) {
    let mut best = (f64::INFINITY, MISS, 0);
    for (k, inst) in s.instances.iter().enumerate() {
        let m = &s.models[inst.model].geometry.mesh;
        let w2o = inst.to_world().inverse();
        let (oo, od) = (w2o.transform_point3(o), w2o.transform_vector3(d));
        for t in 0..m.triangles.len() {
            let [a, b, c] = m.triangle(t);
            let (e1, e2) = (b - a, c - a);
            let p = od.cross(e2);
            let det = e1.dot(p);
            if det.abs() < 1e-15 {
                continue;
            }
            let sv = oo - a;
            let u = sv.dot(p) / det;
            let q = sv.cross(e1);
            let v = od.dot(q) / det;
            let tt = e2.dot(q) / det;
            if u >= 0.0 && v >= 0.0 && u + v <= 1.0 && tt > 0.0 && tt < best.0 {
                best = (tt, k as u32, t as u32);
            }
        }
    }
    if s.config.ground.enabled && d.z < 0.0 && o.z > 0.0 && -o.z / d.z < best.0 {
        best = (-o.z / d.z, GROUND, 0);
    }
    best
}

/// Kernel hit i as (t, scene instance, original triangle).
fn kernel_hit(a: &Accel, h: &forestcl::render::tracer::Hits, i: usize) -> (f32, u32, u32) {
    match h.inst[i] {
        GROUND => (h.t[i], GROUND, 0),
        MISS => (f32::INFINITY, MISS, 0),
        k => {
            let inst = &a.instances[k as usize];
            let local = h.prim[i] - a.model_tris[inst.model as usize];
            (
                h.t[i],
                inst.id,
                a.blas[inst.model as usize].original[local as usize],
            )
        }
    }
}

fn agree(what: &str, got: &[(f32, u32, u32)], want: &[(f64, u32, u32)]) {
    let mut bad = 0;
    for (g, w) in got.iter().zip(want) {
        let same_t = (g.0 as f64 - w.0).abs() <= 1e-4 * w.0.max(1.0)
            || (g.0.is_infinite() && w.0.is_infinite());
        if !(same_t && g.1 == w.1 && (g.2 == w.2 || g.1 == GROUND || g.1 == MISS)) {
            if bad < 5 {
                eprintln!("{what}: got {g:?}, want {w:?}");
            }
            bad += 1;
        }
    }
    let hits = want.iter().filter(|w| w.1 != MISS).count();
    assert!(
        hits > want.len() / 5,
        "{what}: only {hits} of {} rays hit",
        want.len()
    );
    assert!(
        bad * 500 <= got.len(),
        "{what}: {bad} of {} rays disagree",
        got.len()
    );
}

#[test]
fn closest_hits_match_brute_force_and_obvhs() {
    let s = scene(FOREST, Path::new("."));
    let a = build(&s).unwrap();
    let b = rays(&s, 2000, 5);
    let mut want = Vec::new();
    let mut cpu = Vec::new();
    for i in 0..2000 {
        let (o, d, tmax) = b.get(i);
        want.push(brute(&s, o.as_dvec3(), d.as_dvec3()));
        let r = reference::closest(&a, o, d, tmax);
        cpu.push((r.t, r.instance, r.prim));
    }
    agree("obvhs vs brute force", &cpu, &want);
    for shape in SHAPES {
        let h = tracer(&a, shape).closest(&b).unwrap();
        let got: Vec<_> = (0..2000).map(|i| kernel_hit(&a, &h, i)).collect();
        agree(&format!("{shape:?} kernel vs brute force"), &got, &want);
        // Padding lanes (rays 2000..2008) are inactive.
        assert!(h.inst[2000..].iter().all(|&k| k == MISS));
    }
}

#[test]
fn both_shapes_give_the_same_hits() {
    let s = scene(FOREST, Path::new("."));
    let a = build(&s).unwrap();
    let b = rays(&s, 4000, 17);
    let (p, r) = (
        tracer(&a, TraceShape::Packets).closest(&b).unwrap(),
        tracer(&a, TraceShape::Rays).closest(&b).unwrap(),
    );
    // The same arithmetic per ray: the same t to the bit, and the same triangle unless two lie
    // at exactly that t (then the traversal order picks).
    let mut ties = 0;
    for i in 0..4000 {
        assert_eq!(
            (p.t[i].to_bits(), p.inst[i]),
            (r.t[i].to_bits(), r.inst[i]),
            "ray {i}"
        );
        ties += (p.prim[i] != r.prim[i]) as usize;
        if p.prim[i] == r.prim[i] {
            assert_eq!(
                (p.u[i].to_bits(), p.v[i].to_bits()),
                (r.u[i].to_bits(), r.v[i].to_bits())
            );
        }
    }
    assert!(ties * 500 <= 4000, "{ties} rays met another triangle");
    let (po, ro) = (
        tracer(&a, TraceShape::Packets).occluded(&b).unwrap(),
        tracer(&a, TraceShape::Rays).occluded(&b).unwrap(),
    );
    assert_eq!(po, ro, "any hits");
}

#[test]
fn shadow_rays_match_obvhs_any_hit() {
    let s = scene(FOREST, Path::new("."));
    let a = build(&s).unwrap();
    for shape in SHAPES {
        shadow_rays_in(&a, shape);
    }
}

fn shadow_rays_in(a: &Accel, shape: TraceShape) {
    let tr = tracer(a, shape);
    // From points on the ground toward a high sun, and from random points.
    let mut g = SplitMix64(9);
    let mut b = RayBatch::new(3000);
    let sun = Vec3A::new(0.3, -0.2, 0.93).normalize();
    for i in 0..3000 {
        let o = Vec3A::new(
            g.uniform() as f32 * 8.0 - 4.0,
            g.uniform() as f32 * 6.0 - 1.0,
            0.01 + g.uniform() as f32 * 2.0,
        );
        b.set(i, o, sun, 100.0);
    }
    let occ = tr.occluded(&b).unwrap();
    let mut blocked = 0;
    let mut bad = 0;
    for (i, &o) in occ.iter().enumerate().take(3000) {
        let (ro, rd, tmax) = b.get(i);
        let want = reference::occluded(a, ro, rd, tmax);
        bad += (o != want) as usize;
        blocked += want as usize;
    }
    assert!(blocked > 100 && blocked < 2900, "{blocked} of 3000 blocked");
    assert!(bad * 500 <= 3000, "{shape:?}: {bad} shadow rays disagree");
}

/// A card whose left half is transparent (alpha map) beside an opaque one of the same shape:
/// rays through the transparent half pass on, through the opaque half and the opaque card they
/// stop, for closest and any hits alike, as obvhs's traversal with the same alpha test says.
#[test]
fn alpha_cut_cards_let_rays_through_only_where_transparent() {
    let dir = tempfile::tempdir().unwrap();
    common::half_cut_card_png(&dir.path().join("card.png"));
    std::fs::write(
        dir.path().join("card.mtl"),
        "newmtl Leaves\nKd 0.2 0.5 0.1\nmap_Kd card.png\nmap_d card.png\nnewmtl Slab\nKd 0.3 0.2 0.1\n",
    )
    .unwrap();
    // Two 2 x 2 cards at z = 1: the alpha-cut one on x in [0, 2], an opaque one on [3, 5].
    let obj =
        "mtllib card.mtl\nv 0 0 1\nv 2 0 1\nv 2 2 1\nv 0 2 1\nv 3 0 1\nv 5 0 1\nv 5 2 1\nv 3 2 1\n\
               vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nusemtl Leaves\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n\
               usemtl Slab\nf 5/1 6/2 7/3\nf 5/1 7/3 8/4\n";
    std::fs::write(dir.path().join("card.obj"), obj).unwrap();
    let text = "[[model]]\nname = \"c\"\nobj = \"card.obj\"\nup = \"z\"\n[[instance]]\nmodel = \"c\"\n[ground]\nenabled = false\n";
    let s = scene(text, dir.path());
    let a = build(&s).unwrap();
    // Straight down through both cards, on a grid avoiding the alpha edge at x = 1.
    let xs: Vec<f32> = (0..40)
        .map(|k| 0.05 + 0.125 * k as f32)
        .filter(|x| (x - 1.0).abs() > 0.05)
        .collect();
    let mut b = RayBatch::new(xs.len() * 8);
    let mut want = Vec::new();
    for (k, &x) in xs.iter().enumerate() {
        for j in 0..8 {
            let y = 0.1 + 0.25 * j as f32;
            b.set(
                8 * k + j,
                Vec3A::new(x, y, 3.0),
                Vec3A::new(0.0, 0.0, -1.0),
                1e4,
            );
            let on_card = (0.0..=2.0).contains(&x) || (3.0..=5.0).contains(&x);
            want.push(on_card && x >= 1.0);
        }
    }
    for shape in SHAPES {
        let tr = tracer(&a, shape);
        let h = tr.closest(&b).unwrap();
        let occ = tr.occluded(&b).unwrap();
        for (i, &stops) in want.iter().enumerate() {
            let (o, d, tmax) = b.get(i);
            let r = reference::closest(&a, o, d, tmax);
            assert_eq!(r.instance != MISS, stops, "obvhs's traversal at {o:?}");
            assert_eq!(h.inst[i] != MISS, stops, "{shape:?} closest hit at {o:?}");
            assert_eq!(occ[i], stops, "{shape:?} any hit at {o:?}");
            if stops {
                assert!((h.t[i] - 2.0).abs() < 1e-5, "t {} at {o:?}", h.t[i]);
            }
        }
    }
    assert!(want.iter().filter(|&&w| !w).count() > 40 && want.iter().filter(|&&w| w).count() > 100);
}

#[test]
fn shared_alpha_cut_models_trace_like_obvhs() {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/plants");
    if !p.is_dir() {
        eprintln!("skipping: ../shared/data/plants is absent");
        return;
    }
    let text = format!(
        "[[model]]\nname = \"birch\"\nobj = \"{}\"\n[[model]]\nname = \"oak\"\nobj = \"{}\"\n[[instance]]\nmodel = \"birch\"\n\
         [[instance]]\nmodel = \"oak\"\nposition = [6, 0, 0]\nyaw = 40\n",
        p.join("quaternius_cc0/Birch_1.obj").display(),
        p.join("eztree_mit/eztree_oak_medium.obj").display()
    );
    let s = scene(&text, Path::new("."));
    let a = build(&s).unwrap();
    assert!(a
        .materials
        .iter()
        .any(|m| m.flags & forestcl::accel::layout::MAT_ALPHA_TEST != 0));
    let b = rays(&s, 3000, 11);
    let cpu: Vec<_> = (0..3000)
        .map(|i| {
            let (o, d, tmax) = b.get(i);
            let r = reference::closest(&a, o, d, tmax);
            (r.t as f64, r.instance, r.prim)
        })
        .collect();
    for shape in SHAPES {
        let h = tracer(&a, shape).closest(&b).unwrap();
        let got: Vec<_> = (0..3000).map(|i| kernel_hit(&a, &h, i)).collect();
        agree(
            &format!("{shape:?} kernel vs obvhs on shared models"),
            &got,
            &cpu,
        );
    }
}

/// The counting kernel (benchmarks' traversal statistics): counts are consistent, a packet of
/// eight copies of one ray visits exactly what that ray alone visits with eight times the
/// lanes, and a ray leaving the scene enters nothing.
#[test]
fn counting_kernel_counts_what_it_traverses() {
    let s = scene(FOREST, Path::new("."));
    let a = build(&s).unwrap();
    let tr = Tracer::new(&common::runtime(), &a).unwrap();
    let b = rays(&s, 2000, 5);
    let c = tr.count(&b, false).unwrap();
    assert_eq!(c.get("RT_C_RAYS"), 2000, "padding lanes are not rays");
    assert_eq!(c.packets, 250);
    assert!(c.get("RT_C_INST_ENTERED") <= c.get("RT_C_INST_TESTS"));
    assert!(c.get("RT_C_INST_ENTERED") > 0 && c.get("RT_C_TRIS") > 0);
    for (lanes, nodes) in [
        ("RT_C_TLAS_LANES", "RT_C_TLAS_NODES"),
        ("RT_C_BLAS_LANES", "RT_C_BLAS_NODES"),
    ] {
        assert!(
            c.get(lanes) <= 8 * c.get(nodes),
            "{lanes} above 8 per visit"
        );
        assert!(c.get(nodes) > 0);
    }
    // Packets of eight copies against packets with only lane 0 active.
    let m = 200;
    let (mut copies, mut alone) = (RayBatch::new(8 * m), RayBatch::new(8 * m));
    for p in 0..m {
        let (o, d, t) = b.get(p);
        for l in 0..8 {
            copies.set(8 * p + l, o, d, t);
            alone.set(8 * p + l, o, d, if l == 0 { t } else { 0.0 });
        }
    }
    let (cc, ca) = (
        tr.count(&copies, false).unwrap(),
        tr.count(&alone, false).unwrap(),
    );
    assert_eq!(ca.get("RT_C_RAYS"), m as u64);
    for k in [
        "RT_C_TLAS_NODES",
        "RT_C_INST_TESTS",
        "RT_C_INST_ENTERED",
        "RT_C_BLAS_NODES",
        "RT_C_TRIS",
    ] {
        assert_eq!(
            cc.get(k),
            ca.get(k),
            "{k}: copies visit what one ray visits"
        );
    }
    for k in ["RT_C_TLAS_LANES", "RT_C_BLAS_LANES", "RT_C_RAYS"] {
        assert_eq!(cc.get(k), 8 * ca.get(k), "{k}: eight lanes each");
    }
    // Up and away from above the scene: at most the root, nothing entered (either mode).
    let (_, hi) = s.bounds();
    let mut up = RayBatch::new(8);
    for l in 0..8 {
        let o = hi.as_vec3() + glam::Vec3::new(l as f32, 0.0, 1.0);
        up.set(l, o.into(), Vec3A::Z, 1e4);
    }
    for anyhit in [false, true] {
        let cu = tr.count(&up, anyhit).unwrap();
        assert!(cu.get("RT_C_TLAS_NODES") <= 1, "{cu:?}");
        assert_eq!(
            cu.get("RT_C_INST_ENTERED") + cu.get("RT_C_TRIS"),
            0,
            "{cu:?}"
        );
    }
}
