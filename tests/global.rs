//! The coarse global grid: an empty world is uniform at the boundary value, leaf area is
//! conserved by the resampling, an isolated instance renders the same with the grid on and
//! off, a tree on the far side of a neighbour from the sun loses indirect light (but keeps
//! some), and moving the sun to the other side moves the loss to the other tree.

mod common;
use common::{forestcl, text};

use std::path::Path;

use forestcl::bake::{bake_quantity, BakeInput};
use forestcl::config::{BakeSettings, Config};
use forestcl::global::{density, luminance_band, WorldGrid};
use forestcl::lattice::grid::Dims;
use forestcl::render::job::{prepare, tiles, FrameSpec, Prepared};
use forestcl::render::layout::{CH_INSTANCE, SHADE_CHANNELS};
use forestcl::render::pixels::Pixels;
use forestcl::scene::Scene;
use forestcl::solve::TimeStepping;

#[test]
fn the_coarse_solution_of_an_empty_world_is_the_sky_and_no_scattered_sunlight() {
    let dims = Dims::new(12, 9, 7).unwrap();
    let input = BakeInput::empty(dims);
    let s = BakeSettings {
        size: 12,
        bands: vec![luminance_band(&BakeSettings::default().bands)],
        ..Default::default()
    };
    let b = bake_quantity(
        &input,
        &s,
        &mut TimeStepping::new(common::opencl()),
        forestcl::global::COARSE_QUANTITY,
        |_| {},
    )
    .unwrap();
    // B_0: all 18 moving directions at 1; B_j: its beam, which coarse bakes leave out, and no
    // scattered light.
    for (j, want) in [(0usize, 18.0f32), (3, 0.0), (6, 0.0), (15, 0.0)] {
        let f = b.field(j, 0).unwrap();
        assert!(
            f.iter().all(|v| (v - want).abs() < 1e-5),
            "B_{j}: {:?} .. {:?}",
            f.iter().cloned().fold(f32::MAX, f32::min),
            f.iter().cloned().fold(f32::MIN, f32::max)
        );
    }
}

#[test]
fn resampling_conserves_leaf_area() {
    let text = "[bake]\nsize = 24\n[[model]]\nname = \"t\"\npreset = \"small\"\n[[instance]]\nmodel = \"t\"\nyaw = 33\nscale = 1.4\n\
                [[instance]]\nmodel = \"t\"\nposition = [3, 1, 0]\nrotation = { axis = [1, 0, 0], angle = 10 }\n";
    let s = Scene::from_config(
        Config::parse(text, Path::new("c.toml")).unwrap(),
        "c",
        Path::new("."),
    )
    .unwrap();
    let pts = density::leaf_points(&forestcl::pipeline::plain::model_input(&s.models[0]).unwrap());
    let grid = WorldGrid::fit(s.bounds(), 0.5).unwrap();
    let mut acc = vec![0.0; grid.dims.nodes()];
    for i in &s.instances {
        density::deposit(&grid, &grid.whole(), &pts, i.to_world(), i.scale, &mut acc);
    }
    let fine: f64 = pts.area.iter().sum();
    let want = fine * (1.4f64 * 1.4 + 1.0);
    let got: f64 = acc.iter().sum();
    assert!(
        (got / want - 1.0).abs() < 1e-9,
        "coarse leaf area {got} vs {want}"
    );
}

fn prep(text: &str, dir: &Path) -> Prepared {
    let s =
        Scene::from_config(Config::parse(text, &dir.join("g.toml")).unwrap(), "g", dir).unwrap();
    prepare(&common::runtime(), s, &dir.join("cache"), |_, _, _| {}).unwrap()
}

fn frame(p: &mut Prepared, az: f64, global: bool) -> Pixels {
    p.set_global_enabled(global);
    let spec = FrameSpec {
        width: 160,
        height: 80,
        spp: 1,
        seed: 1,
        sun_azimuth: az,
        sun_elevation: 30.0,
    };
    p.render(&spec, &tiles(160, 80, 64), |_| {}).unwrap().0
}

/// Mean indirect luminance over the pixels of each instance.
fn indirect(px: &Pixels, n: usize) -> Vec<f64> {
    let (mut s, mut c) = (vec![0.0; n], vec![0usize; n]);
    for p in px.data.chunks(SHADE_CHANNELS) {
        let id = p[CH_INSTANCE] as usize;
        if id > 0 {
            s[id - 1] += 0.2126 * p[7] as f64 + 0.7152 * p[8] as f64 + 0.0722 * p[9] as f64;
            c[id - 1] += 1;
        }
    }
    s.iter()
        .zip(&c)
        .map(|(s, &c)| {
            assert!(c > 20, "instance barely in view");
            s / c as f64
        })
        .collect()
}

const TREES: &str = "[bake]\nsize = 20\n[lighting]\nambient = 0.0\nglobal = true\n[[model]]\nname = \"t\"\npreset = \"sapling\"\n";

#[test]
fn an_isolated_instance_renders_the_same_with_the_grid_on_and_off() {
    let dir = tempfile::tempdir().unwrap();
    let text = format!("{TREES}[[instance]]\nmodel = \"t\"\nyaw = 30\n[camera]\nposition = [0, -9, 1.6]\nlook_at = [0, 0, 1.6]\nfov = 40.0\n");
    let text = text.replace("ambient = 0.0", "ambient = 0.4");
    let mut p = prep(&text, dir.path());
    assert!(p.global().is_some());
    let (on, off) = (frame(&mut p, 100.0, true), frame(&mut p, 100.0, false));
    // Forest and alone hold the same matter on the same cells: the scale factor is 1 but for
    // their extents. The alone window's side and top faces lie one cell nearer the crown
    // (global::WINDOW_PAD 1, the forest's PAD 2) and hold the open field's values, ground
    // reflection included, which the crown's own light changes there by about 1e-4 (with
    // WINDOW_PAD 2 the two agree to 1e-5). The ground outside the tree's lattice does change:
    // the grid darkens the sky it sees.
    let mut n = 0;
    let mut worst = 0.0f32;
    for (a, b) in on
        .data
        .chunks(SHADE_CHANNELS)
        .zip(off.data.chunks(SHADE_CHANNELS))
    {
        if a[CH_INSTANCE] > 0.0 {
            n += 1;
            worst = (0..3).map(|c| (a[c] - b[c]).abs()).fold(worst, f32::max);
        }
    }
    assert!(
        n > 100 && worst < 1e-4,
        "grid on and off differ by {worst} over {n} pixels of the tree"
    );
}

#[test]
fn a_neighbour_between_tree_and_sun_takes_indirect_light_and_follows_the_sun() {
    let dir = tempfile::tempdir().unwrap();
    // Two saplings 2.4 m apart along x; a third far away as a witness.
    let text = format!(
        "{TREES}[[instance]]\nmodel = \"t\"\n[[instance]]\nmodel = \"t\"\nposition = [2.4, 0, 0]\nyaw = 70\n\
         [[instance]]\nmodel = \"t\"\nposition = [12, 0, 0]\nyaw = 140\n[camera]\nposition = [6, -13, 1.8]\nlook_at = [6, 0, 1.6]\nfov = 40.0\n"
    );
    let mut p = prep(&text, dir.path());
    let local = indirect(&frame(&mut p, 90.0, false), 3);
    let east = indirect(&frame(&mut p, 90.0, true), 3);
    let west = indirect(&frame(&mut p, 270.0, false), 3);
    let west_g = indirect(&frame(&mut p, 270.0, true), 3);
    let r_east: Vec<f64> = east.iter().zip(&local).map(|(g, l)| g / l).collect();
    let r_west: Vec<f64> = west_g.iter().zip(&west).map(|(g, l)| g / l).collect();
    eprintln!("indirect global/local per tree: sun east {r_east:.3?}, sun west {r_west:.3?}");
    // Sun from the east (+x): tree 0 is behind tree 1. S scales scattered light (the neighbour
    // also scatters some towards it), so the loss is a few percent (0.95 measured), not the
    // beam's shadow.
    assert!(
        r_east[0] < 0.97 && r_east[0] > 0.0 && east[0] > 0.0,
        "tree 0 behind tree 1: ratio {}",
        r_east[0]
    );
    assert!(r_east[0] < r_east[1] - 0.05, "east sun: {r_east:?}");
    // Sun from the west: now tree 1 is behind tree 0.
    assert!(r_west[1] < r_west[0] - 0.05, "west sun: {r_west:?}");
    assert!(
        r_west[0] > r_east[0] + 0.05,
        "tree 0 brightens when the sun moves to its side: {} -> {}",
        r_east[0],
        r_west[0]
    );
}

#[test]
fn global_commands_write_the_pair_the_ratios_and_the_density() {
    let dir = tempfile::tempdir().unwrap();
    let scene_text = format!("{TREES}[[instance]]\nmodel = \"t\"\n[[instance]]\nmodel = \"t\"\nposition = [2.4, 0, 0]\n[camera]\nposition = [1.2, -10, 1.8]\nlook_at = [1.2, 0, 1.6]\nfov = 40.0\n[output]\nsize = [64, 40]\n");
    std::fs::write(dir.path().join("s.toml"), scene_text).unwrap();
    let run = |args: &[&str]| {
        let o = forestcl(args, dir.path());
        let t = text(&o);
        assert!(o.status.success(), "{args:?}: {t}");
        t
    };
    let t = run(&[
        "global", "compare", "s.toml", "-o", "pair.png", "--cache", "c",
    ]);
    assert!(
        t.contains("instance[0]") && t.contains("instance[1]"),
        "{t}"
    );
    let png = image::open(dir.path().join("pair.png")).unwrap();
    assert_eq!((png.width(), png.height()), (2 * 64 + 8, 40));
    let csv = std::fs::read_to_string(dir.path().join("pair.ratios.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3, "{csv}");
    let t = run(&["global", "grid", "s.toml", "--out", "g", "--cache", "c"]);
    assert!(
        t.contains("0 coarse solves run"),
        "second use loads the cached grid: {t}"
    );
    assert!(dir.path().join("g/nu.npy").exists() && dir.path().join("g/grid.json").exists());
    let t = run(&[
        "render", "s.toml", "--global", "off", "-o", "off.exr", "--cache", "c",
    ]);
    assert!(t.contains("global grid: off"), "{t}");
    let t = run(&["scene", "check", "s.toml"]);
    assert!(t.contains("global grid: used"), "{t}");
}

/// The grid is one cache file, named by the world grid and the models: moving one tree finds
/// it and re-solves only that tree's window and the forest, and the file then holds only the
/// scene's current problems.
#[test]
fn moving_one_tree_re_solves_only_its_window_and_the_forest() {
    use forestcl::bake::jobs::LocalRunner;
    use forestcl::pipeline::{coarse, plain::model_input, Cache, Reach};
    let dir = tempfile::tempdir().unwrap();
    let place = |x: f64| {
        format!(
            "{TREES}[[instance]]\nmodel = \"t\"\n[[instance]]\nmodel = \"t\"\nposition = [2.4, 0, 0]\nyaw = 70\n\
             [[instance]]\nmodel = \"t\"\nposition = [{x}, 1.0, 0]\nyaw = 140\n[[instance]]\nmodel = \"t\"\nposition = [6, 0, 0]\n"
        )
    };
    let build = |text: &str| {
        let s = Scene::from_config(
            Config::parse(text, &dir.path().join("g.toml")).unwrap(),
            "g",
            dir.path(),
        )
        .unwrap();
        let inputs: Vec<_> = s.models.iter().map(|m| model_input(m).unwrap()).collect();
        coarse::build(
            &s,
            &inputs,
            &Reach::Suns(vec![(100.0, 30.0)]).coarse(&s),
            &Cache::at(dir.path().join("cache")),
            &mut LocalRunner::new(&common::runtime()),
            &mut |_, _, _| {},
        )
        .unwrap()
    };
    let first = build(&place(3.0));
    let per = first.world.header.solutions.len();
    assert_eq!(first.solves, 5 * per);
    let files = || {
        let mut v: Vec<String> = std::fs::read_dir(dir.path().join("cache"))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with("coarse"))
            .collect();
        v.sort();
        v
    };
    let before = files();
    assert!(
        before.len() == 1 && before[0].ends_with(".fclg"),
        "{before:?}"
    );
    // Inside the same grid bounds: the same file, two problems re-solved.
    let moved = build(&place(3.5));
    assert_eq!(
        moved.solves,
        2 * per,
        "the forest and the moved tree's window"
    );
    assert_eq!(files(), before);
    assert_eq!(build(&place(3.5)).solves, 0);
}
