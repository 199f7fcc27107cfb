//! Hostile input, generated case by case (issue 15): damaged OBJ and MTL files, scene values
//! out of range or not finite, broken stem maps, negative and non-finite command-line values,
//! outputs in the way, over-budget sizes. Each case runs the real binary in its own folder and
//! asserts either a refusal (non-zero exit, no panic, a message naming the file and line, or
//! the key or option, and nothing left behind) or success with every pixel written finite.

mod common;

use std::collections::BTreeSet;
use std::path::Path;

use common::text;

enum Expect {
    /// Non-zero exit; stderr holds every needle.
    Refused(Vec<String>),
    /// Exit 0; every EXR written is finite.
    Finite,
}

struct Case {
    name: String,
    files: Vec<(String, String)>,
    args: Vec<String>,
    env: Vec<(String, String)>,
    expect: Expect,
}

fn case(name: &str, files: &[(&str, &str)], args: &[&str], expect: Expect) -> Case {
    Case {
        name: name.into(),
        files: files
            .iter()
            .map(|(n, t)| (n.to_string(), t.to_string()))
            .collect(),
        args: args.iter().map(|a| a.to_string()).collect(),
        env: Vec::new(),
        expect,
    }
}

fn refused(needles: &[&str]) -> Expect {
    Expect::Refused(needles.iter().map(|n| n.to_string()).collect())
}

const TRI: &str = "mtllib m.mtl\nusemtl leaf\nv 0 0 0\nv 1 0 0\nv 0 0 1\nv 1 0 1\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\nf 2 4 3\n";
const MTL: &str = "newmtl leaf\nKd 0.2 0.5 0.1\nKs 0.05 0.05 0.05\nNs 20\n";

/// A small scene: one procedural model on a lattice of 16, a tiny frame.
fn scene(extra: &str) -> String {
    format!(
        "[[model]]\nname = \"a\"\npreset = \"small\"\n\n[[instance]]\nmodel = \"a\"\nposition = [0.0, 0.0, 0.0]\n\n[bake]\nsize = 16\n\n[output]\nsize = [16, 12]\n{extra}"
    )
}

/// A scene with `key = value` set in `table` (appended as its own table).
fn scene_value(table: &str, key: &str, value: &str) -> String {
    scene(&format!("\n[{table}]\n{key} = {value}\n"))
}

fn obj_cases() -> Vec<Case> {
    let mut v = Vec::new();
    let vox = |name: &str, obj: &str, mtl: &str, needles: &[&str]| {
        case(
            name,
            &[("m.obj", obj), ("m.mtl", mtl)],
            &["voxelize", "m.obj", "--out", "vox", "--size", "16"],
            refused(needles),
        )
    };
    // Every coordinate of a vertex, each non-finite, not a number, or past the f32 range the
    // models are stored in (obj_text's tests hold the exact messages).
    for (k, bad) in ["nan", "inf", "-inf", "1e999", "x", "1e39", "-3.5e38"]
        .iter()
        .enumerate()
    {
        for axis in 0..3 {
            let mut c = ["0", "0", "0"];
            c[axis] = bad;
            let obj = TRI.replacen("v 0 0 0", &format!("v {} {} {}", c[0], c[1], c[2]), 1);
            v.push(vox(
                &format!("obj vertex {k} axis {axis}"),
                &obj,
                MTL,
                &["m.obj", "line 3", "vertex coordinate"],
            ));
        }
    }
    for (name, obj, needles) in [
        (
            "face cut short",
            format!("{TRI}f 1 2\n"),
            vec!["m.obj", "line 12", "cut short"],
        ),
        (
            "face of one vertex",
            format!("{TRI}f 1\n"),
            vec!["m.obj", "line 12"],
        ),
        (
            "face index past the end",
            format!("{TRI}f 1 2 9\n"),
            vec!["m.obj", "line 12", "index 9"],
        ),
        (
            "negative index past the start",
            format!("{TRI}f -1 -2 -9\n"),
            vec!["m.obj", "line 12"],
        ),
        (
            "zero index",
            format!("{TRI}f 0 1 2\n"),
            vec!["m.obj", "line 12"],
        ),
        (
            "texture index past the end",
            format!("{TRI}f 1/7 2/2 3/3\n"),
            vec!["m.obj", "line 12", "texture coordinate"],
        ),
        (
            "vertex of two coordinates",
            TRI.replacen("v 1 0 0", "v 1 0", 1),
            vec!["m.obj", "line 4"],
        ),
        (
            "texture coordinate nan",
            TRI.replacen("vt 1 0", "vt nan 0", 1),
            vec!["m.obj", "line 8"],
        ),
        (
            "normal inf",
            format!("{TRI}vn 0 inf 1\n"),
            vec!["m.obj", "line 12", "normal"],
        ),
        (
            "only zero-area triangles",
            "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n".into(),
            vec!["m.obj", "zero area"],
        ),
        (
            "only polylines",
            "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 2 1 0\nl 1 2 3\n".into(),
            vec!["m.obj", "no triangles"],
        ),
        (
            "no faces",
            "v 0 0 0\nv 1 0 0\n".into(),
            vec!["m.obj", "no triangles"],
        ),
        ("empty file", String::new(), vec!["m.obj"]),
        (
            "missing MTL",
            TRI.replacen("mtllib m.mtl", "mtllib gone.mtl", 1),
            vec!["gone.mtl", "m.obj"],
        ),
    ] {
        v.push(vox(&format!("obj {name}"), &obj, MTL, &needles));
    }
    for (name, mtl, needles) in [
        (
            "Kd nan",
            "newmtl leaf\nKd nan 0.5 0.1\n",
            vec!["m.mtl", "line 2", "Kd"],
        ),
        (
            "Kd inf",
            "newmtl leaf\nKd 0.2 inf 0.1\n",
            vec!["m.mtl", "line 2", "Kd"],
        ),
        (
            "Kd negative",
            "newmtl leaf\nKd -0.2 0.5 0.1\n",
            vec!["m.mtl", "line 2", "Kd"],
        ),
        (
            "Kd above 1",
            "newmtl leaf\nKd 1.5 0.5 0.1\n",
            vec!["m.mtl", "line 2", "Kd"],
        ),
        (
            "Ks nan",
            "newmtl leaf\nKd 0.2 0.5 0.1\nKs nan 0 0\n",
            vec!["m.mtl", "line 3", "Ks"],
        ),
        (
            "Ks inf",
            "newmtl leaf\nKs inf inf inf\n",
            vec!["m.mtl", "line 2", "Ks"],
        ),
        (
            "Ns negative",
            "newmtl leaf\nNs -4\n",
            vec!["m.mtl", "line 2", "Ns"],
        ),
        (
            "Ns nan",
            "newmtl leaf\nNs nan\n",
            vec!["m.mtl", "line 2", "Ns"],
        ),
        (
            "d above 1",
            "newmtl leaf\nd 2\n",
            vec!["m.mtl", "line 2", "d"],
        ),
        (
            "Kd empty",
            "newmtl leaf\nKd\n",
            vec!["m.mtl", "line 2", "Kd"],
        ),
        (
            "missing texture",
            "newmtl leaf\nKd 0.2 0.5 0.1\nmap_d gone.png\n",
            vec!["gone.png"],
        ),
    ] {
        v.push(vox(&format!("mtl {name}"), TRI, mtl, &needles));
    }
    v
}

fn scene_cases() -> Vec<Case> {
    let mut v = Vec::new();
    let check = |name: &str, toml: String, needles: &[&str]| {
        let mut n = vec!["s.toml"];
        n.extend_from_slice(needles);
        case(
            name,
            &[("s.toml", &toml)],
            &["scene", "check", "s.toml"],
            refused(&n),
        )
    };
    for (table, key, value, needle) in [
        ("camera", "up", "[nan, 0.0, 1.0]", "camera.up"),
        ("camera", "position", "[inf, 0.0, 1.0]", "camera.position"),
        ("camera", "fov", "0.0", "camera.fov"),
        ("camera", "fov", "180.0", "camera.fov"),
        ("camera", "fov", "nan", "camera.fov"),
        ("sun", "elevation", "91.0", "sun.elevation"),
        ("sun", "elevation", "nan", "sun.elevation"),
        ("sun", "azimuth", "inf", "sun.azimuth"),
        ("sun", "intensity", "1e300", "sun.intensity"),
        ("sun", "intensity", "-1.0", "sun.intensity"),
        ("sun", "intensity", "nan", "sun.intensity"),
        ("sun", "colour", "[1.0, nan, 1.0]", "sun.colour"),
        ("sky", "colour", "[-1.0, 1.0, 1.0]", "sky.colour"),
        ("sky", "colour", "[1e9, 1.0, 1.0]", "sky.colour"),
        ("lighting", "ambient", "-1.0", "lighting.ambient"),
        ("lighting", "indirect", "nan", "lighting.indirect"),
        ("lighting", "grid_cell", "0.0", "lighting.grid_cell"),
        ("lighting", "grid_cell", "-2.0", "lighting.grid_cell"),
        ("ground", "albedo", "[2.0, 0.1, 0.1]", "ground.albedo"),
        ("ground", "albedo", "[nan, 0.1, 0.1]", "ground.albedo"),
        ("animation", "frames", "0", "animation.frames"),
        ("compression", "threshold", "-1.0", "compression.threshold"),
        ("solver", "tolerance", "0.0", "tolerance"),
    ] {
        let toml = if table == "camera" && key != "position" {
            scene(&format!(
                "\n[camera]\nposition = [5.0, 5.0, 2.0]\nlook_at = [0.0, 0.0, 1.0]\n{key} = {value}\n"
            ))
        } else if table == "camera" {
            scene(&format!(
                "\n[camera]\nlook_at = [0.0, 0.0, 1.0]\n{key} = {value}\n"
            ))
        } else if table == "solver" {
            scene(&format!("\n[bake.solver]\n{key} = {value}\n"))
        } else {
            scene_value(table, key, value)
        };
        let line = toml
            .lines()
            .position(|l| l.starts_with(&format!("{key} = {value}")))
            .map(|k| format!("line {}", k + 1))
            .unwrap();
        // Values the config types refuse while parsing, and ranges checked afterwards, both
        // name their line.
        v.push(check(
            &format!("scene {table}.{key} = {value}"),
            toml,
            &[&line, needle.rsplit('.').next().unwrap()],
        ));
    }
    let inst = |extra: &str| {
        scene(&format!(
            "\n[[instance]]\nmodel = \"a\"\nposition = [4.0, 0.0, 0.0]\n{extra}\n"
        ))
    };
    // Needles "@MARK" stand for the line on which MARK first appears.
    let lined = |toml: &str, needles: &[&str]| -> Vec<String> {
        needles
            .iter()
            .map(|n| match n.strip_prefix('@') {
                Some(m) => format!(
                    "line {}",
                    toml.lines().position(|l| l.contains(m)).expect("marker") + 1
                ),
                None => n.to_string(),
            })
            .collect()
    };
    for (name, toml, needles) in [
        ("instance position nan", inst("").replace("[4.0, 0.0, 0.0]", "[nan, 0.0, 0.0]"), vec!["instance[1].position", "@[nan, 0.0"]),
        ("instance yaw inf", inst("yaw = inf"), vec!["instance[1].yaw", "@yaw = inf"]),
        ("instance scale 0", inst("scale = 0.0"), vec!["instance[1].scale", "@scale = 0.0"]),
        ("instance scale negative", inst("scale = -1.0"), vec!["instance[1].scale", "@scale = -1.0"]),
        ("instance rotation axis zero", inst("rotation = { axis = [0.0, 0.0, 0.0], angle = 10.0 }"), vec!["rotation.axis", "@rotation ="]),
        ("instance of an unknown model", inst("").replace("model = \"a\"\nposition = [4.0", "model = \"b\"\nposition = [4.0"), vec!["instance[1].model", "@model = \"b\""]),
        ("model scale 0", scene("").replace("preset = \"small\"", "preset = \"small\"\nscale = 0.0"), vec!["model[0].scale", "@scale = 0.0"]),
        ("unknown key", scene("\n[sun]\nelevaton = 30.0\n"), vec!["elevaton"]),
        ("wrong type", scene("\n[sun]\nelevation = \"high\"\n"), vec!["@elevation = \"high\""]),
        ("output size 0", scene("").replace("size = [16, 12]", "size = [0, 12]"), vec!["output.size", "@size = [0, 12]"]),
        ("output spp 3", scene("\nspp = 3\n"), vec!["output.spp"]),
        ("poisson min_distance 0", scene("\n[[forest]]\nmodels = [\"a\"]\npoisson = { area = [[0.0, 0.0], [10.0, 10.0]], min_distance = 0.0 }\n"), vec!["forest[0].poisson", "@poisson ="]),
        ("poisson far too many stems", scene("\n[[forest]]\nmodels = [\"a\"]\npoisson = { area = [[0.0, 0.0], [1e6, 1e6]], min_distance = 0.01 }\n"), vec!["forest[0].poisson", "stems", "budget"]),
        ("grid cell too small for the scene", inst("").replace("[4.0, 0.0, 0.0]", "[3000.0, 0.0, 0.0]") + "\n[lighting]\ngrid_cell = 0.0001\n", vec!["lighting.grid_cell", "@grid_cell"]),
        ("not TOML", "[[model]\nname = ".into(), vec!["@[[model]"]),
    ] {
        let n = lined(&toml, &needles);
        let n: Vec<&str> = n.iter().map(|s| s.as_str()).collect();
        v.push(check(&format!("scene {name}"), toml.clone(), &n));
    }
    v
}

fn stem_map_cases() -> Vec<Case> {
    let forest = |csv: &str| {
        vec![
            (
                "s.toml".to_string(),
                "[[model]]\nname = \"a\"\npreset = \"small\"\n\n[[forest]]\nmodels = [\"a\"]\nstem_map = { file = \"stems.csv\" }\n".to_string(),
            ),
            ("stems.csv".to_string(), csv.to_string()),
        ]
    };
    let mut v = Vec::new();
    for (name, csv, needles) in [
        ("no x column", "east,north\n1,2\n", vec!["stems.csv", "x"]),
        (
            "x not a number",
            "x,y\n1,2\nabc,3\n",
            vec!["stems.csv", "line 3"],
        ),
        ("x nan", "x,y\n1,2\nnan,3\n", vec!["stems.csv", "line 3"]),
        ("y inf", "x,y\n1,inf\n", vec!["stems.csv", "line 2"]),
        (
            "negative height",
            "x,y,height\n1,2,-5\n",
            vec!["stems.csv", "line 2"],
        ),
        ("empty", "", vec!["stems.csv"]),
        ("missing file", "MISSING", vec!["stems.csv"]),
    ] {
        let mut files = forest(csv);
        if csv == "MISSING" {
            files.pop();
        }
        v.push(Case {
            name: format!("stem map {name}"),
            files,
            args: ["scene", "check", "s.toml"].map(String::from).to_vec(),
            env: Vec::new(),
            expect: refused(&needles),
        });
    }
    v
}

fn cli_cases() -> Vec<Case> {
    let mut v = Vec::new();
    let s = scene("");
    let with_scene = |name: &str, args: &[&str], needles: &[&str]| {
        case(name, &[("s.toml", &s)], args, refused(needles))
    };
    for (args, option) in [
        (vec!["render", "s.toml", "--spp", "-1"], "--spp"),
        (vec!["render", "s.toml", "--tile", "-8"], "--tile"),
        (vec!["render", "s.toml", "--seed", "-3"], "--seed"),
        (vec!["render", "s.toml", "--repeat", "-2"], "--repeat"),
        (vec!["render", "s.toml", "--size", "-5x5"], "--size"),
        (vec!["render", "s.toml", "--size", "0x5"], "--size"),
        (vec!["render", "s.toml", "--sun", "0,nan"], "--sun"),
        (vec!["render", "s.toml", "--sun", "-30,-95"], "--sun"),
        (vec!["render", "s.toml", "--memory-gb", "-1"], "--memory-gb"),
        (vec!["animate", "s.toml", "--frame", "0"], "--frame"),
        (vec!["animate", "s.toml", "--frame", "-1"], "--frame"),
        (vec!["animate", "s.toml", "--frames", "0-2"], "--frames"),
        (
            vec![
                "lattice",
                "run",
                "--size",
                "-4",
                "--sigma-s",
                "0",
                "--sigma-a",
                "0",
            ],
            "--size",
        ),
        (
            vec!["lattice", "run", "--sigma-s", "nan", "--sigma-a", "0"],
            "--sigma-s",
        ),
        (
            vec![
                "lattice",
                "run",
                "--sigma-s",
                "0.1",
                "--sigma-a",
                "0.1",
                "--tolerance",
                "-1",
            ],
            "--tolerance",
        ),
        (
            vec![
                "lattice",
                "run",
                "--sigma-s",
                "0.1",
                "--sigma-a",
                "0.1",
                "--steps",
                "-1",
            ],
            "--steps",
        ),
        (
            vec![
                "lattice",
                "run",
                "--sigma-s",
                "0.1",
                "--sigma-a",
                "0.1",
                "--max-steps",
                "-1",
            ],
            "--max-steps",
        ),
        (
            vec![
                "lattice",
                "run",
                "--sigma-s",
                "0.1",
                "--sigma-a",
                "0.1",
                "--g",
                "-1.5",
                "--steps",
                "1",
            ],
            "g",
        ),
        (vec!["lattice", "basis", "--dir", "nan,0,0"], "--dir"),
        (vec!["lattice", "basis", "--dir", "1,2"], "--dir"),
        (
            vec![
                "voxelize", "--preset", "small", "--out", "v", "--size", "-1",
            ],
            "--size",
        ),
        (
            vec![
                "voxelize", "--preset", "small", "--out", "v", "--scale", "-2",
            ],
            "--scale",
        ),
        (
            vec![
                "voxelize", "--preset", "small", "--out", "v", "--seed", "-1",
            ],
            "--seed",
        ),
        (vec!["reference", "s.toml", "--spp", "-1"], "--spp"),
        (
            vec!["reference", "s.toml", "--max-depth", "-1"],
            "--max-depth",
        ),
        (vec!["reference", "s.toml", "--time", "-1"], "--time"),
        (
            vec!["reference", "s.toml", "--checkpoint", "-1"],
            "--checkpoint",
        ),
        (
            vec!["reference", "s.toml", "--match-render", "-1"],
            "--match-render",
        ),
        (vec!["eval", "s.toml", "--spp", "-1"], "--spp"),
        (
            vec!["eval", "s.toml", "--elevations", "-10"],
            "--elevations",
        ),
        (vec!["eval", "s.toml", "--lights", "sun,moon"], "moon"),
        (
            vec!["plant", "--preset", "small", "-o", "p.obj", "--seed", "-1"],
            "--seed",
        ),
        (vec!["bake", "--size", "-1"], "--size"),
        (
            vec!["compress-report", "s.toml", "--repeat", "-1"],
            "--repeat",
        ),
    ] {
        let name = format!("cli {}", args.join(" "));
        let mut needles = vec![option];
        let checked_later =
            ["--frames", "--elevations"].contains(&option) || args.contains(&"-30,-95");
        if option.starts_with("--") && !checked_later {
            needles.push("invalid value");
        }
        v.push(with_scene(&name, &args, &needles));
    }
    // A minus sign where a value may be negative must parse.
    v.push(case(
        "cli lattice basis --dir -1,0,0 parses",
        &[],
        &["lattice", "basis", "--dir", "-1,0,0"],
        Expect::Finite,
    ));
    v.push(case(
        "cli render --sun -30,40 parses and renders",
        &[("s.toml", &s)],
        &["render", "s.toml", "--sun", "-30,40", "-o", "f.exr"],
        Expect::Finite,
    ));
    v
}

fn output_cases() -> Vec<Case> {
    let s = scene("");
    vec![
        case(
            "output named .png",
            &[("s.toml", &s)],
            &["render", "s.toml", "-o", "picture.png"],
            refused(&["picture.png", "EXR"]),
        ),
        case(
            "output's preview name is a folder",
            &[("s.toml", &s), ("x.png/keep", "")],
            &["render", "s.toml", "-o", "x.exr"],
            refused(&["x.png", "folder"]),
        ),
        case(
            "output is a folder",
            &[("s.toml", &s), ("x.exr/keep", "")],
            &["render", "s.toml", "-o", "x.exr"],
            refused(&["x.exr", "folder"]),
        ),
        case(
            "bake's statistics name is a folder: no bake or preview either",
            &[("b.stats.csv/keep", "")],
            &["bake", "--size", "8", "-o", "b.bake"],
            refused(&["b.stats.csv", "folder"]),
        ),
        case(
            "reference state's name is a folder: no EXR or PNG either",
            &[("s.toml", &s), ("r.exr.state/keep", "")],
            &[
                "reference",
                "s.toml",
                "--spp",
                "1",
                "--size",
                "8x6",
                "-o",
                "r.exr",
            ],
            refused(&["r.exr.state", "folder"]),
        ),
        case(
            "plant OBJ is a folder",
            &[("dir.obj/keep", "")],
            &[
                "plant",
                "--preset",
                "small",
                "-o",
                "dir.obj",
                "--no-preview",
            ],
            refused(&["dir.obj", "folder"]),
        ),
        Case {
            env: vec![("FORESTCL_MEMORY_GB".into(), "4".into())],
            ..case(
                "bake lattice over the memory budget",
                &[("s.toml", &s.replace("size = 16", "size = 1024"))],
                &["render", "s.toml", "-o", "f.exr"],
                refused(&[
                    "s.toml",
                    "line ",
                    "bake.size = 1024",
                    "model \"a\"",
                    "budget",
                    "lattice",
                ]),
            )
        },
        Case {
            env: vec![("FORESTCL_MEMORY_GB".into(), "0.001".into())],
            ..case(
                "frame over the memory budget",
                &[("s.toml", &s)],
                &["render", "s.toml", "-o", "f.exr", "--size", "4000x4000"],
                refused(&["4000x4000", "budget", "--size"]),
            )
        },
    ]
}

fn files_under(dir: &Path) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p.clone());
            }
            out.insert(p.strip_prefix(dir).unwrap().display().to_string());
        }
    }
    out
}

fn run(c: &Case, cache: &Path) -> Result<(), String> {
    let dir = tempfile::tempdir().unwrap();
    for (name, body) in &c.files {
        let p = dir.path().join(name);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        if !name.ends_with("/keep") {
            std::fs::write(&p, body).unwrap();
        }
    }
    let before = files_under(dir.path());
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_forestcl"));
    cmd.args(&c.args)
        .current_dir(dir.path())
        .env("FORESTCL_CACHE", cache)
        .env_remove("FORESTCL_MEMORY_GB");
    for (k, v) in &c.env {
        cmd.env(k, v);
    }
    let o = cmd.output().expect("run forestcl");
    let t = text(&o);
    let after = files_under(dir.path());
    let new: Vec<&String> = after.difference(&before).collect();
    if t.contains("panicked") || o.status.code().is_none() || o.status.code() == Some(101) {
        return Err(format!("panic or abort ({:?}): {t}", o.status));
    }
    if let Some(tmp) = after.iter().find(|f| f.contains(".tmp")) {
        return Err(format!("left a temporary {tmp}"));
    }
    match &c.expect {
        Expect::Refused(needles) => {
            if o.status.success() {
                return Err(format!("exit 0 where a refusal was expected: {t}"));
            }
            if let Some(n) = needles.iter().find(|n| !t.contains(n.as_str())) {
                return Err(format!("the message lacks {n:?}: {t}"));
            }
            if !new.is_empty() {
                return Err(format!("left {new:?} behind: {t}"));
            }
        }
        Expect::Finite => {
            if !o.status.success() {
                return Err(format!("failed: {t}"));
            }
            for f in new.iter().filter(|f| f.ends_with(".exr")) {
                let (_, _, px) =
                    forestcl::render::output::read_exr_rgba(&dir.path().join(f)).unwrap();
                if px.iter().flatten().any(|v| !v.is_finite()) {
                    return Err(format!("{f} holds non-finite pixels"));
                }
            }
        }
    }
    Ok(())
}

#[test]
fn hostile_inputs_are_refused_plainly_or_give_finite_results() {
    let cases: Vec<Case> = [
        obj_cases(),
        scene_cases(),
        stem_map_cases(),
        cli_cases(),
        output_cases(),
    ]
    .into_iter()
    .flatten()
    .collect();
    assert!(cases.len() >= 80, "{} cases", cases.len());
    let cache = tempfile::tempdir().unwrap();
    let failures: Vec<String> = cases
        .iter()
        .filter_map(|c| {
            run(c, cache.path())
                .err()
                .map(|e| format!("{}: {e}", c.name))
        })
        .collect();
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n\n")
    );
}

#[test]
fn temporaries_of_killed_runs_are_removed_by_the_next() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    std::fs::create_dir_all(&cache).unwrap();
    std::fs::write(dir.path().join("s.toml"), scene("")).unwrap();
    let run = |args: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_forestcl"))
            .args(args)
            .current_dir(dir.path())
            .env("FORESTCL_CACHE", &cache)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap()
    };
    // A real kill -9 part-way (wherever it lands), then temporaries of a dead process (a pid
    // above the kernel's limit) in the cache and the output folder.
    let mut child = run(&["render", "s.toml", "-o", "out/f.exr", "--size", "64x48"]);
    std::thread::sleep(std::time::Duration::from_millis(700));
    let _ = child.kill();
    let _ = child.wait();
    std::fs::create_dir_all(dir.path().join("out")).unwrap();
    for f in [
        cache.join(".a-0000.bake.tmp4000000000"),
        dir.path().join("out/.f.exr.tmp4000000001"),
        dir.path().join("out/.f.png.tmp4000000001"),
    ] {
        std::fs::write(f, b"half a file").unwrap();
    }
    let o = run(&["render", "s.toml", "-o", "out/f.exr"])
        .wait_with_output()
        .unwrap();
    assert!(o.status.success());
    let left: Vec<String> = files_under(dir.path())
        .into_iter()
        .filter(|f| f.contains(".tmp"))
        .collect();
    assert!(left.is_empty(), "temporaries left: {left:?}");
    assert!(dir.path().join("out/f.exr").exists() && dir.path().join("out/f.png").exists());
}
