#!/usr/bin/env bash
# Minimises a target's grown corpus before it is committed:
# tests/fuzz/minimise.sh TARGET
#
# libFuzzer's set-cover merge keeps, of the files libFuzzer added (40-hex-digit names),
# those that add coverage beyond the named seeds (our writers' inputs and the
# kept findings, which are never removed) and beyond each other.
set -euo pipefail
cd "$(dirname "$0")"
t=${1:?usage: minimise.sh TARGET}
. ./seeds.sh
seeds=$(seeds_of "$t")
cargo +nightly fuzz build --fuzz-dir . -s none --debug-assertions -O "$t"
bin=target/x86_64-unknown-linux-gnu/release/$t
hashed() { find "$1" -maxdepth 1 -regextype posix-extended -type f -regex '.*/[0-9a-f]{40}'; }
work=$(mktemp -d)
keep=$work/keep; grown=$work/grown
mkdir -p "$keep" "$grown"
# The named seeds of both folders: the coverage already had.
for d in "corpus/$seeds" "corpus/$t"; do
  [ -d "$d" ] || continue
  find "$d" -maxdepth 1 -regextype posix-extended -type f ! -regex '.*/[0-9a-f]{40}' -exec cp {} "$keep/" \;
done
before=$(hashed "corpus/$t" | wc -l)
hashed "corpus/$t" | xargs -r cp -t "$grown/"
n0=$(ls "$keep" | wc -l)
"$bin" -set_cover_merge=1 -timeout=10 -rss_limit_mb=2048 "$keep" "$grown" >"$work/log" 2>&1 || { tail -20 "$work/log"; exit 1; }
hashed "corpus/$t" | xargs -r rm -f
hashed "$keep" | xargs -r cp -t "corpus/$t/"
after=$(hashed "corpus/$t" | wc -l)
echo "$t: $before grown files -> $after kept (beside $n0 named seeds); $(du -sh "corpus/$t" | cut -f1)"
rm -rf "$work"
