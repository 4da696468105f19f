#!/usr/bin/env bash
# Regenerate the figures of docs/performance.md from today's code (about 20 minutes on 2 idle
# cores): each script prints its figures, ratios against a reference measured in the same run, and
# the load average before and after. Each script's raw output goes to
# docs/figures/performance/NAME.txt; the tables in docs/performance.md are copied from them by hand.
#
#   bash benchmarks/performance.sh              # every script
#   bash benchmarks/performance.sh quickstart   # some of them (names as in benchmarks/NAME.py)
set -euo pipefail
cd "$(dirname "$0")/.."
mkdir -p docs/figures/performance
all="quickstart gridpath_share map_load world_check probmap priors_load priors_coco viewpoints planning scaling dask_scaling detector"
declare -A extra=([scaling]="--reference 71b6a76" [dask_scaling]="--houses 4")
for s in ${*:-$all}; do
  out=docs/figures/performance/$s.txt
  echo "== python benchmarks/$s.py ${extra[$s]:-} -> $out"
  {
    echo "# python benchmarks/$s.py${extra[$s]:+ ${extra[$s]}}: objsearch $(git describe --always --dirty) on $(uname -n)," \
         "$(nproc) cores, $(date -u +%Y-%m-%dT%H:%MZ)"
    # shellcheck disable=SC2086  # the script's arguments
    nice -n 5 python "benchmarks/$s.py" ${extra[$s]:-}
  } 2>&1 | tee "$out"
done
