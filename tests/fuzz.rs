//! Every reader fuzzed with a seeded mutator over valid files: bit flips, random bytes,
//! truncation, splices, deleted and repeated blocks, and numbers swapped for huge, negative,
//! zero or non-finite ones. Forestcl's binary files (bakes, compressed bakes, the coarse grid,
//! the reference state) are also mutated inside a resealed container (header length and
//! checksum made right again), so the mutations reach what is read after the checksum. Each
//! reader must return an error or a valid result: no panic, no input slower than a few
//! seconds, resident memory within the budget (FORESTCL_MEMORY_GB = 1 here).
//!
//! The suite runs a few seconds of it per reader; `scripts/fuzz.sh READER SECONDS` runs one
//! reader for longer. An input that fails is written to target/fuzz-failures/READER/ and kept
//! as a regression file under tests/data/fuzz/READER/, which the suite replays.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use forestcl::bake::{bake, Bake, BakeInput, Hash64};
use forestcl::compress::{Codec, CompressedBake, Precision};
use forestcl::config::BakeSettings;
use forestcl::pathtrace::accum::{Accum, RunKey};
use forestcl::pathtrace::CameraSampling;
use forestcl::random::SplitMix64;
use forestcl::scene::obj::{load_obj, ObjOptions};
use forestcl::solve::{Backend, TimeStepping};

/// Memory the fuzzed process may hold beyond the 1 GB budget (test harness, seeds).
const RSS_MARGIN: u64 = 1 << 30;
/// An input slower than this to read is reported (a vast but valid forest takes seconds).
const SLOW: Duration = Duration::from_secs(30);
/// An input still being read after this is a hang: the watchdog keeps it and aborts.
const HANG: Duration = Duration::from_secs(120);

#[derive(Clone, Copy, PartialEq)]
enum Kind {
    Text,
    Binary,
    /// A forestcl container: magic, version, header length, JSON header, payload, checksum.
    Container,
}

struct Reader {
    name: &'static str,
    kind: Kind,
    /// The fuzzed file's path (its folder holds what it refers to).
    path: PathBuf,
    seeds: Vec<Vec<u8>>,
    read: Box<dyn Fn(&Path) -> bool + Sync>,
}

fn ok<T>(r: forestcl::Result<T>) -> bool {
    r.is_ok()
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
fn readers(root: &Path) -> Vec<Reader> {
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

/// Values a number in a text file is swapped for.
const HOSTILE: &[&str] = &[
    "1e39",
    "-1e39",
    "1e308",
    "-1",
    "0",
    "-0",
    "nan",
    "inf",
    "4294967295",
    "18446744073709551615",
    "99999999999999999999",
    "2147483648",
    "1e-45",
    "0x10",
    "",
    "1.5",
    "65536",
    "1000000",
];

struct Mutator(SplitMix64);

impl Mutator {
    fn below(&mut self, n: usize) -> usize {
        (self.0.next_u64() % n.max(1) as u64) as usize
    }

    fn range(&mut self, len: usize) -> (usize, usize) {
        let a = self.below(len + 1);
        let b = a + self.below((len - a).min(64) + 1);
        (a, b)
    }

    /// One to four stacked mutations of `input`, splicing from `pool` at times.
    fn bytes(&mut self, input: &[u8], pool: &[Vec<u8>], text: bool) -> Vec<u8> {
        let mut v = input.to_vec();
        for _ in 0..1 + self.below(4) {
            let len = v.len();
            match self.below(if text { 9 } else { 7 }) {
                0 if len > 0 => {
                    let i = self.below(len);
                    v[i] ^= 1 << self.below(8);
                }
                1 if len > 0 => {
                    let i = self.below(len);
                    v[i] = self.0.next_u64() as u8;
                }
                2 => v.truncate(self.below(len + 1)),
                3 => {
                    let (a, b) = self.range(len);
                    v.drain(a..b);
                }
                4 => {
                    // A block repeated, up to a few thousand times.
                    let (a, b) = self.range(len);
                    let block = v[a..b].to_vec();
                    let times = [1, 2, 10, 1000, 5000][self.below(5)];
                    let at = self.below(v.len() + 1);
                    let rep: Vec<u8> = block
                        .iter()
                        .copied()
                        .cycle()
                        .take(block.len() * times)
                        .collect();
                    v.splice(at..at, rep);
                }
                5 => {
                    let other = &pool[self.below(pool.len())];
                    let (a, b) = self.range(other.len());
                    let at = self.below(len + 1);
                    let end = (at + self.below(64)).min(len);
                    v.splice(at..end, other[a..b].iter().copied());
                }
                6 if len > 0 => {
                    // Bytes that are special to parsers.
                    let i = self.below(len);
                    v[i] = [0u8, 0xFF, b'\n', b'"', b'[', b'=', b',', b'/', b'-', 0x80]
                        [self.below(10)];
                }
                _ => self.number(&mut v),
            }
        }
        v
    }

    /// A number in the text swapped for a hostile one.
    fn number(&mut self, v: &mut Vec<u8>) {
        let starts: Vec<usize> = (0..v.len())
            .filter(|&i| v[i].is_ascii_digit() && (i == 0 || !v[i - 1].is_ascii_alphanumeric()))
            .collect();
        if starts.is_empty() {
            return;
        }
        let a = starts[self.below(starts.len())];
        let mut b = a;
        while b < v.len()
            && (v[b].is_ascii_alphanumeric() || v[b] == b'.' || v[b] == b'-' || v[b] == b'+')
        {
            b += 1;
        }
        let h = HOSTILE[self.below(HOSTILE.len())];
        v.splice(a..b, h.bytes());
    }

    /// A container mutated: raw (the checksum mostly refuses it), or its header or payload
    /// mutated and the container resealed.
    fn container(&mut self, input: &[u8], pool: &[Vec<u8>]) -> Vec<u8> {
        let parts = (input.len() >= 24).then(|| {
            let hlen = u32::from_le_bytes(input[12..16].try_into().unwrap()) as usize;
            (16 + hlen <= input.len() - 8).then_some(hlen)
        });
        let Some(Some(hlen)) = parts else {
            return self.bytes(input, pool, false);
        };
        let (json, payload) = (&input[16..16 + hlen], &input[16 + hlen..input.len() - 8]);
        let (json, payload) = match self.below(10) {
            0..=2 => return self.bytes(input, pool, false),
            3..=7 => (self.bytes(json, &[json.to_vec()], true), payload.to_vec()),
            _ => {
                let mut p = payload.to_vec();
                if p.len() >= 4 && self.below(2) == 0 {
                    // A float made non-finite or huge.
                    let i = 4 * self.below(p.len() / 4);
                    let f = [f32::NAN, f32::INFINITY, -1.0, 3e38][self.below(4)];
                    p[i..i + 4].copy_from_slice(&f.to_le_bytes());
                } else {
                    p = self.bytes(&p, &[payload.to_vec()], false);
                }
                (json.to_vec(), p)
            }
        };
        let mut out = input[..12].to_vec();
        out.extend_from_slice(&(json.len() as u32).to_le_bytes());
        out.extend_from_slice(&json);
        out.extend_from_slice(&payload);
        let sum = xxhash_rust::xxh3::xxh3_64(&out);
        out.extend_from_slice(&sum.to_le_bytes());
        out
    }
}

fn resident_bytes() -> u64 {
    std::fs::read_to_string("/proc/self/statm")
        .ok()
        .and_then(|s| s.split_whitespace().nth(1)?.parse::<u64>().ok())
        .map_or(0, |pages| pages * 4096)
}

/// Reads `bytes` as `r`'s file; a description of the failure, if it failed.
fn check_one(r: &Reader, bytes: &[u8]) -> Option<String> {
    std::fs::write(&r.path, bytes).unwrap();
    let t = Instant::now();
    IN_READER.with(|f| f.set(true));
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| (r.read)(&r.path)));
    IN_READER.with(|f| f.set(false));
    let secs = t.elapsed();
    let rss = resident_bytes();
    match outcome {
        Err(e) => {
            let msg = e
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            Some(format!(
                "panicked{}: {msg}",
                PANIC_AT.with(|p| p.borrow().clone())
            ))
        }
        Ok(_) if secs > SLOW => Some(format!("took {:.1} s", secs.as_secs_f64())),
        Ok(_) if rss > (1 << 30) + RSS_MARGIN => Some(format!("resident memory {} MB", rss >> 20)),
        Ok(_) => None,
    }
}

/// `r` fuzzed for `seconds` from `seed`: inputs tried and failures (saved under
/// target/fuzz-failures).
fn fuzz(r: &Reader, seconds: f64, seed: u64) -> (usize, Vec<String>) {
    let saved = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("target/fuzz-failures")
        .join(r.name);
    // Milliseconds since `t0` at which the input being read started (0: none).
    let (t0, started, done) = (
        Instant::now(),
        std::sync::atomic::AtomicU64::new(0),
        std::sync::atomic::AtomicBool::new(false),
    );
    std::thread::scope(|sc| {
        sc.spawn(|| {
            use std::sync::atomic::Ordering::Relaxed;
            while !done.load(Relaxed) {
                std::thread::sleep(Duration::from_millis(200));
                let s = started.load(Relaxed);
                if s > 0
                    && (t0.elapsed().as_millis() as u64).saturating_sub(s) > HANG.as_millis() as u64
                {
                    let _ = std::fs::create_dir_all(&saved);
                    let keep = saved.join("hang");
                    let _ = std::fs::copy(&r.path, &keep);
                    eprintln!(
                        "{}: an input has been read for {HANG:?}: kept as {}",
                        r.name,
                        keep.display()
                    );
                    std::process::abort();
                }
            }
        });
        let mut m = Mutator(SplitMix64(seed));
        let (mut n, mut failures) = (0, Vec::new());
        while t0.elapsed().as_secs_f64() < seconds {
            let input = &r.seeds[m.below(r.seeds.len())];
            let bytes = match r.kind {
                Kind::Text => m.bytes(input, &r.seeds, true),
                Kind::Binary => m.bytes(input, &r.seeds, false),
                Kind::Container => m.container(input, &r.seeds),
            };
            n += 1;
            started.store(
                t0.elapsed().as_millis() as u64 + 1,
                std::sync::atomic::Ordering::Relaxed,
            );
            let why = check_one(r, &bytes);
            started.store(0, std::sync::atomic::Ordering::Relaxed);
            if let Some(why) = why {
                std::fs::create_dir_all(&saved).unwrap();
                let file = saved.join(format!("{:016x}", xxhash_rust::xxh3::xxh3_64(&bytes)));
                std::fs::write(&file, &bytes).unwrap();
                failures.push(format!("{}: {why} (input {})", r.name, file.display()));
                if failures.len() >= 5 {
                    break;
                }
            }
        }
        done.store(true, std::sync::atomic::Ordering::Relaxed);
        (n, failures)
    })
}

thread_local! {
    static IN_READER: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
    /// Where the last caught panic in a reader happened.
    static PANIC_AT: std::cell::RefCell<String> = const { std::cell::RefCell::new(String::new()) };
}

/// Quiet panics inside a reader (they are caught and reported with their input); the test's
/// own assertions still print.
fn quiet() {
    static HOOK: std::sync::Once = std::sync::Once::new();
    HOOK.call_once(|| {
        let default = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if IN_READER.with(|f| f.get()) {
                let at = info
                    .location()
                    .map(|l| format!(" at {}:{}", l.file(), l.line()));
                PANIC_AT.with(|p| *p.borrow_mut() = at.unwrap_or_default());
            } else {
                default(info)
            }
        }));
    });
    // SAFETY of the environment: set before any reader runs; every test here sets the same.
    std::env::set_var("FORESTCL_MEMORY_GB", "1");
}

#[test]
fn every_reader_survives_a_few_seconds_of_mutations() {
    quiet();
    let dir = tempfile::tempdir().unwrap();
    let seconds: f64 = std::env::var("FORESTCL_FUZZ_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1.5);
    let rs = readers(dir.path());
    for r in &rs {
        for s in &r.seeds {
            assert!(check_one(r, s).is_none(), "{}: a seed fails", r.name);
        }
    }
    let results: Vec<(usize, Vec<String>)> = std::thread::scope(|sc| {
        let handles: Vec<_> = rs
            .iter()
            .enumerate()
            .map(|(k, r)| sc.spawn(move || fuzz(r, seconds, 1 + k as u64)))
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    let total: usize = results.iter().map(|r| r.0).sum();
    let failures: Vec<&String> = results.iter().flat_map(|r| &r.1).collect();
    eprintln!(
        "fuzzed {total} inputs: {}",
        rs.iter()
            .zip(&results)
            .map(|(r, (n, _))| format!("{} {n}", r.name))
            .collect::<Vec<_>>()
            .join(", ")
    );
    assert!(
        failures.is_empty(),
        "{} failure(s):\n{}",
        failures.len(),
        failures
            .iter()
            .map(|s| s.as_str())
            .collect::<Vec<_>>()
            .join("\n")
    );
    assert!(
        results.iter().all(|r| r.0 > 10),
        "a reader ran too few inputs"
    );
}

#[test]
fn kept_failures_still_end_plainly() {
    quiet();
    let dir = tempfile::tempdir().unwrap();
    let kept = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/fuzz");
    let (mut replayed, mut failed) = (0, Vec::new());
    for r in readers(dir.path()) {
        let Ok(files) = std::fs::read_dir(kept.join(r.name)) else {
            continue;
        };
        for f in files {
            let f = f.unwrap().path();
            if let Some(why) = check_one(&r, &std::fs::read(&f).unwrap()) {
                failed.push(format!("{}: {why}", f.display()));
            }
            replayed += 1;
        }
    }
    eprintln!("replayed {replayed} kept input(s)");
    assert!(failed.is_empty(), "{}", failed.join("\n"));
}

/// `scripts/fuzz.sh READER SECONDS`: one reader (FORESTCL_FUZZ_READER) for FORESTCL_FUZZ_SECONDS.
#[test]
#[ignore]
fn fuzz_one_reader() {
    quiet();
    let name = std::env::var("FORESTCL_FUZZ_READER").expect("FORESTCL_FUZZ_READER");
    let seconds: f64 = std::env::var("FORESTCL_FUZZ_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(60.0);
    let seed: u64 = std::env::var("FORESTCL_FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    let dir = tempfile::tempdir().unwrap();
    let rs = readers(dir.path());
    let names: Vec<&str> = rs.iter().map(|r| r.name).collect();
    let r = rs
        .iter()
        .find(|r| r.name == name)
        .unwrap_or_else(|| panic!("no reader {name:?}; readers: {names:?}"));
    let (n, failures) = fuzz(r, seconds, seed);
    println!(
        "{name}: {n} inputs in {seconds} s, {} failure(s)",
        failures.len()
    );
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
