#!/usr/bin/env bash
# progress.sh JOB: how far a submitted sharded precompute is, without sacct (no accounting
# database needed): the shard files present and complete, the tasks squeue still lists (running,
# pending, requeued), the attempts the logs record, and whether the merge is done.
#   exit 0: merged; 1: still going; 2: bad JOB; 3: stuck (nothing queued, merge missing)
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
shard_job=$(dirname "$here")/shard-job.sh
[[ $# -eq 1 && -f $1 ]] || { echo "usage: progress.sh JOB (the job file submit.sh printed; '${1:-}' is not one)" >&2; exit 2; }
job=$1
# shellcheck disable=SC1090
source "$job"
k=$SH_SHARDS logs=$SH_DIR/slurm
done_count=0 missing=()
for ((i = 0; i < k; i++)); do
  if "$shard_job" "$job" done "$i"; then done_count=$((done_count + 1)); else missing+=("$i"); fi
done
array= merge=
if [[ -f $logs/jobs ]]; then
  array=$(sed -n 's/^array=//p' "$logs/jobs")
  merge=$(sed -n 's/^merge=//p' "$logs/jobs")
fi
echo "shards complete: $done_count/$k${missing:+ (missing: ${missing[*]})}"
retried=$(cat "$logs"/shard-*.log 2>/dev/null | grep -c 'requeue, retry' || true)
[[ $retried = 0 ]] || echo "requeued attempts so far: $retried"
queued=0
if [[ -n $array ]] && command -v squeue >/dev/null; then
  # One line per array task (-r), and the merge.
  listing=$(squeue -h -r -j "$array,$merge" -o '%i %T %r' 2>/dev/null || true)
  if [[ -n $listing ]]; then
    queued=$(wc -l <<< "$listing")
    echo "queued (squeue, array $array, merge $merge):"
    sed 's/^/  /' <<< "$listing"
  fi
fi
merged=$("$shard_job" "$job" path merged)
if [[ -f $merged && -f $merged.json && $merged -nt $job ]]; then
  echo "merged: $merged"
  exit 0
fi
if ((queued == 0)) && [[ -n $array ]]; then
  echo "not merged and nothing queued: see $logs/merge.log and $logs/shard-*.log" >&2
  exit 3
fi
exit 1
