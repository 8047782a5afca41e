#!/bin/bash
# A Slurm job array that runs one lscli batch manifest in 4 shards, one GPU each: array task I
# runs `lscli batch MANIFEST --shard I/4`, the manifest's jobs I, I+4, I+8, ... (positions
# counted from 0), and writes its own jobs report. Keep --array=0-(N-1) for N shards.
#
#   sbatch examples/slurm/batch_array.sbatch                      # examples/batch/manifest.json
#   sbatch examples/slurm/batch_array.sbatch /data/manifest.json  # your own
#
# Relative paths in the manifest are relative to its folder. Submitting again resumes: with
# --skip-existing a job whose outputs all exist is not run again. Each task exits 0 when all
# its jobs succeeded, 2 when some had bad input (fix the manifest or the files), 1 when some
# failed at run time (worth a retry). LSCLI names the binary (default: lscli on PATH),
# REPORTS the folder for the jobs reports (default: the submission folder).
#SBATCH --job-name=linesweep-batch
#SBATCH --array=0-3
#SBATCH --gres=gpu:1
#SBATCH --cpus-per-task=4
#SBATCH --time=01:00:00
#SBATCH --output=linesweep-batch-%A_%a.out
set -euo pipefail

manifest=${1:-examples/batch/manifest.json}
lscli=${LSCLI:-lscli}
reports=${REPORTS:-.}
shards=${SLURM_ARRAY_TASK_COUNT:?run this with sbatch (a job array)}
shard=${SLURM_ARRAY_TASK_ID:?run this with sbatch (a job array)}

mkdir -p "$reports"
exec "$lscli" batch "$manifest" \
    --shard "$shard/$shards" \
    --skip-existing \
    --jobs-report "$reports/jobs-${SLURM_ARRAY_JOB_ID:-local}-$shard.json"
