"""``objsearch search`` (the main job) and ``objsearch simulate``."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import click

from .options import handle_errors, note, overwrite_opt, parse_xy, priors_opt, seed_opt, sensor_from, sensor_options


def _start(ctx, param, value):
    if value in ("entrance", "home"):
        return value
    return parse_xy(ctx, param, value)


def _config(kwargs, beta, sigma, rho, distance, update):
    from objsearch.search import SearchConfig

    sensor, radius = sensor_from(kwargs)
    return SearchConfig(sensor=sensor, robot_radius_m=radius, rho=rho, beta=beta, sigma=sigma, distance=distance, update=update)


def search_options(f):
    for o in reversed([
        click.option("--beta", type=float, default=1.0, show_default=True, help="beta of eq. (7)."),
        click.option("--sigma", type=float, default=0.9, show_default=True, help="Best-segment threshold (relative)."),
        click.option("--coverage", "rho", type=float, default=0.85, show_default=True, help="rho: a room is covered when C(r) > rho."),
        click.option("--distance", type=click.Choice(["euclidean", "path"]), default="euclidean", show_default=True),
        click.option("--update", type=click.Choice(["halve", "bayes"]), default="halve", show_default=True,
                     help="halve: eq. (10); bayes: Bayes' rule with the detector's miss rate."),
        click.option("--start", default="entrance", show_default=True, callback=_start,
                     help="entrance (of the first room searched), home, or X,Y[,YAW]."),
    ]):
        f = o(f)
    return f


@click.command("search")
@click.argument("world_yaml", type=click.Path(dir_okay=False))
@priors_opt
@click.option("--target", required=True, help="Target class, e.g. cup.")
@click.option("--placements", type=click.Path(dir_okay=False), default=None,
              help="Ground-truth placements [default: targets.yaml beside the world, if any].")
@click.option("--index", type=click.IntRange(min=0), default=None, help="Which placement of the target (counts from 0) [default: the first].")
@click.option("--strategy", type=click.Choice(["paper", "greedy", "shubina", "nearest", "random"]), default="paper", show_default=True)
@click.option("-o", "--output", required=True, type=click.Path(file_okay=False), help="Output folder.")
@search_options
@seed_opt
@sensor_options
@overwrite_opt
@handle_errors
def search(world_yaml, priors, target, placements, index, strategy, output, beta, sigma, rho, distance, update, start,
           seed, overwrite, **kwargs):
    """The main job: heat map, goal list and a whole simulated search of a target in a world.

    \b
    Writes into OUTPUT:
      TARGET.yaml/.npy   the probability map of the first room (eq. 1-2)
      heatmap.png        the map with viewpoints, V* and its best segments
      goals.yaml         the first goal list (one pose per best segment)
      episode.png        the simulated search: path driven, target, looks
      episode.json       its metrics (distance, time, coverage, viewpoints, segments, SPL)
    and prints the metrics as one JSON line on stdout.

    \b
    Example:
      objsearch search examples/small_house/world.yaml --target cup -o out/ --overwrite
    """
    import yaml

    from objsearch.fileio import atomic_text, dumps_record
    from objsearch.plotting import plot_probmap
    from objsearch.priors import load_priors
    from objsearch.probmap import ProbMap, build_probmap, save_probmap
    from objsearch.search import SearchLoop
    from objsearch.simulation import load_placements, run_episode, start_pose
    from objsearch.vocabulary import normalise
    from objsearch.world import load_world
    from .viewpoints_cmd import goal_list

    out = Path(output)
    out.mkdir(parents=True, exist_ok=True)
    target = normalise(target)
    p = load_priors(priors)
    world = load_world(world_yaml)
    p.check_target(target)
    config = _config(kwargs, beta, sigma, rho, distance, update)

    pm, notices = build_probmap(world, p, target, sigma_m=config.sigma_m)
    for n in dict.fromkeys(notices):
        note(f"note: {n}")
    note("p(%s | room): %s" % (target, ", ".join(f"{r.room_id} {r.probability:.3f}" for r in pm.ranked_rooms)))
    save_probmap(pm, out / f"{target.replace(' ', '_')}.yaml", overwrite=overwrite)

    # first decision from the start pose: the goal list a robot would get
    loop = SearchLoop(world, p, target, config, strategy=strategy, rng=seed)
    x, y, _ = start_pose(world, start, loop.room)
    step = loop.plan(x, y)
    overlays = []
    if step is not None:
        sel = {"best": step.viewpoint.record(), "best_segments": [{"q": s.q, "yaw": s.yaw, "p": s.p} for s in step.segments]}
        goals = goal_list(sel, "map")
        with atomic_text(out / "goals.yaml", overwrite=overwrite) as fh:
            yaml.safe_dump({"goals": goals}, fh, sort_keys=False)
        overlays = [sel, {"path": [[x, y]]}]

    place_file = placements or (Path(world_yaml).parent / "targets.yaml")
    record = None
    if Path(place_file).is_file():
        cands = [pl for pl in load_placements(place_file) if pl.target == target]
        if cands:
            pl = cands[index or 0] if (index or 0) < len(cands) else None
            if pl is None:
                raise click.BadParameter(f"{place_file} has {len(cands)} placement(s) of {target}", param_hint="--index")
            trace = []
            record = run_episode(world, p, pl, config, strategy=strategy, seed=seed, start=start, trace=trace)
            ep_overlays = [{"path": record["path"]}, {"target": target, "x": pl.x, "y": pl.y, "kind": "ground-truth"}]
            ep_overlays += [{"x": t["x"], "y": t["y"], "row": 0} for t in trace]
            if record["found"]:
                last = trace[-1]
                ep_overlays.append({"best": {"x": last["x"], "y": last["y"]}, "best_segments": [{"yaw": last["yaw"]}]})
            house, _ = build_probmap(world, p, target, all_rooms=True, sigma_m=config.sigma_m)
            plot_probmap(house, world, out / "episode.png", overlays=ep_overlays, sensor=config.sensor, overwrite=overwrite,
                         title=f"{strategy}: {target} {'found' if record['found'] else 'not found'} after "
                               f"{record['distance_m']:.1f} m, {record['segments']} segments")
            with atomic_text(out / "episode.json", overwrite=overwrite) as fh:
                json.dump({k: v for k, v in record.items()}, fh, indent=1)
        else:
            note(f"no placement of {target} in {place_file}: no simulated episode")
    plot_probmap(pm, world, out / "heatmap.png", overlays=overlays, sensor=config.sensor, overwrite=overwrite)
    note(f"wrote {out}/: {target.replace(' ', '_')}.yaml, heatmap.png, goals.yaml" + (", episode.png, episode.json" if record else ""))
    if record:
        summary = {k: v for k, v in record.items() if k != "path"}
        sys.stdout.write(dumps_record(summary) + "\n")


def _episode(args):
    from objsearch.simulation import run_episode

    world, p, pl, config, strategy, seed, start = args
    return run_episode(world, p, pl, config, strategy=strategy, seed=seed, start=start)


@click.command("simulate")
@click.argument("world_yaml", type=click.Path(dir_okay=False))
@priors_opt
@click.option("--placements", required=True, type=click.Path(dir_okay=False), help="Ground-truth placements YAML.")
@click.option("--strategy", "strategies", multiple=True, type=click.Choice(["paper", "greedy", "shubina", "nearest", "random"]),
              help="Strategy (repeatable) [default: paper].")
@click.option("--seeds", type=click.IntRange(min=1), default=1, show_default=True, help="Episodes per placement: seeds 0..N-1.")
@click.option("--jobs", type=click.IntRange(min=1), default=1, show_default=True, help="Parallel processes.")
@click.option("--keep-path", is_flag=True, help="Keep the driven path in each record.")
@search_options
@sensor_options
@handle_errors
def simulate(world_yaml, priors, placements, strategies, seeds, jobs, keep_path, beta, sigma, rho, distance, update, start, **kwargs):
    """Simulated searches: one JSON Lines record per episode on stdout.

    Each record: target, x, y, strategy, seed, found, distance_m, time_s, coverage, viewpoints,
    segments, rooms_searched, spl.

    \b
    Example:
      objsearch simulate examples/small_house/world.yaml --placements examples/small_house/targets.yaml \\
        --strategy paper --strategy random --seeds 3 --jobs 2 > episodes.jsonl
    """
    from objsearch.fileio import dumps_record
    from objsearch.priors import load_priors
    from objsearch.simulation import load_placements
    from objsearch.world import load_world

    p = load_priors(priors)
    world = load_world(world_yaml)
    config = _config(kwargs, beta, sigma, rho, distance, update)
    pls = load_placements(placements)
    for pl in pls:
        p.check_target(pl.target)
    jobs_list = [(world, p, pl, config, s, seed, start) for s in (strategies or ["paper"]) for pl in pls for seed in range(seeds)]
    if jobs > 1:
        from multiprocessing import get_context

        with get_context("fork").Pool(jobs) as pool:
            results = pool.imap(_episode, jobs_list)
            _write(results, len(jobs_list), keep_path)
    else:
        _write(map(_episode, jobs_list), len(jobs_list), keep_path)


def _write(results, n, keep_path):
    from objsearch.fileio import dumps_record

    for i, rec in enumerate(results, 1):
        if not keep_path:
            rec.pop("path", None)
        sys.stdout.write(dumps_record(rec) + "\n")
        sys.stdout.flush()
        note(f"[{i}/{n}] {rec['strategy']} {rec['target']} seed {rec['seed']}: "
             f"{'found' if rec['found'] else 'not found'}, {rec['distance_m']:.1f} m")
