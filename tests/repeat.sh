#!/usr/bin/env bash
# The repeat check (issue 38): the README's test command, `cargo test
# --workspace`, run over and over on one machine under the conditions that
# made tests flaky before, each run's pass/fail counts summed from cargo's own
# "test result:" lines. Not run by CI (it takes an hour or more on 2 cores).
#
#   tests/repeat.sh                 all of it: 5 plain runs, one with both cores
#                                   kept busy, one pinned to one core, one from a
#                                   clean clone with only Rust
#   tests/repeat.sh plain 3         3 plain runs (or: loaded, pinned, bare)
#
# loaded: `stress-ng --cpu $(nproc)` (Debian's stress-ng) or, without it, one
#         `yes > /dev/null` per core, running for the whole test command.
# pinned: `taskset -c 0 cargo test --workspace`.
# bare:   a clean clone of HEAD in a temporary folder with no ../shared beside
#         it, run with CI unset, the optional tools hidden from PATH (idlc,
#         chromium, Slurm, munge, node, npm) and python3 run as `python3 -I -S`
#         (no site packages: no mujoco, mcap, jsonschema, onnxruntime): the
#         tests that need those must skip, saying so, and everything else pass.
#         Run with `-- --show-output` so that the SKIPPED lines the tests print
#         can be listed at the end, each under the test that printed it.
#
# Each run's full output is kept under $BK_REPEAT_LOGS (default
# target/repeat-logs). Exits non-zero if any run failed.
set -uo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
cd "$repo"
logs="${BK_REPEAT_LOGS:-$repo/target/repeat-logs}"
mkdir -p "$logs"
failed=0

# Sums cargo's "test result: ok. N passed; M failed; K ignored" lines.
summary() {
    awk '/^test result:/ {
            for (i = 1; i <= NF; i++) {
                if ($(i) ~ /^passed/) p += $(i-1);
                if ($(i) ~ /^failed/) f += $(i-1);
                if ($(i) ~ /^ignored/) g += $(i-1);
            }
            n++
         }
         END { printf "%d passed, %d failed, %d ignored (%d test binaries)", p, f, g, n }' "$1"
}

# run NAME CMD...: runs CMD with its output in $logs/NAME.log, prints one line.
run() {
    local name="$1"
    shift
    local log="$logs/$name.log" t0 rc
    t0=$(date +%s)
    "$@" >"$log" 2>&1
    rc=$?
    local s
    s="$(summary "$log")"
    printf '%-10s exit %d in %4d s: %s\n' "$name" "$rc" "$(($(date +%s) - t0))" "$s"
    if [ "$rc" -ne 0 ]; then
        failed=1
        grep -E '^(---- |test .* FAILED|failures:$|error)' "$log" | head -20 | sed 's/^/    /'
    fi
}

plain() {
    local n="${1:-5}" i
    for i in $(seq 1 "$n"); do run "plain-$i" cargo test --workspace; done
}

loaded() {
    local hogs=() cores
    cores="$(nproc)"
    if command -v stress-ng >/dev/null; then
        stress-ng --cpu "$cores" --quiet &
        hogs+=($!)
        echo "loaded: stress-ng --cpu $cores"
    else
        for _ in $(seq 1 "$cores"); do
            yes >/dev/null &
            hogs+=($!)
        done
        echo "loaded: $cores × yes > /dev/null"
    fi
    run loaded cargo test --workspace
    kill "${hogs[@]}" 2>/dev/null
    wait "${hogs[@]}" 2>/dev/null
}

pinned() {
    run pinned taskset -c 0 cargo test --workspace
}

bare() {
    local tmp bin real
    tmp="$(mktemp -d /tmp/bk-bare.XXXXXX)"
    git clone -q "$repo" "$tmp/main" || { echo "bare: clone failed"; failed=1; return; }
    # The dependencies' build, reused (the workspace's own crates rebuild:
    # their paths differ).
    if [ -d "$repo/target/debug" ]; then
        mkdir -p "$tmp/main/target"
        cp -a "$repo/target/debug" "$tmp/main/target/debug"
    fi
    # PATH: every command of this one, less the optional tools.
    bin="$tmp/bin"
    mkdir -p "$bin"
    local hide='^(idlc|chromium|chromium-browser|chromedriver|slurmctld|slurmd|slurmdbd|sbatch|srun|squeue|scontrol|sinfo|munge|munged|unmunge|node|nodejs|npm|npx|python3|python|python3\..*|stress-ng)$'
    local d f
    IFS=: read -ra dirs <<<"$PATH"
    for d in "${dirs[@]}"; do
        [ -d "$d" ] || continue
        for f in "$d"/*; do
            local name="${f##*/}"
            [ -x "$f" ] && [ ! -d "$f" ] || continue
            [[ "$name" =~ $hide ]] && continue
            [ -e "$bin/$name" ] || ln -s "$f" "$bin/$name"
        done
    done
    real="$(command -v python3)"
    printf '#!/bin/sh\nexec %s -I -S "$@"\n' "$real" >"$bin/python3"
    chmod +x "$bin/python3"
    echo "bare: clone $tmp/main (no ../shared beside it), PATH without the optional tools, python3 -I -S"
    (
        cd "$tmp/main" || exit 1
        unset CI BK_SHARED_DIR
        # --show-output: the harness prints what each passing test printed,
        # so that the SKIPPED lines can be listed (the tests run are the same).
        PATH="$bin" run bare cargo test --workspace -- --show-output
        exit "$failed"
    ) || failed=1
    echo "bare: skipped tests say why:"
    awk '/^---- .* stdout ----$/ { t = $2 } /SKIPPED/ { print "    " t ": " $0 }' "$logs/bare.log" | sort -u
    rm -rf "$tmp"
}

echo "repeat check on $(nproc) cores, $(git -C "$repo" rev-parse --short HEAD)$(git -C "$repo" diff --quiet || echo ' (with uncommitted changes; bare clones HEAD)')"
echo "building once: cargo test --workspace --no-run"
cargo test --workspace --no-run >"$logs/build.log" 2>&1 || { tail -20 "$logs/build.log"; exit 1; }
if [ $# -eq 0 ]; then
    plain 5
    loaded
    pinned
    bare
else
    "$@"
fi
echo "repeat check: $([ "$failed" -eq 0 ] && echo passed || echo FAILED); logs in $logs"
exit "$failed"
