//! A rank lost in the middle of a farm job: killed from outside with SIGKILL (as a node
//! failure or the scheduler would), not by an error it could report. The job must stop with
//! the rank named, and rerunning the same command must finish from what was completed: no
//! finished bake solved again (its file is the same file, by inode), no existing frame
//! rendered again, and the result the same bytes as a run that was never interrupted.

use super::common::text;
use super::{have_mpirun, mpirun, mpirun_command, SCENE};

use std::os::unix::fs::MetadataExt;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_forestcl");

/// Three models at lattice 32 and a fine global grid: a few seconds of bakes per phase on two
/// ranks, so a kill lands between jobs finishing.
fn lost_scene(grid_cell: f64) -> String {
    format!(
        "[bake]\nsize = 32\n[[model]]\nname = \"a\"\npreset = \"small\"\n[[model]]\nname = \"b\"\npreset = \"sapling\"\n\
         [[model]]\nname = \"c\"\npreset = \"small\"\nseed = 7\n\
         [[instance]]\nmodel = \"a\"\n[[instance]]\nmodel = \"b\"\nposition = [2.0, 0.0, 0.0]\nyaw = 40\n\
         [[instance]]\nmodel = \"c\"\nposition = [-2.0, 1.0, 0.0]\n\
         [camera]\nposition = [1.0, -7.0, 1.6]\nlook_at = [1.0, 0.0, 1.3]\n[output]\nsize = [120, 72]\nspp = 4\n\
         [lighting]\ngrid_cell = {grid_cell}\n"
    )
}

fn folder_with(scene: &str) -> Option<tempfile::TempDir> {
    if !have_mpirun() {
        return None;
    }
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("s.toml"), scene).unwrap();
    Some(dir)
}

/// The pids of this test's `forestcl` processes that are MPI rank `rank` (found by their
/// binary, working folder and Open MPI's rank variable, so parallel tests are left alone).
fn rank_pids(dir: &Path, rank: usize) -> Vec<u32> {
    let want = format!("OMPI_COMM_WORLD_RANK={rank}");
    let dir = dir.canonicalize().unwrap();
    let bin = Path::new(BIN).canonicalize().unwrap();
    let procs = std::fs::read_dir("/proc").unwrap();
    procs
        .flatten()
        .filter_map(|e| {
            let pid: u32 = e.file_name().to_str()?.parse().ok()?;
            let p = e.path();
            (std::fs::read_link(p.join("exe")).ok()? == bin).then_some(())?;
            (std::fs::read_link(p.join("cwd")).ok()? == dir).then_some(())?;
            let env = std::fs::read(p.join("environ")).ok()?;
            env.split(|&b| b == 0)
                .any(|v| v == want.as_bytes())
                .then_some(pid)
        })
        .collect()
}

/// Starts `mpirun -np 2 forestcl ARGS` in `dir`, kills rank 1 as soon as `ready` holds and
/// returns the job's output, checked to be a failure that names rank 1. Rank 0 is paused
/// (SIGSTOP) at that moment and mpirun told to kill at once (Open MPI's ranks outlive its
/// SIGTERM, so by default they go on for its 1 s grace), so that what had finished is what
/// the test saw rather than whatever rank 0 completes while mpirun reacts.
fn kill_rank_one_when(dir: &Path, args: &[&str], ready: impl Fn(&Path) -> bool) -> String {
    let log = dir.join("killed.log");
    let out = std::fs::File::create(&log).unwrap();
    let mut child = mpirun_command(dir, 2, args, &[("OMPI_MCA_odls_base_sigkill_timeout", "0")])
        .stdout(Stdio::from(out.try_clone().unwrap()))
        .stderr(Stdio::from(out))
        .spawn()
        .unwrap();
    let t = Instant::now();
    while !ready(dir) {
        if let Some(st) = child.try_wait().unwrap() {
            panic!(
                "the job ended ({st}) before the point to kill it: {}",
                std::fs::read_to_string(&log).unwrap()
            );
        }
        assert!(t.elapsed() < Duration::from_secs(200), "never got there");
        std::thread::sleep(Duration::from_millis(2));
    }
    let signal = |rank: usize, sig: &str| {
        let pids = rank_pids(dir, rank);
        assert!(
            !pids.is_empty(),
            "rank {rank} not found among the processes"
        );
        for pid in pids {
            let st = Command::new("kill").args([sig, &pid.to_string()]).status();
            assert!(st.unwrap().success());
        }
    };
    signal(0, "-STOP");
    signal(1, "-KILL");
    let st = child.wait().unwrap();
    // mpirun can return before the rank it killed has gone; a rerun comes after it has.
    let gone = Instant::now();
    while !(rank_pids(dir, 0).is_empty() && rank_pids(dir, 1).is_empty()) {
        assert!(
            gone.elapsed() < Duration::from_secs(30),
            "the job's ranks outlived it"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    let t = std::fs::read_to_string(&log).unwrap();
    assert!(!st.success(), "the job went on without rank 1: {t}");
    assert_ne!(st.code(), Some(124), "the job hung until the timeout: {t}");
    assert!(t.contains("rank 1"), "the lost rank is not named: {t}");
    t
}

/// The models' finished bakes in `dir/c`: (file name, inode).
fn model_bakes(dir: &Path) -> Vec<(String, u64)> {
    files(dir, |n| {
        n.ends_with(".bake") && !n.starts_with('.') && !n.starts_with("coarse-")
    })
}

/// The global grid's staged coarse bakes in `dir/c` (each a whole finished job).
fn staged_grid(dir: &Path) -> Vec<(String, u64)> {
    files(dir, |n| {
        n.starts_with("coarse-total-") && n.ends_with(".bake")
    })
}

fn files(dir: &Path, keep: impl Fn(&str) -> bool) -> Vec<(String, u64)> {
    let Ok(rd) = std::fs::read_dir(dir.join("c")) else {
        return Vec::new();
    };
    let mut v: Vec<_> = rd
        .flatten()
        .filter_map(|e| {
            let n = e.file_name().to_string_lossy().into_owned();
            let ino = e.metadata().ok()?.ino();
            keep(&n).then_some((n, ino))
        })
        .collect();
    v.sort();
    v
}

/// The files of `kept` are still the same files (a bake solved again is a new file).
fn still_there(dir: &Path, kept: &[(String, u64)]) {
    let now = files(dir, |_| true);
    for k in kept {
        assert!(now.contains(k), "{} was baked again (or lost)", k.0);
    }
}

/// "N coarse solves run" from a run's summary.
fn coarse_solves(t: &str) -> usize {
    let at = t
        .find(" coarse solves run")
        .unwrap_or_else(|| panic!("{t}"));
    let head = t[..at]
        .rsplit(|c: char| !c.is_ascii_digit())
        .next()
        .unwrap();
    head.parse().unwrap()
}

/// A single-rank render of `s.toml` from `cache` to `out`, its bytes.
fn render_from(dir: &Path, cache: &str, out: &str) -> Vec<u8> {
    let o = Command::new(BIN)
        .args(["render", "s.toml", "--cache", cache, "-o", out])
        .current_dir(dir)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    std::fs::read(dir.join(out)).unwrap()
}

#[test]
fn bake_scene_after_a_lost_rank_resumes_from_the_cache() {
    let Some(dir) = folder_with(&lost_scene(0.05)) else {
        return;
    };
    let d = dir.path();
    let bake = ["bake", "s.toml", "--cache", "c"];
    // Killed while the models bake: the finished ones stay.
    kill_rank_one_when(d, &bake, |d| !model_bakes(d).is_empty());
    let kept = model_bakes(d);
    assert!(kept.len() < 3, "every model finished before the kill");
    // Killed again in the global grid: its finished jobs stay staged.
    kill_rank_one_when(d, &bake, |d| !staged_grid(d).is_empty());
    still_there(d, &kept);
    let kept = [model_bakes(d), staged_grid(d)].concat();
    let o = mpirun(d, 2, &bake, &[]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert_eq!(t.matches(": cached ").count(), 3, "{t}");
    still_there(d, &kept[..3]);
    // An uninterrupted bake, for the number of solves and the result.
    let o = mpirun(d, 2, &["bake", "s.toml", "--cache", "clean"], &[]);
    let clean = text(&o);
    assert!(o.status.success(), "{clean}");
    assert!(
        coarse_solves(&t) < coarse_solves(&clean),
        "the rerun solved the whole grid again: {t}"
    );
    assert!(
        render_from(d, "c", "resumed.exr") == render_from(d, "clean", "clean.exr"),
        "the resumed bakes render differently"
    );
}

#[test]
fn render_with_tiles_after_a_lost_rank_resumes_from_the_cache() {
    let Some(dir) = folder_with(&lost_scene(1.0)) else {
        return;
    };
    let d = dir.path();
    let render = [
        "render", "s.toml", "--cache", "c", "-o", "f.exr", "--tile", "16",
    ];
    kill_rank_one_when(d, &render, |d| !model_bakes(d).is_empty());
    assert!(!d.join("f.exr").exists() && !d.join("f.png").exists());
    let kept = model_bakes(d);
    assert!(kept.len() < 3, "every model finished before the kill");
    let o = mpirun(d, 2, &render, &[]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert_eq!(t.matches(": loaded ").count(), kept.len(), "{t}");
    still_there(d, &kept);
    let o = mpirun(
        d,
        2,
        &[
            "render", "s.toml", "--cache", "clean", "-o", "g.exr", "--tile", "16",
        ],
        &[],
    );
    assert!(o.status.success(), "{}", text(&o));
    let read = |p: &str| std::fs::read(d.join(p)).unwrap();
    assert!(read("f.exr") == read("g.exr"), "the resumed render differs");
}

#[test]
fn animate_after_a_lost_rank_renders_only_the_missing_frames() {
    let Some(dir) = folder_with(&SCENE.replace("size = [120, 72]", "size = [320, 200]")) else {
        return;
    };
    let d = dir.path();
    let animate = ["animate", "s.toml", "-o", "f/f.##.exr", "--cache", "c"];
    let frames = |d: &Path| {
        std::fs::read_dir(d.join("f"))
            .map(|rd| {
                rd.flatten()
                    .filter(|e| {
                        let n = e.file_name().to_string_lossy().into_owned();
                        n.ends_with(".exr") && !n.starts_with('.')
                    })
                    .count()
            })
            .unwrap_or(0)
    };
    kill_rank_one_when(d, &animate, |d| frames(d) > 0);
    let before = frames(d);
    assert!(before < 8, "every frame finished before the kill");
    let o = mpirun(d, 2, &animate, &[]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(
        t.contains(&format!("{} to render ({before} exist)", 8 - before)),
        "{t}"
    );
    assert_eq!(frames(d), 8);
    for n in 1..=8 {
        let p = d.join(format!("f/f.{n:02}.exr"));
        forestcl::render::output::read_exr_rgba(&p).unwrap();
    }
    let leftovers: Vec<_> = std::fs::read_dir(d.join("f"))
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(
        leftovers.is_empty(),
        "temporary files left behind: {leftovers:?}: {t}"
    );
}
