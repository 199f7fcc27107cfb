//! Scene files: parsing with positioned errors, references and ranges, instance transforms,
//! stem-map and Poisson forests, the built-in default, and `forestcl scene check`.

use std::path::Path;

use forestcl::config::Config;
use forestcl::report::scene_check::summarize;
use forestcl::scene::Scene;
use glam::DVec3;

fn write(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

const SMALL: &str = "[[model]]\nname = \"tree\"\npreset = \"small\"\n";

#[test]
fn unknown_keys_and_bad_references_name_file_line_and_value() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(
        dir.path(),
        "typo.toml",
        &format!("{SMALL}[[instance]]\nmodel = \"tree\"\npostion = [1, 2, 0]\n"),
    );
    let e = Scene::load(&p).err().unwrap().to_string();
    assert!(
        e.contains("typo.toml") && e.contains("line 6") && e.contains("postion"),
        "{e}"
    );
    let p = write(
        dir.path(),
        "ref.toml",
        &format!("{SMALL}[[instance]]\nmodel = \"oak\"\n"),
    );
    let e = Scene::load(&p).err().unwrap().to_string();
    assert!(
        e.contains("ref.toml")
            && e.contains("instance[0].model")
            && e.contains("\"oak\"")
            && e.contains("tree"),
        "{e}"
    );
    for (bad, what) in [
        ("[sun]\nelevation = 95.0\n", "sun.elevation"),
        ("[output]\nspp = 3\n", "output.spp"),
        ("[ground]\nalbedo = [0.1, 1.5, 0.1]\n", "ground.albedo"),
        (
            "[camera]\nposition = [0, 0, 5]\nlook_at = [0, 0, 1]\n",
            "camera",
        ),
        ("[bake]\nambient = false\n", "lighting.ambient"),
    ] {
        let p = write(
            dir.path(),
            "range.toml",
            &format!("{SMALL}[[instance]]\nmodel = \"tree\"\n{bad}"),
        );
        let e = Scene::load(&p).err().unwrap().to_string();
        assert!(e.contains("range.toml") && e.contains(what), "{what}: {e}");
    }
    let p = write(dir.path(), "empty.toml", SMALL);
    assert!(Scene::load(&p)
        .err()
        .unwrap()
        .to_string()
        .contains("instances = 0"));
    let p = write(dir.path(), "both.toml", "[[model]]\nname = \"t\"\npreset = \"small\"\nobj = \"t.obj\"\n[[instance]]\nmodel = \"t\"\n");
    assert!(Scene::load(&p)
        .err()
        .unwrap()
        .to_string()
        .contains("exactly one"));
}

#[test]
fn instance_transforms_rotate_translate_and_scale() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(
        dir.path(),
        "t.toml",
        &format!("{SMALL}[[instance]]\nmodel = \"tree\"\nposition = [10, -2, 0]\nyaw = 90\nscale = 2\n[[instance]]\nmodel = \"tree\"\nrotation = {{ axis = [1, 0, 0], angle = 90 }}\n"),
    );
    let s = Scene::load(&p).unwrap();
    let m = s.instances[0].to_world();
    // Yaw 90 takes +x to +y; scale 2; then the translation.
    let w = m.transform_point3(DVec3::new(1.0, 0.0, 1.0));
    assert!((w - DVec3::new(10.0, 0.0, 2.0)).length() < 1e-12, "{w}");
    let r = s.instances[1].to_world().transform_vector3(DVec3::Z);
    assert!((r - DVec3::new(0.0, -1.0, 0.0)).length() < 1e-12, "{r}");
    let (lo, hi) = s.instance_bounds(&s.instances[0]);
    let (mlo, mhi) = s.models[0].bounds;
    assert!(((hi.z - lo.z) - 2.0 * (mhi.z - mlo.z)).abs() < 1e-9);
}

#[test]
fn stem_map_forest_maps_species_and_scales_by_height() {
    let dir = tempfile::tempdir().unwrap();
    write(
        dir.path(),
        "stems.csv",
        "x,y,species,height\n0,0,PINE,6\n5,1,BIRCH,3\n9,9,OTHER,2\n",
    );
    let p = write(
        dir.path(),
        "f.toml",
        "[[model]]\nname = \"a\"\npreset = \"small\"\n[[model]]\nname = \"b\"\npreset = \"sapling\"\n\
         [[forest]]\nmodels = [\"a\"]\noffset = [100, 0]\nstem_map = { file = \"stems.csv\", species = { PINE = \"b\", BIRCH = \"a\" } }\n",
    );
    let s = Scene::load(&p).unwrap();
    assert_eq!(s.instances.len(), 3);
    assert_eq!(
        s.instances.iter().map(|i| i.model).collect::<Vec<_>>(),
        vec![1, 0, 0]
    );
    assert_eq!(s.instances[1].position, DVec3::new(105.0, 1.0, 0.0));
    for (i, h) in s.instances.iter().zip([6.0, 3.0, 2.0]) {
        let (lo, hi) = s.instance_bounds(i);
        // Yaw changes the x-y extent only.
        assert!(
            ((hi.z - lo.z) - h).abs() < 1e-9,
            "{}: height {}",
            i.origin,
            hi.z - lo.z
        );
    }
    assert!(s.instances[2].origin.contains("stems.csv line 4"));
    // A missing height column entry is an error naming the line.
    write(
        dir.path(),
        "stems.csv",
        "x,y,species,height\n0,0,PINE,6\n1,1,PINE,\n",
    );
    let e = Scene::load(&p).err().unwrap().to_string();
    assert!(e.contains("stems.csv") && e.contains("line 3"), "{e}");
}

#[test]
fn stem_maps_in_other_units_and_species_columns_are_read_as_meant() {
    let dir = tempfile::tempdir().unwrap();
    // A unit-square map of a 50 m plot, its species in a column named TAXON.
    let csv: String = (0..40)
        .map(|k| {
            format!(
                "{},{},{}\n",
                (k % 8) as f64 / 8.0,
                (k / 8) as f64 / 5.0,
                if k % 2 == 0 { "PA" } else { "BP" }
            )
        })
        .collect();
    write(dir.path(), "stems.csv", &format!("x,y,TAXON\n{csv}"));
    let scene = |extra: &str| {
        write(
            dir.path(),
            "f.toml",
            &format!(
                "[[model]]\nname = \"a\"\npreset = \"small\"\n[[model]]\nname = \"b\"\npreset = \"sapling\"\n\
                 [[forest]]\nmodels = [\"a\"]\n[forest.stem_map]\nfile = \"stems.csv\"\nspecies = {{ PA = \"b\", BP = \"a\", QR = \"a\" }}\n{extra}\n"
            ),
        )
    };
    // The species table without a known species column is refused, naming the columns.
    let e = Scene::load(&scene("")).err().unwrap().to_string();
    assert!(e.contains("stems.csv") && e.contains("TAXON"), "{e}");
    // Read as metres, the plot is 0.9 m across: warned of.
    let s = Scene::load(&scene("species_column = \"TAXON\"")).unwrap();
    let w = summarize(&s).unwrap().warnings.join("\n");
    assert!(w.contains("are its coordinates in metres"), "{w}");
    assert!(w.contains("\"QR\" is never used"), "{w}");
    assert_eq!(s.instances.iter().filter(|i| i.model == 1).count(), 20);
    // Scaled to 50 m and offset, no size warning.
    let s = Scene::load(&scene(
        "species_column = \"TAXON\"\nscale = 50.0\noffset = [10.0, -5.0]",
    ))
    .unwrap();
    assert_eq!(
        s.instances[1].position,
        DVec3::new(10.0 + 50.0 / 8.0, -5.0, 0.0)
    );
    let w = summarize(&s).unwrap().warnings.join("\n");
    assert!(!w.contains("in metres"), "{w}");
    // Feet.
    let s = Scene::load(&scene(
        "species_column = \"TAXON\"\nunits = \"ft\"\nscale = 2.0",
    ))
    .err()
    .unwrap()
    .to_string();
    assert!(s.contains("units or scale"), "{s}");
    let s = Scene::load(&scene("species_column = \"TAXON\"\nunits = \"ft\"")).unwrap();
    assert!((s.instances[1].position.x - 0.3048 / 8.0).abs() < 1e-12);
}

#[test]
fn poisson_forests_are_seeded_and_spaced() {
    let text = |seed: u64| {
        format!("{SMALL}[[forest]]\nmodels = [\"tree\"]\nseed = {seed}\npoisson = {{ area = [[0, 0], [30, 30]], min_distance = 4 }}\n")
    };
    let load = |seed| {
        Scene::from_config(
            Config::parse(&text(seed), Path::new("p.toml")).unwrap(),
            "p",
            Path::new("."),
        )
        .unwrap()
    };
    let (a, b, c) = (load(3), load(3), load(4));
    assert_eq!(a.instances, b.instances);
    assert_ne!(a.instances, c.instances);
    assert!(a.instances.len() > 20, "{} stems", a.instances.len());
    for (k, i) in a.instances.iter().enumerate() {
        assert!((0.8..=1.2).contains(&i.scale));
        for j in &a.instances[k + 1..] {
            assert!((i.position - j.position).length() >= 4.0);
        }
    }
}

#[test]
fn builtin_and_example_scenes_load_and_summarise() {
    let s = Scene::builtin().unwrap();
    let sum = summarize(&s).unwrap();
    assert!(
        sum.instances > 10 && sum.models.len() == 4,
        "{} instances",
        sum.instances
    );
    assert!(sum.warnings.is_empty(), "{:?}", sum.warnings);
    let expect: u64 = s
        .instances
        .iter()
        .map(|i| s.models[i.model].geometry.mesh.triangles.len() as u64)
        .sum();
    assert_eq!(sum.instanced_triangles, expect);
    let scenes = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    for name in ["canopy.toml", "single.toml", "default.toml"] {
        let s = Scene::load(&scenes.join(name)).unwrap();
        assert!(summarize(&s).unwrap().warnings.is_empty(), "{name}");
    }
    // The benchmark canopy (>= 100 M instanced triangles from at most ten models), the
    // 2,251-tree plot and the 1 km2 landscape.
    for (name, trees, at_least) in [
        ("canopy100m.toml", 410, 100e6),
        ("plot2251.toml", 2251, 500e6),
        ("landscape100k.toml", 100_337, 10e9),
    ] {
        let s = Scene::load(&scenes.join(name)).unwrap();
        let sum = summarize(&s).unwrap();
        assert_eq!(sum.instances, trees, "{name}");
        assert!(s.models.len() <= 10, "{name}");
        assert!(
            sum.instanced_triangles as f64 >= at_least,
            "{name}: {}",
            sum.instanced_triangles
        );
    }
    // The catalpa's bake: 19 solutions x 3 bands x nodes x 4 bytes.
    let m = &sum.models[0];
    let nodes = (m.lattice[0] * m.lattice[1] * m.lattice[2]) as u64;
    assert_eq!(m.bake_bytes, 19 * 3 * nodes * 4);
}

#[test]
fn stem_map_example_from_shared_data() {
    let scenes = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    if !scenes
        .join("../../shared/data/layouts/finpines.csv")
        .exists()
    {
        eprintln!("skipping: ../shared/data/layouts is absent");
        return;
    }
    let s = Scene::load(&scenes.join("finpines.toml")).unwrap();
    assert_eq!(s.instances.len(), 126);
    let (lo, hi) = s.bounds();
    assert!(
        hi.z > 5.0 && hi.z < 6.0 && lo.z >= -1e-9,
        "tallest stem 5.4 m: {hi}"
    );
}

#[test]
fn scene_check_command_reports_and_fails_cleanly() {
    let bin = env!("CARGO_BIN_EXE_forestcl");
    let out = std::process::Command::new(bin)
        .args(["scene", "check"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("catalpa")
            && text.contains("instanced triangles")
            && text.contains("bake MB"),
        "{text}"
    );
    let dir = tempfile::tempdir().unwrap();
    let p = write(
        dir.path(),
        "bad.toml",
        "[[model]]\nname = \"t\"\npreset = \"oak\"\n[[instance]]\nmodel = \"t\"\n",
    );
    let out = std::process::Command::new(bin)
        .args(["scene", "check"])
        .arg(&p)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("oak") && err.contains("catalpa"), "{err}");
    let out = std::process::Command::new(bin)
        .args(["scene", "check", "--json"])
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["instances"].as_u64().unwrap() > 10);
}

#[test]
fn leaf_optics_per_model_and_per_material() {
    let dir = tempfile::tempdir().unwrap();
    // Two leaf materials of equal opaque area (two unit squares) and one bark triangle.
    std::fs::write(
        dir.path().join("two.mtl"),
        "newmtl leafA\nKd 0.1 0.5 0.1\nnewmtl leafB\nKd 0.1 0.5 0.1\nnewmtl bark\nKd 0.2 0.2 0.2\n",
    )
    .unwrap();
    std::fs::write(
        dir.path().join("two.obj"),
        "mtllib two.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n\
         usemtl leafA\nf 1 2 3\nf 1 3 4\nusemtl leafB\nf 5 6 7\nf 5 7 8\nusemtl bark\nf 1 2 6\n",
    )
    .unwrap();
    let scene = |extra: &str| {
        write(dir.path(), "o.toml", &format!("[[model]]\nname = \"m\"\nobj = \"two.obj\"\nup = \"z\"\n{extra}\n[[instance]]\nmodel = \"m\"\n"));
        Scene::load(&dir.path().join("o.toml"))
    };
    let green = |s: &Scene| {
        s.models[0]
            .bake
            .bands
            .iter()
            .find(|b| b.name == "green")
            .map(|b| (b.reflectance, b.transmittance))
            .unwrap()
    };
    assert_eq!(green(&scene("").unwrap()), (0.14535, 0.14259));
    assert_eq!(
        green(&scene("optics = \"birch\"").unwrap()),
        (0.12946, 0.1199)
    );
    // leafB as goldenrod, leafA as birch: equal areas, so the mean.
    let (r, t) =
        green(&scene("optics = \"birch\"\nmaterial_optics = { leafB = \"goldenrod\" }").unwrap());
    assert!(
        (r - (0.12946 + 0.193545) / 2.0).abs() < 1e-12
            && (t - (0.1199 + 0.22338) / 2.0).abs() < 1e-12
    );
    let e = scene("optics = \"maple\"").err().unwrap().to_string();
    assert!(e.contains("maple") && e.contains("birch"), "{e}");
    let e = scene("material_optics = { bark = \"birch\" }")
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("bark") && e.contains("leafA"), "{e}");
    let s = scene("lattice = 40").unwrap();
    assert_eq!(s.models[0].bake.size, 40);
}

#[test]
fn leaf_colour_follows_the_optics_unless_the_scene_says_otherwise() {
    use forestcl::accel::textures::{material, Atlas};
    let dir = tempfile::tempdir().unwrap();
    // A Blender export: grey, glossy foliage.
    write(
        dir.path(),
        "m.mtl",
        "newmtl Leaves\nKd 0.8 0.8 0.8\nKs 0.5 0.5 0.5\nNs 360\nnewmtl Bark\nKd 0.3 0.25 0.2\n",
    );
    write(dir.path(), "m.obj", "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 0 1\nv 0 1 0\nusemtl Leaves\nf 1 2 3\nusemtl Bark\nf 1 2 4\n");
    let load = |extra: &str| {
        let p = write(
            dir.path(),
            "s.toml",
            &format!("[[model]]\nname = \"m\"\nobj = \"m.obj\"\n{extra}\n[[instance]]\nmodel = \"m\"\nposition = [0.0, 0.0, 0.0]\n"),
        );
        Scene::load(&p)
    };
    let kernel = |s: &Scene, name: &str| {
        let m = &s.models[0];
        let info = m
            .geometry
            .materials
            .iter()
            .find(|i| i.name == name)
            .unwrap();
        material(info, &m.bake.bands, &mut Atlas::default()).unwrap()
    };
    let s = load("").unwrap();
    let bands = &s.models[0].bake.bands;
    let leaf = kernel(&s, "Leaves");
    for (c, band) in ["red", "green", "blue"].iter().enumerate() {
        let b = bands.iter().find(|b| &b.name == band).unwrap();
        assert!(
            (leaf.kd[c] as f64 - b.reflectance).abs() < 1e-6,
            "{band}: {:?}",
            leaf.kd
        );
        assert!(
            (leaf.kt[c] as f64 - b.transmittance).abs() < 1e-6,
            "{band}: {:?}",
            leaf.kt
        );
    }
    assert!(leaf.ks[0] < 0.05 && leaf.ks[3] < 50.0, "{:?}", leaf.ks);
    assert_eq!(
        &kernel(&s, "Bark").kd[..3],
        &[0.3, 0.25, 0.2],
        "wood keeps its MTL colour"
    );
    // The MTL as written.
    let s = load("leaf_colour = \"mtl\"").unwrap();
    assert_eq!(kernel(&s, "Leaves").kd[0], 0.8);
    assert_eq!(kernel(&s, "Leaves").ks[3], 360.0);
    // Per-material overrides.
    let s = load("[model.shading.Leaves]\ncolour = [0.1, 0.3, 0.05]\nspecular = [0.0, 0.0, 0.0]\n[model.shading.Bark]\nshininess = 4.0").unwrap();
    assert_eq!(&kernel(&s, "Leaves").kd[..3], &[0.1, 0.3, 0.05]);
    assert_eq!(kernel(&s, "Bark").ks[3], 4.0);
    let e = load("[model.shading.leaves]\ncolour = [0.1, 0.3, 0.05]")
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("s.toml") && e.contains("line 4") && e.contains("Leaves, Bark"),
        "{e}"
    );
    let e = load("[model.shading.Leaves]\ncolour = [1.5, 0.3, 0.05]")
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("line 5") && e.contains("colour"), "{e}");
}

#[test]
fn views_are_checked_and_chosen_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let base = "[[model]]\nname = \"a\"\npreset = \"small\"\n[[instance]]\nmodel = \"a\"\n\
                [camera]\nposition = [0, -9, 2]\nlook_at = [0, 0, 1]\n";
    let good =
        format!("{base}[views.top]\nposition = [0, 0, 20]\nlook_at = [0, 0, 0]\nup = [0, 1, 0]\n");
    let p = write(dir.path(), "v.toml", &good);
    let mut s = Scene::load(&p).unwrap();
    s.config.use_view("top").unwrap();
    assert_eq!(s.config.camera.as_ref().unwrap().position, [0.0, 0.0, 20.0]);
    let e = s.config.use_view("side").unwrap_err().to_string();
    assert!(e.contains("side") && e.contains("views are top"), "{e}");
    // A view looking along its up vector is refused at load, by its key.
    let bad = format!("{base}[views.top]\nposition = [0, 0, 20]\nlook_at = [0, 0, 0]\n");
    let p = write(dir.path(), "bad.toml", &bad);
    let e = Scene::load(&p).err().expect("refused").to_string();
    assert!(
        e.contains("views.top") && e.contains("parallel to up"),
        "{e}"
    );
    let bin = env!("CARGO_BIN_EXE_forestcl");
    let o = std::process::Command::new(bin)
        .args(["render", "--view", "top"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let t = String::from_utf8_lossy(&o.stderr);
    assert!(t.contains("--view") && t.contains("top"), "{t}");
}
