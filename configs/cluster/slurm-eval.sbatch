#!/bin/bash
# `lure eval nav` as a Slurm job array: each array task evaluates one shard (--shard-from-env reads
# SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT) into its own partial report; a last job merges them.
# The binary, the data set and the policy must be on a file system every node sees. Submit from the
# repository (paths below are relative to it):
#
#   sbatch --array=0-7 configs/cluster/slurm-eval.sbatch
#   sbatch --dependency=afterok:JOBID --wrap 'lure report merge results/part-*.json --out results/eval.json'
#
#SBATCH --job-name=lure-eval
#SBATCH --cpus-per-task=4
#SBATCH --output=results/slurm-%A_%a.log
set -euo pipefail
mkdir -p results
export RAYON_NUM_THREADS="${SLURM_CPUS_PER_TASK:-1}"
lure eval nav --policy shipped --data data/sessions --shard-from-env \
  --partial "results/part-${SLURM_ARRAY_TASK_ID}.json"
