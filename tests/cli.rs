//! The command line as a user runs it: outputs, JSON, and clear errors with a non-zero exit
//! that leave no partial output behind.

mod common;
use common::{forestcl, text};

use std::process::Command;

#[test]
fn info_lists_the_pocl_device() {
    let dir = tempfile::tempdir().unwrap();
    let o = forestcl(&["info"], dir.path());
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("Portable Computing Language") || text(&o).contains("*"),
        "{}",
        text(&o)
    );
    let o = forestcl(&["info", "--json"], dir.path());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(!v["devices"].as_array().unwrap().is_empty());
    let o = forestcl(&["info", "--device", "no-such-device"], dir.path());
    assert!(
        !o.status.success() && text(&o).contains("no such device"),
        "{}",
        text(&o)
    );
}

#[test]
fn info_prints_the_kernel_shapes_and_their_override() {
    let dir = tempfile::tempdir().unwrap();
    let info = |shape: Option<&str>, json: bool| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_forestcl"));
        c.arg("info")
            .current_dir(dir.path())
            .env_remove("FORESTCL_KERNELS");
        if json {
            c.arg("--json");
        }
        if let Some(s) = shape {
            c.env("FORESTCL_KERNELS", s);
        }
        c.output().unwrap()
    };
    // PoCL is a CPU device: the CPU shape, chosen from the device type.
    let v: serde_json::Value = serde_json::from_slice(&info(None, true).stdout).unwrap();
    assert_eq!(v["kernels"]["shape"], "cpu");
    assert_eq!(v["kernels"]["forced"], false);
    assert_eq!(v["kernels"]["sweep"], "planes");
    let v: serde_json::Value = serde_json::from_slice(&info(Some("gpu"), true).stdout).unwrap();
    assert_eq!(
        (&v["kernels"]["shape"], &v["kernels"]["sweep"]),
        (&"gpu".into(), &"lines".into())
    );
    let t = text(&info(Some("gpu"), false));
    assert!(
        t.contains("kernels on ") && t.contains("forced by FORESTCL_KERNELS"),
        "{t}"
    );
    let o = info(Some("fpga"), false);
    assert!(
        !o.status.success() && text(&o).contains("FORESTCL_KERNELS"),
        "{}",
        text(&o)
    );
}

#[test]
fn no_opencl_platform_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_forestcl"))
        .args(["info"])
        .env("OCL_ICD_VENDORS", dir.path())
        .env("OPENCL_VENDOR_PATH", dir.path())
        .output()
        .unwrap();
    let t = text(&o);
    assert!(!o.status.success());
    assert!(
        t.contains("no OpenCL platform") || t.contains("no usable OpenCL device"),
        "{t}"
    );
    assert!(!t.contains("panicked"), "{t}");
}

#[test]
fn basis_prints_json() {
    let dir = tempfile::tempdir().unwrap();
    let o = forestcl(&["lattice", "basis", "--dir", "0.2,-0.3,-1"], dir.path());
    assert!(o.status.success(), "{}", text(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let w: Vec<f64> = v["weights"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(v["indices"].as_array().unwrap().len(), 3);
    assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    assert_eq!(
        v["indices"][0], 6,
        "mostly downward light picks -z (index 6)"
    );
    let o = forestcl(&["lattice", "basis", "--dir", "0,0,0"], dir.path());
    assert!(!o.status.success());
}

#[test]
fn lattice_run_writes_a_numpy_array_and_a_report() {
    let dir = tempfile::tempdir().unwrap();
    let o = forestcl(
        &[
            "lattice",
            "run",
            "--size",
            "12",
            "--sigma-s",
            "0.5",
            "--sigma-a",
            "0.3",
            "--g",
            "-0.4",
            "--source",
            "beam:6",
            "--until-converged",
            "--out",
            "rho.npy",
            "--report",
            "conv.csv",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("converged"), "{}", text(&o));
    let (shape, rho) = forestcl::io::npy::read_f32(&dir.path().join("rho.npy")).unwrap();
    assert_eq!(shape, vec![12, 12, 12]);
    // Light enters at the top (z = 11) travelling -z: the top layer holds the beam.
    assert!(rho[5 + 12 * (5 + 12 * 11)] >= 1.0 && rho[5 + 12 * (5 + 12 * 3)] < 0.5);
    let csv = std::fs::read_to_string(dir.path().join("conv.csv")).unwrap();
    let all: Vec<&str> = csv.lines().collect();
    assert_eq!(
        all[0],
        "case,method,step,elapsed_s,residual,error,error_all"
    );
    assert!(dir.path().join("conv.svg").exists());
    // Both solvers are traced, each with its error falling below 1e-3.
    for method in ["time-stepping", "sweep"] {
        let rows: Vec<&str> = all[1..]
            .iter()
            .copied()
            .filter(|r| r.split(',').nth(1) == Some(method))
            .collect();
        assert!(rows.len() >= 3, "{method}: {} rows", rows.len());
        let err = |r: &str| -> f64 { r.split(',').nth(5).unwrap().parse().unwrap() };
        let (first_err, last_err) = (err(rows[0]), err(rows[rows.len() - 1]));
        assert!(
            last_err < first_err && last_err < 1e-3,
            "{method}: error {first_err} -> {last_err}"
        );
    }
    assert!(std::fs::read_to_string(dir.path().join("conv.svg"))
        .unwrap()
        .starts_with("<svg"));

    let o = forestcl(
        &[
            "lattice",
            "run",
            "--size",
            "9",
            "--sigma-s",
            "0.5",
            "--sigma-a",
            "0.5",
            "--steps",
            "5",
            "--boundary",
            "periodic",
            "--transport",
            "seed",
            "--out",
            "p.npy",
        ],
        dir.path(),
    );
    assert!(
        o.status.success() && text(&o).contains("5 steps"),
        "{}",
        text(&o)
    );
}

/// Every kernel `lattice run` can pick (in place with a ground and two materials; push, plain and
/// dense) writes the plain-Rust reference's density to 1e-5 relative (f32 sums in another order).
#[test]
fn lattice_run_layouts_and_materials_match_the_reference() {
    let dir = tempfile::tempdir().unwrap();
    let rho = |extra: &[&str], name: &str| {
        let mut args = vec![
            "lattice",
            "run",
            "--size",
            "10",
            "--sigma-s",
            "0.4",
            "--sigma-a",
            "0.3",
            "--g",
            "0.5",
            "--steps",
            "12",
            "--out",
            name,
        ];
        args.extend_from_slice(extra);
        let o = forestcl(&args, dir.path());
        assert!(o.status.success(), "{}", text(&o));
        forestcl::io::npy::read_f32(&dir.path().join(name))
            .unwrap()
            .1
    };
    let cases: &[&[&str]] = &[
        &[
            "--source",
            "ambient",
            "--ground",
            "0.3",
            "--wood",
            "0.2,0.6",
            "--wood-share",
            "0.4",
        ],
        &["--source", "beam:7", "--ground", "0.5"],
        &["--source", "beam:3", "--layout", "push"],
        &["--source", "beam:3", "--layout", "push-dense"],
    ];
    for (k, extra) in cases.iter().enumerate() {
        let cl = rho(extra, &format!("cl{k}.npy"));
        let mut r = extra.to_vec();
        r.retain(|a| !a.starts_with("push") && *a != "--layout");
        r.extend(["--backend", "reference"]);
        let reference = rho(&r, &format!("ref{k}.npy"));
        let d = common::rel_max_diff(&cl, &reference);
        assert!(d < 1e-5, "{extra:?}: {d:e}");
    }
    // A ground needs a held boundary with light coming in.
    let o = forestcl(
        &[
            "lattice",
            "run",
            "--sigma-s",
            "0.4",
            "--sigma-a",
            "0.3",
            "--ground",
            "0.3",
            "--steps",
            "1",
        ],
        dir.path(),
    );
    assert!(
        !o.status.success() && text(&o).contains("--ground needs"),
        "{}",
        text(&o)
    );
}

#[test]
fn bad_values_fail_clearly_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let base = ["lattice", "run", "--out", "bad.npy"];
    let cases: &[(&[&str], &str)] = &[
        (&["--sigma-s", "1.5", "--sigma-a", "0"], "sigma_s = 1.5"),
        (&["--sigma-s", "0.5", "--sigma-a", "-0.1"], "sigma_a = -0.1"),
        (
            &["--sigma-s", "0.5", "--sigma-a", "0", "--g", "1.2"],
            "g = 1.2",
        ),
        (&["--sigma-s", "1", "--sigma-a", "1"], "exceeds the limit 1"),
        (
            &["--sigma-s", "0.5", "--sigma-a", "0", "--nu", "2"],
            "nu = 2",
        ),
        (
            &["--sigma-s", "0.5", "--sigma-a", "0", "--source", "beam:19"],
            "beam:19",
        ),
        (
            &["--sigma-s", "0.5", "--sigma-a", "0", "--transport", "leaky"],
            "leaky",
        ),
        (
            &["--sigma-s", "0.5", "--sigma-a", "0", "--bogus"],
            "--bogus",
        ),
        (
            &["--sigma-s", "0.5", "--sigma-a", "0", "--size", "-3"],
            "-3",
        ),
        (
            &["--sigma-s", "0.5", "--sigma-a", "0", "--size", "2"],
            "lattice size",
        ),
    ];
    for (extra, want) in cases {
        let size: &[&str] = if extra.contains(&"--size") {
            &[]
        } else {
            &["--size", "8"]
        };
        let args: Vec<&str> = base
            .iter()
            .chain(size)
            .chain(extra.iter())
            .copied()
            .collect();
        let o = forestcl(&args, dir.path());
        let t = text(&o);
        assert!(!o.status.success(), "{extra:?} succeeded");
        assert!(t.contains(want), "{extra:?}: message lacks {want:?}: {t}");
        assert!(!t.contains("panicked"), "{extra:?}: {t}");
        assert!(
            !dir.path().join("bad.npy").exists(),
            "{extra:?} wrote output"
        );
    }
}

#[test]
fn bake_writes_file_preview_and_stats() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("cfg.toml"),
        "[bake]\nambient = false\n[bake.solver]\ntolerance = 1e-4\n",
    )
    .unwrap();
    let o = forestcl(
        &[
            "bake",
            "--size",
            "12",
            "--config",
            "cfg.toml",
            "-o",
            "b/crown.bake",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("18 solutions x 3 band(s)"),
        "{}",
        text(&o)
    );
    let bake = forestcl::bake::Bake::load(&dir.path().join("b/crown.bake")).unwrap();
    assert_eq!(bake.header.solutions, (1..19).collect::<Vec<_>>());
    assert!(
        dir.path().join("b/crown.preview.png").exists()
            && dir.path().join("b/crown.stats.csv").exists()
    );

    std::fs::write(
        dir.path().join("typo.toml"),
        "[bake]\nsize = 12\nambient_scal = 0.0\n",
    )
    .unwrap();
    let o = forestcl(
        &["bake", "--config", "typo.toml", "-o", "t.bake"],
        dir.path(),
    );
    let t = text(&o);
    assert!(
        !o.status.success()
            && t.contains("typo.toml")
            && t.contains("line 3")
            && t.contains("ambient"),
        "{t}"
    );
    assert!(!dir.path().join("t.bake").exists());
}

#[test]
fn negative_values_parse_and_are_refused_only_where_they_must_be_positive() {
    let dir = tempfile::tempdir().unwrap();
    // A negative azimuth is a bearing like any other; the sun below the horizon is allowed.
    let o = forestcl(
        &[
            "render",
            "--sun",
            "-30,-10",
            "--size",
            "24x16",
            "-o",
            "s.exr",
            "--cache",
            "c",
            "--no-preview",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", text(&o));
    for (flag, value, needle) in [
        ("--size", "-5x5", "negative: a whole number >= 1"),
        ("--sun", "-30,-95", "elevation"),
    ] {
        let o = forestcl(
            &["render", flag, value, "-o", "bad.exr", "--cache", "c"],
            dir.path(),
        );
        let t = text(&o);
        assert!(
            !o.status.success() && t.contains(needle) && !t.contains("unexpected argument"),
            "{t}"
        );
        assert!(!dir.path().join("bad.exr").exists());
    }
}

#[test]
fn bake_method_overrides_the_scene_and_keys_the_cache() {
    let dir = tempfile::tempdir().unwrap();
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let scene = std::fs::read_to_string(root.join("scenes/single.toml")).unwrap();
    std::fs::write(
        dir.path().join("s.toml"),
        format!("{scene}\n[bake]\nsize = 16\n"),
    )
    .unwrap();
    let bake = |extra: &[&str]| {
        let mut args = vec!["bake", "s.toml", "--cache", "c"];
        args.extend_from_slice(extra);
        let o = forestcl(&args, dir.path());
        assert!(o.status.success(), "{}", text(&o));
        text(&o)
    };
    assert!(bake(&["--method", "time-stepping"]).contains("catalpa: baked"));
    // The default (sweep) is another bake, not the cached time-stepping one.
    assert!(bake(&[]).contains("catalpa: baked"));
    assert!(bake(&["--method", "time-stepping"]).contains("catalpa: cached"));
    let files = std::fs::read_dir(dir.path().join("c"))
        .unwrap()
        .filter(|e| e.as_ref().unwrap().path().extension() == Some("bake".as_ref()))
        .count();
    assert_eq!(files, 2);
}
