//! Every kernel's argument list has one source, checked without a device: the OpenCL C
//! declarations, read from the program's preprocessed source (clang -E, so kernels made by
//! macros and shared argument macros such as RT_TRACE_ARGS are seen as the compiler sees
//! them), against the host signatures the layers register (forestcl::kernels::signatures).

use std::collections::BTreeMap;
use std::process::Command;

use forestcl::kernels::{full_source, signatures};

/// Kernel name -> `(argument name, type as the compiler reports it)`, in order.
fn declared(text: &str) -> BTreeMap<String, Vec<(String, String)>> {
    let mut out = BTreeMap::new();
    let mut rest = text;
    while let Some(k) = rest.find("kernel void ") {
        let before = rest[..k].chars().last();
        let after = &rest[k + "kernel void ".len()..];
        rest = after;
        if before.is_some_and(|c| c.is_alphanumeric()) {
            continue;
        }
        let Some(open) = after.find('(') else { break };
        let name = after[..open].trim().to_string();
        let mut depth = 0;
        let mut close = open;
        for (i, c) in after[open..].char_indices() {
            match c {
                '(' => depth += 1,
                ')' => {
                    depth -= 1;
                    if depth == 0 {
                        close = open + i;
                        break;
                    }
                }
                _ => {}
            }
        }
        let args = after[open + 1..close]
            .split(',')
            .filter(|a| !a.trim().is_empty() && a.trim() != "void")
            .map(argument)
            .collect();
        out.insert(name, args);
    }
    out
}

/// `global const float *restrict rays` -> ("rays", "float*").
fn argument(decl: &str) -> (String, String) {
    const QUALIFIERS: &[&str] = &[
        "global",
        "__global",
        "constant",
        "__constant",
        "local",
        "__local",
        "private",
        "__private",
        "const",
        "restrict",
        "__restrict",
        "volatile",
    ];
    let spaced = decl.replace('*', " * ");
    let words: Vec<&str> = spaced
        .split_whitespace()
        .filter(|w| !QUALIFIERS.contains(w))
        .collect();
    let (name, ty) = words.split_last().expect("an argument has a name");
    (name.to_string(), ty.concat())
}

fn preprocessed() -> Option<String> {
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path().join("forestcl.cl");
    std::fs::write(&src, full_source()).unwrap();
    let out = match Command::new("clang")
        .args(["-E", "-P", "-x", "cl", "-cl-std=CL1.2"])
        .arg(&src)
        .output()
    {
        Ok(o) => o,
        Err(e) => {
            eprintln!("skipped: clang (scripts/install-deps.sh installs it) could not be run: {e}");
            return None;
        }
    };
    assert!(
        out.status.success(),
        "clang -E failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    Some(String::from_utf8(out.stdout).unwrap())
}

#[test]
fn every_kernel_declaration_matches_its_host_signature() {
    let Some(text) = preprocessed() else { return };
    let cl = declared(&text);
    assert!(cl.len() > 20, "too few kernels found: {:?}", cl.keys());
    let mut problems = Vec::new();
    let mut host = BTreeMap::new();
    for sig in signatures() {
        let args: Vec<(String, String)> = sig
            .args
            .iter()
            .map(|(n, t)| (n.to_string(), t.replace(' ', "")))
            .collect();
        if let Some(other) = host.insert(sig.name, args.clone()) {
            if other != args {
                problems.push(format!("{}: two different host signatures", sig.name));
            }
        }
        match cl.get(sig.name) {
            None => problems.push(format!(
                "{}: a host signature but no kernel in kernels/*.cl",
                sig.name
            )),
            Some(decl) if *decl != args => problems.push(format!(
                "{}: the kernel takes {decl:?}, the host passes {args:?}",
                sig.name
            )),
            _ => {}
        }
    }
    for name in cl.keys() {
        if !host.contains_key(name.as_str()) {
            problems.push(format!(
                "{name}: a kernel with no host signature registered in src/kernels.rs"
            ));
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn the_reader_sees_qualifiers_pointers_and_shared_macros() {
    let text = "#define ARGS global const float *restrict rays, const uint n\n\
                kernel void k(ARGS, global RtBake *bakes, constant RtScene *sc) {}\n\
                inline void not_a_kernel(int x) {}\n";
    // As clang -E leaves it: the macro expanded.
    let expanded = text.replace("ARGS,", "global const float *restrict rays, const uint n,");
    let d = declared(&expanded);
    assert_eq!(d.len(), 1);
    let want: Vec<(String, String)> = [
        ("rays", "float*"),
        ("n", "uint"),
        ("bakes", "RtBake*"),
        ("sc", "RtScene*"),
    ]
    .iter()
    .map(|(a, b)| (a.to_string(), b.to_string()))
    .collect();
    assert_eq!(d["k"], want);
}
