#!/usr/bin/env bash
# Issue 10 convergence runs: particle-center-{elliptic,biconcave}, 0-60 ms, at
# the default dt of the constraint coupling (1/600 ms), dt/2 and dt/4, one
# thread each, at most two at a time. Usage: scripts/i10_convergence.sh BIN OUTROOT
set -u
BIN=${1:-target/release/rbcflow}
ROOT=${2:-docs/runs}
jobs_list=()
for shape in elliptic biconcave; do
  for tag in dt:1.6666666666666667e-3 dt2:8.333333333333333e-4 dt4:4.1666666666666667e-4; do
    jobs_list+=("$shape ${tag%%:*} ${tag##*:}")
  done
done
run() {
  local shape=$1 tag=$2 dt=$3
  local out="$ROOT/i10-$shape-$tag"
  "$BIN" run --preset "particle-center-$shape" --set particle.0.coupling=constraint \
    --set time.end_ms=60 --set time.dt_ms="$dt" \
    --threads 1 --out "$out" > "$out.log" 2>&1
}
mkdir -p "$ROOT"
for j in "${jobs_list[@]}"; do
  while [ "$(jobs -rp | wc -l)" -ge 2 ]; do sleep 5; done
  run $j &
done
wait
