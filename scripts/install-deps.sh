#!/usr/bin/env bash
# Installs the system packages forestcl needs on Debian 12 (docs/platform.md: PoCL 3.1, ocl-icd, Open MPI
# 4.1, libclang for rsmpi's bindgen). Needs root or sudo. Rust comes from rustup.
set -euo pipefail
PACKAGES=(pocl-opencl-icd ocl-icd-opencl-dev opencl-headers clinfo libopenmpi-dev openmpi-bin libclang-dev clang pkg-config shellcheck oclgrind)
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "installing: ${missing[*]}"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}"
fi
if ! command -v cargo >/dev/null 2>&1; then
  echo "cargo not found: install Rust with rustup (https://rustup.rs), then run this again" >&2
  exit 1
fi
