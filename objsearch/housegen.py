"""Procedural houses in the manner of ProcTHOR (Deitke et al., NeurIPS 2022), from its published data.

A house is built in whole cells of the map (0.05 m), so that walls, doors and furniture sit on cell
edges and the world file's polygons rasterise to exactly the cells the map shows:

1. room types and counts (:data:`ROOM_AREA_M2`, :func:`room_program`);
2. a floor plan: the house rectangle split recursively into rooms (a guillotine split by area, as
   ProcTHOR's floor plans split an outline by room weights), 0.1 m walls between rooms;
3. doors: a spanning tree of the rooms' adjacency from the living room (bathrooms are left as
   leaves where the plan allows), plus a few extra doors between other rooms;
4. furniture: ProcTHOR's floor-standing types that its placement annotations allow in the room,
   with the real footprints of its assets (``asset-database.json``), along walls (``onEdge``) or
   in the open, never overlapping, never in front of a door, and only where the robot can still
   drive from the door to every piece (radius 0.18 m);
5. targets on receptacles: a support of class c is drawn with probability
   ∝ P(target | on c) · w(target, room type), from the placement half of ``receptacles.json``
   (the shipped support prior counts the other half: docs/corpus.md) and the annotations' room
   weights, or on the floor for objects the annotations mark ``onFloor``.

Two styles (:class:`Style`, :data:`STYLES`): ``home``, the default, calibrated to the real houses
of corpora/real.yaml's tune split and to published room sizes (seven room types, corridors the
rooms open onto, partition walls, shelves, cabinets and tables, a share of the targets out of the
entrance's view, :func:`seen_from`); ``procthor``, the generator as it was, byte for byte (the
houses of corpora/default.yaml and docs/results.md).

The data come from ``objsearch/data/procthor_houses.json`` (derived from ProcTHOR, Apache-2.0; see
objsearch/data/PROVENANCE.md). docs/corpus.md documents every distribution chosen here and why.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources
from pathlib import Path

import numpy as np

from .errors import InputError

RES = 0.05  #: [m / cell], the map_server resolution of every generated map
PAD = 10  #: cells of unknown space around the house, as a SLAM map shows beyond the outer walls
DOOR = 18  #: door width [cells] = 0.9 m, a common interior door leaf (0.8-0.9 m)
DOOR_MARGIN = 3  #: cells between a door and a room's corner
DOOR_KEEPOUT = 18  #: cells (0.9 m) in front of each door kept free of furniture
ENTRY = 10  #: the room's entrance point lies this far (0.5 m) inside its door
REACH = 12  #: every piece of furniture has a passable cell within 0.6 m of its footprint
GAP = 1  #: cells between two pieces of furniture

#: room areas [m²]: uniform within the range; typical of homes (a bathroom 3.5-8 m², a double
#: bedroom about 9-16 m², a kitchen 7-16 m², a living room 14-30 m²). Our choice, not fitted to data.
ROOM_AREA_M2 = {"living room": (14.0, 30.0), "kitchen": (7.0, 16.0), "bedroom": (9.0, 16.0), "bathroom": (3.5, 8.0)}
MIN_SIDE_M = {"bathroom": 1.6, "kitchen": 2.2, "bedroom": 2.5, "living room": 3.0}
MAX_ASPECT = 3.0
#: furniture pieces per m² of floor (the anchors included), times --density
FURNITURE_PER_M2 = 0.3
#: the piece every room of the type gets first (ProcTHOR's rooms are built around them)
ANCHORS = {"kitchen": ["CounterTop", "Fridge"], "living room": ["Sofa"], "bedroom": ["Bed"], "bathroom": ["Toilet"]}
#: types that may stand in the open, not against a wall: ProcTHOR puts tables with their chairs in
#: the middle as object groups, although the annotations mark the tables ``onEdge``
OPEN_TYPES = {"DiningTable", "CoffeeTable", "Chair", "Stool", "Ottoman", "Cart", "DogBed"}
#: a share of extra doors between rooms that are adjacent but not joined by the spanning tree
EXTRA_DOOR_P = 0.2
#: types whose longer side runs along the wall whatever the asset's axes (ProcTHOR's counter assets
#: are modules up to 3 m long, listed with either side first); the rest keep their axes: a bed's or
#: a toilet's length points into the room
LONG_SIDE_ALONG_WALL = {"CounterTop"}
#: the share of an ``onFloor`` object's placements that go on the floor rather than a receptacle
FLOOR_P = 1.0 / 3.0
DEFAULT_TARGETS = ("cup", "laptop", "bowl", "book", "remote", "bottle")


@dataclass(frozen=True)
class Style:
    """The distributions one corpus style draws from (docs/corpus.md, "Styles").

    ``procthor``: ProcTHOR's four room types, our room sizes, all its floor-standing types at
    0.3 pieces per m² (the corpus of docs/results.md, kept byte for byte). ``home``: calibrated to
    the real houses of the tune split and to published room sizes (docs/corpus.md, "Calibration").
    """

    name: str
    room_area_m2: dict  #: type -> (min, max) [m²], uniform
    min_side_m: dict  #: type -> the room's shortest inner side [m]
    anchors: dict  #: type -> the pieces every room of the type gets first
    furniture_per_m2: float = FURNITURE_PER_M2
    #: room type -> {ProcTHOR or added furniture type: weight}: rooms ProcTHOR's annotations lack
    furniture_rooms: dict = field(default_factory=dict)
    #: added furniture types (objsearch class, sizes w × d × h [m], edge, multiple), as the table's
    extra_furniture: dict = field(default_factory=dict)
    #: furniture types left out (small things the real houses' conversions do not map)
    excluded: frozenset = frozenset()
    #: room type -> ProcTHOR room types whose target weights it takes (the largest)
    target_rooms: dict = field(default_factory=dict)
    #: furniture class -> the receptacle class of receptacles.json whose counts place targets on it
    support_proxy: dict = field(default_factory=dict)
    corridor_width_m: tuple = (1.0, 1.4)  #: [m], inner width of a corridor (hall) strip
    #: P(a house of 5+ rooms has a corridor that the rooms open onto)
    corridor_p: float = 0.0
    #: rooms beyond the first four: (type, probability); dining room and home office at most once
    extra_rooms: tuple = (("bedroom", 0.55), ("bathroom", 0.30), ("living room", 0.15))
    #: P(a room of at least ``partition_min_m2`` gets a partition wall: an open-plan room's
    #: dividing wall or a kitchen's half wall, which hides part of the room from its door)
    partition_p: float = 0.0
    partition_min_m2: float = 14.0
    #: P(a placement on a support goes where its room's entrance does not see it, where the room
    #: has such a spot on a support that can hold the target): what people's habits (a cup on the
    #: far side of a kitchen counter, a book on a shelf behind the door) do in real homes
    hidden_p: float = 0.0
    #: furniture never cuts off a pocket of floor the robot fits on (procthor: it may; world check
    #: then warns that part of a room cannot be reached)
    one_piece: bool = False
    #: furniture classes that hold no target in this style (inside a refrigerator is out of view)
    not_supports: frozenset = frozenset()

    def furniture(self) -> dict:
        """The furniture table of this style: ProcTHOR's types (less ``excluded``), the added ones,
        room weights extended to the style's room types."""
        base = table()["furniture"]
        out = {}
        for t, spec in list(base.items()) + list(self.extra_furniture.items()):
            if t in self.excluded:
                continue
            rooms = dict(spec["rooms"])
            for rt, weights in self.furniture_rooms.items():
                rooms[rt] = weights.get(t, rooms.get(rt, 0) if rt in spec["rooms"] else 0)
            out[t] = {**spec, "rooms": rooms}
        return out

    def target_weight(self, obj: dict, room_type: str) -> float:
        """w(target, room type): ProcTHOR's annotation, or the largest of the proxy types'."""
        if room_type in obj["rooms"]:
            return obj["rooms"][room_type]
        return max((obj["rooms"].get(t, 0) for t in self.target_rooms.get(room_type, ())), default=0)


PROCTHOR = Style(
    "procthor",
    room_area_m2=ROOM_AREA_M2,
    min_side_m=MIN_SIDE_M,
    anchors=ANCHORS,
)

#: the room types and sizes of the calibrated style [m²]: the two tune houses (docs/corpus.md:
#: living rooms 10.7 and 33.8, kitchens 31.9 and 35.4 with their dining areas, a bedroom 7.8, an
#: office 53.1, a foyer 14.4) and published sizes (England's space standard: a single bedroom at
#: least 7.5 m² and 2.15 m wide, a double 11.5 m²; GLA 2021: 90 m² a dwelling in England)
HOME_AREA_M2 = {"living room": (16.0, 36.0), "kitchen": (9.0, 30.0), "bedroom": (7.5, 17.0),
                "bathroom": (3.5, 8.0), "dining room": (10.0, 20.0), "home office": (7.0, 16.0),
                "corridor": (0.0, 0.0)}
_M = 0.8  # shelves and cabinets of the added types: along a wall, several to a room
HOME = Style(
    "home",
    room_area_m2=HOME_AREA_M2,
    min_side_m={**MIN_SIDE_M, "bedroom": 2.15, "dining room": 2.6, "home office": 2.2, "corridor": 0.9},
    anchors={**ANCHORS, "dining room": ["DiningTable"], "home office": ["Desk"], "corridor": []},
    furniture_per_m2=0.15,
    furniture_rooms={
        "living room": {"Shelf": 2, "Cabinet": 2, "Table": 1},
        "kitchen": {"Shelf": 1, "Cabinet": 1, "Table": 2, "DiningTable": 2, "Cart": 1},
        "bedroom": {"Shelf": 1, "Cabinet": 1},
        "bathroom": {"Cabinet": 1},
        "dining room": {"DiningTable": 2, "Chair": 2, "Cabinet": 2, "Shelf": 1, "SideTable": 1, "ShelvingUnit": 1},
        "home office": {"Desk": 2, "Chair": 2, "Shelf": 2, "Cabinet": 1, "ArmChair": 1, "Table": 1, "Cart": 1},
        "corridor": {"Cabinet": 1, "SideTable": 1},
    },
    extra_furniture={
        # our sizes (w × d × h m) of common flat-pack pieces: a bookcase, a sideboard, a plain table
        "Shelf": {"class": "shelf", "edge": True, "multiple": True, "rooms": {},
                  "sizes": [[_M, 0.30, 1.80], [0.6, 0.30, 1.05], [1.2, 0.35, 2.0], [0.4, 0.30, 1.9]]},
        "Cabinet": {"class": "cabinet", "edge": True, "multiple": True, "rooms": {},
                    "sizes": [[1.2, 0.45, 0.80], [1.6, 0.45, 0.75], [0.8, 0.40, 0.90], [2.0, 0.50, 0.70]]},
        "Table": {"class": "table", "edge": True, "multiple": False, "rooms": {},
                  "sizes": [[1.2, 0.75, 0.74], [1.6, 0.80, 0.75], [0.9, 0.90, 0.74]]},
    },
    excluded=frozenset({"FloorLamp", "RoomDecor", "GarbageBag", "GarbageCan", "VacuumCleaner", "DogBed",
                        "LaundryHamper", "Safe"}),
    target_rooms={"dining room": ("kitchen", "living room"), "home office": ("bedroom", "living room"),
                  "corridor": ("living room",)},
    support_proxy={"shelf": "shelving unit", "cabinet": "dresser", "table": "dining table", "cart": "side table"},
    corridor_p=0.6,
    extra_rooms=(("bedroom", 0.35), ("dining room", 0.2), ("home office", 0.2), ("bathroom", 0.15),
                 ("living room", 0.1)),
    partition_p=0.9,
    hidden_p=0.3,
    one_piece=True,
    not_supports=frozenset({"refrigerator", "toilet"}),
    partition_min_m2=9.0,
)
STYLES = {s.name: s for s in (HOME, PROCTHOR)}  #: the first is the default
DEFAULT_STYLE = next(iter(STYLES))


@dataclass(frozen=True)
class HouseOptions:
    """What a benchmark varies. ``rooms``: (min, max) room count, drawn uniformly; ``size``: scale
    of every room's area; ``density``: scale of the furniture count; ``targets`` and ``per_target``:
    which classes get placements and how many each."""

    rooms: tuple[int, int] = (1, 8)
    size: float = 1.0
    density: float = 1.0
    targets: tuple[str, ...] = DEFAULT_TARGETS
    per_target: int = 3
    robot_radius_m: float = 0.18
    style: str = DEFAULT_STYLE

    @property
    def spec(self) -> Style:
        return STYLES[self.style]

    def validate(self) -> "HouseOptions":
        if self.style not in STYLES:
            raise InputError(f"style: expected one of {', '.join(STYLES)}, got {self.style!r}")
        lo, hi = self.rooms
        if not (1 <= lo <= hi <= 12):
            raise InputError(f"rooms: expected 1 <= min <= max <= 12, got {lo}-{hi}")
        if not (0.5 <= self.size <= 3.0):
            raise InputError(f"size: expected a scale in [0.5, 3], got {self.size:g}")
        if not (0.0 <= self.density <= 3.0):
            raise InputError(f"density: expected a scale in [0, 3], got {self.density:g}")
        if self.per_target < 1:
            raise InputError(f"per_target: expected at least 1, got {self.per_target}")
        data = table()
        for t in self.targets:
            if t not in data["objects"] or not any(t in v for v in data["receptacles"].values()):
                known = sorted(o for o in data["objects"] if any(o in v for v in data["receptacles"].values()))
                raise InputError(f"targets: {t!r} stands on no receptacle in ProcTHOR's data (known: {', '.join(known)})")
        return self

    def as_dict(self) -> dict:
        """The options as a manifest's ``generator`` mapping; ``style`` only when it is not
        ``procthor``, so that the old corpus's files and cache folders stay byte for byte the same."""
        out = {} if self.style == "procthor" else {"style": self.style}
        return {**out, "rooms": f"{self.rooms[0]}-{self.rooms[1]}", "size": self.size, "density": self.density,
                "targets": ",".join(self.targets), "per_target": self.per_target}


def parse_rooms(spec: str) -> tuple[int, int]:
    """``"3"`` → (3, 3), ``"1-8"`` → (1, 8)."""
    try:
        parts = [int(p) for p in str(spec).split("-")]
    except ValueError:
        raise InputError(f"rooms: expected N or MIN-MAX, got {spec!r}") from None
    if len(parts) == 1:
        return parts[0], parts[0]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise InputError(f"rooms: expected N or MIN-MAX, got {spec!r}")


@lru_cache(maxsize=1)
def table() -> dict:
    """The derived ProcTHOR table shipped with the package."""
    return json.loads(resources.files("objsearch").joinpath("data/procthor_houses.json").read_text(encoding="utf-8"))


# ---------------------------------------------------------------------------------------------
# Plain data: all geometry in cells, rows from the top of the image, half-open [r0, r1) x [c0, c1)


@dataclass(frozen=True)
class Rect:
    r0: int
    c0: int
    r1: int
    c1: int

    @property
    def h(self) -> int:
        return self.r1 - self.r0

    @property
    def w(self) -> int:
        return self.c1 - self.c0

    def grow(self, k: int) -> "Rect":
        return Rect(self.r0 - k, self.c0 - k, self.r1 + k, self.c1 + k)

    def inner(self) -> "Rect":
        return self.grow(-1)

    def slices(self, origin=(0, 0)) -> tuple[slice, slice]:
        return (slice(max(self.r0 - origin[0], 0), self.r1 - origin[0]),
                slice(max(self.c0 - origin[1], 0), self.c1 - origin[1]))


@dataclass
class RoomPlan:
    id: str
    type: str
    rect: Rect  # includes the room's own one-cell wall ring
    doors: list = field(default_factory=list)  # (Rect of the opening in this room's ring, entry cell)
    entrance: tuple[int, int] | None = None
    partitions: list = field(default_factory=list)  # Rects of wall inside the room (style home)


@dataclass(frozen=True)
class Item:
    id: str
    type: str  # ProcTHOR's object type
    cls: str  # objsearch's class name
    rect: Rect
    height_m: float
    room: str


@dataclass
class House:
    name: str
    grid: np.ndarray  # uint8 image: 254 free, 0 occupied, 205 unknown
    rooms: list[RoomPlan]
    items: list[Item]
    home: tuple[int, int]
    placements: list[dict]
    options: HouseOptions
    seed: int
    index: int

    @property
    def height(self) -> int:
        return self.grid.shape[0]

    def xy(self, r: float, c: float) -> tuple[float, float]:
        """Map-frame metres of the point at fractional cell coordinates (r, c): edges at integers."""
        return (round(c * RES, 3), round((self.height - r) * RES, 3))

    def polygon(self, rect: Rect) -> list[list[float]]:
        x0, y0 = self.xy(rect.r1, rect.c0)
        x1, y1 = self.xy(rect.r0, rect.c1)
        return [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]

    def centre(self, cell) -> list[float]:
        return list(self.xy(cell[0] + 0.5, cell[1] + 0.5))


# ---------------------------------------------------------------------------------------------
# 1-2. Room program and floor plan


def room_program(n: int, rng, style: Style = PROCTHOR) -> list[str]:
    """Room types of an n-room house: a living room; then a kitchen, a bedroom, a bathroom; beyond
    four, the style's ``extra_rooms`` (procthor: bedrooms 55 %, bathrooms 30 %, a second living
    room 15 %). One room: a studio (living room) or a bedsit (bedroom).

    ``home``: a house of 5+ rooms has a corridor with probability ``corridor_p`` (it counts as one
    of the n rooms); the rest beyond four are drawn from bedroom 35 %, dining room 20 %, home
    office 20 %, bathroom 15 %, living room 10 %, a dining room or office at most once (a second
    draw of one becomes a bedroom)."""
    if n == 1:
        return [["living room", "bedroom"][int(rng.integers(2))]]
    types = ["living room", "kitchen", "bedroom", "bathroom"][:n]
    if style.name == "procthor":
        extra = rng.choice(["bedroom", "bathroom", "living room"], size=max(n - 4, 0), p=[0.55, 0.30, 0.15])
        return types + [str(t) for t in extra]
    k = max(n - 4, 0)
    if k and rng.random() < style.corridor_p:
        types.append("corridor")
        k -= 1
    names, p = zip(*style.extra_rooms)
    for t in rng.choice(list(names), size=k, p=list(p)):
        t = str(t)
        types.append("bedroom" if t in ("dining room", "home office") and t in types else t)
    return types


def _split(rooms: list[tuple[int, float]], rect: Rect, out: dict) -> None:
    """Guillotine split: cut the longer side where the two halves' areas are balanced."""
    if len(rooms) == 1:
        out[rooms[0][0]] = rect
        return
    areas = np.array([a for _, a in rooms])
    cum = np.cumsum(areas)
    k = int(np.argmin(np.abs(cum[:-1] - cum[-1] / 2))) + 1
    frac = cum[k - 1] / cum[-1]
    if rect.w >= rect.h:
        cut = rect.c0 + int(round(rect.w * frac))
        _split(rooms[:k], Rect(rect.r0, rect.c0, rect.r1, cut), out)
        _split(rooms[k:], Rect(rect.r0, cut, rect.r1, rect.c1), out)
    else:
        cut = rect.r0 + int(round(rect.h * frac))
        _split(rooms[:k], Rect(rect.r0, rect.c0, cut, rect.c1), out)
        _split(rooms[k:], Rect(cut, rect.c0, rect.r1, rect.c1), out)


def floor_plan(types: list[str], size: float, rng, style: Style = PROCTHOR) -> list[RoomPlan] | None:
    """Rooms tiling a rectangle; None when a room comes out too narrow (the caller draws again).

    A corridor (``home``) is a strip of the style's width across the whole house along its longer
    side; the other rooms split the two sides of it, by area, so most rooms open onto it."""
    hall = "corridor" in types
    areas = [float(rng.uniform(*style.room_area_m2[t])) * size if t != "corridor" else 0.0 for t in types]
    order = rng.permutation(len(types))
    total = sum(areas) / RES**2
    aspect = float(rng.uniform(1.0, 1.6))
    w = int(round(math.sqrt(total * aspect)))
    h = int(round(total / w))
    rects: dict = {}
    if hall:
        ci = types.index("corridor")
        cw = int(round(float(rng.uniform(*style.corridor_width_m)) / RES)) + 2  # the strip and its ring
        rest = [(int(i), areas[i]) for i in order if i != ci]
        cum = np.cumsum([a for _, a in rest])
        k = int(np.argmin(np.abs(cum[:-1] - cum[-1] / 2))) + 1 if len(rest) > 1 else 1
        h1 = int(round(h * cum[k - 1] / cum[-1]))
        top, y = Rect(PAD + 1, PAD + 1, PAD + 1 + h1, PAD + 1 + w), PAD + 1 + h1
        rects[ci] = Rect(y, PAD + 1, y + cw, PAD + 1 + w)
        _split(rest[:k], top, rects)
        if rest[k:]:
            _split(rest[k:], Rect(y + cw, PAD + 1, y + cw + h - h1, PAD + 1 + w), rects)
    else:
        _split([(int(i), areas[i]) for i in order], Rect(PAD + 1, PAD + 1, PAD + 1 + h, PAD + 1 + w), rects)
    counts: dict = {}
    rooms = []
    for i, t in enumerate(types):
        r = rects[i]
        short, long_ = sorted((r.h - 2, r.w - 2))
        if short * RES < style.min_side_m[t] * min(size, 1.0) or (long_ / short > MAX_ASPECT and t != "corridor"):
            return None
        counts[t] = counts.get(t, 0) + 1
        rooms.append(RoomPlan(f"{t.replace(' ', '_')}_{counts[t]}", t, r))
    return rooms


# ---------------------------------------------------------------------------------------------
# 3. Doors


def _shared_wall(a: Rect, b: Rect):
    """(orientation, line, lo, hi) of the wall a and b share, usable for a door, or None."""
    if a.r1 == b.r0 or b.r1 == a.r0:
        lo, hi = max(a.c0, b.c0) + 1 + DOOR_MARGIN, min(a.c1, b.c1) - 1 - DOOR_MARGIN
        line = a.r1 if a.r1 == b.r0 else a.r0
        return ("h", line, lo, hi) if hi - lo >= DOOR else None
    if a.c1 == b.c0 or b.c1 == a.c0:
        lo, hi = max(a.r0, b.r0) + 1 + DOOR_MARGIN, min(a.r1, b.r1) - 1 - DOOR_MARGIN
        line = a.c1 if a.c1 == b.c0 else a.c0
        return ("v", line, lo, hi) if hi - lo >= DOOR else None
    return None


def _add_door(rooms, i, j, wall, rng) -> None:
    kind, line, lo, hi = wall
    start = int(rng.integers(lo, hi - DOOR + 1))
    for k in (i, j):
        room = rooms[k]
        if kind == "h":
            inside = 1 if room.rect.r0 == line else -1  # the room lies below (+1) or above the line
            ring_row = line if inside == 1 else line - 1
            opening = Rect(ring_row, start, ring_row + 1, start + DOOR)
            entry = (ring_row + inside * ENTRY, start + DOOR // 2)
        else:
            inside = 1 if room.rect.c0 == line else -1
            ring_col = line if inside == 1 else line - 1
            opening = Rect(start, ring_col, start + DOOR, ring_col + 1)
            entry = (start + DOOR // 2, ring_col + inside * ENTRY)
        room.doors.append((opening, entry, rooms[j if k == i else i].id))


def connect(rooms: list[RoomPlan], rng) -> bool:
    """Doors along a spanning tree from the first living room (bathrooms as leaves where possible),
    and each room's entrance at the door it is first reached through. False: a room cannot be reached.
    A corridor, where there is one, is the tree's root instead, and every room next to it opens onto it."""
    n = len(rooms)
    walls = {(i, j): w for i in range(n) for j in range(i + 1, n) if (w := _shared_wall(rooms[i].rect, rooms[j].rect))}
    hub = [i for i, r in enumerate(rooms) if r.type == "corridor"]
    if hub:
        for j in range(n):
            if j != hub[0] and (w := walls.get(tuple(sorted((hub[0], j))))):
                _add_door(rooms, hub[0], j, w, rng)
                rooms[j].entrance = rooms[j].doors[-1][1]
    root = hub[0] if hub else next(i for i, r in enumerate(rooms) if r.type == "living room") if any(
        r.type == "living room" for r in rooms) else 0
    seen = {root} | {j for j in range(n) if rooms[j].entrance is not None}
    tree = {tuple(sorted((root, j))) for j in seen if j != root}
    while len(seen) < n:
        frontier = [(i, j) for (a, b) in sorted(walls) for i, j in ((a, b), (b, a)) if i in seen and j not in seen]
        if not frontier:
            return False
        through = [e for e in frontier if rooms[e[0]].type != "bathroom"] or frontier
        i, j = through[int(rng.integers(len(through)))]
        _add_door(rooms, i, j, walls[tuple(sorted((i, j)))], rng)
        rooms[j].entrance = rooms[j].doors[-1][1]
        seen.add(j)
        tree.add(tuple(sorted((i, j))))
    for h in hub:  # the corridor's own entrance: inside its first door
        rooms[h].entrance = rooms[h].doors[0][1] if rooms[h].doors else None
    for (i, j), w in sorted(walls.items()):
        if (i, j) not in tree and "bathroom" not in (rooms[i].type, rooms[j].type) and rng.random() < EXTRA_DOOR_P:
            _add_door(rooms, i, j, w, rng)
    return True


# ---------------------------------------------------------------------------------------------
# 4. Furniture


def _passable(free: np.ndarray, radius_m: float) -> np.ndarray:
    """The rule of World.passable: farther than the robot's radius from every blocked cell."""
    from scipy.ndimage import distance_transform_edt

    return distance_transform_edt(free) * RES > radius_m


class _RoomFurnisher:
    """Places furniture in one room, keeping every door's entry and every piece reachable."""

    def __init__(self, room: RoomPlan, radius_m: float, rng, style: Style = PROCTHOR):
        self.room, self.radius, self.rng, self.style = room, radius_m, rng, style
        self.o = (room.rect.r0, room.rect.c0)
        self.free = np.zeros((room.rect.h, room.rect.w), dtype=bool)
        self.free[room.rect.inner().slices(self.o)] = True
        self.keepout = np.zeros_like(self.free)
        for opening, entry, _ in room.doors:
            self.free[opening.slices(self.o)] = True
            if opening.h == 1:  # a door in a top or bottom wall: the zone runs into the room along rows
                r0 = opening.r0 if entry[0] > opening.r0 else opening.r0 - DOOR_KEEPOUT
                zone = Rect(r0, opening.c0 - DOOR_MARGIN, r0 + DOOR_KEEPOUT + 1, opening.c1 + DOOR_MARGIN)
            else:
                c0 = opening.c0 if entry[1] > opening.c0 else opening.c0 - DOOR_KEEPOUT
                zone = Rect(opening.r0 - DOOR_MARGIN, c0, opening.r1 + DOOR_MARGIN, c0 + DOOR_KEEPOUT + 1)
            self.keepout[zone.slices(self.o)] = True
        self.anchors = [(e[0] - self.o[0], e[1] - self.o[1]) for _, e, _ in room.doors]
        self.items: list[Item] = []
        self.interior = np.zeros_like(self.free)
        self.interior[room.rect.inner().slices(self.o)] = True

    def _ok(self, rect: Rect) -> bool:
        inner = self.room.rect.inner()
        if rect.r0 < inner.r0 or rect.c0 < inner.c0 or rect.r1 > inner.r1 or rect.c1 > inner.c1:
            return False
        s = rect.slices(self.o)
        g = rect.grow(GAP).slices(self.o)
        if self.keepout[s].any() or not self.free[g][self.interior[g]].all():
            return False
        trial = self.free.copy()
        trial[s] = False
        return self._reachable(trial, self.items + [rect])

    def _reachable(self, free, rects) -> bool:
        from scipy.ndimage import label

        passable = _passable(free, self.radius)
        lab, n = label(passable)
        if self.anchors:
            ids = {int(lab[a]) for a in self.anchors}
            if 0 in ids or len(ids) != 1 or (self.style.one_piece and n > 1):
                return False
            main = ids.pop()
        else:
            if n == 0:
                return False
            main = int(np.bincount(lab.ravel())[1:].argmax()) + 1
        comp = lab == main
        for r in rects:
            rr = (r.rect if isinstance(r, Item) else r).grow(REACH).slices(self.o)
            if not comp[rr].any():
                return False
        self.main = comp
        return True

    def place(self, ptype: str, spec: dict) -> bool:
        """Try to put one piece of ``ptype`` in the room: along a wall or in the open."""
        inner = self.room.rect.inner()
        sizes = [s for s in spec["sizes"] if min(s[0], s[1]) / RES <= min(inner.h, inner.w) - 2]
        if not sizes:
            return False
        for _ in range(48 if ptype in self.style.anchors[self.room.type] else 24):
            w_m, d_m, h_m = sizes[int(self.rng.integers(len(sizes)))]
            if ptype in LONG_SIDE_ALONG_WALL and d_m > w_m:
                w_m, d_m = d_m, w_m
            w, d = max(int(round(w_m / RES)), 2), max(int(round(d_m / RES)), 2)
            table_ = [it for it in self.items if it.type in ("DiningTable", "CoffeeTable", "Desk")]
            if ptype in ("Chair", "Stool") and table_ and self.rng.random() < 0.8:
                rect = self._beside(table_[int(self.rng.integers(len(table_)))].rect, w, d)
            elif (ptype in OPEN_TYPES and (not spec["edge"] or self.rng.random() < 0.5)) or not spec["edge"]:
                rect = self._open(w, d)
            else:
                rect = self._wall(w, d)
            if rect is not None and self._ok(rect):
                k = sum(1 for it in self.items if it.cls == spec["class"]) + 1
                item = Item(f"{spec['class'].replace(' ', '_')}_{self.room.id}_{k}", ptype, spec["class"], rect,
                            float(h_m), self.room.id)
                self.items.append(item)
                self.free[rect.slices(self.o)] = False
                return True
        return False

    def _wall(self, w, d):
        inner = self.room.rect.inner()
        side = int(self.rng.integers(4))
        if side in (0, 1):  # along the top or bottom wall: width runs along x
            if w > inner.w:
                return None
            c = int(self.rng.integers(inner.c0, inner.c1 - w + 1))
            r = inner.r0 if side == 0 else inner.r1 - d
            return Rect(r, c, r + d, c + w)
        if w > inner.h:
            return None
        r = int(self.rng.integers(inner.r0, inner.r1 - w + 1))
        c = inner.c0 if side == 2 else inner.c1 - d
        return Rect(r, c, r + w, c + d)

    def _open(self, w, d):
        inner = self.room.rect.inner()
        if self.rng.random() < 0.5:
            w, d = d, w
        if d >= inner.h or w >= inner.w:
            return None
        r = int(self.rng.integers(inner.r0, inner.r1 - d + 1))
        c = int(self.rng.integers(inner.c0, inner.c1 - w + 1))
        return Rect(r, c, r + d, c + w)

    def _beside(self, t: Rect, w, d):
        side = int(self.rng.integers(4))
        g = GAP + 1
        if side == 0:
            c = int(self.rng.integers(t.c0, max(t.c1 - w, t.c0) + 1))
            return Rect(t.r0 - g - d, c, t.r0 - g, c + w)
        if side == 1:
            c = int(self.rng.integers(t.c0, max(t.c1 - w, t.c0) + 1))
            return Rect(t.r1 + g, c, t.r1 + g + d, c + w)
        r = int(self.rng.integers(t.r0, max(t.r1 - w, t.r0) + 1))
        if side == 2:
            return Rect(r, t.c0 - g - d, r + w, t.c0 - g)
        return Rect(r, t.c1 + g, r + w, t.c1 + g + d)


_FURNITURE: dict = {}


def style_furniture(style: Style) -> dict:
    """:meth:`Style.furniture`, built once per style."""
    if style.name not in _FURNITURE:
        _FURNITURE[style.name] = style.furniture()
    return _FURNITURE[style.name]


def _partition(f: "_RoomFurnisher", rng) -> None:
    """A wall stub (0.1 m thick) from the middle of one of the room's long walls, 40-65 % across the
    room: an open-plan room's divider. Kept only where it misses the doors' keep-out zones and the
    doors stay joined; furniture keeps 0.2 m from it, so that it stays a wall on the map
    (``World.opaque``: occupied cells near a mapped footprint do not block the view)."""
    inner = f.room.rect.inner()
    along_cols = inner.w >= inner.h  # the long walls are the top and bottom ones: the stub runs along rows
    long_, short = (inner.w, inner.h) if along_cols else (inner.h, inner.w)
    at = int(round(long_ * float(rng.uniform(0.35, 0.65))))
    length = int(round(short * float(rng.uniform(0.50, 0.70))))
    from_far = bool(rng.integers(2))
    if along_cols:
        r0 = inner.r1 - length if from_far else inner.r0
        stub = Rect(r0, inner.c0 + at, r0 + length, inner.c0 + at + 2)
    else:
        c0 = inner.c1 - length if from_far else inner.c0
        stub = Rect(inner.r0 + at, c0, inner.r0 + at + 2, c0 + length)
    s = stub.slices(f.o)
    if f.keepout[s].any():
        return
    trial = f.free.copy()
    trial[s] = False
    if not f._reachable(trial, []):
        f._reachable(f.free, [])
        return
    f.free = trial
    f.keepout[stub.grow(4).slices(f.o)] = True
    f.room.partitions.append(stub)


def furnish(room: RoomPlan, options: HouseOptions, rng) -> tuple[list[Item], np.ndarray]:
    """The room's furniture, and the room-local mask of cells reachable from its doors."""
    style = options.spec
    data = style_furniture(style)
    f = _RoomFurnisher(room, options.robot_radius_m, rng, style)
    f._reachable(f.free, [])
    area = (room.rect.h - 2) * (room.rect.w - 2) * RES**2
    if style.partition_p and area >= style.partition_min_m2 and rng.random() < style.partition_p:
        _partition(f, rng)
    want = int(round(options.density * style.furniture_per_m2 * area))
    for ptype in style.anchors[room.type]:  # always: a bedroom has a bed; --density scales the rest
        f.place(ptype, data[ptype])
    pool = sorted(t for t, s in data.items() if s["rooms"].get(room.type, 0) > 0)
    weights = np.array([data[t]["rooms"][room.type] for t in pool], dtype=float)
    tries = 0
    while len(f.items) < want and tries < 3 * want + 6 and weights.sum() > 0:
        tries += 1
        k = int(rng.choice(len(pool), p=weights / weights.sum()))
        t = pool[k]
        if not data[t]["multiple"] and any(it.type == t for it in f.items):
            weights[k] = 0.0
            continue
        f.place(t, data[t])
    return f.items, f.main


# ---------------------------------------------------------------------------------------------
# 5. Targets


#: [m] the range in which a target counts as seen from a room's entrance: the shipped default
#: profile's sensor (d_min, d_max; tests/test_housegen.py checks they agree)
SEEN_RANGE_M = (0.8, 3.5)


def opaque_cells(grid: np.ndarray, items) -> np.ndarray:
    """(H, W) bool: what ``World.opaque`` counts opaque on the generator's grid: walls and unknown
    space, less the cells within 0.15 m of mapped furniture."""
    from .world import World, within_distance

    mask = np.zeros(grid.shape, dtype=bool)
    for it in items:
        mask[it.rect.slices()] = True
    return ((grid == 0) | (grid == 205)) & ~within_distance(mask, RES, World.FOOTPRINT_MARGIN_M + 1e-9)


def seen_from(opaque: np.ndarray, entrance: tuple[int, int], rect: Rect) -> np.ndarray:
    """(rect.h, rect.w) bool: the cells of ``rect`` the camera at the ``entrance`` cell sees,
    turning on the spot: within :data:`SEEN_RANGE_M` and in line of sight through ``opaque``. The
    rule of ``objsearch.simulation.target_visible_any``, on the generator's own grid."""
    er, ec = entrance
    H, W = opaque.shape
    seen = np.zeros((rect.h, rect.w), dtype=bool)
    for i in range(rect.r0, rect.r1):
        for j in range(rect.c0, rect.c1):
            d = math.hypot(i - er, j - ec) * RES
            if not SEEN_RANGE_M[0] - 1e-9 <= d <= SEEN_RANGE_M[1] + 1e-9:
                continue
            # visibility.reference_line_of_sight's walk, with the parent offsets memoised
            dr, dc, ok = *_parent(i - er, j - ec), True
            while (dr, dc) != (0, 0):
                r, c = er + dr, ec + dc
                if not (0 <= r < H and 0 <= c < W) or opaque[r, c]:
                    ok = False
                    break
                dr, dc = _parent(dr, dc)
            seen[i - rect.r0, j - rect.c0] = ok
    return seen


@lru_cache(maxsize=None)
def _parent(dr: int, dc: int) -> tuple[int, int]:
    from .visibility import parent_offset

    return tuple(int(v) for v in parent_offset(dr, dc))


def place_targets(house_rooms, items, reach_masks, options: HouseOptions, rng, grid=None) -> list[dict]:
    """``per_target`` placements of each target: on a receptacle or, for onFloor objects, the floor.
    With ``grid`` and a style's ``hidden_p``, that share of the placements on supports goes to
    support cells the room's entrance does not see (:func:`seen_from`)."""
    data = table()
    style = options.spec
    types = {r.id: r.type for r in house_rooms}
    seen_cache: dict = {}
    out = []
    for t in options.targets:
        obj = data["objects"][t]
        cands, w_rec, w_room = [], [], []
        for it in items:
            if it.cls in style.not_supports:
                continue
            counts = data["receptacles"].get(style.support_proxy.get(it.cls, it.cls), {})
            total = sum(counts.values())
            if total and counts.get(t, 0) > 0:
                cands.append(it)
                w_rec.append(counts[t] / total)
                w_room.append(style.target_weight(obj, types[it.room]))
        w = np.array(w_rec) * np.array(w_room, dtype=float)
        if not w.sum() > 0:  # no room of this house is one ProcTHOR puts the target in: supports only
            w = np.array(w_rec, dtype=float)
        seen = set()
        for _ in range(options.per_target):
            on_floor = obj["floor"] and (not w.sum() > 0 or rng.random() < FLOOR_P)
            if on_floor:
                rw = np.array([style.target_weight(obj, r.type) for r in house_rooms], dtype=float)
                rw = rw if rw.sum() > 0 else np.ones(len(house_rooms))
                room = house_rooms[int(rng.choice(len(house_rooms), p=rw / rw.sum()))]
                cells = np.argwhere(reach_masks[room.id])
                if not len(cells):
                    continue
                r, c = cells[int(rng.integers(len(cells)))] + np.array([room.rect.r0, room.rect.c0])
                p = {"target": t, "cell": (int(r), int(c)), "z": 0.0, "support": "floor"}
            elif w.sum() > 0:
                hidden = None
                if grid is not None and style.hidden_p and rng.random() < style.hidden_p:
                    hidden = [_hidden_cells(it, grid, items, house_rooms, seen_cache) for it in cands]
                    wh = w * np.array([len(h) > 0 for h in hidden], dtype=float)
                    hidden = hidden if wh.sum() > 0 else None
                if hidden is not None:
                    k = int(rng.choice(len(cands), p=wh / wh.sum()))
                    it = cands[k]
                    r, c = hidden[k][int(rng.integers(len(hidden[k])))]
                else:
                    it = cands[int(rng.choice(len(cands), p=w / w.sum()))]
                    rect = it.rect.grow(-1) if min(it.rect.h, it.rect.w) > 2 else it.rect
                    r = int(rng.integers(rect.r0, rect.r1))
                    c = int(rng.integers(rect.c0, rect.c1))
                p = {"target": t, "cell": (int(r), int(c)), "z": round(it.height_m, 2), "support": it.id}
            else:
                continue
            if p["cell"] not in seen:
                seen.add(p["cell"])
                out.append(p)
    return out


def _hidden_cells(it: Item, grid, items, rooms, cache) -> list[tuple[int, int]]:
    """The cells of ``it``'s top (inset as a placement's) that its room's entrance does not see."""
    if it.id not in cache:
        if "_opaque" not in cache:
            cache["_opaque"] = opaque_cells(grid, items)
        room = next(r for r in rooms if r.id == it.room)
        rect = it.rect.grow(-1) if min(it.rect.h, it.rect.w) > 2 else it.rect
        seen = seen_from(cache["_opaque"], room.entrance, rect)
        cache[it.id] = [(rect.r0 + int(a), rect.c0 + int(b)) for a, b in np.argwhere(~seen)]
    return cache[it.id]


# ---------------------------------------------------------------------------------------------
# The house


def generate_house(seed: int, index: int, options: HouseOptions = HouseOptions(), name: str | None = None) -> House:
    """House ``index`` of the series ``seed``: the same arguments give the same house, whatever the
    count asked for (each house draws from its own stream ``[seed, index]``)."""
    rng = np.random.default_rng([int(seed), int(index)])
    lo, hi = options.rooms
    n = int(rng.integers(lo, hi + 1))  # drawn once: retrying only the plan keeps the count uniform
    types = room_program(n, rng, options.spec)
    for _ in range(200):
        rooms = floor_plan(types, options.size, rng, options.spec)
        if rooms is None or not connect(rooms, rng):
            continue
        house = _build(rooms, options, rng, seed, index, name)
        if house is not None:
            return house
    raise InputError(f"house {index} of seed {seed}: no valid floor plan in 200 draws for rooms {lo}-{hi}, "
                     f"size {options.size:g} (try a larger --size)")


def _build(rooms, options, rng, seed, index, name) -> House | None:
    right = max(r.rect.c1 for r in rooms)
    bottom = max(r.rect.r1 for r in rooms)
    grid = np.full((bottom + 1 + PAD, right + 1 + PAD), 205, dtype=np.uint8)
    outline = Rect(PAD, PAD, bottom + 1, right + 1)
    grid[outline.slices()] = 0
    for r in rooms:
        grid[r.rect.inner().slices()] = 254
    for r in rooms:
        for opening, _, _ in r.doors:
            grid[opening.slices()] = 254
    items, reach = [], {}
    for r in rooms:
        its, main = furnish(r, options, rng)
        items += its
        reach[r.id] = main
    for it in items:
        grid[it.rect.slices()] = 0
    for r in rooms:
        for p in r.partitions:
            grid[p.slices()] = 0
    # the whole house: one passable component holds home and every room's entrance
    from scipy.ndimage import label

    passable = _passable(grid == 254, options.robot_radius_m)
    lab, _ = label(passable)
    living = next((r for r in rooms if r.type == "living room"), rooms[0])
    home = _home(living, reach[living.id])
    living.entrance = home
    ids = {int(lab[r.entrance]) for r in rooms}
    if 0 in ids or len(ids) != 1:
        return None
    placements = place_targets(rooms, items, reach, options, rng, grid)
    if not placements:
        return None
    return House(name or f"house_{index:03d}", grid, rooms, items, home, placements, options, int(seed), int(index))


def _home(room: RoomPlan, reach: np.ndarray) -> tuple[int, int]:
    """The reachable cell of the living room nearest its centre: where the robot waits."""
    cells = np.argwhere(reach)
    centre = np.array([room.rect.h / 2.0, room.rect.w / 2.0])
    k = int(np.argmin(((cells - centre) ** 2).sum(axis=1)))
    return int(cells[k, 0] + room.rect.r0), int(cells[k, 1] + room.rect.c0)


# ---------------------------------------------------------------------------------------------
# Writing: map_server PGM/YAML, world.yaml, targets.yaml


def world_doc(house: House) -> dict:
    opts = house.options.as_dict()
    return {
        "name": house.name,
        "description": f"objsearch world generate --seed {house.seed}, house {house.index}; "
                       + ", ".join(f"{k} {v}" for k, v in opts.items()),
        "provenance": "procedural (objsearch/housegen.py) from ProcTHOR's data (allenai/procthor, Apache-2.0), "
                      "see objsearch/data/PROVENANCE.md",
        "map": "map.yaml",
        "home": {"x": house.centre(house.home)[0], "y": house.centre(house.home)[1], "yaw": 0.0},
        "rooms": [{"id": r.id, "type": r.type, "polygon": house.polygon(r.rect), "entrance": house.centre(r.entrance)}
                  for r in house.rooms],
        "objects": [{"id": it.id, "class": it.cls, "confidence": 1.0, "source": it.type,
                     "height_m": [0.0, round(it.height_m, 2)], "footprint": house.polygon(it.rect)} for it in house.items],
    }


def targets_doc(house: House) -> dict:
    return {"placements": [{"target": p["target"], "x": house.centre(p["cell"])[0], "y": house.centre(p["cell"])[1],
                            "z": p["z"], "support": p["support"]} for p in house.placements]}


def occupancy(house: House):
    from .mapio import MapInfo, OccupancyMap

    data = np.full(house.grid.shape, -1, dtype=np.int8)
    data[house.grid == 254] = 0
    data[house.grid == 0] = 100
    info = MapInfo(house.grid.shape[1], house.grid.shape[0], RES, 0.0, 0.0)
    return OccupancyMap(info, data)


def write_house(house: House, folder, overwrite: bool = False) -> Path:
    """``folder``/map.pgm, map.yaml, world.yaml, targets.yaml; returns the world file's path."""
    import yaml

    from .fileio import atomic_text
    from .mapio import save_map

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    world = folder / "world.yaml"
    if not overwrite:
        for f in ("map.pgm", "map.yaml", "world.yaml", "targets.yaml"):
            if (folder / f).exists():
                from .errors import OutputExistsError

                raise OutputExistsError(f"{folder / f}: exists (use --overwrite to replace it)")
    save_map(occupancy(house), folder / "map.yaml", overwrite=True)
    header = "# objsearch world generated by objsearch/housegen.py from ProcTHOR's data; see docs/corpus.md\n"
    with atomic_text(world, overwrite=True) as fh:
        fh.write(header + yaml.safe_dump(world_doc(house), sort_keys=False, default_flow_style=None, width=120))
    with atomic_text(folder / "targets.yaml", overwrite=True) as fh:
        fh.write("# Ground-truth placements on ProcTHOR receptacles (the placement half of receptacles.json); see docs/corpus.md\n"
                 + yaml.safe_dump(targets_doc(house), sort_keys=False, default_flow_style=None, width=120))
    return world


def generate(out_dir, count: int, seed: int, options: HouseOptions = HouseOptions(), overwrite: bool = False,
             start: int = 0, progress=None) -> list[Path]:
    """Houses ``start`` … ``start + count - 1`` of series ``seed`` under ``out_dir``/house_NNN/."""
    options = options.validate()
    if not overwrite:  # up front: a refusal must not leave some houses written
        from .errors import OutputExistsError

        for i in range(start, start + count):
            for f in ("map.pgm", "map.yaml", "world.yaml", "targets.yaml"):
                if (Path(out_dir) / f"house_{i:03d}" / f).exists():
                    raise OutputExistsError(f"{Path(out_dir) / f'house_{i:03d}' / f}: exists (use --overwrite to replace it)")
    out = []
    for i in range(start, start + count):
        house = generate_house(seed, i, options)
        out.append(write_house(house, Path(out_dir) / house.name, overwrite=overwrite))
        if progress:
            progress(i, house)
    return out


def materialise(seed: int, index: int, options: HouseOptions, cache_dir) -> Path:
    """The world file of house ``index`` of ``seed`` under ``cache_dir`` (written once, then reused)."""
    tag = f"s{seed}_{'_'.join(str(v).replace(',', '.') for v in options.as_dict().values())}"
    folder = Path(cache_dir) / tag.replace("/", "_") / f"house_{index:03d}"
    world = folder / "world.yaml"
    if not world.is_file():
        write_house(generate_house(seed, index, options), folder, overwrite=True)
    return world


