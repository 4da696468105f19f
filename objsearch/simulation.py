"""A simulated TurtleBot for the search loop, placements of hidden targets, and SPL (METHOD.md §6)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import InputError
from .fileio import read_yaml_mapping
from .mapio import world_to_cell
from .search import RobotModel, SearchConfig, SearchLoop, passable_grid, start_cell_of  # RobotModel: re-exported
from .paths import geodesic_distance
from .visibility import reference_line_of_sight, wrap_angle


@dataclass(frozen=True)
class Placement:
    target: str
    x: float
    y: float
    support: str | None = None


def load_placements(path) -> list[Placement]:
    """Ground-truth placements: ``placements: [{target, x, y, support}]`` (examples/small_house/targets.yaml)."""
    doc = read_yaml_mapping(path, "placements file")
    items = doc.get("placements")
    if not isinstance(items, list) or not items:
        raise InputError(f"{path}: placements: expected a non-empty list")
    out = []
    for i, p in enumerate(items):
        try:
            out.append(Placement(str(p["target"]).strip().lower(), float(p["x"]), float(p["y"]), p.get("support")))
        except (KeyError, TypeError, ValueError):
            raise InputError(f"{path}: placements[{i}]: expected target, x, y") from None
    return out


@dataclass
class ImageCamera:
    """The simulator's camera shows real images to a real detector instead of drawing with p_detect.

    A look at a visible target shows a random image of ``positives`` (views containing the target),
    any other look one of ``negatives``; the look detects the target when the detector reports its
    class with a score of at least ``threshold``. The detector's own misses and false positives then
    drive the simulated search.
    """

    detector: object  # objsearch.detector.Detector
    positives: list
    negatives: list
    threshold: float = 0.5

    def __post_init__(self):
        self._cache = {}

    def _image(self, path):
        from .detector import read_image

        if path not in self._cache:
            self._cache[path] = read_image(path)
        return self._cache[path]

    def look(self, target: str, visible: bool, rng) -> bool:
        pool = self.positives if visible else self.negatives
        if not pool:
            return False
        img = self._image(pool[int(rng.integers(len(pool)))])
        return any(d.cls == target and d.score >= self.threshold for d in self.detector.detect(img))

    @classmethod
    def from_folder(cls, detector, folder, target, threshold=0.5):
        """``folder/TARGET/*`` are views of the target, ``folder/background/*`` views without it."""
        folder = Path(folder)
        exts = {".jpg", ".jpeg", ".png", ".bmp"}
        pick = lambda d: sorted(p for p in (folder / d).glob("*") if p.suffix.lower() in exts)
        pos, neg = pick(target.replace(" ", "_")), pick("background")
        if not pos:
            raise InputError(f"{folder}/{target.replace(' ', '_')}: no images of the target")
        return cls(detector, pos, neg, threshold)


def target_visible(world, sensor, vx, vy, yaw, tx, ty, opaque) -> bool:
    """Truth: the camera at (vx, vy) facing ``yaw`` sees (tx, ty) within range, FOV and line of sight."""
    d = math.hypot(tx - vx, ty - vy)
    if not sensor.d_min_m - 1e-9 <= d <= sensor.d_max_m + 1e-9:
        return False
    bearing = math.atan2(ty - vy, tx - vx)
    if abs(float(wrap_angle(bearing - yaw))) > math.radians(sensor.fov_deg) / 2 + 1e-9:
        return False
    info = world.map.info
    r0, c0 = world_to_cell(info, vx, vy)
    r1, c1 = world_to_cell(info, tx, ty)
    return reference_line_of_sight(opaque, int(r0), int(c0), int(r1), int(c1))


def descend(field_m: np.ndarray, goal: tuple[int, int], info) -> list[tuple[float, float]]:
    """The driven path, recovered by walking down the distance field from the goal to the start."""
    from .mapio import cell_to_world

    # walk on the field's own window (a DistanceField stores the start's component only)
    window = getattr(field_m, "window", None)
    r0, c0 = (window[0].start, window[1].start) if window is not None else (0, 0)
    field_m = field_m.values if window is not None else field_m
    r, c = goal[0] - r0, goal[1] - c0
    H, W = field_m.shape
    cells = [(r, c)]
    if not (0 <= r < H and 0 <= c < W):
        cells = []
    for _ in range(H * W if cells else 0):
        if field_m[r, c] <= 1e-12:
            break
        best = (field_m[r, c], r, c)
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                rr, cc = r + dr, c + dc
                if 0 <= rr < H and 0 <= cc < W and field_m[rr, cc] < best[0]:
                    best = (field_m[rr, cc], rr, cc)
        if (best[1], best[2]) == (r, c):
            break
        r, c = best[1], best[2]
        cells.append((r, c))
    cells = [(a + r0, b + c0) for a, b in reversed(cells)] or [tuple(goal)]
    xs, ys = cell_to_world(info, [a for a, _ in cells], [b for _, b in cells])
    return list(zip(np.atleast_1d(xs).tolist(), np.atleast_1d(ys).tolist()))


def shortest_success_path(world, sensor, passable, start_cell, tx, ty, opaque) -> float:
    """ℓ of SPL: the shortest path [m] from the start to any pose from which the target is visible."""
    info = world.map.info
    field_m = geodesic_distance(passable, start_cell, info.resolution)
    rt, ct = world_to_cell(info, tx, ty)
    R = int(sensor.d_max_m / info.resolution) + 1
    best = math.inf
    r0, r1 = max(rt - R, 0), min(rt + R + 1, info.height)
    c0, c1 = max(ct - R, 0), min(ct + R + 1, info.width)
    rows, cols = np.nonzero(np.isfinite(field_m[r0:r1, c0:c1]))
    order = np.argsort(field_m[r0:r1, c0:c1][rows, cols])
    for k in order:
        r, c = rows[k] + r0, cols[k] + c0
        d = info.resolution * math.hypot(r - rt, c - ct)
        if sensor.d_min_m - 1e-9 <= d <= sensor.d_max_m + 1e-9 and reference_line_of_sight(opaque, r, c, int(rt), int(ct)):
            best = float(field_m[r, c])
            break
    return best


def start_room(world, priors, target: str, room: str | None = None, config=None, adjust=None) -> str | None:
    """The room whose entrance an episode starts at, the same for every strategy: ``room`` (the
    paper's protocol), else eq. (1)'s first room that a robot can stand in (ranked as ``config``'s
    ``room_rank`` says; eq. (1) alone without a config). ``random`` searches its rooms in its own
    shuffled order, but from this same pose, so that ratios compare like with like. ``adjust``: a
    house memory's :class:`~objsearch.probmap.Adjustment` (the ranking it gives)."""
    if room is not None:
        return room
    from .probmap import rank_rooms

    ranked = rank_rooms(world, priors, target) if config is None else \
        rank_rooms(world, priors, target, config.room_rank, config.calibration, config.background_scale, adjust)
    return next((r.room_id for r in ranked if world.standable(r.room_id).any()), None)


def default_start(world, in_room: bool = False) -> tuple[str, str | None]:
    """The start a command takes when none is given: ``(name, notice)``.

    ``home`` when the world has one (where a real robot waits), else ``entrance`` (of the first
    room searched) with a one-line notice saying so; with ``in_room`` (the paper's protocol, which
    starts at the target room's entrance) always ``entrance``, without a notice."""
    if in_room:
        return "entrance", None
    if world.home is not None:
        return "home", None
    where = f"{world.path}: " if world.path else ""
    return "entrance", (f"note: {where}the world has no home pose: the search starts at the entrance of the first "
                        "room searched (give --start X,Y[,YAW] for the robot's pose)")


#: |yaw| above this is refused: a start's yaw is in radians, and 90 is a heading in degrees
MAX_YAW_RAD = 2 * math.pi


def check_start(world, x: float, y: float, yaw: float = 0.0, robot_radius_m: float = 0.0,
                name: str = "start") -> None:
    """Raise :class:`InputError` (one line naming ``name`` and the point) unless the robot can stand
    at (x, y) [m, map frame] with yaw [rad]: on the map, on a free cell, under no mapped object,
    and ``robot_radius_m`` clear of both (the grid the search drives on, :func:`passable_grid`).
    A yaw with ``|yaw| > 2 pi`` is refused as degrees given for radians."""
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(yaw)):
        raise InputError(f"{name} {x:g},{y:g},{yaw:g}: expected finite numbers (metres, yaw in radians)")
    if abs(yaw) > MAX_YAW_RAD:
        raise InputError(f"{name} {x:g},{y:g},{yaw:g}: yaw {yaw:g} is in radians and must lie within "
                         f"[-2 pi, 2 pi]; in degrees? {yaw:g} deg is {math.radians(yaw):.4f} rad")
    from .mapio import in_bounds

    where = f"{world.path}: " if world.path else ""
    info = world.map.info
    r, c = world_to_cell(info, x, y)
    if not in_bounds(info, r, c):
        x0, y0, x1, y1 = info.bounds
        raise InputError(f"{where}{name} {x:g},{y:g} lies outside the map [{x0:g}, {x1:g}] x [{y0:g}, {y1:g}]")
    why = world.standing_fault(int(r), int(c), robot_radius_m)
    if why is not None:
        raise InputError(f"{where}{name} {x:g},{y:g} is not on the free space the robot can stand on: it {why}")


def start_pose(world, spec, first_room: str | None):
    """``entrance`` (of the first room searched), ``home``, or an (x, y[, yaw]) tuple: (x, y, yaw)
    in metres and radians, map frame. ``None`` is :func:`default_start`'s choice."""
    if spec is None:
        spec = default_start(world)[0]
    if isinstance(spec, tuple):
        return (spec[0], spec[1], spec[2] if len(spec) > 2 else 0.0)
    if spec == "home":
        if world.home is None:
            raise InputError(f"{world.path}: home: the world has no home pose")
        return (world.home.x, world.home.y, world.home.yaw)
    if spec == "entrance":
        room = world.room(first_room)
        if room.entrance is None:
            raise InputError(f"{world.path}: rooms: room {room.id!r} has no entrance")
        return (room.entrance[0], room.entrance[1], 0.0)
    raise InputError(f"start: expected entrance, home or X,Y,YAW, got {spec!r}")


class SimulatedBody:
    """A simulated TurtleBot as the episode driver's :class:`~objsearch.episode.Body`: it drives the
    shortest path on the grid (robot radius kept) at ``robot.speed_mps``, turns on the spot at
    ``robot.turn_radps``, and a look costs ``robot.detect_s`` and detects a target the camera truly
    sees with probability ``p_detect`` (a false positive with ``p_false`` elsewhere), or through a
    real detector on images (``camera``). Its clock is simulated robot time."""

    def __init__(self, world, placement: Placement, config: SearchConfig, robot: RobotModel, pose, rng,
                 camera: ImageCamera | None = None):
        self.world, self.placement, self.config, self.robot, self.rng, self.camera = world, placement, config, robot, rng, camera
        self.x, self.y, self.yaw = pose
        self.passable = passable_grid(world, config.robot_radius_m)
        self.opaque = world.opaque
        self.distance_m = 0.0
        self.t = 0.0
        self.looks = 0
        self.path = [(self.x, self.y)]

    def pose(self):
        return self.x, self.y, self.yaw

    def go_to(self, x, y, yaw):
        from .episode import NavResult

        info = self.world.map.info
        r, c = world_to_cell(info, self.x, self.y)
        gr, gc = world_to_cell(info, x, y)
        if (x, y) != (self.x, self.y):
            field_m = geodesic_distance(self.passable, (int(r), int(c)), info.resolution)
            leg = field_m[int(gr), int(gc)]
            if not np.isfinite(leg):
                leg = math.hypot(x - self.x, y - self.y)  # should not happen: viewpoints are standable
            else:
                self.path.extend(descend(field_m, (int(gr), int(gc)), info)[1:])
            self.distance_m += leg
            self.t += leg / self.robot.speed_mps
            self.x, self.y = x, y
        self.t += abs(float(wrap_angle(yaw - self.yaw))) / self.robot.turn_radps
        self.yaw = yaw
        return NavResult.SUCCEEDED

    def visible(self) -> bool:
        pl = self.placement
        return target_visible(self.world, self.config.sensor, self.x, self.y, self.yaw, pl.x, pl.y, self.opaque)

    def look(self):
        from .episode import Sighting

        self.t += self.robot.detect_s
        self.looks += 1
        visible = self.visible()
        if self.camera is not None:
            detected = self.camera.look(self.placement.target, visible, self.rng)
        else:
            detected = (visible and self.rng.random() < self.robot.p_detect) or \
                       (not visible and self.rng.random() < self.robot.p_false)
        return Sighting(bool(detected), int(bool(detected)), (self.placement.target, 1.0) if detected else None)

    def cancel(self):
        pass

    def clock(self) -> float:
        return self.t


def run_episode(world, priors, placement: Placement, config: SearchConfig, planner=None, seed=0,
                start="entrance", robot: RobotModel | None = None, trace: list | None = None,
                in_room: bool = False, camera: ImageCamera | None = None, adjust=None, learned: dict | None = None) -> dict:
    """One simulated search (:func:`objsearch.episode.run` on a :class:`SimulatedBody`); returns the
    episode's metrics record (and fills ``trace`` with one entry per look if given).

    ``planner``: a planner object or a registered name (objsearch/planners.py; default ``utility``).
    ``in_room``: the paper's protocol for Tables I-III: the search is confined to the room that holds
    the target and starts at that room's entrance (``start`` is then ignored unless it is a pose).
    [beyond] ``adjust``: a house memory's :class:`~objsearch.probmap.Adjustment` of the priors
    (objsearch/memory.py); ``learned``: a dict filled with what the search tells the memory
    (:func:`objsearch.memory.learned`). Both None: the paper's search, bit for bit.
    """
    from . import episode

    robot = robot or RobotModel()
    rng = np.random.default_rng([seed, 7])
    room = None
    if in_room:
        r = world.room_at(placement.x, placement.y)
        if r is None:
            raise InputError(f"placement ({placement.x:g}, {placement.y:g}) of {placement.target} lies in no room")
        room = r.id
    x, y, yaw = start_pose(world, start, start_room(world, priors, placement.target, room, config, adjust))
    loop = SearchLoop(world, priors, placement.target, config, planner, rng=seed, room=room, robot=robot,
                      oracle=(placement.x, placement.y), start=(x, y), adjust=adjust)
    start_cell = start_cell_of(world, x, y)
    body = SimulatedBody(world, placement, config, robot, (x, y, yaw), rng, camera)
    ell = shortest_success_path(world, config.sensor, body.passable, start_cell, placement.x, placement.y, body.opaque)
    searched_first = loop.room

    def on_look(loop_, step, seg, detected, pose):
        trace.append(plain({"room": step.room, "viewpoint": step.viewpoint.record(), "segment": seg.q, "yaw": seg.yaw,
                            "detected": bool(detected), "x": pose[0], "y": pose[1]}))

    found_look = []

    def look_hook(loop_, step, seg, detected, pose):
        if trace is not None:
            on_look(loop_, step, seg, detected, pose)
        if detected:
            found_look[:] = [(step, seg), pose]

    episode.run(loop, body, on_look=look_hook if (trace is not None or learned is not None) else None)
    if learned is not None:
        from .memory import learned as what_was_learned

        learned.update(what_was_learned(loop, *(found_look or [None, None])))
    if loop.s.rooms_searched:  # joint rooms may begin elsewhere than eq. (1)'s first room
        searched_first = loop.s.rooms_searched[0]
    dist = body.distance_m
    success = loop.found and target_visible_any(world, config.sensor, body.x, body.y, placement, body.opaque)
    target_room = world.room_at(placement.x, placement.y)
    if success and math.isfinite(ell):
        spl = ell / max(dist, ell) if max(dist, ell) > 0 else 1.0  # seen from the start: optimal
    else:
        spl = 0.0
    return plain({
        "target": placement.target, "x": placement.x, "y": placement.y, "planner": loop.planner.name, "seed": seed,
        "found": bool(loop.found), "success": bool(success), "distance_m": round(dist, 4), "time_s": round(body.t, 3),
        "coverage": round(loop.coverage(searched_first), 4), "viewpoints": loop.s.viewpoints, "segments": body.looks,
        "rooms_searched": len(loop.s.rooms_searched), "first_room": searched_first,
        "target_room": target_room.id if target_room else None,
        "shortest_m": round(ell, 4) if math.isfinite(ell) else None, "spl": round(spl, 4),
        "path": [[round(a, 3), round(b, 3)] for a, b in body.path],
        **({"passes": loop.s.passes} if config.stop == "budget" else {}),
        # decisions whose lookahead the deadline cut: only such episodes depend on the machine's speed
        **({"plan_cuts": loop.plan_cuts} if loop.plan_cuts else {}),
    })


def plain(obj):
    """``obj`` with numpy scalars as Python's own numbers (same values), through dicts and lists.

    A record is data for any JSON tool: ``json.dumps`` with no hook must take it. np.float64's own
    rounding is kept (``float(round(np.float64(x), 4))``): the written bytes stay those of before.
    """
    if isinstance(obj, dict):
        return {k: plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [plain(v) for v in obj]
    return obj.item() if isinstance(obj, np.generic) else obj


def target_visible_any(world, sensor, x, y, placement, opaque) -> bool:
    """Whether a true detection is possible from (x, y) at some yaw (false positives are not success)."""
    yaw = math.atan2(placement.y - y, placement.x - x)
    return target_visible(world, sensor, x, y, yaw, placement.x, placement.y, opaque)


def load_receptacles(path) -> dict[str, dict[str, float]]:
    """ProcTHOR's ``receptacles.json``: receptacle type → {object type: count}, names normalised
    through the default vocabulary (``CounterTop`` → ``kitchen counter``, ``Mug`` → ``cup``)."""
    import json

    from .errors import MissingFileError
    from .vocabulary import load_vocabulary

    path = Path(path)
    if not path.is_file():
        raise MissingFileError(f"{path}: receptacles file not found")
    try:
        doc = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise InputError(f"{path}: not valid JSON ({exc.msg})") from None
    vocab = load_vocabulary()
    out: dict[str, dict[str, float]] = {}
    for rec, objs in doc.items():
        r = vocab.map(rec)
        if r is None or not isinstance(objs, dict):
            continue
        dest = out.setdefault(r, {})
        for o, v in objs.items():
            name = vocab.map(o)
            n = v.get("count") if isinstance(v, dict) else v
            if name is None or not isinstance(n, (int, float)) or n < 0:
                continue
            dest[name] = dest.get(name, 0.0) + float(n)
    return out


def sample_placements(world, receptacles: dict, target: str, n: int, rng=None) -> list[Placement]:
    """Hidden targets on mapped supports, by ProcTHOR's placement statistics (independent of the priors).

    A mapped object of class c is chosen with probability ∝ P(target | on c) = count(target on c) /
    count(anything on c); the target is put at a random cell of its footprint.
    """
    rng = np.random.default_rng(rng)
    weights = []
    for obj in world.objects:
        counts = receptacles.get(obj.cls, {})
        total = sum(counts.values())
        weights.append(counts.get(target, 0.0) / total if total else 0.0)
    w = np.array(weights)
    if not w.sum() > 0:
        raise InputError(f"no mapped object of {world.path} is a support for {target!r} in the placement statistics")
    from .mapio import cell_to_world

    out = []
    for _ in range(n):
        k = int(rng.choice(len(w), p=w / w.sum()))
        fp = world.object_footprints[k]
        cells = np.argwhere(fp.mask)
        r, c = cells[rng.integers(len(cells))]
        x, y = cell_to_world(world.map.info, r + fp.row0, c + fp.col0)
        out.append(Placement(target, round(float(x), 3), round(float(y), 3), world.objects[k].id))
    return out
