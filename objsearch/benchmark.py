"""Many simulated searches (worlds × placements × planners × seeds × starts) and their summary
tables, laid out like Tables I and III of the paper (METHOD.md §6)."""

from __future__ import annotations

import math

import numpy as np

#: the paper's averages (Hernandez et al. 2020): Table I (method, simulated home), Table III (random baseline)
PAPER = {
    "paper": {"time_s": 157.87, "distance_m": 1.44, "coverage": 0.19, "viewpoints": 1.42, "segments": 1.75},
    "random": {"time_s": 395.31, "distance_m": 4.41, "coverage": 0.28, "viewpoints": 2.16, "segments": 9.09},
}
METRICS = ("found", "time_s", "distance_m", "coverage", "viewpoints", "segments", "rooms_searched", "spl")


#: an episode record's fields as a resumed run reads them back (objsearch.simulation.run_episode,
#: objsearch.engine.run_job): kind, and the range of a number; other fields are kept as they are
_TEXT, _FLAG = "text", "flag"
RECORD_FIELDS = {
    "target": _TEXT, "planner": _TEXT, "profile": _TEXT, "settings": _TEXT, "world": _TEXT, "start": _TEXT,
    "x": (-1e6, 1e6, False), "y": (-1e6, 1e6, False), "seed": (0, 2**63 - 1, True), "found": _FLAG,
    "distance_m": (0, 1e7, False), "time_s": (0, 1e9, False), "coverage": (0, 1, False),
    "viewpoints": (0, 1e9, True), "segments": (0, 1e9, True), "rooms_searched": (0, 1e6, True), "spl": (0, 1, False),
}
OPTIONAL_FIELDS = {"success": _FLAG, "first_room": _TEXT, "target_room": _TEXT, "shortest_m": (0, 1e7, False),
                   "passes": (1, 1e9, True), "plan_cuts": (0, 1e9, True), "beta": (-1e6, 1e6, False), "phase": _TEXT,
                   "episode": _TEXT, "protocol": ("room", "house")}


def check_record(rec: dict, required=RECORD_FIELDS) -> None:
    """An episode record read back (a resumed log) checked as input: each field of ``required``
    present, and each known field of its kind and in its range. Raises ValueError / KeyError naming
    the field (:func:`objsearch.fileio.read_log` adds the file and the line)."""
    for key, kind in {**required, **OPTIONAL_FIELDS}.items():
        if key not in rec:
            if key in required:
                raise KeyError(key)
            continue
        v = rec[key]
        if v is None and key not in required:
            continue
        if isinstance(kind, tuple) and isinstance(kind[0], str):  # one of these names
            if v not in kind:
                raise ValueError(f"{key}: expected one of {', '.join(kind)}, got {v!r}"[:200])
        elif kind == _TEXT:
            if not isinstance(v, str) or not v or len(v) > 10_000:
                raise ValueError(f"{key}: expected a name, got {v!r}"[:200])
        elif kind == _FLAG:
            if not isinstance(v, bool):
                raise ValueError(f"{key}: expected true or false, got {v!r}"[:200])
        else:
            from .fileio import check_number

            check_number(v, key, *kind)  # an InputError is a ValueError: read_log names the line


def mean_ci(x) -> tuple[float, float]:
    """Mean and the half-width of its 95 % confidence interval (normal approximation)."""
    x = np.asarray(x, dtype=float)
    if len(x) == 0:
        return math.nan, math.nan
    if len(x) == 1:
        return float(x[0]), math.nan
    return float(x.mean()), float(1.96 * x.std(ddof=1) / math.sqrt(len(x)))


def summary(records: list[dict], by=("start", "planner")):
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


#: planners that are baselines or references, not a method to compare with the paper's Table I
REFERENCE_PLANNERS = ("random", "oracle", "uniform")


def _paper_variants(df) -> list[str]:
    """The run's planners that are methods (not ``random`` or a reference), in the order they appear."""
    return [s for s in dict.fromkeys(df.planner) if s not in REFERENCE_PLANNERS] if len(df) else []


def paper_comparison(records, start="entrance", where="this house") -> str:
    """Tables I and III side by side with the paper's averages, for episodes from ``start``: every
    ``paper`` variant of the run, ``random``, and each one's ratios to ``random`` next to the paper's."""
    import pandas as pd

    df = pd.DataFrame([r for r in records if r.get("start") == start])
    keys = list(PAPER["paper"])
    variants = _paper_variants(df)

    def means(planner):
        sub = df[df.planner == planner] if len(df) else df
        return {k: sub[k].mean() if len(sub) else math.nan for k in keys}

    rows = [{"": f"{s} (objsearch, {where})", **means(s)} for s in variants]
    rows.append({"": "paper (paper, Table I)", **PAPER["paper"]})
    rows.append({"": f"random (objsearch, {where})", **means("random")})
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
    if not len(df) or "random" not in set(df.planner):
        return ""
    pair = [c for c in ("world", "target", "x", "y", "seed") if c in df.columns]
    base = df[df.planner == "random"][pair + list(keys)]
    rng = np.random.default_rng(seed)
    rows = []
    for s in _paper_variants(df):
        joined = df[df.planner == s][pair + list(keys)].merge(base, on=pair, suffixes=("", "_random"))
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
    """Means per planner over the episodes in which *every* planner of the run searched the
    target's room first (the paper's setting: the target is in the room searched), so that each
    row averages the same placements and seeds.

    An episode is (world, target, x, y, seed) at ``start``; it counts when each planner has a
    record of it whose ``first_room`` is its ``target_room``. Each planner's own subset would not
    do: ``random``'s first room is its own shuffle and ``oracle``'s always the target's, so
    the rows would average different, differently hard placements.
    """
    rows = [r for r in records if r.get("start") == start]
    planners = set(r.get("planner") for r in rows)
    first = {}
    for r in rows:
        hit = r.get("target_room") is not None and r.get("target_room") == r.get("first_room")
        first.setdefault(_episode_key(r), {})[r.get("planner")] = hit
    same = {k for k, hits in first.items() if set(hits) == planners and all(hits.values())}
    return _group_means([r for r in rows if _episode_key(r) in same], "planner", sort=False)


def _episode_key(r):
    return tuple(r.get(c) for c in ("world", "target", "x", "y", "seed"))


def per_target(records, planner="paper", start="entrance"):
    """Means per target for one planner and start."""
    rows = [r for r in records if r.get("planner") == planner and r.get("start") == start]
    return _group_means(rows, "target", sort=True)


def distribution_groups(records):
    """Box-plot groups per (start, planner), in first-seen order: ``(label, found, n_missed)``.

    ``found`` holds the records of the episodes that found the target. A search that gave up ran
    until its rooms were covered (or its budget ran out): mixing its distance into the same box
    would blur what a found search costs, so misses are counted apart, not plotted.
    """
    groups: dict[tuple, list] = {}
    for r in records:
        groups.setdefault((r.get("start"), r.get("planner")), []).append(r)
    return [(f"{s}\n{st}", [r for r in rs if r.get("found")], sum(1 for r in rs if not r.get("found")))
            for (st, s), rs in groups.items()]


def plot_distributions(records, path, overwrite=True):
    """Box plots of distance and time per planner (and start), found episodes only."""
    from matplotlib.lines import Line2D

    from .plotting import _plt, _save

    plt = _plt()
    groups = distribution_groups(records)
    fig, axes = plt.subplots(1, 2, sharey=True, figsize=(11, max(3.0, 0.45 * len(groups) + 1.2)))
    names = [f"{n.replace(chr(10), ', ')}: {len(f)} of {len(f) + m} found" for n, f, m in groups]
    import matplotlib

    # `orientation` replaced `vert` in Matplotlib 3.10 (and `vert` warns from 3.11)
    sideways = ({"orientation": "horizontal"} if tuple(map(int, matplotlib.__version__.split(".")[:2])) >= (3, 10)
                else {"vert": False})
    for ax, metric, label in ((axes[0], "distance_m", "distance travelled [m]"), (axes[1], "time_s", "time [s]")):
        ax.boxplot([[r[metric] for r in f] for _, f, _ in groups], showmeans=True, **sideways)
        ax.set_xlabel(label)
        ax.grid(axis="x", alpha=0.3)
    axes[0].set_yticks(range(1, len(groups) + 1), names, fontsize=7)
    axes[0].invert_yaxis()
    axes[1].legend([Line2D([], [], color="C1"), Line2D([], [], marker="^", color="green", linestyle="none")],
                   ["median", "mean"], fontsize=7, loc="lower right")
    fig.suptitle("objsearch benchmark: episodes that found the target, per planner and start", fontsize=10)
    _save(fig, path, 130, overwrite, bottom=0.15, left=0.33)


# ---------------------------------------------------------------------------------------------
# Over a corpus: houses are the unit of resampling

N_BOOT = 2000
PAIR = ("world", "target", "x", "y", "seed", "start")


def cluster_bootstrap(a_sums, b_sums, n_boot=N_BOOT, rng=None) -> np.ndarray:
    """Bootstrap samples of Σ a / Σ b, resampling clusters (houses) with replacement.

    ``a_sums[h]`` and ``b_sums[h]`` are house h's totals over its paired episodes (planner and
    reference), so a resample's ratio of means is the ratio of its houses' summed totals.
    """
    a, b = np.asarray(a_sums, float), np.asarray(b_sums, float)
    rng = np.random.default_rng(rng)
    idx = rng.integers(0, len(a), (n_boot, len(a)))
    with np.errstate(invalid="ignore", divide="ignore"):
        return a[idx].sum(axis=1) / b[idx].sum(axis=1)


def paired_house_sums(records, planner, reference="random", start=None, keys=("distance_m",)):
    """(houses, {key: (sums of planner, sums of reference)}, pairs) over episodes paired by world,
    placement, seed and start."""
    import pandas as pd

    df = pd.DataFrame([r for r in records if start is None or r.get("start") == start])
    pair = [c for c in PAIR if c in df.columns]
    base = df[df.planner == reference][pair + list(keys)]
    joined = df[df.planner == planner][pair + list(keys)].merge(base, on=pair, suffixes=("", "_ref"))
    g = joined.groupby("world", sort=True)
    sums = {k: (g[k].sum().to_numpy(float), g[k + "_ref"].sum().to_numpy(float)) for k in keys}
    return list(g.groups), sums, len(joined)


def cluster_ratio_table(records, start="entrance", keys=("distance_m", "time_s", "segments"), reference="random",
                        n_boot=N_BOOT, seed=0) -> str:
    """Every planner's mean / ``reference``'s with a house-clustered 95 % interval, as Markdown."""
    import pandas as pd

    planners = [s for s in dict.fromkeys(r["planner"] for r in records if r.get("start") == start) if s != reference]
    rows = []
    for s in planners:
        houses, sums, n = paired_house_sums(records, s, reference, start, keys)
        if not n:
            continue
        row = {"": f"{s} / {reference}", "houses": len(houses), "pairs": n}
        for k in keys:
            a, b = sums[k]
            boot = cluster_bootstrap(a, b, n_boot, [seed, len(rows)])
            lo, hi = np.nanpercentile(boot, [2.5, 97.5])
            row[k] = f"{a.sum() / b.sum():.2f} [{lo:.2f}, {hi:.2f}]"
        rows.append(row)
    return markdown_table(pd.DataFrame(rows)) if rows else ""


def success_table(records, start="entrance") -> str:
    """Per planner: episodes, houses, found, success, SPL, and SPL over episodes with ℓ > 0."""
    import pandas as pd

    df = pd.DataFrame([r for r in records if r.get("start") == start])
    rows = []
    for s, sub in df.groupby("planner", sort=False):
        far = sub[sub["shortest_m"].fillna(0) > 0] if "shortest_m" in sub else sub.iloc[:0]
        rows.append({"planner": s, "n": len(sub), "houses": sub["world"].nunique(), "found": sub["found"].mean(),
                     "success": sub["success"].mean() if "success" in sub else math.nan, "SPL": sub["spl"].mean(),
                     "n (ℓ > 0)": len(far), "SPL (ℓ > 0)": far["spl"].mean() if len(far) else math.nan,
                     "distance_m": sub["distance_m"].mean()})
    return markdown_table(pd.DataFrame(rows))


def plot_per_house(records, path, reference="random", metric="distance_m", overwrite=True):
    """Per planner, each house's mean ``metric`` / the reference's in the same house (log scale)."""
    from .plotting import _plt, _save

    plt = _plt()
    planners = [s for s in dict.fromkeys(r["planner"] for r in records) if s != reference]
    fig, ax = plt.subplots(figsize=(max(6, 1.4 * len(planners) + 2), 4.2))
    rng = np.random.default_rng(0)
    for k, s in enumerate(planners):
        _, sums, n = paired_house_sums(records, s, reference, None, (metric,))
        a, b = sums[metric]
        with np.errstate(invalid="ignore", divide="ignore"):
            ratio = a / b
        ratio = ratio[np.isfinite(ratio) & (ratio > 0)]
        if not len(ratio):
            continue
        ax.boxplot([ratio], positions=[k], widths=0.5, showfliers=False)
        ax.scatter(k + rng.uniform(-0.18, 0.18, len(ratio)), ratio, s=8, alpha=0.5, color="#1f5fa8", zorder=3)
    ax.axhline(1.0, color="#c62828", lw=0.8, ls="--")
    ax.set_yscale("log")
    ax.set_xticks(range(len(planners)), planners, fontsize=8)
    ax.set_ylabel(f"{metric} / {reference}'s, per house")
    ax.grid(axis="y", alpha=0.3)
    fig.suptitle("objsearch benchmark: per-house spread of the ratio to random", fontsize=10)
    _save(fig, path, 130, overwrite)


def between_table(records, start="entrance", keys=("distance_m", "time_s"), low="uniform", high="oracle",
                  n_boot=N_BOOT, seed=0) -> str:
    """Where each planner sits between two references: (mean_low − mean_s) / (mean_low − mean_high),
    0 = as ``low`` (the planner without priors), 1 = as ``high`` (the planner told where the target
    is), over episodes paired across the three, with a house-clustered 95 % interval."""
    import pandas as pd

    df = pd.DataFrame([r for r in records if r.get("start") == start])
    if not len(df) or not {low, high} <= set(df.planner):
        return ""
    pair = [c for c in PAIR if c in df.columns]
    refs = df[df.planner == low][pair + list(keys)].merge(df[df.planner == high][pair + list(keys)], on=pair,
                                                           suffixes=("_low", "_high"))
    rows = []
    for s in dict.fromkeys(df.planner):
        if s in (low, high):
            continue
        j = df[df.planner == s][pair + list(keys)].merge(refs, on=pair)
        if not len(j):
            continue
        g = j.groupby("world", sort=True)
        row = {"planner": s, "houses": g.ngroups, "pairs": len(j)}
        rng = np.random.default_rng([seed, len(rows)])
        idx = rng.integers(0, g.ngroups, (n_boot, g.ngroups))
        for k in keys:
            S, L, H = (g[c].sum().to_numpy(float) for c in (k, k + "_low", k + "_high"))
            with np.errstate(invalid="ignore", divide="ignore"):
                point = (L.sum() - S.sum()) / (L.sum() - H.sum())
                boot = (L[idx].sum(1) - S[idx].sum(1)) / (L[idx].sum(1) - H[idx].sum(1))
            lo, hi = np.nanpercentile(boot, [2.5, 97.5]) if np.isfinite(boot).any() else (math.nan, math.nan)
            row[k] = f"{point:.2f} [{lo:.2f}, {hi:.2f}]"
        rows.append(row)
    return markdown_table(pd.DataFrame(rows)) if rows else ""


def world_kind(key: str) -> str:
    """``generated`` for a corpus's generated house (``s2002/house_007``), else the world's own key."""
    import re

    return "generated" if re.fullmatch(r"s\d+/house_\d+", str(key)) else str(key)


def by_world_kind(records, start="entrance", reference="random") -> str:
    """Means per planner for the generated houses and for each real world, with distance and
    segments relative to ``reference`` on the same rows: the real-house row beside the corpus."""
    import pandas as pd

    df = pd.DataFrame([r for r in records if r.get("start") == start])
    if not len(df):
        return ""
    df["kind"] = df["world"].map(world_kind)
    rows = []
    for kind, sub in df.groupby("kind", sort=True):
        ref = sub[sub.planner == reference]
        for s, g in sub.groupby("planner", sort=False):
            rows.append({"worlds": kind, "houses": g["world"].nunique(), "planner": s, "n": len(g), "found": g["found"].mean(),
                         "distance_m": g["distance_m"].mean(), "segments": g["segments"].mean(),
                         f"distance / {reference}": g["distance_m"].mean() / ref["distance_m"].mean() if len(ref) else math.nan,
                         f"segments / {reference}": g["segments"].mean() / ref["segments"].mean() if len(ref) else math.nan})
    return markdown_table(pd.DataFrame(rows))
