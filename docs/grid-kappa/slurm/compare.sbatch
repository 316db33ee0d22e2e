#!/bin/bash
# The paper's comparison grid as a Slurm job array, written by `bk-train compare --emit-slurm`.
# Submit:   sbatch docs/grid-kappa/slurm/compare.sbatch
# Then:     bk-train compare --out docs/grid-kappa --collect
# Relative paths here are relative to the folder `--emit-slurm` ran in: submit from there.
# Each task resumes its run folder under docs/grid-kappa (which every node must see) and
# caches its terminal evaluation there; a task that hits the time limit
# continues where it stopped when resubmitted (sbatch --array=K docs/grid-kappa/slurm/compare.sbatch).
# Tasks (SLURM_ARRAY_TASK_ID: method, seed):
#     0  rise seed 1
#     1  rise seed 2
#     2  rise seed 3
#     3  rise seed 4
#     4  rise seed 5
#SBATCH --job-name=bk-compare
#SBATCH --array=0-4
#SBATCH --cpus-per-task=2
#SBATCH --mem=8G
#SBATCH --time=24:00:00
#SBATCH --output=docs/grid-kappa/slurm-%A_%a.log
set -euo pipefail
: "${SLURM_ARRAY_TASK_ID:?set by Slurm (or by hand, to run one task here)}"
BK_TRAIN="${BK_TRAIN:-./target/release/bk-train}"
exec "$BK_TRAIN" compare --out 'docs/grid-kappa' --task "$SLURM_ARRAY_TASK_ID"
