#!/usr/bin/env bash
# Coverage-guided fuzzing (cargo-fuzz, libFuzzer; nightly) of one target for
# SECONDS (wall-clock, one core): tests/fuzz/run.sh TARGET SECONDS
#
# The corpus grows in corpus/TARGET/ (seeded from the target's seeds folder);
# a finding is written to artifacts/TARGET/ and stops the run. Each run appends
# one line to campaigns.tsv: when, target, CPU seconds used (user + system), executions, exec/s,
# edges covered (cov), features (ft), corpus files, new files, findings.
set -euo pipefail
cd "$(dirname "$0")"
t=${1:?usage: run.sh TARGET SECONDS}
secs=${2:?usage: run.sh TARGET SECONDS}
. ./seeds.sh
seeds=$(seeds_of "$t")
[ -d "corpus/$seeds" ] || { echo "run.sh: no seeds folder corpus/$seeds for target $t" >&2; exit 2; }
mkdir -p "corpus/$t" "artifacts/$t"
cargo +nightly fuzz build --fuzz-dir . -s none --debug-assertions -O "$t"
bin=target/x86_64-unknown-linux-gnu/release/$t
dirs=("corpus/$t")
[ "$seeds" = "$t" ] || dirs+=("corpus/$seeds")
log=$(mktemp)
cpu=$(mktemp)
set +e
(
  "$bin" "${dirs[@]}" -max_total_time="$secs" -print_final_stats=1 -timeout=10 \
    -rss_limit_mb=2048 -artifact_prefix="artifacts/$t/" >"$log" 2>&1
  echo $? >"$cpu.rc"
  times >"$cpu" # the second line: the fuzzer's user and system time
)
rc=$(cat "$cpu.rc")
set -e
# "0m12.345s 0m0.678s" -> 13.0
used=$(sed -n 2p "$cpu" | awk '{ s = 0; for (i = 1; i <= 2; i++) { split($i, a, /[ms]/); s += a[1] * 60 + a[2] } printf "%.0f", s }')
stat() { sed -n "s/^stat::$1: *//p" "$log" | tail -1; }
last=$(grep -E '^#[0-9]+' "$log" | tail -1)
cov=$(sed -n 's/.* cov: \([0-9]*\).*/\1/p' <<<"$last")
ft=$(sed -n 's/.* ft: \([0-9]*\).*/\1/p' <<<"$last")
files=$(find "corpus/$t" -type f | wc -l)
found=$(find "artifacts/$t" -type f | wc -l)
printf '%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\n' "$(date -u +%FT%TZ)" "$t" "$used" \
  "$(stat number_of_executed_units)" "$(stat average_exec_per_sec)" "$cov" "$ft" "$files" \
  "$(stat new_units_added)" "$found" >>campaigns.tsv
tail -n 40 "$log"
rm -f "$log" "$cpu" "$cpu.rc"
exit $rc
