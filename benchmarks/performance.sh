#!/usr/bin/env bash
# Regenerate every figure of docs/performance.md from today's code (about 10 minutes on 2 idle
# cores): each script prints its figures, ratios against a reference measured in the same run, and
# the load average before and after. The raw output goes to docs/figures/performance.txt; the
# tables in docs/performance.md are copied from it by hand.
set -euo pipefail
cd "$(dirname "$0")/.."
out=docs/figures/performance.txt
{
  echo "# objsearch $(git describe --always --dirty) on $(uname -n), $(nproc) cores, $(date -u +%Y-%m-%dT%H:%MZ)"
  for s in scaling quickstart viewpoints planning map_load probmap detector priors_coco; do
    echo; echo "## python benchmarks/$s.py"
    nice -n 10 python "benchmarks/$s.py"
  done
} 2>&1 | tee "$out"
