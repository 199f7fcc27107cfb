//! The renderer on analytic scenes (a sunlit plane is exactly kd (n.l); a quad's shadow is
//! black without ambient light; rotating instance, sun and camera together changes nothing),
//! tiling independence, the bake cache, and the command line with its EXR and PNG outputs.

mod common;
use common::{forestcl, text};

use std::path::Path;

use forestcl::cl::shape::TraceShape;
use forestcl::config::Config;
use forestcl::render::job::{prepare, tiles, FrameSpec, Prepared};
use forestcl::render::layout::SHADE_CHANNELS;
use forestcl::render::pixels::Pixels;
use forestcl::scene::Scene;

fn load(text: &str, dir: &Path) -> Scene {
    Scene::from_config(Config::parse(text, &dir.join("t.toml")).unwrap(), "t", dir).unwrap()
}

fn prep(text: &str, dir: &Path) -> Prepared {
    prepare(
        &common::runtime(),
        load(text, dir),
        &dir.join("cache"),
        |_, _, _| {},
    )
    .unwrap()
}

fn frame(p: &mut Prepared, w: u32, h: u32, spp: u32, az: f64, el: f64, tile: u32) -> Pixels {
    let spec = FrameSpec {
        width: w,
        height: h,
        spp,
        seed: 1,
        sun_azimuth: az,
        sun_elevation: el,
    };
    p.render(&spec, &tiles(w, h, tile), |_| {}).unwrap().0
}

/// A 10 x 10 m quad at height z (material "slab", Kd 0.5), and a 1 x 1 m one at z2 (if any).
fn quads(dir: &Path, z: f64, z2: Option<f64>) {
    std::fs::write(dir.join("q.mtl"), "newmtl slab\nKd 0.5 0.5 0.5\nKs 0 0 0\n").unwrap();
    let mut obj = format!("mtllib q.mtl\nv -5 -5 {z}\nv 5 -5 {z}\nv 5 5 {z}\nv -5 5 {z}\n");
    if let Some(z2) = z2 {
        obj += &format!("v -0.5 -0.5 {z2}\nv 0.5 -0.5 {z2}\nv 0.5 0.5 {z2}\nv -0.5 0.5 {z2}\n");
    }
    obj += "usemtl slab\nf 1 2 3\nf 1 3 4\n";
    if z2.is_some() {
        obj += "f 5 6 7\nf 5 7 8\n";
    }
    std::fs::write(dir.join("q.obj"), obj).unwrap();
}

const FLAT: &str = "[[model]]\nname = \"q\"\nobj = \"q.obj\"\nup = \"z\"\n[[instance]]\nmodel = \"q\"\n\
    [ground]\nenabled = false\n[lighting]\nambient = 0.0\nindirect = 0.0\n[sun]\ncolour = [1.0, 1.0, 1.0]\n\
    [camera]\nposition = [0.0, 0.0, 20.0]\nlook_at = [0.0, 0.0, 0.0]\nup = [0.0, 1.0, 0.0]\nfov = 20.0\n";

#[test]
fn a_sunlit_plane_is_exactly_kd_n_dot_l() {
    let dir = tempfile::tempdir().unwrap();
    quads(dir.path(), 1.0, None);
    let mut p = prep(FLAT, dir.path());
    for el in [60.0f64, 25.0] {
        let img = frame(&mut p, 40, 30, 1, 30.0, el, 64);
        let want = 0.5 * el.to_radians().sin() as f32;
        for y in 0..30 {
            for x in 0..40 {
                let px = img.pixel(x, y);
                assert_eq!(px[3], 1.0, "pixel ({x}, {y}) misses the plane");
                assert!(
                    (px[0] - want).abs() < 1e-5 && (px[2] - want).abs() < 1e-5,
                    "({x}, {y}): {} vs {want}",
                    px[0]
                );
                // Depth is the distance along the ray: 19 m straight down, more off-axis.
                assert!(px[10] > 18.999 && px[10] < 19.9, "depth {}", px[10]);
            }
        }
    }
    // No bakes were needed: ambient and indirect scales are 0.
    assert!(p.bakes().iter().all(|b| b.is_none()));
    assert!(!dir.path().join("cache").exists());
}

#[test]
fn a_plane_under_an_opaque_quad_is_in_shadow() {
    let dir = tempfile::tempdir().unwrap();
    quads(dir.path(), 1.0, Some(3.0));
    let mut p = prep(FLAT, dir.path());
    // Sun straight up: the shadow of the 1 m quad lies right under it.
    let img = frame(&mut p, 64, 64, 1, 0.0, 90.0, 64);
    // Pixel footprint on the plane at depth 19: about 6.7 / 64 m; the small quad (seen at
    // depth 17) covers the centre. Look at a ring just outside its image.
    let lit = img.pixel(2, 2)[0];
    assert!((lit - 0.5).abs() < 1e-5, "corner {lit}");
    let centre = img.pixel(32, 32);
    assert!(
        (centre[10] - 17.0).abs() < 0.2,
        "centre sees the small quad: depth {}",
        centre[10]
    );
    // Sun from 45 degrees: the shadow moves 2 m away from the sun, where the plane is dark.
    let img = frame(&mut p, 64, 64, 1, 90.0, 45.0, 64);
    // Azimuth 90 = +x: the shadow falls toward -x, centred 2 m from the axis.
    let m_per_px = 2.0 * 19.0 * (10f64.to_radians()).tan() / 64.0;
    let sx = (32.0 - 2.0 / m_per_px) as u32;
    let dark = img.pixel(sx, 32);
    assert!(
        dark[0].abs() < 1e-6 && (dark[10] - 19.0).abs() < 0.2,
        "shadow pixel {:?}",
        &dark[..4]
    );
}

const TREE: &str = "[bake]\nsize = 16\n[[model]]\nname = \"t\"\npreset = \"small\"\n[lighting]\nambient = 0.5\nindirect = 1.0\n";

fn tree(yaw: f64, cam: ([f64; 3], [f64; 3])) -> String {
    format!(
        "{TREE}[[instance]]\nmodel = \"t\"\nposition = [0, 0, 0]\nyaw = {yaw}\n[camera]\nposition = {:?}\nlook_at = {:?}\nfov = 50.0\n",
        cam.0, cam.1
    )
}

#[test]
fn rotating_instance_sun_and_camera_together_changes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let mut a = prep(&tree(0.0, ([2.0, -6.0, 1.5], [0.0, 0.0, 1.0])), dir.path());
    // Yaw +90 (counter-clockwise) turns (x, y) into (-y, x), and compass azimuths by -90.
    let mut b = prep(&tree(90.0, ([6.0, 2.0, 1.5], [0.0, 0.0, 1.0])), dir.path());
    let (ia, ib) = (
        frame(&mut a, 48, 40, 1, 40.0, 35.0, 64),
        frame(&mut b, 48, 40, 1, -50.0, 35.0, 64),
    );
    let mut diffs: Vec<f32> = ia
        .data
        .chunks(SHADE_CHANNELS)
        .zip(ib.data.chunks(SHADE_CHANNELS))
        .map(|(p, q)| (0..3).map(|c| (p[c] - q[c]).abs()).fold(0.0, f32::max))
        .collect();
    let mean = diffs.iter().sum::<f32>() / diffs.len() as f32;
    diffs.sort_by(|x, y| x.partial_cmp(y).unwrap());
    let p99 = diffs[diffs.len() * 99 / 100];
    assert!(
        mean < 2e-3 && p99 < 2e-2,
        "mean {mean}, 99th percentile {p99}"
    );
    // The tree does get indirect light.
    let ind: f32 = ia
        .data
        .chunks(SHADE_CHANNELS)
        .map(|p| p[7] + p[8] + p[9])
        .sum();
    assert!(ind > 0.0);
}

#[test]
fn tiles_do_not_change_the_image_and_bakes_are_cached() {
    let dir = tempfile::tempdir().unwrap();
    let text = tree(20.0, ([2.0, -6.0, 1.5], [0.0, 0.0, 1.0]));
    let mut p = prep(&text, dir.path());
    assert!(p.bakes()[0].as_ref().unwrap().baked);
    let (a, b) = (
        frame(&mut p, 50, 30, 4, 120.0, 30.0, 16),
        frame(&mut p, 50, 30, 4, 120.0, 30.0, 64),
    );
    assert_eq!(a, b);
    assert!(a.data.iter().all(|v| !v.is_nan()));
    // At 1 spp shading writes straight into the tile's pixels, skipping the averaging.
    let (a1, b1) = (
        frame(&mut p, 50, 30, 1, 120.0, 30.0, 16),
        frame(&mut p, 50, 30, 1, 120.0, 30.0, 64),
    );
    assert_eq!(a1, b1);
    assert!(a1.data.chunks(SHADE_CHANNELS).any(|px| px[0] > 0.0));
    let again = prep(&text, dir.path());
    assert!(
        !again.bakes()[0].as_ref().unwrap().baked,
        "second run should load the cached bake"
    );
    // Sun below the horizon: no direct light anywhere.
    let night = frame(&mut p, 50, 30, 1, 120.0, -5.0, 64);
    assert!(night
        .data
        .chunks(SHADE_CHANNELS)
        .all(|px| px[4] == 0.0 && px[5] == 0.0 && px[6] == 0.0));
}

/// A frame's image handed back (`recycle`) is filled by the next frame exactly as a fresh
/// one would be, and what a partial tile list leaves is cleared, not last frame's.
#[test]
fn a_recycled_image_gives_what_a_fresh_one_gives() {
    let dir = tempfile::tempdir().unwrap();
    let mut p = prep(&tree(0.0, ([2.0, -6.0, 1.5], [0.0, 0.0, 1.0])), dir.path());
    let spec = |az: f64| FrameSpec {
        width: 40,
        height: 24,
        spp: 1,
        seed: 1,
        sun_azimuth: az,
        sun_elevation: 35.0,
    };
    let list = tiles(40, 24, 16);
    let fresh = p.render(&spec(200.0), &list, |_| {}).unwrap().0;
    let first = p.render(&spec(90.0), &list, |_| {}).unwrap().0;
    assert_ne!(first, fresh);
    p.recycle(first);
    let again = p.render(&spec(200.0), &list, |_| {}).unwrap().0;
    assert_eq!(again, fresh);
    p.recycle(again);
    let part = p.render(&spec(200.0), &list[..1], |_| {}).unwrap().0;
    let t = list[0];
    for y in 0..24 {
        for x in 0..40 {
            let inside = x >= t.x0 && x < t.x0 + t.w && y >= t.y0 && y < t.y0 + t.h;
            if inside {
                assert_eq!(part.pixel(x, y), fresh.pixel(x, y));
            } else {
                assert!(part.pixel(x, y).iter().all(|&v| v == 0.0), "({x}, {y})");
            }
        }
    }
}

/// Rendering traces sun rays inside the occlusion kernel (rt_sun_occluded); written out by
/// rt_shadow_rays and traced by rt_occluded they must give the same answer for every ray.
#[test]
fn fused_sun_occlusion_equals_shadow_rays_traced_apart() {
    let dir = tempfile::tempdir().unwrap();
    let mut p = prep(&tree(20.0, ([2.0, -6.0, 2.5], [0.0, 0.0, 0.8])), dir.path());
    let shapes = [TraceShape::Packets, TraceShape::Rays];
    for ((spp, az, el), shape) in [(1, 120.0, 30.0), (4, 250.0, 70.0), (1, 10.0, 5.0)]
        .into_iter()
        .flat_map(|c| shapes.map(|s| (c, s)))
    {
        p.set_trace_shape(shape);
        let spec = FrameSpec {
            width: 40,
            height: 24,
            spp,
            seed: 3,
            sun_azimuth: az,
            sun_elevation: el,
        };
        let (fused, apart) = p.sun_occlusion_both(&spec).unwrap();
        assert_eq!(fused, apart, "sun {az}/{el}, {spp} spp, {shape:?}");
        let shadowed = fused.iter().filter(|&&o| o != 0).count();
        assert!(
            shadowed > 0 && shadowed < fused.len(),
            "sun {az}/{el}: {shadowed} of {} shadowed",
            fused.len()
        );
    }
}

/// Camera hits kept from an earlier frame (render::primary) give every sun the image its frame
/// traced anew gives; another sample count traces again.
#[test]
fn kept_camera_hits_relight_exactly_what_tracing_anew_gives() {
    let dir = tempfile::tempdir().unwrap();
    let mut p = prep(&tree(20.0, ([2.0, -6.0, 1.5], [0.0, 0.0, 1.0])), dir.path());
    let spec = |spp: u32, az: f64, el: f64| FrameSpec {
        width: 40,
        height: 24,
        spp,
        seed: 1,
        sun_azimuth: az,
        sun_elevation: el,
    };
    let list = tiles(40, 24, 16);
    let (_, first) = p.render(&spec(1, 120.0, 30.0), &list, |_| {}).unwrap();
    assert_eq!(first.kept, 0, "the first frame traces its camera rays");
    let mut kept = Vec::new();
    for (az, el) in [(200.0, 60.0), (40.0, 15.0), (0.0, -5.0)] {
        let (img, tm) = p.render(&spec(1, az, el), &list, |_| {}).unwrap();
        assert_eq!(tm.kept, 40 * 24, "camera hits kept for sun {az}, {el}");
        kept.push(img);
    }
    let (_, other) = p.render(&spec(4, 200.0, 60.0), &list, |_| {}).unwrap();
    assert_eq!(other.kept, 0, "another sample count traces anew");
    p.set_keep_camera_hits(false);
    for ((az, el), img) in [(200.0, 60.0), (40.0, 15.0), (0.0, -5.0)]
        .into_iter()
        .zip(&kept)
    {
        let (fresh, tm) = p.render(&spec(1, az, el), &list, |_| {}).unwrap();
        assert_eq!(tm.kept, 0);
        assert_eq!(
            &fresh, img,
            "sun {az}, {el}: kept hits and a fresh trace differ"
        );
    }
}

#[test]
fn render_command_writes_exr_layers_and_png() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("s.toml"),
        tree(0.0, ([2.0, -6.0, 1.5], [0.0, 0.0, 1.0])),
    )
    .unwrap();
    let out = forestcl(
        &[
            "render",
            "s.toml",
            "--size",
            "40x30",
            "--spp",
            "4",
            "--sun",
            "100,30",
            "-o",
            "img/f.exr",
            "--layers",
            "depth,normal,indirect",
            "--cache",
            "c",
            "--trace-stats",
        ],
        dir.path(),
    );
    let text = text(&out);
    assert!(out.status.success(), "{text}");
    assert!(
        text.contains("Mrays/s") && text.contains("trace") && text.contains("shade"),
        "{text}"
    );
    // --trace-stats: the counting kernel's line per ray set; one instance, so every packet
    // tests at most one instance box, and the camera rays that see the plant visit its BLAS.
    for kind in ["camera", "shadow"] {
        let line = text
            .lines()
            .find(|l| l.starts_with(&format!("trace stats: {kind} rays: ")))
            .unwrap_or_else(|| panic!("no {kind} stats in {text}"));
        let num = |after: &str| -> f64 {
            let (head, _) = line.split_once(after).expect(after);
            head.split_whitespace().last().unwrap().parse().unwrap()
        };
        assert!(num(" instance boxes") <= 1.0, "{line}");
        assert!(num(" entered") <= num(" instance boxes"), "{line}");
        if kind == "camera" {
            assert!(
                num(" BLAS nodes") > 1.0 && num(" triangle tests") > 0.0,
                "{line}"
            );
        }
    }
    // The summary ends with the peak resident memory, in MB (a render holds at least its
    // program and bakes).
    let peak = text
        .split("peak resident ")
        .nth(1)
        .and_then(|t| t.split(" MB").next())
        .and_then(|v| v.trim().parse::<f64>().ok());
    assert!(peak.is_some_and(|mb| mb > 10.0), "{text}");
    let exr = dir.path().join("img/f.exr");
    let meta = exr::meta::MetaData::read_from_file(&exr, false).unwrap();
    let h = &meta.headers[0];
    assert_eq!(h.compression, exr::compression::Compression::ZIP16);
    assert!(matches!(h.blocks, exr::meta::BlockDescription::ScanLines));
    let names: Vec<String> = h.channels.list.iter().map(|c| c.name.to_string()).collect();
    for want in ["R", "G", "B", "A", "depth.Z", "normal.X", "indirect.R"] {
        assert!(
            names.iter().any(|n| n == want),
            "{want} missing from {names:?}"
        );
    }
    let r = h
        .channels
        .list
        .iter()
        .find(|c| c.name.to_string() == "R")
        .unwrap();
    assert_eq!(r.sample_type, exr::meta::attribute::SampleType::F16);
    let (w, hh, px) = forestcl::render::output::read_exr_rgba(&exr).unwrap();
    assert_eq!((w, hh), (40, 30));
    assert!(
        px.iter().any(|p| p[3] == 1.0) && px.iter().any(|p| p[3] == 0.0),
        "plant and sky both in view"
    );
    assert!(dir.path().join("img/f.png").exists());
    let leftovers: Vec<_> = std::fs::read_dir(dir.path().join("img"))
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(leftovers.len(), 2, "{leftovers:?}");
    // Bad input: a clear error and nothing written.
    let out = forestcl(
        &[
            "render", "s.toml", "--spp", "3", "-o", "bad.exr", "--cache", "c",
        ],
        dir.path(),
    );
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("--spp"));
    assert!(!dir.path().join("bad.exr").exists());
}

/// Stored reference: tests/data/small_tree.exr (64 x 48, 4 spp). Compared by statistics, never
/// byte for byte: mean absolute error and its 99th percentile over RGB. Regenerate after an
/// intended change with FORESTCL_UPDATE_REFS=1.
#[test]
fn small_tree_matches_its_stored_reference_statistically() {
    let dir = tempfile::tempdir().unwrap();
    let mut p = prep(&tree(15.0, ([2.0, -4.5, 1.6], [0.0, 0.0, 1.3])), dir.path());
    let img = frame(&mut p, 64, 48, 4, 210.0, 40.0, 64);
    let reference = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/small_tree.exr");
    if std::env::var_os("FORESTCL_UPDATE_REFS").is_some() {
        forestcl::render::output::write_exr(&reference, &img, &[]).unwrap();
        eprintln!("wrote {}", reference.display());
        return;
    }
    let (w, h, want) = forestcl::render::output::read_exr_rgba(&reference).unwrap();
    assert_eq!((w, h), (64, 48));
    let mut err: Vec<f32> = Vec::new();
    for (k, q) in want.iter().enumerate() {
        let px = &img.data[k * SHADE_CHANNELS..k * SHADE_CHANNELS + 3];
        err.extend((0..3).map(|c| (px[c] - q[c]).abs()));
    }
    let mean = err.iter().sum::<f32>() / err.len() as f32;
    err.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let p99 = err[err.len() * 99 / 100];
    assert!(
        mean < 2e-3 && p99 < 2e-2,
        "against the reference: mean {mean:.2e}, 99th percentile {p99:.2e}"
    );
}

#[test]
fn solves_that_stop_at_the_step_cap_are_reported_not_used_silently() {
    for (solver, says) in [
        (
            "method = \"time-stepping\"\nmax_steps = 4",
            "stopped at the step cap",
        ),
        ("max_passes = 1", "stopped short of its tolerance"),
    ] {
        capped_solves_are_named(solver, says);
    }
}

fn capped_solves_are_named(solver: &str, says: &str) {
    let dir = tempfile::tempdir().unwrap();
    let scene = format!(
        "{}[bake.solver]\n{solver}\n",
        tree(0.0, ([2.0, -6.0, 1.5], [0.0, 0.0, 1.0]))
    );
    std::fs::write(dir.path().join("s.toml"), scene).unwrap();
    for _ in 0..2 {
        // Baked, then loaded from the cache: both times the warning names model, solution,
        // band and residual.
        let o = forestcl(
            &[
                "render", "s.toml", "--size", "16x12", "-o", "f.exr", "--cache", "c",
            ],
            dir.path(),
        );
        let t = text(&o);
        assert!(o.status.success(), "{t}");
        assert!(
            t.contains("warning: t: B_") && t.contains(says) && t.contains("tolerance"),
            "{t}"
        );
    }
}

/// A 10 x 10 m leaf sheet at z = 9.7, sky only over a black ground, seen from above or below
/// (9.5 m away either way), with or without the bake's flux vectors.
fn sheet_indirect(dir: &Path, moments: bool, above: bool) -> f64 {
    std::fs::write(dir.join("l.mtl"), "newmtl leaf\nKd 0.5 0.5 0.5\nKs 0 0 0\n").unwrap();
    std::fs::write(
        dir.join("l.obj"),
        "mtllib l.mtl\nv -5 -5 9.7\nv 5 -5 9.7\nv 5 5 9.7\nv -5 5 9.7\nusemtl leaf\nf 1 2 3\nf 1 3 4\n",
    )
    .unwrap();
    let (z, look) = if above { (19.2, 0.0) } else { (0.2, 19.0) };
    let text = format!(
        "[bake]\nsize = 12\nmoments = {moments}\n[[model]]\nname = \"l\"\nobj = \"l.obj\"\nup = \"z\"\n\
         [[instance]]\nmodel = \"l\"\n[ground]\nalbedo = [0.0, 0.0, 0.0]\n[lighting]\nambient = 1.0\n\
         indirect = 0.0\n[camera]\nposition = [0.0, 0.0, {z}]\nlook_at = [0.0, 0.0, {look}]\n\
         up = [0.0, 1.0, 0.0]\nfov = 20.0\n"
    );
    let mut p = prep(&text, dir);
    let img = frame(&mut p, 24, 24, 1, 30.0, -10.0, 64);
    img.data
        .chunks(SHADE_CHANNELS)
        .map(|px| px[7] as f64)
        .sum::<f64>()
}

#[test]
fn flux_vectors_light_the_sky_side_of_a_leaf_more_than_the_ground_side() {
    let dir = tempfile::tempdir().unwrap();
    // Isotropic reading: both sides get the same light, from above and below alike.
    let (a, b) = (
        sheet_indirect(dir.path(), false, true),
        sheet_indirect(dir.path(), false, false),
    );
    assert!(a > 0.0 && ((a / b) - 1.0).abs() < 0.01, "{a} vs {b}");
    // With the flux: the sky side (kd 0.5 toward a viewer above) outshines the view from
    // below, where the sky side only transmits (kt < kd).
    let (c, d) = (
        sheet_indirect(dir.path(), true, true),
        sheet_indirect(dir.path(), true, false),
    );
    assert!(c / d > 1.1, "from above {c}, from below {d}");
}

/// Ground pixels' indirect light (green) of a frame looking at the small tree from 5 m, low
/// enough to see the ground under its crown, lit by the given (ambient, indirect, sun)
/// scales; and that of the image's bottom corners, ground outside the tree's lattice.
fn ground_seen(dir: &Path, extra: &str, scales: (f64, f64, f64)) -> (Vec<f32>, [f32; 2]) {
    let tree = TREE.replacen("size = 16\n", &format!("size = 16\n{extra}"), 1);
    let text = format!(
        "{tree}[[instance]]\nmodel = \"t\"\n[camera]\nposition = [0.0, -5.0, 0.8]\n\
         look_at = [0.0, 0.0, 0.4]\nfov = 60.0\n"
    );
    let mut p = prep(&text, dir);
    p.set_light_scales(scales.0, scales.1, scales.2);
    let (w, h) = (40, 40);
    let img = frame(&mut p, w, h, 1, 200.0, 60.0, 64);
    let ground: Vec<f32> = img
        .data
        .chunks(SHADE_CHANNELS)
        .filter(|px| px[14] == 0.0 && px[10].is_finite())
        .map(|px| px[8])
        .collect();
    let corner = |x: u32, y: u32| img.pixel(x, y)[8];
    (ground, [corner(0, h - 1), corner(w - 1, h - 1)])
}

#[test]
fn the_ground_under_a_crown_takes_its_sky_and_scattered_sunlight_from_the_bake() {
    let dir = tempfile::tempdir().unwrap();
    // Under the sky alone, the open ground is kd x ambient x sky exactly; under the crown the
    // plant's B_0 takes sky away.
    let open = 0.10 * 0.5 * 0.62;
    let (g, corners) = ground_seen(dir.path(), "", (0.5, 0.0, 0.0));
    for c in corners {
        assert!(
            (c as f64 - open).abs() < 1e-6 * open + 1e-7,
            "corner {c}, open {open}"
        );
    }
    let shaded = g.iter().filter(|&&v| (v as f64) < 0.97 * open).count();
    let darkest = g.iter().fold(f32::INFINITY, |a, &v| a.min(v)) as f64;
    assert!(
        darkest < 0.9 * open,
        "darkest ground {darkest}, open {open}"
    );
    assert!(g
        .iter()
        .all(|&v| v.is_finite() && v >= 0.0 && (v as f64) <= 1.05 * open));
    assert!(
        shaded * 50 > g.len(),
        "{shaded} of {} ground pixels under the crown",
        g.len()
    );
    // Under the sun alone the ground gets the crown's scattered light (the flux it received in
    // the bake, bake::ground), with or without flux vectors: under and beside the crown, and
    // none far from it.
    let d3 = tempfile::tempdir().unwrap();
    let mut corners_seen = Vec::new();
    for (d, extra) in [(dir.path(), ""), (d3.path(), "moments = true\n")] {
        let (g, corners) = ground_seen(d, extra, (0.0, 1.0, 1.0));
        let lit = g.iter().filter(|&&v| v > 0.0).count();
        assert!(g.iter().all(|&v| v.is_finite() && v >= 0.0));
        assert!(
            lit * 50 > g.len(),
            "{extra}: {lit} of {} ground pixels get scattered light",
            g.len()
        );
        corners_seen.push(corners);
    }
    assert_eq!(corners_seen, [[0.0; 2], [0.0; 2]]);
}

/// The GPU shape (one ray per work-item, forced on PoCL) renders the image the CPU shape
/// renders: the same arithmetic per ray, so the same hits and the same shading.
#[test]
fn both_trace_shapes_render_the_same_image() {
    let dir = tempfile::tempdir().unwrap();
    let mut p = prep(&tree(35.0, ([2.0, -5.0, 1.8], [0.0, 0.0, 1.0])), dir.path());
    let mut images = Vec::new();
    for shape in [TraceShape::Packets, TraceShape::Rays] {
        p.set_trace_shape(shape);
        images.push(frame(&mut p, 48, 32, 4, 140.0, 35.0, 16));
    }
    let (a, b) = (&images[0], &images[1]);
    let differ = a
        .data
        .chunks(SHADE_CHANNELS)
        .zip(b.data.chunks(SHADE_CHANNELS))
        .filter(|(x, y)| x != y)
        .count();
    assert!(a.data.iter().any(|&v| v > 0.0));
    assert_eq!(differ, 0, "{differ} pixels differ");
}
