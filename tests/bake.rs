//! Bakes: the plan leaves out what is not needed, the file round-trips, and truncated, corrupt
//! or mismatched files are refused.

mod common;

use std::path::Path;

use forestcl::bake::{bake, plan, Bake, BakeInput};
use forestcl::config::BakeSettings;
use forestcl::scene::optics::Band;
use forestcl::solve::{Backend, TimeStepping};

fn small(size: usize) -> (BakeInput, BakeSettings) {
    let input = BakeInput::crown(size);
    let settings = BakeSettings {
        size,
        moments: true,
        ..BakeSettings::default()
    };
    (input, settings)
}

#[test]
fn plan_leaves_out_ambient_and_grey_bands() {
    let (_, mut s) = small(12);
    assert_eq!(plan(&s).solutions, (0..19).collect::<Vec<_>>());
    assert_eq!(plan(&s).bands, 3);
    s.ambient = false;
    assert_eq!(plan(&s).solutions, (1..19).collect::<Vec<_>>());
    let grey = Band {
        name: "grey".into(),
        nm: [400.0, 700.0],
        reflectance: 0.1,
        transmittance: 0.05,
    };
    s.bands = vec![
        grey.clone(),
        Band {
            name: "g2".into(),
            ..grey
        },
    ];
    assert_eq!(plan(&s).bands, 1);
}

#[test]
fn opencl_bake_matches_reference_bake_and_round_trips() {
    let (input, settings) = small(14);
    let cl = bake(
        &input,
        &settings,
        &mut TimeStepping::new(common::opencl()),
        |_| {},
    )
    .unwrap();
    let rf = bake(
        &input,
        &settings,
        &mut TimeStepping::new(Backend::Reference),
        |_| {},
    )
    .unwrap();
    assert!(cl.header.stats.iter().all(|s| s.converged));
    let scale = cl.payload.iter().fold(0.0f32, |m, &v| m.max(v));
    let diff = cl
        .payload
        .iter()
        .zip(&rf.payload)
        .fold(0.0f32, |m, (a, b)| m.max((a - b).abs()));
    // Both stop on the same criterion; the step counts may differ by a check interval.
    assert!(
        diff <= 1e-3 * scale,
        "OpenCL and reference bakes differ by {diff} (max {scale})"
    );
    // Densities first, then the flux vectors (signed).
    let dens = cl.header.solutions.len() * cl.header.solved_bands * cl.header.nodes();
    assert!(cl.header.moments && cl.payload.len() == 4 * dens);
    assert!(cl.payload.iter().all(|v| v.is_finite()));
    assert!(cl.payload[..dens].iter().all(|&v| v >= 0.0));
    // The scattered part of a beam is far below the beam itself inside a leaf-absorbing crown.
    let b6 = cl.field(6, 0).unwrap();
    assert!(b6.iter().any(|&v| v > 0.0) && b6.iter().all(|&v| v < 1.0));

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("crown.bake");
    cl.save(&path).unwrap();
    let back = Bake::load_expecting(&path, &input, &settings).unwrap();
    assert_eq!(back.header, cl.header);
    assert_eq!(back.payload, cl.payload);
    assert!(
        std::fs::read_dir(dir.path()).unwrap().count() == 1,
        "temporary file left behind"
    );

    refuse_damaged(&path);
    let other = BakeSettings {
        ambient: false,
        ..settings.clone()
    };
    let e = Bake::load_expecting(&path, &input, &other)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("does not match"), "{e}");
}

fn refuse_damaged(path: &Path) {
    let bytes = std::fs::read(path).unwrap();
    let dir = path.parent().unwrap();
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        (
            "truncated",
            bytes[..bytes.len() - 100].to_vec(),
            "truncated",
        ),
        ("header cut", bytes[..40].to_vec(), "truncated"),
        (
            "flipped",
            {
                let mut b = bytes.clone();
                let k = b.len() - 50;
                b[k] ^= 0x40;
                b
            },
            "checksum",
        ),
        (
            "magic",
            {
                let mut b = bytes.clone();
                b[0] = b'X';
                b
            },
            "magic",
        ),
        (
            "version",
            {
                let mut b = bytes.clone();
                b[8] = 99;
                b
            },
            "version",
        ),
        (
            "trailing",
            {
                let mut b = bytes.clone();
                b.extend_from_slice(&[0; 4]);
                b
            },
            "trailing",
        ),
    ];
    for (name, data, want) in cases {
        let p = dir.join(format!("{name}.bake"));
        std::fs::write(&p, data).unwrap();
        let e = Bake::load(&p)
            .err()
            .unwrap_or_else(|| panic!("{name}: damaged bake accepted"))
            .to_string();
        assert!(
            e.contains(want) && e.contains(&format!("{name}.bake")),
            "{name}: {e}"
        );
    }
}

#[test]
fn wood_darkens_the_green_band_and_changes_the_key() {
    // Wood (albedo 0.2) in place of leaves (green albedo 0.29) scatters less light.
    let (input, mut settings) = small(12);
    settings.bands.truncate(2); // red, green
    settings.ambient = false;
    let wood = BakeInput {
        wood_share: Some(vec![1.0; input.nu.len()]),
        ..small(12).0
    };
    assert_ne!(
        forestcl::bake::key(&input, &settings),
        forestcl::bake::key(&wood, &settings)
    );
    let run = |i: &BakeInput| {
        bake(
            i,
            &settings,
            &mut TimeStepping::new(common::opencl()),
            |_| {},
        )
        .unwrap()
    };
    let (leaf, bark) = (run(&input), run(&wood));
    let sum = |b: &Bake| {
        b.field(9, 1)
            .unwrap()
            .iter()
            .map(|&v| v as f64)
            .sum::<f64>()
    };
    assert!(bark.header.stats.iter().all(|s| s.converged));
    assert!(
        sum(&bark) < 0.9 * sum(&leaf) && sum(&bark) > 0.0,
        "bark {} vs leaf {}",
        sum(&bark),
        sum(&leaf)
    );
}
