"""Search profiles: the sensor, robot, and search settings a search needs besides world, priors, target.

A profile is YAML with three sections; every key is optional and unknown keys are errors::

    sensor: {d_min_m: 0.8, d_max_m: 3.5, fov_deg: 58, segments: 8, occlusion: false}
    robot:  {radius_m: 0.18, speed_mps: 0.2, turn_radps: 0.5, detect_s: 20.0, p_detect: 0.9, p_false: 0.0}
    search: {beta: 1.0, sigma: 0.9, sigma_mode: relative, rho: 0.85, distance: euclidean,
             update: halve, miss_rate: 0.2, sigma_m: 0.3, background_scale: 1.0,
             look_from_here: false, selection: utility, rooms: in_order, max_looks: 200,
             calibration: none, stop: covered, max_time_s: null, horizon: 3, beam: 8,
             plan_nodes: 200, plan_deadline_s: 0.3}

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
from .probmap import CALIBRATIONS
from .search import DISTANCES, ROOM_MODES, SELECTIONS, STOPS, UPDATES, SearchConfig
from .simulation import RobotModel
from .visibility import SensorModel

SENSOR_KEYS = {f.name for f in fields(SensorModel)}
ROBOT_KEYS = {"radius_m"} | {f.name for f in fields(RobotModel)}
SEARCH_KEYS = {f.name for f in fields(SearchConfig)} - {"sensor", "robot_radius_m"}

#: The accepted range of every numeric profile key, shared by the command-line options that set
#: it (docs/formats.md, "Search profiles"): (kind, low, high, low included, high included).
#: The bounds keep each value physical and every array it sizes allocatable (d_max_m and sigma_m
#: size kernels: 1e9 m asked for terabytes).
RANGES: dict[str, tuple[str, float, float, bool, bool]] = {
    "sensor.d_min_m": ("float", 0.0, 30.0, True, False),
    "sensor.d_max_m": ("float", 0.0, 30.0, False, True),
    "sensor.fov_deg": ("float", 0.0, 360.0, False, True),
    "sensor.segments": ("int", 1, 360, True, True),
    "robot.radius_m": ("float", 0.0, 5.0, True, True),
    "robot.speed_mps": ("float", 0.0, 10.0, False, True),
    "robot.turn_radps": ("float", 0.0, 20.0, False, True),
    "robot.detect_s": ("float", 0.0, 3600.0, True, True),
    "robot.p_detect": ("float", 0.0, 1.0, True, True),
    "robot.p_false": ("float", 0.0, 1.0, True, True),
    "search.beta": ("float", 0.0, 1000.0, True, True),
    "search.sigma": ("float", 0.0, 1.0, True, True),
    "search.rho": ("float", 0.0, 1.0, False, True),
    "search.miss_rate": ("float", 0.0, 1.0, True, False),
    "search.sigma_m": ("float", 0.0, 5.0, True, True),
    "search.background_scale": ("float", 0.0, 1.0, False, True),
    "search.max_looks": ("int", 1, 100_000, True, True),
    "search.max_time_s": ("float", 0.0, 1e7, False, True),
    "search.horizon": ("int", 1, 10, True, True),
    "search.beam": ("int", 1, 64, True, True),
    "search.plan_nodes": ("int", 1, 1_000_000, True, True),
    "search.plan_deadline_s": ("float", 0.0, 60.0, False, True),
}
FLAGS = {"sensor.occlusion", "search.look_from_here"}
NULLABLE = {"search.max_time_s"}  # null: no budget


def range_text(key: str) -> str:
    """``[0, 30)``-style text of a key's range, with "integer" for integer keys."""
    kind, lo, hi, lo_in, hi_in = RANGES[key]
    text = f"{'[' if lo_in else '('}{lo:g}, {hi:g}{']' if hi_in else ')'}"
    return ("an integer in " if kind == "int" else "a number in ") + text


def check_value(key: str, value, where: str):
    """``value`` as the type of profile key ``key`` if it lies in its range, else InputError naming ``where``."""
    if key in FLAGS:
        if not isinstance(value, bool):
            raise InputError(f"{where}: expected true or false, got {value!r}")
        return value
    kind, lo, hi, lo_in, hi_in = RANGES[key]
    ok_type = (isinstance(value, int) if kind == "int" else isinstance(value, (int, float))) and not isinstance(value, bool)
    if kind == "int" and isinstance(value, float) and value.is_integer():
        ok_type, value = True, int(value)
    if not ok_type or not math.isfinite(value) or not ((lo <= value) if lo_in else (lo < value)) \
            or not ((value <= hi) if hi_in else (value < hi)):
        raise InputError(f"{where}: expected {range_text(key)}, got {value!r}")
    return int(value) if kind == "int" else float(value)


def _check(section, allowed: set, path, name):
    if not isinstance(section, dict):
        raise InputError(f"{path}: {name}: expected a mapping, got {section!r}")
    for k in section:
        if k not in allowed:
            raise InputError(f"{path}: {name}.{k}: unknown key (known: {', '.join(sorted(map(str, allowed)))})")
    out = {}
    for k, v in section.items():
        key = f"{name}.{k}"
        if v is None and key in NULLABLE:
            pass
        elif key in RANGES or key in FLAGS:
            v = check_value(key, v, f"{path}: {key}")
        elif not isinstance(v, str):
            raise InputError(f"{path}: {key}: expected a name, got {v!r}")
        out[k] = v
    return out


def profile_from_dict(doc: dict, path="profile") -> tuple[SearchConfig, RobotModel, dict]:
    for k in doc:
        if k not in ("sensor", "robot", "search", "meta"):
            raise InputError(f"{path}: {k}: unknown section (expected sensor, robot, search, meta)")
    s, r, q = (doc.get(k) if doc.get(k) is not None else {} for k in ("sensor", "robot", "search"))
    s = _check(s, SENSOR_KEYS, path, "sensor")
    r = _check(r, ROBOT_KEYS, path, "robot")
    q = _check(q, SEARCH_KEYS, path, "search")
    if "sigma_mode" in q and q["sigma_mode"] not in ("relative", "absolute"):
        raise InputError(f"{path}: search.sigma_mode: expected relative or absolute, got {q['sigma_mode']!r}")
    for key, names in (("stop", STOPS), ("calibration", CALIBRATIONS)):
        if key in q and q[key] not in names:
            raise InputError(f"{path}: search.{key}: expected one of {', '.join(names)}, got {q[key]!r}")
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
    meta = doc.get("meta") if doc.get("meta") is not None else {}
    if not isinstance(meta, dict):
        raise InputError(f"{path}: meta: expected a mapping, got {meta!r}")
    return config, robot, meta


#: profiles shipped in objsearch/profiles/, loadable by name: ``paper`` (the paper's settings, the
#: library's defaults) and ``default`` (the command line's defaults: the best configuration measured
#: on the corpus's tune split, docs/results.md)
SHIPPED = ("paper", "default")


def load_profile(path: str | os.PathLike | None = None) -> tuple[SearchConfig, RobotModel, dict]:
    """Load a profile file, or a shipped profile by name (``paper``, ``default``); ``None`` loads the
    paper profile."""
    if path is None or str(path) in SHIPPED:
        ref = resources.files("objsearch").joinpath(f"profiles/{path or 'paper'}.yaml")
        with resources.as_file(ref) as p:
            return profile_from_dict(read_yaml_mapping(p, "profile"), f"{path or 'paper'} profile")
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
    """Apply command-line values (None = not given) over a profile; each is checked against :data:`RANGES`."""
    for k, v in opts.items():
        if v is None:
            continue
        section = "sensor" if k in SENSOR_KEYS else "robot" if k in ROBOT_KEYS or k == "robot_radius_m" else "search"
        key = f"{section}.{'radius_m' if k == 'robot_radius_m' else k}"
        if key in RANGES or key in FLAGS:
            opts[k] = check_value(key, v, f"--{k.replace('_', '-')}")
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
