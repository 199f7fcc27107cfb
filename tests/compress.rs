//! Compressed bakes (issue 6): the shading kernel's sampler against its plain-Rust twins; the
//! file round trip and refusal of damaged files; stored blocks cover every triangle; the
//! renderer at threshold 0 equals the uncompressed render, a lossy one stays close; and the
//! memory budget decides what is compressed.

mod common;
use common::{forestcl, text};

use std::path::Path;

use forestcl::bake::{bake, Bake, BakeInput};
use forestcl::compress::blocks::{count, sample_plain};
use forestcl::compress::budget::CompressReason;
use forestcl::compress::{Codec, CompressedBake, Precision};
use forestcl::config::{BakeSettings, Config};
use forestcl::lattice::grid::Dims;
use forestcl::pipeline::compressed::model_blocks;
use forestcl::pipeline::{plain::model_input, BakeData};
use forestcl::render::job::{prepare, tiles, FrameSpec, Prepared};
use forestcl::render::lighting::bake_set;
use forestcl::render::probe::probe_bake;
use forestcl::scene::Scene;
use forestcl::solve::TimeStepping;

fn small_bake() -> Bake {
    bake_with(false)
}

/// The crown at lattice 14, with or without flux moments.
fn bake_with(moments: bool) -> Bake {
    let input = BakeInput::crown(14);
    let s = BakeSettings {
        size: 14,
        moments,
        ..BakeSettings::default()
    };
    bake(&input, &s, &mut TimeStepping::new(common::opencl()), |_| {}).unwrap()
}

fn dims(b: &Bake) -> Dims {
    Dims::new(b.header.dims[0], b.header.dims[1], b.header.dims[2]).unwrap()
}

fn codec(threshold: f32, precision: Precision) -> Codec {
    Codec {
        threshold,
        precision,
    }
}

#[test]
fn the_kernel_sampler_matches_the_rust_reference() {
    let b = bake_with(true);
    let d = dims(&b);
    let all = vec![true; count(d)];
    let codecs = [
        codec(0.0, Precision::F32),
        codec(0.0, Precision::F16),
        codec(0.02, Precision::F16),
        codec(0.05, Precision::F32),
    ];
    let packed: Vec<CompressedBake> = codecs
        .iter()
        .map(|c| CompressedBake::with_blocks(&b, &all, *c).unwrap())
        .collect();
    // Model 0 plain, then one model per codec, all in one set (offsets must not mix up).
    let mut data = vec![BakeData::Plain(Bake {
        header: b.header.clone(),
        payload: b.payload.clone(),
    })];
    data.extend(packed.iter().cloned().map(BakeData::Compressed));
    let set = bake_set(&data.iter().map(Some).collect::<Vec<_>>()).unwrap();
    let mut g = forestcl::random::SplitMix64(7);
    let n = d.as_array();
    // Inside, on block borders, and outside (clamped).
    let mut q: Vec<[f32; 3]> = (0..3000)
        .map(|_| [0, 1, 2].map(|a| (g.uniform() * (n[a] as f64 + 2.0) - 1.0) as f32))
        .collect();
    q.extend([
        [3.0, 6.0, 9.0],
        [0.0, 0.0, 0.0],
        [13.0, 13.0, 13.0],
        [2.9999, 3.0001, 5.5],
    ]);
    // Density fields, and (the device lays each node's flux axes beside its density) the
    // first and last flux fields.
    let fields = b.header.solutions.len() * b.header.solved_bands;
    assert!(b.header.moments, "the test bake should carry flux moments");
    let stored = b.header.payload_floats() / d.nodes();
    for f in [0, 1, 7, fields - 1, fields, fields + 4, stored - 1] {
        let plain = &b.payload[f * d.nodes()..][..d.nodes()];
        let want: Vec<f32> = q.iter().map(|&p| sample_plain(plain, d, p)).collect();
        let got = probe_bake(&common::runtime(), &set, 0, f, &q).unwrap();
        for (i, (a, w)) in got.iter().zip(&want).enumerate() {
            assert!(
                (a - w).abs() <= 1e-5 * (1.0 + w.abs()),
                "plain field {f} at {:?}: {a} vs {w}",
                q[i]
            );
        }
        for (m, c) in packed.iter().enumerate() {
            let got = probe_bake(&common::runtime(), &set, m + 1, f, &q).unwrap();
            for (i, a) in got.iter().enumerate() {
                let r = c.sample(f, q[i]);
                assert!(a.is_finite());
                // Same sums in the same order; only contraction to fma may differ.
                assert!(
                    (a - r).abs() <= 1e-5 * (1.0 + r.abs()),
                    "codec {:?} field {f} at {:?}: kernel {a}, Rust {r}",
                    c.codec,
                    q[i]
                );
                if m == 0 {
                    assert!(
                        (a - want[i]).abs() <= 1e-5 * (1.0 + want[i].abs()),
                        "threshold 0 differs from plain"
                    );
                }
            }
        }
    }
}

#[test]
fn a_compressed_bake_round_trips_and_damaged_or_foreign_files_are_refused() {
    let b = small_bake();
    let all = vec![true; count(dims(&b))];
    let dir = tempfile::tempdir().unwrap();
    for c in [codec(0.02, Precision::F16), codec(1e-3, Precision::F32)] {
        let lossy = CompressedBake::with_blocks(&b, &all, c).unwrap();
        let path = dir.path().join("crown.fclz");
        lossy.save(&path).unwrap();
        assert_eq!(CompressedBake::load(&path).unwrap(), lossy);
    }
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        1,
        "temporary file left behind"
    );
    let bytes = std::fs::read(dir.path().join("crown.fclz")).unwrap();
    let bad = dir.path().join("bad.fclz");
    let mut flipped = bytes.clone();
    let k = flipped.len() - 30;
    flipped[k] ^= 0x10;
    let mut version = bytes.clone();
    version[8] = 7;
    for (what, data, want) in [
        ("truncated", bytes[..bytes.len() - 40].to_vec(), "truncated"),
        ("flipped", flipped, "checksum"),
        ("version", version, "version"),
        ("empty", Vec::new(), "magic"),
    ] {
        std::fs::write(&bad, &data).unwrap();
        let e = CompressedBake::load(&bad).unwrap_err().to_string();
        assert!(e.contains("bad.fclz") && e.contains(want), "{what}: {e}");
    }
    let plain = dir.path().join("plain.bake");
    b.save(&plain).unwrap();
    let e = CompressedBake::load(&plain).unwrap_err().to_string();
    assert!(e.contains("magic"), "{e}");
}

const TREE: &str = "[bake]\nsize = 24\n[[model]]\nname = \"t\"\npreset = \"small\"\n[[instance]]\nmodel = \"t\"\n[lighting]\nambient = 0.5\nindirect = 1.0\n\
    [camera]\nposition = [0.0, -5.0, 1.6]\nlook_at = [0.0, 0.0, 1.3]\nfov = 50.0\n";

fn scene(text: &str, dir: &Path) -> Scene {
    Scene::from_config(Config::parse(text, &dir.join("t.toml")).unwrap(), "t", dir).unwrap()
}

#[test]
fn stored_blocks_cover_every_point_of_every_triangle() {
    let dir = tempfile::tempdir().unwrap();
    let s = scene(TREE, dir.path());
    let m = &s.models[0];
    let input = model_input(m).unwrap();
    let used = model_blocks(m, &input);
    let stored = used.iter().filter(|&&u| u).count();
    assert!(
        stored > 0 && stored < used.len(),
        "{stored} of {} blocks",
        used.len()
    );
    let g = forestcl::compress::blocks::grid(input.dims);
    let mut r = forestcl::random::SplitMix64(3);
    let m2l = input.model_to_lattice;
    for t in 0..m.geometry.mesh.triangles.len() {
        let [a, b, c] = m.geometry.mesh.triangle(t).map(|v| v.as_vec3());
        for _ in 0..4 {
            let (mut u, mut v) = (r.uniform() as f32, r.uniform() as f32);
            if u + v > 1.0 {
                (u, v) = (1.0 - u, 1.0 - v);
            }
            let q = m2l
                .transform_point3(a + u * (b - a) + v * (c - a))
                .to_array();
            use forestcl::compress::blocks::{cell, index, of_node};
            let k = index(of_node(cell(q, input.dims).0), g);
            assert!(
                used[k],
                "triangle {t} samples block {k}, which is not stored"
            );
        }
    }
}

fn render(p: &mut Prepared) -> Vec<f32> {
    let spec = FrameSpec {
        width: 48,
        height: 40,
        spp: 1,
        seed: 1,
        sun_azimuth: 140.0,
        sun_elevation: 40.0,
    };
    let img = p.render(&spec, &tiles(48, 40, 32), |_| {}).unwrap().0;
    img.data
        .chunks(forestcl::render::layout::SHADE_CHANNELS)
        .flat_map(|c| c[..3].to_vec())
        .collect()
}

fn with(extra: &str) -> String {
    format!("{TREE}[compression]\n{extra}\n")
}

#[test]
fn compressed_renders_equal_the_uncompressed_at_threshold_zero_and_stay_close_when_lossy() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let mut plain = prepare(
        &common::runtime(),
        scene(&with("mode = \"off\""), dir.path()),
        &cache,
        |_, _, _| {},
    )
    .unwrap();
    let c = plain.compression().unwrap();
    assert!(c.compressed.is_empty() && !c.decision.used, "{c:?}");
    assert!(
        matches!(c.decision.reason, CompressReason::Off) && c.to_string().starts_with("off"),
        "{c}"
    );
    let want = render(&mut plain);
    let mut exact = prepare(
        &common::runtime(),
        scene(
            &with("mode = \"on\"\nthreshold = 0.0\nprecision = \"f32\""),
            dir.path(),
        ),
        &cache,
        |_, _, _| {},
    )
    .unwrap();
    assert!(matches!(
        exact.bakes()[0].as_ref().unwrap().bake,
        BakeData::Compressed(_)
    ));
    let got = render(&mut exact);
    let max = got
        .iter()
        .zip(&want)
        .fold(0.0f32, |m, (a, b)| m.max((a - b).abs()));
    assert!(max < 1e-5, "threshold 0 differs from uncompressed by {max}");
    let mut lossy = prepare(
        &common::runtime(),
        scene(&with("mode = \"on\""), dir.path()),
        &cache,
        |_, _, _| {},
    )
    .unwrap();
    let BakeData::Compressed(c) = &lossy.bakes()[0].as_ref().unwrap().bake else {
        panic!("not compressed")
    };
    assert!(
        c.bytes() * 3 < c.raw_bytes(),
        "{} of {} bytes",
        c.bytes(),
        c.raw_bytes()
    );
    let got = render(&mut lossy);
    let rmse = (got
        .iter()
        .zip(&want)
        .map(|(a, b)| ((a - b) as f64).powi(2))
        .sum::<f64>()
        / got.len() as f64)
        .sqrt();
    assert!(rmse > 0.0 && rmse < 0.00843, "image RMSE {rmse}");
    // The compressed bake is cached: a second run reads it, not the plain one.
    let again = prepare(
        &common::runtime(),
        scene(&with("mode = \"on\""), dir.path()),
        &cache,
        |_, _, _| {},
    )
    .unwrap();
    let b = again.bakes()[0].as_ref().unwrap();
    assert!(b.path.extension().unwrap() == "fclz" && !b.baked);
}

#[test]
fn the_budget_decides_what_is_compressed() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let is_packed =
        |p: &Prepared| matches!(p.bakes()[0].as_ref().unwrap().bake, BakeData::Compressed(_));
    let roomy = prepare(
        &common::runtime(),
        scene(&with("budget_mb = 64.0"), dir.path()),
        &cache,
        |_, _, _| {},
    )
    .unwrap();
    assert!(!is_packed(&roomy), "{:?}", roomy.compression());
    let tight = prepare(
        &common::runtime(),
        scene(&with("budget_mb = 0.01"), dir.path()),
        &cache,
        |_, _, _| {},
    )
    .unwrap();
    let c = tight.compression().unwrap();
    assert!(is_packed(&tight), "{c}");
    assert!(
        c.compressed.len() == 1 && c.models == 1 && c.decision.used,
        "{c:?}"
    );
    assert!(
        matches!(c.decision.reason, CompressReason::OverBudget { .. }),
        "{c:?}"
    );
    assert!(c.to_string().contains("1 of 1 models"), "{c}");
    let off = prepare(
        &common::runtime(),
        scene(&with("budget_mb = 0.0\nmode = \"off\""), dir.path()),
        &cache,
        |_, _, _| {},
    )
    .unwrap();
    assert!(!is_packed(&off));
    let e = Config::parse(&with("budget = 3"), &dir.path().join("x.toml"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("x.toml") && e.contains("budget"), "{e}");
    let e = Config::parse(&with("threshold = -1.0"), &dir.path().join("x.toml"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("compression.threshold"), "{e}");
}

#[test]
fn compress_report_sweeps_monotonically_and_refuses_bad_thresholds() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("s.toml"), TREE).unwrap();
    let run = |args: &[&str]| forestcl(args, dir.path());
    let o = run(&[
        "compress-report",
        "s.toml",
        "-o",
        "rep",
        "--cache",
        "c",
        "--size",
        "40x32",
        "--repeat",
        "1",
        "--thresholds",
        "0,0.01,0.05,0.2",
    ]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(t.contains("highest ratio at image RMSE"), "{t}");
    let csv = std::fs::read_to_string(dir.path().join("rep/compression.csv")).unwrap();
    let head: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = |name: &str| head.iter().position(|h| *h == name).unwrap();
    let rows: Vec<Vec<String>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    assert_eq!(
        rows.len(),
        5,
        "the exactness row and four thresholds: {csv}"
    );
    let num = |r: &Vec<String>, c: &str| r[col(c)].parse::<f64>().unwrap();
    assert!(num(&rows[0], "image_rmse") < 1e-6, "{csv}");
    // Along the f16 sweep: more threshold, a higher ratio and a larger error.
    for w in rows[1..].windows(2) {
        assert!(num(&w[1], "ratio") >= num(&w[0], "ratio"), "{csv}");
        assert!(
            num(&w[1], "field_rmse") >= num(&w[0], "field_rmse"),
            "{csv}"
        );
    }
    assert!(num(&rows[4], "field_rmse") > num(&rows[1], "field_rmse"));
    for f in [
        "compression.svg",
        "compression-time.svg",
        "frame-0.2-f16.png",
    ] {
        assert!(dir.path().join("rep").join(f).exists(), "{f} missing");
    }
    let svg = std::fs::read_to_string(dir.path().join("rep/compression.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("0.00843"));
    let o = run(&[
        "compress-report",
        "s.toml",
        "-o",
        "bad",
        "--cache",
        "c",
        "--thresholds",
        "0,1.5",
    ]);
    let t = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && t.contains("1.5"), "{t}");
    assert!(
        !dir.path().join("bad").exists(),
        "nothing written for bad input"
    );
}

#[test]
fn bake_fills_the_cache_with_the_compressed_bakes_renders_will_use() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("s.toml"), with("mode = \"on\"")).unwrap();
    let o = forestcl(&["bake", "s.toml", "--cache", "c"], dir.path());
    let t = text(&o);
    assert!(
        o.status.success() && t.contains("compression: 1 of 1 models"),
        "{t}"
    );
    let packed: Vec<_> = std::fs::read_dir(dir.path().join("c"))
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.path().extension().is_some_and(|x| x == "fclz"))
        .collect();
    assert_eq!(packed.len(), 1, "{t}");
    // A render (of a sun the scene's reach holds) now reads the compressed bake and bakes
    // nothing.
    let s = scene(&with("mode = \"on\""), dir.path());
    let sun = vec![(s.config.sun.azimuth, s.config.sun.elevation)];
    let p = forestcl::render::job::prepare_for(
        &common::runtime(),
        s,
        &forestcl::pipeline::Reach::Suns(sun),
        &forestcl::pipeline::Cache::at(dir.path().join("c")),
        &mut forestcl::bake::jobs::LocalRunner::new(&common::runtime()),
        &mut |_, _, _| {},
    )
    .unwrap();
    let b = p.bakes()[0].as_ref().unwrap();
    assert!(!b.baked && b.path == packed[0].path());
}
