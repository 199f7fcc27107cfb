//! OBJ plant models: materials to leaf or wood, alpha-cut cards, and voxelising real assets
//! from ../shared (skipped with a message where it is absent).

mod common;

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
    common::half_cut_card_png(&dir.path().join("card.png"));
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
    // The 2 x 2 card has area 4, half of it opaque: exactly, by texel-space rasterisation.
    assert!(
        (m.mesh.leaf_area() - 2.0).abs() < 1e-9,
        "opaque leaf area {}",
        m.mesh.leaf_area()
    );
}

/// A card model whose cut-out material is called `mat`, beside a wood material "Trunk".
fn card_model(dir: &Path, mat: &str) -> PathBuf {
    let mut img = image::RgbaImage::new(32, 32);
    for (x, y, p) in img.enumerate_pixels_mut() {
        *p = image::Rgba([
            40,
            120,
            30,
            if (x as i32 - 16).pow(2) + (y as i32 - 16).pow(2) < 200 {
                255
            } else {
                0
            },
        ]);
    }
    img.save(dir.join("twig.png")).unwrap();
    std::fs::write(
        dir.join("m.mtl"),
        format!("newmtl {mat}\nKd 0.8 0.8 0.8\nmap_Kd twig.png\nnewmtl Trunk\nKd 0.3 0.2 0.1\n"),
    )
    .unwrap();
    let obj = format!("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 1 0 1\nv 0 0 1\nv 0 0.1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nusemtl {mat}\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\nusemtl Trunk\nf 1 2 5\n");
    std::fs::write(dir.join("m.obj"), obj).unwrap();
    dir.join("m.obj")
}

#[test]
fn cut_out_cards_are_leaves_whatever_their_name_and_mistakes_are_warned_of() {
    let dir = tempfile::tempdir().unwrap();
    let z = || ObjOptions {
        up: UpAxis::Z,
        ..Default::default()
    };
    // A twig-card generator's name, and a name with no leaf word: both cut-outs, both leaves.
    for name in ["twig", "Material.001"] {
        let m = load_obj(&card_model(dir.path(), name), &z()).unwrap();
        let card = m.materials.iter().find(|i| i.name == name).unwrap();
        assert!(card.leaf && card.alpha_mapped, "{name}: {card:?}");
        assert!(!m.materials.iter().find(|i| i.name == "Trunk").unwrap().leaf);
        assert!(m.warnings("m").is_empty(), "{:?}", m.warnings("m"));
    }
    // Forced to wood, the cut-out is warned of; with no leaves at all, that too.
    let mut o = z();
    o.leaf_override.insert("twig".into(), false);
    let m = load_obj(&card_model(dir.path(), "twig"), &o).unwrap();
    let w = m.warnings("m").join("\n");
    assert!(
        w.contains("no leaf material") && w.contains("cut-out alpha map"),
        "{w}"
    );
    // An override naming a material the model lacks (wrong case) lists the model's.
    let mut o = z();
    o.leaf_override.insert("Twig".into(), true);
    let e = load_obj(&card_model(dir.path(), "twig"), &o)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("\"Twig\"") && e.contains("twig, Trunk"), "{e}");
    // The same from the command line.
    let out = dir.path().join("v");
    let run = |m: &str| {
        std::process::Command::new(env!("CARGO_BIN_EXE_forestcl"))
            .args([
                "voxelize",
                "m.obj",
                "--up",
                "z",
                "--size",
                "12",
                "--out",
                out.to_str().unwrap(),
                "--materials",
                m,
            ])
            .current_dir(dir.path())
            .output()
            .unwrap()
    };
    let o = run("twig=wood");
    let t = String::from_utf8_lossy(&o.stderr);
    assert!(
        o.status.success() && t.contains("warning") && t.contains("cut-out"),
        "{t}"
    );
    let o = run("TWIG=leaf");
    let t = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && t.contains("m.obj") && t.contains("twig, Trunk"),
        "{t}"
    );
    let o = run("twig=bark");
    assert!(
        !o.status.success() && String::from_utf8_lossy(&o.stderr).contains("neither leaf nor wood")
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

#[test]
fn a_z_up_model_loaded_y_up_is_warned_of_with_the_fix() {
    let dir = tempfile::tempdir().unwrap();
    // A tall box, 2 m wide and 6 m high, z-up as many tree generators write it.
    let mut obj = String::from("mtllib m.mtl\nusemtl Leaves\n");
    for z in [0.0, 6.0] {
        for (x, y) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            obj += &format!("v {x} {y} {z}\n");
        }
    }
    obj += "f 1 2 6\nf 1 6 5\nf 2 3 7\nf 2 7 6\nf 3 4 8\nf 3 8 7\nf 4 1 5\nf 4 5 8\n";
    std::fs::write(dir.path().join("m.obj"), obj).unwrap();
    std::fs::write(dir.path().join("m.mtl"), "newmtl Leaves\nKd 0.1 0.4 0.1\n").unwrap();
    let scene = |up: &str| {
        format!("[[model]]\nname = \"box\"\nobj = \"m.obj\"\n{up}\n[[instance]]\nmodel = \"box\"\nposition = [0.0, 0.0, 0.0]\n")
    };
    let check = |toml: String| {
        std::fs::write(dir.path().join("s.toml"), toml).unwrap();
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_forestcl"))
            .args(["scene", "check", "s.toml"])
            .current_dir(dir.path())
            .output()
            .unwrap();
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    let t = check(scene(""));
    assert!(
        t.contains("below the ground") && t.contains("up = \"z\""),
        "{t}"
    );
    let t = check(scene("up = \"z\""));
    assert!(!t.contains("below the ground"), "{t}");
}
