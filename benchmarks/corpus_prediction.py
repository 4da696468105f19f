"""How well a generated corpus predicts real houses (docs/corpus.md, "House by house").

    nice -n 10 python benchmarks/corpus_prediction.py [--houses 8] [--houses-house 4] [--seeds-real 2] [--stage all]

For each real house (corpora/real.yaml, both splits: this is reporting, nothing is tuned here) it
runs the default profile's planner (rate) and random, same placements and seeds, in the paper's
protocol (``room``: in the target's room from its entrance) and from home over the whole house
(``house``), and measures the ratio of mean distances default / random, with a 95 % interval over
the house's placements. For each generator style (``procthor``, the old corpus; ``home``, the
calibrated default) it runs the same on N generated houses with the real house's room count
(``rooms: n``, the style's own room sizes): the corpus's prediction for a house like it, with a
95 % interval over houses. The table gives predicted / measured, with a bootstrap interval that
resamples both sides. Sized for one core in about 40 minutes (``--jobs 1``; N = 8 houses per room
count in the paper's protocol, 4 from home); episodes are kept under ``--out`` and a rerun resumes
them (``objsearch benchmark --resume``), so ``--stage table`` only rebuilds the table. The real
houses' room counts are 3, 4, 6, 6 and 7: four groups of generated houses per style.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
REAL = {  # name: (world, placements); the split is corpora/real.yaml's
    "hsr_apartment": "examples/houses/hsr_apartment",
    "hsr_mock_home": "examples/houses/hsr_mock_home",
    "pal_home": "examples/houses/pal_home",
    "plasys_house": "examples/houses/plasys_house",
    "small_house": "examples/small_house",
}
PROTOCOLS = {"room": ["--protocol", "room", "--starts", "entrance"], "house": ["--protocol", "house", "--starts", "home"]}
STYLES = ("procthor", "home")
SEED = 7007  #: the generated houses' series: in neither split of corpora/default.yaml or corpora/home.yaml
N_BOOT = 4000


def _bench(args: list[str], out: Path) -> None:
    cmd = ["objsearch", "-q", "benchmark", *args, "--planner", "rate", "--planner", "random", "--jobs", "1",
           "-o", str(out)]
    cmd += ["--resume"] if (out / "episodes.jsonl").exists() else []
    out.parent.mkdir(parents=True, exist_ok=True)
    print("+", " ".join(cmd), file=sys.stderr, flush=True)
    subprocess.run(cmd, check=True, cwd=ROOT)


def rooms_of(name: str) -> int:
    return len(yaml.safe_load((ROOT / REAL[name] / "world.yaml").read_text())["rooms"])


def real_area(name: str) -> float:
    from objsearch.world import load_world, polygon_area

    return sum(polygon_area(r.polygon) for r in load_world(ROOT / REAL[name] / "world.yaml").rooms)


def generated_area(style: str, n: int, houses: int) -> float:
    """Mean floor area [m²] (rooms' insides) of the matched generated houses."""
    from objsearch.housegen import RES, HouseOptions, generate_house

    opts = HouseOptions(rooms=(n, n), style=style)
    return float(np.mean([sum((r.rect.h - 2) * (r.rect.w - 2) for r in generate_house(SEED, i, opts).rooms) * RES**2
                          for i in range(houses)]))


def run_real(out: Path, seeds: int) -> None:
    for proto, flags in PROTOCOLS.items():
        for name, folder in REAL.items():
            _bench([str(ROOT / folder / "world.yaml"), "--placements", str(ROOT / folder / "targets.yaml"), *flags,
                    "--seeds", str(seeds)], out / f"real_{proto}" / name)


def run_generated(out: Path, style: str, houses: dict, protocols=tuple(PROTOCOLS)) -> None:
    """``houses``: {protocol: N}: the first N houses of series :data:`SEED` with n rooms."""
    for n in sorted({rooms_of(h) for h in REAL}):
        for proto, flags in PROTOCOLS.items():
            if proto not in protocols:
                continue
            manifest = out / "manifests" / f"{style}_{n}rooms_{houses[proto]}.yaml"
            manifest.parent.mkdir(parents=True, exist_ok=True)
            manifest.write_text(yaml.safe_dump({
                "name": f"{style}_{n}rooms", "generator": {"style": style, "rooms": str(n)},
                "splits": {"test": [{"generate": {"seed": SEED, "count": houses[proto]}}]}}, sort_keys=False))
            _bench(["--corpus", str(manifest), "--houses", str(houses[proto]), *flags, "--seeds", "1"],
                   out / f"{style}_{proto}" / f"{n}rooms")


def _sums(folder: Path, by: str):
    """Per cluster (``world`` or placement): summed distance of rate and of random over paired episodes."""
    recs = [json.loads(line) for line in (folder / "episodes.jsonl").read_text().splitlines() if line.strip()]
    recs = list({r["episode"]: r for r in recs}.values())  # a resumed run never counts an episode twice
    key = lambda r: (r["world"], r["target"], r["x"], r["y"], r["seed"], r["start"])  # noqa: E731
    ref = {key(r): r["distance_m"] for r in recs if r["planner"] == "random"}
    out: dict = {}
    for r in recs:
        if r["planner"] == "rate" and key(r) in ref:
            c = r["world"] if by == "world" else (r["world"], r["target"], r["x"], r["y"])
            a, b = out.get(c, (0.0, 0.0))
            out[c] = (a + r["distance_m"], b + ref[key(r)])
    if not out:
        return None
    a, b = np.array(list(out.values()), float).T
    return a, b


def _have(folder: Path) -> bool:
    """Whether ``folder`` holds paired episodes (a run cut short counts for the houses it finished)."""
    return (folder / "episodes.jsonl").exists() and _sums(folder, "world") is not None


def _boot(a, b, rng):
    idx = rng.integers(0, len(a), (N_BOOT, len(a)))
    return a[idx].sum(axis=1) / b[idx].sum(axis=1)


def table(out: Path) -> str:
    split = {e["name"]: s for s, es in yaml.safe_load((ROOT / "corpora/real.yaml").read_text())["splits"].items()
             for e in es}
    rng = np.random.default_rng(24)
    lines = ["| house | split | rooms, m² | protocol | measured (real) | style: matched houses' m² | predicted (N houses) "
             "| predicted / measured |", "|---|---|---|---|---|---|---|---|"]
    areas: dict = {}
    for name in REAL:
        n = rooms_of(name)
        for proto in PROTOCOLS:
            f = out / f"real_{proto}" / name
            if not _have(f):
                continue
            ra, rb = _sums(f, "placement")
            rboot = _boot(ra, rb, rng)
            meas = ra.sum() / rb.sum()
            mlo, mhi = np.percentile(rboot, [2.5, 97.5])
            for style in STYLES:
                g = out / f"{style}_{proto}" / f"{n}rooms"
                if not _have(g):
                    continue
                ga, gb = _sums(g, "world")
                if (style, n) not in areas:
                    areas[style, n] = generated_area(style, n, len(ga))
                gboot = _boot(ga, gb, rng)
                pred = ga.sum() / gb.sum()
                plo, phi = np.percentile(gboot, [2.5, 97.5])
                q = gboot / rboot
                qlo, qhi = np.nanpercentile(q, [2.5, 97.5])
                lines.append(f"| {name} | {split.get(name, '-')} | {n}, {real_area(name):.0f} | {proto} | {meas:.2f} "
                             f"[{mlo:.2f}, {mhi:.2f}] | {style}: {areas[style, n]:.0f} | {pred:.2f} [{plo:.2f}, {phi:.2f}] "
                             f"({len(ga)}) | **{pred / meas:.2f}** "
                             f"[{qlo:.2f}, {qhi:.2f}] |")
    return "\n".join(lines)


def summary(out: Path) -> str:
    """Per style and protocol: every matched generated house pooled against the five real houses
    pooled (each real house's placements the clusters), and the spread of the per-house ratios."""
    rng = np.random.default_rng(25)
    lines = ["| protocol | style | predicted (all matched houses) | measured (5 real houses) | predicted / measured "
             "| per house: predicted / measured |", "|---|---|---|---|---|---|"]
    for proto in PROTOCOLS:
        real = [_sums(out / f"real_{proto}" / n, "placement") for n in REAL if _have(out / f"real_{proto}" / n)]
        if not real:
            continue
        ra, rb = (np.concatenate(x) for x in zip(*real))
        rboot = _boot(ra, rb, rng)
        for style in STYLES:
            per = {}
            for name in REAL:
                g = out / f"{style}_{proto}" / f"{rooms_of(name)}rooms"
                if _have(g) and _have(out / f"real_{proto}" / name):
                    ga, gb = _sums(g, "world")
                    ma, mb = _sums(out / f"real_{proto}" / name, "placement")
                    per[name] = (ga.sum() / gb.sum()) / (ma.sum() / mb.sum())
            groups = [_sums(g, "world") for g in sorted((out / f"{style}_{proto}").glob("*rooms")) if _have(g)]
            if not groups:
                continue
            ga, gb = (np.concatenate(x) for x in zip(*groups))
            gboot = _boot(ga, gb, rng)
            pred, meas = ga.sum() / gb.sum(), ra.sum() / rb.sum()
            lo, hi = np.nanpercentile(gboot / rboot, [2.5, 97.5])
            plo, phi = np.percentile(gboot, [2.5, 97.5])
            mlo, mhi = np.percentile(rboot, [2.5, 97.5])
            lines.append(f"| {proto} | {style} | {pred:.2f} [{plo:.2f}, {phi:.2f}] ({len(ga)} houses) | {meas:.2f} "
                         f"[{mlo:.2f}, {mhi:.2f}] | **{pred / meas:.2f}** [{lo:.2f}, {hi:.2f}] | "
                         + ", ".join(f"{k} {v:.2f}" for k, v in per.items()) + " |")
    return "\n".join(lines)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--houses", type=int, default=8, help="generated houses per room count and style, protocol room")
    ap.add_argument("--houses-house", type=int, default=4,
                    help="the same for whole-house searches from home (each one is several times longer)")
    ap.add_argument("--seeds-real", type=int, default=2, help="seeds per placement on the real houses")
    ap.add_argument("--stage", choices=["all", "real", "procthor", "home", "table"], default="all")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "figures" / "corpus_prediction")
    ap.add_argument("--protocol", choices=list(PROTOCOLS), action="append",
                    help="only this protocol's generated runs (repeatable; two processes can share the work)")
    a = ap.parse_args(argv)
    if a.stage in ("all", "real"):
        run_real(a.out, a.seeds_real)
    for style in STYLES:
        if a.stage in ("all", style):
            run_generated(a.out, style, {"room": a.houses, "house": a.houses_house}, a.protocol or tuple(PROTOCOLS))
    text = table(a.out) + "\n\n" + summary(a.out)
    (a.out / "table.md").write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
