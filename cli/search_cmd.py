"""``objsearch search`` (the main job), ``objsearch simulate`` and ``objsearch benchmark``."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import click

from .options import (fail, handle_errors, memory_notes, memory_opt, note, overwrite_opt, parse_xy, priors_opt,
                      refuse_outputs, scheduler_url, seed_opt, set_option)

def _start(ctx, param, value):
    if value is None or value in ("entrance", "home"):
        return value
    try:
        pose = parse_xy(ctx, param, value)
    except click.BadParameter:
        raise click.BadParameter(f"expected entrance, home or X,Y[,YAW] (metres, yaw in radians), got {value!r}") from None
    from objsearch.simulation import MAX_YAW_RAD

    if len(pose) == 3 and abs(pose[2]) > MAX_YAW_RAD:
        import math

        raise click.BadParameter(f"{value!r}: yaw {pose[2]:g} is in radians and must lie within [-2 pi, 2 pi]; "
                                 f"in degrees? {pose[2]:g} deg is {math.radians(pose[2]):.4f} rad")
    return pose


def _starts(ctx, param, value):
    """--starts: a comma-separated list of entrance and home, each once."""
    names = [s.strip() for s in value.split(",")]
    bad = [s for s in names if s not in ("entrance", "home")]
    if bad or not names or len(set(names)) != len(names):
        raise click.BadParameter(f"expected entrance, home or entrance,home, got {value!r}")
    return names


def _one_target(ctx, param, value):
    if value is not None and "," in value:
        raise click.BadParameter(f"one target, got {value!r} (search looks for one object; simulate and benchmark "
                                 "take several with --targets a,b)")
    return value


protocol_opt = click.option(
    "--protocol", type=click.Choice(["house", "room"]), default="house", show_default=True,
    help="house: search every room in eq. (1) order; room: the paper's protocol, the search confined to the "
         "target's room from its entrance.")

def _planner_help():
    from objsearch.planners import planners_help

    return planners_help()


class _PlannerChoice(click.ParamType):
    """A registered planner's name (objsearch/planners.py); the list comes from the registry."""

    name = "planner"

    def get_metavar(self, param, *args, **kwargs):  # click 8.2+ passes ctx by keyword
        return "NAME"

    def convert(self, value, param, ctx):
        from objsearch.planners import planner_names

        if value not in planner_names():
            self.fail(f"unknown planner {value!r} (known: {', '.join(planner_names())})", param, ctx)
        return value


def settings_options(multiple_planners=False, default_profile="default"):
    """--profile, --planner and --set: the one way to choose a search's settings (objsearch/profile.py)."""
    def deco(f):
        opts = [
            click.option("--profile", type=click.Path(dir_okay=False), default=None,
                         help="Search profile YAML, or a shipped one by name: paper (the paper's method exactly), "
                              f"default (the best measured, docs/results.md) [default: {default_profile}]. "
                              "`objsearch profile show` prints one."),
            click.option("--planner", "planners" if multiple_planners else "planner", type=_PlannerChoice(),
                         multiple=multiple_planners, default=None,
                         help="The planner [default: the profile's]" + ("; repeatable, one series each" if multiple_planners
                                                                         else "") + ". " + _planner_help() + "."),
            set_option("--set planner.beta=2 --set stop.max_time_s=600 --set sensor.occlusion=true"),
        ]
        for o in reversed(opts):
            f = o(f)
        return f
    return deco


start_opt = click.option("--start", default="entrance", show_default=True, callback=_start,
                         help="Where the robot starts: entrance (of eq. (1)'s first room, the same for every planner), "
                              "home, or X,Y[,YAW] (metres in the map frame, yaw in radians, 0 = +x, "
                              "counter-clockwise).")

#: search's and simulate's --start: home when the world has one (where a real robot waits)
home_start_opt = click.option(
    "--start", default=None, callback=_start,
    help="Where the robot starts: home (the world's home pose), entrance (of eq. (1)'s first room, the same for "
         "every planner: the paper's protocol), or X,Y[,YAW] (metres in the map frame, yaw in radians, 0 = +x, "
         "counter-clockwise; |yaw| > 2 pi is refused as degrees). A point off the free space the robot can stand "
         "on (a wall, unknown space, under furniture, closer than the robot's radius to them) is refused. "
         "[default: home if the world has one, else entrance, with a note]")


def profile_from(kwargs, default_profile="default", planner=None):
    """The :class:`~objsearch.profile.Profile` of --profile, --planner and --set (options.profile_of)."""
    from .options import profile_of

    return profile_of(kwargs, default_profile, planner)


def profile_for_planners(kwargs, planners):
    """The profile of --profile and --set for a run of several planners: ``--set planner.KEY=V``
    goes to every planner that takes KEY (one of them must), the others run without it (a note
    says so); everything else as :func:`profile_from`."""
    from dataclasses import replace

    from objsearch.profile import parse_set

    sets = list(kwargs.pop("sets", ()))
    own = [t for t in sets if parse_set(t)[0][:2] == ["planner", "params"]]
    kwargs["sets"] = [t for t in sets if t not in own]
    # the profile as written, its planner's parameters intact: each planner of the run keeps those
    # it takes (Profile.with_planner); loading it for the first planner dropped the others' (a
    # utility-and-rate run lost the default's rooms and aim for rate)
    profile = profile_from(kwargs)
    if planners:
        profile = replace(profile, planner=planners[0])
    if own:
        profile = replace(profile, params={**profile.params, **{parse_set(t)[0][2]: parse_set(t)[1] for t in own}})
    check_planners(profile, list(planners) or [profile.planner], own)
    return profile


def check_planners(profile, planners, sets) -> None:
    """Every planner's settings checked before any episode; a planner parameter given with --set
    must be taken by one of the planners, and those that do not take it are named on stderr."""
    from objsearch.errors import InputError
    from objsearch.planners import accepted
    from objsearch.profile import parse_set

    for name in planners:
        profile.with_planner(name).make_planner()
    for text in sets:
        parts, _ = parse_set(text)
        if parts[:2] != ["planner", "params"]:
            continue
        takers = [n for n in planners if parts[2] in accepted(n, profile.with_planner(n).params)]
        if not takers:
            raise InputError(f"--set {text}: planner.params.{parts[2]}: none of the planners ({', '.join(planners)}) "
                             f"takes {parts[2]!r}")
        others = [n for n in planners if n not in takers]
        if others:
            note(f"note: --set {text} applies to {', '.join(takers)}; {', '.join(others)} take no {parts[2]!r}")


def with_profile(record: dict, profile) -> dict:
    """``record`` with the profile's name and its settings' digest after ``planner``: a record says
    which settings produced it (``objsearch profile show`` prints them)."""
    out = {}
    for k, v in record.items():
        out[k] = v
        if k == "planner":
            out["profile"] = profile.label()
            out["settings"] = profile.with_planner(v).digest()
    return out


#: every file ``search`` writes into its folder: with --overwrite, those an earlier run left and
#: this run does not write (episode.png/.json of a run with placements) are removed at the end
SEARCH_OUTPUTS = ("heatmap.png", "goals.yaml", "episode.png", "episode.json")


@click.command("search")
@click.argument("world_yaml", type=click.Path(dir_okay=False))
@priors_opt
@click.option("--target", required=True, callback=_one_target, help="Target class (one), e.g. cup.")
@click.option("--placements", type=click.Path(dir_okay=False), default=None,
              help="Ground-truth placements for the simulated search [default: targets.yaml beside the world, if "
                   "any; without one, no simulated search is run].")
@click.option("--index", type=click.IntRange(min=0), default=0, show_default=True, help="Which placement of the target (from 0).")
@click.option("-o", "--output", required=True, type=click.Path(file_okay=False), help="Output folder.")
@settings_options()
@home_start_opt
@seed_opt
@memory_opt
@overwrite_opt
@handle_errors
def search(world_yaml, priors, target, placements, index, output, start, seed, overwrite, memory_path, **kwargs):
    """The main job: heat map, goal list and a whole simulated search of a target in a world.

    \b
    Writes into OUTPUT:
      TARGET.yaml/.npy   the probability map of the first room (eq. 1-2)
      heatmap.png        the map with the start, V* and its best segments
      goals.yaml         the first goal list for move_base, planned from the start
                         (rate planner: one pose, the next look; --profile paper:
                         one pose per best segment of V*; empty: nothing to look at)
      episode.png        the simulated search: path driven, looks, ground truth
      episode.json       its metrics (distance, time, coverage, viewpoints, segments, SPL)
    and prints the metrics as one JSON line on stdout. With --memory FILE the map starts from
    what the house's memory knows of the target, and the simulated search's outcome is appended.
    The simulated search needs the
    target's placement (--placements, or targets.yaml beside the world); without one, it
    writes the map, heat map and goals, says on stderr that no simulated search was run,
    and prints {target, planner, profile, settings, seed}: the line without the metrics.
    With --overwrite, episode.png/.json of an earlier run that this run does not write are
    removed once this run's files are written.

    The robot starts at the world's home pose when it has one (a real robot's dock),
    else at the entrance of the first room searched; --start entrance is the paper's
    protocol, --start X,Y[,YAW] a pose in metres and radians (map frame).

    \b
    Example:
      objsearch search examples/small_house/world.yaml --target cup -o out/ --overwrite
    """
    import yaml

    from objsearch.errors import InputError, MissingFileError
    from objsearch.fileio import atomic_text, dumps_record
    from objsearch.plotting import episode_title, heatmap_title, plot_probmap
    from objsearch.priors import load_priors
    from objsearch.probmap import build_probmap, ranking_text, save_probmap
    from objsearch.search import SearchLoop
    from objsearch.simulation import check_start, default_start, load_placements, run_episode, start_pose, start_room
    from objsearch.vocabulary import normalise
    from objsearch.world import load_world
    from .viewpoints_cmd import goal_list

    from .options import refuse_outputs

    profile_path = kwargs.get("profile")
    profile = profile_from(kwargs)
    config, robot = profile.config, profile.robot
    out = Path(output)
    target = normalise(target)
    stem = target.replace(' ', '_')
    refuse_outputs([out / f for f in (f"{stem}.yaml", f"{stem}.npy") + SEARCH_OUTPUTS] if str(output) != "-" else ["-"],
                   [world_yaml, priors, placements, profile_path], overwrite, folders=[out], replaced=[memory_path])
    if placements and not Path(placements).is_file():
        raise MissingFileError(f"{placements}: --placements: file not found")
    p = load_priors(priors)
    world = load_world(world_yaml)
    p.check_target(target)
    adjust = hm = None
    if memory_path is not None:
        from objsearch import memory

        hm = memory.for_search(world, p, target, config, memory.read(memory_path)[0], memory.house_key(world_yaml))
        adjust = hm.adjust

    # Everything is computed before the first file is written: a bad --start or --index (found only
    # against the world and the placements) must leave no output behind; and before the first
    # note: an error is the one line on stderr, not the last after the notes.
    start_notice = None
    if start is None:
        start, start_notice = default_start(world)
    if isinstance(start, tuple):
        check_start(world, *start_pose(world, start, None), robot_radius_m=config.robot_radius_m, name="--start")
    pm, notices = build_probmap(world, p, target, sigma_m=config.sigma_m, background_scale=config.background_scale,
                                calibration=config.calibration, rank=config.room_rank, adjust=adjust)
    if hm is not None:
        pm.meta["memory"] = {"file": str(memory_path), "searches": len(hm.records)}
    notes = [start_notice] if start_notice else []
    notes += [f"note: {n}" for n in dict.fromkeys(notices)]
    notes.append(ranking_text(target, pm.ranked_rooms))

    x, y, yaw = start_pose(world, start, start_room(world, p, target, config=config, adjust=adjust))
    loop = SearchLoop(world, p, target, config, profile.make_planner(), rng=seed, robot=robot, start=(x, y),
                      adjust=adjust)
    step = loop.plan(x, y, yaw)
    sel = None
    if step is not None:
        sel = {"best": step.viewpoint.record(), "best_segments": [{"q": s.q, "yaw": s.yaw, "p": s.p} for s in step.segments]}

    place_file = Path(placements) if placements else Path(world_yaml).parent / "targets.yaml"
    record = episode = None
    if not place_file.is_file():
        notes.append(f"note: no simulated search was run: no {place_file.name} beside {world_yaml} (give --placements "
                     "FILE for one); the map, heat map and goals are written")
    else:
        cands = [pl for pl in load_placements(place_file) if pl.target == target]
        if cands:
            if index >= len(cands):
                raise InputError(f"{place_file}: placements: {len(cands)} placement(s) of {target}, so --index "
                                 f"{index} is out of range (0..{len(cands) - 1})")
            pl = cands[index]
            trace = []
            learned = {} if hm is not None else None
            record = run_episode(world, p, pl, config, profile.make_planner(), seed=seed, start=start, robot=robot,
                                 trace=trace, adjust=adjust, learned=learned)
            record = with_profile(record, profile)
            if hm is not None:
                record["memory_searches"] = len(hm.records)
            from objsearch.plotting import episode_overlays

            house, _ = build_probmap(world, p, target, all_rooms=True, sigma_m=config.sigma_m,
                                     background_scale=config.background_scale, calibration=config.calibration,
                                     rank=config.room_rank, adjust=adjust)
            episode = (house, episode_overlays(record, trace, pl))
        else:
            notes.append(f"note: no simulated search was run: no placement of {target} in {place_file}; the map, "
                         "heat map and goals are written")

    for line in notes:
        note(line)
    memory_notes(memory_path)
    out.mkdir(parents=True, exist_ok=True)
    save_probmap(pm, out / f"{stem}.yaml", overwrite=overwrite)
    with atomic_text(out / "goals.yaml", overwrite=overwrite) as fh:  # empty when there is nothing to look at
        yaml.safe_dump({"goals": goal_list(sel, "map") if sel is not None else []}, fh, sort_keys=False)
    written = [f"{stem}.yaml", f"{stem}.npy", "heatmap.png", "goals.yaml"]
    if record is not None:
        plot_probmap(episode[0], world, out / "episode.png", overlays=episode[1], sensor=config.sensor,
                     overwrite=overwrite, title=episode_title(record, target))
        with atomic_text(out / "episode.json", overwrite=overwrite) as fh:
            json.dump(record, fh, indent=1)
        written += ["episode.png", "episode.json"]
    overlays = ([sel] if sel is not None else []) + [{"start_xy": [x, y], "start_yaw": yaw}]
    plot_probmap(pm, world, out / "heatmap.png", overlays=overlays, sensor=config.sensor, overwrite=overwrite,
                 title=heatmap_title(pm, len(sel["best_segments"]) if sel else 0))
    if record is not None and hm is not None:
        import uuid

        memory.append(memory_path, memory.record(hm.house, target, f"search#{uuid.uuid4().hex[:12]}", learned))
        note(f"memory: appended the search to {memory_path}")
    # only once every file of this run is written: a failed run leaves the previous run's files whole
    stale = [n for n in SEARCH_OUTPUTS if n not in written and (out / n).is_file()] if overwrite else []
    for name in stale:
        (out / name).unlink()
    note(f"wrote {out}/: {', '.join(n for n in written if not n.endswith('.npy'))}"
         + (f"; removed {', '.join(stale)} of an earlier run" if stale else ""))
    if record is None:
        record = with_profile({"target": target, "planner": loop.planner.name, "seed": seed}, profile)
    sys.stdout.write(dumps_record({k: v for k, v in record.items() if k != "path"}) + "\n")


def _note_prior_gaps(worlds, priors):
    """Every room type and object class of the worlds ({name: World}) that the priors do not know,
    once each, on stderr (as probmap), after the results (an error stays the one line on stderr)."""
    from collections import Counter

    from objsearch.probmap import prior_gaps

    gaps = Counter(line for w in worlds.values() for line in prior_gaps(w, priors))
    for line, n in sorted(gaps.items()):
        where = next(iter(worlds)) if len(worlds) == 1 else f"{n} of {len(worlds)} worlds"
        note(f"note: {where}: {line}")


def placements_for(world, path, targets, samples, seed):
    """Placements from a YAML file, or sampled from ProcTHOR's receptacles.json (``--targets``)."""
    from objsearch.simulation import load_placements, load_receptacles, sample_placements

    if str(path).endswith(".json"):
        if not targets:
            raise click.UsageError("sampling placements from receptacle statistics needs --targets a,b,...")
        rec = load_receptacles(path)
        return [pl for i, t in enumerate(targets) for pl in sample_placements(world, rec, t, samples, [seed, i])]
    pls = load_placements(path)
    return [pl for pl in pls if not targets or pl.target in targets]


@click.command("simulate")
@click.argument("world_yaml", type=click.Path(dir_okay=False))
@priors_opt
@click.option("--placements", required=True, type=click.Path(dir_okay=False),
              help="Placements YAML, or ProcTHOR receptacles.json to sample them on mapped supports.")
@click.option("--targets", default=None, help="Comma-separated targets to keep (or to sample).")
@click.option("--samples", type=click.IntRange(min=1), default=3, show_default=True, help="Sampled placements per target (receptacles.json).")
@click.option("--seeds", type=click.IntRange(min=1), default=1, show_default=True, help="Episodes per placement: seeds 0..N-1.")
@click.option("--jobs", type=click.IntRange(min=1), default=1, show_default=True,
              help="Worker processes of a local Dask cluster (1: this process).")
@click.option("--scheduler", default=None, metavar="tcp://HOST:PORT", callback=scheduler_url,
              help="Run the episodes on a running Dask scheduler instead of a local cluster.")
@click.option("--keep-path", is_flag=True, help="Keep the driven path in each record.")
@click.option("--trace", "trace_dir", type=click.Path(file_okay=False), default=None, help="Folder for a PNG per look of each episode and an animated episode.gif.")
@click.option("--detector-model", type=click.Path(dir_okay=False), default=None,
              help="Run this detector (ONNX/TorchScript) on given images at each look instead of drawing with robot.p_detect.")
@click.option("--images", "images_dir", type=click.Path(file_okay=False), default=None,
              help="With --detector-model: IMAGES/TARGET/* show the target, IMAGES/background/* do not.")
@protocol_opt
@settings_options(multiple_planners=True)
@home_start_opt
@memory_opt
@handle_errors
def simulate(world_yaml, priors, placements, targets, samples, planners, seeds, jobs, scheduler, keep_path, trace_dir,
             detector_model, images_dir, protocol, start, memory_path, **kwargs):
    """Simulated searches: one JSON Lines record per episode on stdout.

    Each episode starts at the world's home pose when it has one, else at the entrance of the
    first room searched (a note says so), as `search`; --start entrance is the paper's protocol
    (and --protocol room always starts at the target room's entrance unless --start is a pose).

    Each record: target, x, y, planner, profile, settings (the digest of the effective settings:
    `objsearch profile show`), seed, found, distance_m, time_s, coverage, viewpoints, segments,
    rooms_searched, spl (and first_room, shortest_m, success), in the order of the episodes.

    With --memory FILE the episodes run in order in this process, each reading the house's memory
    as the one before left it and appending what it learned (a lived-in house, docs/memory.md);
    each record then says how many earlier searches it drew on (memory_searches).

    \b
    Examples:
      objsearch simulate examples/small_house/world.yaml --placements examples/small_house/targets.yaml \\
        --planner rate --planner random --seeds 3 --jobs 2 > episodes.jsonl
      objsearch simulate examples/small_house/world.yaml --placements examples/small_house/targets.yaml \
        --profile paper --set planner.beta=2 > paper_beta2.jsonl
      objsearch simulate examples/small_house/world.yaml --placements receptacles.json --targets cup,laptop --samples 5
    """
    from objsearch import engine
    from objsearch.fileio import dumps_record
    from objsearch.priors import load_priors
    from objsearch.world import load_world

    # --trace is a folder this command creates (its parent must exist), never one of the inputs
    refuse_outputs([], [world_yaml, priors, placements, kwargs.get("profile"), detector_model], folders=[trace_dir],
                   replaced=[memory_path])
    jobs = _memory_jobs(memory_path, jobs, scheduler)
    profile = profile_for_planners(kwargs, planners)
    planners = list(planners) or [profile.planner]
    p = load_priors(priors)
    world = load_world(world_yaml)
    from objsearch.errors import InputError
    from objsearch.vocabulary import normalise

    tlist = [normalise(t) for t in targets.split(",") if t.strip()] if targets else None
    for t in tlist or []:
        p.check_target(t)  # a typo gets the nearest known names, not zero episodes
    pls = placements_for(world, placements, tlist, samples, 0)
    for pl in pls:
        p.check_target(pl.target)
    from objsearch.world import check_placements

    check_placements(world, pls, placements)
    if not pls:
        raise InputError(f"{placements}: placements: none of target(s) {', '.join(tlist or [])}: nothing to simulate")
    from .options import detail, progress as progress_bar

    def progress(i, n, rec):
        # which cup: the placement's position tells the three apart
        text = (f"{rec['planner']} {rec['target']} at ({rec['x']:g}, {rec['y']:g}) seed {rec['seed']}: "
                f"{'found' if rec['found'] else 'not found'}, {rec['distance_m']:.1f} m")
        bar.set_postfix_str(text, refresh=False)
        bar.update(1)
        detail(f"[{i}/{n}] {text}")

    cameras = None
    if detector_model or images_dir:
        if not (detector_model and images_dir):
            raise click.UsageError("--detector-model and --images go together")
        from objsearch.detector import load_detector
        from objsearch.simulation import ImageCamera

        det = load_detector(detector_model, threshold=0.05)
        cameras = {t: ImageCamera.from_folder(det, images_dir, t) for t in sorted({pl.target for pl in pls})}
    client = engine.connect(scheduler)[0] if scheduler else None  # before the first record
    source = engine.WorldSource(str(world_yaml), world=str(world_yaml), inline=tuple(pls))
    from objsearch.simulation import check_start, default_start

    if start is None:
        start, start_notice = default_start(world, in_room=protocol == "room")
        if start_notice:
            note(start_notice)
    elif isinstance(start, tuple):
        sx, sy, *syaw = start
        check_start(world, sx, sy, syaw[0] if syaw else 0.0, robot_radius_m=profile.config.robot_radius_m,
                    name="--start")
    start_text = start if isinstance(start, str) else ",".join(map(str, start))
    jobs_list = engine.make_jobs([source], {source.key: pls}, planners, range(seeds), [start_text])
    settings = engine.Settings(priors, profile, in_room=protocol == "room", keep_path=keep_path or bool(trace_dir),
                               cameras=cameras, memory=memory_path)
    memory_notes(memory_path)
    done = [0]

    def on_record(rec):
        done[0] += 1
        progress(done[0], len(jobs_list), rec)
        rec.pop("world", None)
        rec.pop("episode", None)
        if trace_dir:
            _trace(world, p, rec, profile, Path(trace_dir), protocol == "room")
            if not keep_path:
                rec.pop("path", None)
        # one write per record: a full disk or a closed pipe never sees half a line from us
        sys.stdout.write(dumps_record(rec) + "\n")
        sys.stdout.flush()

    with progress_bar(total=len(jobs_list), desc="simulate", unit="episode") as bar:
        # streamed in job order: a pipeline sees each episode as soon as those before it ended
        engine.run(jobs_list, settings, workers=jobs, scheduler=scheduler, on_record=on_record, ordered=True,
                   loaded={source.key: (world, pls)}, priors=p, on_start=note, client=client)
    _note_prior_gaps({world_yaml: world}, p)


def _memory_jobs(memory_path, jobs, scheduler) -> int:
    """With --memory the searches run one after the other in this process (each reads what the one
    before appended): --scheduler is refused, --jobs above 1 is ignored with a note."""
    if memory_path is None:
        return jobs
    if scheduler:
        raise click.UsageError("--memory runs the searches in order in this process: it does not take --scheduler")
    if jobs > 1:
        note(f"note: --memory: the searches run in order in this process (--jobs {jobs} ignored)")
    return 1


def _trace(world, priors, rec, profile, folder, in_room=False):
    """Re-run an episode with its trace and draw one PNG per look."""
    from objsearch.engine import _start_spec
    from objsearch.plotting import plot_episode_steps
    from objsearch.probmap import build_probmap
    from objsearch.simulation import Placement, run_episode

    pl = Placement(rec["target"], rec["x"], rec["y"])
    prof = profile.with_planner(rec["planner"])
    cfg = prof.config
    trace = []
    run_episode(world, priors, pl, cfg, prof.make_planner(), seed=rec["seed"], start=_start_spec(rec["start"]),
                robot=prof.robot, trace=trace, in_room=in_room)
    house, _ = build_probmap(world, priors, rec["target"], all_rooms=True, sigma_m=cfg.sigma_m, background_scale=cfg.background_scale,
                             calibration=cfg.calibration, rank=cfg.room_rank)
    dest = folder / f"{rec['planner']}_{rec['target']}_{rec['x']:g}_{rec['y']:g}_seed{rec['seed']}"
    plot_episode_steps(house, world, rec, trace, pl, dest, cfg.sensor)
    note(f"trace: {dest}/ ({len(trace)} steps)")


@click.command("benchmark")
@click.argument("worlds", nargs=-1, type=click.Path(dir_okay=False))
@priors_opt
@click.option("--corpus", "corpus_path", type=click.Path(dir_okay=False), default=None,
              help="Corpus manifest (e.g. corpora/default.yaml): run its --split instead of WORLDS.")
@click.option("--split", type=click.Choice(["test", "tune"]), default="test", show_default=True,
              help="Which split of --corpus to report.")
@click.option("--houses", type=click.IntRange(min=1), default=None,
              help="Only the first N generated houses of each group of the split (a subset; world files stay).")
@click.option("--allow-tuned", is_flag=True,
              help="Report worlds the profile was tuned on (meta.tuned_on); the report's header then says so.")
@click.option("--placements", "placement_files", multiple=True, type=click.Path(dir_okay=False),
              help="Placements per world, in the order of WORLDS [default: targets.yaml beside each world].")
@click.option("--seeds", type=click.IntRange(min=1), default=5, show_default=True)
@click.option("--starts", default="entrance,home", show_default=True, callback=_starts,
              help="Comma-separated: entrance, home.")
@click.option("--jobs", type=click.IntRange(min=1), default=2, show_default=True,
              help="Worker processes of the local Dask cluster (1: run here, no cluster).")
@click.option("--scheduler", default=None, metavar="tcp://HOST:PORT", callback=scheduler_url,
              help="Run the episodes on this running Dask scheduler's workers instead (docs/performance.md).")
@click.option("--resume", is_flag=True, help="Keep the episodes already in OUTPUT/episodes.jsonl and run only the missing ones.")
@click.option("-o", "--output", required=True, type=click.Path(file_okay=False),
              help="Folder: episodes.jsonl, summary.csv, summary.md, distributions.png.")
@click.option("--report", type=click.Path(dir_okay=False), default=None, help="Also write the Markdown report here (e.g. docs/results.md).")
@click.option("--title", default=None, help="What the report's heading says the runs are [default: from --protocol].")
@protocol_opt
@settings_options(multiple_planners=True)
@memory_opt
@overwrite_opt
@handle_errors
def benchmark_cmd(worlds, priors, corpus_path, split, houses, allow_tuned, placement_files, planners, seeds, starts, jobs,
                  scheduler, resume, output, report, title, protocol, overwrite, memory_path, **kwargs):
    """Many searches (worlds x placements x planners x seeds x starts) in parallel, and summary
    tables laid out like the paper's Tables I and III, with distance and time distributions.
    With --memory FILE the episodes run in order in this process, each house's searches reading and
    appending to its memory (docs/memory.md).

    \b
    Example (docs/results.md itself is regenerated by benchmarks/results.sh):
      objsearch benchmark examples/small_house/world.yaml --planner rate --planner random \\
        --seeds 5 --jobs 2 -o results/ --report results/report.md
    """
    import signal
    import time

    out_dir = Path(output)
    inputs = list(worlds) + list(placement_files) + [Path(w).parent / "targets.yaml" for w in worlds] + \
        [priors, kwargs.get("profile"), corpus_path]
    # one check of every output: the report is replaced whatever --overwrite says (it is named on
    # purpose), episodes.jsonl is continued by --resume; none may be an input or another output
    log = [out_dir / "episodes.jsonl"]
    refuse_outputs([out_dir / f for f in ("summary.csv", "summary.md", "distributions.png", "per_house.png")]
                   + log * (not resume), inputs, overwrite or resume, folders=[out_dir],
                   replaced=log * resume + [report, memory_path])
    jobs = _memory_jobs(memory_path, jobs, scheduler)

    from objsearch import benchmark, engine
    from objsearch.corpus import holdout_check
    from objsearch.fileio import atomic_text, dumps_record
    from objsearch.priors import load_priors

    from .options import progress

    profile_path = kwargs.get("profile")
    profile = profile_for_planners(kwargs, planners)
    profile_meta = profile.meta
    p = load_priors(priors)
    sources, split_note = world_sources(worlds, placement_files, corpus_path, split, houses)
    out = Path(output)
    episodes_path = out / "episodes.jsonl"
    pls = {src.key: src.placements_only() for src in progress(sources, desc="placements", unit="world")}
    for key in pls:
        for pl in pls[key]:
            p.check_target(pl.target)
    holdout_note = holdout_check(profile_meta, pls, allow_tuned, profile_path or "the paper profile",
                                 files={src.key: src.world_file for src in sources})
    planners = list(dict.fromkeys(planners or [profile.planner, "random"]))
    check_planners(profile, planners, ())
    start_list = starts if protocol == "house" else ["entrance"]
    jobs_list = engine.make_jobs(sources, pls, planners, range(seeds), start_list)
    ids = [j.id for j in jobs_list]
    digests = {name: profile.with_planner(name).digest() for name in planners}
    done = engine.read_done(episodes_path, set(ids), digests, protocol) if resume else {}
    todo = [j for j in jobs_list if j.id not in done]
    client = engine.connect(scheduler)[0] if scheduler and todo else None  # before anything is written
    if resume:
        note(f"resume: {len(done)} of {len(jobs_list)} episodes already in {episodes_path}, {len(todo)} to run")
    settings = engine.Settings(priors, profile, in_room=protocol == "room", memory=memory_path)
    memory_notes(memory_path)
    out.mkdir(parents=True, exist_ok=True)
    with atomic_text(episodes_path, overwrite=True) as fh:  # the kept episodes, without a cut last line
        for r in done.values():
            fh.write(dumps_record(r) + "\n")
    t0 = time.time()
    bar = progress(total=len(jobs_list), desc="episodes", unit="ep")
    bar.update(len(done))

    def on_record(rec):
        stream.write(dumps_record(rec) + "\n")
        stream.flush()  # streamed: an interrupted run keeps every finished episode
        done[rec["episode"]] = rec
        bar.update(1)

    def on_term(signum, frame):
        raise KeyboardInterrupt

    old_term = signal.signal(signal.SIGTERM, on_term)
    try:
        with open(episodes_path, "a", encoding="utf-8") as stream:
            engine.run(todo, settings, workers=jobs, scheduler=scheduler, on_record=on_record, on_start=note,
                       client=client)
    except KeyboardInterrupt:
        bar.close()
        fail(f"interrupted: {len(done)} of {len(jobs_list)} episodes are in {episodes_path}; "
             "run the same command with --resume to finish", code=130)
    finally:
        signal.signal(signal.SIGTERM, old_term)
    bar.close()
    elapsed = time.time() - t0
    records = [done[i] for i in ids]
    with atomic_text(episodes_path, overwrite=True) as fh:  # job order: a resumed run's file equals an uninterrupted one's
        for r in records:
            fh.write(dumps_record(r) + "\n")
    summ = benchmark.summary(records)
    with atomic_text(out / "summary.csv", overwrite=True) as fh:
        summ.to_csv(fh, index=False, float_format="%.4f")
    benchmark.plot_distributions(records, out / "distributions.png", overwrite=True)
    per_house = None
    if len(pls) > 1 and "random" in planners:
        per_house = out / "per_house.png"
        benchmark.plot_per_house(records, per_house)
    import shlex

    # quoted: the report's "Regenerate with" block runs as pasted (a --title has spaces, colons)
    cmd = shlex.join(["objsearch"] + [a for a in sys.argv[1:] if a != "--resume"])  # a resumed run equals this one
    where = f"{len(todo)} episodes run in {elapsed:.0f} s" + (f" ({len(done) - len(todo)} resumed)" if resume else "")
    where += f" on {'the Dask scheduler ' + scheduler if scheduler else f'{jobs} local worker process(es)'}"
    md = render_report(records, summ, cmd, elapsed, jobs, profile, out / "distributions.png", report, protocol, title,
                       notes=[n for n in (split_note, holdout_note) if n], corpus=bool(corpus_path), run_line=where,
                       per_house=per_house)
    with atomic_text(out / "summary.md", overwrite=True) as fh:
        fh.write(md)
    if report:
        with atomic_text(report, overwrite=True) as fh:
            fh.write(md)
    sys.stdout.write(summ.to_string(index=False) + "\n")
    # what the priors do not know: every world file, and a few generated houses (they share one vocabulary)
    shown = [src for src in sources if src.spec is None or not src.spec.generated]
    shown += [src for src in sources if src.spec is not None and src.spec.generated][:3]
    _note_prior_gaps({src.key: src.load()[0] for src in shown}, p)
    note(f"{len(records)} episodes ({len(todo)} run in {elapsed:.0f} s); wrote {out}/episodes.jsonl, summary.csv, "
         "summary.md, distributions.png" + (", per_house.png" if per_house else ""))


def world_sources(worlds, placement_files, corpus_path, split, houses):
    """([engine.WorldSource], a line for the report) from WORLDS or a corpus's split."""
    from objsearch.engine import WorldSource

    if corpus_path:
        from objsearch.corpus import load_corpus

        if worlds or placement_files:
            raise click.UsageError("give WORLDS or --corpus, not both")
        corpus = load_corpus(corpus_path)
        specs = corpus.worlds(split, houses)
        n_gen = sum(s.generated for s in specs)
        note(f"corpus {corpus.name}, split {split}: {len(specs)} worlds ({n_gen} generated)")
        line = (f"Corpus `{corpus_path}`, split **{split}**: {len(specs)} worlds ({n_gen} generated houses"
                + (f", the first {houses} of each group" if houses else "") + f", {len(specs) - n_gen} world files).")
        if split == "tune":
            line += " **This is the tuning split: not held out.**"
        return [WorldSource(s.key, spec=s) for s in specs], line
    if not worlds:
        raise click.UsageError("give WORLDS or --corpus FILE")
    if placement_files and len(placement_files) != len(worlds):
        raise click.UsageError("give one --placements per world, or none")
    out = []
    for i, wp in enumerate(worlds):
        key = Path(wp).parent.name + "/" + Path(wp).stem
        pf = Path(placement_files[i]) if placement_files else Path(wp).parent / "targets.yaml"
        out.append(WorldSource(key, world=str(wp), placements=str(pf)))
    return out, None


def world_set(worlds, placement_files, corpus_path, split, houses):
    """({key: World}, {key: placements}, a line for the report) from WORLDS or a corpus's split."""
    sources, line = world_sources(worlds, placement_files, corpus_path, split, houses)
    ws, pls = {}, {}
    for src in sources:
        ws[src.key], pls[src.key] = src.load()
    return ws, pls, line


def render_report(records, summ, cmd, elapsed, jobs, profile, plot_path, report_path, protocol="house", title=None,
                  notes=(), corpus=False, run_line=None, per_house=None):
    import os

    from objsearch import benchmark

    plot_rel = os.path.relpath(plot_path, Path(report_path).parent) if report_path else plot_path.name
    title = title or ("the paper's protocol: each search confined to the target's room, from its entrance"
                      if protocol == "room" else "whole-house searches, rooms in the order of eq. (1)")
    lines = [
        f"# Results: simulated searches on {'a corpus of houses' if corpus else 'the example house'} ({title})",
        "",
        f"Regenerate with:\n\n```bash\n{cmd}\n```\n",
        *[n + "\n" for n in notes],
        (f"{len(records)} episodes; {run_line}." if run_line else f"{len(records)} episodes in {elapsed:.0f} s with {jobs} processes.")
        + f" Profile `{profile.label()}` (settings {profile.digest()}; `objsearch profile show --profile "
        f"{profile.name}` prints them); every planner keeps the profile's other settings.",
        "",
        "## All planners and starts (means)",
        "",
        benchmark.markdown_table(summ),
        "",
    ]
    for start in ("entrance", "home"):
        if any(r.get("start") == start for r in records):
            lines += [f"## Tables I and III, start: {start}", "",
                      "The paper's Table I/III numbers are averages over searches in one room with the target in it "
                      "(Gazebo home, 12 m x 8 m)." + ("" if protocol == "room" else " Here the target may be in any room "
                      "and the search moves on when a room is covered, so distances include travel between rooms."), "",
                      benchmark.paper_comparison(records, start, where="these houses" if corpus else "this house"), ""]
            houses = {r.get("world") for r in records}
            if len(houses) > 1:
                lines += [f"### Over houses (start: {start}): ratios to `random`, clustered bootstrap", "",
                          f"Ratio of means to `random`'s over the same episodes, with a 95 % interval from "
                          f"{benchmark.N_BOOT} bootstrap resamples of the {len(houses)} houses (episodes in one house "
                          "are not independent, so houses, not episodes, are resampled).", "",
                          benchmark.cluster_ratio_table(records, start), "",
                          "Success (target seen at the end, a true detection), SPL over all episodes and over those "
                          "whose target is not visible from the start (shortest path ℓ > 0):", "",
                          benchmark.success_table(records, start), "",
                          "Generated houses and each real house apart (ratios of means, same rows):", "",
                          benchmark.by_world_kind(records, start), ""]
            bt = benchmark.between_table(records, start)
            if bt:
                lines += [f"### Between the reference planners (start: {start})", "",
                          "0 = as `uniform` (the planner with no priors), 1 = as `oracle` (the planner given "
                          "a heat map with all mass at the true target): (uniform − planner) / (uniform − oracle) of "
                          "the means over the same episodes, with a house-clustered 95 % interval. Above 1 beats the "
                          "oracle's planner; below 0 the priors hurt.", "", bt, ""]
            ci = benchmark.ratio_intervals(records, start) if len(houses) == 1 else ""
            if ci:
                lines += ["Ratios to `random` with 95 % bootstrap intervals (episodes paired by placement and seed, "
                          "pairs resampled 2000 times):", "", ci, ""]
            fr = benchmark.first_room_subset(records, start)
            if len(fr):
                lines += [f"### Episodes whose target is in the first room searched (start: {start})", "",
                          "The paper's setting, the target in the room searched first: the episodes (placement and seed) "
                          "in which every planner of the run searched the target's room first, the same episodes "
                          "in every row.", "",
                          benchmark.markdown_table(fr), ""]
            for planner in dict.fromkeys(r["planner"] for r in records if r["planner"] not in ("random", "oracle", "uniform")):
                pt = benchmark.per_target(records, planner, start)
                if len(pt):
                    lines += [f"### {planner}, per target (start: {start})", "", benchmark.markdown_table(pt), ""]
    lines += [f"![distributions]({plot_rel})", ""]
    if per_house:
        rel = os.path.relpath(per_house, Path(report_path).parent) if report_path else Path(per_house).name
        lines += ["Per-house spread: each dot is one house's mean distance relative to `random`'s in that house.", "",
                  f"![per house]({rel})", ""]
    return "\n".join(lines)
