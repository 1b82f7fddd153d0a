#!/usr/bin/env bash
# A real single-node Slurm on localhost, started and stopped here.
#
#   cluster.sh test BIN_DIR WORK_DIR   runs a sharded precompute through pipelines/slurm/ and
#                                      checks it (tests/slurm.rs drives this; `make test` runs it)
#   cluster.sh with WORK_DIR CMD...    runs CMD on the cluster (SLURM_CONF set), exits with its
#                                      status (bench/shards/overhead.sh)
#
# The test:
#  1. slurm-wlm and munge: installed with apt when missing (root only); without root, or when
#     they cannot be installed, exit 77 with one line saying why (the test is then skipped).
#  2. munged with a key of its own, slurmctld and slurmd (-D, in the background), all on a
#     slurm.conf written here: no accounting database, proctrack/linuxproc, task/none, state and
#     spool under a temporary directory, free ports, a 10 s credential lifetime (the delay before
#     a requeued task may start again; 120 s by default) and the scheduling loops every second
#     (sched_interval, bf_interval: a freed CPU takes the next array task sooner; on a loaded
#     2-core machine 8 × 2 s tasks and a merge took 14 s with the defaults, 9–11 s so).
#  3. pipelines/slurm/submit.sh submits a K-shard raytrace-transport job: the array and the
#     merge (afterok). Shard 1's tool is killed (SIGKILL) mid-run; its task must requeue itself
#     and succeed on a second attempt; the merge must then run.
#  4. The merged file must equal, byte for byte, the unsharded run of the same job file.
#
# Every wait has a timeout; on any failure the daemon and job logs are printed. The trap stops
# the jobs and every daemon started here, on success and failure alike.
set -euo pipefail
exec 2>&1
mode=${1:-}
case $mode in
  test) [[ $# -eq 3 ]] && bin=$(cd "$2" && pwd) && work=$3 ;;
  with) [[ $# -ge 3 ]] && work=$2 && shift 2 ;;
  *) false ;;
esac || { sed -n '2,8p' "$0"; exit 2; }
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
shards=${RELUME_SLURM_SHARDS:-4}
log() { echo "[slurm-test $(date +%T)] $*"; }
skip() { echo "SKIP: $*"; exit 77; }

# ---- 1. the packages ---------------------------------------------------------------------
[[ $(id -u) = 0 ]] || skip "the Slurm test needs root (slurmd runs jobs as root here)"
have() { command -v slurmctld && command -v slurmd && command -v munged && command -v sbatch; } >/dev/null 2>&1
if ! have; then
  command -v apt-get >/dev/null || skip "slurm-wlm and munge are not installed and there is no apt-get"
  log "installing slurm-wlm munge ..."
  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge) >/dev/null 2>&1 ||
    skip "slurm-wlm and munge are not installed and apt-get could not install them"
  have || skip "slurm-wlm was installed but slurmctld/slurmd/munged/sbatch are still missing"
fi
if [[ $mode = test ]]; then
  for tool in raytrace-transport shard-merge; do
    [[ -x $bin/$tool ]] || { echo "FAIL: $bin/$tool not built (cargo build --profile ci --bins)"; exit 1; }
  done
fi

# ---- 2. the cluster ----------------------------------------------------------------------
tmp=$(mktemp -d /tmp/relume-slurm.XXXXXX)
chmod 755 "$tmp"
mkdir -p "$tmp"/{munge,state,spool,log}
[[ $mode = with ]] || rm -rf "$work"
mkdir -p "$work"
rm -f "$work/daemons"
pids=()
array= merge= whole_pid= ok=0

dump_logs() {
  local f
  for f in "$tmp"/log/* "$work"/out/slurm/*.log; do
    [[ -f $f ]] || continue
    echo "----- $f (last 40 lines)"
    tail -n 40 "$f"
  done
}

cleanup() {
  local status=$?
  set +e
  # A reader that went away (a closed pipe) must not stop the cleanup half-way.
  trap '' PIPE
  [[ -z $whole_pid ]] || kill -KILL "$whole_pid" 2>/dev/null
  ((ok || status == 0)) || { log "FAILED (exit $status): logs follow"; dump_logs; }
  if [[ -f $tmp/slurm.conf ]]; then
    export SLURM_CONF=$tmp/slurm.conf
    # Every job of this private cluster is this run's.
    timeout 10 scancel --user="$(id -un)" 2>/dev/null
    # Let slurmd end the job steps before it goes.
    for _ in $(seq 50); do
      [[ -z $(timeout 5 squeue -h -o %i 2>/dev/null) ]] && break
      sleep 0.2
    done
  fi
  # Daemons last to first: slurmd, slurmctld, munged (TERM, then KILL after 5 s).
  local pid i
  for ((i = ${#pids[@]} - 1; i >= 0; i--)); do kill -TERM "${pids[i]}" 2>/dev/null; done
  for pid in "${pids[@]}"; do
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$pid" 2>/dev/null
  done
  # Anything left of the jobs (their processes inherit the marker from the submitting shell).
  for pid in $(grep -lsFxz "RELUME_SLURM_TEST=$tmp" /proc/[0-9]*/environ | cut -d/ -f3); do
    kill -KILL "$pid" 2>/dev/null && log "killed leftover process $pid"
  done
  mkdir -p "$work/daemon-logs" && cp -r "$tmp"/log/. "$work/daemon-logs/" 2>/dev/null
  rm -rf "$tmp"
  log "daemons stopped"
  exit "$status"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

# Two free TCP ports for slurmctld and slurmd.
free_port() {
  local p
  for _ in $(seq 100); do
    p=$((20000 + RANDOM % 30000))
    if ! (exec 3<>"/dev/tcp/127.0.0.1/$p") 2>/dev/null && [[ $p != "${1:-}" ]]; then echo "$p"; return; fi
  done
  echo "FAIL: no free port" >&2
  return 1
}
ctld_port=$(free_port)
slurmd_port=$(free_port "$ctld_port")
cpus=$(nproc)
mem_mb=$(awk '/^MemTotal:/ { print int($2 / 1024) }' /proc/meminfo)

if command -v mungekey >/dev/null; then
  mungekey --create --keyfile="$tmp/munge/munge.key"
else
  dd if=/dev/urandom of="$tmp/munge/munge.key" bs=1024 count=1 status=none
fi
chmod 600 "$tmp/munge/munge.key"
RELUME_SLURM_TEST=$tmp munged --foreground --force --key-file="$tmp/munge/munge.key" \
  --socket="$tmp/munge/munge.socket" --pid-file="$tmp/munge/munged.pid" --seed-file="$tmp/munge/seed" \
  --log-file="$tmp/log/munged.log" > "$tmp/log/munged.out" 2>&1 &
pids+=($!) && echo "munged $!" >> "$work/daemons"

cat > "$tmp/slurm.conf" <<EOF
ClusterName=relume-test
SlurmctldHost=localhost(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$tmp/munge/munge.socket,cred_expire=10
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/log/slurmctld.log
SlurmdLogFile=$tmp/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
SwitchType=switch/none
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
SchedulerParameters=sched_interval=1,bf_interval=1,sched_min_interval=0
ReturnToService=2
SlurmctldTimeout=30
SlurmdTimeout=30
KillWait=2
MinJobAge=600
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=main Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF=$tmp/slurm.conf

# wait_for SECONDS WHAT COMMAND...: polls COMMAND every 0.2 s; fails naming WHAT after SECONDS.
wait_for() {
  local seconds=$1 what=$2 deadline
  shift 2
  deadline=$((SECONDS + seconds))
  until "$@" >/dev/null 2>&1; do
    ((SECONDS < deadline)) || { log "timed out after ${seconds} s waiting for $what"; return 1; }
    sleep 0.2
  done
}
wait_for 15 "munged's socket" test -S "$tmp/munge/munge.socket"
RELUME_SLURM_TEST=$tmp slurmctld -D -f "$tmp/slurm.conf" > "$tmp/log/slurmctld.out" 2>&1 &
pids+=($!) && echo "slurmctld $!" >> "$work/daemons"
RELUME_SLURM_TEST=$tmp slurmd -D -N localhost -f "$tmp/slurm.conf" > "$tmp/log/slurmd.out" 2>&1 &
pids+=($!) && echo "slurmd $!" >> "$work/daemons"
node_idle() { [[ $(timeout 5 sinfo -h -n localhost -o %T) = idle ]]; }
wait_for 60 "sinfo to show the node idle" node_idle
log "cluster up: slurmctld :$ctld_port, slurmd :$slurmd_port, node localhost ($cpus CPUs, $mem_mb MB) idle"

if [[ $mode = with ]]; then
  status=0
  RELUME_SLURM_TEST=$tmp "$@" || status=$?
  ok=1
  exit "$status"
fi

# ---- 3. the sharded job, through the same scripts a user runs -----------------------------
job=$work/out/job.env
mkdir -p "$work/out"
# The tools the job runs: shard-merge itself, and a stand-in for raytrace-transport whose first
# attempt of shard 1 holds (as `raytrace-transport-held`, the pid the shard's pid file names)
# until the test kills it, so that the kill lands mid-run however fast the machine is (a real
# shard of this tiny job ends in a fraction of a second); every other call is the real tool.
tools=$tmp/bin
mkdir -p "$tools"
ln -sf "$bin/shard-merge" "$tools/shard-merge"
cat > "$tools/raytrace-transport" <<HELD
#!/usr/bin/env bash
case " \$* " in
  *" --shard 1/"*) mkdir "$tmp/held-once" 2>/dev/null && exec -a raytrace-transport-held sleep 300 ;;
esac
exec "$bin/raytrace-transport" "\$@"
HELD
chmod +x "$tools/raytrace-transport"
SH_BIN=$tools SH_SCENE=$repo/assets/bunny/bunny_on_plane.gltf SH_ROWS=pixels SH_BASIS=cube:16 SH_WIDTH=64 \
  SH_PIXEL_SAMPLES=4 SH_TEXEL_SAMPLES=1 SH_THREADS=1 SH_SHARDS=$shards SH_DIR=$work/out \
  "$repo/pipelines/shard-job.sh" describe > "$job"
submitted=$(RELUME_SLURM_TEST=$tmp SH_PARALLEL=2 SH_RETRIES=2 timeout 30 "$repo/pipelines/slurm/submit.sh" "$job")
echo "$submitted"
array=$(sed -n 's/^array=//p' "$work/out/slurm/jobs")
merge=$(sed -n 's/^merge=//p' "$work/out/slurm/jobs")
[[ $array =~ ^[0-9]+$ && $merge =~ ^[0-9]+$ ]] || { log "no job ids from submit.sh"; exit 1; }
log "array submitted: job $array ($shards tasks, 0-$((shards - 1))%2), merge job $merge (afterok:$array)"

# Kill shard 1's tool as soon as it runs: its pid file appears right before the exec.
victim=1
pidfile=$work/out/run/shard-$victim.pid
shard_file=$("$repo/pipelines/shard-job.sh" "$job" path $victim)
wait_for 60 "shard $victim to start" test -s "$pidfile"
pid=$(cat "$pidfile")
wait_for 10 "shard $victim's tool to exec" grep -qa raytrace-transport "/proc/$pid/cmdline"
cmdline=$(tr '\0' ' ' < "/proc/$pid/cmdline")
kill -KILL "$pid"
[[ -e $shard_file ]] && { log "shard $victim finished before it could be killed; make the job larger"; exit 1; }
log "killed task ${array}_$victim mid-run: pid $pid ($cmdline), no shard file written"

# The unsharded run of the same job file, meanwhile (outside Slurm, for the comparison).
"$repo/pipelines/shard-job.sh" "$job" whole > "$work/whole.log" 2>&1 &
whole_pid=$!

requeued() { grep -q 'requeue, retry 1' "$work/out/slurm/shard-$victim.log"; }
wait_for 30 "task ${array}_$victim to requeue itself" requeued
log "requeued: $(grep 'requeue, retry 1' "$work/out/slurm/shard-$victim.log")"
healed() { grep -q 'attempt 2): done' "$work/out/slurm/shard-$victim.log"; }
wait_for 120 "task ${array}_$victim's second attempt to succeed" healed
log "healed: $(grep 'attempt 2): done' "$work/out/slurm/shard-$victim.log")"
restarts=$(timeout 10 scontrol show job "${array}_$victim" | grep -o 'Restarts=[0-9]*' || true)
log "scontrol show job ${array}_$victim: $restarts"
[[ $restarts = Restarts=1 ]] || { log "expected Restarts=1"; exit 1; }

# progress.sh until the merge is done (exit 0), printing its report every few seconds.
deadline=$((SECONDS + 120)) last=0
while true; do
  status=0
  report=$(timeout 20 "$repo/pipelines/slurm/progress.sh" "$job" 2>&1) || status=$?
  if ((status == 0)); then break; fi
  ((status == 1)) || { echo "$report"; log "progress.sh exit $status"; exit 1; }
  ((SECONDS < deadline)) || { echo "$report"; log "timed out waiting for the merge"; exit 1; }
  if ((SECONDS - last >= 5)); then
    echo "$report" | sed 's/^/    progress: /'
    last=$SECONDS
  fi
  sleep 0.5
done
echo "$report" | sed 's/^/    progress: /'
log "merge: $(grep 'merge (job' "$work/out/slurm/merge.log" | tail -1)"

# ---- 4. the bytes ------------------------------------------------------------------------
wait "$whole_pid" || { cat "$work/whole.log"; log "the unsharded run failed"; exit 1; }
merged=$("$repo/pipelines/shard-job.sh" "$job" path merged)
whole=$("$repo/pipelines/shard-job.sh" "$job" path whole)
if cmp "$merged" "$whole"; then
  log "identical bytes: $merged = $whole ($(stat -c %s "$merged") bytes, $shards shards, shard $victim on its 2nd attempt)"
else
  log "merged and unsharded differ"
  exit 1
fi
printf 'merged=%s\nwhole=%s\n' "$merged" "$whole" > "$work/result"
ok=1
