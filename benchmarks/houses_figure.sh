#!/usr/bin/env bash
# docs/figures/generated_houses.png: six houses of `objsearch world generate`, each drawn by
# `objsearch world plot`, tiled 3 x 2. Run from the repository root.
set -euo pipefail
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
objsearch world generate -o "$tmp" --count 6 --seed 2026 --rooms 1-8
for i in 0 1 2 3 4 5; do
  objsearch world plot "$tmp/house_00$i/world.yaml" -o "$tmp/h$i.png" --dpi 110
done
python - "$tmp" docs/figures/generated_houses.png <<'PY'
import sys
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
src, dest = sys.argv[1], sys.argv[2]
fig, axes = plt.subplots(2, 3, figsize=(18, 10.5))
for i, ax in enumerate(axes.flat):
    ax.imshow(plt.imread(f"{src}/h{i}.png"))
    ax.set_title(f"objsearch world generate --seed 2026: house_00{i}", fontsize=11)
    ax.axis("off")
fig.tight_layout()
fig.savefig(dest, dpi=100)
PY
echo "wrote docs/figures/generated_houses.png"
