#!/usr/bin/env bash
# Bake a scene's plant models (and its global grid) into the shared cache, the solves spread
# over all ranks. Later renders and animations load the bakes.
# Usage: sbatch cluster/bake.sbatch SCENE.toml
#SBATCH --job-name=forestcl-bake
#SBATCH --nodes=1
#SBATCH --ntasks-per-node=4
#SBATCH --cpus-per-task=4
#SBATCH --time=01:00:00
#SBATCH --output=forestcl-bake-%j.log
set -euo pipefail
scene=${1:?scene file}
export POCL_MAX_PTHREAD_COUNT=${SLURM_CPUS_PER_TASK:-1}
export RAYON_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1}
export FORESTCL_CACHE=${FORESTCL_CACHE:-$PWD/forestcl-cache}
srun --cpu-bind=cores forestcl bake "$scene"
