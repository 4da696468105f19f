"""Search profiles: the sensor, robot, and search settings a search needs besides world, priors, target.

A profile is YAML with three sections; every key is optional and unknown keys are errors::

    sensor: {d_min_m: 0.8, d_max_m: 3.5, fov_deg: 58, segments: 8, occlusion: false}
    robot:  {radius_m: 0.18, speed_mps: 0.2, turn_radps: 0.5, detect_s: 20.0, p_detect: 0.9, p_false: 0.0}
    search: {beta: 1.0, sigma: 0.9, sigma_mode: relative, rho: 0.85, distance: euclidean,
             update: halve, miss_rate: 0.2, sigma_m: 0.3, background_scale: 1.0,
             look_from_here: false, selection: utility, rooms: in_order, max_looks: 200}

``objsearch/profiles/paper.yaml`` holds the paper's settings (the defaults); ``tune-beta`` writes
profiles with a fitted β. Command-line options override a profile's values.
"""

from __future__ import annotations

import math
import os
from dataclasses import asdict, fields, replace
from importlib import resources

from .errors import InputError
from .fileio import atomic_text, read_yaml_mapping
from .search import DISTANCES, ROOM_MODES, SELECTIONS, UPDATES, SearchConfig
from .simulation import RobotModel
from .visibility import SensorModel

SENSOR_KEYS = {f.name for f in fields(SensorModel)}
ROBOT_KEYS = {"radius_m"} | {f.name for f in fields(RobotModel)}
SEARCH_KEYS = {f.name for f in fields(SearchConfig)} - {"sensor", "robot_radius_m"}


def _check(section: dict, allowed: set, path, name):
    if not isinstance(section, dict):
        raise InputError(f"{path}: {name}: expected a mapping")
    for k in section:
        if k not in allowed:
            raise InputError(f"{path}: {name}.{k}: unknown key (known: {', '.join(sorted(allowed))})")
    for k, v in section.items():
        if isinstance(v, float) and not math.isfinite(v):
            raise InputError(f"{path}: {name}.{k}: must be finite")


def profile_from_dict(doc: dict, path="profile") -> tuple[SearchConfig, RobotModel, dict]:
    for k in doc:
        if k not in ("sensor", "robot", "search", "meta"):
            raise InputError(f"{path}: {k}: unknown section (expected sensor, robot, search, meta)")
    s, r, q = doc.get("sensor", {}) or {}, doc.get("robot", {}) or {}, doc.get("search", {}) or {}
    _check(s, SENSOR_KEYS, path, "sensor")
    _check(r, ROBOT_KEYS, path, "robot")
    _check(q, SEARCH_KEYS, path, "search")
    if "distance" in q and q["distance"] not in DISTANCES:
        raise InputError(f"{path}: search.distance: expected one of {', '.join(DISTANCES)}")
    if "update" in q and q["update"] not in UPDATES:
        raise InputError(f"{path}: search.update: expected one of {', '.join(UPDATES)}")
    if "selection" in q and q["selection"] not in SELECTIONS:
        raise InputError(f"{path}: search.selection: expected one of {', '.join(SELECTIONS)}")
    if "rooms" in q and q["rooms"] not in ROOM_MODES:
        raise InputError(f"{path}: search.rooms: expected one of {', '.join(ROOM_MODES)}")
    try:
        sensor = SensorModel(**s)
        robot = RobotModel(**{k: v for k, v in r.items() if k != "radius_m"})
        config = SearchConfig(sensor=sensor, robot_radius_m=float(r.get("radius_m", 0.18)), **q)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{path}: {exc}") from None
    return config, robot, doc.get("meta", {}) or {}


def load_profile(path: str | os.PathLike | None = None) -> tuple[SearchConfig, RobotModel, dict]:
    """Load a profile; ``None`` loads the shipped paper profile."""
    if path is None:
        ref = resources.files("objsearch").joinpath("profiles/paper.yaml")
        with resources.as_file(ref) as p:
            return load_profile(p)
    return profile_from_dict(read_yaml_mapping(path, "profile"), path)


def profile_to_dict(config: SearchConfig, robot: RobotModel, meta: dict | None = None) -> dict:
    search = {k: v for k, v in asdict(config).items() if k in SEARCH_KEYS}
    doc = {"sensor": asdict(config.sensor), "robot": {"radius_m": config.robot_radius_m, **asdict(robot)}, "search": search}
    if meta:
        doc["meta"] = meta
    return doc


def save_profile(config, robot, path, meta=None, overwrite=True) -> None:
    import yaml

    from .fileio import _clean

    with atomic_text(path, overwrite=overwrite) as fh:
        fh.write("# objsearch search profile (docs/formats.md)\n")
        yaml.safe_dump(_clean(profile_to_dict(config, robot, meta)), fh, sort_keys=False)


def override(config: SearchConfig, robot: RobotModel, **opts) -> tuple[SearchConfig, RobotModel]:
    """Apply command-line values (None = not given) over a profile."""
    sensor_opts = {k: opts.pop(k) for k in list(opts) if k in SENSOR_KEYS}
    sensor_opts = {k: v for k, v in sensor_opts.items() if v is not None}
    robot_opts = {k: opts.pop(k) for k in list(opts) if k in ROBOT_KEYS - {"radius_m"}}
    robot_opts = {k: v for k, v in robot_opts.items() if v is not None}
    radius = opts.pop("robot_radius_m", None)
    search_opts = {k: v for k, v in opts.items() if v is not None and k in SEARCH_KEYS}
    sensor = replace(config.sensor, **sensor_opts) if sensor_opts else config.sensor
    config = replace(config, sensor=sensor, **search_opts)
    if radius is not None:
        config = replace(config, robot_radius_m=radius)
    return config, replace(robot, **robot_opts) if robot_opts else robot
