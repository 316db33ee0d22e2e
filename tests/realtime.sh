#!/usr/bin/env bash
# Real time under load (issue 18): bk-sim + bk-runtime in real time for
# SECONDS beside one busy loop per core, two pairs at once on the same load:
# one runtime on SCHED_FIFO 80 + mlockall, one on the default scheduler
# (each pair on its own services). Prints each runtime's stop line (overruns,
# wake latency p50/p99/p99.9/max, tick work, allocations in ticks).
# SCHED_FIFO needs root or the rtprio and memlock limits.
# Usage: tests/realtime.sh SECONDS OUTDIR [BIN_DIR] [PAIRS] (PAIRS: "fifo
# default", the default, or one of them alone)
# SIM_FIFO=PRIO: the fifo pair's simulator (the driver's side: the bridge on
# the robot) on SCHED_FIFO PRIO too (chrt), as [g1_bridge.realtime] runs the bridge.
set -u
SECS=$1; OUT=$2; ROOT=$(cd "$(dirname "$0")/.." && pwd); B=${3:-$ROOT/target/debug}
PAIRS=${4:-fifo default}
TICKS=$((SECS * 200))
mkdir -p "$OUT"; cd "$OUT"
config() { # NAME LOCK PRIO
  sed -e "s#bk/sim/#bk_rt_$1_$$/#" -e "s#../../policies/banana_kick.bkp#$ROOT/policies/prior.bkp#" \
      -e "s#^lock_memory = .*#lock_memory = $2#" -e "s#^sched_fifo_priority = .*#sched_fifo_priority = $3#" \
      "$ROOT/firmware-config/configs/g1-sim.toml" > "rt-$1.toml"
}
config fifo true 80
config default false 0
sims=()
for n in $PAIRS; do
  rt=()
  if [ "$n" = fifo ] && [ -n "${SIM_FIFO:-}" ]; then rt=(chrt -f "$SIM_FIFO"); fi
  "${rt[@]}" "$B/bk-sim" --config "rt-$n.toml" --pin-pelvis > "sim-$n.out" 2> "sim-$n.err" &
  sims+=($!)
done
sleep 1
loops=()
for _ in $(seq "$(nproc)"); do (while :; do :; done) & loops+=($!); done
rts=()
for n in $PAIRS; do
  "$B/bk-runtime" --config "rt-$n.toml" --max-ticks "$TICKS" --log warn > "rt-$n.out" 2> "rt-$n.err" &
  rts+=($!)
done
wait "${rts[@]}"
kill "${loops[@]}" 2>/dev/null; wait "${loops[@]}" 2>/dev/null
kill -INT "${sims[@]}"; wait "${sims[@]}"
for n in $PAIRS; do echo "$n: $(cat "rt-$n.out") $(tail -1 "rt-$n.err")"; done
