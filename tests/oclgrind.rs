//! The kernels under a second, strict OpenCL implementation: Oclgrind, a simulator that reports
//! out-of-bounds accesses, data races, uninitialised values and API misuse (issue 15). Each run
//! is a real command on tiny inputs in its own process (the OpenCL platform is chosen per
//! process, through an ICD file naming Oclgrind's runtime); any report fails the test, quoted
//! with the right kernel source line. Skips, saying so, where Oclgrind is not installed (Debian
//! package `oclgrind`).

mod common;

use std::path::Path;

const RUNTIME: &str = "/usr/lib/oclgrind/liboclgrind-rt-icd.so";
const KERNEL_TOOL: &str = "/usr/bin/oclgrind-kernel";

/// Every check: API misuse, data races, uninitialised values (bounds are always checked).
const ALL: [&str; 3] = [
    "OCLGRIND_CHECK_API",
    "OCLGRIND_DATA_RACES",
    "OCLGRIND_UNINITIALIZED",
];

fn installed() -> bool {
    let ok = Path::new(RUNTIME).exists() && Path::new(KERNEL_TOOL).exists();
    if !ok {
        eprintln!("skipped: Oclgrind is not installed ({RUNTIME}; Debian package oclgrind)");
    }
    ok
}

/// Oclgrind's findings in a run's output: one per "\tKernel: " (kernel reports) plus runtime
/// API errors and fatal errors. Oclgrind itself exits 0 whatever it found.
fn count_reports(t: &str) -> usize {
    t.matches("\tKernel: ").count()
        + t.matches("Oclgrind - OpenCL runtime error").count()
        + t.matches("OCLGRIND FATAL ERROR").count()
}

/// Oclgrind quotes the text of line N of the whole program (generated prelude included) while
/// N counts lines of the kernel file named by the `#line` markers. Replaces each quote after
/// "At line N (column C) of FILE:" with line N of kernels/FILE, so a report shows its code.
fn attribute(report: &str, kernels: &Path) -> String {
    let mut out = Vec::new();
    let mut lines = report.lines();
    while let Some(l) = lines.next() {
        out.push(l.to_string());
        let Some(rest) = l.trim_start().strip_prefix("At line ") else {
            continue;
        };
        let (Some((n, _)), Some((_, file))) = (rest.split_once(' '), rest.split_once(" of "))
        else {
            continue;
        };
        let file = file.trim_end_matches(':');
        let real = n.parse::<usize>().ok().and_then(|n| {
            let text = std::fs::read_to_string(kernels.join(file)).ok()?;
            text.lines().nth(n.checked_sub(1)?).map(str::to_string)
        });
        if let Some(real) = real {
            lines.next(); // the simulator's quote of the wrong line
            out.push(format!("\t  {}   [kernels/{file}:{n}]", real.trim()));
        }
    }
    out.join("\n")
}

/// Runs forestcl under Oclgrind with `checks` (OCLGRIND_* switches) in `dir`; leading
/// `NAME=value` arguments are set in its environment instead.
fn under_oclgrind(dir: &Path, checks: &[&str], args: &[&str]) -> Result<(), String> {
    let vars: Vec<(&str, &str)> = args
        .iter()
        .map_while(|a| a.split_once('=').filter(|(k, _)| !k.starts_with('-')))
        .collect();
    let args = &args[vars.len()..];
    let icd = dir.join("icd");
    std::fs::create_dir_all(&icd).unwrap();
    std::fs::write(icd.join("oclgrind.icd"), format!("{RUNTIME}\n")).unwrap();
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_forestcl"));
    cmd.args(args)
        .current_dir(dir)
        .env("OCL_ICD_VENDORS", &icd)
        .env("FORESTCL_CACHE", dir.join("cache"))
        // Oclgrind 21.10's uninitialised-value plugin crashes (SIGSEGV) on the optimised trace
        // and shade kernels; unoptimised it runs them, and still finds planted faults
        // (docs/platform.md).
        .env("OCLGRIND_BUILD_OPTIONS", "-O0")
        .env_remove("FORESTCL_DEVICE")
        .env_remove("FORESTCL_KERNELS")
        .envs(vars.iter().copied());
    for c in checks {
        cmd.env(c, "1");
    }
    let t = std::time::Instant::now();
    let o = cmd.output().unwrap();
    eprintln!(
        "{:.1} s under Oclgrind: {}",
        t.elapsed().as_secs_f64(),
        args.join(" ")
    );
    let text = common::text(&o);
    let reports = count_reports(&text);
    if !o.status.success() || reports > 0 {
        let kernels = Path::new(env!("CARGO_MANIFEST_DIR")).join("kernels");
        let text = attribute(&text, &kernels);
        return Err(format!(
            "{}: exit {:?}, {reports} reports:\n{}",
            args.join(" "),
            o.status.code(),
            &text[..text.len().min(4000)]
        ));
    }
    Ok(())
}

/// Runs each command under every check and fails with all the reports found.
fn all_pass(dir: &Path, commands: &[&str]) {
    let failures: Vec<String> = commands
        .iter()
        .filter_map(|c| {
            let args: Vec<&str> = c.split_whitespace().collect();
            under_oclgrind(dir, &ALL, &args).err()
        })
        .collect();
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}

/// The harness can fail: a planted out-of-bounds write and uninitialised read in a tiny kernel
/// are reported by this Oclgrind, in the form `count_reports` counts, and `attribute` quotes
/// the kernel file's own line.
#[test]
fn harness_sees_planted_faults() {
    if !installed() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let src = "kernel void canary(global float *out) {\n    const uint i = get_global_id(0);\n    \
               float u[4];\n    u[0] = 1.0f;\n    out[i + 1] = u[i];\n}\n";
    std::fs::write(dir.path().join("canary.cl"), src).unwrap();
    std::fs::write(
        dir.path().join("canary.sim"),
        "canary.cl\ncanary\n4 1 1\n4 1 1\n<size=16 fill=0>\n",
    )
    .unwrap();
    let o = std::process::Command::new(KERNEL_TOOL)
        .args(["--uninitialized", "--data-races", "canary.sim"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    let t = common::text(&o);
    // Work-items 1-3 store uninitialised values; item 3 also writes past the end.
    assert!(t.contains("Invalid write of size 4"), "{t}");
    assert_eq!(count_reports(&t), 4, "{t}");
    // Quoted from the file named in the report, marked with file and line.
    let fixed = attribute(&t.replace("of input.cl:", "of canary.cl:"), dir.path());
    assert!(
        fixed.contains("out[i + 1] = u[i];   [kernels/canary.cl:5]"),
        "{fixed}"
    );
}

/// Both lattice layouts (in place: even and odd steps, the held faces, the ground, leaf+wood
/// nodes, the density sums, in both step shapes; push: periodic, fixed with its face hold, and
/// the dense baseline).
#[test]
fn lattice_kernels_pass_oclgrind() {
    if !installed() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let base = "lattice run --size 8 --sigma-s 0.3 --sigma-a 0.2";
    all_pass(
        dir.path(),
        &[
            &format!("{base} --steps 4"),
            &format!("{base} --g 0.6 --source ambient --until-converged --max-steps 12"),
            &format!("{base} --g 0.5 --source ambient --ground 0.3 --wood 0.2,0.6 --steps 4"),
            &format!("{base} --source beam:5 --ground 0.2 --steps 3"),
            &format!("{base} --boundary periodic --steps 3"),
            &format!("{base} --g 0.5 --source beam:3 --layout push --steps 3"),
            &format!("{base} --g 0.5 --source beam:3 --layout push-dense --steps 3"),
            // The GPU shape of in-place stepping: one node per work-item.
            &format!("FORESTCL_KERNELS=gpu {base} --steps 5"),
            &format!(
                "FORESTCL_KERNELS=gpu {base} --g 0.5 --source ambient --ground 0.3 --wood 0.2,0.6 --steps 4"
            ),
        ],
    );
}

/// The transport sweep: sources (one material and leaf+wood), the diagonals, rows and gathered
/// lanes (GPUs' line kernels) and planes (CPUs'), the uncollided start's march, the
/// ground's reflection and the on-device convergence reduction, on a lattice whose x extent
/// is not a whole number of lane groups.
#[test]
fn sweep_kernels_pass_oclgrind() {
    if !installed() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let base = "lattice run --size 11 --sigma-s 0.3 --sigma-a 0.2 --method sweep --max-steps 3";
    all_pass(
        dir.path(),
        &[
            &format!("{base} --g 0.6 --source ambient --transport seed --layout lines"),
            &format!("{base} --g 0.5 --source beam:13 --ground 0.3 --wood 0.2,0.6 --layout lines"),
            &format!("{base} --g 0.6 --source ambient --transport seed --layout planes"),
            &format!("{base} --g 0.5 --source beam:13 --ground 0.3 --wood 0.2,0.6 --layout planes"),
            // The uncollided start marched on the device: B_0's 18 beams, a +-x beam.
            &format!("{base} --source ambient --ground 0.3 --start uncollided --layout lines"),
            &format!("{base} --source beam:2 --start uncollided"),
        ],
    );
}

/// Closest and any-hit tracing, shadow rays, shading with plain and compressed bake sampling and
/// the coarse grid's light, and the reference path tracer's kernels.
#[test]
fn render_kernels_pass_oclgrind() {
    if !installed() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let scene = "[[model]]\nname = \"a\"\npreset = \"small\"\n[[instance]]\nmodel = \"a\"\nposition = [0.0, 0.0, 0.0]\n\
                 [[instance]]\nmodel = \"a\"\nposition = [1.5, 0.0, 0.0]\n[bake]\nsize = 8\n[lighting]\nglobal = true\n\
                 [output]\nsize = [8, 6]\n";
    std::fs::write(dir.path().join("s.toml"), scene).unwrap();
    // The bakes (model and coarse grid, plain and compressed) are made on the usual device
    // first: a bake under the simulator takes minutes, and its kernels are the lattice's above.
    for extra in [&[][..], &["--compress", "on"][..]] {
        let mut args = vec!["render", "s.toml", "-o", "pocl.exr", "--no-preview"];
        args.extend_from_slice(extra);
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_forestcl"))
            .args(&args)
            .current_dir(dir.path())
            .env("FORESTCL_CACHE", dir.path().join("cache"))
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", common::text(&o));
    }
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
    // --repeat 3: the later frames relight camera hits kept on the device (render::primary).
    all_pass(
        dir.path(),
        &[
            "render s.toml -o og.exr --no-preview --trace-stats",
            "render s.toml -o og.exr --no-preview --compress on",
            "render s.toml -o og.exr --no-preview --sun 0,-10",
            "render s.toml -o og.exr --no-preview --repeat 3",
            "reference s.toml --spp 2 --size 8x6 --max-depth 3 -o r.exr",
            // The GPU shape: one ray per work-item (kernels/trace1.cl, rt_sun_occluded1).
            "FORESTCL_KERNELS=gpu render s.toml -o og.exr --no-preview --repeat 2",
            "FORESTCL_KERNELS=gpu render s.toml -o og.exr --no-preview --compress on",
            "FORESTCL_KERNELS=gpu reference s.toml --spp 2 --size 8x6 --max-depth 3 -o r_gpu.exr",
        ],
    );
}
