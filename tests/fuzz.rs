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

use std::path::Path;
use std::time::{Duration, Instant};

use forestcl::random::SplitMix64;

#[path = "fuzz/mutator.rs"]
mod mutator;
#[path = "fuzz/readers.rs"]
mod readers;

use mutator::Mutator;
use readers::{readers, Kind, Reader};

/// Memory the fuzzed process may hold beyond the 1 GB budget (test harness, seeds).
const RSS_MARGIN: u64 = 1 << 30;
/// An input slower than this to read is reported (a vast but valid forest takes seconds).
const SLOW: Duration = Duration::from_secs(30);
/// An input still being read after this is a hang: the watchdog keeps it and aborts.
const HANG: Duration = Duration::from_secs(120);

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
        Ok(Err(msg)) => unplaced(r, &msg).map(|why| format!("a refusal {why}: {msg}")),
        Ok(Ok(())) => None,
    }
}

/// Whether a refusal fails to say where its bad value came from: it must name a file of the
/// reader's folder (the file read, or one it refers to), and a text file's refusal the line,
/// unless it is about the file as a whole (empty, not UTF-8, no header, a missing file).
fn unplaced(r: &Reader, msg: &str) -> Option<String> {
    let dir = r.path.parent().unwrap();
    let names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .chain([r.path.file_name().unwrap().to_string_lossy().into_owned()])
        .collect();
    if !names.iter().any(|n| msg.contains(n.as_str())) {
        return Some("names no file".into());
    }
    let whole = [
        "empty",
        "UTF-8",
        "utf-8",
        "header",
        "No such file",
        "no triangles",
        "column",
        "instances = 0",
        "zero area",
    ];
    if r.kind == Kind::Text && !msg.contains("line ") && !whole.iter().any(|w| msg.contains(w)) {
        return Some("names no line".into());
    }
    None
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
