#!/usr/bin/env bash
# Measures forestcl on a machine with an OpenCL GPU and no network, in at most 8 minutes:
#   scripts/device-check.sh OUTDIR [--allow-cpu]
# It lists the platforms and devices, runs the OpenCL test binaries against the GPU, runs the
# render protocol and the bake benchmark in their quick modes on the GPU (and on a CPU device
# where there is one), and writes OUTDIR/device-report.md and OUTDIR/device-check.csv.
# --allow-cpu runs the same on a CPU device when there is no GPU (to try the script itself).
#
# Carried from the build machine (scripts/device-kit.sh makes it): device-kit.tar.xz (or the
# unpacked device-kit/) with the
# release binary, the test and benchmark binaries, BUILD_ROOT and, for a machine without an
# ICD loader, lib/libOpenCL.so.1. The binaries read scenes/ from the checkout they were built
# in, so that path is linked to this checkout when it does not exist here.
set -uo pipefail
cd "$(dirname "$0")/.." || exit 2
out=${1:-}
allow_cpu=${2:-}
if [ -z "$out" ]; then
  echo "usage: scripts/device-check.sh OUTDIR [--allow-cpu]" >&2
  exit 2
fi
kit=device-kit
start=$(date +%s)
fail() { echo "device-check: $*" >&2; exit 2; }
if [ ! -d "$kit" ] && [ -e "$kit.tar.xz" ]; then
  tar -xJf "$kit.tar.xz" || fail "cannot unpack $kit.tar.xz"
fi

for f in "$kit/forestcl" "$kit/BUILD_ROOT" "$kit/benches/render" "$kit/benches/bake"; do
  [ -e "$f" ] || fail "missing $f: run scripts/device-kit.sh on the build machine and carry device-kit.tar.xz"
done
ls "$kit"/tests/* >/dev/null 2>&1 || fail "missing $kit/tests/: run scripts/device-kit.sh on the build machine"
mkdir -p "$out" || fail "cannot create $out"
out=$(cd "$out" && pwd)

# The OpenCL ICD loader, and a vendor file for a driver whose package did not install one.
if ! ldconfig -p | grep -q 'libOpenCL\.so\.1 '; then
  [ -e "$kit/lib/libOpenCL.so.1" ] || fail "no OpenCL ICD loader (libOpenCL.so.1) here or in $kit/lib"
  export LD_LIBRARY_PATH="$PWD/$kit/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
fi
if ! ls /etc/OpenCL/vendors/*.icd >/dev/null 2>&1 && [ -z "${OCL_ICD_VENDORS:-}" ]; then
  drivers=$(ldconfig -p | awk '/libnvidia-opencl\.so\.1 |libamdocl64\.so /{print $1}' | sort -u)
  if [ -n "$drivers" ]; then
    mkdir -p "$out/icd"
    for d in $drivers; do echo "$d" >"$out/icd/${d%%.so*}.icd"; done
    export OCL_ICD_VENDORS="$out/icd"
  fi
fi

root=$(cat "$kit/BUILD_ROOT")
if [ "$root" != "$PWD" ] && [ ! -e "$root" ]; then
  if ! { mkdir -p "$(dirname "$root")" && ln -s "$PWD" "$root"; }; then
    fail "cannot link $root to this checkout"
  fi
fi

fc="$PWD/$kit/forestcl"
timeout 60 "$fc" info >"$out/devices.txt" 2>&1
timeout 60 "$fc" info --json >"$out/devices.json" 2>>"$out/devices.txt" ||
  fail "forestcl info found no usable OpenCL device: $(tr '\n' ' ' <"$out/devices.txt")"
cat "$out/devices.txt"
# "index" of each device object with "cpu":false (GPUs, accelerators), and of CPU devices.
devices=$(sed 's/},{/}\n{/g' "$out/devices.json")
gpus=$(echo "$devices" | grep '"cpu":false' | grep -o '"index":[0-9]*' | cut -d: -f2)
cpus=$(echo "$devices" | grep '"cpu":true' | grep -o '"index":[0-9]*' | cut -d: -f2)
gpu=$(echo "$gpus" | head -n 1)
cpu=$(echo "$cpus" | head -n 1)
if [ -z "$gpu" ]; then
  if [ "$allow_cpu" != "--allow-cpu" ] || [ -z "$cpu" ]; then
    fail "no OpenCL GPU found (devices: $(tr '\n' ' ' <"$out/devices.txt"))"
  fi
  gpu=$cpu
  cpu=""
  echo "device-check: no GPU; --allow-cpu: measuring device $gpu instead"
fi
name() { echo "$devices" | grep "\"index\":$1[,}]" | grep -o '"name":"[^"]*"' | cut -d'"' -f4; }

csv="$out/device-check.csv"
echo "kind,name,device,shape,seconds,status,detail" >"$csv"
elapsed() { echo $(($(date +%s) - start)); }
# pass, timeout (timeout's 124) or fail, from an exit status.
status_of() {
  case $1 in
    0) echo pass ;;
    124) echo timeout ;;
    *) echo fail ;;
  esac
}

# The OpenCL tests against the GPU: none started after 150 s, each at most 90 s.
for t in "$kit"/tests/*; do
  n=$(basename "$t")
  if [ "$(elapsed)" -gt 150 ]; then
    echo "test,$n,$gpu,device,0,skipped,time budget spent" >>"$csv"
    continue
  fi
  t0=$(date +%s)
  FORESTCL_DEVICE=$gpu timeout 90 "$t" --test-threads=2 >"$out/test-$n.log" 2>&1
  rc=$?
  result=$(grep -h '^test result' "$out/test-$n.log" | tail -n 1 | sed 's/,/;/g')
  status=$(status_of $rc)
  echo "test,$n,$gpu,device,$(($(date +%s) - t0)),$status,$result" >>"$csv"
  echo "test $n: $status ($result)"
done

# Quick benchmarks: the GPU in its own shape and forced to the CPU shape, and a CPU device.
bench() { # NAME DEVICE SHAPE LIMIT ARGS...
  local b=$1 d=$2 shape=$3 limit=$4
  shift 4
  local t0 log="$out/bench-$b-$d-$shape.log"
  t0=$(date +%s)
  touch "$out/.bench-start"
  (cd "$root" && FORESTCL_DEVICE=$d FORESTCL_KERNELS=$shape FORESTCL_BENCH_QUICK=1 \
    timeout "$limit" "$PWD/$kit/benches/$b" --bench "$@") >"$log" 2>&1
  local rc=$?
  local status
  status=$(status_of $rc)
  echo "bench,$b,$d,$shape,$(($(date +%s) - t0)),$status,$(tail -n 1 "$log" | sed 's/,/;/g')" >>"$csv"
  echo "bench $b on device $d ($shape shape): $status"
  # The CSVs this run wrote (target/bench holds older ones too).
  find "$root/target/bench" -name '*.csv' -newer "$out/.bench-start" 2>/dev/null |
    while read -r f; do cp "$f" "$out/$b-$d-$shape-$(basename "$f")"; done
}
# Within 8 minutes in all: tests end by 240 s, the render protocol 120 s, then up to three
# bake runs of 75 s while fewer than 400 s have passed.
bench render "$gpu" gpu 120
bench bake "$gpu" gpu 75 --quick
if [ "$(elapsed)" -lt 400 ]; then bench bake "$gpu" cpu 75 --quick; fi
if [ -n "$cpu" ] && [ "$(elapsed)" -lt 400 ]; then bench bake "$cpu" cpu 75 --quick; fi

{
  echo "# forestcl device check"
  echo
  echo "Run $(date -u +%Y-%m-%dT%H:%MZ) in $(elapsed) s on $(uname -n). Measured device: $gpu ($(name "$gpu"))."
  echo
  echo '## Devices'
  echo
  echo '```'
  cat "$out/devices.txt"
  echo '```'
  echo
  echo '## Tests and benchmarks'
  echo
  echo '| kind | name | device | shape | seconds | status | detail |'
  echo '|---|---|---|---|---|---|---|'
  tail -n +2 "$csv" | sed 's/^/| /; s/,/ | /g; s/$/ |/'
  echo
  echo '## Benchmark output (last lines)'
  for l in "$out"/bench-*.log; do
    [ -e "$l" ] || continue
    echo
    echo "### $(basename "$l")"
    echo
    echo '```'
    tail -n 25 "$l"
    echo '```'
  done
} >"$out/device-report.md"
echo "device-check: wrote $out/device-report.md and $csv in $(elapsed) s"
grep -q ',fail,' "$csv" && exit 1
exit 0
