#!/usr/bin/env bash
# The fuzzing table of docs/reliability.md from campaigns.tsv: per target the
# CPU-hours and executions of every run so far, the edges and features covered
# and the corpus size at its latest run, and the runs that stopped on a finding.
set -euo pipefail
cd "$(dirname "$0")"
awk -F'\t' 'NR > 1 {
    t = $2; cpu[t] += $3; ex[t] += $4; cov[t] = $6; ft[t] = $7; files[t] = $8
    if ($10 > 0) found[t] += 1
    if (!(t in seen)) { seen[t] = 1; order[++n] = t }
  }
  END {
    print "| target | CPU-hours | executions | edges (cov) | features (ft) | corpus files | runs stopped by a finding |"
    print "| --- | --- | --- | --- | --- | --- | --- |"
    for (i = 1; i <= n; i++) {
      t = order[i]
      printf "| %s | %.2f | %d | %s | %s | %s | %d |\n", t, cpu[t] / 3600, ex[t], cov[t], ft[t], files[t], found[t]
    }
  }' campaigns.tsv
