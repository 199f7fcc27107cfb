//! The fuzzed readers: each with its valid seed files, the folder they are read from, and
//! the call that reads them as forestcl does.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use forestcl::bake::{bake, Bake, BakeInput, Hash64};
use forestcl::compress::{Codec, CompressedBake, Precision};
use forestcl::config::BakeSettings;
use forestcl::pathtrace::accum::{Accum, RunKey};
use forestcl::pathtrace::CameraSampling;
use forestcl::scene::obj::{load_obj, ObjOptions};
use forestcl::solve::{Backend, TimeStepping};

#[derive(Clone, Copy, PartialEq)]
pub enum Kind {
    Text,
    Binary,
    /// A forestcl container: magic, version, header length, JSON header, payload, checksum.
    Container,
}

/// Reads the file as forestcl does: Ok, or the refusal as the user would read it.
pub type Read = Box<dyn Fn(&Path) -> Result<(), String> + Sync>;

pub struct Reader {
    pub name: &'static str,
    pub kind: Kind,
    /// The fuzzed file's path (its folder holds what it refers to).
    pub path: PathBuf,
    pub seeds: Vec<Vec<u8>>,
    pub read: Read,
}

fn ok<T>(r: forestcl::Result<T>) -> Result<(), String> {
    r.map(|_| ()).map_err(|e| e.to_string())
}

const OBJ: &str = "mtllib m.mtl\n\
o tree\n\
v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nv 1 1 1\nv 0.5 0.5 2\n\
vt 0 0\nvt 1 0\nvt 0 1\n\
vn 0 0 1\n\
g trunk\nusemtl bark\nf 1/1/1 2/2/1 3/3/1\nf 1 2 4\n\
g crown\nusemtl leaf\nf 4/1 5/2 6/3\nf -1 -2 -3\n";
const MTL: &str = "newmtl bark\nKd 0.3 0.2 0.1\nKs 0 0 0\nNs 10\n\
newmtl leaf\nKd 0.1 0.5 0.1\nKs 0.03 0.03 0.03\nNs 20\nd 1\nmap_Kd card.png\n";
const STEMS: &str =
    "x,y,species,dbh,height\n1.0,2.0,QUAL,30.5,18\n\"4.5\",-3,ACSA,12,\n\n7,8,QUAL,45.0,22.5\n";
const SCENE: &str = "[bake]\nsize = 12\n\n[[model]]\nname = \"a\"\npreset = \"small\"\nseed = 2\n\n\
[[model]]\nname = \"b\"\nobj = \"m.obj\"\nup = \"z\"\nscale = 2.0\n[model.materials]\nleaf = \"leaf\"\n\n\
[[instance]]\nmodel = \"a\"\nposition = [1.0, 2.0, 0.0]\nrotate = { axis = [0.0, 0.0, 1.0], degrees = 30.0 }\n\n\
[[forest]]\nmodels = [\"a\", \"b\"]\npoisson = { area = [[0.0, 0.0], [20.0, 20.0]], min_distance = 4.0 }\nseed = 3\n\n\
[ground]\nalbedo = [0.2, 0.2, 0.2]\n[sun]\nazimuth = 120.0\nelevation = 40.0\n[lighting]\nambient = 0.3\ngrid_cell = 2.0\n\
[compression]\nmode = \"auto\"\nbudget_mb = 64.0\n[output]\nsize = [64, 48]\n[animation]\nframes = 4\n";

fn png(w: u32, h: u32, alpha: bool) -> Vec<u8> {
    let mut out = std::io::Cursor::new(Vec::new());
    if alpha {
        let img = image::RgbaImage::from_fn(w, h, |x, y| {
            image::Rgba([40, 120, 30, if (x + y) % 3 == 0 { 0 } else { 255 }])
        });
        img.write_to(&mut out, image::ImageFormat::Png).unwrap();
    } else {
        let img = image::GrayImage::from_fn(w, h, |x, _| image::Luma([(x * 30) as u8]));
        img.write_to(&mut out, image::ImageFormat::Png).unwrap();
    }
    out.into_inner()
}

fn small_bake() -> Bake {
    let s = BakeSettings {
        size: 8,
        ..BakeSettings::default()
    };
    bake(
        &BakeInput::crown(8),
        &s,
        &mut TimeStepping::new(Backend::Reference),
        |_| {},
    )
    .unwrap()
}

fn state_key() -> RunKey {
    RunKey {
        scene: Hash64(7),
        width: 4,
        height: 3,
        seed: 1,
        max_depth: 4,
        sun_bits: [1.0f64.to_bits(), 2.0f64.to_bits()],
        camera: CameraSampling::Area,
    }
}

/// The readers, each with its seed files and folder under `root`.
pub fn readers(root: &Path) -> Vec<Reader> {
    let dir = |name: &str| {
        let d = root.join(name);
        std::fs::create_dir_all(&d).unwrap();
        d
    };
    let here = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut v = Vec::new();

    let d = dir("obj");
    std::fs::write(d.join("m.mtl"), MTL).unwrap();
    std::fs::write(d.join("card.png"), png(8, 8, true)).unwrap();
    v.push(Reader {
        name: "obj",
        kind: Kind::Text,
        path: d.join("m.obj"),
        seeds: vec![OBJ.into(), forestcl_plant_obj(&d)],
        read: Box::new(|p| ok(load_obj(p, &ObjOptions::default()))),
    });

    let d = dir("mtl");
    std::fs::write(d.join("m.obj"), OBJ).unwrap();
    std::fs::write(d.join("card.png"), png(8, 8, true)).unwrap();
    let obj = d.join("m.obj");
    v.push(Reader {
        name: "mtl",
        kind: Kind::Text,
        path: d.join("m.mtl"),
        seeds: vec![MTL.into()],
        read: Box::new(move |_| ok(load_obj(&obj, &ObjOptions::default()))),
    });

    let d = dir("scene");
    std::fs::write(d.join("m.obj"), OBJ).unwrap();
    std::fs::write(d.join("m.mtl"), MTL).unwrap();
    std::fs::write(d.join("card.png"), png(8, 8, true)).unwrap();
    std::fs::write(d.join("stems.csv"), STEMS).unwrap();
    let mut scenes = vec![SCENE.as_bytes().to_vec()];
    for f in [
        "default.toml",
        "canopy.toml",
        "plot2251.toml",
        "single.toml",
    ] {
        // Presets made small, so that a mutated scene is read in milliseconds.
        if let Ok(t) = std::fs::read_to_string(here.join("scenes").join(f)) {
            let t: String = t
                .lines()
                .map(|l| {
                    if l.trim_start().starts_with("preset") {
                        "preset = \"small\""
                    } else {
                        l
                    }
                })
                .collect::<Vec<_>>()
                .join("\n");
            scenes.push(t.replace("size = 128", "size = 12").into_bytes());
        }
    }
    v.push(Reader {
        name: "scene",
        kind: Kind::Text,
        path: d.join("s.toml"),
        seeds: scenes,
        read: Box::new(|p| ok(forestcl::pipeline::load_scene(Some(p)))),
    });

    let d = dir("stem-map");
    v.push(Reader {
        name: "stem-map",
        kind: Kind::Text,
        path: d.join("stems.csv"),
        seeds: vec![STEMS.into()],
        read: Box::new(|p| {
            ok(forestcl::scene::stem_map::read_stem_map(
                p,
                &BTreeMap::new(),
            ))
        }),
    });

    let d = dir("texture");
    v.push(Reader {
        name: "texture",
        kind: Kind::Binary,
        path: d.join("card.png"),
        seeds: vec![png(8, 8, true), png(5, 3, false)],
        read: Box::new(|p| ok(forestcl::scene::coverage::OpaqueMask::load(p))),
    });

    let b = small_bake();
    let d = dir("bake");
    let p = d.join("seed.bake");
    b.save(&p).unwrap();
    v.push(Reader {
        name: "bake",
        kind: Kind::Container,
        path: d.join("m.bake"),
        seeds: vec![std::fs::read(&p).unwrap()],
        read: Box::new(|p| ok(Bake::load(p))),
    });

    let d = dir("compressed");
    let dims =
        forestcl::lattice::grid::Dims::new(b.header.dims[0], b.header.dims[1], b.header.dims[2])
            .unwrap();
    let used = vec![true; forestcl::compress::blocks::count(dims)];
    let mut seeds = Vec::new();
    for (k, codec) in [(0.0, Precision::F16), (0.05, Precision::F32)]
        .into_iter()
        .enumerate()
    {
        let c = CompressedBake::with_blocks(
            &b,
            &used,
            Codec {
                threshold: codec.0,
                precision: codec.1,
            },
        )
        .unwrap();
        let p = d.join(format!("seed{k}.fclz"));
        c.save(&p).unwrap();
        seeds.push(std::fs::read(&p).unwrap());
    }
    v.push(Reader {
        name: "compressed",
        kind: Kind::Container,
        path: d.join("m.fclz"),
        seeds,
        read: Box::new(|p| ok(CompressedBake::load(p))),
    });

    let d = dir("grid");
    let p = d.join("seed.fclg");
    forestcl::global::file::write(&p, &[&b, &b]).unwrap();
    v.push(Reader {
        name: "grid",
        kind: Kind::Container,
        path: d.join("g.fclg"),
        seeds: vec![std::fs::read(&p).unwrap()],
        read: Box::new(|p| ok(forestcl::global::file::read(p))),
    });

    let d = dir("state");
    let p = d.join("seed.state");
    Accum::new(state_key()).save(&p).unwrap();
    let key = state_key();
    v.push(Reader {
        name: "state",
        kind: Kind::Container,
        path: d.join("r.exr.state"),
        seeds: vec![std::fs::read(&p).unwrap()],
        read: Box::new(move |p| ok(Accum::resume(p, &key))),
    });
    v
}

/// A procedural plant's OBJ export, as a second OBJ seed (materials as the exporter writes).
fn forestcl_plant_obj(dir: &Path) -> Vec<u8> {
    let out = dir.join("plant.obj");
    let p = forestcl::scene::plant::presets::preset("small").unwrap();
    let plant = forestcl::scene::plant::generate(&p, 1);
    match forestcl::scene::plant::export::write_obj(&plant, p.leaf_material(), &out) {
        Ok(()) => std::fs::read(&out).unwrap_or_else(|_| OBJ.into()),
        Err(_) => OBJ.into(),
    }
}
