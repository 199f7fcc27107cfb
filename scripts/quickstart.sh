#!/usr/bin/env bash
# Quick start: install what is needed, build, and run the main job on the built-in default:
# render the default forest (baking its four plant models and the global grid on first use,
# about half a minute on 2 cores; later runs load the bakes from the cache) to forestcl.exr and
# forestcl.png.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
source scripts/env.sh
cargo build --release --locked
target/release/forestcl info
target/release/forestcl render "$@"
