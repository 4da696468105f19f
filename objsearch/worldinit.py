"""A first world from a SLAM map: rooms segmented (or read from a painted rooms.png), polygons,
doors, entrances, a home pose, room types and furniture from a small labels file.

``objsearch world init MAP.yaml -o DIR [--labels LABELS.yaml] [--rooms rooms.png]`` is a thin
wrapper over :func:`init_world` and :func:`write_world_init`. docs/world-init.md has the steps.

LABELS.yaml (metres, map frame; yaw in degrees, ``length`` along yaw)::

    rooms:   [{type: kitchen, at: [x, y]}, ...]
    objects: [{class: table, at: [x, y], size: [length, width], yaw: 30}, ...]
    home:    {at: [x, y], yaw: 90}       # optional: where the robot docks (else one is chosen)
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import InputError, MissingFileError, field_error
from .fileio import atomic_path, atomic_text, read_yaml_mapping
from .mapio import MapInfo, OccupancyMap, cell_to_world, in_bounds, load_map, world_to_cell

#: the least share of a room's cells its polygon must give back (rasterised by the world's rule)
MIN_IOU = 0.95


@dataclass(frozen=True)
class RoomLabel:
    type: str
    x: float  # [m]
    y: float  # [m]


@dataclass(frozen=True)
class ObjectLabel:
    cls: str
    x: float  # [m], centre
    y: float  # [m]
    length: float  # [m], along yaw
    width: float  # [m]
    yaw_deg: float = 0.0  # [deg]


@dataclass(frozen=True)
class HomeLabel:
    x: float  # [m]
    y: float  # [m]
    yaw_deg: float = 0.0  # [deg]


@dataclass(frozen=True)
class Labels:
    rooms: tuple[RoomLabel, ...] = ()
    objects: tuple[ObjectLabel, ...] = ()
    home: HomeLabel | None = None


@dataclass
class InitResult:
    """What ``world init`` makes: the world document (plain data, ready for YAML), the room label
    image (0 = no room, k = the k-th room of ``doc['rooms']``), each room's polygon IoU, notices."""

    doc: dict
    labels: np.ndarray
    iou: list[float]
    doors: list
    notices: list[str] = field(default_factory=list)


# ---------------------------------------------------------------------------------------------
# Inputs


def _number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and abs(v) <= 1e6


def _xy(entry, path, where):
    at = entry.get("at")
    if not (isinstance(at, (list, tuple)) and len(at) == 2 and all(_number(v) for v in at)):
        raise field_error(path, f"{where}.at", f"expected [x, y] in metres, got {at!r}"[:200])
    return float(at[0]), float(at[1])


def read_labels(path: str | os.PathLike) -> Labels:
    """Parse LABELS.yaml; a malformed entry raises :class:`InputError` naming the file and field."""
    path = Path(path)
    if not path.is_file():
        raise MissingFileError(f"{path}: labels file not found")
    doc = read_yaml_mapping(path, "labels file")
    extra = sorted(set(doc) - {"rooms", "objects", "home"})
    if extra:
        raise field_error(path, extra[0], "unknown key (expected rooms, objects and home)")
    rooms, objects = [], []
    raw = doc.get("rooms") or []
    if not isinstance(raw, list):
        raise field_error(path, "rooms", "expected a list of {type, at: [x, y]}")
    for i, r in enumerate(raw):
        where = f"rooms[{i}]"
        if not isinstance(r, dict):
            raise field_error(path, where, "expected a mapping {type, at: [x, y]}")
        t = r.get("type")
        if not isinstance(t, str) or not t.strip():
            raise field_error(path, f"{where}.type", f"expected a room type such as kitchen, got {t!r}")
        rooms.append(RoomLabel(t.strip().lower(), *_xy(r, path, where)))
    raw = doc.get("objects") or []
    if not isinstance(raw, list):
        raise field_error(path, "objects", "expected a list of {class, at, size, yaw}")
    for i, o in enumerate(raw):
        where = f"objects[{i}]"
        if not isinstance(o, dict):
            raise field_error(path, where, "expected a mapping {class, at, size, yaw}")
        c = o.get("class")
        if not isinstance(c, str) or not c.strip():
            raise field_error(path, f"{where}.class", f"expected an object class such as table, got {c!r}")
        x, y = _xy(o, path, where)
        size = o.get("size")
        if not (isinstance(size, (list, tuple)) and len(size) == 2 and all(_number(v) and v > 0 for v in size)):
            raise field_error(path, f"{where}.size", f"expected [length, width] in metres, both positive, got {size!r}"[:200])
        yaw = o.get("yaw", 0.0)
        if not _number(yaw):
            raise field_error(path, f"{where}.yaw", f"expected degrees, got {yaw!r}")
        objects.append(ObjectLabel(c.strip().lower(), x, y, float(size[0]), float(size[1]), float(yaw)))
    home = None
    if doc.get("home") is not None:
        h = doc["home"]
        if not isinstance(h, dict):
            raise field_error(path, "home", "expected a mapping {at: [x, y], yaw: degrees}")
        extra = sorted(set(h) - {"at", "yaw"})
        if extra:
            raise field_error(path, f"home.{extra[0]}", "unknown key (expected at and yaw)")
        yaw = h.get("yaw", 0.0)
        if not _number(yaw):
            raise field_error(path, "home.yaw", f"expected degrees, got {yaw!r}")
        home = HomeLabel(*_xy(h, path, "home"), float(yaw))
    return Labels(tuple(rooms), tuple(objects), home)


def read_rooms_image(path: str | os.PathLike, shape: tuple[int, int]) -> np.ndarray:
    """Room labels from a grey image of the map's size: each grey value other than 0 one room,
    numbered by first appearance in raster order. Colour images are averaged to grey."""
    import cv2

    path = Path(path)
    if not path.is_file():
        raise MissingFileError(f"{path}: rooms image not found")
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise InputError(f"{path}: cannot decode image (expected a PNG written by `objsearch world init`)")
    if img.ndim == 3:
        # a paint program may save RGB(A): equal channels when the user painted in grey
        img = img[:, :, :3].astype(np.int64).sum(axis=2) // 3
    if img.shape != tuple(shape):
        raise InputError(f"{path}: size {img.shape[1]} x {img.shape[0]} differs from the map's "
                         f"{shape[1]} x {shape[0]} cells")
    from .segmentation import _relabel

    return _relabel(img.astype(np.int64)).astype(np.int32)


def rooms_image(labels: np.ndarray) -> np.ndarray:
    """The grey image of ``labels``: room k (1..N) gets ``round(k * 255 / N)``, spread so that rooms
    are told apart by eye; 0 stays 0. uint8 up to 255 rooms, uint16 beyond."""
    n = int(labels.max())
    if n == 0:
        return np.zeros(labels.shape, np.uint8)
    if n <= 255:
        lut = np.rint(np.arange(n + 1) * (255.0 / n)).astype(np.uint8)
    else:
        lut = np.rint(np.arange(n + 1) * (65535.0 / n)).astype(np.uint16)
    return lut[labels]


# ---------------------------------------------------------------------------------------------
# Geometry


def fill_holes(labels: np.ndarray) -> np.ndarray:
    """Each room's holes (furniture, pillars: unlabelled cells it encloses) given to that room."""
    import cv2

    out = labels.copy()
    for k in range(1, int(labels.max()) + 1):
        mask = (labels == k).astype(np.uint8)
        if not mask.any():
            continue
        filled = mask.copy()
        contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        cv2.drawContours(filled, contours, -1, 1, thickness=cv2.FILLED)
        out[(filled > 0) & (out == 0)] = k
    return out


def mask_polygon(mask: np.ndarray, info: MapInfo, epsilon_cells: float = 0.5) -> list[tuple[float, float]]:
    """A simple polygon [m] round the largest 4-connected piece of ``mask`` (image order).

    The outline is traced on the mask doubled in size, so that its vertices lie a quarter cell
    outside the boundary cells' centres: by the world's cell-centre rule the polygon holds the
    boundary cells and none of the cells beyond. ``cv2.approxPolyDP`` then drops vertices that
    deviate less than ``epsilon_cells``.
    """
    import cv2

    from .world import self_intersects

    mask = _cut_holes(mask)
    big = np.kron(mask.astype(np.uint8), np.ones((2, 2), np.uint8))
    contours, _ = cv2.findContours(big, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        return []
    c = max(contours, key=cv2.contourArea)
    for eps in (epsilon_cells, epsilon_cells / 2, 0.0):
        approx = cv2.approxPolyDP(c, 2 * eps, True)[:, 0, :] if eps > 0 else c[:, 0, :]
        col = (approx[:, 0] + 0.5) / 2 - 0.5
        row = (approx[:, 1] + 0.5) / 2 - 0.5
        x, y = cell_to_world(info, row, col)
        pts = [(round(float(a), 4), round(float(b), 4)) for a, b in zip(x, y)]
        if len(pts) >= 3 and not self_intersects(pts):
            return pts
    return pts


def _cut_holes(mask: np.ndarray) -> np.ndarray:
    """``mask`` with a one-cell cut from each hole straight up to the outside, so that its outline
    is one simple polygon: the world format has no holes, and a ring-shaped corridor round other
    rooms would otherwise be traced as a polygon covering them (an overlap world check refuses)."""
    import cv2

    m = np.pad(mask.astype(bool), 1)
    n, comp = cv2.connectedComponents((~m).astype(np.uint8), connectivity=4)
    if n <= 2:
        return mask
    outer = comp[0, 0]
    H, W = m.shape

    def pieces(a):
        return cv2.connectedComponents(a.astype(np.uint8), connectivity=4)[0]

    count = pieces(m)
    for h in range(1, n):
        if h == outer:
            continue
        rows, cols = np.nonzero(comp == h)
        paths = []
        # from the hole's extreme cells outwards in the four directions, to the outside or to a hole
        # already opened: a straight line, so the outline stays simple
        for i, (dr, dc) in ((np.argmin(rows), (-1, 0)), (np.argmax(rows), (1, 0)),
                            (np.argmin(cols), (0, -1)), (np.argmax(cols), (0, 1))):
            r, c, path = int(rows[i]) + dr, int(cols[i]) + dc, []
            while 0 <= r < H and 0 <= c < W and comp[r, c] != outer:
                if m[r, c]:
                    path.append((r, c))
                r, c = r + dr, c + dc
            paths.append(path)
        # the shortest cut that leaves the room in one piece (two cuts across a ring would not)
        for path in sorted(paths, key=len):
            trial = m.copy()
            for r, c in path:
                trial[r, c] = False
            if pieces(trial) <= count:
                m = trial
                comp[comp == h] = outer
                for r, c in path:
                    comp[r, c] = outer
                break
    return m[1:-1, 1:-1]


def polygon_iou(info: MapInfo, polygon, mask: np.ndarray) -> float:
    """IoU of the world's rasterisation of ``polygon`` with ``mask`` (cells)."""
    from .world import rasterise_polygon

    fp = rasterise_polygon(info, polygon)
    raster = np.zeros(mask.shape, bool)
    raster[fp.window] = fp.mask
    union = (raster | mask).sum()
    return float((raster & mask).sum() / union) if union else 0.0


def box_corners(o: ObjectLabel) -> list[tuple[float, float]]:
    a = math.radians(o.yaw_deg)
    c, s = math.cos(a), math.sin(a)
    hl, hw = o.length / 2, o.width / 2
    return [(o.x + c * dx - s * dy, o.y + s * dx + c * dy) for dx, dy in ((-hl, -hw), (hl, -hw), (hl, hw), (-hl, hw))]


# ---------------------------------------------------------------------------------------------
# The world


def _slug(text: str) -> str:
    s = "".join(ch if ch.isalnum() else "_" for ch in text.strip().lower()).strip("_")
    return s or "room"


def init_world(map_yaml: str | os.PathLike, labels: Labels | None = None, rooms_labels: np.ndarray | None = None,
               labels_path: str | os.PathLike = "labels", robot_radius_m: float = 0.18,
               params=None, world_dir: str | os.PathLike | None = None) -> InitResult:
    """Segment the map (or take ``rooms_labels``), then build the world document.

    In order: segments where no robot can stand join a neighbour; each room takes the holes it
    encloses and the cells of labelled furniture that border it; stray pieces rejoin a room; a
    segment holding several label points is shared out among them; each room is traced as one
    polygon (IoU with its cells >= :data:`MIN_IOU`, or a notice); doors, entrances and home follow.

    Parameters
    ----------
    map_yaml : the map_server YAML.
    labels : room types by a point each, furniture boxes (:func:`read_labels`); ``labels_path``
        names the file in errors.
    rooms_labels : (H, W) int labels, 0 = no room (from :func:`read_rooms_image`); None: segment.
    robot_radius_m : a standable cell is free, off furniture and farther than this from both
        (:meth:`objsearch.world.World.passable`, the search's own rule).
    world_dir : the folder world.yaml goes to (the map's path is written relative to it).
    """
    from .segmentation import find_doors, segment_rooms
    from .world import MappedObject, Room, World

    map_yaml = Path(map_yaml)
    if not map_yaml.is_file():
        raise MissingFileError(f"{map_yaml}: map YAML not found")
    omap = load_map(map_yaml)
    info = omap.info
    free = omap.free
    if not free.any():
        raise InputError(f"{map_yaml}: the map has no free cell: nothing to segment into rooms")
    labels = labels or Labels()
    notices = list(omap.warnings)
    if rooms_labels is None:
        seg = segment_rooms(free, info.resolution, params)
    else:
        seg = np.asarray(rooms_labels, dtype=np.int32).copy()
    if seg.max() == 0:
        raise InputError(f"{map_yaml}: no room found (free space too narrow or too small)")
    objects = []
    for i, o in enumerate(labels.objects):
        objects.append(MappedObject(f"{_slug(o.cls)}_{i + 1}", o.cls, 1.0, tuple(box_corners(o))))
    floor = World(omap, [], objects)  # the map and the labelled furniture, no rooms yet
    standable = floor.passable(robot_radius_m)
    seg = _absorb_unstandable(seg, free, standable, info, notices)
    area = _one_piece(_claim_furniture(fill_holes(seg), objects, info))

    # room types from the label points; a segment that holds several (an open space the map does
    # not narrow between them) is shared out among them
    cells = []
    for i, r in enumerate(labels.rooms):
        row, col = world_to_cell(info, r.x, r.y)
        k = int(area[row, col]) if in_bounds(info, row, col) else 0
        if k == 0:
            raise field_error(labels_path, f"rooms[{i}].at", f"({r.x:g}, {r.y:g}) lies in no room of {map_yaml} "
                              "(a wall or furniture, unknown space, or off the map): put the point on the room's floor")
        cells.append((k, int(row), int(col)))
    if rooms_labels is None:
        area = _share_out(area, cells, labels, notices)
    types: dict[int, tuple[str, int]] = {}
    for i, (r, (_, row, col)) in enumerate(zip(labels.rooms, cells)):
        k = int(area[row, col])
        if k in types:
            raise field_error(labels_path, f"rooms[{i}].at", f"({r.x:g}, {r.y:g}) lies in the room that "
                              f"rooms[{types[k][1]}] ({types[k][0]}) labels: split the room in rooms.png")
        types[k] = (r.type, i)

    # the part of the floor the robot drives in: the labelled dock's, else the largest; a segment
    # with no cell in it is a room the search could never look into (a door too narrow for the
    # radius, or closed when the map was made)
    main = floor.reachable(robot_radius_m, (labels.home.x, labels.home.y) if labels.home else None)
    rooms, ious, keep = [], [], []
    used: dict[str, int] = {}
    for k in range(1, int(area.max()) + 1):
        mask = area == k
        if not mask.any():
            continue
        if not (mask & main).any():
            x, y = _a_cell_of(mask, info)
            what = f"the {types[k][0]} of rooms[{types[k][1]}]" if k in types else "a segment"
            notices.append(f"{what} around ({float(x):.2f}, {float(y):.2f}), {mask.sum() * info.resolution ** 2:.1f} m², "
                           f"cannot be reached by a robot of radius {robot_radius_m:g} m from the rest: left out of "
                           "every room (open its door in the map, or paint it into a neighbour in rooms.png)")
            continue
        # a small room loses more to simplifying: fewer vertices dropped until it gives its cells back
        for eps in (0.5, 0.25, 0.0):
            poly = mask_polygon(mask, info, eps)
            iou = polygon_iou(info, poly, mask) if len(poly) >= 3 else 0.0
            if iou >= MIN_IOU:
                break
        if len(poly) < 3:
            continue
        rtype = types.get(k, ("unknown", -1))[0]
        base = _slug(rtype) if rtype != "unknown" else "room"
        used[base] = used.get(base, 0) + 1
        rid = base if rtype != "unknown" and used[base] == 1 else f"{base}_{used[base]}"
        if rtype == "unknown":
            x, y = _a_cell_of(mask, info)
            notices.append(f"room {rid} (around {float(x):.2f}, {float(y):.2f}) has no label: type unknown "
                           f"(add {{type: ..., at: [x, y]}} to the labels file)")
        rooms.append(Room(rid, rtype, tuple(poly)))
        ious.append(iou)
        keep.append(k)
    world = World(omap, rooms, objects)
    lut = np.zeros(int(area.max()) + 1, np.int32)
    lut[keep] = np.arange(1, len(keep) + 1)
    seg_final = lut[area]
    doors = find_doors(seg_final, free, info.resolution)
    from scipy.ndimage import distance_transform_edt

    entrances = []
    for j, room in enumerate(rooms):
        # inside the room both by its segment and by the world's rasterisation of its polygon (the
        # latter alone where simplifying the outline cut off the segment's few standable cells)
        cand = main & (seg_final == j + 1) & (world.room_labels == j)
        if not cand.any():
            cand = main & (world.room_labels == j)
        if not cand.any():
            notices.append(f"room {room.id}: no cell where a robot of radius {robot_radius_m:g} m can stand: "
                           "no entrance")
            entrances.append(None)
            continue
        mine = [d for d in doors if j + 1 in d.rooms]
        rr, cc = np.nonzero(cand)
        if mine:
            d = max(mine, key=lambda d: d.width_m)
            i = int(np.argmin((rr - d.cell[0]) ** 2 + (cc - d.cell[1]) ** 2))
        else:
            clear = distance_transform_edt(cand)
            i = int(np.argmax(clear[rr, cc]))
        x, y = cell_to_world(info, rr[i], cc[i])
        entrances.append((round(float(x), 4), round(float(y), 4)))

    # home: the labelled dock, else the most open standable cell of the room with the most doors
    # (a hall, a corridor)
    home = None
    if labels.home is not None:
        h = labels.home
        row, col = world_to_cell(info, h.x, h.y)
        if not (in_bounds(info, row, col) and standable[row, col]):
            raise field_error(labels_path, "home.at", f"({h.x:g}, {h.y:g}) is not a cell where a robot of radius "
                              f"{robot_radius_m:g} m can stand (a wall, furniture, unknown space or off the map)")
        home = {"x": h.x, "y": h.y, "yaw": round(math.radians(h.yaw_deg), 6)}
    ndoors = [sum(1 for d in doors if j + 1 in d.rooms) for j in range(len(rooms))]
    for j in sorted(range(len(rooms)), key=lambda j: (-ndoors[j], -int((seg_final == j + 1).sum()))):
        if home is not None:
            break
        cand = main & (seg_final == j + 1) & (world.room_labels == j)
        if cand.any():
            clear = distance_transform_edt(cand)
            r0, c0 = np.unravel_index(int(np.argmax(clear)), clear.shape)
            x, y = cell_to_world(info, r0, c0)
            home = {"x": round(float(x), 4), "y": round(float(y), 4), "yaw": 0.0}
            break
    if home is None:
        notices.append(f"no cell where a robot of radius {robot_radius_m:g} m can stand: no home pose")

    for room, iou in zip(rooms, ious):
        if iou < MIN_IOU:
            notices.append(f"room {room.id}: its polygon gives back {iou:.1%} of its cells (IoU below {MIN_IOU:.0%})")

    rel_map = os.path.relpath(map_yaml.resolve(), Path(world_dir).resolve()) if world_dir else str(map_yaml)
    doc: dict = {"name": f"world of {map_yaml.name}",
                 "provenance": "objsearch world init: rooms segmented from the occupancy grid",
                 "map": rel_map}
    if home:
        doc["home"] = home
    doc["rooms"] = []
    for room, ent in zip(rooms, entrances):
        r = {"id": room.id, "type": room.type, "polygon": [list(p) for p in room.polygon]}
        if ent:
            r["entrance"] = list(ent)
        doc["rooms"].append(r)
    doc["objects"] = []
    for o, ol in zip(objects, labels.objects):
        doc["objects"].append({"id": o.id, "class": o.cls, "confidence": 1.0,
                               "box": {"x": ol.x, "y": ol.y, "yaw": round(math.radians(ol.yaw_deg), 6),
                                       "length": ol.length, "width": ol.width}})
    return InitResult(doc, seg_final, ious, doors, notices)


def _a_cell_of(mask: np.ndarray, info: MapInfo) -> tuple[float, float]:
    """(x, y) [m] of one cell of ``mask`` (the middle one in row-major order): where a notice points."""
    cells = np.argwhere(mask)
    row, col = cells[len(cells) // 2]
    return cell_to_world(info, row, col)


#: furniture this far [m] from every room (in a nook no robot fits into) still joins the nearest
CLAIM_REACH_M = 1.0


def _claim_furniture(area: np.ndarray, objects, info: MapInfo) -> np.ndarray:
    """Each labelled piece of furniture's cells that lie in no room (a cabinet against a wall is
    occupied on the map) given to the room that borders it most, else (a counter in a nook whose
    floor joined no room) to the nearest room within :data:`CLAIM_REACH_M`, with the cells on a
    line to that room's nearest cell, so that the room stays one piece: world check refuses an
    object outside every room."""
    import cv2
    from scipy.ndimage import distance_transform_edt

    from .world import rasterise_polygon

    if not (area > 0).any():
        return area
    # the rooms as segmented (before any claim): where a piece's bridge goes
    dist, (ir, ic) = distance_transform_edt(area == 0, return_indices=True)
    area = area.copy()
    kernel = np.ones((3, 3), np.uint8)
    for o in objects:
        fp = rasterise_polygon(info, o.footprint)
        if not fp.cells:
            continue
        cells = np.zeros(area.shape, bool)
        cells[fp.window] = fp.mask
        if (area[cells] > 0).all():
            continue
        rr, cc = np.nonzero(cells)
        i = int(np.argmin(dist[rr, cc]))
        r0, c0, r1, c1 = int(rr[i]), int(cc[i]), int(ir[rr[i], cc[i]]), int(ic[rr[i], cc[i]])
        k, near = 0, cells.copy()
        for _ in range(3):  # up to 3 cells off: a scan's outline of furniture is a little off
            inside = area[near]
            inside = inside[inside > 0]
            if inside.size:
                k = int(np.bincount(inside).argmax())
                break
            near = cv2.dilate(near.astype(np.uint8), kernel) > 0
        if not k and dist[r0, c0] * info.resolution <= CLAIM_REACH_M:
            k = int(area[r1, c1])
        if not k:
            continue
        bridge = np.zeros(area.shape, np.uint8)
        cv2.line(bridge, (c0, r0), (c1, r1), 1, 1, lineType=4)  # 4-connected, as _one_piece counts pieces
        area[(cells | (bridge > 0)) & (area == 0)] = k
    return area


def _share_out(area: np.ndarray, cells, labels: Labels, notices) -> np.ndarray:
    """A segment holding several label points split among them: each of its cells goes to the
    point nearest along paths inside the segment (grown one cell at a time from all of them at
    once), so that walls with gaps between them still part them."""
    from .segmentation import grow_labels

    area = area.copy()
    groups: dict[int, list[int]] = {}
    for i, (k, _, _) in enumerate(cells):
        groups.setdefault(k, []).append(i)
    nxt = int(area.max()) + 1
    kernel = np.ones((3, 3), np.uint8)
    for k, idx in groups.items():
        if len(idx) < 2:
            continue
        mask = area == k
        rows, cols = np.nonzero(mask)
        win = (slice(rows.min(), rows.max() + 1), slice(cols.min(), cols.max() + 1))
        m = mask[win]
        grow = np.zeros(m.shape, np.uint16)
        for j, i in enumerate(idx):
            grow[cells[i][1] - win[0].start, cells[i][2] - win[1].start] = j + 1
        grow_labels(grow, m & (grow == 0), kernel)
        sub = area[win]
        for j in range(2, len(idx) + 1):
            sub[m & (grow == j)] = nxt
            nxt += 1
        notices.append(f"one segment held {len(idx)} label points ({', '.join(labels.rooms[i].type for i in idx)}): "
                       "shared out among them by path length (check the result in rooms.png)")
    return _one_piece(area)


def _one_piece(labels: np.ndarray) -> np.ndarray:
    """Each room its largest 4-connected piece; the other pieces (a cell or a notch joined at a
    corner, a fragment cut off by furniture) go to the room that borders them most, or to none.
    A world room is one polygon: a stray piece would be lost from it, or, inside another room's
    outline, overlap that room."""
    import cv2

    out = labels.copy()
    kernel = np.ones((3, 3), np.uint8)
    for k in range(1, int(labels.max()) + 1):
        mask = (out == k).astype(np.uint8)
        n, comp, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=4)
        if n <= 2:
            continue
        keep = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
        for j in range(1, n):
            if j == keep:
                continue
            piece = comp == j
            ring = (cv2.dilate(piece.astype(np.uint8), kernel) > 0) & ~piece
            around = out[ring]
            around = around[(around > 0) & (around != k)]
            out[piece] = int(np.bincount(around).argmax()) if around.size else 0
    return out


def _absorb_unstandable(seg, free, standable, info: MapInfo, notices):
    """Segments where the robot cannot stand (a strip along a wall, a closet) join the neighbour
    they share the longest line with: a room without a standable cell has no entrance, and search
    refuses such a world. Without a neighbour they are dropped (0)."""
    from .segmentation import _relabel, find_doors

    seg = seg.copy()
    while True:
        n = int(seg.max())
        ok = np.zeros(n + 1, bool)
        ok[np.unique(seg[standable & (seg > 0)])] = True
        bad = [k for k in range(1, n + 1) if not ok[k] and (seg == k).any()]
        if not bad:
            return _relabel(seg)
        doors = find_doors(seg, free, info.resolution)
        k = bad[0]
        cells = seg == k
        x, y = cell_to_world(info, *np.argwhere(cells)[int(cells.sum()) // 2])
        where = f"segment of {cells.sum() * info.resolution**2:.2f} m2 around ({float(x):.2f}, {float(y):.2f})"
        mine = [d for d in doors if k in d.rooms]
        if mine:
            d = max(mine, key=lambda d: d.cells)
            seg[cells] = d.rooms[0] if d.rooms[1] == k else d.rooms[1]
            notices.append(f"{where}: no cell a robot can stand on: joined to its neighbour")
        else:
            seg[cells] = 0
            notices.append(f"{where}: no cell a robot can stand on and no neighbour: left out of every room")


def write_world_init(result: InitResult, out_dir: str | os.PathLike, overwrite: bool = False) -> tuple[Path, Path]:
    """Write ``DIR/world.yaml`` and ``DIR/rooms.png`` atomically; returns their paths."""
    import cv2
    import yaml

    out_dir = Path(out_dir)
    world_path, rooms_path = out_dir / "world.yaml", out_dir / "rooms.png"
    with atomic_path(rooms_path, overwrite=overwrite) as tmp:
        if not cv2.imwrite(str(tmp), rooms_image(result.labels)):
            raise OSError(f"cannot write {rooms_path}")
        with atomic_text(world_path, overwrite=overwrite) as fh:
            fh.write("# objsearch world: made by `objsearch world init`; check it with `objsearch world check`\n")
            fh.write(yaml.safe_dump(result.doc, sort_keys=False, default_flow_style=None, width=120))
    return world_path, rooms_path


def shape_of(map_yaml) -> tuple[int, int]:
    """(height, width) of a map, for reading a rooms image against it."""
    m: OccupancyMap = load_map(map_yaml)
    return m.data.shape


# ---------------------------------------------------------------------------------------------
# The annotation page (``objsearch world edit``)

EDITOR_DIR = Path(__file__).parent / "editor"


def editor_data(world_path: str | os.PathLike) -> dict:
    """What the page needs: the world document as written (plain data), the map's geometry, the
    vocabulary's names and, of them, the room types the shipped priors know (``objsearch
    vocabulary``), which the page suggests first for a room's type (search as you type)."""
    from .fileio import read_yaml_mapping
    from .names import known_names
    from .priors import load_priors
    from .vocabulary import load_vocabulary
    from .world import load_world

    world_path = Path(world_path)
    w = load_world(world_path, check=False)
    doc = read_yaml_mapping(world_path, "world file")
    i = w.map.info
    vocab = load_vocabulary()
    room_types = [n.name for n in known_names(load_priors(), vocab)["room_types"] if n.name in vocab.canonical]
    return {"world": doc, "map": {"width": i.width, "height": i.height, "resolution": i.resolution,
                                  "origin": [i.origin_x, i.origin_y, i.origin_yaw]},
            "vocabulary": sorted(vocab.canonical), "room_types": room_types, "version": file_version(world_path)}


def file_version(path: str | os.PathLike) -> str:
    """The digest of a file's bytes that the page saves against: a world.yaml another editor, a
    text editor or ``world init --overwrite`` rewrote since the page loaded it has another one."""
    import hashlib

    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]


def map_png(world_path: str | os.PathLike) -> bytes:
    """The world's map as a PNG: free white, occupied black, unknown grey (image order)."""
    import cv2

    from .world import load_world

    m = load_world(world_path, check=False).map
    img = np.full(m.data.shape, 205, np.uint8)
    img[m.free] = 254
    img[m.occupied] = 0
    ok, buf = cv2.imencode(".png", img)
    if not ok:
        raise InputError(f"{world_path}: cannot render the map as PNG")
    return buf.tobytes()


def check_world_doc(world_path: str | os.PathLike, doc) -> tuple[list[str], list[str], str]:
    """``world check``'s (errors, warnings) for ``doc`` as if it were ``world_path``, and the YAML
    text it would be saved as. Nothing is written but a temporary file beside ``world_path``."""
    import contextlib
    import tempfile

    import yaml

    from .world import check_world

    world_path = Path(world_path)
    if not isinstance(doc, dict):
        return [f"{world_path}: expected a mapping, got {type(doc).__name__}"], [], ""
    text = ("# objsearch world: edited with `objsearch world edit`\n"
            + yaml.safe_dump(doc, sort_keys=False, default_flow_style=None, width=120))
    # checked beside the real file: the map path inside is relative to that folder
    fd, tmp = tempfile.mkstemp(prefix=f".{world_path.name}.", suffix=".check.yaml", dir=world_path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        errors, warnings = check_world(tmp)
    finally:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
    return ([e.replace(str(tmp), str(world_path)) for e in errors],
            [w.replace(str(tmp), str(world_path)) for w in warnings], text)


def save_world_doc(world_path: str | os.PathLike, doc: dict) -> list[str]:
    """Validate ``doc`` as ``world check`` does and, when valid, write it to ``world_path``
    atomically. Returns the problems found (empty: saved); an invalid document leaves the file as
    it was."""
    errors, _, text = check_world_doc(world_path, doc)
    if errors:
        return errors
    with atomic_text(world_path, overwrite=True) as fh:
        fh.write(text)
    return []


def merge_rooms_doc(world_path: str | os.PathLike, doc: dict, a: int, b: int) -> dict:
    """``doc`` with rooms ``a`` and ``b`` (indices) made one: the union of their cells (the line of
    wall between them closed) traced again (:func:`mask_polygon`); ``a``'s id, type and entrance."""
    import copy

    import cv2

    from .world import load_world, rasterise_polygon

    rooms = doc.get("rooms") if isinstance(doc, dict) else None
    if not isinstance(rooms, list) or not (0 <= a < len(rooms) and 0 <= b < len(rooms)) or a == b:
        raise InputError(f"merge: expected two different room indices, got {a} and {b}")
    info = load_world(world_path, check=False).map.info
    mask = np.zeros((info.height, info.width), np.uint8)
    for k in (a, b):
        fp = rasterise_polygon(info, rooms[k]["polygon"])
        mask[fp.window] |= fp.mask
    mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, np.ones((3, 3), np.uint8))
    out = copy.deepcopy(doc)
    out["rooms"][a]["polygon"] = [list(p) for p in mask_polygon(mask.astype(bool), info)]
    del out["rooms"][b]
    return out


def editor_server(world_path: str | os.PathLike, port: int = 0, token: str | None = None):
    """An ``http.server`` on 127.0.0.1 serving the page for ``world_path`` under ``/TOKEN/``
    (a random token unless given; any other path is 404). Returns ``(server, url)``; the caller
    runs ``server.serve_forever()`` and ``server.server_close()``."""
    import json
    import secrets
    import threading
    from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

    world_path = Path(world_path)
    editor_data(world_path)  # refuse a world that cannot be loaded before serving anything
    token = token or secrets.token_urlsafe(16)
    prefix = f"/{token}/"
    static = {"": ("index.html", "text/html; charset=utf-8"), "index.html": ("index.html", "text/html; charset=utf-8"),
              "editor.js": ("editor.js", "text/javascript; charset=utf-8")}

    save_lock = threading.Lock()

    class Handler(BaseHTTPRequestHandler):
        def log_message(self, *args):  # stdout carries the URL only; requests are not news
            pass

        def _send(self, code, body: bytes, ctype):
            self.send_response(code)
            self.send_header("Content-Type", ctype)
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Cache-Control", "no-store")
            self.end_headers()
            self.wfile.write(body)

        def _json(self, code, obj):
            self._send(code, json.dumps(obj).encode(), "application/json")

        def do_GET(self):
            if not self.path.startswith(prefix):
                return self._send(404, b"not found", "text/plain")
            rest = self.path[len(prefix):].split("?", 1)[0]
            try:
                if rest in static:
                    name, ctype = static[rest]
                    return self._send(200, (EDITOR_DIR / name).read_bytes(), ctype)
                if rest == "map.png":
                    return self._send(200, map_png(world_path), "image/png")
                if rest == "data":
                    return self._json(200, editor_data(world_path))
            except Exception as exc:  # the page shows it; the server keeps serving
                return self._json(500, {"errors": [str(exc)]})
            return self._send(404, b"not found", "text/plain")

        def do_POST(self):
            action = self.path.split("?", 1)[0][len(prefix):] if self.path.startswith(prefix) else None
            if action not in ("save", "check", "merge"):
                return self._send(404, b"not found", "text/plain")
            try:
                n = int(self.headers.get("Content-Length", "0"))
                if not 0 < n <= 16 * 2**20:
                    return self._json(400, {"errors": ["expected a JSON body of at most 16 MiB"]})
                body = json.loads(self.rfile.read(n).decode("utf-8"))
                doc = body.get("world") if isinstance(body, dict) else None
                if action == "check":
                    errors, warnings, _ = check_world_doc(world_path, doc)
                    return self._json(200, {"errors": errors, "warnings": warnings})
                if action == "merge":
                    return self._json(200, {"world": merge_rooms_doc(world_path, doc, int(body["a"]), int(body["b"]))})
                with save_lock:  # two saves at once: the second compares against the first's file
                    # a page that says which file it loaded saves over that file only (409 otherwise:
                    # the page asks before it overwrites); a request without a version saves as before
                    now = file_version(world_path)
                    if body.get("version") not in (None, now):
                        return self._json(409, {"saved": False, "version": now, "errors": [
                            f"{world_path}: changed on disk since the page loaded it"]})
                    errors = save_world_doc(world_path, doc)
                    version = file_version(world_path)
            except Exception as exc:
                return self._json(400, {"errors": [f"{type(exc).__name__}: {exc}"]})
            return self._json(200 if not errors else 422, {"saved": not errors, "errors": errors, "version": version})

    server = ThreadingHTTPServer(("127.0.0.1", port), Handler)
    server.daemon_threads = True
    return server, f"http://127.0.0.1:{server.server_address[1]}{prefix}"
