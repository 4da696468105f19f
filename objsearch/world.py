"""Semantic worlds: a map_server map plus rooms and mapped objects (METHOD.md "Inputs").

A world file is YAML (docs/formats.md)::

    map: map.yaml                 # map_server YAML, relative to this file
    home: {x: 6.0, y: -4.9, yaw: 1.57}
    rooms:
      - {id: kitchen, type: kitchen, polygon: [[4.7, -5.55], [9.4, -5.55], ...], entrance: [5.2, -3.5]}
    objects:
      - {id: table_1, class: dining table, confidence: 0.9, footprint: [[x, y], ...]}
      - {id: tv_1, class: tv, box: {x: 1.0, y: 2.0, yaw: 0.0, length: 1.2, width: 0.4}}

Rooms and objects are rasterised at the map's resolution by the cell-centre rule: a cell belongs
to a polygon when its centre lies inside it.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from .errors import InputError, ObjsearchError
from .fileio import read_yaml_mapping
from .mapio import FREE, OccupancyMap, load_map, world_to_fractional_cell

WORLD_KEYS = {"map", "rooms", "objects", "home", "name", "description", "provenance"}
ROOM_KEYS = {"id", "type", "polygon", "entrance", "name"}
OBJECT_KEYS = {"id", "class", "confidence", "footprint", "box", "height_m", "source"}


@dataclass(frozen=True)
class Pose:
    """A planar pose in the map frame: metres and radians."""

    x: float
    y: float
    yaw: float = 0.0


@dataclass(frozen=True)
class Room:
    id: str
    type: str
    polygon: tuple[tuple[float, float], ...]  # [m], map frame
    entrance: tuple[float, float] | None = None  # [m]


@dataclass(frozen=True)
class MappedObject:
    """A mapped object o_s: class c_s, detector confidence p(o_s), footprint polygon g(o_s, P)."""

    id: str
    cls: str
    confidence: float
    footprint: tuple[tuple[float, float], ...]  # [m], map frame


@dataclass
class Footprint:
    """A rasterised polygon: a boolean mask over the window ``rows × cols`` of the map."""

    row0: int
    col0: int
    mask: np.ndarray

    @property
    def window(self) -> tuple[slice, slice]:
        h, w = self.mask.shape
        return slice(self.row0, self.row0 + h), slice(self.col0, self.col0 + w)

    @property
    def cells(self) -> int:
        return int(self.mask.sum())

    def within(self, window: tuple[slice, slice]) -> tuple[tuple[slice, slice], np.ndarray]:
        """The part of the footprint inside ``window``: (slices into an array over ``window``, mask)."""
        h, w = self.mask.shape
        rs, cs = window
        r0, r1 = max(self.row0, rs.start), min(self.row0 + h, rs.stop)
        c0, c1 = max(self.col0, cs.start), min(self.col0 + w, cs.stop)
        r1, c1 = max(r1, r0), max(c1, c0)
        mask = self.mask[r0 - self.row0 : r1 - self.row0, c0 - self.col0 : c1 - self.col0]
        return (slice(r0 - rs.start, r1 - rs.start), slice(c0 - cs.start, c1 - cs.start)), mask


@dataclass
class World:
    """The known part of a house: the map (truth about walls), its rooms and mapped objects."""

    map: OccupancyMap
    rooms: list[Room]
    objects: list[MappedObject]
    home: Pose | None = None
    path: Path | None = None
    warnings: list[str] = field(default_factory=list)

    def room(self, room_id: str) -> Room:
        for r in self.rooms:
            if r.id == room_id:
                return r
        known = ", ".join(r.id for r in self.rooms)
        raise InputError(f"{self.path}: rooms: no room with id {room_id!r} (known: {known})")

    def room_index(self, room_id: str) -> int:
        return self.rooms.index(self.room(room_id))

    @cached_property
    def room_footprints(self) -> list[Footprint]:
        return [rasterise_polygon(self.map.info, r.polygon) for r in self.rooms]

    @cached_property
    def object_footprints(self) -> list[Footprint]:
        return [rasterise_polygon(self.map.info, o.footprint) for o in self.objects]

    @cached_property
    def _object_boxes(self) -> np.ndarray:
        """(N, 4) int: first row, first column, end row, end column of each object's footprint window."""
        fps = self.object_footprints
        return np.array([[f.row0, f.col0, f.row0 + f.mask.shape[0], f.col0 + f.mask.shape[1]] for f in fps],
                        dtype=np.int64).reshape(len(fps), 4)

    def objects_in(self, window: tuple[slice, slice]) -> np.ndarray:
        """Indices (in world order) of the objects whose footprint has a cell in ``window``."""
        b = self._object_boxes
        rs, cs = window
        hit = ((b[:, 0] < rs.stop) & (b[:, 2] > rs.start) & (b[:, 1] < cs.stop) & (b[:, 3] > cs.start)
               & (b[:, 2] > b[:, 0]) & (b[:, 3] > b[:, 1]))
        return np.flatnonzero(hit)

    @cached_property
    def room_labels(self) -> np.ndarray:
        """(H, W) int16: index of the room each cell belongs to, -1 outside every room.

        Where polygons overlap the first room listed wins (``world check`` reports overlaps).
        """
        labels = np.full(self.map.data.shape, -1, dtype=np.int16)
        for k in range(len(self.rooms) - 1, -1, -1):
            fp = self.room_footprints[k]
            win = labels[fp.window]
            win[fp.mask] = k
        return labels

    @cached_property
    def object_mask(self) -> np.ndarray:
        """(H, W) bool: cells covered by any mapped object's footprint."""
        mask = np.zeros(self.map.data.shape, dtype=bool)
        for fp in self.object_footprints:
            mask[fp.window] |= fp.mask
        return mask

    def room_box(self, room_id: str | None, margin: int = 0) -> tuple[slice, slice]:
        """The rows and columns that hold room ``room_id`` (every room when None), grown by
        ``margin`` cells on each side and clipped to the map: the window a room's work is cut to,
        so that it costs what the room costs, not what the map does."""
        fps = self.room_footprints if room_id is None else [self.room_footprints[self.room_index(room_id)]]
        fps = [f for f in fps if f.cells] or fps
        H, W = self.map.data.shape
        r0 = max(min(f.row0 for f in fps) - margin, 0)
        c0 = max(min(f.col0 for f in fps) - margin, 0)
        r1 = min(max(f.row0 + f.mask.shape[0] for f in fps) + margin, H)
        c1 = min(max(f.col0 + f.mask.shape[1] for f in fps) + margin, W)
        return slice(r0, max(r1, r0)), slice(c0, max(c1, c0))

    def room_mask(self, room_id: str | None, window: tuple[slice, slice] | None = None) -> np.ndarray:
        """Cells of room ``room_id`` (all rooms when None), over ``window`` (the whole map when None)."""
        labels = self.room_labels if window is None else self.room_labels[window]
        if room_id is None:
            return labels >= 0
        return labels == self.room_index(room_id)

    def _free(self, window):
        return self.map.free if window is None else self.map.data[window] == FREE

    def searchable(self, room_id: str | None = None, window: tuple[slice, slice] | None = None) -> np.ndarray:
        """R(r): the room's cells where the target can be, i.e. free or under a mapped object.

        Walls and unknown space are excluded; object footprints stay in even where the map marks
        them occupied, since targets stand on furniture. (The paper's R(r) is "all pixels of the
        room"; walls can never be seen into, so counting them would make ρ unreachable.)
        ``window`` (from :meth:`room_box`): the same cells, cut to that window.
        """
        objects = self.object_mask if window is None else self.object_mask[window]
        return self.room_mask(room_id, window) & (self._free(window) | objects)

    def standable(self, room_id: str | None = None, window: tuple[slice, slice] | None = None) -> np.ndarray:
        """F(r), eq. (3): room cells that are free on the map and under no object footprint."""
        objects = self.object_mask if window is None else self.object_mask[window]
        return self.room_mask(room_id, window) & self._free(window) & ~objects

    #: occupied cells this close to a mapped footprint [m] are that object's outline in the SLAM
    #: map (scan noise, a mesh a few cm off), not a wall
    FOOTPRINT_MARGIN_M = 0.15

    @cached_property
    def opaque(self) -> np.ndarray:
        """Cells the camera cannot see through: walls and unknown space, except under and within
        :attr:`FOOTPRINT_MARGIN_M` of mapped objects. Mapped furniture does not block: the camera
        looks onto its top, where targets stand, and a table's lidar outline is mostly its legs."""
        near = within_distance(self.object_mask, self.map.info.resolution, self.FOOTPRINT_MARGIN_M + 1e-9)
        return (self.map.occupied | self.map.unknown) & ~near

    @cached_property
    def clearance_m(self) -> np.ndarray:
        """(H, W) float: distance [m] from each cell that is free and under no object to the nearest
        cell that is not (0 on those). :meth:`passable` does not need it (it dilates instead)."""
        from scipy.ndimage import distance_transform_edt

        return distance_transform_edt(self.map.free & ~self.object_mask) * self.map.info.resolution

    def passable(self, robot_radius_m: float) -> np.ndarray:
        """Cells the robot's centre can occupy: free, off objects, farther than its radius from both.

        Kept per radius and read-only: a search asks for it at every look, and the shortest-path
        graph built on it is recognised by identity (:func:`objsearch.paths.geodesic_distance`).
        """
        cache = self.__dict__.setdefault("_passable", {})
        key = float(robot_radius_m)
        if key not in cache:
            open_ = self.map.free & ~self.object_mask
            # clearance_m > r, without the distance transform: the cells no blocked cell lies within r of
            grid = open_ if robot_radius_m <= 0 else ~within_distance(~open_, self.map.info.resolution, robot_radius_m)
            grid.flags.writeable = False
            cache[key] = grid
        return cache[key]

    def passable_parts(self, robot_radius_m: float) -> tuple[np.ndarray, np.ndarray]:
        """The connected parts of :meth:`passable`'s grid: ``(labels, sizes)``, labels (H, W) int
        (0 off the grid, 8-connected as :func:`objsearch.paths.geodesic_distance` steps) and each
        label's cell count (``sizes[0] = 0``). Kept per radius."""
        cache = self.__dict__.setdefault("_parts", {})
        key = float(robot_radius_m)
        if key not in cache:
            from scipy import ndimage

            labels, _ = ndimage.label(self.passable(key), structure=np.ones((3, 3), dtype=bool))
            sizes = np.bincount(labels.ravel())
            sizes[0] = 0
            cache[key] = (labels, sizes)
        return cache[key]

    def reachable(self, robot_radius_m: float, start: tuple[float, float] | None = None) -> np.ndarray:
        """(H, W) bool, read-only: the passable cells a robot of radius ``robot_radius_m`` [m] can
        drive to from ``start`` (x, y) [m] (a start off the grid counts from the nearest cell on
        it); without a start, from home, else the largest part. A viewpoint elsewhere would be a goal
        no path reaches: the search draws its viewpoints from here only."""
        from .mapio import in_bounds, world_to_cell

        labels, sizes = self.passable_parts(robot_radius_m)
        if not sizes.any():
            return self.passable(robot_radius_m)
        if start is None and self.home is not None:
            start = (self.home.x, self.home.y)
        lab = 0
        if start is not None:
            r, c = world_to_cell(self.map.info, *start)
            if in_bounds(self.map.info, r, c):
                r, c = int(r), int(c)
                if not labels[r, c]:
                    from scipy.ndimage import distance_transform_edt

                    idx = distance_transform_edt(labels == 0, return_distances=False, return_indices=True)
                    r, c = int(idx[0][r, c]), int(idx[1][r, c])
                lab = int(labels[r, c])
        if not lab:
            lab = int(np.argmax(sizes))
        cache = self.__dict__.setdefault("_reachable", {})
        key = (float(robot_radius_m), lab)
        if key not in cache:
            grid = labels == lab
            grid.flags.writeable = False
            cache[key] = grid
        return cache[key]

    def standing_fault(self, row: int, col: int, robot_radius_m: float) -> str | None:
        """Why a robot of radius ``robot_radius_m`` [m] cannot stand on cell (row, col), as a phrase
        ("lies on a wall ..."); None when it can (:meth:`passable`). The one wording of world check,
        ``--start`` and the robot's pose checks."""
        if self.passable(robot_radius_m)[row, col]:
            return None
        if self.map.occupied[row, col]:
            return "lies on a wall or obstacle (an occupied cell of the map)"
        if self.map.unknown[row, col]:
            return "lies in unknown space (not mapped)"
        if self.object_mask[row, col]:
            ids = [self.objects[j].id for j in self.objects_in((slice(row, row + 1), slice(col, col + 1)))
                   if self.object_footprints[j].mask[row - self.object_footprints[j].row0,
                                                     col - self.object_footprints[j].col0]]
            return f"lies under mapped object {ids[0]!r}" if ids else "lies under a mapped object"
        return (f"is within {robot_radius_m:g} m of a wall, unknown space or furniture: a robot of radius "
                f"{robot_radius_m:g} m cannot stand there")

    def room_at(self, x: float, y: float) -> Room | None:
        from .mapio import in_bounds, world_to_cell

        r, c = world_to_cell(self.map.info, x, y)
        if not in_bounds(self.map.info, r, c):
            return None
        k = int(self.room_labels[r, c])
        return self.rooms[k] if k >= 0 else None

    def summary(self) -> dict:
        """Plain data for ``objsearch world show``: rooms with areas, objects with footprints."""
        cell_area = self.map.info.resolution**2
        rooms = []
        for k, r in enumerate(self.rooms):
            in_room = self.room_labels == k
            rooms.append(
                {
                    "id": r.id,
                    "type": r.type,
                    "area_m2": round(float(in_room.sum()) * cell_area, 4),
                    "free_area_m2": round(float((in_room & self.map.free).sum()) * cell_area, 4),
                    "standable_area_m2": round(float((in_room & self.map.free & ~self.object_mask).sum()) * cell_area, 4),
                    "entrance": list(r.entrance) if r.entrance else None,
                    "objects": sum(1 for o in self.objects if self.object_room(o) == r.id),
                }
            )
        objects = []
        for o, fp in zip(self.objects, self.object_footprints):
            objects.append(
                {
                    "id": o.id,
                    "class": o.cls,
                    "confidence": o.confidence,
                    "room": self.object_room(o),
                    "footprint_m2": round(fp.cells * cell_area, 4),
                    "footprint": [list(p) for p in o.footprint],
                }
            )
        return {
            "world": str(self.path) if self.path else None,
            "map": self.map.summary(),
            "home": vars(self.home) if self.home else None,
            "rooms": rooms,
            "objects": objects,
        }

    def object_room(self, obj: MappedObject) -> str | None:
        """The room holding most of the object's footprint cells (None when outside every room)."""
        # by identity: list.index compares every earlier object field by field (quadratic in objects)
        index = self.__dict__.setdefault("_object_index", {})
        if id(obj) not in index or self.objects[index[id(obj)]] is not obj:
            index.clear()
            index.update({id(o): i for i, o in enumerate(self.objects)})
        k = index.get(id(obj))
        fp = self.object_footprints[k if k is not None else self.objects.index(obj)]
        labels = self.room_labels[fp.window][fp.mask]
        labels = labels[labels >= 0]
        if labels.size == 0:
            return None
        return self.rooms[int(np.bincount(labels).argmax())].id


# ---------------------------------------------------------------------------------------------
# Geometry


def within_distance(mask: np.ndarray, resolution: float, limit_m: float) -> np.ndarray:
    """(H, W) bool: the cells within ``limit_m`` metres of a True cell of ``mask`` (cell centres,
    Euclidean): ``scipy.ndimage.distance_transform_edt(~mask) * resolution <= limit_m``.

    The transform's distances are square roots of integer squared offsets (correctly rounded by
    IEEE 754), so a cell on the rim, exactly ``limit_m`` away, is within on every machine. A mask
    without True cells gives no cell (scipy's transform, with no background, would measure from a
    phantom cell instead).
    """
    from scipy.ndimage import distance_transform_edt

    if not mask.any() or not limit_m >= 0:
        return np.zeros(mask.shape, dtype=bool)
    return distance_transform_edt(~mask) * resolution <= limit_m


def rasterise_polygon(info, polygon) -> Footprint:
    """Cells whose centres lie inside ``polygon`` (map-frame metres), as a windowed mask."""
    pts = np.asarray(polygon, dtype=float)
    rows, cols = world_to_fractional_cell(info, pts[:, 0], pts[:, 1])
    r0 = max(int(math.floor(rows.min())), 0)
    r1 = min(int(math.ceil(rows.max())), info.height - 1)
    c0 = max(int(math.floor(cols.min())), 0)
    c1 = min(int(math.ceil(cols.max())), info.width - 1)
    if r1 < r0 or c1 < c0:
        return Footprint(0, 0, np.zeros((0, 0), dtype=bool))
    rr, cc = np.mgrid[r0 : r1 + 1, c0 : c1 + 1]
    inside = points_in_polygon(cc.ravel().astype(float), rr.ravel().astype(float), cols, rows)
    return Footprint(r0, c0, inside.reshape(rr.shape))


def points_in_polygon(tx, ty, vx, vy) -> np.ndarray:
    """(N,) bool: which points (tx, ty) lie inside the closed polygon (vx, vy):
    ``matplotlib.path.Path.contains_points`` (imported here, so only worlds pay for it).

    On the edges: matplotlib's crossings test (a ray along +x, half-open in y) puts a point that
    lies exactly on an edge on one side or the other; which one follows from its float products,
    so it is defined for given coordinates but not promised by matplotlib's documentation. The
    world does not rely on it: a footprint is "the cells whose centres lie inside", and a centre on
    an edge may go either way (where rooms overlap or share an edge, :attr:`World.room_labels`
    gives a cell to the first room listed). Fewer than 3 vertices enclose nothing.
    """
    from matplotlib.path import Path as MplPath

    tx, ty = np.asarray(tx, dtype=float).ravel(), np.asarray(ty, dtype=float).ravel()
    vx, vy = np.asarray(vx, dtype=float).ravel(), np.asarray(vy, dtype=float).ravel()
    if len(vx) < 3 or tx.size == 0:
        return np.zeros(tx.shape, dtype=bool)
    return MplPath(np.column_stack([vx, vy])).contains_points(np.column_stack([tx, ty]))


def box_polygon(x: float, y: float, yaw: float, length: float, width: float):
    """Corners of an oriented box centred at (x, y), ``length`` along yaw, ``width`` across [m]."""
    c, s = math.cos(yaw), math.sin(yaw)
    hl, hw = length / 2.0, width / 2.0
    corners = [(hl, hw), (-hl, hw), (-hl, -hw), (hl, -hw)]
    return tuple((x + c * a - s * b, y + s * a + c * b) for a, b in corners)


def _orient(ax, ay, bx, by, cx, cy):
    v = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    return np.where(np.abs(v) < 1e-12, 0, np.sign(v))


def self_intersects(polygon) -> bool:
    """True when two non-adjacent edges of the closed polygon cross (touching does not count).

    A sweep along x: edges sorted by their left end, each tested only against the edges whose
    x-range overlaps its own, in vectorised chunks; n log n plus the overlapping pairs (the all-pairs
    test took minutes on a 20,000-vertex outline).
    """
    p = np.asarray(polygon, dtype=float)
    n = len(p)
    if n < 4:
        return False
    q = np.roll(p, -1, axis=0)
    xlo, xhi = np.minimum(p[:, 0], q[:, 0]), np.maximum(p[:, 0], q[:, 0])
    ylo, yhi = np.minimum(p[:, 1], q[:, 1]), np.maximum(p[:, 1], q[:, 1])
    order = np.argsort(xlo, kind="stable")
    xs = xlo[order]
    hi = np.searchsorted(xs, xhi[order], side="right")  # sorted positions k+1 .. hi-1 overlap edge k in x
    counts = np.maximum(hi - np.arange(n) - 1, 0)
    budget = 1 << 21
    k0 = 0
    while k0 < n:
        csum = np.cumsum(counts[k0:])
        k1 = k0 + max(1, int(np.searchsorted(csum, budget, side="right")))
        c = counts[k0:k1]
        total = int(c.sum())
        if total:
            ks = np.repeat(np.arange(k0, k1), c)
            offs = np.arange(total) - np.repeat(np.cumsum(c) - c, c)
            i, j = order[ks], order[ks + 1 + offs]
            keep = (ylo[i] <= yhi[j]) & (ylo[j] <= yhi[i]) & (j != (i + 1) % n) & (i != (j + 1) % n)
            i, j = i[keep], j[keep]
            if i.size:
                o1 = _orient(*p[i].T, *q[i].T, *p[j].T)
                o2 = _orient(*p[i].T, *q[i].T, *q[j].T)
                o3 = _orient(*p[j].T, *q[j].T, *p[i].T)
                o4 = _orient(*p[j].T, *q[j].T, *q[i].T)
                if ((o1 * o2 < 0) & (o3 * o4 < 0)).any():
                    return True
        k0 = k1
    return False


def polygon_area(polygon) -> float:
    pts = np.asarray(polygon, dtype=float)
    x, y = pts[:, 0], pts[:, 1]
    return 0.5 * float(abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


# ---------------------------------------------------------------------------------------------
# Parsing


class _Problems:
    """Collects every problem found, so ``world check`` can list them all."""

    def __init__(self, path):
        self.path = path
        self.errors: list[str] = []
        self.warnings: list[str] = []
        #: the field of each room and object that parsed (``rooms[k]`` of the file, not of the
        #: World: an entry that did not parse is left out of the World but keeps its number here)
        self.room_fields: list[str] = []
        self.object_fields: list[str] = []
        #: whether every room of the file parsed: checks that need them all (an object outside
        #: every room, free space in no room) would only repeat a bad room's error otherwise
        self.rooms_complete = True

    def has(self, fieldname) -> bool:
        """Whether an error names ``fieldname`` (or a field inside it) already: one line per fault."""
        head = f"{self.path}: {fieldname}"
        return any(e.startswith(head + ":") or e.startswith(head + ".") or e.startswith(head + "[")
                   for e in self.errors)

    def room(self, k) -> str:
        return self.room_fields[k] if k < len(self.room_fields) else f"rooms[{k}]"

    def object(self, i) -> str:
        return self.object_fields[i] if i < len(self.object_fields) else f"objects[{i}]"

    def error(self, fieldname, msg):
        self.errors.append(f"{self.path}: {fieldname}: {msg}")

    def warn(self, fieldname, msg):
        self.warnings.append(f"{self.path}: {fieldname}: {msg}")


#: coordinates and sizes beyond this [m] are typos (and overflow the cell arithmetic)
MAX_COORD_M = 1e6


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and abs(v) <= MAX_COORD_M


def _point(value, probs, fieldname):
    if (
        not isinstance(value, (list, tuple))
        or len(value) != 2
        or not all(_is_number(v) for v in value)
    ):
        probs.error(fieldname, f"expected [x, y] in metres (|x|, |y| <= {MAX_COORD_M:g}), got {value!r}"[:200])
        return None
    return (float(value[0]), float(value[1]))


def _polygon(value, probs, fieldname):
    if not isinstance(value, (list, tuple)) or len(value) < 3:
        probs.error(fieldname, "expected a list of at least 3 [x, y] points")
        return None
    pts = []
    for i, v in enumerate(value):
        # the first bad point only: a polygon of 20,000 bad points is one problem, not 20,000 lines
        pts.append(_point(v, probs, f"{fieldname}[{i}]"))
        if pts[-1] is None:
            bad = sum(1 for w in value[i + 1:] if not (isinstance(w, (list, tuple)) and len(w) == 2
                                                       and all(_is_number(c) for c in w)))
            if bad:
                probs.errors[-1] += f" (and {bad} more bad point(s) in {fieldname})"
            return None
    if self_intersects(pts):
        probs.error(fieldname, "polygon intersects itself")
        return None
    if polygon_area(pts) <= 0:
        probs.error(fieldname, "polygon has zero area")
        return None
    return tuple(pts)


def _inside_map(info, polygon, probs, fieldname):
    pts = np.asarray(polygon)
    rows, cols = world_to_fractional_cell(info, pts[:, 0], pts[:, 1])
    tol = 1e-6
    bad = (rows < -0.5 - tol) | (rows > info.height - 0.5 + tol) | (cols < -0.5 - tol) | (cols > info.width - 0.5 + tol)
    if bad.any():
        x, y = pts[np.argmax(bad)]
        x0, y0, x1, y1 = info.bounds
        probs.error(fieldname, f"point ({x:g}, {y:g}) lies outside the map [{x0:g}, {x1:g}] x [{y0:g}, {y1:g}]")


def _entries(doc, key, probs, allowed, required=False):
    """(index, field name, mapping) for each entry of the list ``doc[key]``; problems are recorded."""
    raw = doc.get(key)
    if raw is None:
        raw = []
    if not isinstance(raw, list) or (required and not raw):
        probs.error(key, "expected a non-empty list" if required else "expected a list")
        return
    for i, entry in enumerate(raw):
        f = f"{key}[{i}]"
        if not isinstance(entry, dict):
            probs.error(f, "expected a mapping")
            continue
        for k in sorted(set(entry) - allowed):
            probs.warn(f"{f}.{k}", "unknown key, ignored")
        yield i, f, entry


def is_map_yaml(doc) -> bool:
    """Whether a YAML mapping is a map_server map's (image, resolution, no world ``map`` key)."""
    return isinstance(doc, dict) and "image" in doc and "resolution" in doc and "map" not in doc


def _parse(path: Path, probs: _Problems):
    doc = read_yaml_mapping(path, "world file")
    if is_map_yaml(doc):
        # the most common mix-up: the map_server YAML given where the world that names it is wanted
        probs.error("map", "this is a map_server map YAML (image, resolution, origin), not a world file: give the "
                           "world YAML that names it (docs/formats.md, Worlds)")
        return None
    for k in sorted(set(doc) - WORLD_KEYS):
        probs.warn(k, "unknown key, ignored")
    if "map" not in doc or not isinstance(doc["map"], str) or not doc["map"].strip():
        probs.error("map", "missing (expected the path of a map_server YAML)")
        return None
    map_path = Path(doc["map"])
    if not map_path.is_absolute():
        map_path = path.parent / map_path
    try:
        omap = load_map(map_path)
    except ObjsearchError as exc:
        probs.error("map", str(exc))
        return None
    probs.warnings.extend(omap.warnings)

    rooms: list[Room] = []
    seen = set()
    for i, f, rr in _entries(doc, "rooms", probs, ROOM_KEYS, required=True):
        rid = rr.get("id")
        if not isinstance(rid, (str, int)) or isinstance(rid, bool) or str(rid) == "":
            probs.error(f"{f}.id", "missing")
            continue
        rid = str(rid)
        if rid in seen:
            probs.error(f"{f}.id", f"duplicate room id {rid!r}")
        seen.add(rid)
        rtype = rr.get("type")
        if not isinstance(rtype, str) or not rtype.strip():
            probs.error(f"{f}.type", "missing (e.g. kitchen, bedroom)")
            continue
        poly = _polygon(rr.get("polygon"), probs, f"{f}.polygon")
        if poly is None:
            continue
        _inside_map(omap.info, poly, probs, f"{f}.polygon")
        entrance = None
        if rr.get("entrance") is not None:
            entrance = _point(rr["entrance"], probs, f"{f}.entrance")
        rooms.append(Room(rid, rtype.strip().lower(), poly, entrance))
        probs.room_fields.append(f)

    probs.rooms_complete = isinstance(doc.get("rooms"), list) and len(rooms) == len(doc["rooms"])
    objects: list[MappedObject] = []
    seen = set()
    for i, f, ro in _entries(doc, "objects", probs, OBJECT_KEYS):
        oid = ro.get("id", f"object_{i}")
        if not isinstance(oid, (str, int)) or isinstance(oid, bool) or str(oid).strip() == "":
            probs.error(f"{f}.id", f"expected a name, got {oid!r}")
            continue
        oid = str(oid)
        if oid in seen:
            probs.error(f"{f}.id", f"duplicate object id {oid!r}")
        seen.add(oid)
        cls = ro.get("class")
        if not isinstance(cls, str) or not cls.strip():
            probs.error(f"{f}.class", "missing")
            continue
        conf = ro.get("confidence", 1.0)
        if isinstance(conf, bool) or not isinstance(conf, (int, float)) or not (0.0 <= conf <= 1.0):
            probs.error(f"{f}.confidence", f"expected a probability in [0, 1], got {conf!r}")
            continue
        if "footprint" in ro and "box" in ro:
            probs.error(f, "give either footprint or box, not both")
            continue
        if "box" in ro:
            b = ro["box"]
            keys = ("x", "y", "length", "width")
            if not isinstance(b, dict) or not all(_is_number(b.get(k)) for k in keys) \
                    or not _is_number(b.get("yaw", 0.0)):
                probs.error(f"{f}.box", "expected {x, y, yaw, length, width}: finite numbers in metres and radians")
                continue
            for k in sorted(set(b) - {"x", "y", "yaw", "length", "width"}):
                probs.warn(f"{f}.box.{k}", "unknown key, ignored")
            if b["length"] <= 0 or b["width"] <= 0:
                probs.error(f"{f}.box", "length and width must be positive")
                continue
            poly = box_polygon(b["x"], b["y"], float(b.get("yaw", 0.0)), b["length"], b["width"])
        else:
            poly = _polygon(ro.get("footprint"), probs, f"{f}.footprint")
            if poly is None:
                continue
        _inside_map(omap.info, poly, probs, f"{f}.footprint")
        objects.append(MappedObject(oid, cls.strip().lower(), float(conf), poly))
        probs.object_fields.append(f)

    home = None
    if doc.get("home") is not None:
        h = doc["home"]
        if isinstance(h, dict) and all(_is_number(h.get(k)) for k in ("x", "y")) and _is_number(h.get("yaw", 0.0)):
            home = Pose(float(h["x"]), float(h["y"]), float(h.get("yaw", 0.0)))
        else:
            probs.error("home", f"expected {{x, y, yaw}}: finite numbers in metres and radians, got {h!r}"[:200])
    return World(omap, rooms, objects, home, path)


def _semantic_checks(world: World, probs: _Problems) -> None:
    """Problems that need the rasters: overlapping rooms, empty rooms, stray objects. Fields are
    named as in the file (:meth:`_Problems.room`), so it runs on whatever part of a file parsed."""
    # each overlap once, on the later room of the pair (the earlier one owns the shared cells)
    counts = np.zeros(world.map.data.shape, dtype=np.int16)
    for k, (room, fp) in enumerate(zip(world.rooms, world.room_footprints)):
        f = probs.room(k)
        if fp.cells == 0:
            probs.error(f"{f}.polygon", f"room {room.id!r} covers no cell of the map")
            continue
        shared = int((counts[fp.window][fp.mask] > 0).sum())
        if shared:
            others = []
            for j, other in enumerate(world.room_footprints[:k]):
                if other.cells:
                    (a, b), m = other.within(fp.window)
                    if (fp.mask[a, b] & m).any():
                        others.append(world.rooms[j].id)
            probs.error(f"{f}.polygon", f"room {room.id!r} overlaps {', '.join(sorted(set(others)))} on {shared} cells")
        counts[fp.window] += fp.mask
        # by index, not id (a duplicate id is an error of its own), over the room's box: linear in cells
        win = fp.window
        if not ((world.room_labels[win] == k) & (world.map.data[win] == FREE) & ~world.object_mask[win]).any():
            probs.error(f, f"room {room.id!r} has no free cell a robot can stand on")
        if room.entrance is not None:
            r = world.room_at(*room.entrance)
            if r is None or r is not room:
                probs.error(f"{f}.entrance", f"entrance {room.entrance} is not inside room {room.id!r}")
    if world.home is not None:
        from .mapio import in_bounds, world_to_cell

        r, c = world_to_cell(world.map.info, world.home.x, world.home.y)
        if not in_bounds(world.map.info, r, c):
            x0, y0, x1, y1 = world.map.info.bounds
            probs.error("home", f"({world.home.x:g}, {world.home.y:g}) lies outside the map "
                                f"[{x0:g}, {x1:g}] x [{y0:g}, {y1:g}]")
        elif not world.map.free[r, c] or world.object_mask[r, c]:
            probs.error("home", f"({world.home.x:g}, {world.home.y:g}) is not a free cell (a wall, unknown space or "
                                "under a mapped object): the robot cannot start there")
    for i, (o, fp) in enumerate(zip(world.objects, world.object_footprints)):
        if fp.cells == 0:
            probs.error(f"{probs.object(i)}.footprint", f"object {o.id!r} covers no cell of the map")
        elif world.object_room(o) is None and probs.rooms_complete:
            probs.error(f"{probs.object(i)}.footprint", f"object {o.id!r} lies outside every room")


def default_robot_radius_m() -> float:
    """The robot radius [m] of the shipped ``default`` profile (what ``search`` uses)."""
    from .profile import load_profile

    return float(load_profile("default").config.robot_radius_m)


def _at(info, x, y) -> str:
    return f"({x:.2f}, {y:.2f})"


def _robot_checks(world: World, probs: _Problems, radius_m: float) -> None:
    """What ``search``, ``simulate`` and ``serve-robot`` refuse or misuse for a robot of radius
    ``radius_m`` [m]: a room with no cell the robot fits on (the search refuses it), without an
    entrance in a world without a home (the default start is then the first room's entrance; with
    a home, a warning: ``--start entrance`` refuses it) or out of the robot's reach; a start pose (home,
    each room's entrance) on a wall, in unknown space, under furniture, too close to them for the
    robot or cut off from the rest.

    Reachability: the connected parts (8-connected, as :func:`objsearch.paths.geodesic_distance`
    steps) of :meth:`World.passable`'s grid; the part the search drives in is the one most rooms
    have most of their passable cells in (home's on a tie, then the largest). Each fault is one
    line: a field already in error is not reported again, nor a too-narrow room's entrance."""
    from scipy import ndimage

    from .mapio import cell_to_world, in_bounds, world_to_cell

    info = world.map.info
    res = info.resolution
    passable = world.passable(radius_m)
    comps, sizes = world.passable_parts(radius_m)
    robot = f"a robot of radius {radius_m:g} m"

    # rooms: the robot must fit somewhere in each; each votes for the part it mostly lies in
    fits, votes, narrow = {}, {}, set()
    clearance = None
    for k, (room, fp) in enumerate(zip(world.rooms, world.room_footprints)):
        f = probs.room(k)
        if fp.cells == 0 or any(e.startswith(f"{probs.path}: {f}: ") for e in probs.errors):
            continue  # no cell, or no free cell: said already
        in_room = world.room_labels[fp.window] == k
        fit = in_room & passable[fp.window]
        if not fit.any():
            if clearance is None:
                clearance = world.clearance_m
            widest = float(clearance[fp.window][in_room].max(initial=0.0))
            narrow.add(k)
            probs.error(f, f"room {room.id!r} is too narrow for the robot: no cell of it is more than {radius_m:g} m "
                           f"from walls, unknown space and furniture (the most it has is {widest:.2f} m): the search "
                           "refuses it")
            continue
        fits[k] = fit
        lab = int(np.bincount(comps[fp.window][fit]).argmax())
        votes[lab] = votes.get(lab, 0) + 1

    nearest = {}

    def nearest_passable(r, c):
        if "idx" not in nearest:
            nearest["idx"] = ndimage.distance_transform_edt(~passable, return_distances=False, return_indices=True) \
                if passable.any() else None
        if nearest["idx"] is None:
            return ""
        x, y = cell_to_world(info, nearest["idx"][0][r, c], nearest["idx"][1][r, c])
        return f"; the nearest cell it fits on is {_at(info, float(x), float(y))}"

    # the poses a search starts from: (field, what, x, y)
    poses = []
    if world.home is not None and not probs.has("home"):
        poses.append(("home", "home", world.home.x, world.home.y))
    for k, room in enumerate(world.rooms):
        f = probs.room(k)
        if k in narrow or probs.has(f"{f}.entrance"):
            continue
        if room.entrance is None and world.home is None:
            probs.error(f"{f}.entrance", f"room {room.id!r} has no entrance, and the world no home: search and "
                                         "simulate start at the entrance of the first room searched")
        elif room.entrance is None:
            probs.warn(f"{f}.entrance", f"room {room.id!r} has no entrance: `--start entrance`, `--protocol room` "
                                        "and benchmark's entrance starts refuse the world when they start in it")
        else:
            poses.append((f"{f}.entrance", f"the entrance of {room.id!r}", *room.entrance))
    comp_of = {}
    for fieldname, what, x, y in poses:
        r, c = world_to_cell(info, x, y)
        if not in_bounds(info, r, c):
            x0, y0, x1, y1 = info.bounds
            probs.error(fieldname, f"{_at(info, x, y)} lies outside the map [{x0:g}, {x1:g}] x [{y0:g}, {y1:g}]")
            continue
        r, c = int(r), int(c)
        why = world.standing_fault(r, c, radius_m)
        if why is None:
            comp_of[fieldname] = int(comps[r, c])
            continue
        if world.map.free[r, c] and not world.object_mask[r, c]:  # only the radius: say where it fits
            why += nearest_passable(r, c)
        probs.error(fieldname, f"{_at(info, x, y)} {why}: "
                               + ("the robot cannot start there" if fieldname == "home" else "a search cannot start there"))

    home_lab = comp_of.get("home")
    if votes:
        ref = max(votes, key=lambda lab: (votes[lab], lab == home_lab, sizes[lab]))
    else:
        ref = home_lab
    if ref is None:
        return
    where = "home" if home_lab == ref else "the other rooms"
    cut_off = set()
    for fieldname, what, x, y in poses:
        if fieldname in comp_of and comp_of[fieldname] != ref:
            cut_off.add(fieldname)
            probs.error(fieldname, f"{_at(info, x, y)}: {what} cannot be reached from {where} by {robot} "
                                   "(no path between them keeps the radius)")
    for k, fit in fits.items():
        f, room, win = probs.room(k), world.rooms[k], world.room_footprints[k].window
        if f"{f}.entrance" in cut_off:
            continue  # the same fault
        n_fit = int(fit.sum())
        lost = n_fit - int((fit & (comps[win] == ref)).sum())
        if lost == n_fit:
            probs.error(f, f"room {room.id!r} cannot be reached from {where} by {robot}: a target there is never found")
        elif lost:
            probs.warn(f, f"{100 * lost / n_fit:.1f}% of the cells of room {room.id!r} the robot fits on "
                          f"({lost * res * res:.2f} m²) cannot be reached from {where} by {robot}: "
                          "the search may plan a look from there")


def _coverage_checks(world: World, probs: _Problems) -> None:
    """What the search tolerates but misuses: free space in no room (no target is ever looked for
    there; parts narrower than 2 :attr:`World.FOOTPRINT_MARGIN_M` are not counted) and furniture
    reaching beyond its room by more than :attr:`World.FOOTPRINT_MARGIN_M` (across a wall: eq. (2)
    puts its prior on the far side)."""
    from scipy import ndimage

    from .mapio import cell_to_world

    info = world.map.info
    res = info.resolution
    free = world.map.free
    stray = free & (world.room_labels < 0)
    n_free = int(free.sum())
    if stray.any() and world.rooms:
        # slivers (no disc wider than 2 FOOTPRINT_MARGIN_M fits: a polygon stopping a cell or two
        # short of a wall) are the rasterisation's, not floor left out
        parts, n = ndimage.label(stray, structure=np.ones((3, 3), dtype=bool))
        inner = ndimage.distance_transform_edt(stray) * res
        wide = np.asarray(ndimage.maximum(inner, parts, np.arange(1, n + 1)), dtype=float) > World.FOOTPRINT_MARGIN_M
        sizes = np.bincount(parts.ravel(), minlength=n + 1)[1:] * wide
        n_stray = int(sizes.sum())
        if n_stray:
            big = int(sizes.argmax()) + 1
            rows, cols = np.nonzero(parts == big)
            # the part's cell nearest its centroid: a point inside it, even when it is not convex
            j = int(np.argmin((rows - rows.mean()) ** 2 + (cols - cols.mean()) ** 2))
            x, y = cell_to_world(info, rows[j], cols[j])
            xs, ys = cell_to_world(info, np.array([rows.min(), rows.max()]), np.array([cols.min(), cols.max()]))
            h = res / 2
            box = f"[{min(xs) - h:.2f}, {max(xs) + h:.2f}] x [{min(ys) - h:.2f}, {max(ys) + h:.2f}]"
            probs.warn("rooms", f"{100 * n_stray / n_free:.1f}% of the free space ({n_stray * res * res:.2f} m², "
                                f"{n_stray} cells) lies in no room: no target is looked for there; the largest part "
                                f"({int(sizes[big - 1]) * res * res:.2f} m², {int(wide.sum())} part(s) in all) is "
                                f"around ({float(x):.2f}, {float(y):.2f}), within {box}")
    margin = int(math.ceil(World.FOOTPRINT_MARGIN_M / res)) + 1
    H, W = world.map.data.shape
    index = {r.id: k for k, r in enumerate(world.rooms)}
    for i, (o, fp) in enumerate(zip(world.objects, world.object_footprints)):
        f = f"{probs.object(i)}.footprint"
        if fp.cells == 0 or probs.has(f):
            continue
        rid = world.object_room(o)
        if rid is None:
            continue
        k = index[rid]
        h, w = fp.mask.shape
        r0, c0 = max(fp.row0 - margin, 0), max(fp.col0 - margin, 0)
        r1, c1 = min(fp.row0 + h + margin, H), min(fp.col0 + w + margin, W)
        win = (slice(r0, r1), slice(c0, c1))
        near = within_distance(world.room_labels[win] == k, res, World.FOOTPRINT_MARGIN_M + 1e-9)
        mine = np.zeros(near.shape, dtype=bool)
        mine[fp.row0 - r0 : fp.row0 - r0 + h, fp.col0 - c0 : fp.col0 - c0 + w] = fp.mask
        out = mine & ~near
        n_out = int(out.sum())
        if not n_out:
            continue
        labels = world.room_labels[win][out]
        labels = labels[labels >= 0]
        into = f"room {world.rooms[int(np.bincount(labels).argmax())].id!r}" if labels.size else "no room"
        walls = int((mine & world.map.occupied[win]).sum())
        probs.warn(f, f"object {o.id!r} reaches {n_out * res * res:.2f} m² ({100 * n_out / fp.cells:.0f}% of it) "
                      f"more than {World.FOOTPRINT_MARGIN_M:g} m beyond its room {rid!r}, into {into}"
                      + (f", over {walls} occupied cell(s): it crosses a wall" if walls else "")
                      + ": eq. (2) puts its prior there")


def _vocabulary_checks(world: World, probs: _Problems, vocabulary) -> None:
    """Room types and object classes through the vocabulary. The priors are looked up by the name
    as written: a misspelt name (one the vocabulary does not know, close to one it does) or a
    name written other than the vocabulary's (an alias, ``living_room``) silently gets a fallback
    prior, so both are errors; a name far from every known one is a warning (eq. (1) and (2)
    have documented fallbacks for it); ``unknown`` (``world init``'s unlabelled room) is left to
    the notes of ``world check`` on the priors, as the annotation page shows no notes."""
    def one(fieldname, kind, name):
        canon = vocabulary.map(name)
        if canon is None:
            probs.warn(fieldname, f"{kind} {name!r} is a name the vocabulary {vocabulary.path} ignores")
        elif canon in vocabulary.canonical:
            if canon != name:
                probs.error(fieldname, f"{kind} {name!r}: write {canon!r}, the vocabulary's name for it (the priors "
                                       "are looked up by the name as written)")
        elif kind == "room type" and name == "unknown":
            pass  # `world init`'s unlabelled room: it says so, and `world check` notes the fallback
        else:
            close = vocabulary.suggest(name)
            if close:
                probs.error(fieldname, f"unknown {kind} {name!r}: did you mean {close[0]!r}?")
            else:
                probs.warn(fieldname, f"{kind} {name!r} is not in the vocabulary {vocabulary.path}: the priors "
                                      "fall back for it (`objsearch world check` notes how)")

    for k, room in enumerate(world.rooms):
        one(f"{probs.room(k)}.type", "room type", room.type)
    for i, o in enumerate(world.objects):
        one(f"{probs.object(i)}.class", "object class", o.cls)


def check_world(path: str | os.PathLike, robot_radius_m: float | None = None,
                vocabulary=None) -> tuple[list[str], list[str]]:
    """Validate a world file; returns ``(errors, warnings)``, each a list of one-line messages
    ``FILE: field: message``, every problem found in one pass (docs/formats.md, "Checks").

    An error is what ``search``, ``simulate`` or ``serve-robot`` refuse, or would silently misuse;
    a warning what they tolerate. ``robot_radius_m`` [m]: the robot's (default: the shipped
    ``default`` profile's); ``vocabulary``: a :class:`~objsearch.vocabulary.Vocabulary` (default:
    the shipped one).
    """
    path = Path(path)
    probs = _Problems(path)
    try:
        world = _parse(path, probs)
    except ObjsearchError as exc:
        return [str(exc)], probs.warnings
    if world is not None:
        # on whatever parsed: one run lists every fault it can find
        _semantic_checks(world, probs)
        if world.rooms:
            _robot_checks(world, probs, default_robot_radius_m() if robot_radius_m is None else robot_radius_m)
            if probs.rooms_complete:
                _coverage_checks(world, probs)
        if vocabulary is None:
            from .vocabulary import load_vocabulary

            vocabulary = load_vocabulary()
        _vocabulary_checks(world, probs, vocabulary)
    return probs.errors, probs.warnings


def load_world(path: str | os.PathLike, check: bool = True) -> World:
    """Load and validate a world file; the first problem found raises :class:`InputError`."""
    path = Path(path)
    probs = _Problems(path)
    world = _parse(path, probs)
    if not probs.errors and check:
        _semantic_checks(world, probs)
    if probs.errors:
        extra = f" (and {len(probs.errors) - 1} more: run `objsearch world check`)" if len(probs.errors) > 1 else ""
        raise InputError(probs.errors[0] + extra)
    world.warnings = probs.warnings
    return world



def check_placements(world: World, placements, source, targets=None) -> None:
    """Ground-truth placements checked against the world they are for: each at finite coordinates
    on the map, on a cell where a target can be (inside a room, free or under a mapped object: not
    in a wall, not in unknown space), and, given ``targets`` (the classes the priors know), of a known
    class. One InputError naming ``source`` and the placement; nothing is dropped silently."""
    from .mapio import in_bounds, world_to_cell

    info = world.map.info
    searchable = None
    for i, pl in enumerate(placements):
        where = f"{source}: placements[{i}] ({pl.target})"
        if not (math.isfinite(pl.x) and math.isfinite(pl.y)):
            raise InputError(f"{where}: x, y: expected finite numbers, got {pl.x!r}, {pl.y!r}")
        r, c = world_to_cell(info, pl.x, pl.y)
        if not in_bounds(info, r, c):
            x0, y0, x1, y1 = info.bounds
            raise InputError(f"{where}: ({pl.x:g}, {pl.y:g}) lies outside the map [{x0:g}, {x1:g}] x [{y0:g}, {y1:g}]")
        if searchable is None:
            searchable = world.searchable()
        if not searchable[int(r), int(c)]:
            why = "outside every room" if world.room_at(pl.x, pl.y) is None else "in a wall or unknown space"
            raise InputError(f"{where}: ({pl.x:g}, {pl.y:g}) is {why} of {world.path}: no target can be there")
        if targets is not None and pl.target not in targets:
            raise InputError(f"{where}: target: {pl.target!r} is not a class the priors know")
