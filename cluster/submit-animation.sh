#!/usr/bin/env bash
# Submits a sun animation: the frame array, then the contact sheet once every frame is done.
# Usage: cluster/submit-animation.sh SCENE.toml OUTDIR [FRAMES (default 1-24)]
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
scene=${1:?scene file}
outdir=${2:?output folder}
frames=${3:-1-24}
mkdir -p "$outdir"
array=$(sbatch --parsable --array="$frames" "$here/animate-array.sbatch" "$scene" "$outdir")
sbatch --dependency="afterok:${array}" "$here/contact-sheet.sbatch" "$scene" "$outdir" "$frames"
echo "submitted frames as job $array, contact sheet after it"
