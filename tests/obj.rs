//! OBJ plant models: materials to leaf or wood, alpha-cut cards, and voxelising real assets
//! from ../shared (skipped with a message where it is absent).

use std::path::{Path, PathBuf};

use forestcl::scene::obj::{load_obj, ObjOptions, UpAxis};
use forestcl::voxels::voxelize::{cell_areas, LatticeFrame};

fn shared_plants() -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/plants");
    if p.is_dir() {
        Some(p)
    } else {
        eprintln!("skipping: ../shared/data/plants is absent");
        None
    }
}

#[test]
fn a_half_transparent_card_counts_half_its_area() {
    let dir = tempfile::tempdir().unwrap();
    let mut img = image::RgbaImage::new(64, 64);
    for (x, _, p) in img.enumerate_pixels_mut() {
        *p = image::Rgba([40, 120, 30, if x < 32 { 0 } else { 255 }]);
    }
    img.save(dir.path().join("card.png")).unwrap();
    std::fs::write(dir.path().join("card.mtl"), "newmtl Leaves\nKd 0.2 0.5 0.1\nmap_Kd card.png\nmap_d card.png\nnewmtl Bark\nKd 0.3 0.2 0.1\n").unwrap();
    let obj = "mtllib card.mtl\nv 0 0 0\nv 2 0 0\nv 2 2 0\nv 0 2 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nusemtl Leaves\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\nusemtl Bark\nf 1/1 2/2 4/4\n";
    std::fs::write(dir.path().join("card.obj"), obj).unwrap();
    let m = load_obj(
        &dir.path().join("card.obj"),
        &ObjOptions {
            up: UpAxis::Z,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(m.mesh.triangles.len(), 3);
    let leaf = m.materials.iter().find(|i| i.name == "Leaves").unwrap();
    assert!(leaf.leaf && leaf.alpha_texture.is_some());
    assert!(!m.materials.iter().find(|i| i.name == "Bark").unwrap().leaf);
    // The 2 x 2 card has area 4, half of it opaque; 136 samples per triangle.
    assert!(
        (m.mesh.leaf_area() - 2.0).abs() < 0.03,
        "opaque leaf area {}",
        m.mesh.leaf_area()
    );
}

#[test]
fn bad_obj_files_name_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("broken.obj");
    std::fs::write(&p, "v 0 0 0\nf 1 2 3\n").unwrap();
    let e = load_obj(&p, &ObjOptions::default())
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("broken.obj"), "{e}");
    let e = load_obj(&dir.path().join("missing.obj"), &ObjOptions::default())
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("missing.obj"), "{e}");
}

#[test]
fn shared_plant_models_load_and_voxelise_without_losing_leaf_area() {
    let Some(dir) = shared_plants() else { return };
    // (file, up axis, wood triangles, leaf triangles) from shared/README.md.
    let models = [
        ("quaternius_cc0/Birch_1.obj", UpAxis::Y, 1210, 1104),
        ("quaternius_cc0/Tree_1.obj", UpAxis::Y, 444, 360),
        ("quaternius_cc0/Pine_1.obj", UpAxis::Y, 148, 516),
        ("eztree_mit/eztree_oak_medium.obj", UpAxis::Y, 3166, 10640),
        ("eztree_mit/eztree_aspen_medium.obj", UpAxis::Y, 5088, 2112),
        (
            "sapling_aspen/sapling_quaking_aspen.obj",
            UpAxis::Z,
            5056,
            1764,
        ),
    ];
    for (file, up, wood, leaf) in models {
        let m = load_obj(
            &dir.join(file),
            &ObjOptions {
                up,
                ..Default::default()
            },
        )
        .unwrap();
        let n_leaf = m.mesh.leaf.iter().filter(|&&l| l).count();
        assert_eq!(
            (m.mesh.triangles.len() - n_leaf, n_leaf),
            (wood, leaf),
            "{file}: wood/leaf triangles"
        );
        let area = m.mesh.leaf_area();
        assert!(area > 0.0, "{file}: no opaque leaf area");
        let (lo, hi) = m.mesh.bounds().unwrap();
        assert!(
            hi.z - lo.z >= (hi.x - lo.x).min(hi.y - lo.y),
            "{file}: not upright after the up-axis change"
        );
        let frame = LatticeFrame::fit((lo, hi), 64, 1).unwrap();
        let cells = cell_areas(&m.mesh, &frame);
        let total: f64 = cells.leaf.iter().sum();
        assert!(
            (total / area - 1.0).abs() < 1e-4,
            "{file}: clipped {total} of {area}"
        );
    }
}

#[test]
fn alpha_cut_cards_in_shared_models_are_partly_opaque() {
    let Some(dir) = shared_plants() else { return };
    for file in [
        "quaternius_cc0/Birch_1.obj",
        "eztree_mit/eztree_oak_medium.obj",
    ] {
        let m = load_obj(&dir.join(file), &ObjOptions::default()).unwrap();
        let leaf: Vec<f64> = (0..m.mesh.triangles.len())
            .filter(|&t| m.mesh.leaf[t])
            .map(|t| m.mesh.opacity[t])
            .collect();
        let mean = leaf.iter().sum::<f64>() / leaf.len() as f64;
        eprintln!("{file}: mean opaque fraction of leaf triangles {mean:.3}");
        assert!(
            mean > 0.05 && mean < 0.95,
            "{file}: mean opaque fraction {mean}"
        );
    }
}

#[test]
fn voxelize_command_writes_density_and_optics() {
    let Some(dir) = shared_plants() else { return };
    let out = tempfile::tempdir().unwrap();
    let run = |model: &Path, dest: &Path| {
        std::process::Command::new(env!("CARGO_BIN_EXE_forestcl"))
            .args([
                "voxelize",
                model.to_str().unwrap(),
                "--size",
                "40",
                "--up",
                "z",
                "--out",
                dest.to_str().unwrap(),
            ])
            .output()
            .unwrap()
    };
    let o = run(
        &dir.join("sapling_aspen/sapling_quaking_aspen.obj"),
        &out.path().join("v"),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (shape, nu) = forestcl::io::npy::read_f32(&out.path().join("v/nu.npy")).unwrap();
    assert_eq!(shape.iter().max(), Some(&40));
    assert!(nu.iter().all(|v| (0.0..=1.0).contains(v)) && nu.iter().any(|&v| v > 0.0));
    for band in ["red", "green", "blue"] {
        for f in ["sigma_s", "sigma_a", "g"] {
            assert!(out.path().join(format!("v/{f}_{band}.npy")).exists());
        }
    }
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.path().join("v/voxels.json")).unwrap()).unwrap();
    let (a, b) = (
        json["leaf_area_m2"].as_f64().unwrap(),
        json["clipped_leaf_area_m2"].as_f64().unwrap(),
    );
    assert!((a - b).abs() <= 1e-6 * a);
    let o = run(&out.path().join("nope.obj"), &out.path().join("w"));
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("nope.obj"));
    assert!(!out.path().join("w").exists(), "a failed run wrote output");
}

#[test]
fn palette_png_with_transparency_cuts_the_card() {
    // An indexed PNG: entry 0 transparent (tRNS), entry 1 opaque; the left quarter is index 0.
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (64u32, 64u32);
    let file = std::fs::File::create(dir.path().join("pal.png")).unwrap();
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), w, h);
    enc.set_color(png::ColorType::Indexed);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_palette(vec![0u8, 0, 0, 40, 140, 30]);
    enc.set_trns(vec![0u8, 255]);
    let mut wr = enc.write_header().unwrap();
    let data: Vec<u8> = (0..w * h).map(|i| u8::from(i % w >= w / 4)).collect();
    wr.write_image_data(&data).unwrap();
    wr.finish().unwrap();
    std::fs::write(
        dir.path().join("pal.mtl"),
        "newmtl leaf\nKd 1 1 1\nmap_Kd pal.png\n",
    )
    .unwrap();
    std::fs::write(
        dir.path().join("pal.obj"),
        "mtllib pal.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nusemtl leaf\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n",
    )
    .unwrap();
    let m = load_obj(
        &dir.path().join("pal.obj"),
        &ObjOptions {
            up: UpAxis::Z,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(
        m.materials[0].alpha_texture.is_some(),
        "palette alpha not seen"
    );
    assert!(
        (m.mesh.leaf_area() - 0.75).abs() < 0.03,
        "opaque area {}",
        m.mesh.leaf_area()
    );
}

#[test]
fn opaque_fraction_of_real_twig_cards_matches_dense_sampling() {
    use forestcl::scene::coverage::OpaqueMask;
    let Some(dir) = shared_plants() else { return };
    for file in [
        "quaternius_cc0/Birch_1.obj",
        "quaternius_cc0/Pine_1.obj",
        "eztree_mit/eztree_oak_medium.obj",
    ] {
        let m = load_obj(&dir.join(file), &ObjOptions::default()).unwrap();
        let (mut exact, mut dense, mut coarse) = (0.0, 0.0, 0.0);
        let mut masks = std::collections::HashMap::new();
        let leaf: Vec<usize> = (0..m.mesh.triangles.len())
            .filter(|&t| {
                m.mesh.leaf[t] && m.materials[m.material[t] as usize].alpha_texture.is_some()
            })
            .collect();
        // Every k-th card triangle, up to 300 of them, weighted by area as the bake weights them.
        for &t in leaf.iter().step_by((leaf.len() / 300).max(1)) {
            let mat = &m.materials[m.material[t] as usize];
            let path = mat.alpha_texture.clone().unwrap();
            let mask = masks
                .entry(path.clone())
                .or_insert_with(|| OpaqueMask::load(&path).unwrap());
            let uv = m.mesh.triangles[t].map(|i| {
                let p = m.uvs[i as usize];
                [p[0] as f64, p[1] as f64]
            });
            let a = forestcl::voxels::clip::polygon_area(&m.mesh.triangle(t));
            exact += a * m.mesh.opacity[t];
            dense += a * mask.coverage_sampled(uv, 400);
            coarse += a * mask.coverage_sampled(uv, 16);
        }
        let (err, before) = (exact / dense - 1.0, coarse / dense - 1.0);
        eprintln!(
            "{file}: {} card triangles, opaque area exact/dense {:+.3} % (the former 136-point pattern: {:+.3} %)",
            leaf.len(),
            100.0 * err,
            100.0 * before
        );
        assert!(err.abs() < 0.005, "{file}: {:.3} %", 100.0 * err);
    }
}
