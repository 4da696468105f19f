#!/usr/bin/env bash
# Regenerate docs/tuning.md, docs/results.md, the tuned example profile and their figures (about 10 minutes on 2 cores).
set -euo pipefail
cd "$(dirname "$0")/.."
W=examples/small_house/world.yaml
objsearch tune-beta $W --profile examples/small_house/base_profile.yaml --betas 0:4:0.25 --seeds 1 --holdout-seeds 3 \
  --jobs 2 -o examples/small_house/profile.yaml --plot docs/figures/beta_fit.png --report docs/tuning.md --overwrite
objsearch benchmark $W --profile examples/small_house/profile.yaml \
  --strategy paper --strategy random --strategy greedy --strategy shubina --strategy nearest \
  --seeds 5 --starts entrance,home --jobs 2 -o docs/figures/benchmark --report docs/results.md --overwrite
objsearch benchmark $W --strategy paper --strategy random --seeds 5 --starts entrance --jobs 2 \
  -o docs/figures/benchmark_paper_profile --report docs/results_paper_profile.md --overwrite
# docs/results.md carries the held-out beta evaluation too
{ echo; cat docs/tuning.md; } >> docs/results.md
