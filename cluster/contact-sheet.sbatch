#!/usr/bin/env bash
# Assembles the animation's contact sheet from the rendered frames' PNG previews; submitted
# with a dependency on the frame array by submit-animation.sh.
#SBATCH --job-name=forestcl-sheet
#SBATCH --ntasks=1
#SBATCH --time=00:05:00
#SBATCH --output=forestcl-sheet-%j.log
set -euo pipefail
scene=${1:?scene file}
outdir=${2:?output folder}
frames=${3:-1-24}
forestcl animate "$scene" --frames "$frames" -o "$outdir/frame.####.exr" --sheet "$outdir/contact-sheet.png" --sheet-only
