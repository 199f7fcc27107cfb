#!/usr/bin/env bash
# Builds, on the development machine, what scripts/device-check.sh needs on a GPU machine that
# has no network and no Rust: device-kit/, packed as device-kit.tar.xz (both ignored by git;
# carry the archive), with
#   forestcl          the release binary, stripped
#   tests/NAME        the OpenCL test binaries (cargo test --no-run), stripped
#   benches/NAME      the render and bake benchmarks (cargo bench --no-run), stripped
#   lib/libOpenCL.so.1  this machine's OpenCL ICD loader, for a machine without one
#   BUILD_ROOT        this checkout's path: the binaries have it compiled in (scenes, outputs)
set -euo pipefail
cd "$(dirname "$0")/.."
kit=device-kit
tests=(opencl_layer kernel_vs_reference trace camera sweep physics batch stiff compress render reference)
benches=(render bake)
rm -rf "$kit"
mkdir -p "$kit/tests" "$kit/benches" "$kit/lib"
cargo build --release --locked
cp target/release/forestcl "$kit/forestcl"
# The executables cargo built, by target name, from its JSON messages.
executables() {
  python3 -c '
import json, sys
for line in sys.stdin:
    m = json.loads(line)
    kinds = m.get("target", {}).get("kind", [])
    if m.get("reason") == "compiler-artifact" and m.get("executable") and sys.argv[1] in kinds:
        print(m["target"]["name"], m["executable"])
' "$1"
}
args=()
for t in "${tests[@]}"; do args+=(--test "$t"); done
cargo test --locked --no-run --message-format=json "${args[@]}" | executables test |
  while read -r name exe; do cp "$exe" "$kit/tests/$name"; done
args=()
for b in "${benches[@]}"; do args+=(--bench "$b"); done
cargo bench --locked --no-run --message-format=json "${args[@]}" | executables bench |
  while read -r name exe; do cp "$exe" "$kit/benches/$name"; done
strip "$kit/forestcl" "$kit"/tests/* "$kit"/benches/*
loader=$(ldconfig -p | awk '/libOpenCL\.so\.1 /{print $NF; exit}')
if [ -n "$loader" ]; then cp -L "$loader" "$kit/lib/libOpenCL.so.1"; fi
pwd > "$kit/BUILD_ROOT"
for t in "${tests[@]}"; do [ -x "$kit/tests/$t" ] || { echo "device-kit: test binary $t was not built" >&2; exit 1; }; done
for b in "${benches[@]}"; do [ -x "$kit/benches/$b" ] || { echo "device-kit: benchmark $b was not built" >&2; exit 1; }; done
# Carried packed: the device machine takes at most 64 MiB of working tree.
tar -cJf "$kit.tar.xz" "$kit"
mb=$(du -sm "$kit.tar.xz" | cut -f1)
echo "device-kit: $kit/ packed into $kit.tar.xz, $mb MiB (${#tests[@]} test binaries, ${#benches[@]} benchmarks)"
if [ "$mb" -gt 40 ]; then
  echo "device-kit: $mb MiB leaves too little of the 64 MiB for the working tree" >&2
  exit 1
fi
