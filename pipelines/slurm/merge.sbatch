#!/usr/bin/env bash
# The merge, submitted by submit.sh with --dependency=afterok:<array>: it starts only after
# every shard task has completed successfully (a task that has used up its retries cancels it,
# --kill-on-invalid-dep), and joins the shards with shard-merge, which checks that they are
# one job's and cover every row exactly once.
#
#   merge.sbatch JOB SHARD_JOB
set -uo pipefail
job=$1 shard_job=$2
say() { echo "[$(date '+%F %T')] merge (job $SLURM_JOB_ID): $*"; }
say "start on $(hostname): $("$shard_job" "$job" count) shards"
"$shard_job" "$job" merge
status=$?
if ((status == 0)); then say "done: $("$shard_job" "$job" path merged)"; else say "failed (exit $status)"; fi
exit "$status"
