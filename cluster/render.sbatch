#!/usr/bin/env bash
# Multi-node MPI render of one frame: rank 0 gathers the tiles and writes the EXR and PNG.
# Usage: sbatch cluster/render.sbatch SCENE.toml OUT.exr [more forestcl render options]
#SBATCH --job-name=forestcl-render
#SBATCH --nodes=2
#SBATCH --ntasks-per-node=2
#SBATCH --cpus-per-task=8
#SBATCH --time=00:30:00
#SBATCH --output=forestcl-render-%j.log
set -euo pipefail
scene=${1:?scene file}
out=${2:?output EXR}
shift 2
# One OpenCL device per rank where a node has several (chosen by node-local rank); PoCL and
# rayon use the cores Slurm gave the task.
export POCL_MAX_PTHREAD_COUNT=${SLURM_CPUS_PER_TASK:-1}
export RAYON_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1}
# The bake cache must be on storage every node sees.
export FORESTCL_CACHE=${FORESTCL_CACHE:-$PWD/forestcl-cache}
srun --cpu-bind=cores forestcl render "$scene" -o "$out" "$@"
