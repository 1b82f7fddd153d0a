#!/usr/bin/env bash
# timed.sh LABEL CMD...: runs CMD, then prints "LABEL  <seconds> s" on stderr so that each
# stage of a pipeline reports its wall time.
set -euo pipefail
label=$1; shift
start=$(date +%s%N)
"$@"
ms=$(( ($(date +%s%N) - start) / 1000000 ))
printf '%-40s %5d.%03d s\n' "$label" $((ms / 1000)) $((ms % 1000)) >&2
