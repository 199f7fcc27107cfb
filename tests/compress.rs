//! Compressed bakes (groundwork of issue 6): a bake compresses, round-trips through its file
//! exactly, samples like the uncompressed field at threshold 0, and damaged or foreign files
//! are refused with messages naming the file.

use forestcl::bake::{bake, BakeInput};
use forestcl::compress::field::sample_plain;
use forestcl::compress::file::CompressedBake;
use forestcl::config::BakeSettings;
use forestcl::lattice::grid::Dims;
use forestcl::solve::{Backend, TimeStepping};
use forestcl::voxels::builtin::builtin_crown;

fn small_bake() -> forestcl::bake::Bake {
    let (dims, nu) = builtin_crown(14);
    let input = BakeInput {
        model: "builtin:crown".into(),
        dims,
        nu,
        wood_share: None,
        model_to_lattice: glam::Mat4::IDENTITY,
    };
    let s = BakeSettings {
        size: 14,
        ..BakeSettings::default()
    };
    bake(&input, &s, &mut TimeStepping::new(Backend::OpenCl), |_| {}).unwrap()
}

#[test]
fn a_compressed_bake_round_trips_and_samples_like_the_original() {
    let b = small_bake();
    let d = Dims::new(b.header.dims[0], b.header.dims[1], b.header.dims[2]).unwrap();
    let exact = CompressedBake::new(&b, 0.0).unwrap();
    let n = d.nodes();
    for (k, f) in exact.fields.iter().enumerate().step_by(7) {
        let plain = &b.payload[k * n..(k + 1) * n];
        for q in [[3.3, 4.7, 5.1], [0.0, 0.0, 0.0], [12.9, 6.0, 8.5]] {
            assert!((f.sample(q) - sample_plain(plain, d, q)).abs() < 1e-5);
        }
    }
    let max = b.payload.iter().cloned().fold(0.0f32, f32::max);
    let lossy = CompressedBake::new(&b, 1e-2 * max).unwrap();
    assert!(lossy.bytes() < exact.bytes());
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("crown.fclz");
    lossy.save(&path).unwrap();
    assert_eq!(CompressedBake::load(&path).unwrap(), lossy);
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        1,
        "temporary file left behind"
    );
}

#[test]
fn damaged_and_foreign_files_are_refused() {
    let b = small_bake();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("c.fclz");
    CompressedBake::new(&b, 1e-4).unwrap().save(&path).unwrap();
    let bytes = std::fs::read(&path).unwrap();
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
    ] {
        std::fs::write(&bad, &data).unwrap();
        let e = CompressedBake::load(&bad).unwrap_err().to_string();
        assert!(e.contains("bad.fclz") && e.contains(want), "{what}: {e}");
    }
    // A plain bake is not a compressed one.
    let plain = dir.path().join("plain.bake");
    b.save(&plain).unwrap();
    let e = CompressedBake::load(&plain).unwrap_err().to_string();
    assert!(e.contains("magic"), "{e}");
}
