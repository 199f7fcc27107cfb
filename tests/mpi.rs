//! MPI runs of the built binary under mpirun (with a timeout): 1, 2 and 3 ranks (the last
//! oversubscribed on 2 cores) give byte-identical bakes and images; a failing rank ends the
//! whole job with a message naming it and no output; animate skips existing frames and resumes
//! after a kill without leaving a half-written frame; a rank killed in the middle of
//! `animate`, `render` or `bake SCENE` stops the job, and the rerun redoes no finished work
//! (mpi/lost_rank.rs).

mod common;
use common::text;

#[path = "mpi/lost_rank.rs"]
mod lost_rank;

use std::path::Path;
use std::process::{Command, Output};

const SCENE: &str = "[bake]\nsize = 20\n[[model]]\nname = \"a\"\npreset = \"small\"\n[[model]]\nname = \"b\"\npreset = \"sapling\"\n\
    [[instance]]\nmodel = \"a\"\n[[instance]]\nmodel = \"b\"\nposition = [2.0, 0.0, 0.0]\nyaw = 40\n\
    [camera]\nposition = [1.0, -7.0, 1.6]\nlook_at = [1.0, 0.0, 1.3]\n[output]\nsize = [120, 72]\nspp = 4\n[animation]\nframes = 8\n";

/// A folder holding the test scene as s.toml, or None (with a message) without mpirun.
fn with_scene() -> Option<tempfile::TempDir> {
    if !have_mpirun() {
        return None;
    }
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("s.toml"), SCENE).unwrap();
    Some(dir)
}

fn have_mpirun() -> bool {
    let ok = Command::new("mpirun")
        .arg("--version")
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    if !ok {
        eprintln!("skipping: mpirun is not installed (scripts/install-deps.sh installs Open MPI)");
    }
    ok
}

/// `mpirun -np N forestcl ARGS` in `dir`, killed after 300 s.
fn mpirun(dir: &Path, np: usize, args: &[&str], env: &[(&str, &str)]) -> Output {
    mpirun_command(dir, np, args, env).output().unwrap()
}

/// The command [`mpirun`] runs, to spawn it instead.
fn mpirun_command(dir: &Path, np: usize, args: &[&str], env: &[(&str, &str)]) -> Command {
    let mut c = Command::new("timeout");
    c.arg("300")
        .arg("mpirun")
        .args(["-np", &np.to_string()])
        .arg(env!("CARGO_BIN_EXE_forestcl"))
        .args(args)
        .current_dir(dir);
    // Root and oversubscription, as scripts/env.sh sets them.
    for (k, v) in [
        ("OMPI_ALLOW_RUN_AS_ROOT", "1"),
        ("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1"),
        ("OMPI_MCA_rmaps_base_oversubscribe", "1"),
        ("OMPI_MCA_hwloc_base_binding_policy", "none"),
        ("OMPI_MCA_btl_vader_single_copy_mechanism", "none"),
    ] {
        c.env(k, v);
    }
    // Each job its own session folder: tests run side by side, and two mpiruns creating
    // the shared /tmp/ompi.<host>.<uid> at once can fail ("mkdir ... File exists").
    c.env("OMPI_MCA_orte_tmpdir_base", dir);
    for (k, v) in env {
        c.env(k, v);
    }
    c
}

#[test]
fn one_two_and_three_ranks_give_identical_bakes_and_images() {
    let Some(dir) = with_scene() else { return };
    for np in [1, 2, 3] {
        let cache = format!("c{np}");
        let o = mpirun(dir.path(), np, &["bake", "s.toml", "--cache", &cache], &[]);
        assert!(o.status.success(), "bake on {np}: {}", text(&o));
        let out = format!("img{np}.exr");
        let sched = if np == 2 { "static" } else { "dynamic" };
        let o = mpirun(
            dir.path(),
            np,
            &[
                "render",
                "s.toml",
                "--cache",
                &cache,
                "-o",
                &out,
                "--tile",
                "16",
                "--schedule",
                sched,
            ],
            &[],
        );
        assert!(o.status.success(), "render on {np}: {}", text(&o));
        assert!(text(&o).contains(&format!("{np} rank(s)")), "{}", text(&o));
    }
    let read = |p: &str| std::fs::read(dir.path().join(p)).unwrap();
    assert_eq!(
        read("img1.exr"),
        read("img2.exr"),
        "2 ranks (static tiles) differ from 1"
    );
    assert_eq!(
        read("img1.exr"),
        read("img3.exr"),
        "3 ranks (dynamic tiles) differ from 1"
    );
    let mut names: Vec<_> = std::fs::read_dir(dir.path().join("c1"))
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    names.sort();
    let named = |end: &str| {
        names
            .iter()
            .filter(|n| n.to_string_lossy().ends_with(end))
            .count()
    };
    assert!(
        named(".bake") == 2 && named(".fclg") == 1,
        "two plant bakes and one global grid file: {names:?}"
    );
    for n in &names {
        for c in ["c2", "c3"] {
            let (a, b) = (
                std::fs::read(dir.path().join("c1").join(n)).unwrap(),
                std::fs::read(dir.path().join(c).join(n)).unwrap(),
            );
            assert!(a == b, "{c}/{n:?} differs from the single-rank bake");
        }
    }
}

#[test]
fn the_reference_is_the_same_on_one_and_two_ranks() {
    let Some(dir) = with_scene() else { return };
    for np in [1, 2] {
        let out = format!("ref{np}.exr");
        let args = [
            "reference",
            "s.toml",
            "--spp",
            "4",
            "--checkpoint",
            "2",
            "--size",
            "40x24",
            "--tile",
            "16",
            "-o",
            &out,
        ];
        let o = mpirun(dir.path(), np, &args, &[]);
        assert!(o.status.success(), "reference on {np}: {}", text(&o));
    }
    let read = |p: &str| std::fs::read(dir.path().join(p)).unwrap();
    assert!(
        read("ref1.exr") == read("ref2.exr"),
        "2 ranks differ from 1"
    );
    assert!(read("ref1.exr.state") == read("ref2.exr.state"));
}

#[test]
fn a_failing_rank_ends_the_job_cleanly() {
    let Some(dir) = with_scene() else { return };
    let t = std::time::Instant::now();
    let o = mpirun(
        dir.path(),
        2,
        &["render", "s.toml", "--cache", "c", "-o", "f.exr"],
        &[("FORESTCL_FAIL_RANK", "1")],
    );
    assert!(!o.status.success(), "{}", text(&o));
    assert_ne!(o.status.code(), Some(124), "the job hung until the timeout");
    assert!(
        text(&o).contains("rank 1 of 2: error: injected failure"),
        "{}",
        text(&o)
    );
    assert!(!dir.path().join("f.exr").exists() && !dir.path().join("f.png").exists());
    assert!(t.elapsed().as_secs() < 200);
    // Bad input on every rank: also a clean, non-zero end.
    let o = mpirun(dir.path(), 2, &["render", "missing.toml"], &[]);
    assert!(
        !o.status.success() && text(&o).contains("missing.toml"),
        "{}",
        text(&o)
    );
}

#[test]
fn animate_skips_existing_frames_and_resumes_after_a_kill() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("s.toml"),
        SCENE.replace("size = [120, 72]", "size = [320, 200]"),
    )
    .unwrap();
    let bin = env!("CARGO_BIN_EXE_forestcl");
    let run = |args: &[&str]| {
        Command::new(bin)
            .args(args)
            .current_dir(dir.path())
            .output()
            .unwrap()
    };
    let o = run(&[
        "animate",
        "s.toml",
        "--frame",
        "3",
        "-o",
        "f/f.##.exr",
        "--cache",
        "c",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(dir.path().join("f/f.03.exr").exists() && !dir.path().join("f/f.02.exr").exists());
    // Start all 8 frames and kill the job once a frame has appeared.
    let mut child = Command::new(bin)
        .args(["animate", "s.toml", "-o", "f/f.##.exr", "--cache", "c"])
        .current_dir(dir.path())
        .spawn()
        .unwrap();
    let t = std::time::Instant::now();
    while !dir.path().join("f/f.01.exr").exists() && t.elapsed().as_secs() < 120 {
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    // Whatever exists is a whole frame.
    for e in std::fs::read_dir(dir.path().join("f")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "exr")
            && !p.file_name().unwrap().to_string_lossy().starts_with('.')
        {
            forestcl::render::output::read_exr_rgba(&p).unwrap();
        }
    }
    let o = run(&[
        "animate",
        "s.toml",
        "-o",
        "f/f.##.exr",
        "--cache",
        "c",
        "--sheet",
        "f/sheet.png",
    ]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    let rendered = t.lines().filter(|l| l.contains("-> f/f.")).count();
    assert!(rendered < 8, "resumed run re-rendered everything: {t}");
    assert!(
        !t.contains("frame 3 "),
        "frame 3 existed and must be skipped: {t}"
    );
    for n in 1..=8 {
        assert!(
            dir.path().join(format!("f/f.{n:02}.exr")).exists(),
            "frame {n} missing"
        );
    }
    assert!(dir.path().join("f/sheet.png").exists());
    let leftovers = std::fs::read_dir(dir.path().join("f"))
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .file_name()
                .to_string_lossy()
                .starts_with('.')
        })
        .count();
    assert_eq!(leftovers, 0, "temporary files left behind");
    // Everything exists now: nothing to do.
    let t = text(&run(&[
        "animate",
        "s.toml",
        "-o",
        "f/f.##.exr",
        "--cache",
        "c",
    ]));
    assert!(t.contains("0 to render (8 exist)"), "{t}");
}
