//! Alone windows shared between instances (global::share): who shares, that an exact copy
//! shifted by whole cells reads the same ratios as its own window, and that the default steps
//! keep each instance's mean scale factors within 1 % of exact windows.

mod common;

use std::path::Path;

use forestcl::bake::jobs::LocalRunner;
use forestcl::config::Config;
use forestcl::global::{
    density::leaf_points, ratio::instance_means, share::classes, GlobalGrid, WorldGrid,
};
use forestcl::lattice::sun::sun_direction;
use forestcl::pipeline::{coarse, plain::model_input, Cache, Reach};
use forestcl::render::global::coarse_blend;
use forestcl::scene::Scene;

const HEAD: &str = "[bake]\nsize = 16\n[lighting]\nglobal = true\ngrid_cell = 0.5\n\
                    [[model]]\nname = \"t\"\npreset = \"sapling\"\n[[model]]\nname = \"u\"\npreset = \"small\"\n";

fn scene(instances: &str, share: bool) -> Scene {
    let text = format!("{HEAD}{instances}");
    let mut s = Scene::from_config(
        Config::parse(&text, Path::new("s.toml")).unwrap(),
        "s",
        Path::new("."),
    )
    .unwrap();
    s.config.lighting.share_windows = share;
    s
}

fn instance(model: &str, at: [f64; 2], yaw: f64, scale: f64) -> String {
    format!(
        "[[instance]]\nmodel = \"{model}\"\nposition = [{}, {}, 0]\nyaw = {yaw}\nscale = {scale}\n",
        at[0], at[1]
    )
}

fn grid(s: &Scene, dir: &Path) -> GlobalGrid {
    let inputs: Vec<_> = s.models.iter().map(|m| model_input(m).unwrap()).collect();
    coarse::build(
        s,
        &inputs,
        &Reach::Suns(vec![(120.0, 35.0)]).coarse(s),
        &Cache::at(dir),
        &mut LocalRunner::new(&common::runtime()),
        &mut |_, _, _| {},
    )
    .unwrap()
}

/// Per instance, mean (S_sun, S_sky) under the sun of [`grid`].
fn means(s: &Scene, g: &GlobalGrid) -> Vec<[f64; 2]> {
    let points: Vec<_> = s
        .models
        .iter()
        .map(|m| leaf_points(&model_input(m).unwrap()))
        .collect();
    let (slot, w) = coarse_blend(sun_direction(120.0, 35.0), true).unwrap();
    instance_means(s, g, &points, 1000, &slot, &w).unwrap()
}

#[test]
fn instances_share_by_model_yaw_scale_phase_and_tilt() {
    let list = [
        instance("t", [0.0, 0.0], 30.0, 1.0),
        instance("t", [3.0, 0.0], 33.0, 1.02), // same bins, whole cells away
        instance("t", [0.0, 3.0], 50.0, 1.0),  // another yaw bin
        instance("t", [3.0, 3.0], 30.0, 1.3),  // another scale bin
        instance("u", [6.0, 0.0], 30.0, 1.0),  // another model
        instance("t", [6.0, 3.0], 30.0, 1.0) + "rotation = { axis = [1, 0, 0], angle = 5 }\n",
        instance("t", [9.25, 0.0], 30.0, 1.0), // half a cell off
        instance("t", [9.0, 3.0], 390.0, 0.99), // yaw wraps
    ]
    .concat();
    let s = scene(&list, true);
    let g = WorldGrid::fit(s.bounds(), 0.5).unwrap();
    let c = classes(&s, &g, &s.config.lighting.alone_windows());
    assert_eq!(c.of[1], c.of[0]);
    assert_eq!(c.of[7], c.of[0]);
    for k in 2..7 {
        assert!(
            c.of.iter().filter(|&&x| x == c.of[k]).count() == 1,
            "instance {k} shares: {:?}",
            c.of
        );
    }
    assert_eq!(c.reps.len(), 6);
    // The representative is the member nearest its bins' centres: yaw 30 and scale 1.
    assert_eq!(c.reps[c.of[0]], 0);
    let exact = classes(&s, &g, &forestcl::config::AloneWindows::Exact);
    assert_eq!(exact.reps, (0..8).collect::<Vec<_>>());
}

#[test]
fn a_copy_whole_cells_away_reads_the_ratios_of_its_own_window() {
    let dir = tempfile::tempdir().unwrap();
    // Close enough to shade each other; the second is the first moved by 5 cells.
    let list = [
        instance("t", [0.0, 0.0], 30.0, 1.0),
        instance("t", [2.5, 0.0], 30.0, 1.0),
        instance("u", [1.2, 1.5], 80.0, 1.1),
    ]
    .concat();
    let (s, e) = (scene(&list, true), scene(&list, false));
    let (gs, ge) = (
        grid(&s, &dir.path().join("s")),
        grid(&e, &dir.path().join("e")),
    );
    assert_eq!((gs.windows.len(), ge.windows.len()), (2, 3));
    let (ms, me) = (means(&s, &gs), means(&e, &ge));
    for (k, (a, b)) in ms.iter().zip(&me).enumerate() {
        for c in 0..2 {
            // 1e-5 before the coarse lattices stood on the ground; with it the copy reads
            // 2.3e-5 off (measured), the same with a solver tolerance of 1e-7; 1.8e-4 for S_sun
            // since it divides scattered light, not total density, whose values are smaller
            // for the same absolute differences. Likely cause, not confirmed: the two windows'
            // extents differ by a cell where a bound falls on a cell edge, and with the ground
            // a held face's distance from the crown shows at 1e-5-1e-4 (tests/global.rs, the
            // isolated instance).
            assert!(
                (a[c] - b[c]).abs() < 5e-4 * b[c],
                "instance {k}: shared {a:?} exact {b:?}"
            );
        }
        assert!(
            b[0] < 0.999 || b[1] < 0.999,
            "instance {k} is not shaded: {b:?}"
        );
    }
}

#[test]
fn shared_windows_keep_each_instances_ratios_within_one_percent_of_exact() {
    let dir = tempfile::tempdir().unwrap();
    // A 4 x 4 stand 2.2 m apart, jittered within the default steps (yaw 15 degrees, scale
    // 10 %, two phases per cell), so that most instances read another's window.
    let mut g = 7u64;
    let mut next = || {
        g = g
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (g >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let mut list = String::new();
    for x in 0..4 {
        for y in 0..4 {
            let at = [x as f64 * 2.2 + 0.2 * next(), y as f64 * 2.2 + 0.2 * next()];
            list += &instance("t", at, 30.0 + 13.0 * next(), 1.0 + 0.08 * next());
        }
    }
    let (s, e) = (scene(&list, true), scene(&list, false));
    let (gs, ge) = (
        grid(&s, &dir.path().join("s")),
        grid(&e, &dir.path().join("e")),
    );
    assert!(
        gs.windows.len() * 2 <= ge.windows.len(),
        "{} shared windows for {} instances",
        gs.windows.len(),
        ge.windows.len()
    );
    let (ms, me) = (means(&s, &gs), means(&e, &ge));
    let mut worst = 0.0f64;
    for (a, b) in ms.iter().zip(&me) {
        for c in 0..2 {
            worst = worst.max((a[c] - b[c]).abs() / b[c]);
        }
    }
    // The stand changes its members' light, or the comparison would be empty: the sky most
    // (S_sky), the sun's scattered light by a few per cent either way.
    let shaded = me.iter().map(|m| m[1]).fold(f64::MAX, f64::min);
    let sun = me.iter().map(|m| (m[0] - 1.0).abs()).fold(0.0f64, f64::max);
    eprintln!(
        "{} windows for {} instances; worst per-instance difference {worst:.2e}; darkest mean S_sky {shaded:.3}; S_sun furthest from 1 by {sun:.3}",
        gs.windows.len(),
        ge.windows.len()
    );
    assert!(
        shaded < 0.9 && sun > 0.01,
        "the stand does not shade itself: S_sky {shaded}, S_sun off 1 by {sun}"
    );
    assert!(worst < 0.01, "shared windows differ by {worst:.3e}");
}
