#!/bin/bash
# skylit tiles on Slurm: one array task per job of the plan. Each task runs
# `skylit tiles run DIR`, which takes its job from SLURM_ARRAY_TASK_ID;
# DIR and the inputs are on the cluster's shared file system.
#
#   skylit tiles plan /scratch/city/*.gml -o {{DIR}}     # prints "N jobs"
#   render {{DIR}} {{LAST}} (N - 1) {{PARALLEL}} {{SKYLIT}}, then
#   id=$(sbatch --parsable tiles.sbatch)
#   sbatch --dependency=afterany:$id --wrap "{{SKYLIT}} tiles finish {{DIR}}"
# A task that failed is run again with `sbatch --array=K tiles.sbatch`
# (`skylit tiles finish DIR --missing` lists them).
#SBATCH --job-name=skylit-tiles
#SBATCH --array=0-{{LAST}}%{{PARALLEL}}
#SBATCH --cpus-per-task=2
#SBATCH --mem=4G
#SBATCH --time=01:00:00
#SBATCH --output=skylit-tiles-%A_%a.log
set -euo pipefail
exec "{{SKYLIT}}" tiles run "{{DIR}}" --quiet
