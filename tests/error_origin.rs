//! Every refusal names where its bad value came from (issue 34). Every `Error` variant is
//! sorted, by an exhaustive match (a new variant does not compile until it is placed here),
//! into what a file's content causes, what a value given to a command or the API causes, and
//! what input cannot cause (the device, MPI, the program itself). Then each variant that input
//! can cause is produced from real hostile input through the readers forestcl uses, and its
//! message checked: a file's refusal names the file, and in a text file the line and the key
//! or keyword; a value's refusal names the value. tests/bad_input.rs runs the same rule through
//! the binary for command-line flags; tests/fuzz.rs checks it on every mutated input.

use std::path::Path;

use forestcl::bake::{bake, Bake, BakeInput};
use forestcl::config::BakeSettings;
use forestcl::error::Error;
use forestcl::solve::{Backend, TimeStepping};

#[derive(Debug, PartialEq)]
enum Origin {
    /// A file's content: the message names the file (and, for text, the line).
    File,
    /// A value given to a command or the API: the message names the value.
    Value,
    /// Not input: the device, MPI, or a fault of forestcl itself.
    Elsewhere,
}

/// The variant's name and origin. No wildcard arm: every variant is placed by hand.
fn origin(e: &Error) -> (&'static str, Origin) {
    use Origin::*;
    match e {
        Error::Invalid { .. } => ("Invalid", Value),
        Error::Unstable { .. } => ("Unstable", Value),
        Error::Unsupported { .. } => ("Unsupported", Value),
        Error::OverBudget { .. } => ("OverBudget", Value),
        Error::Io { .. } => ("Io", File),
        Error::BadFile { .. } => ("BadFile", File),
        Error::NotFinite { .. } => ("NotFinite", File),
        Error::Config { .. } => ("Config", File),
        Error::NoDevice { .. } => ("NoDevice", Elsewhere),
        Error::OpenCl { .. } => ("OpenCl", Elsewhere),
        Error::KernelBuild { .. } => ("KernelBuild", Elsewhere),
        Error::KernelMismatch { .. } => ("KernelMismatch", Elsewhere),
        Error::Mpi { .. } => ("Mpi", Elsewhere),
        Error::Rank { .. } => ("Rank", Elsewhere),
    }
}

/// The variants input can cause (kept beside [`origin`]; the test checks the two agree).
const FROM_INPUT: [&str; 8] = [
    "Invalid",
    "Unstable",
    "Unsupported",
    "OverBudget",
    "Io",
    "BadFile",
    "NotFinite",
    "Config",
];

const TRI: &str =
    "mtllib m.mtl\nusemtl leaf\nv 0 0 0\nv 1 0 0\nv 0 0 1\nv 1 0 1\nf 1 2 3\nf 2 4 3\n";
const MTL: &str = "newmtl leaf\nKd 0.2 0.5 0.1\n";

fn scene_with(extra: &str) -> String {
    format!("[[model]]\nname = \"a\"\npreset = \"small\"\n\n[[instance]]\nmodel = \"a\"\n{extra}")
}

/// One hostile input: files to write, how forestcl reads them, and what the refusal must say
/// ("@TEXT" stands for "line N" where N is the line of FILE holding TEXT: "@s.toml:fov").
struct Case {
    name: &'static str,
    files: Vec<(&'static str, String)>,
    read: fn(&Path) -> forestcl::Result<()>,
    needles: Vec<&'static str>,
}

fn load_scene(dir: &Path) -> forestcl::Result<()> {
    forestcl::pipeline::load_scene(Some(&dir.join("s.toml"))).map(|_| ())
}

fn load_obj(dir: &Path) -> forestcl::Result<()> {
    forestcl::scene::obj::load_obj(&dir.join("m.obj"), &Default::default()).map(|_| ())
}

fn load_bake(dir: &Path) -> forestcl::Result<()> {
    Bake::load(&dir.join("m.bake")).map(|_| ())
}

fn voxelize_obj(dir: &Path) -> forestcl::Result<()> {
    let m = forestcl::scene::obj::load_obj(&dir.join("m.obj"), &Default::default())?;
    forestcl::voxels::voxelize::voxelize(&m.mesh, 16).map(|_| ())
}

/// A valid bake file with one payload value set to NaN and its checksum made right again: a
/// file that reads back whole but holds a non-finite value.
fn nan_bake() -> String {
    let s = BakeSettings {
        size: 8,
        ..BakeSettings::default()
    };
    let b = bake(
        &BakeInput::crown(8),
        &s,
        &mut TimeStepping::new(Backend::Reference),
        |_| {},
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("b.bake");
    b.save(&p).unwrap();
    let mut bytes = std::fs::read(&p).unwrap();
    let end = bytes.len() - 8;
    bytes[end - 4..end].copy_from_slice(&f32::NAN.to_le_bytes());
    let sum = xxhash_rust::xxh3::xxh3_64(&bytes[..end]);
    bytes[end..].copy_from_slice(&sum.to_le_bytes());
    // Carried as text through the case table: every byte as one char, written back as bytes.
    bytes.iter().map(|&b| b as char).collect()
}

fn cases() -> Vec<Case> {
    let c = |name, files: Vec<(&'static str, String)>, read, needles| Case {
        name,
        files,
        read,
        needles,
    };
    vec![
        c("scene value out of range", vec![("s.toml", scene_with("\n[camera]\nposition = [5.0, 5.0, 2.0]\nlook_at = [0.0, 0.0, 1.0]\nfov = 0.0\n"))], load_scene, vec!["s.toml", "@s.toml:fov", "camera.fov"]),
        c("scene value of the wrong type", vec![("s.toml", scene_with("\n[sun]\nelevation = \"high\"\n"))], load_scene, vec!["s.toml", "@s.toml:elevation"]),
        c("scene unknown key", vec![("s.toml", scene_with("\n[sun]\nelevaton = 3.0\n"))], load_scene, vec!["s.toml", "@s.toml:elevaton", "elevaton"]),
        c("scene lattice size", vec![("s.toml", scene_with("\n[bake]\nsize = 1\n"))], load_scene, vec!["s.toml", "@s.toml:size = 1", "bake.size"]),
        c("model lattice size", vec![("s.toml", scene_with("").replace("preset = \"small\"", "preset = \"small\"\nlattice = 2"))], load_scene, vec!["s.toml", "@s.toml:lattice = 2", "model[0].lattice"]),
        c("forest over the memory budget", vec![("s.toml", scene_with("\n[[forest]]\nmodels = [\"a\"]\npoisson = { area = [[0.0, 0.0], [1e6, 1e6]], min_distance = 0.01 }\n"))], load_scene, vec!["s.toml", "@s.toml:poisson", "forest[0].poisson", "budget"]),
        c("scene model file missing", vec![("s.toml", "[[model]]\nname = \"a\"\nobj = \"gone.obj\"\n\n[[instance]]\nmodel = \"a\"\n".into())], load_scene, vec!["gone.obj"]),
        c("OBJ face past the vertices", vec![("m.obj", format!("{TRI}f 1 2 9\n")), ("m.mtl", MTL.into())], load_obj, vec!["m.obj", "@m.obj:f 1 2 9", "index 9"]),
        c("OBJ coordinate past f32", vec![("m.obj", TRI.replace("v 1 0 1", "v 1 1e39 1")), ("m.mtl", MTL.into())], load_obj, vec!["m.obj", "@m.obj:1e39", "f32"]),
        c("OBJ naming an MTL that is a folder", vec![("m.obj", TRI.replace("mtllib m.mtl", "mtllib sub")), ("sub/keep", String::new())], load_obj, vec!["m.obj", "@m.obj:mtllib", "sub"]),
        c("MTL colour out of range", vec![("m.obj", TRI.into()), ("m.mtl", MTL.replace("0.5", "1.5"))], load_obj, vec!["m.mtl", "@m.mtl:Kd", "Kd"]),
        c("MTL texture missing", vec![("m.obj", TRI.into()), ("m.mtl", format!("{MTL}map_Kd leaf.png\n"))], load_obj, vec!["m.mtl", "@m.mtl:map_Kd", "leaf.png"]),
        c("stem map not a number", vec![("s.toml", "[[model]]\nname = \"a\"\npreset = \"small\"\n\n[[forest]]\nmodels = [\"a\"]\nstem_map = { file = \"stems.csv\" }\n".into()), ("stems.csv", "x,y\n1,2\nabc,3\n".into())], load_scene, vec!["stems.csv", "@stems.csv:abc"]),
        c("model without triangles", vec![("m.obj", "v 0 0 0\n".into())], voxelize_obj, vec!["m.obj", "no triangles"]),
        c("bake file cut short", vec![("m.bake", "FCLB".into())], load_bake, vec!["m.bake"]),
        c("bake file holding NaN", vec![("m.bake", nan_bake())], load_bake, vec!["m.bake", "non-finite"]),
    ]
}

/// The needle as text: "@FILE:TEXT" becomes "line N".
fn needle(files: &[(&str, String)], n: &str) -> String {
    let Some(spec) = n.strip_prefix('@') else {
        return n.to_string();
    };
    let (file, text) = spec.split_once(':').unwrap();
    let body = &files.iter().find(|(f, _)| *f == file).expect(file).1;
    let line = body.lines().position(|l| l.contains(text)).expect(text) + 1;
    format!("line {line}")
}

#[test]
fn every_input_error_names_where_its_value_came_from() {
    let mut seen = std::collections::BTreeSet::new();
    let mut failures = Vec::new();
    for case in cases() {
        let dir = tempfile::tempdir().unwrap();
        for (name, body) in &case.files {
            let p = dir.path().join(name);
            std::fs::create_dir_all(p.parent().unwrap()).unwrap();
            if name.ends_with("/keep") {
                continue;
            }
            match name.ends_with(".bake") {
                true => std::fs::write(&p, body.chars().map(|c| c as u8).collect::<Vec<_>>()),
                false => std::fs::write(&p, body),
            }
            .unwrap();
        }
        let Err(e) = (case.read)(dir.path()) else {
            failures.push(format!("{}: read without an error", case.name));
            continue;
        };
        let (variant, from) = origin(&e);
        seen.insert(variant);
        let msg = e.to_string();
        if from == Origin::Elsewhere {
            failures.push(format!(
                "{}: {variant} is not an input error: {msg}",
                case.name
            ));
        }
        for n in &case.needles {
            let n = needle(&case.files, n);
            if !msg.contains(&n) {
                failures.push(format!("{}: {variant} lacks {n:?}: {msg}", case.name));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    // Every file variant is met by a case here; the value variants by bad_input.rs's
    // command-line cases, except those listed with the reason.
    for v in FROM_INPUT {
        let elsewhere = match v {
            "Invalid" => Some("values of flags: bad_input.rs's cli cases"),
            "Unstable" => Some("lattice parameters of `lattice run`: tests/stiff.rs"),
            "Unsupported" | "OverBudget" => Some("requests of commands: bad_input.rs"),
            _ => None,
        };
        assert!(
            seen.contains(v) || elsewhere.is_some(),
            "no case produces {v}"
        );
    }
}

#[test]
fn the_origins_agree_with_the_list_of_input_variants() {
    let samples = [
        Error::invalid("k", 1, "w"),
        Error::Unstable { detail: "d".into() },
        Error::Unsupported { detail: "d".into() },
        Error::OverBudget {
            what: "w".into(),
            needed: "n".into(),
            budget: "b".into(),
            hint: String::new(),
        },
        Error::io("p", std::io::Error::other("x")),
        Error::bad_file("p", "d"),
        Error::NotFinite {
            path: "p".into(),
            detail: "d".into(),
        },
        Error::Config {
            path: "p".into(),
            detail: "d".into(),
        },
        Error::NoDevice { detail: "d".into() },
        Error::Mpi { detail: "d".into() },
    ];
    for e in &samples {
        let (v, from) = origin(e);
        assert_eq!(FROM_INPUT.contains(&v), from != Origin::Elsewhere, "{v}");
    }
    // A file variant's message starts with its file: that is where users look first.
    for e in &samples {
        if origin(e).1 == Origin::File {
            assert!(e.to_string().starts_with("p:"), "{e}");
        }
    }
}
