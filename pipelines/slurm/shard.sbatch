#!/usr/bin/env bash
# One task of the shard array (submitted by submit.sh, which sets --array, --requeue, the log
# and the CPUs): shard $SLURM_ARRAY_TASK_ID of the job file's K.
#
#   shard.sbatch JOB SHARD_JOB RETRIES
#
# A shard already complete (data and sidecar newer than the job file, e.g. from an earlier
# submission) is not recomputed. A failed shard requeues its own task, at most RETRIES times
# (SLURM_RESTART_COUNT counts them): the task goes back to pending under the same id, so the
# merge's afterok dependency on the array still holds, and Slurm starts it again after the
# cluster's credential lifetime (AuthInfo cred_expire, 120 s by default). `--requeue` also lets
# Slurm requeue it when its node fails. The tool writes atomically, so a killed attempt leaves
# no half shard for the next one or for the merge.
set -uo pipefail
job=$1 shard_job=$2 retries=$3
i=$SLURM_ARRAY_TASK_ID
k=$("$shard_job" "$job" count)
attempt=${SLURM_RESTART_COUNT:-0}
say() { echo "[$(date '+%F %T')] shard $i/$k (job ${SLURM_ARRAY_JOB_ID}_$i = $SLURM_JOB_ID, attempt $((attempt + 1))): $*"; }
if "$shard_job" "$job" done "$i"; then
  say "already complete: $("$shard_job" "$job" path "$i")"
  exit 0
fi
say "start on $(hostname)"
"$shard_job" "$job" shard "$i"
status=$?
if ((status == 0)); then
  say "done: $("$shard_job" "$job" path "$i")"
  exit 0
fi
if ((attempt < retries)); then
  say "failed (exit $status): requeue, retry $((attempt + 1)) of $retries"
  # The requeue ends this script (SIGTERM); the exit status below is then not the task's.
  scontrol requeue "$SLURM_JOB_ID" && exit "$status"
  say "scontrol requeue failed"
fi
say "failed (exit $status), no retries left"
exit "$status"
