#!/bin/bash
# A Slurm job array over one job list: each array task runs one shard of it.
#   sbatch --array=0-3 examples/batch/slurm.sbatch jobs.csv
# (the array's size is the number of shards; submit from the checkout, whose examples/batch/
# run-shard.sh the tasks call, or set ACTIONTRANSFER_EXAMPLES). Run it again after a failure or a
# cancelled task: finished outputs are skipped.
#SBATCH --job-name=actiontransfer
#SBATCH --cpus-per-task=2
#SBATCH --mem=4G
#SBATCH --output=actiontransfer-%A_%a.log
set -euo pipefail
EXAMPLES=${ACTIONTRANSFER_EXAMPLES:-${SLURM_SUBMIT_DIR:-.}/examples/batch}
exec "$EXAMPLES/run-shard.sh" "${1:?usage: sbatch --array=0-N slurm.sbatch JOBS}" -j "${SLURM_CPUS_PER_TASK:-2}"
