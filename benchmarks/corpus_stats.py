"""The statistics a corpus should share with real homes, on the real houses of the tune split and
on generated houses of each style (docs/corpus.md, "Calibration").

    python benchmarks/corpus_stats.py [--houses 40] [--seed 1001]

Only the tune split of corpora/real.yaml (the two Toyota HSR homes) is measured here: these are the
numbers the ``home`` style is calibrated to. The test houses (PAL home, Plasys house, the example
house) set no default; docs/houses.md lists them. Generated houses: ``--houses`` of each style from
series ``--seed`` (the corpus's tune series), with the default options.
"""

from __future__ import annotations

import argparse
import tempfile
from collections import Counter
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]


def tune_houses() -> dict[str, tuple[Path, Path]]:
    manifest = ROOT / "corpora" / "real.yaml"
    doc = yaml.safe_load(manifest.read_text())
    return {e["name"]: (manifest.parent / e["world"], manifest.parent / e["placements"]) for e in doc["splits"]["tune"]}


def measure(pairs) -> "object":
    from objsearch.housestats import house_stats, pooled
    from objsearch.simulation import load_placements
    from objsearch.world import load_world

    return pooled(house_stats(load_world(w), load_placements(p)) for w, p in pairs)


def generated(style: str, n: int, seed: int, folder: Path):
    from objsearch.housegen import HouseOptions, generate

    worlds = generate(folder / style, n, seed, HouseOptions(style=style))
    return measure((w, w.parent / "targets.yaml") for w in worlds)


ROW_TYPES = ("living room", "kitchen", "bedroom", "bathroom", "dining room", "home office", "office", "corridor", "foyer")


def column(s) -> dict[str, str]:
    from objsearch.housestats import HALL_TYPES

    types = Counter(t for t, _ in s.rooms)
    areas = s.area_by_type()
    out = {
        "houses": f"{s.houses}",
        "rooms per house": f"{len(s.rooms) / s.houses:.1f}",
        "floor area per house [m²]": f"{s.area_m2 / s.houses:.0f}",
        "mean room area [m²]": f"{s.area_m2 / len(s.rooms):.1f}",
        "room types": f"{len(types)}",
        "rooms beyond ProcTHOR's four types": f"{sum(v for t, v in types.items() if t not in ROW_TYPES[:4]) / len(s.rooms):.0%}",
        "corridors and halls per house": f"{sum(types[t] for t in HALL_TYPES) / s.houses:.2f}",
    }
    for t in ROW_TYPES:
        a = areas.get(t)
        out[f"{t}: share of rooms, mean area [m²]"] = f"{len(a) / len(s.rooms):.0%}, {np.mean(a):.1f}" if a else "–"
    out["furniture per m² of floor"] = f"{s.furniture_per_m2:.2f}"
    out["furniture classes"] = f"{len(s.furniture)}"
    out["most common furniture"] = ", ".join(f"{c} {n}" for c, n in s.furniture.most_common(4))
    out["targets visible from their room's entrance"] = f"{s.visible}/{s.placements} ({s.visible_share:.0%})"
    out["most common supports"] = ", ".join(f"{c} {n / s.placements:.0%}" for c, n in s.supports.most_common(4))
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--houses", type=int, default=40, help="generated houses per style (0: the real houses only)")
    ap.add_argument("--seed", type=int, default=1001)
    a = ap.parse_args(argv)
    cols = {name: column(measure([pair])) for name, pair in tune_houses().items()}
    cols["tune split (pooled)"] = column(measure(tune_houses().values()))
    if a.houses:
        from objsearch.housegen import STYLES

        with tempfile.TemporaryDirectory() as tmp:
            for style in reversed(list(STYLES)):
                cols[f"`{style}` ({a.houses} houses)"] = column(generated(style, a.houses, a.seed, Path(tmp)))
    names = list(cols)
    print("| quantity | " + " | ".join(names) + " |")
    print("|---" * (len(names) + 1) + "|")
    for q in next(iter(cols.values())):
        print(f"| {q} | " + " | ".join(cols[n][q] for n in names) + " |")


if __name__ == "__main__":
    main()
