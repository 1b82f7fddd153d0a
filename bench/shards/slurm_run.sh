#!/usr/bin/env bash
# slurm_run.sh JOB SECONDS_FILE (inside tests/slurm/cluster.sh with …): submits JOB with
# pipelines/slurm/submit.sh and writes to SECONDS_FILE the wall time until the merged file is
# in place; fails after an hour, or when the array or merge fails (progress.sh says stuck).
set -euo pipefail
cd "$(dirname "$0")/../.."
job=$1 out=$2
merged=$(pipelines/shard-job.sh "$job" path merged)
t0=$(date +%s.%N)
pipelines/slurm/submit.sh "$job"
deadline=$((SECONDS + 3600)) polls=0
until [[ -f $merged && -f $merged.json ]]; do
  sleep 0.1
  ((SECONDS < deadline)) || { echo "slurm_run.sh: no merge after an hour" >&2; exit 1; }
  # Every 5 s: is anything still queued? (progress.sh exit 3: nothing queued, no merge)
  if ((++polls % 50 == 0)); then
    status=0
    pipelines/slurm/progress.sh "$job" >/dev/null 2>&1 || status=$?
    ((status != 3)) || { pipelines/slurm/progress.sh "$job" >&2 || true; exit 1; }
  fi
done
awk -v a="$t0" -v b="$(date +%s.%N)" 'BEGIN { printf "%.3f\n", b - a }' > "$out"
pipelines/slurm/progress.sh "$job"
