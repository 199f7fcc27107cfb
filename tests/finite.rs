//! Finite in, finite out: an image or a bake holding NaN or infinity is never written, and a
//! cached bake that holds them (under a valid checksum) is refused when read.

mod common;

use forestcl::bake::file::{write_container, FORMAT_VERSION, MAGIC};
use forestcl::bake::{bake, Bake, BakeInput};
use forestcl::config::{BakeSettings, Layer};
use forestcl::lattice::grid::Dims;
use forestcl::render::layout::{CH_DEPTH, CH_INDIRECT, SHADE_CHANNELS};
use forestcl::render::output::{write_exr, write_png};
use forestcl::render::pixels::Pixels;
use forestcl::solve::TimeStepping;
use forestcl::Error;

#[test]
fn an_image_with_non_finite_pixels_is_not_written_and_the_error_names_the_layer() {
    let dir = tempfile::tempdir().unwrap();
    let mut px = Pixels::new(4, 3);
    // A miss's depth is infinite: that is written (as the largest float).
    for k in 0..12 {
        px.data[k * SHADE_CHANNELS + CH_DEPTH] = f32::INFINITY;
    }
    let ok = dir.path().join("ok.exr");
    write_exr(&ok, &px, &[Layer::Depth, Layer::Indirect]).unwrap();
    px.data[5 * SHADE_CHANNELS + CH_INDIRECT] = f32::NAN;
    px.data[6 * SHADE_CHANNELS + CH_INDIRECT + 1] = f32::INFINITY;
    let bad = dir.path().join("bad.exr");
    match write_exr(&bad, &px, &[Layer::Depth, Layer::Indirect]) {
        Err(Error::NotFinite { path, detail }) => {
            assert_eq!(path, bad);
            assert!(detail.contains("layer indirect: 2 values"), "{detail}");
        }
        other => panic!("expected a non-finite error, got {other:?}"),
    }
    assert!(!bad.exists());
    // Not asked for, the layer is not written, so the image is fine.
    write_exr(&bad, &px, &[]).unwrap();
    // Beauty beyond the half-float range would be written as infinity.
    px.data[0] = 1e6;
    let e = write_exr(&dir.path().join("hot.exr"), &px, &[])
        .unwrap_err()
        .to_string();
    assert!(e.contains("layer beauty: 1 values"), "{e}");
    px.data[0] = f32::NAN;
    assert!(write_png(&dir.path().join("p.png"), &px).is_err());
    assert!(!dir.path().join("p.png").exists());
}

#[test]
fn a_bake_holding_nan_is_neither_written_nor_read() {
    let dir = tempfile::tempdir().unwrap();
    let input = BakeInput::empty(Dims::cube(6).unwrap());
    let s = BakeSettings {
        size: 6,
        ambient: false,
        ..BakeSettings::default()
    };
    let mut b = bake(&input, &s, &mut TimeStepping::new(common::opencl()), |_| {}).unwrap();
    b.payload[7] = f32::NAN;
    let p = dir.path().join("a.bake");
    let e = b.save(&p).unwrap_err().to_string();
    assert!(
        e.contains("1 non-finite values") && e.contains("nothing was written"),
        "{e}"
    );
    assert!(!p.exists());
    // The same bytes under a valid container and checksum: refused on reading.
    let json = serde_json::to_vec(&b.header).unwrap();
    let bytes: &[u8] = bytemuck::cast_slice(&b.payload);
    write_container(&p, MAGIC, FORMAT_VERSION, &json, &[bytes]).unwrap();
    let e = Bake::load(&p)
        .err()
        .expect("a NaN bake must be refused")
        .to_string();
    assert!(e.contains("non-finite") && e.contains("bake again"), "{e}");
}
