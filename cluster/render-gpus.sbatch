#!/usr/bin/env bash
# One frame on nodes of several GPUs, one rank per GPU (the paper's 4-GPU layout): each rank
# takes its own GPU by node-local rank (a CPU OpenCL device beside the GPUs is left out), and
# rank 0 gathers the tiles and writes the EXR and PNG.
# Usage: sbatch cluster/render-gpus.sbatch SCENE.toml OUT.exr [more forestcl render options]
#SBATCH --job-name=forestcl-render-gpus
#SBATCH --nodes=1
#SBATCH --gpus-per-node=4
#SBATCH --ntasks-per-node=4
#SBATCH --cpus-per-task=4
#SBATCH --time=00:30:00
#SBATCH --output=forestcl-render-gpus-%j.log
set -euo pipefail
scene=${1:?scene file}
out=${2:?output EXR}
shift 2
# Every rank must see every GPU of its node for the by-rank choice: no per-task GPU binding.
unset CUDA_VISIBLE_DEVICES ROCR_VISIBLE_DEVICES GPU_DEVICE_ORDINAL
export RAYON_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1}
# The bake cache must be on storage every node sees.
export FORESTCL_CACHE=${FORESTCL_CACHE:-$PWD/forestcl-cache}
# Equivalent without srun: mpirun -np 4 --map-by ppr:4:node:PE=4 --bind-to core forestcl render ...
srun --cpu-bind=cores --gpu-bind=none forestcl render "$scene" -o "$out" "$@"
