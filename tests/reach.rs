//! Baking only what a scene can reach (issue 16 part 2): the base solutions the suns select
//! per instance, the image of a partial bake equal to that of a full one, a later sun baking
//! only what is missing while the cache keeps the rest, merges of partial bakes equal to the
//! whole, and `scene check`'s plan.

mod common;
use common::{forestcl, text};

use std::path::Path;

use forestcl::bake::jobs::{Job, JobRunner, LocalRunner};
use forestcl::bake::{bake, Bake, BakeInput, Quantity};
use forestcl::config::{BakeSettings, Config};
use forestcl::lattice::d3q19::C;
use forestcl::pipeline::{Cache, Reach};
use forestcl::render::job::{prepare_for, tiles, FrameSpec, Prepared};
use forestcl::scene::Scene;
use forestcl::solve::ConfiguredSolver;

/// Two small trees, one turned and tilted, under ambient and indirect light, with the global
/// grid.
const SCENE: &str = "[bake]\nsize = 16\n[[model]]\nname = \"t\"\npreset = \"small\"\n\
    [[instance]]\nmodel = \"t\"\nposition = [0, 0, 0]\n\
    [[instance]]\nmodel = \"t\"\nposition = [2, 0, 0]\nyaw = 70.0\nrotation = { axis = [1, 0, 0], angle = 20.0 }\n\
    [lighting]\nambient = 0.5\nindirect = 1.0\nglobal = true\n\
    [camera]\nposition = [1.0, -7.0, 1.5]\nlook_at = [1.0, 0.0, 1.0]\nfov = 50.0\n";

fn load(dir: &Path) -> Scene {
    let cfg = Config::parse(SCENE, &dir.join("s.toml")).unwrap();
    Scene::from_config(cfg, "s", dir).unwrap()
}

fn prep(dir: &Path, reach: &Reach, cache: &str) -> Prepared {
    let cache = Cache::at(dir.join(cache));
    prepare_for(
        &common::runtime(),
        load(dir),
        reach,
        &cache,
        &mut LocalRunner::new(&common::runtime()),
        &mut |_, _, _| {},
    )
    .unwrap()
}

fn spec(az: f64, el: f64) -> FrameSpec {
    FrameSpec {
        width: 40,
        height: 30,
        spp: 1,
        seed: 1,
        sun_azimuth: az,
        sun_elevation: el,
    }
}

fn solutions(p: &Prepared) -> Vec<usize> {
    p.bakes()[0]
        .as_ref()
        .unwrap()
        .bake
        .header()
        .solutions
        .clone()
}

#[test]
fn a_partial_bake_renders_the_image_of_a_full_bake() {
    let dir = tempfile::tempdir().unwrap();
    let (az, el) = (135.0, 40.0);
    let mut part = prep(dir.path(), &Reach::Suns(vec![(az, el)]), "part");
    let mut full = prep(dir.path(), &Reach::All, "full");
    let (s, all) = (solutions(&part), solutions(&full));
    assert_eq!(all, (0..19).collect::<Vec<_>>());
    // Two orientations, one sun: B_0 and at most 3 faces' solutions per instance.
    assert!(s.len() <= 7 && s.contains(&0), "{s:?}");
    // No instance is tilted far enough for light travelling up.
    assert!(s.iter().all(|&j| C[j][2] <= 0), "{s:?}");
    // The device holds of the coarse grid only B_0 and the sun's three solutions.
    assert!(part.global().is_some() && full.global().is_some());
    assert_eq!(
        part.coarse_solutions().len(),
        4,
        "{:?}",
        part.coarse_solutions()
    );
    assert_eq!(full.coarse_solutions(), &all[..]);
    // and the coarse grid bakes no more than that.
    let world = |p: &Prepared| p.global().unwrap().world.header.solutions.clone();
    assert_eq!(world(&part), part.coarse_solutions());
    assert_eq!(world(&full), all);
    let f = spec(az, el);
    let a = part.render(&f, &tiles(40, 30, 64), |_| {}).unwrap().0;
    let b = full.render(&f, &tiles(40, 30, 64), |_| {}).unwrap().0;
    assert!(a.data.iter().any(|&v| v > 0.0));
    assert_eq!(a, b, "partial and full bakes give different pixels");
    // A sun the partial bake does not reach is refused, never rendered without its light.
    let other = spec(315.0, 20.0);
    let e = part
        .render(&other, &tiles(40, 30, 64), |_| {})
        .unwrap_err()
        .to_string();
    assert!(e.contains("lacks base solution"), "{e}");
}

#[test]
fn a_later_sun_bakes_only_what_is_missing_and_the_cache_keeps_the_rest() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("s.toml"), SCENE).unwrap();
    let render = |sun: &str, out: &str| {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_forestcl"))
            .args(["render", "s.toml", "--sun", sun, "-o", out, "--no-preview"])
            .current_dir(dir.path())
            .env("FORESTCL_CACHE", dir.path().join("cache"))
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", text(&o));
        text(&o)
    };
    let header = || {
        let f = std::fs::read_dir(dir.path().join("cache"))
            .unwrap()
            .flatten()
            .find(|e| e.file_name().to_string_lossy().starts_with("t-"))
            .unwrap();
        Bake::load(&f.path()).unwrap().header
    };
    let t1 = render("135,40", "a.exr");
    assert!(t1.contains("t: baked"), "{t1}");
    let first = header().solutions;
    let t2 = render("320,25", "b.exr");
    assert!(t2.contains("t: baked"), "{t2}");
    let grown = header();
    assert!(
        first.iter().all(|j| grown.solutions.contains(j)),
        "{first:?} -> {:?}",
        grown.solutions
    );
    assert!(grown.solutions.len() > first.len());
    // One statistics line per solution and band, none repeated.
    assert_eq!(
        grown.stats.len(),
        grown.solutions.len() * grown.solved_bands
    );
    // The first sun again: nothing to bake, the same image.
    let t3 = render("135,40", "c.exr");
    assert!(t3.contains("t: loaded"), "{t3}");
    let px = |f: &str| {
        forestcl::render::output::read_exr_rgba(&dir.path().join(f))
            .unwrap()
            .2
    };
    assert_eq!(px("a.exr"), px("c.exr"));
}

#[test]
fn merged_partial_bakes_equal_the_whole_bake() {
    let dir = tempfile::tempdir().unwrap();
    let input = BakeInput::crown(12);
    let settings = BakeSettings {
        size: 12,
        moments: true,
        ..BakeSettings::default()
    };
    let whole = bake(
        &input,
        &settings,
        &mut ConfiguredSolver::new(common::opencl()),
        |_| {},
    )
    .unwrap();
    let path = dir.path().join("crown.bake");
    let job = |solutions: Vec<usize>| Job {
        label: "crown".into(),
        input: input.clone(),
        settings: settings.clone(),
        quantity: Quantity::Scattered,
        path: path.clone(),
        solutions,
        durable: true,
    };
    let mut runner = LocalRunner::new(&common::runtime());
    runner
        .run(&[job(vec![6, 0, 12])], &mut |_, _, _| {})
        .unwrap();
    assert_eq!(Bake::load(&path).unwrap().header.solutions, vec![0, 6, 12]);
    let rest: Vec<usize> = (0..19).filter(|j| ![0, 6, 12].contains(j)).collect();
    runner.run(&[job(rest)], &mut |_, _, _| {}).unwrap();
    let merged = Bake::load(&path).unwrap();
    assert_eq!(merged.header, whole.header);
    assert_eq!(merged.payload, whole.payload);
}

#[test]
fn scene_check_prints_and_writes_the_plan() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("s.toml"), SCENE).unwrap();
    let o = forestcl(&["scene", "check", "s.toml", "--json"], dir.path());
    assert!(o.status.success(), "{}", text(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let plan = &v["models"][0]["plan"];
    let ids = |k: &str| -> Vec<u64> {
        plan[k]
            .as_array()
            .unwrap()
            .iter()
            .map(|b| b["solution"].as_u64().unwrap())
            .collect()
    };
    let (kept, left) = (ids("kept"), ids("left_out"));
    assert_eq!(kept.len() + left.len(), 19);
    assert!(kept.contains(&0) && left.contains(&5), "{plan}");
    assert!(plan["left_out"]
        .as_array()
        .unwrap()
        .iter()
        .all(|b| b["why"] == "not_selected"));
    assert_eq!(plan["solves"].as_u64().unwrap(), 3 * kept.len() as u64);
    assert!(plan["seconds"].as_f64().unwrap() < plan["seconds_all"].as_f64().unwrap());
    assert!(v["solves"].as_u64().unwrap() < v["solves_all"].as_u64().unwrap());
    let o = forestcl(&["scene", "check", "s.toml"], dir.path());
    let t = text(&o);
    assert!(t.contains("bake plan") && t.contains("not selected"), "{t}");
}

/// Farm tasks sharing a cache: two renders of different suns run at once, each adding its
/// solutions to the same model and coarse files; both finish, and the cache ends holding both
/// (the merge holds the cache folder's lock, so neither write loses the other's; each merge
/// pauses between reading and writing, so without the lock both would read the same file).
#[test]
fn concurrent_suns_into_one_cache_keep_each_others_solutions() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("s.toml"), SCENE).unwrap();
    let start = |sun: &str, out: &str| {
        std::process::Command::new(env!("CARGO_BIN_EXE_forestcl"))
            .args(["render", "s.toml", "--sun", sun, "-o", out, "--no-preview"])
            .current_dir(dir.path())
            .env("FORESTCL_CACHE", dir.path().join("cache"))
            .env("FORESTCL_TEST_MERGE_PAUSE_MS", "150")
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    // A first sun makes the files; two more then merge into them at the same time.
    assert!(start("135,40", "a.exr")
        .wait_with_output()
        .unwrap()
        .status
        .success());
    let suns = [(320.0, 25.0), (45.0, 60.0)];
    let runs: Vec<_> = suns
        .iter()
        .enumerate()
        .map(|(k, (az, el))| start(&format!("{az},{el}"), &format!("r{k}.exr")))
        .collect();
    for r in runs {
        let o = r.wait_with_output().unwrap();
        assert!(o.status.success(), "{}", text(&o));
    }
    let scene = load(dir.path());
    let mut want = Reach::Suns(vec![(135.0, 40.0)]).per_model(&scene)[0].solutions();
    let mut coarse = Reach::Suns(vec![(135.0, 40.0)]).coarse(&scene);
    for s in suns {
        want.extend(Reach::Suns(vec![s]).per_model(&scene)[0].solutions());
        coarse.extend(Reach::Suns(vec![s]).coarse(&scene));
    }
    let p = prep(dir.path(), &Reach::Suns(vec![(135.0, 40.0)]), "cache");
    let have = solutions(&p);
    assert!(
        want.iter().all(|j| have.contains(j)),
        "{want:?} in {have:?}"
    );
    // The grid file holds every sun's coarse solutions (a render loads only its own).
    let grid = std::fs::read_dir(dir.path().join("cache"))
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .find(|p| p.extension().is_some_and(|x| x == "fclg"))
        .expect("a grid file");
    let bakes = forestcl::global::file::read(&grid).unwrap();
    let world = &bakes
        .iter()
        .find(|b| b.header.model == "coarse:forest")
        .expect("the forest's bake")
        .header
        .solutions;
    assert!(
        coarse.iter().all(|j| world.contains(j)),
        "{coarse:?} in {world:?}"
    );
    let loaded = &p.global().unwrap().world.header.solutions;
    let need = Reach::Suns(vec![(135.0, 40.0)]).coarse(&scene);
    assert!(
        loaded.iter().all(|j| need.contains(j)) && need.iter().all(|j| loaded.contains(j)),
        "loaded {loaded:?}, the sun needs {need:?}"
    );
}
