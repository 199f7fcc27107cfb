#!/usr/bin/env bash
# Fuzzes one reader for SECONDS: scripts/fuzz.sh READER SECONDS [SEED]
# Readers: obj mtl scene stem-map texture bake compressed grid state (tests/fuzz.rs).
# An input that fails is written to target/fuzz-failures/READER/; keep it under
# tests/data/fuzz/READER/ once fixed, so the suite replays it.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ $# -lt 2 ]; then
  echo "usage: scripts/fuzz.sh READER SECONDS [SEED]" >&2
  exit 2
fi
export FORESTCL_FUZZ_READER=$1 FORESTCL_FUZZ_SECONDS=$2 FORESTCL_FUZZ_SEED=${3:-1}
cargo test --locked --test fuzz -- --ignored --exact fuzz_one_reader --nocapture 2>&1 \
  | grep -v '^warning: /tmp/'
