#!/usr/bin/env bash
# A push map on a Slurm cluster: a job array of N slices, then a merge.
# Submit from the repository's root (a shared file system holds out/):
#   sbatch scripts/push-map-slurm.sh          # the slices (array 0-7)
# and, once they are done,
#   target/release/stepstack push-map --merge out/slurm/slice_* --out out/slurm/merged
# (or submit the merge with --dependency=afterok:<array job id>).
#SBATCH --job-name=stepstack-push-map
#SBATCH --array=0-7
#SBATCH --cpus-per-task=2
#SBATCH --time=00:30:00
#SBATCH --output=out/slurm/slice_%a.log
set -euo pipefail
slices=8   # must match --array=0-(slices-1)
mkdir -p out/slurm
target/release/stepstack push-map --directions 32 --resolution 1 \
    --shard "${SLURM_ARRAY_TASK_ID}/${slices}" --jobs "${SLURM_CPUS_PER_TASK:-1}" \
    --out "out/slurm/slice_${SLURM_ARRAY_TASK_ID}"
