"""``objsearch tune-beta``: β of eq. (7) by Levenberg–Marquardt on simulated or measured searches."""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

import click

from .options import handle_errors, note, overwrite_opt, priors_opt
from .search_cmd import _pop_search, config_from, search_options


@click.command("tune-beta")
@click.argument("worlds", nargs=-1, type=click.Path(dir_okay=False))
@priors_opt
@click.option("--placements", "placement_files", multiple=True, type=click.Path(dir_okay=False),
              help="Placements per world [default: targets.yaml beside each world].")
@click.option("--corpus", "corpus_path", type=click.Path(dir_okay=False), default=None,
              help="Tune on a corpus manifest's `tune` split (never `test`) instead of WORLDS.")
@click.option("--houses", type=click.IntRange(min=1), default=None,
              help="With --corpus: only the first N generated houses of each group of `tune`.")
@click.option("--betas", default="0:4:0.25", show_default=True, help="Grid of beta: START:STOP:STEP or a list.")
@click.option("--seeds", type=click.IntRange(min=1), default=1, show_default=True, help="Seeds per placement and beta for the fit.")
@click.option("--holdout-seeds", type=click.IntRange(min=0), default=3, show_default=True,
              help="Further seeds (not used to fit) to compare beta* with beta = 0, 1 and the grid's best.")
@click.option("--measurements", type=click.Path(dir_okay=False), default=None,
              help="Fit measured data instead: CSV with at least beta,target,distance_m.")
@click.option("--strategy", default="paper", show_default=True, help="Strategy whose beta is tuned (paper, or with switches).")
@click.option("--jobs", type=click.IntRange(min=1), default=2, show_default=True)
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False), help="Profile YAML to write (the input profile with beta*).")
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False), default=None, help="PNG of the data and the fitted curve.")
@click.option("--report", type=click.Path(dir_okay=False), default=None, help="Markdown report (fit and held-out evaluation).")
@search_options
@overwrite_opt
@handle_errors
def tune_beta(worlds, priors, corpus_path, houses, placement_files, betas, seeds, holdout_seeds, measurements, strategy, jobs, output, plot_path,
              report, overwrite, start, **kwargs):
    """Tune beta of U = p(V) (1 + beta / d(V)) with scipy's least_squares(method='lm').

    Runs simulated searches over a grid of beta x placements x seeds (at least 100 points), fits
    d(beta) = a + b (beta - beta*)^2 to all of them, reports beta* with its standard error (from
    the Jacobian), the residuals and a plot, checks the fit, and writes a profile with beta*.

    \b
    Examples:
      objsearch tune-beta examples/small_house/world.yaml --betas 0:4:0.25 --seeds 1 --jobs 2 \\
        -o tuned.yaml --plot beta.png --report beta.md
      objsearch tune-beta --measurements real_runs.csv -o tuned.yaml
    """
    import numpy as np
    import pandas as pd

    from objsearch import benchmark
    from objsearch.errors import InputError
    from objsearch.fileio import atomic_text
    from objsearch.profile import save_profile
    from objsearch.tuning import fit_beta, parse_grid, plot_fit

    config, robot = config_from(_pop_search(kwargs))
    rows = None
    evaluation = None
    if measurements:
        try:
            df = pd.read_csv(measurements)
        except Exception as exc:  # pandas raises many types for a malformed CSV
            raise InputError(f"{measurements}: not a readable CSV ({type(exc).__name__})") from None
        missing = [c for c in ("beta", "target", "distance_m") if c not in df.columns]
        if missing:
            raise InputError(f"{measurements}: missing column(s) {', '.join(missing)}")
        rows = df
        source = str(measurements)
    else:
        if not worlds and not corpus_path:
            raise click.UsageError("give WORLD files or --corpus to simulate, or --measurements FILE.csv")
        if config.selection == "rate":
            raise InputError("search.selection: rate has no beta to tune (it weighs probability by the robot's "
                             "time, not by eq. (7)); tune with selection: utility")
        from objsearch.priors import load_priors

        p = load_priors(priors)
        from .search_cmd import world_set

        ws, pls, _ = world_set(worlds, placement_files, corpus_path, "tune", houses)  # tuning reads only `tune`
        grid = parse_grid(betas)
        n_points = len(grid) * sum(len(v) for v in pls.values()) * seeds
        if n_points < 100:
            note(f"warning: {n_points} data points; the method asks for about 100 (raise --seeds or the grid)")

        def collect(beta_values, seed_range, what):
            recs = []
            for k, b in enumerate(beta_values, 1):
                cfg = replace(config, beta=float(b))
                out = benchmark.run(ws, pls, p, cfg, robot, [strategy], seed_range, [start], jobs)
                for r in out:
                    r["beta"] = float(b)
                recs.extend(out)
                note(f"[{what} {k}/{len(beta_values)}] beta {b:g}: mean distance {np.mean([r['distance_m'] for r in out]):.2f} m")
            return pd.DataFrame(recs)

        rows = collect(grid, range(seeds), "fit")
        source = f"{len(rows)} simulated episodes ({', '.join(ws)})"
    group_cols = [c for c in ("world", "target", "x", "y", "placement") if c in rows.columns]
    groups = rows[group_cols].astype(str).agg("|".join, axis=1).to_numpy() if group_cols else None
    fit = fit_beta(rows["beta"].to_numpy(float), rows["distance_m"].to_numpy(float), groups)
    for w in fit.warnings:
        note(f"warning: {w}")
    note(f"beta* = {fit.beta_star:.3f} +/- {fit.beta_std:.3f} (n = {fit.n}, R^2 = {fit.r2:.3f}, F-test p = {fit.f_pvalue:.2g})")
    means = rows.groupby("beta")["distance_m"].mean()
    grid_best = float(means.idxmin())
    if not measurements and holdout_seeds:
        candidates = {"beta*": round(fit.beta_star, 3), "beta = 0 (greedy)": 0.0, "beta = 1 (Shubina & Tsotsos)": 1.0,
                      "grid's best": grid_best}
        held = collect(sorted(set(candidates.values())), range(seeds, seeds + holdout_seeds), "held-out")
        evaluation = []
        for name, b in candidates.items():
            m, ci = benchmark.mean_ci(held[held.beta == b]["distance_m"])
            f = held[held.beta == b]["found"].mean()
            evaluation.append({"beta": name, "value": b, "mean_distance_m": m, "ci95_m": ci, "found": f,
                               "n": int((held.beta == b).sum())})
    chosen = fit.beta_star if (fit.inside and not any("no minimum" in w for w in fit.warnings)) else grid_best
    if chosen != fit.beta_star:
        note(f"warning: the fit is not usable; the profile gets the grid's best beta {grid_best:g} instead")
    meta = {"tuned_by": "objsearch tune-beta", "command": " ".join(["objsearch"] + sys.argv[1:]), "data": source,
            "fit": {k: (round(v, 6) if isinstance(v, float) else v) for k, v in fit.summary().items()},
            "beta_used": round(float(chosen), 4)}
    if not measurements:  # what benchmark checks before it reports a world as held out
        meta["tuned_on"] = {"corpus": str(corpus_path) if corpus_path else None, "split": "tune" if corpus_path else None,
                            "worlds": list(ws)}
    if evaluation:
        meta["held_out"] = [{k: (round(v, 4) if isinstance(v, float) else v) for k, v in e.items()} for e in evaluation]
    save_profile(replace(config, beta=round(float(chosen), 4)), robot, output, meta=meta, overwrite=overwrite)
    if plot_path:
        plot_fit(rows["beta"].to_numpy(float), rows["distance_m"].to_numpy(float), fit, plot_path, overwrite=overwrite,
                 groups=groups)
    if report:
        with atomic_text(report, overwrite=overwrite) as fh:
            fh.write(render(fit, means, evaluation, meta, plot_path, report))
    click.echo(f"beta* = {fit.beta_star:.4f} +/- {fit.beta_std:.4f}; wrote {output}")


def render(fit, means, evaluation, meta, plot_path, report_path):
    import math
    import os

    import numpy as np

    b = fit.params[0]
    lines = ["## Tuning beta (Levenberg-Marquardt)", "", f"Regenerate with:\n\n```bash\n{meta['command']}\n```\n",
             f"Data: {meta['data']}. Model d_j(beta) = a_j + b (beta - beta*)^2, one offset a_j per placement "
             f"({fit.groups} groups), fitted to every episode with "
             "`scipy.optimize.least_squares(method='lm')` (docs/method.md explains why single episodes are not "
             "fitted one by one).", "",
             "| quantity | value |", "|---|---|",
             f"| beta* | {fit.beta_star:.3f} ± {fit.beta_std:.3f} (standard error from the Jacobian) |",
             f"| b, mean offset a_j | {b:.3f} m, {np.mean(fit.params[2:]):.2f} m |",
             f"| n, residual RMS | {fit.n}, {math.sqrt(fit.rss / fit.n):.2f} m |",
             f"| R² vs a constant, F-test p | {fit.r2:.3f}, {fit.f_pvalue:.2g} |",
             f"| beta* inside the grid [{fit.beta_range[0]:g}, {fit.beta_range[1]:g}] | {fit.inside} |",
             f"| beta written to the profile | {meta['beta_used']} |", ""]
    if fit.warnings:
        lines += ["Warnings: " + "; ".join(fit.warnings), ""]
    lines += ["Mean distance per beta (fit data):", "", "| beta | mean distance [m] |", "|---|---|"]
    lines += [f"| {bv:g} | {m:.2f} |" for bv, m in means.items()] + [""]
    if evaluation:
        lines += ["Held-out evaluation (seeds not used for the fit):", "",
                  "| beta | value | mean distance [m] | 95 % CI ± [m] | found | n |", "|---|---|---|---|---|---|"]
        lines += [f"| {e['beta']} | {e['value']:g} | {e['mean_distance_m']:.2f} | {e['ci95_m']:.2f} | {e['found']:.2f} | {e['n']} |"
                  for e in evaluation] + [""]
    if plot_path:
        rel = os.path.relpath(plot_path, Path(report_path).parent)
        lines += [f"![beta fit]({rel})", ""]
    return "\n".join(lines)
