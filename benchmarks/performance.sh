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
  # scaling.py re-measures generation and the map rows on the code before issue #18's generation
  # work (71b6a76) in the same run, as docs/performance.md's table shows
  for s in "scaling --reference 71b6a76" quickstart viewpoints planning map_load probmap priors_load detector priors_coco; do
    # shellcheck disable=SC2086  # the script name and its arguments
    set -- $s
    echo; echo "## python benchmarks/$1.py ${*:2}"
    nice -n 10 python "benchmarks/$1.py" "${@:2}"
  done
} 2>&1 | tee "$out"
