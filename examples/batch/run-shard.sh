#!/usr/bin/env bash
# One shard of a job list, on one node of a cluster: the shard's number and the number of shards
# come from the scheduler, a Slurm job array (SLURM_ARRAY_TASK_ID, counted from the array's first
# index, and SLURM_ARRAY_TASK_COUNT) or a Kubernetes Indexed Job (JOB_COMPLETION_INDEX, and SHARDS,
# which the Job sets to its completions). Every job of the list runs in exactly one shard; a shard
# run again skips what is finished.
#   run-shard.sh JOBS [batch options...]
# ACTIONTRANSFER: the tool (default: actiontransfer on PATH); SUMMARY_DIR: where summary-I.json goes.
set -euo pipefail
JOBS=${1:?usage: run-shard.sh JOBS [batch options...]}
shift
if [ -n "${SLURM_ARRAY_TASK_ID:-}" ]; then
  I=$((SLURM_ARRAY_TASK_ID - ${SLURM_ARRAY_TASK_MIN:-0}))
  N=${SLURM_ARRAY_TASK_COUNT:?SLURM_ARRAY_TASK_COUNT is not set}
elif [ -n "${JOB_COMPLETION_INDEX:-}" ]; then
  I=$JOB_COMPLETION_INDEX
  N=${SHARDS:?set SHARDS to the completions of the Indexed Job}
else
  echo "run-shard.sh: neither SLURM_ARRAY_TASK_ID (Slurm) nor JOB_COMPLETION_INDEX (Kubernetes) is set" >&2
  exit 2
fi
mkdir -p "${SUMMARY_DIR:-.}"
exec "${ACTIONTRANSFER:-actiontransfer}" batch "$JOBS" --shard "$I/$N" --summary "${SUMMARY_DIR:-.}/summary-$I.json" "$@"
