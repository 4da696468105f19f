"""``objsearch viewpoints generate | score | select`` and ``objsearch goals``: eq. (3)-(9)."""

from __future__ import annotations

import csv
import sys
import math
from pathlib import Path

import click

from .options import fail, handle_errors, note, parse_xy, profile_of, profile_options, seed_opt, sensor_from, sensor_options


def _space(probmap_yaml, world_yaml, kwargs):
    from objsearch.probmap import load_probmap
    from objsearch.viewpoints import search_space
    from objsearch.world import load_world

    from objsearch.errors import InputError

    pm = load_probmap(probmap_yaml)
    wpath = world_yaml or pm.world_path
    if wpath is None:
        raise InputError(f"{probmap_yaml}: objsearch.world: names no world: give --world")
    world = load_world(wpath)
    if (world.map.info.width, world.map.info.height) != (pm.info.width, pm.info.height):
        raise InputError(f"{probmap_yaml}: width/height: its grid does not match the map of {wpath}")
    sensor, radius = sensor_from(kwargs)
    return pm, world, search_space(world, pm.values, pm.room, sensor, radius), radius


def _emit(records):
    from objsearch.fileio import dumps_record

    out = sys.stdout
    for r in records:
        out.write(dumps_record(r) + "\n")


@click.group("viewpoints", short_help="Generate, score and select viewpoints and segments (eq 3-9).")
def viewpoints_group():
    """Candidate viewpoints (eq. 3-4), their scores (eq. 5-6) and the selection (eq. 7-9)."""


world_opt = click.option("--world", "world_yaml", type=click.Path(dir_okay=False), default=None,
                         help="World [default: the one the probability map names].")


@viewpoints_group.command("generate", short_help="Random viewpoints until the room is covered, eq (3)-(4).")
@click.argument("probmap_yaml", type=click.Path(dir_okay=False))
@world_opt
@click.option("--coverage", "rho", type=float, default=0.85, show_default=True, help="Stop when C(r) > rho (eq. 4).")
@click.option("--allow-partial", is_flag=True, help="Emit the viewpoints even when rho cannot be reached.")
@seed_opt
@sensor_options
@handle_errors
def generate_cmd(probmap_yaml, world_yaml, rho, allow_partial, seed, **kwargs):
    """Random viewpoints in the room's free space until the coverage exceeds rho; JSON Lines.

    One record per viewpoint (id, x, y, row, col, cells covered); the coverage goes to stderr.

    \b
    Example:
      objsearch viewpoints generate cup.yaml --seed 1 > viewpoints.jsonl
    """
    from objsearch.viewpoints import generate

    if not 0 < rho <= 1:
        raise click.BadParameter(f"must lie in (0, 1], got {rho}", param_hint="--coverage")
    pm, world, space, _ = _space(probmap_yaml, world_yaml, kwargs)
    gen = generate(space, rho=rho, rng=seed)
    msg = f"{len(gen.viewpoints)} viewpoints, coverage {gen.coverage:.3f} of room {pm.room or 'all'}"
    if not gen.reached:
        text = (f"coverage {rho} cannot be reached: {msg} (no free cell is left at least "
                f"d_min = {space.sensor.d_min_m} m from the others)")
        if not allow_partial:
            fail(text + "; use --allow-partial to emit them anyway")
        note("warning: " + text)
    else:
        note(msg)
    _emit(v.record() for v in gen.viewpoints)


@viewpoints_group.command("score", short_help="Viewpoint and segment probabilities, eq (5)-(6).")
@click.argument("probmap_yaml", type=click.Path(dir_okay=False))
@click.argument("viewpoints", type=click.Path(allow_dash=True, dir_okay=False), default="-", required=False)
@world_opt
@click.option("--dense", is_flag=True, help="Score every free cell of the room as a candidate (ignores VIEWPOINTS).")
@sensor_options
@handle_errors
def score_cmd(probmap_yaml, viewpoints, world_yaml, dense, **kwargs):
    """p(target | V) (eq. 5) and the Q segment probabilities (eq. 6) of each viewpoint.

    \b
    Examples:
      objsearch viewpoints generate cup.yaml | objsearch viewpoints score cup.yaml -
      objsearch viewpoints score cup.yaml --dense --occlusion > dense.jsonl
    """
    from objsearch.fileio import read_jsonl
    from objsearch.mapio import in_bounds, world_to_cell
    from objsearch.viewpoints import Viewpoint, score, score_dense_viewpoints

    pm, world, space, _ = _space(probmap_yaml, world_yaml, kwargs)
    src = str(Path(probmap_yaml))
    if dense:
        # without occlusion by FFT correlation (equal to the per-viewpoint sums to ~1e-12)
        scored = score_dense_viewpoints(space)
        note(f"scored {len(scored)} free cells")
        _emit({**v.record(), "probmap": src} for v in scored)
        return
    else:
        from objsearch.errors import InputError
        from objsearch.fileio import number_field

        recs = read_jsonl(viewpoints, "viewpoints")
        vps = []
        for i, r in enumerate(recs, 1):
            where = f"{'<stdin>' if viewpoints == '-' else viewpoints}: record {i}"
            x, y = number_field(r, "x", where, -1e6, 1e6), number_field(r, "y", where, -1e6, 1e6)
            vid = number_field(r, "id", where, -2**31, 2**31, True, i - 1)
            row, col = world_to_cell(world.map.info, x, y)
            if not in_bounds(world.map.info, row, col):
                raise InputError(f"{where}: viewpoint ({x:g}, {y:g}) lies outside the map")
            vps.append(Viewpoint(vid, x, y, int(row), int(col)))
    _emit({**v.record(), "probmap": src} for v in score(space, vps))


@viewpoints_group.command("select", short_help="Utility, best viewpoint and best segments, eq (7)-(9).")
@click.argument("scored", type=click.Path(allow_dash=True, dir_okay=False), default="-", required=False)
@click.option("--from", "start", required=True, callback=parse_xy,
              help="Robot pose X,Y[,YAW] [m, rad] in the map frame (YAW: the rate selection's turning cost).")
@profile_options("the planner's parameters (beta, sigma, distance), the robot's radius and timing")
@click.option("--selection", type=click.Choice(["utility", "rate"]), default=None,
              help="utility: eq. (7)-(9), V* and its best segments; rate: the one segment with the most probability per "
                   "second of robot time (the profile's speed, turning rate and time per look) [default: rate for the "
                   "profile's planner rate or lookahead (the default profile), else utility (--profile paper)].")
@click.option("--beta", type=float, default=None, help="beta of eq. (7): U = p (1 + beta / d) [default: the profile's, 1.0].")
@click.option("--sigma", type=float, default=None, help="Best-segment threshold of eq. (9) [default: the profile's, 0.9].")
@click.option("--sigma-mode", type=click.Choice(["relative", "absolute"]), default=None,
              help="relative: p(segment) >= sigma * best segment's p; absolute: p(segment) > sigma (the paper) "
                   "[default: the profile's, relative].")
@click.option("--distance", type=click.Choice(["euclidean", "path"]), default=None,
              help="d(V): straight line (the paper) or shortest path on the grid [default: the profile's, euclidean].")
@click.option("--probmap", "probmap_yaml", type=click.Path(dir_okay=False), default=None,
              help="Probability map [default: the one the scored records name].")
@click.option("--robot-radius-m", type=float, default=None, help="[default: the profile's robot.radius_m, 0.18]")
@handle_errors
def select_cmd(scored, start, selection, beta, sigma, sigma_mode, distance, probmap_yaml, robot_radius_m, **kwargs):
    """Utility (eq. 7) of each viewpoint, the ranking, V* (eq. 8) and its best segments (eq. 9),
    or with the rate selection the next look.

    Prints one JSON record: best viewpoint, best segments in visiting order, full ranking. With
    --selection rate (the default profile's planner is rate): the one segment with the most
    probability per second, its viewpoint, and the viewpoints ranked by their best segment's rate.
    `--profile paper` selects by eq. (7)-(9) as the paper does.

    \b
    Examples:
      objsearch viewpoints score cup.yaml vps.jsonl | objsearch viewpoints select - --from -1.9,-0.8,0
      objsearch viewpoints score cup.yaml vps.jsonl | objsearch viewpoints select - --from -1.9,-0.8 --profile paper
    """
    from objsearch.fileio import read_jsonl
    from objsearch.probmap import load_probmap
    from objsearch.search import distances_from
    from objsearch.utility import select
    from objsearch.viewpoints import viewpoint_from_record
    from objsearch.world import load_world

    from objsearch.planners import check_params
    from objsearch.profile import check_value

    prof = profile_of(kwargs)
    given = {k: v for k, v in (("beta", beta), ("sigma", sigma), ("sigma_mode", sigma_mode), ("distance", distance))
             if v is not None}
    params = check_params("utility", {**prof.with_planner("utility").params, **given}, "options")
    beta, sigma, sigma_mode, distance = (params[k] for k in ("beta", "sigma", "sigma_mode", "distance"))
    robot_radius_m = (prof.config.robot_radius_m if robot_radius_m is None
                      else check_value("robot.radius_m", robot_radius_m, "--robot-radius-m"))
    robot = prof.robot
    selection = selection or ("rate" if prof.planner in ("rate", "lookahead") else "utility")
    from objsearch.errors import InputError

    recs = read_jsonl(scored, "scored viewpoints")
    name = "<stdin>" if scored == "-" else scored
    vps = [viewpoint_from_record(r, f"{name}: record {i}") for i, r in enumerate(recs, 1)]
    pm_path = probmap_yaml or recs[0].get("probmap")
    if pm_path is None:
        raise InputError(f"{name}: record 1: probmap: the records name no probability map: give --probmap")
    if not isinstance(pm_path, str) or not pm_path:
        raise InputError(f"{name}: record 1: probmap: expected the path of a probability map, got {pm_path!r}"[:200])
    pm = load_probmap(pm_path)
    if pm.world_path is None:
        raise InputError(f"{pm_path}: objsearch.world: names no world")
    world = load_world(pm.world_path)
    d = distances_from(world, vps, start[0], start[1], distance, robot_radius_m)
    if selection == "rate":
        return _emit([_select_rate(vps, d, start, robot, pm, distance)])
    sel = select(vps, d, beta=beta, sigma=sigma, sigma_mode=sigma_mode, d_floor_m=world.map.info.resolution)
    if sel.best is None:
        fail("no viewpoint is reachable from --from")
    best_d = next(dd for v, dd, u in sel.ranking if v.id == sel.best.id)
    out = {
        "from": list(start[:2]),
        "beta": beta,
        "sigma": sigma,
        "sigma_mode": sigma_mode,
        "distance": distance,
        "target": pm.target,
        "room": pm.room,
        "best": {**sel.best.record(), "d_m": best_d, "utility": sel.ranking[0][2]},
        "best_segments": [{"q": s.q, "yaw": s.yaw, "p": s.p} for s in sel.best_segments],
        "ranking": [{"id": v.id, "x": v.x, "y": v.y, "p": v.p, "d_m": dd, "utility": u if math.isfinite(u) else None}
                    for v, dd, u in sel.ranking],
    }
    note(f"V* = viewpoint {sel.best.id} at ({sel.best.x:.2f}, {sel.best.y:.2f}), d = {best_d:.2f} m, "
         f"{len(sel.best_segments)} best segment(s)")
    if not sel.best_segments:
        top = max((s.p for s in sel.best.segments), default=0.0)
        note(f"warning: no segment of V* passes sigma {sigma:g} ({sigma_mode}; its best segment has p = {top:.3g}): "
             f"nothing to look at")
    _emit([out])


def _select_rate(vps, d, start, robot, pm, distance) -> dict:
    """The rate selection's record for ``viewpoints select --selection rate``."""
    import numpy as np

    from objsearch.utility import rate_order, segment_rates

    rate = segment_rates(vps, d, robot.speed_mps, robot.turn_radps, robot.detect_s, start[2] if len(start) > 2 else None)
    order, best_q, best_r = rate_order(vps, rate)
    k = order[0]
    if not np.isfinite(best_r[k]):
        fail("no viewpoint is reachable from --from, or none shows any probability")
    v, seg = vps[k], vps[k].segments[int(best_q[k])]
    note(f"rate: viewpoint {v.id} at ({v.x:.2f}, {v.y:.2f}), d = {d[k]:.2f} m, segment {seg.q}, "
         f"{best_r[k]:.3g} per s")
    return {
        "from": list(start), "selection": "rate", "distance": distance, "target": pm.target, "room": pm.room,
        "speed_mps": robot.speed_mps, "turn_radps": robot.turn_radps, "detect_s": robot.detect_s,
        "best": {**v.record(), "d_m": float(d[k]), "rate": float(best_r[k])},
        "best_segments": [{"q": seg.q, "yaw": seg.yaw, "p": seg.p}],
        "ranking": [{"id": vps[j].id, "x": vps[j].x, "y": vps[j].y, "p": vps[j].p, "d_m": float(d[j]),
                     "segment": int(best_q[j]), "rate": float(best_r[j]) if np.isfinite(best_r[j]) else None}
                    for j in order],
    }


def goal_list(selection: dict, frame: str, where: str = "selection") -> list[dict]:
    """One pose per best segment of ``selection``, in visiting order: (x, y, yaw, frame_id) and a
    quaternion. A utility selection (eq. 9, ``--profile paper``) has every best segment of V*; a
    rate selection (the default profile's planner) one: the next look.

    The quaternion (qz, qw) = (sin(yaw/2), cos(yaw/2)) is taken from the yaw as given, unrounded.
    Every field used is checked first (finite numbers, a list of segments): a NaN never becomes
    ``"x": null`` in a goal."""
    from objsearch.errors import InputError
    from objsearch.fileio import list_field, number_field

    b = selection.get("best")
    if not isinstance(b, dict):
        raise InputError(f"{where}: best: expected a viewpoint object, got {b!r}"[:200])
    x, y = number_field(b, "x", f"{where}: best", -1e6, 1e6), number_field(b, "y", f"{where}: best", -1e6, 1e6)
    vid = number_field(b, "id", f"{where}: best", -2**31, 2**31, True)
    out = []
    for i, s in enumerate(list_field(selection, "best_segments", where, default=[])):
        w = f"{where}: best_segments[{i}]"
        yaw, q = number_field(s, "yaw", w), number_field(s, "q", w, 0, 359, True)
        out.append({"seq": i, "x": x, "y": y, "yaw": yaw, "frame_id": frame,
                    "qz": math.sin(yaw / 2), "qw": math.cos(yaw / 2), "viewpoint": vid, "segment": q})
    return out


@click.command("goals")
@click.argument("selected", type=click.Path(allow_dash=True, dir_okay=False), default="-", required=False)
@click.option("--format", "fmt", type=click.Choice(["yaml", "json", "csv"]), default="yaml", show_default=True)
@click.option("--frame", default="map", show_default=True, help="frame_id of the poses.")
@handle_errors
def goals(selected, fmt, frame):
    """The goal list: one pose per best segment of the selection, in visiting order, for move_base
    or a waypoint follower.

    With the default profile's rate selection that is one pose (the next look); with the utility
    selection of eq. (7)-(9) (`viewpoints select --profile paper`) one per best segment of V*.
    Each pose is (x, y, yaw, frame_id) with the orientation also as a quaternion (qz, qw) of the
    exact yaw.

    \b
    Example:
      objsearch viewpoints select scored.jsonl --from 0,0 | objsearch goals - --format csv
    """
    import yaml

    from objsearch.fileio import dumps_record, read_jsonl

    from objsearch.errors import InputError

    recs = read_jsonl(selected, "selection")
    name = "<stdin>" if selected == "-" else selected
    if "best" not in recs[-1]:
        raise InputError(f"{name}: record {len(recs)}: best: missing (expected the output of `objsearch viewpoints select`)")
    poses = goal_list(recs[-1], frame, f"{name}: record {len(recs)}")
    out = sys.stdout
    if fmt == "json":
        for p in poses:
            out.write(dumps_record(p) + "\n")
    elif fmt == "csv":
        w = csv.DictWriter(out, fieldnames=list(poses[0]) if poses else ["seq", "x", "y", "yaw", "frame_id"], lineterminator="\n")
        w.writeheader()
        w.writerows(poses)
    else:
        out.write(yaml.safe_dump({"goals": poses}, sort_keys=False))
