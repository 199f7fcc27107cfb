#!/usr/bin/env bash
# Sun animation as a job array: task N renders frame N. Frames that exist are skipped, so a
# resubmitted array only renders what is missing. Bake first (bake.sbatch), or let the first
# task bake: tasks that start later load the cache.
# Usage: cluster/submit-animation.sh SCENE.toml OUTDIR   (submits this and the contact sheet)
#SBATCH --job-name=forestcl-frame
#SBATCH --array=1-24
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=8
#SBATCH --time=00:20:00
#SBATCH --output=forestcl-frame-%A_%a.log
set -euo pipefail
scene=${1:?scene file}
outdir=${2:?output folder}
export POCL_MAX_PTHREAD_COUNT=${SLURM_CPUS_PER_TASK:-1}
export RAYON_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1}
export FORESTCL_CACHE=${FORESTCL_CACHE:-$PWD/forestcl-cache}
forestcl animate "$scene" --frame "${SLURM_ARRAY_TASK_ID:?run as a job array}" -o "$outdir/frame.####.exr"
