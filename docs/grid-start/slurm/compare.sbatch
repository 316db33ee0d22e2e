#!/bin/bash
# The paper's comparison grid as a Slurm job array, written by `bk-train compare --emit-slurm`.
# Submit:   sbatch docs/grid-start/slurm/compare.sbatch
# Then:     bk-train compare --out docs/grid-start --collect
# Relative paths here are relative to the folder `--emit-slurm` ran in: submit from there.
# Each task resumes its run folder under docs/grid-start (which every node must see) and
# caches its terminal evaluation there; a task that hits the time limit
# continues where it stopped when resubmitted (sbatch --array=K docs/grid-start/slurm/compare.sbatch).
# Tasks (SLURM_ARRAY_TASK_ID: method, seed):
#     0  rise seed 1
#     1  rise seed 2
#     2  rise seed 3
#     3  rise seed 4
#     4  rise seed 5
#     5  lp seed 1
#     6  lp seed 2
#     7  lp seed 3
#     8  lp seed 4
#     9  lp seed 5
#    10  no-ranking seed 1
#    11  no-ranking seed 2
#    12  no-ranking seed 3
#    13  no-ranking seed 4
#    14  no-ranking seed 5
#    15  no-feedback seed 1
#    16  no-feedback seed 2
#    17  no-feedback seed 3
#    18  no-feedback seed 4
#    19  no-feedback seed 5
#    20  direct seed 1
#    21  direct seed 2
#    22  direct seed 3
#    23  direct seed 4
#    24  direct seed 5
#    25  direct-eval seed 1
#    26  direct-eval seed 2
#    27  direct-eval seed 3
#    28  direct-eval seed 4
#    29  direct-eval seed 5
#SBATCH --job-name=bk-compare
#SBATCH --array=0-29
#SBATCH --cpus-per-task=2
#SBATCH --mem=8G
#SBATCH --time=24:00:00
#SBATCH --output=docs/grid-start/slurm-%A_%a.log
set -euo pipefail
: "${SLURM_ARRAY_TASK_ID:?set by Slurm (or by hand, to run one task here)}"
BK_TRAIN="${BK_TRAIN:-./target/release/bk-train}"
exec "$BK_TRAIN" compare --out 'docs/grid-start' --task "$SLURM_ARRAY_TASK_ID"
