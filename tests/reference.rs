#![allow(clippy::needless_range_loop)]
//! The reference path tracer against exact answers: a diffuse plane under a uniform sky has
//! radiance albedo x sky; a sunlit plane equals the renderer's direct term; a thin
//! bi-Lambertian sheet reflects r and transmits t; the noise falls as 1/sqrt(spp); the image
//! does not depend on tiling or on being resumed; the bounce kernel matches its plain-Rust twin.

mod common;
use common::{forestcl, text};

use std::path::Path;

use forestcl::config::Config;
use forestcl::pathtrace::accum::{Accum, RunKey};
use forestcl::pathtrace::layout::PtParams;
use forestcl::pathtrace::progressive::{run_here, RunPlan};
use forestcl::pathtrace::twin::{bounce, Bounce};
use forestcl::pathtrace::{CameraSampling, PathSettings, PathTracer, RR_DEPTH};
use forestcl::render::camera::{primary_rays, Camera, Tile};
use forestcl::render::job::{frame_lights, prepare, tiles, FrameSpec};
use forestcl::render::layout::{CH_DIRECT, CH_INSTANCE, SHADE_CHANNELS};
use forestcl::render::pixels::Pixels;
use forestcl::scene::Scene;

fn load(text: &str, dir: &Path) -> Scene {
    Scene::from_config(Config::parse(text, &dir.join("t.toml")).unwrap(), "t", dir).unwrap()
}

/// The scene `text` prepared for rendering, baked into a cache under `dir`.
fn prepared(text: &str, dir: &Path) -> forestcl::render::job::Prepared {
    prepare(
        &common::runtime(),
        load(text, dir),
        &dir.join("c"),
        |_, _, _| {},
    )
    .unwrap()
}

/// A 10 x 10 m quad at z = 1 of material `mat` (Kd 0.5, no specular).
fn quad(dir: &Path, mat: &str) {
    std::fs::write(
        dir.join("q.mtl"),
        format!("newmtl {mat}\nKd 0.5 0.5 0.5\nKs 0 0 0\n"),
    )
    .unwrap();
    std::fs::write(
        dir.join("q.obj"),
        format!("mtllib q.mtl\nv -5 -5 1\nv 5 -5 1\nv 5 5 1\nv -5 5 1\nusemtl {mat}\nf 1 2 3\nf 1 3 4\n"),
    )
    .unwrap();
}

const QUAD: &str =
    "[[model]]\nname = \"q\"\nobj = \"q.obj\"\nup = \"z\"\n[[instance]]\nmodel = \"q\"\n";

fn camera(z: f64, look_z: f64) -> String {
    format!("[camera]\nposition = [0.0, 0.0, {z}]\nlook_at = [0.0, 0.0, {look_z}]\nup = [0.0, 1.0, 0.0]\nfov = 20.0\n")
}

fn spec(w: u32, h: u32, el: f64) -> FrameSpec {
    FrameSpec {
        width: w,
        height: h,
        spp: 1,
        seed: 1,
        sun_azimuth: 30.0,
        sun_elevation: el,
    }
}

/// The reference of `scene` at `f`: its sums after `spp` passes in tiles of `tile`.
fn reference(scene: &Scene, f: &FrameSpec, spp: u32, tile: u32, out: &Path) -> Accum {
    reference_plan(scene, f, spp, spp, tile, out, true)
}

fn reference_plan(
    scene: &Scene,
    f: &FrameSpec,
    spp: u32,
    checkpoint: u32,
    tile: u32,
    out: &Path,
    restart: bool,
) -> Accum {
    let accel = forestcl::accel::build(scene).unwrap();
    let s = PathSettings::for_scene(scene, 12, f.seed, CameraSampling::Area);
    let key = RunKey::new(scene, &accel, f, &s);
    let mut pt = PathTracer::new(&common::runtime(), &accel, &frame_lights(scene, f)).unwrap();
    let plan = RunPlan {
        spp,
        checkpoint,
        time_budget: None,
        tile,
        restart,
    };
    run_here(&mut pt, &Camera::for_scene(scene), key, &s, &plan, out).unwrap()
}

fn mean_and_error(a: &Accum, c: usize) -> (f64, f64) {
    let (px, se) = a.image();
    let n = (px.w * px.h) as usize;
    let mean = (0..n)
        .map(|k| px.data[k * SHADE_CHANNELS + c] as f64)
        .sum::<f64>()
        / n as f64;
    let var: f64 = se[c].iter().map(|e| (*e as f64).powi(2)).sum();
    (mean, var.sqrt() / n as f64)
}

/// A folder with the slab quad, the scene text (the quad, no ground, `extra`, seen from 12 m
/// above) and the scene.
fn slab(extra: &str) -> (tempfile::TempDir, String, Scene) {
    let dir = tempfile::tempdir().unwrap();
    quad(dir.path(), "slab");
    let text = format!(
        "{QUAD}[ground]\nenabled = false\n{extra}{}",
        camera(12.0, 0.0)
    );
    let s = load(&text, dir.path());
    (dir, text, s)
}

#[test]
fn a_diffuse_plane_under_a_uniform_sky_has_radiance_albedo_times_sky() {
    let (dir, _, s) = slab("[lighting]\nambient = 1.0\n[sky]\ncolour = [0.6, 0.4, 0.2]\n");
    let a = reference(&s, &spec(24, 16, -10.0), 4, 16, &dir.path().join("r.exr"));
    let (px, se) = a.image();
    for k in 0..(24 * 16) {
        let p = &px.data[k * SHADE_CHANNELS..];
        for (c, sky) in [0.6f32, 0.4, 0.2].iter().enumerate() {
            assert!(
                (p[c] - 0.5 * sky).abs() < 1e-5,
                "pixel {k}: {} vs {}",
                p[c],
                0.5 * sky
            );
            assert!(se[c][k] < 1e-5, "one path per sample is exact here");
        }
        assert_eq!(p[CH_DIRECT], 0.0, "the sun is below the horizon");
    }
}

#[test]
fn a_sunlit_plane_equals_the_render_direct_term() {
    let (dir, text, s) =
        slab("[lighting]\nambient = 0.0\nindirect = 0.0\n[sun]\ncolour = [1.0, 0.9, 0.8]\n");
    let f = spec(24, 16, 40.0);
    let a = reference(&s, &f, 2, 16, &dir.path().join("r.exr"));
    let (refimg, _) = a.image();
    let mut p = prepared(&text, dir.path());
    let rend: Pixels = p.render(&f, &tiles(24, 16, 64), |_| {}).unwrap().0;
    let want = 0.5 * 40f64.to_radians().sin();
    for k in 0..(24 * 16) {
        for c in 0..3 {
            let (r, d, g) = (
                refimg.data[k * SHADE_CHANNELS + CH_DIRECT + c],
                rend.data[k * SHADE_CHANNELS + CH_DIRECT + c],
                refimg.data[k * SHADE_CHANNELS + c],
            );
            assert!(
                (r - d).abs() < 1e-5 && (g - r).abs() < 1e-6,
                "pixel {k}: {r} {d} {g}"
            );
            let sun = [1.0, 0.9, 0.8][c];
            assert!((r as f64 - want * sun).abs() < 1e-5);
        }
    }
}

#[test]
fn a_thin_bilambertian_sheet_reflects_r_and_transmits_t() {
    let dir = tempfile::tempdir().unwrap();
    quad(dir.path(), "leaf");
    // A black ground under the sheet hides the lower sky: from above the sheet shows r L,
    // from below t L.
    let base = format!(
        "{QUAD}[ground]\nenabled = true\nalbedo = [0.0, 0.0, 0.0]\n[lighting]\nambient = 1.0\n[sky]\ncolour = [1.0, 1.0, 1.0]\n"
    );
    let s = load(&format!("{base}{}", camera(12.0, 0.0)), dir.path());
    let accel = forestcl::accel::build(&s).unwrap();
    let m = accel.materials[0];
    assert!(m.flags & forestcl::accel::layout::MAT_LEAF != 0);
    let (r, t) = (m.kd[1] as f64, m.kt[1] as f64);
    assert!(
        r > 0.0 && t > 0.0,
        "the leaf reflects and transmits: {r} {t}"
    );
    for (view, want) in [(camera(12.0, 0.0), r), (camera(0.5, 2.0), t)] {
        let s = load(&format!("{base}{view}"), dir.path());
        let a = reference(&s, &spec(24, 16, -10.0), 32, 16, &dir.path().join("r.exr"));
        let (mean, err) = mean_and_error(&a, 1);
        assert!(
            (mean - want).abs() < 4.0 * err + 1e-6,
            "{mean} vs {want} (standard error {err})"
        );
    }
}

const TREE: &str = "[[model]]\nname = \"t\"\npreset = \"small\"\n[[instance]]\nmodel = \"t\"\n\
    [lighting]\nambient = 0.5\n[camera]\nposition = [0.0, -3.2, 1.3]\nlook_at = [0.0, 0.0, 1.2]\nfov = 40.0\n";

fn plant_error(a: &Accum) -> f64 {
    let (px, se) = a.image();
    let (mut e, mut n) = (0.0, 0);
    for k in 0..(px.w * px.h) as usize {
        if px.data[k * SHADE_CHANNELS + CH_INSTANCE] > 0.0 {
            e += se[1][k] as f64;
            n += 1;
        }
    }
    assert!(n > 50, "the plant is in view");
    e / n as f64
}

#[test]
fn noise_falls_as_one_over_the_root_of_the_samples() {
    let dir = tempfile::tempdir().unwrap();
    let s = load(TREE, dir.path());
    let f = spec(40, 30, 50.0);
    let e16 = plant_error(&reference(&s, &f, 16, 16, &dir.path().join("a.exr")));
    let e64 = plant_error(&reference(&s, &f, 64, 64, &dir.path().join("b.exr")));
    let ratio = e16 / e64;
    assert!(
        (1.7..2.3).contains(&ratio),
        "4x the samples: error / {ratio}"
    );
}

#[test]
fn tiling_and_resuming_do_not_change_the_image() {
    let dir = tempfile::tempdir().unwrap();
    let s = load(TREE, dir.path());
    let f = spec(20, 12, 50.0);
    let whole = reference(&s, &f, 6, 64, &dir.path().join("a.exr"));
    let out = dir.path().join("b.exr");
    // In tiles of 8, 3 passes, then resumed from the state to 6 in batches of 2.
    reference_plan(&s, &f, 3, 3, 8, &out, true);
    let resumed = reference_plan(&s, &f, 6, 2, 8, &out, false);
    assert_eq!(resumed.passes, 6);
    assert_eq!(whole.image().0, resumed.image().0);
    // A state of another run is refused rather than mixed in.
    let other = FrameSpec { seed: 2, ..f };
    let key = RunKey {
        scene: forestcl::bake::Hash64(0),
        width: other.width,
        height: other.height,
        seed: 2,
        max_depth: 12,
        sun_bits: [0, 0],
        camera: CameraSampling::Area,
    };
    let state = forestcl::pathtrace::progressive::state_path(&out);
    assert!(Accum::resume(&state, &key).is_err());
}

#[test]
fn the_bounce_kernel_matches_its_plain_rust_twin() {
    let dir = tempfile::tempdir().unwrap();
    let s = load(TREE, dir.path());
    let f = spec(32, 24, 35.0);
    let accel = forestcl::accel::build(&s).unwrap();
    let frame = frame_lights(&s, &f);
    let mut pt = PathTracer::new(&common::runtime(), &accel, &frame).unwrap();
    let cam = Camera::for_scene(&s);
    let tile = Tile::whole(32, 24);
    let (rays, _) = primary_rays(&cam, tile, 32, 24, 1, 7);
    let n = rays.n;
    let keys: Vec<u32> = (0..n as u32).map(|i| i.wrapping_mul(2654435761)).collect();
    let set = PathSettings {
        max_depth: 12,
        sky_scale: 0.5,
        sun_scale: 1.0,
        seed: 1,
        camera: CameraSampling::Area,
    };
    let mut rays_in = rays.data.clone();
    let mut thr = vec![1.0f32; 3 * n];
    for depth in [0, RR_DEPTH + 1] {
        let got = pt.probe_bounce(&rays_in, &keys, &thr, depth, &set).unwrap();
        let (mut t2, mut acc, mut nee) = (thr.clone(), vec![0.0; 3 * n], vec![0.0; 3 * n]);
        let (mut next, mut shadow, mut first) = (vec![0.0; 7 * n], vec![0.0; 7 * n], vec![-1.0; n]);
        let pp = PtParams {
            sky_scale: set.sky_scale,
            sun_scale: set.sun_scale,
            depth,
            max_depth: set.max_depth,
            rr_depth: RR_DEPTH,
            _pad: [0; 3],
        };
        bounce(
            &accel,
            &frame,
            &pp,
            &mut Bounce {
                n,
                rays: &rays_in,
                hit_f: &got.hit_f,
                hit_u: &got.hit_u,
                keys: &keys,
                thr: &mut t2,
                acc: &mut acc,
                nee: &mut nee,
                next: &mut next,
                shadow: &mut shadow,
                first: &mut first,
            },
        );
        let close = |a: &[f32], b: &[f32], what: &str| {
            let bad = a
                .iter()
                .zip(b)
                .filter(|(x, y)| (*x - *y).abs() > 1e-4 * (1.0 + x.abs().max(y.abs())))
                .count();
            // A path whose roulette or lobe choice sits on a rounding edge may go the other
            // way: at most one in a thousand values.
            assert!(
                bad * 1000 <= a.len(),
                "{what} at depth {depth}: {bad} of {} differ",
                a.len()
            );
        };
        close(&got.thr, &t2, "throughput");
        close(&got.acc, &acc, "radiance");
        close(&got.nee, &nee, "sun estimate");
        close(&got.next, &next, "next rays");
        close(&got.shadow, &shadow, "shadow rays");
        close(&got.first, &first, "first hits");
        let alive = got.next[6 * n..].iter().filter(|&&t| t > 0.0).count();
        assert!(alive > 0 || depth > 0, "some paths go on");
        rays_in = got.next;
        thr = got.thr;
    }
}

#[test]
fn reference_command_writes_layers_and_refuses_bad_values() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("s.toml"), TREE).unwrap();
    let o = forestcl(
        &[
            "reference",
            "s.toml",
            "--spp",
            "4",
            "--size",
            "24x16",
            "--checkpoint",
            "2",
            "-o",
            "r.exr",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", text(&o));
    let img = exr::prelude::read_all_flat_layers_from_file(dir.path().join("r.exr")).unwrap();
    let names: Vec<String> = img.layer_data[0]
        .channel_data
        .list
        .iter()
        .map(|c| c.name.to_string())
        .collect();
    for want in ["direct.R", "indirect.G", "stderr.B", "A"] {
        assert!(
            names.iter().any(|n| n == want),
            "{want} missing from {names:?}"
        );
    }
    assert!(dir.path().join("r.png").exists() && dir.path().join("r.exr.state").exists());
    for bad in [["--spp", "0"], ["--max-depth", "0"], ["--time", "-3"]] {
        let o = forestcl(
            &["reference", "s.toml", bad[0], bad[1], "-o", "bad.exr"],
            dir.path(),
        );
        assert!(
            !o.status.success() && text(&o).contains(bad[0]),
            "{}",
            text(&o)
        );
        assert!(!dir.path().join("bad.exr").exists());
    }
}

#[test]
fn eval_measures_configurations_against_the_reference_and_writes_its_report() {
    use forestcl::report::eval::{evaluate, write, EvalConfig, EvalPlan, Light};
    let dir = tempfile::tempdir().unwrap();
    let text = format!("[bake]\nsize = 12\n{TREE}");
    let s = load(&text, dir.path());
    let grid = vec![
        EvalConfig {
            label: "scene".into(),
            spp: 1,
            ..Default::default()
        },
        EvalConfig {
            label: "lattice 16".into(),
            size: Some(16),
            spp: 1,
            ..Default::default()
        },
    ];
    let plan = EvalPlan {
        width: 32,
        height: 24,
        elevations: vec![30.0, 70.0],
        spp: 4,
        max_depth: 6,
        repeat: 1,
        lights: Light::ALL.to_vec(),
        ground_part: true,
    };
    let steps = forestcl::report::eval::steps(&s, &grid, &plan);
    let out = dir.path().join("eval");
    let mut told = 0;
    let (rows, noise) = evaluate(&common::runtime(), s, &grid, &plan, &out, &mut |_| {
        told += 1
    })
    .unwrap();
    assert_eq!(told, steps, "the progress bar's length is the steps taken");
    // Cases: the sun at 30 and 70, the sky once, the mix at 30 and 70. Rows: two
    // configurations, then the first without the ground and the ground's part.
    assert_eq!(rows.len(), 2 * 5 + 2 * 5);
    assert_eq!(noise.len(), 5);
    for r in rows.iter().filter(|r| !r.split) {
        assert!(
            r.m.plant_pixels() > 20
                && r.m.indirect_ratio().is_finite()
                && r.m.indirect_ratio() > 0.0,
            "{}: {:?}",
            r.config,
            r.m
        );
        assert!(
            r.bake_measured && r.bake_s > 0.0,
            "each configuration bakes from scratch"
        );
        assert!(r.m.ground.pixels > 0, "the ground is in view");
        match r.case.light {
            Light::Sky => assert_eq!(r.m.lit.pixels, 0, "no direct sun under the sky alone"),
            _ => assert!((r.m.direct_ratio() - 1.0).abs() < 1e-3, "{:?}", r.m.direct),
        }
    }
    // Light adds: the mix's indirect light is the sun's plus the sky's, exactly in the render
    // (one bake, scales only) and within the paths' noise in the reference.
    let find = |c: &str, l: Light, el: f64| {
        rows.iter()
            .find(|r| {
                r.config == c && r.case.light == l && (l == Light::Sky || r.case.elevation == el)
            })
            .unwrap()
    };
    for el in [30.0, 70.0] {
        let (sun, sky, mix) = (
            find("scene", Light::Sun, el),
            find("scene", Light::Sky, el),
            find("scene", Light::Mixed, el),
        );
        for c in 0..3 {
            let sum = sun.m.indirect.render[c] + sky.m.indirect.render[c];
            let got = mix.m.indirect.render[c];
            assert!(
                (got - sum).abs() <= 1e-3 * sum,
                "band {c}: {got} against {sum}"
            );
            let sum = sun.m.indirect.reference[c] + sky.m.indirect.reference[c];
            let got = mix.m.indirect.reference[c];
            assert!(
                (got - sum).abs() <= 0.03 * sum,
                "reference band {c}: {got} against {sum}"
            );
        }
        // The ground lights the plant from below: its part of the reference is positive, and
        // without the ground there is no ground in view.
        let part = find("scene (ground part)", Light::Sun, el);
        assert!(
            part.m.indirect.reference.iter().all(|&v| v > 0.0),
            "{:?}",
            part.m.indirect
        );
        assert_eq!(find("scene (no ground)", Light::Sun, el).m.ground.pixels, 0);
    }
    write(&out, "test", &rows, &noise, &plan).unwrap();
    let csv = std::fs::read_to_string(out.join("eval.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 20 + 5, "{csv}");
    let head: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    assert!(
        csv.lines().all(|l| l.split(',').count() == head.len()),
        "{csv}"
    );
    for col in [
        "indirect_r",
        "indirect_b",
        "ground_near_ratio",
        "beauty_rmse_noise_out",
    ] {
        assert!(head.contains(&col), "{col} in {head:?}");
    }
    assert!(std::fs::read_to_string(out.join("eval.svg"))
        .unwrap()
        .contains("Pareto"));
    let md = std::fs::read_to_string(out.join("eval.md")).unwrap();
    for want in [
        "| lattice 16 |",
        "| sun only, elevation 30 |",
        "| sky only |",
        "ground's part",
    ] {
        assert!(md.contains(want), "{want} in\n{md}");
    }
    // A second run finds the references and the bakes cached.
    let s = load(&text, dir.path());
    let t = std::time::Instant::now();
    let (again, _) = evaluate(&common::runtime(), s, &grid, &plan, &out, &mut |_| {}).unwrap();
    assert!(again.iter().all(|r| !r.bake_measured));
    assert_eq!(
        again[0].m, rows[0].m,
        "the same images against the same references"
    );
    assert!(t.elapsed().as_secs_f64() < 30.0);
}

#[test]
fn through_render_camera_samples_the_direct_layer_is_the_render_direct_layer_per_pixel() {
    let dir = tempfile::tempdir().unwrap();
    let text = format!("[bake]\nsize = 12\n{TREE}");
    let s = load(&text, dir.path());
    for rpp in [1, 4] {
        let f = FrameSpec {
            spp: rpp,
            ..spec(32, 24, 40.0)
        };
        let accel = forestcl::accel::build(&s).unwrap();
        let set = PathSettings {
            max_depth: 4,
            sky_scale: 0.5,
            sun_scale: 1.0,
            seed: 3,
            camera: CameraSampling::Render { spp: rpp, seed: 1 },
        };
        let mut pt = PathTracer::new(&common::runtime(), &accel, &frame_lights(&s, &f)).unwrap();
        let cam = Camera::for_scene(&s);
        let tile = Tile::whole(32, 24);
        let smp = pt.trace_pass(&cam, tile, 32, 24, 0, &set).unwrap();
        let mut p = prepared(&text, dir.path());
        let rend = p.render(&f, &tiles(32, 24, 64), |_| {}).unwrap().0;
        let mut lit = 0;
        for k in 0..32 * 24 {
            for c in 0..3 {
                let (a, b) = (
                    smp.direct[k][c],
                    rend.data[k * SHADE_CHANNELS + CH_DIRECT + c],
                );
                assert!(
                    (a - b).abs() <= 1e-5 * (1.0 + b.abs()),
                    "{rpp} rpp, pixel {k}: {a} vs {b}"
                );
                lit += (b > 0.0) as usize;
            }
            assert_eq!(
                smp.first[k].max(0.0),
                rend.data[k * SHADE_CHANNELS + CH_INSTANCE]
            );
        }
        assert!(lit > 100, "the sun lights the scene");
    }
}

#[test]
fn sky_seen_by_some_of_a_pixel_s_camera_samples_is_not_indirect_light() {
    // No light reaches any surface (sun below the horizon, no skylight on surfaces), but
    // the camera sees the sky: every pixel's indirect layer is 0, mixed pixels' beauty is not.
    let dir = tempfile::tempdir().unwrap();
    let s = load(&format!("[bake]\nsize = 12\n{TREE}"), dir.path());
    let accel = forestcl::accel::build(&s).unwrap();
    let f = FrameSpec {
        spp: 4,
        ..spec(32, 24, -10.0)
    };
    let set = PathSettings {
        max_depth: 4,
        sky_scale: 0.0,
        sun_scale: 1.0,
        seed: 3,
        camera: CameraSampling::Render { spp: 4, seed: 1 },
    };
    let mut pt = PathTracer::new(&common::runtime(), &accel, &frame_lights(&s, &f)).unwrap();
    let tile = Tile::whole(32, 24);
    let smp = pt
        .trace_pass(&Camera::for_scene(&s), tile, 32, 24, 0, &set)
        .unwrap();
    let mut mixed = 0;
    for k in 0..32 * 24 {
        assert_eq!(smp.indirect[k], [0.0; 3], "pixel {k}");
        assert!((0.0..=1.0).contains(&smp.coverage[k]));
        if smp.coverage[k] > 0.0 && smp.coverage[k] < 1.0 {
            mixed += 1;
            assert!(smp.beauty[k][0] > 0.0, "pixel {k} sees some sky");
        }
    }
    assert!(mixed > 0, "the tree's outline has pixels of tree and sky");
}
