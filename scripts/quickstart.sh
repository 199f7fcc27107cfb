#!/usr/bin/env bash
# Quick start: install what is needed, build, and run the main job on the built-in default
# (a 128^3 bake of the built-in crown: 57 solves, a few minutes on 2 cores).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
source scripts/env.sh
cargo build --release --locked
target/release/forestcl info
target/release/forestcl bake "$@"
