//! The kernels under a second, strict OpenCL implementation: Oclgrind, a simulator that reports
//! out-of-bounds accesses, data races, uninitialised values and API misuse (issue 15). Each run
//! is a real command on tiny inputs in its own process (the OpenCL platform is chosen per
//! process, through an ICD file naming Oclgrind's runtime); any report fails the test.
//! Skips, saying so, where Oclgrind is not installed (Debian package `oclgrind`).

mod common;

use std::path::Path;

const RUNTIME: &str = "/usr/lib/oclgrind/liboclgrind-rt-icd.so";

/// Runs forestcl under Oclgrind with `checks` (OCLGRIND_* switches) in `dir`.
fn under_oclgrind(dir: &Path, checks: &[&str], args: &[&str]) -> Result<(), String> {
    let icd = dir.join("icd");
    std::fs::create_dir_all(&icd).unwrap();
    std::fs::write(icd.join("oclgrind.icd"), format!("{RUNTIME}\n")).unwrap();
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_forestcl"));
    cmd.args(args)
        .current_dir(dir)
        .env("OCL_ICD_VENDORS", &icd)
        .env("FORESTCL_CACHE", dir.join("cache"))
        .env_remove("FORESTCL_DEVICE");
    for c in checks {
        cmd.env(c, "1");
    }
    let o = cmd.output().unwrap();
    let t = common::text(&o);
    let reports = t.matches("\tKernel: ").count();
    if !o.status.success() || reports > 0 || t.contains("Oclgrind - ") {
        return Err(format!(
            "{}: exit {:?}, {reports} reports:\n{}",
            args.join(" "),
            o.status.code(),
            &t[..t.len().min(4000)]
        ));
    }
    Ok(())
}

#[test]
fn kernels_pass_oclgrind() {
    if !Path::new(RUNTIME).exists() {
        eprintln!("skipped: Oclgrind is not installed ({RUNTIME}; Debian package oclgrind)");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let scene = "[[model]]\nname = \"a\"\npreset = \"small\"\n[[instance]]\nmodel = \"a\"\nposition = [0.0, 0.0, 0.0]\n\
                 [[instance]]\nmodel = \"a\"\nposition = [1.5, 0.0, 0.0]\n[bake]\nsize = 8\n[lighting]\nglobal = true\n\
                 [output]\nsize = [8, 6]\n";
    std::fs::write(dir.path().join("s.toml"), scene).unwrap();
    // The bakes (model and coarse grid, plain and compressed) made on the usual device first:
    // a bake under the simulator takes minutes.
    for extra in [&[][..], &["--compress", "on"][..]] {
        let mut args = vec![
            "render",
            "s.toml",
            "-o",
            "pocl.exr",
            "--no-preview",
            "--cache",
            "cache",
        ];
        args.extend_from_slice(extra);
        let o = common::forestcl(&args, dir.path());
        let o = if o.status.success() {
            o
        } else {
            panic!("{}", common::text(&o))
        };
        drop(o);
    }
    let all = [
        "OCLGRIND_CHECK_API",
        "OCLGRIND_DATA_RACES",
        "OCLGRIND_UNINITIALIZED",
    ];
    // The uninitialised-value plugin of Debian's Oclgrind 21.10 crashes on the trace and shade
    // kernels: they are checked for API misuse, races and out-of-bounds accesses.
    let no_uninit = &all[..2];
    let mut failures = Vec::new();
    // The runs below really use the simulator.
    let icd = dir.path().join("icd");
    std::fs::create_dir_all(&icd).unwrap();
    std::fs::write(icd.join("oclgrind.icd"), format!("{RUNTIME}\n")).unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_forestcl"))
        .args(["info"])
        .env("OCL_ICD_VENDORS", &icd)
        .output()
        .unwrap();
    assert!(
        common::text(&o).contains("Oclgrind"),
        "{}",
        common::text(&o)
    );
    for (checks, command) in [
        // The in-place steps (even, odd), the held faces and the density sums.
        (&all[..], "lattice run --size 8 --sigma-s 0.3 --sigma-a 0.2 --steps 4"),
        (
            &all[..],
            "lattice run --size 8 --sigma-s 0.5 --sigma-a 0.1 --g 0.6 --source ambient --until-converged --max-steps 12",
        ),
        // Closest and any-hit tracing, shading, plain bake sampling and the coarse grid.
        (no_uninit, "render s.toml -o og.exr --no-preview"),
        // Compressed bake sampling.
        (no_uninit, "render s.toml -o og.exr --no-preview --compress on"),
        // The reference path tracer's bounce kernel.
        (no_uninit, "reference s.toml --spp 2 --size 8x6 --max-depth 3 -o r.exr"),
    ] {
        let args: Vec<&str> = command.split_whitespace().collect();
        let t = std::time::Instant::now();
        let r = under_oclgrind(dir.path(), checks, &args);
        eprintln!(
            "{:.1} s under Oclgrind: {}",
            t.elapsed().as_secs_f64(),
            args.join(" ")
        );
        if let Err(e) = r {
            failures.push(e);
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}
