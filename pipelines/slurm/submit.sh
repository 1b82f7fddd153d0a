#!/usr/bin/env bash
# submit.sh [JOB]: submits a sharded precompute to Slurm and prints the job ids.
#
#   - a job array of K tasks, task I computing shard I/K (shard.sbatch), at most SH_PARALLEL
#     running at once (--array=0-(K-1)%SH_PARALLEL), each with SH_THREADS CPUs, --requeue, and
#     up to SH_RETRIES self-requeues when its shard fails;
#   - the merge (merge.sbatch), --dependency=afterok:<array> --kill-on-invalid-dep=yes.
#
# JOB is a job file from pipelines/shard-job.sh (`make slurm-precompute` writes one); without
# it, one is written from the SH_* variables of the environment into SH_DIR/job.env. The paths
# in it must be the same on the nodes (a shared file system). SH_SBATCH_FLAGS are passed to both
# sbatch calls (e.g. "--partition=long --time=4:00:00"). Logs: SH_DIR/slurm/shard-I.log (every
# attempt, appended) and merge.log; the ids: SH_DIR/slurm/jobs (read by progress.sh).
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
shard_job=$(dirname "$here")/shard-job.sh
if [[ $# -ge 1 ]]; then
  job=$(cd "$(dirname "$1")" && pwd)/$(basename "$1")
else
  describe=$("$shard_job" describe)
  dir=$(eval "$describe"; echo "$SH_DIR")
  mkdir -p "$dir"
  job=$dir/job.env
  printf '%s\n' "$describe" > "$job.tmp" && mv "$job.tmp" "$job"
fi
[[ -f $job ]] || { echo "submit.sh: job file '$job': no such file" >&2; exit 2; }
command -v sbatch >/dev/null || { echo "submit.sh: sbatch not found (is this a Slurm submit host?)" >&2; exit 2; }
# shellcheck disable=SC1090
source "$job"
k=$SH_SHARDS parallel=${SH_PARALLEL:-$SH_SHARDS} retries=${SH_RETRIES:-2}
for tool in raytrace-transport shard-merge; do
  [[ -x $SH_BIN/$tool ]] || { echo "submit.sh: $SH_BIN/$tool not built (make tools, or cargo build --release --bins)" >&2; exit 2; }
done
logs=$SH_DIR/slurm
mkdir -p "$logs" "$SH_DIR/shards"
# shellcheck disable=SC2206
extra=(${SH_SBATCH_FLAGS:-})
array=$(sbatch --parsable "${extra[@]}" --job-name="relume-$SH_NAME" --array="0-$((k - 1))%$parallel" \
  --cpus-per-task="$SH_THREADS" --ntasks=1 --requeue --open-mode=append \
  --output="$logs/shard-%a.log" --chdir="$SH_DIR" \
  "$here/shard.sbatch" "$job" "$shard_job" "$retries")
array=${array%%;*}
merge=$(sbatch --parsable "${extra[@]}" --job-name="relume-$SH_NAME-merge" --dependency="afterok:$array" \
  --kill-on-invalid-dep=yes --ntasks=1 --cpus-per-task=1 --open-mode=append \
  --output="$logs/merge.log" --chdir="$SH_DIR" \
  "$here/merge.sbatch" "$job" "$shard_job")
merge=${merge%%;*}
printf 'array=%s\nmerge=%s\njob=%s\n' "$array" "$merge" "$job" > "$logs/jobs"
echo "submitted $k shards of $SH_NAME: array job $array (tasks 0-$((k - 1)), at most $parallel at once), merge job $merge (after the array succeeds)"
echo "output: $SH_DIR/$SH_NAME.npy   progress: pipelines/slurm/progress.sh $job"
