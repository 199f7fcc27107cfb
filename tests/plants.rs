//! Procedural plants: deterministic per seed, the presets' sizes, and OBJ export that reads
//! back (through our tobj loader) to the same triangles and leaf area.

use forestcl::scene::obj::{load_obj, ObjOptions, UpAxis};
use forestcl::scene::plant::{export::write_obj, generate, presets};
use forestcl::voxels::voxelize::voxelize;

#[test]
fn same_seed_same_plant_other_seed_another() {
    let p = presets::preset("small").unwrap();
    let (a, b, c) = (generate(&p, 7), generate(&p, 7), generate(&p, 8));
    assert_eq!(a.positions, b.positions);
    assert_eq!(a.triangles, b.triangles);
    assert_ne!(a.positions, c.positions);
}

#[test]
fn presets_have_their_sizes_and_no_degenerate_geometry() {
    // (preset, triangle range, height range in m)
    for (name, tris, height) in [
        ("catalpa", 270_000..330_000, 7.0..11.0),
        ("conifer", 60_000..200_000, 10.0..13.0),
        ("shrub", 5_000..40_000, 1.2..2.5),
        ("sapling", 2_000..20_000, 2.5..4.0),
        ("small", 500..5_000, 1.5..3.0),
    ] {
        let p = presets::preset(name).unwrap();
        let m = generate(&p, 1);
        assert!(
            tris.contains(&m.triangles.len()),
            "{name}: {} triangles",
            m.triangles.len()
        );
        let (lo, hi) = m.to_mesh().bounds().unwrap();
        assert!(
            height.contains(&(hi.z - lo.z)),
            "{name}: height {}",
            hi.z - lo.z
        );
        assert!(lo.z > -0.5, "{name} grows below ground: {}", lo.z);
        assert!(m.positions.iter().all(|p| p.is_finite()));
        assert!(
            m.leaf_triangles() > m.triangles.len() / 2,
            "{name}: mostly leaves"
        );
        assert!(m.to_mesh().leaf_area() > 0.0);
    }
    let e = presets::preset("oak").unwrap_err().to_string();
    assert!(e.contains("oak") && e.contains("catalpa"), "{e}");
}

#[test]
fn exported_obj_reads_back_to_the_same_plant() {
    let dir = tempfile::tempdir().unwrap();
    let p = presets::preset("sapling").unwrap();
    let m = generate(&p, 3);
    let path = dir.path().join("sapling.obj");
    write_obj(&m, p.leaf_material(), &path).unwrap();
    let back = load_obj(
        &path,
        &ObjOptions {
            up: UpAxis::Z,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(back.mesh.triangles.len(), m.triangles.len());
    let (a, b) = (m.to_mesh().leaf_area(), back.mesh.leaf_area());
    assert!((a / b - 1.0).abs() < 1e-4, "leaf area {a} vs {b} after OBJ");
    let leaf = back.materials.iter().find(|i| i.leaf).unwrap();
    assert_eq!(leaf.triangles, m.leaf_triangles());
    // Nothing but the two files.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
}

#[test]
fn a_plant_voxelises_with_its_leaf_area_and_some_wood() {
    let m = generate(&presets::preset("shrub").unwrap(), 2).to_mesh();
    let v = voxelize(&m, 48).unwrap();
    assert!((v.leaf_area / m.leaf_area() - 1.0).abs() < 1e-4);
    let share = v.wood_share.expect("a shrub has stems");
    assert!(share.iter().any(|&s| s > 0.5) && share.iter().all(|&s| (0.0..=1.0).contains(&s)));
    assert!(v.nu.iter().all(|&n| (0.0..1.0).contains(&n)));
}
