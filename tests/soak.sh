#!/usr/bin/env bash
# Soak (issue 18): bk-sim --lockstep + bk-runtime --lockstep + bk-record for
# TICKS ticks; RSS of each process early and at the end; the recording then
# replayed through the runtime's loop (every command compared, bit-exact).
# Usage: [HZ=400] tests/soak.sh TICKS OUTDIR [BIN_DIR] (HZ: bk-sim --lockstep-hz)
set -u
TICKS=$1; OUT=$2; ROOT=$(cd "$(dirname "$0")/.." && pwd); B=${3:-$ROOT/target/debug}
mkdir -p "$OUT"; cd "$OUT"
sed -e "s#bk/sim/#bk_soak_$$/#" -e "s#../../policies/banana_kick.bkp#$ROOT/policies/prior.bkp#" \
  $ROOT/firmware-config/configs/g1-sim.toml > soak.toml
rss() { awk '/VmRSS/{r=$2} /RssAnon/{a=$2} END{print r" (anon "a")"}' /proc/$1/status 2>/dev/null; }
$B/bk-record --config soak.toml -o soak.mcap --rotate-mib 512 > rec.out 2> rec.err &
REC=$!
until grep -q "recording to" rec.err; do sleep 0.2; done
$B/bk-sim --config soak.toml --pin-pelvis --lockstep ${HZ:+--lockstep-hz $HZ} > sim.out 2> sim.err &
SIM=$!
sleep 0.5
T0=$(date +%s.%N)
$B/bk-runtime --config soak.toml --lockstep --max-ticks "$TICKS" --log warn > rt.out 2> rt.err &
RT=$!
sleep 10
echo "early RSS kB: runtime $(rss $RT) sim $(rss $SIM) recorder $(rss $REC)" > rss.txt
while kill -0 $RT 2>/dev/null; do
  echo "late RSS kB: runtime $(rss $RT) sim $(rss $SIM) recorder $(rss $REC)" > rss-late.txt
  sleep 5
done
T1=$(date +%s.%N)
cat rss-late.txt >> rss.txt
sleep 2; kill -INT $SIM; wait $SIM; sleep 3; kill -INT $REC; wait $REC
echo "wall s: $(echo "$T1 - $T0" | bc)" >> rss.txt
cat rt.out rss.txt sim.out rec.out | tail -30
echo "replay:" && $B/bk-replay soak.mcap $(ls soak-*.mcap 2>/dev/null | sort) --config soak.toml | tail -2
