#!/usr/bin/env bash
# Regenerate docs/tuning.md, docs/results.md, the tuned example profile and their figures (about 17 minutes on 2 cores).
# `bash benchmarks/results.sh --corpus-only` redoes only the corpus section at the top of docs/results.md.
set -euo pipefail
cd "$(dirname "$0")/.."
W=examples/small_house/world.yaml
# the corpus (docs/corpus.md): the test split of corpora/default.yaml, a subset of its generated
# houses (--houses) and the example house, with the paper's profile (tuned on nothing), every
# strategy beside the two references; about 10 minutes on 2 cores
CORPUS_HOUSES=${CORPUS_HOUSES:-24}
corpus_run() {
  objsearch benchmark --corpus corpora/default.yaml --split test --houses "$CORPUS_HOUSES" \
    --strategy paper --strategy paper+rate --strategy random --strategy oracle-prior --strategy uniform-prior \
    --seeds 1 --starts home --jobs 2 -o docs/figures/benchmark_corpus --overwrite \
    --title "whole-house searches from home, test split"
}
corpus_section() {
  cat benchmarks/results_corpus_header.md
  sed -e 's/^#/##/' -e "s|](distributions.png)|](figures/benchmark_corpus/distributions.png)|" \
      -e "s|](per_house.png)|](figures/benchmark_corpus/per_house.png)|" docs/figures/benchmark_corpus/summary.md
  echo
}
if [ "${1:-}" = "--corpus-only" ]; then  # only the corpus section, in front of the example house's results
  corpus_run
  { corpus_section; sed -n '/^# Results on the example house/,$p' docs/results.md; } > docs/results.md.tmp
  mv docs/results.md.tmp docs/results.md
  exit 0
fi
STRATS="--strategy paper --strategy paper+rate --strategy paper+here --strategy random --strategy greedy --strategy shubina --strategy nearest"
# --force: when the fit is not usable (beta* outside the grid, no minimum, F-test p > 0.05) the profile gets
# the grid's best beta, as docs/method.md says, and docs/tuning.md shows the warnings
objsearch tune-beta $W --profile examples/small_house/base_profile.yaml --betas 0:4:0.25 --seeds 1 --holdout-seeds 3 \
  --jobs 2 --force -o examples/small_house/profile.yaml --plot docs/figures/beta_fit.png --report docs/tuning.md --overwrite
# the paper's protocol (Tables I and III): in the target's room, from its entrance. --allow-tuned: the example
# house is the world beta was tuned on (the reports say so); held-out worlds come from the corpus (#13)
objsearch benchmark $W --profile examples/small_house/profile.yaml --allow-tuned $STRATS --protocol room --seeds 10 --jobs 2 \
  -o docs/figures/benchmark_room --overwrite
# whole-house searches from the first room's entrance and from home
objsearch benchmark $W --profile examples/small_house/profile.yaml --allow-tuned $STRATS --strategy paper+joint --seeds 5 \
  --starts entrance,home --jobs 2 \
  -o docs/figures/benchmark --overwrite
# the paper's settings unchanged (background scale 1, beta 1)
objsearch benchmark $W --strategy paper --strategy paper+rate --strategy random --seeds 5 --starts entrance --jobs 2 \
  -o docs/figures/benchmark_paper_profile --overwrite --title "whole-house searches with the paper's settings unchanged: lambda 1, beta 1"
# the time per look: a robot whose looks are cheap (2 s instead of the paper's 20 s)
objsearch benchmark $W --profile examples/small_house/profile.yaml --allow-tuned --strategy paper --strategy paper+rate --strategy random \
  --protocol room --detect-s 2 --seeds 10 --jobs 2 -o docs/figures/benchmark_room_fast_looks --overwrite \
  --title "the paper's protocol with cheap looks: 2 s per look instead of 20 s"
# docs/results.md: the header, then each run (headings one level down) and the held-out beta evaluation
corpus_run
{ corpus_section; cat benchmarks/results_header.md; } > docs/results.md
for run in benchmark_room benchmark benchmark_paper_profile benchmark_room_fast_looks; do
  { echo; sed -e 's/^#/##/' -e "s|](distributions.png)|](figures/$run/distributions.png)|" docs/figures/$run/summary.md; } >> docs/results.md
done
{ echo; sed 's/^#/##/' docs/tuning.md; } >> docs/results.md
