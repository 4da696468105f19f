"""Many simulated searches (worlds × placements × strategies × seeds × starts) and their summary
tables, laid out like Tables I and III of the paper (METHOD.md §6)."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Callable

import numpy as np

from .errors import InputError
from .search import STRATEGIES, SearchConfig

#: extension switches that can follow a strategy name: ``paper+occlusion+path``
SWITCHES = {
    "occlusion": lambda c: replace(c, sensor=replace(c.sensor, occlusion=True)),
    "path": lambda c: replace(c, distance="path"),
    "bayes": lambda c: replace(c, update="bayes"),
    "here": lambda c: replace(c, look_from_here=True),
    "rate": lambda c: replace(c, selection="rate"),
    "joint": lambda c: replace(c, selection="rate", rooms="joint"),
}

#: the paper's averages (Hernandez et al. 2020): Table I (method, simulated home), Table III (random baseline)
PAPER = {
    "paper": {"time_s": 157.87, "distance_m": 1.44, "coverage": 0.19, "viewpoints": 1.42, "segments": 1.75},
    "random": {"time_s": 395.31, "distance_m": 4.41, "coverage": 0.28, "viewpoints": 2.16, "segments": 9.09},
}
METRICS = ("found", "time_s", "distance_m", "coverage", "viewpoints", "segments", "rooms_searched", "spl")


def parse_strategy(name: str, config: SearchConfig) -> tuple[str, SearchConfig]:
    """``paper+occlusion+bayes`` → ("paper", config with those switches on)."""
    base, *switches = name.split("+")
    if base not in STRATEGIES:
        raise InputError(f"strategy: unknown {base!r} (known: {', '.join(STRATEGIES)}; switches: {', '.join(SWITCHES)})")
    for s in switches:
        if s not in SWITCHES:
            raise InputError(f"strategy {name!r}: unknown switch {s!r} (known: {', '.join(SWITCHES)})")
        config = SWITCHES[s](config)
    return base, config


_SHARED: dict = {}


def _run(job):
    from .simulation import run_episode

    wkey, pl, strategy, seed, start = job
    world = _SHARED["worlds"][wkey]
    base, cfg = parse_strategy(strategy, _SHARED["config"])
    cameras = _SHARED.get("cameras") or {}
    rec = run_episode(world, _SHARED["priors"], pl, cfg, strategy=base, seed=seed, start=start, robot=_SHARED["robot"],
                      in_room=_SHARED.get("in_room", False), camera=cameras.get(pl.target))
    rec["strategy"] = strategy
    rec["world"] = wkey
    rec["start"] = start if isinstance(start, str) else ",".join(map(str, start))
    if not _SHARED.get("keep_path"):
        rec.pop("path", None)
    return rec


def iterate(worlds: dict, placements: dict, priors, config, robot, strategies, seeds, starts=("entrance",), jobs=1,
            keep_path=False, in_room=False, cameras: dict | None = None):
    """Episodes for every combination, yielded in job order as they finish (for streaming output).

    ``worlds`` and ``placements`` are keyed by world name. Workers are forked, so worlds and priors
    are shared, not pickled. ``in_room``: the paper's protocol (search confined to the target's room,
    from its entrance). ``cameras``: target → :class:`~objsearch.simulation.ImageCamera`.
    """
    for s in strategies:
        parse_strategy(s, config)
    _SHARED.update(worlds=worlds, priors=priors, config=config, robot=robot, keep_path=keep_path, in_room=in_room,
                   cameras=cameras)
    job_list = [(w, pl, s, seed, start) for w in worlds for start in starts for s in strategies
                for pl in placements[w] for seed in seeds]
    yield len(job_list)
    if jobs > 1:
        from multiprocessing import get_context

        with get_context("fork").Pool(jobs) as pool:
            yield from pool.imap(_run, job_list, chunksize=1)
    else:
        yield from map(_run, job_list)


def run(worlds: dict, placements: dict, priors, config, robot, strategies, seeds, starts=("entrance",), jobs=1,
        keep_path=False, progress: Callable[[int, int, dict], None] | None = None, in_room=False,
        cameras: dict | None = None) -> list[dict]:
    """All episodes of :func:`iterate` as a list; ``progress(i, n, record)`` after each."""
    it = iterate(worlds, placements, priors, config, robot, strategies, seeds, starts, jobs, keep_path, in_room, cameras)
    n = next(it)
    out = []
    for i, rec in enumerate(it, 1):
        out.append(rec)
        if progress:
            progress(i, n, rec)
    return out


def mean_ci(x) -> tuple[float, float]:
    """Mean and the half-width of its 95 % confidence interval (normal approximation)."""
    x = np.asarray(x, dtype=float)
    if len(x) == 0:
        return math.nan, math.nan
    if len(x) == 1:
        return float(x[0]), math.nan
    return float(x.mean()), float(1.96 * x.std(ddof=1) / math.sqrt(len(x)))


def summary(records: list[dict], by=("start", "strategy")):
    """A pandas DataFrame of the metrics' means per group (and ``n``)."""
    import pandas as pd

    df = pd.DataFrame(records)
    g = df.groupby(list(by), sort=False)
    out = g[list(METRICS)].mean()
    out.insert(0, "n", g.size())
    return out.reset_index()


def markdown_table(df, floatfmt=".2f") -> str:
    cols = list(df.columns)
    lines = ["| " + " | ".join(cols) + " |", "|" + "|".join("---" for _ in cols) + "|"]
    for _, row in df.iterrows():
        cells = []
        for c in cols:
            v = row[c]
            cells.append(format(v, floatfmt) if isinstance(v, (float, np.floating)) else str(v))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _paper_variants(df) -> list[str]:
    """The run's ``paper`` strategies (``paper``, ``paper+rate``, ...) in the order they appear."""
    return [s for s in dict.fromkeys(df.strategy) if s.split("+")[0] == "paper"] if len(df) else []


def paper_comparison(records, start="entrance") -> str:
    """Tables I and III side by side with the paper's averages, for episodes from ``start``: every
    ``paper`` variant of the run, ``random``, and each one's ratios to ``random`` next to the paper's."""
    import pandas as pd

    df = pd.DataFrame([r for r in records if r.get("start") == start])
    keys = list(PAPER["paper"])
    variants = _paper_variants(df)

    def means(strategy):
        sub = df[df.strategy == strategy] if len(df) else df
        return {k: sub[k].mean() if len(sub) else math.nan for k in keys}

    rows = [{"": f"{s} (objsearch, this house)", **means(s)} for s in variants or ["paper"]]
    rows.append({"": "paper (paper, Table I)", **PAPER["paper"]})
    rows.append({"": "random (objsearch, this house)", **means("random")})
    rows.append({"": "random (paper, Table III)", **PAPER["random"]})
    base = means("random")
    for s in variants:
        m = means(s)
        rows.append({"": f"{s} / random (objsearch)", **{k: m[k] / base[k] if base[k] else math.nan for k in keys}})
    rows.append({"": "paper / random (paper, Tables I / III)", **{k: PAPER["paper"][k] / PAPER["random"][k] for k in keys}})
    return markdown_table(pd.DataFrame(rows))


def ratio_intervals(records, start="entrance", keys=("time_s", "distance_m", "segments"), n_boot=2000, seed=0) -> str:
    """Each ``paper`` variant's mean / random's mean with a 95 % bootstrap interval, as a Markdown table.

    Episodes are paired with random's by (world, target, x, y, seed) and the pairs resampled with
    replacement, so the interval reflects which placements and seeds happened to be drawn.
    """
    import pandas as pd

    df = pd.DataFrame([r for r in records if r.get("start") == start])
    if not len(df) or "random" not in set(df.strategy):
        return ""
    pair = [c for c in ("world", "target", "x", "y", "seed") if c in df.columns]
    base = df[df.strategy == "random"][pair + list(keys)]
    rng = np.random.default_rng(seed)
    rows = []
    for s in _paper_variants(df):
        joined = df[df.strategy == s][pair + list(keys)].merge(base, on=pair, suffixes=("", "_random"))
        if not len(joined):
            continue
        idx = rng.integers(0, len(joined), (n_boot, len(joined)))
        row = {"": f"{s} / random", "pairs": len(joined)}
        for k in keys:
            a, b = joined[k].to_numpy(float), joined[k + "_random"].to_numpy(float)
            with np.errstate(invalid="ignore", divide="ignore"):
                boot = a[idx].mean(axis=1) / b[idx].mean(axis=1)
            lo, hi = np.nanpercentile(boot, [2.5, 97.5])
            row[k] = f"{a.mean() / b.mean():.2f} [{lo:.2f}, {hi:.2f}]"
        rows.append(row)
    return markdown_table(pd.DataFrame(rows)) if rows else ""


EPISODE_METRICS = ["found", "time_s", "distance_m", "coverage", "viewpoints", "segments", "spl"]


def _group_means(rows, by, sort):
    import pandas as pd

    df = pd.DataFrame(rows)
    if not len(df):
        return df
    g = df.groupby(by, sort=sort)
    out = g[EPISODE_METRICS].mean()
    out.insert(0, "n", g.size())
    return out.reset_index()


def first_room_subset(records, start="entrance"):
    """Means per strategy over the episodes whose target lies in the first room searched (the paper's setting)."""
    rows = [r for r in records if r.get("start") == start and r.get("target_room") == r.get("first_room")]
    return _group_means(rows, "strategy", sort=False)


def per_target(records, strategy="paper", start="entrance"):
    """Means per target for one strategy and start."""
    rows = [r for r in records if r.get("strategy") == strategy and r.get("start") == start]
    return _group_means(rows, "target", sort=True)


def plot_distributions(records, path, overwrite=True):
    """Box plots of distance and time per strategy (and start)."""
    import pandas as pd

    from .plotting import _plt, _save

    plt = _plt()
    df = pd.DataFrame(records)
    groups = [(f"{s}\n{st}", sub) for (st, s), sub in df.groupby(["start", "strategy"], sort=False)]
    fig, axes = plt.subplots(1, 2, figsize=(max(8, 1.3 * len(groups)), 4.2))
    for ax, metric, label in ((axes[0], "distance_m", "distance travelled [m]"), (axes[1], "time_s", "time [s]")):
        ax.boxplot([g[metric].values for _, g in groups], showmeans=True)
        ax.set_xticks(range(1, len(groups) + 1), [n for n, _ in groups], fontsize=7)
        ax.set_ylabel(label)
        ax.grid(axis="y", alpha=0.3)
    fig.suptitle("objsearch benchmark: distributions per strategy and start", fontsize=10)
    _save(fig, path, 130, overwrite)
