"""One search decision (generate → score → select, eq. 3–9) and the search loop (eq. 10, §5)."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from .errors import InputError
from .mapio import in_bounds, world_to_cell
from .planners import DISTANCES
from .paths import geodesic_distance
from .utility import DEFAULT_BETA, DEFAULT_SIGMA, Selection, euclidean_distances, path_distances, select
from .viewpoints import DEFAULT_COVERAGE, Generation, SearchSpace, generate, score


@dataclass(frozen=True)
class Decision:
    generation: Generation
    scored: list
    selection: Selection


def passable_grid(world, robot_radius_m: float) -> np.ndarray:
    """Cells the robot's centre can occupy anywhere on the map (free, off objects, radius kept)."""
    return world.passable(robot_radius_m)


def start_cell_of(world, x: float, y: float) -> tuple[int, int]:
    """The start pose's (row, col); a start off the map is an input error naming the world file."""
    info = world.map.info
    r, c = world_to_cell(info, x, y)
    if not in_bounds(info, r, c):
        x0, y0, x1, y1 = info.bounds
        where = f"{world.path}: " if world.path else ""
        raise InputError(f"{where}the start ({x:g}, {y:g}) lies outside the map [{x0:g}, {x1:g}] x [{y0:g}, {y1:g}]")
    return int(r), int(c)


def path_field(world, x: float, y: float, robot_radius_m: float) -> np.ndarray:
    """Shortest-path length [m] on the grid, robot radius kept, from (x, y) to every cell (inf where unreachable)."""
    return geodesic_distance(passable_grid(world, robot_radius_m), start_cell_of(world, x, y), world.map.info.resolution)


def distances_from(world, viewpoints, x: float, y: float, mode: str, robot_radius_m: float) -> np.ndarray:
    """d(V) of eq. (7): straight line, or the shortest path on the grid with the robot's radius."""
    if mode not in DISTANCES:
        raise InputError(f"distance: expected one of {', '.join(DISTANCES)}, got {mode!r}")
    if mode == "euclidean":
        start_cell_of(world, x, y)
        return euclidean_distances(viewpoints, x, y)
    return path_distances(viewpoints, path_field(world, x, y, robot_radius_m))


def decide(world, space: SearchSpace, start_xy, rho=DEFAULT_COVERAGE, beta=DEFAULT_BETA, sigma=DEFAULT_SIGMA,
           sigma_mode="relative", distance="euclidean", robot_radius_m=0.18, rng=None, already_covered=None) -> Decision:
    """Generate viewpoints over the room, score them and pick V* and θ* from ``start_xy``."""
    gen = generate(space, rho=rho, rng=rng, already_covered=already_covered)
    scored = score(space, gen.viewpoints)
    d = distances_from(world, scored, start_xy[0], start_xy[1], distance, robot_radius_m)
    sel = select(scored, d, beta=beta, sigma=sigma, sigma_mode=sigma_mode, d_floor_m=world.map.info.resolution)
    return Decision(gen, scored, sel)


# ---------------------------------------------------------------------------------------------
# The search loop (METHOD.md §5): plan → go → look at each best segment → update → re-plan


UPDATES = ("halve", "bayes")
STOPS = ("covered", "budget")
PRIORS = ("priors", "uniform", "oracle")


@dataclass
class RobotModel:
    """The robot's timing and detector (TurtleBot 2 defaults): the simulator's clock, and the costs of
    the ``rate`` and ``lookahead`` planners."""

    speed_mps: float = 0.2  # [m/s]
    turn_radps: float = 0.5  # [rad/s]
    # [s] per look: the means of the paper's Tables I and III solve to 22.4 s per segment (and 78.5 s
    # per viewpoint) beyond driving at 0.2 m/s; less a typical 45-90 degree turn at 0.5 rad/s, 20 s
    detect_s: float = 20.0
    p_detect: float = 0.9  # probability a visible target is detected
    p_false: float = 0.0  # probability of a false positive on a look without the target

    def __post_init__(self):
        for name, ok, want in (("speed_mps", self.speed_mps > 0, "> 0"), ("turn_radps", self.turn_radps > 0, "> 0"),
                               ("detect_s", self.detect_s >= 0, ">= 0"), ("p_detect", 0 <= self.p_detect <= 1, "in [0, 1]"),
                               ("p_false", 0 <= self.p_false <= 1, "in [0, 1]")):
            if not (ok and math.isfinite(getattr(self, name))):
                raise InputError(f"robot.{name}: must be finite and {want}, got {getattr(self, name)}")


def _union(size: int, *parts: np.ndarray, minus: np.ndarray | None = None) -> np.ndarray:
    """The sorted int64 indices in range(``size``) that are in any of ``parts`` and not in ``minus``:
    ``np.union1d`` (and, with ``minus``, ``np.setdiff1d``) through a mask, one pass over ``size``
    bytes instead of a hash table and a sort per look."""
    mask = np.zeros(size, dtype=bool)
    for p in parts:
        mask[p] = True
    if minus is not None:
        mask[minus] = False
    return np.flatnonzero(mask).astype(np.int64, copy=False)


def update_halve(prob: np.ndarray, explored: np.ndarray) -> np.ndarray:
    """Eq. (10): p_{t+1}(P) = 0.5 · p_t(P) on the explored cells (flat indices), unchanged elsewhere."""
    out = prob.copy()
    out.ravel()[explored] *= 0.5
    return out


def update_bayes(prob: np.ndarray, explored: np.ndarray, miss_rate: float) -> np.ndarray:
    """[beyond] Bayes' rule for "looked and saw nothing" with a detector that misses with ``miss_rate``:
    p'(P) = p(P) · m / Z on the explored cells, p(P) / Z elsewhere, Z = 1 − (1 − m) Σ_explored p.
    Keeps the map's total; the halving of eq. (10) is the special case that ignores Z.
    """
    if not 0 <= miss_rate < 1:
        raise InputError(f"miss_rate: must lie in [0, 1), got {miss_rate}")
    total = prob.sum()
    out = prob.copy()
    flat = out.ravel()
    seen = flat[explored].sum()
    flat[explored] *= miss_rate
    z = total - (1 - miss_rate) * seen
    if z > 0:
        out *= total / z
    return out


@dataclass
class SearchConfig:
    """The belief's settings and when a search stops (a profile's ``sensor``, ``belief`` and ``stop``
    sections and the robot's radius; the planner is handed apart, objsearch/planners.py)."""

    sensor: object = None  # SensorModel
    robot_radius_m: float = 0.18
    rho: float = DEFAULT_COVERAGE  # eq. (4): a room is covered when C(r) > rho
    update: str = "halve"  # eq. (10); [beyond] "bayes"
    miss_rate: float = 0.2  # [0, 1): the Bayes update's detector miss rate
    sigma_m: float = 0.3  # [m] eq. (2)'s Gaussian
    background_scale: float = 1.0  # eq. (2)'s room prior off objects is multiplied by it
    calibration: str = "none"  # eq. (2) as written; [beyond] "support": both branches on one scale (probmap.py)
    room_rank: str = "prior"  # eq. (1) as written; [beyond] "mass": by what the room holds (probmap.rank_rooms)
    max_looks: int = 200
    # the paper's rule: the search ends when the rooms are covered; [beyond] "budget": go on with the
    # updated map (eq. 10 leaves mass where a look may have missed) until found or max_time_s
    stop: str = "covered"
    max_time_s: float | None = None  # [s] of robot time; None: no budget (the paper)

    def __post_init__(self):
        from .visibility import SensorModel

        if self.sensor is None:
            self.sensor = SensorModel()
        if self.update not in UPDATES:
            raise InputError(f"update: expected one of {', '.join(UPDATES)}, got {self.update!r}")
        from .probmap import CALIBRATIONS

        if self.calibration not in CALIBRATIONS:
            raise InputError(f"calibration: expected one of {', '.join(CALIBRATIONS)}, got {self.calibration!r}")
        from .probmap import RANKS

        if self.room_rank not in RANKS:
            raise InputError(f"room_rank: expected one of {', '.join(RANKS)}, got {self.room_rank!r}")
        if self.stop not in STOPS:
            raise InputError(f"stop: expected one of {', '.join(STOPS)}, got {self.stop!r}")
        if self.max_time_s is not None and not (isinstance(self.max_time_s, (int, float)) and self.max_time_s > 0
                                                and math.isfinite(self.max_time_s)):
            raise InputError(f"max_time_s: must be a positive number of seconds or null, got {self.max_time_s!r}")


@dataclass
class Step:
    """One planned viewpoint visit: where to stand and which segments to look at, in order."""

    room: str
    viewpoint: object
    segments: list
    candidates: int


@dataclass
class SearchState:
    """The part of a search that changes: saved and resumed by :meth:`SearchLoop.state`."""

    room_order: list
    room_index: int = 0
    prob: dict = field(default_factory=dict)  # room id → flat probability map
    explored: dict = field(default_factory=dict)  # room id → sorted padded-flat indices looked at
    looks: int = 0
    viewpoints: int = 0
    rooms_searched: list = field(default_factory=list)
    blocked: list = field(default_factory=list)  # [x, y] of viewpoints the robot could not reach
    last_stop: list | None = None  # [row, col] of the last planned viewpoint: a viewpoint is counted once per stop
    closed: list = field(default_factory=list)  # joint rooms: rooms that no fresh draw shows anything new in
    visit: list | None = None  # [room, row, col] of the stop the last look was made from
    visit_halved: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))  # cells halved there
    passes: int = 1  # stop: "budget": how many times the rooms were gone through (coverage reset each time)
    pass_looks: int = 0  # looks made when the current pass began


class SearchLoop:
    """The belief of a robot-independent search, handed a planner (objsearch/planners.py): the caller
    (objsearch/episode.py) moves the robot and runs the detector.

    Use::

        loop = SearchLoop(world, priors, "cup", config, make_planner("utility"))
        while (step := loop.plan(x, y)) is not None:
            ...drive to step.viewpoint...
            for seg in step.segments:
                ...turn to seg.yaw, run the detector...
                if loop.looked(step, seg, detected):
                    break  # found
        # loop.found tells the outcome; every room is covered when it is False

    ``planner``: a planner object, or a registered planner's name (its default parameters).
    ``adjust``: [beyond] a house memory's :class:`~objsearch.probmap.Adjustment` of eq. (1)-(2)
    (objsearch/memory.py, (M3)); None, the default, is eq. (1)-(2) exactly.
    """

    def __init__(self, world, priors, target: str, config: SearchConfig, planner=None, rng=None,
                 room: str | None = None, robot: RobotModel | None = None, oracle: tuple[float, float] | None = None,
                 start: tuple[float, float] | None = None, adjust=None):
        if planner is None or isinstance(planner, str):
            from .planners import make_planner

            planner = make_planner(planner or "utility")
        if getattr(planner, "prior", None) not in PRIORS:
            raise InputError(f"planner {getattr(planner, 'name', planner)!r}: prior: expected one of {', '.join(PRIORS)}")
        self.world, self.priors, self.target, self.config, self.planner = world, priors, target, config, planner
        self.adjust = adjust
        self.robot = robot or RobotModel()
        self.rng = np.random.default_rng(rng)
        self.found = False
        self._spaces = {}
        self._views = {}
        self._room_p = {}
        # viewpoints only where the robot can drive from its start (home, else the largest part): a
        # pocket cut off by furniture is no goal to send
        self.reachable = world.reachable(config.robot_radius_m, start)
        if planner.prior == "oracle" and oracle is None:
            raise InputError(f"planner {planner.name}: needs the target's true position: it exists only in simulation")
        self.oracle = oracle if planner.prior == "oracle" else None
        if room is not None:
            order = [room]
        elif self.oracle is not None:  # all mass in the target's room: it comes first
            at = world.room_at(*self.oracle)
            order = [r.room_id for r in self._ranked(world, priors, target, config, adjust)]
            order = ([at.id] if at else []) + [r for r in order if not at or r != at.id]
            # joint rooms: the mass is in the target's room; the others (uniform maps) only after it
            self._room_p = {r: 1.0 if at and r == at.id else 1e-9 for r in order}
        elif planner.prior == "priors":
            ranked = self._ranked(world, priors, target, config, adjust)
            order = [r.room_id for r in ranked]
            # joint rooms weigh each room's map by this: eq. (1), or the room's mass share (room_rank: mass)
            self._room_p = {r.room_id: r.probability if r.mass is None else r.mass for r in ranked}
        else:
            order = [r.id for r in world.rooms]
            self.rng.shuffle(order)
            # a uniform map over the house: each room weighs what it has of the house's cells
            self._room_p = {r: float(world.searchable(r).sum()) for r in order}
        order = [r for r in order if self._reaches(r)]
        self.s = SearchState(room_order=order)
        #: when the current decision began (the lookahead's deadline counts from here)
        self.decision_t0 = None
        if self.joint:
            # every room's map is needed at the first decision: build them with the loop (a one-off
            # setup, like loading the map) so that no decision pays for all rooms at once
            for r in order:
                self.space(r)

    def _reaches(self, room_id) -> bool:
        """Whether the robot can drive to a cell of room ``room_id`` (its box only: linear in its cells)."""
        box = self.world.room_box(room_id)
        return bool((self.world.room_mask(room_id, box) & self.reachable[box]).any())

    @staticmethod
    def _ranked(world, priors, target, config, adjust=None):
        from .probmap import rank_rooms

        return rank_rooms(world, priors, target, config.room_rank, config.calibration, config.background_scale, adjust)

    @property
    def plan_cuts(self) -> int:
        """Decisions whose lookahead the deadline cut (machine-dependent; not part of the state)."""
        return getattr(self.planner, "plan_cuts", 0)

    @property
    def joint(self) -> bool:
        """Whether rooms compete at every look (a planner with ``rooms: joint``, more than one room)."""
        return bool(self.planner.joint) and len(self.s.room_order) > 1

    def room_weight(self, room_id) -> float:
        """p(o_τ | l_j) of eq. (1) for the room, or its share of the house's mass with ``room_rank:
        mass``; on the references' maps the target's room (oracle) or the room's cells (uniform)."""
        return self._room_p.get(room_id, 0.0)

    # -- state ---------------------------------------------------------------------------------

    def space(self, room_id):
        """Room ``room_id``'s search space under the current (eq.-(10)-updated) map.

        Everything is cut to the room's window (:func:`~objsearch.viewpoints.space_window`):
        ``s.prob`` and ``s.explored`` hold window-sized maps and scene indices, so a look costs the
        same in a house and in a city of houses. The view is rebuilt only when the map changed.
        """
        from .probmap import room_probability
        from .viewpoints import search_space, space_window

        if room_id not in self._spaces:
            window = space_window(self.world, room_id, self.config.sensor)
            if self.oracle is not None:
                prob = self._oracle_map(room_id, window)
            elif self.planner.prior == "priors":
                prob, _ = room_probability(self.world, self.priors, self.target, room_id, self.config.sigma_m,
                                           background_scale=self.config.background_scale, window=window,
                                           calibration=self.config.calibration, adjust=self.adjust)
            else:
                m = self.world.searchable(room_id, window)
                prob = m / m.sum()
            sp = search_space(self.world, prob, room_id, self.config.sensor, self.config.robot_radius_m, window,
                              self.reachable)
            self.planner.check_room(sp, room_id)
            self._spaces[room_id] = sp
        sp = self._spaces[room_id]
        # outside the build: a restored state may lack a room whose space was built before it
        self.s.prob.setdefault(room_id, sp.prob.ravel().copy())
        self.s.explored.setdefault(room_id, np.zeros(0, dtype=np.int64))
        prob = self.s.prob[room_id]
        view = self._views.get(room_id)
        if view is None or view[0] is not prob:
            view = (prob, sp.with_prob(prob.reshape(sp.prob.shape)))
            self._views[room_id] = view
        return view[1]

    def _oracle_map(self, room_id, window) -> np.ndarray:
        """The oracle reference: all mass on the target's cell in its room; other rooms uniform."""
        m = self.world.searchable(room_id, window)
        r, c = world_to_cell(self.world.map.info, *self.oracle)
        r, c = int(r) - window[0].start, int(c) - window[1].start
        if 0 <= r < m.shape[0] and 0 <= c < m.shape[1] and m[r, c]:
            prob = np.zeros(m.shape)
            prob[r, c] = 1.0
            return prob
        return m / m.sum()

    def full_map(self, room_id) -> np.ndarray:
        """Room ``room_id``'s current probabilities on the whole map's grid (for drawing)."""
        sp = self.space(room_id)
        return sp.to_map(self.s.prob[room_id], self.world.map.data.shape)

    @property
    def room(self):
        return self.s.room_order[self.s.room_index] if self.s.room_index < len(self.s.room_order) else None

    def coverage(self, room_id=None) -> float:
        """Eq. (4) of ``room_id`` (default: the current room) from what was looked at."""
        room_id = room_id or self.room
        if room_id is None or room_id not in self.s.explored:
            return 0.0
        from .viewpoints import coverage_fraction

        sp = self._spaces.get(room_id) or self.space(room_id)
        return coverage_fraction(sp, self.s.explored[room_id])

    def state(self) -> dict:
        """Plain data to resume from (JSON-friendly)."""
        return {"room_order": self.s.room_order, "room_index": self.s.room_index,
                "prob": {k: v.tolist() for k, v in self.s.prob.items()},
                "explored": {k: v.tolist() for k, v in self.s.explored.items()},
                "looks": self.s.looks, "viewpoints": self.s.viewpoints, "rooms_searched": self.s.rooms_searched,
                "blocked": self.s.blocked, "last_stop": self.s.last_stop, "closed": self.s.closed, "found": self.found,
                "visit": self.s.visit, "visit_halved": self.s.visit_halved.tolist(), "passes": self.s.passes,
                "pass_looks": self.s.pass_looks, "rng": self.rng.bit_generator.state}

    def restore(self, d: dict) -> None:
        self.s = SearchState(d["room_order"], d["room_index"], {k: np.array(v) for k, v in d["prob"].items()},
                             {k: np.array(v, dtype=np.int64) for k, v in d["explored"].items()}, d["looks"],
                             d["viewpoints"], list(d["rooms_searched"]), [list(b) for b in d.get("blocked", [])],
                             d.get("last_stop"), list(d.get("closed", [])), d.get("visit"),
                             np.array(d.get("visit_halved", []), dtype=np.int64), d.get("passes", 1),
                             d.get("pass_looks", 0))
        self.found = d["found"]
        self.rng.bit_generator.state = d["rng"]
        from .viewpoints import space_window

        for room, prob in self.s.prob.items():
            rs, cs = space_window(self.world, room, self.config.sensor)
            if prob.size != (rs.stop - rs.start) * (cs.stop - cs.start):
                raise InputError(f"state: prob.{room}: {prob.size} values where the room's window has "
                                 f"{(rs.stop - rs.start) * (cs.stop - cs.start)} (a state of another world, sensor or version)")

    # -- what planners ask of the belief -------------------------------------------------------

    BLOCK_RADIUS_M = 0.3  # viewpoints this close to an unreachable one are skipped

    def block(self, x: float, y: float) -> None:
        """Mark a viewpoint unreachable (move_base aborted or rejected it): never plan near it again."""
        self.s.blocked.append([float(x), float(y)])

    def blocked(self, v) -> bool:
        """Whether viewpoint ``v`` lies within BLOCK_RADIUS_M of one the robot could not reach."""
        return any(math.hypot(v.x - bx, v.y - by) <= self.BLOCK_RADIUS_M for bx, by in self.s.blocked)

    def explored_mask(self, room, sp) -> np.ndarray:
        """The room's scene-sized mask of the cells looked at."""
        explored = np.zeros(sp.scene.searchable.shape, dtype=bool)
        explored[self.s.explored[room]] = True
        return explored

    @staticmethod
    def segment_cells(sp, v, q) -> np.ndarray:
        """Padded flat indices of the searchable cells segment ``q`` of viewpoint ``v`` shows in ``sp``."""
        from .visibility import segment_cells

        return segment_cells(sp.scene, sp.stencil, int(sp.scene.flat(v.row, v.col)), q, sp.sensor.occlusion)

    def new_cells(self, sp, v, q, explored) -> int:
        """How many cells segment ``q`` of ``v`` shows that ``explored`` does not hold."""
        return int((~explored[self.segment_cells(sp, v, q)]).sum())

    # -- planning ------------------------------------------------------------------------------

    def plan(self, x: float, y: float, yaw: float | None = None, elapsed_s: float | None = None) -> Step | None:
        """The next viewpoint and segments from the robot at (x, y) [m] facing ``yaw`` [rad] (the
        turning cost of the rate planners; None: no turning cost); None when the search is over.

        ``elapsed_s``: the robot time spent so far; with ``max_time_s`` the search ends once it is
        reached. With ``stop: budget`` a search whose rooms are all covered starts another pass over
        them with the updated map (:meth:`_next_pass`) instead of ending.
        """
        budget = self.config.max_time_s
        if budget is not None and elapsed_s is not None and elapsed_s >= budget:
            return None
        self.decision_t0 = time.perf_counter()
        step = self._plan(x, y, yaw)
        while (step is None and self.config.stop == "budget" and not self.found
               and self.s.looks < self.config.max_looks and self._next_pass()):
            step = self._plan(x, y, yaw)
        return step

    def _next_pass(self) -> bool:
        """[beyond] ``stop: budget``: every room was covered without a find. Forget what was covered
        (not the map: eq. 10 has halved where the robot looked, so mass is left where a look may
        have missed) and go through the rooms again, those holding most of the remaining mass first:
        w_j · Σ_P p_j(P), w_j = p(o_τ | l_j) (eq. 1) and p_j the room's updated map (it started at 1).
        False when the last pass made no look at all (nothing left to show)."""
        if self.s.looks <= self.s.pass_looks:
            return False
        self.s.pass_looks = self.s.looks
        self.s.passes += 1
        order = self.s.room_order
        mass = {r: self._room_p.get(r, 1.0) * float(self.s.prob[r].sum()) if r in self.s.prob else self._room_p.get(r, 1.0)
                for r in order}
        self.s.room_order = sorted(order, key=lambda r: (-mass[r], order.index(r)))
        self.s.room_index = 0
        self.s.closed = []
        self.s.explored = {r: np.zeros(0, dtype=np.int64) for r in self.s.explored}
        self.s.last_stop = None
        return True

    #: fresh viewpoint sets drawn before a room counts as covered as it gets
    PLAN_ATTEMPTS = 3

    def _plan(self, x, y, yaw) -> Step | None:
        here = None
        if self.planner.wants_here:
            r, c = world_to_cell(self.world.map.info, x, y)
            if in_bounds(self.world.map.info, r, c):
                here = (int(r), int(c))
        if self.joint:
            return self._plan_joint(x, y, yaw, here)
        while not self.found and self.room is not None and self.s.looks < self.config.max_looks:
            room = self.room
            self.space(room)
            if room not in self.s.rooms_searched:
                self.s.rooms_searched.append(room)
            if self.coverage(room) > self.config.rho:
                self.s.room_index += 1
                continue
            for _ in range(self.PLAN_ATTEMPTS):
                step = self.planner.choose(self, [room], x, y, yaw, here)
                if step is not None:
                    return self._count_stop(step)
            # no fresh set of viewpoints shows anything new: the room is as covered as it gets
            self.s.room_index += 1
        return None

    def _plan_joint(self, x, y, yaw, here) -> Step | None:
        """[beyond] Every room not yet covered is handed to the planner at every look."""
        while not self.found and self.s.looks < self.config.max_looks:
            done = set(self.rooms_done())
            open_rooms = [r for r in self.s.room_order if r not in done]
            if not open_rooms:
                break
            for _ in range(self.PLAN_ATTEMPTS):
                step = self.planner.choose(self, open_rooms, x, y, yaw, here)
                if step is not None:
                    self.s.room_index = self.s.room_order.index(step.room)
                    return self._count_stop(step)
            self.s.closed.extend(open_rooms)  # no draw shows anything new in any of them
        self.s.room_index = len(self.s.room_order)
        return None

    def rooms_done(self) -> list:
        """The rooms the search has left for good: covered (C > ρ) or as covered as they get."""
        order = self.s.room_order
        if self.s.room_index >= len(order) or not self.joint:
            return order[: self.s.room_index]
        return [r for r in order if r in self.s.closed or self.coverage(r) > self.config.rho]

    def _count_stop(self, step: Step) -> Step:
        stop = [int(step.viewpoint.row), int(step.viewpoint.col)]
        if stop != self.s.last_stop:
            self.s.viewpoints += 1
            self.s.last_stop = stop
        if step.room not in self.s.rooms_searched:
            self.s.rooms_searched.append(step.room)
        return step

    # -- update --------------------------------------------------------------------------------

    def looked(self, step: Step, segment, detected: bool) -> bool:
        """Report one look; updates probabilities (eq. 10) and coverage (eq. 4). Returns found.

        Eq. (10) halves the cells of the explored area once per visit: the looks made from one stop
        (one viewpoint, consecutive looks) halve each cell once, so the 13° where neighbouring
        segments overlap are not halved twice. A new stop halves again. The Bayes update instead
        counts every look, since each detector run is one more observation with miss rate m.
        """
        self.s.looks += 1
        sp = self.space(step.room)
        cells = self.segment_cells(sp, step.viewpoint, segment.q)
        self.s.explored[step.room] = _union(sp.scene.searchable.size, self.s.explored[step.room], cells)
        if detected:
            self.found = True
            return True
        flat = sp.scene.local(cells)
        prob = self.s.prob[step.room].reshape(sp.prob.shape)
        if self.config.update == "halve":
            stop = [step.room, int(step.viewpoint.row), int(step.viewpoint.col)]
            if stop != self.s.visit:
                self.s.visit, self.s.visit_halved = stop, np.zeros(0, dtype=np.int64)
            fresh = _union(prob.size, flat, minus=self.s.visit_halved)
            self.s.visit_halved = _union(prob.size, self.s.visit_halved, fresh)
            prob = update_halve(prob, fresh)
        else:
            prob = update_bayes(prob, flat, self.config.miss_rate)
        self.s.prob[step.room] = prob.ravel()
        return False
