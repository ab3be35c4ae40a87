#!/usr/bin/env bash
# A Slurm array job: one task per recording evaluates it into a summary; a dependent job merges.
#
#   ls -d recordings/*/ > recordings.txt
#   jobs=$(wc -l < recordings.txt)
#   id=$(sbatch --parsable --array=1-"$jobs" assets/fleet/slurm.sh recordings.txt out)
#   sbatch --dependency=afterok:"$id" --wrap "driftlab merge out/*.json --json fleet.json --markdown fleet.md"
#
# A task whose recording fails exits non-zero (driftlab eval names it), so Slurm's requeue and
# `afterok` see it. Arguments: the list of recordings (one path a line) and the summaries' folder.
#SBATCH --job-name=driftlab-eval
#SBATCH --array=1-1
#SBATCH --cpus-per-task=1
#SBATCH --mem=4G
#SBATCH --time=00:30:00
#SBATCH --output=driftlab-eval-%A_%a.log
set -euo pipefail

list=${1:?usage: sbatch --array=1-N slurm.sh RECORDINGS.txt OUT_DIR}
out=${2:?usage: sbatch --array=1-N slurm.sh RECORDINGS.txt OUT_DIR}
task=${SLURM_ARRAY_TASK_ID:?not in a Slurm array job (SLURM_ARRAY_TASK_ID is unset)}
driftlab=${DRIFTLAB:-driftlab}

recording=$(sed -n "${task}p" "$list")
if [ -z "$recording" ]; then
    echo "task $task: no line $task in $list" >&2
    exit 2
fi
mkdir -p "$out"
name=$(basename "$recording")
# The unit label, where the layout names it (recordings/UNIT/FLIGHT): set UNIT_FROM_PARENT=1.
unit_args=()
if [ "${UNIT_FROM_PARENT:-0}" = 1 ]; then
    unit=$(basename "$(dirname "$recording")")
    unit_args=(--unit "$unit")
    name="${unit}_$name"
fi
exec "$driftlab" eval --dataset "$recording" --summary "$out/$name.json" "${unit_args[@]}"
