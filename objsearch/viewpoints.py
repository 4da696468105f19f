"""Candidate viewpoints (eq. 3–4) and their probabilities (eq. 5–6), METHOD.md §2–3."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .errors import InputError
from .mapio import cell_to_world
from .visibility import Scene, SensorModel, covered_cells, look, stencil

DEFAULT_COVERAGE = 0.85  # ρ
DEFAULT_ROBOT_RADIUS_M = 0.18  # [m] TurtleBot 2 (Kobuki base, 354 mm diameter)


@dataclass(frozen=True)
class Segment:
    """Camera segment θ_q of a viewpoint: facing ``yaw`` [rad], with p(o_τ | θ_q) by eq. (6)."""

    q: int
    yaw: float
    p: float
    cells: int


@dataclass(frozen=True)
class Viewpoint:
    """A candidate viewpoint V at a cell centre, with p(o_τ | V) by eq. (5) once scored."""

    id: int
    x: float  # [m]
    y: float  # [m]
    row: int
    col: int
    cells: int = 0  # |A(V) ∩ R(r)|
    p: float | None = None
    segments: tuple[Segment, ...] = ()

    def record(self) -> dict:
        rec = {"id": self.id, "x": round(self.x, 6), "y": round(self.y, 6), "row": self.row, "col": self.col,
               "cells": self.cells}
        if self.p is not None:
            rec["p"] = self.p
            # the yaw unrounded: a goal's quaternion is taken from it (round(-pi, 6) gave qw = -1.7e-07)
            rec["segments"] = [{"q": s.q, "yaw": s.yaw, "p": s.p, "cells": s.cells} for s in self.segments]
        return rec


def viewpoint_from_record(rec: dict, where: str) -> Viewpoint:
    """A viewpoint from its JSON record; every field is checked (types, finiteness, ranges)."""
    from .fileio import list_field, number_field

    big = 2**31
    segs = []
    for k, s in enumerate(list_field(rec, "segments", where, default=[])):
        w = f"{where}: segments[{k}]"
        segs.append(Segment(number_field(s, "q", w, 0, 359, integer=True), number_field(s, "yaw", w),
                            number_field(s, "p", w, 0.0, 1.0), number_field(s, "cells", w, 0, big, True, 0)))
    p = number_field(rec, "p", where, 0.0, 1.0, default=None)
    return Viewpoint(number_field(rec, "id", where, -big, big, True), number_field(rec, "x", where, -1e6, 1e6),
                     number_field(rec, "y", where, -1e6, 1e6), number_field(rec, "row", where, 0, big, True),
                     number_field(rec, "col", where, 0, big, True), number_field(rec, "cells", where, 0, big, True, 0),
                     p, tuple(segs))


@dataclass
class SearchSpace:
    """The grids the viewpoint functions work on, for one room (or the house)."""

    prob: np.ndarray  # p(o_τ | P) · R(r), (H, W): a view of the scene's padded map
    searchable: np.ndarray  # R(r), (H, W) bool
    standable: np.ndarray  # F(r) with the robot radius respected, (H, W) bool
    opaque: np.ndarray  # (H, W) bool: blocks the camera
    info: object  # MapInfo
    sensor: SensorModel = field(default_factory=SensorModel)
    #: map cell (row, col) of the arrays' top-left cell: they cover a window of the map (a room's
    #: bounding box plus the sensor's reach, see :func:`search_space`); viewpoints use map cells
    origin: tuple[int, int] = (0, 0)

    def __post_init__(self):
        st = stencil(self.info.resolution, self.sensor, self.info.origin_yaw)
        self.stencil = st
        self.scene = Scene.build(self.prob, self.searchable, self.opaque, st.radius, self.origin)
        self.prob = self.scene.prob_window()

    def with_prob(self, prob: np.ndarray) -> "SearchSpace":
        """The same space over another probability map (after an eq.-(10) update); grids are shared."""
        import copy

        s = copy.copy(self)  # a shallow copy: the stencil and the grids are not rebuilt
        s.prob = prob
        s.scene = self.scene.with_prob(prob)
        return s

    def to_map(self, values: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
        """A (window-sized) array of this space placed on a zero map of ``shape``."""
        out = np.zeros(shape, dtype=np.asarray(values).dtype)
        H, W = self.prob.shape
        r0, c0 = self.origin
        out[r0 : r0 + H, c0 : c0 + W] = np.asarray(values).reshape(H, W)
        return out


def space_window(world, room_id: str | None, sensor: SensorModel) -> tuple[slice, slice]:
    """The window a room's search space covers: its bounding box plus the sensor's reach, so that
    every cell a viewpoint in the room can see, or be blocked by, lies inside it."""
    R = stencil(world.map.info.resolution, sensor, world.map.info.origin_yaw).radius
    return world.room_box(room_id, R + 1)


def search_space(world, prob: np.ndarray, room_id: str | None, sensor: SensorModel,
                 robot_radius_m: float = DEFAULT_ROBOT_RADIUS_M, window: tuple[slice, slice] | None = None,
                 reachable: np.ndarray | None = None) -> SearchSpace:
    """The search space of ``room_id`` (None: every room) on a world, cut to :func:`space_window`.

    ``prob`` covers the whole map, or ``window`` when that is given (it must be the room's
    :func:`space_window`). ``reachable``: the map-sized cells the robot can drive to
    (:meth:`~objsearch.world.World.reachable`); viewpoints stand there only. None: every passable cell.
    """
    omap = world.map
    if window is None:
        window = space_window(world, room_id, sensor)
        prob = prob[window]
    drivable = world.passable(robot_radius_m) if reachable is None else reachable
    standable = world.room_mask(room_id, window) & drivable[window]
    searchable = world.searchable(room_id, window)
    if not standable.any():
        where = f"room {room_id!r}" if room_id else "the world"
        raise InputError(f"{world.path}: {where} has no free cell a robot of radius {robot_radius_m} m can stand on")
    opaque = world.opaque[window]
    return SearchSpace(prob, searchable, standable, opaque, omap.info, sensor,
                       (window[0].start, window[1].start))


@dataclass
class Generation:
    viewpoints: list[Viewpoint]
    coverage: float
    reached: bool
    covered: np.ndarray  # padded flat indices of ∪ A(V)


def coverage_fraction(space: SearchSpace, covered_flat: np.ndarray) -> float:
    """Eq. (4): C(r) = |∪_V A(V)| / |R(r)|."""
    return len(covered_flat) / float(np.count_nonzero(space.searchable))


class _Candidates:
    """The standable cells not yet ruled out, drawn by rank: the k-th remaining cell in row-major
    order, as ``np.flatnonzero(grid)[k]`` would give, without scanning the grid for every draw
    (which made whole-house generation quadratic). Per-block counts locate the block, one block
    is scanned; a removal updates the counts by the cells it takes out, so a draw costs the
    disk it removes, not the map rows it spans."""

    BLOCK = 1024

    def __init__(self, standable: np.ndarray):
        H, W = standable.shape
        n = H * W
        self.flat = np.zeros(-(-n // self.BLOCK) * self.BLOCK, dtype=bool)
        self.flat[:n] = standable.ravel()
        self.grid = self.flat[:n].reshape(H, W)
        self.counts = np.count_nonzero(self.flat.reshape(-1, self.BLOCK), axis=1)
        self.size = int(self.counts.sum())

    def nth(self, k: int) -> int:
        cum = np.cumsum(self.counts)
        b = int(np.searchsorted(cum, k, side="right"))
        before = int(cum[b] - self.counts[b])
        block = self.flat[b * self.BLOCK : (b + 1) * self.BLOCK]
        return b * self.BLOCK + int(np.flatnonzero(block)[k - before])

    def remove(self, r0, r1, c0, c1, mask):
        """Rule out the cells of ``mask`` placed at rows r0:r1, columns c0:c1."""
        win = self.grid[r0:r1, c0:c1]
        gone = win & mask
        rr, cc = np.nonzero(gone)
        if len(rr):
            blocks = ((rr + r0) * self.grid.shape[1] + (cc + c0)) // self.BLOCK
            b0 = int(blocks[0])  # row-major: the first and last are the extremes
            self.counts[b0 : int(blocks[-1]) + 1] -= np.bincount(blocks - b0)
            self.size -= len(rr)
            win &= ~gone


def generate(space: SearchSpace, rho: float = DEFAULT_COVERAGE, rng=None, already_covered: np.ndarray | None = None,
             max_viewpoints: int = 10_000, first_cell: tuple[int, int] | None = None) -> Generation:
    """Eq. (3)–(4): random viewpoints in F(r), each at least d_min from the others, until C(r) > ρ.

    Viewpoints are drawn uniformly among standable cells not within d_min of an earlier one; when
    none is left before ρ is reached, generation stops with ``reached=False`` (it cannot loop).
    ``already_covered`` (padded flat indices) counts as covered from the start, for re-planning.
    [beyond] ``first_cell`` (row, col): the first viewpoint there instead of at random (the robot's
    own cell, so that looking without moving is a candidate); ignored when it is not standable.
    """
    if not 0 < rho <= 1:
        raise InputError(f"coverage: rho must lie in (0, 1], got {rho}")
    rng = np.random.default_rng(rng)
    st, scene, info = space.stencil, space.scene, space.info
    total = float(np.count_nonzero(space.searchable))
    covered = np.zeros(scene.searchable.shape, dtype=bool)
    if already_covered is not None and len(already_covered):
        covered[already_covered] = True
    n_cov = int(covered.sum())
    vps: list[Viewpoint] = []
    pool = _Candidates(space.standable)
    H, W = space.standable.shape
    o_r, o_c = space.origin
    rad = space.sensor.d_min_m / info.resolution
    R = int(math.ceil(rad))
    dd_r, dd_c = np.mgrid[-R : R + 1, -R : R + 1]
    disk = (np.hypot(dd_r, dd_c) < rad - 1e-9)
    while n_cov / total <= rho and len(vps) < max_viewpoints:
        if pool.size == 0:
            break
        first = None if first_cell is None or vps else (int(first_cell[0]) - o_r, int(first_cell[1]) - o_c)
        if first is not None and 0 <= first[0] < H and 0 <= first[1] < W and pool.grid[first]:
            r, c = first
        else:
            r, c = divmod(pool.nth(int(rng.integers(pool.size))), W)
        cells = covered_cells(scene, st, int(scene.flat(r + o_r, c + o_c)), space.sensor.occlusion)
        new = cells[~covered[cells]]
        covered[new] = True
        n_cov += len(new)
        x, y = cell_to_world(info, r + o_r, c + o_c)
        vps.append(Viewpoint(len(vps), float(x), float(y), r + o_r, c + o_c, len(cells)))
        r0, r1, c0, c1 = max(r - R, 0), min(r + R + 1, H), max(c - R, 0), min(c + R + 1, W)
        pool.remove(r0, r1, c0, c1, disk[r0 - r + R : r1 - r + R, c0 - c + R : c1 - c + R])
    cov = n_cov / total
    return Generation(vps, cov, cov > rho, np.flatnonzero(covered))


def aimed(space: SearchSpace, x: float, y: float, explored: np.ndarray | None = None, count: int = 3,
          scan: int = 4096) -> list[tuple[int, int]]:
    """[beyond] Candidates aimed at the mass (issue #24): for each of the ``count`` most probable
    unexplored searchable cells h, at least d_min apart, the standable cell nearest to the robot
    at (x, y) [m] that covers h (its distance in [d_min, d_max] by the sensor's stencil, so that
    :func:`score` counts h in A(V)) and in line of sight on the map, whether or not the sensor
    model occludes: a pose behind a wall would count h but not see the target). Random draws
    (:func:`generate`) rarely hold the pose closest to a hot support: with all mass on one cell,
    a search drove 2.7-3.4x the shortest path. Returns map cells (row, col), hottest first, one
    per h that some standable cell covers; ``explored``: the scene-sized mask of cells looked at.
    ``scan``: how many of the hottest cells are considered (a bound on the cost per decision).

    >>> # see tests/test_viewpoints.py: a 1 x 1 hot cell behind the robot gets the nearest pose at d_min
    """
    if count <= 0:
        return []
    scene, st = space.scene, space.stencil
    H, W = space.prob.shape
    o_r, o_c = space.origin
    prob = np.where(space.searchable, space.prob, 0.0)
    if explored is not None:
        rows, cols = np.mgrid[0:H, 0:W]
        prob = np.where(explored.ravel()[scene.flat(rows + o_r, cols + o_c)], 0.0, prob)
    flat = prob.ravel()
    k = min(scan, int(np.count_nonzero(flat > 0)))
    if k == 0:
        return []
    # hottest first; equal values by cell index (a stable sort), so that every machine aims alike
    top = np.argsort(-flat, kind="stable")[:k]
    off_r, off_c = st.dr[st.annulus], st.dc[st.annulus]
    # a cell inside the ring's edges first: the target lies anywhere in its cell, and a pose at
    # exactly d_max from the cell's centre may not see a target at the cell's far side
    res = space.info.resolution
    inner = (st.distance_m >= space.sensor.d_min_m + res) & (st.distance_m <= space.sensor.d_max_m - res)
    rad = space.sensor.d_min_m / res
    out, hot = [], []
    for h in top:
        hr, hc = divmod(int(h), W)
        if any(math.hypot(hr - r, hc - c) < rad for r, c in hot):
            continue
        hot.append((hr, hc))
        for ring in (inner, ~inner):
            cell = _nearest_seeing(space, hr - off_r[ring], hc - off_c[ring], hr, hc, x, y)
            if cell is not None:
                if cell not in out:
                    out.append(cell)
                break
        if len(hot) >= count:
            break
    return out


def _nearest_seeing(space, vr, vc, hr, hc, x, y):
    """Of the window cells (vr, vc), the standable one nearest to (x, y) [m] in line of sight of
    (hr, hc), as a map cell; None when there is none."""
    from .visibility import reference_line_of_sight

    H, W = space.standable.shape
    ok = (vr >= 0) & (vr < H) & (vc >= 0) & (vc < W)
    vr, vc = vr[ok], vc[ok]
    stand = space.standable[vr, vc]
    vr, vc = vr[stand], vc[stand]
    if not len(vr):
        return None
    o_r, o_c = space.origin
    px, py = cell_to_world(space.info, vr + o_r, vc + o_c)
    for j in np.lexsort((vc, vr, np.hypot(px - x, py - y))):
        if reference_line_of_sight(space.opaque, int(vr[j]), int(vc[j]), hr, hc):
            return int(vr[j]) + o_r, int(vc[j]) + o_c
    return None


def score(space: SearchSpace, viewpoints: list[Viewpoint]) -> list[Viewpoint]:
    """Eq. (5)–(6): p(o_τ | V) = mean p over A(V); p(o_τ | θ_q) = mean p over S(θ_q).

    A viewpoint (or segment) that covers no searchable cell gets p = 0.
    """
    if not viewpoints:
        return []
    scene, st = space.scene, space.stencil
    origins = scene.flat([v.row for v in viewpoints], [v.col for v in viewpoints])
    p_sum, n, sp, sn = look(scene, st, origins, space.sensor.occlusion)
    return _scored(viewpoints, space.sensor, p_sum, n, sp, sn)


def _scored(viewpoints, sensor, p_sum, n, sp, sn) -> list[Viewpoint]:
    yaws = sensor.segment_yaws()
    out = []
    with np.errstate(invalid="ignore", divide="ignore"):
        pv = np.where(n > 0, p_sum / np.maximum(n, 1), 0.0)
        ps = np.where(sn > 0, sp / np.maximum(sn, 1), 0.0)
    for k, v in enumerate(viewpoints):
        segs = tuple(Segment(q, float(yaws[q]), float(ps[k, q]), int(sn[k, q])) for q in range(len(yaws)))
        out.append(Viewpoint(v.id, v.x, v.y, v.row, v.col, int(n[k]), float(pv[k]), segs))
    return out


def dense_viewpoints(space: SearchSpace) -> list[Viewpoint]:
    """Every standable cell as a candidate (for heat maps of viewpoint quality)."""
    rows, cols = np.nonzero(space.standable)
    rows, cols = rows + space.origin[0], cols + space.origin[1]
    xs, ys = cell_to_world(space.info, rows, cols)
    return [Viewpoint(i, float(x), float(y), int(r), int(c)) for i, (x, y, r, c) in enumerate(zip(xs, ys, rows, cols))]


DENSE_METHODS = ("auto", "fft", "stencil")


def score_dense(space: SearchSpace, method: str = "auto") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Arrays for every standable cell: (rows, cols), p(V) and p(θ_q) of shape (N,) and (N, Q).

    Without occlusion the sums of eq. (5)-(6) over every cell are correlations of the map with
    fixed kernels (the annulus and each segment), so ``auto`` computes them by FFT
    (:func:`dense_sums_fft`: equal to the per-viewpoint stencil to ~1e-12, tests/test_fast_paths.py);
    with occlusion the covered set differs per viewpoint and the stencil path runs. ``stencil``
    forces the per-viewpoint path.
    """
    rows, cols, p_sum, n, sp, sn = _dense_sums(space, method)
    pv = np.where(n > 0, p_sum / np.maximum(n, 1), 0.0)
    ps = np.where(sn > 0, sp / np.maximum(sn, 1), 0.0)
    return np.column_stack([rows, cols]), pv, ps


def score_dense_viewpoints(space: SearchSpace, method: str = "auto") -> list[Viewpoint]:
    """:func:`score` of :func:`dense_viewpoints`, by :func:`score_dense`'s paths."""
    _, _, p_sum, n, sp, sn = _dense_sums(space, method)
    return _scored(dense_viewpoints(space), space.sensor, p_sum, n, sp, sn)


def _dense_sums(space: SearchSpace, method: str):
    """(map rows, map cols, p_sum, n, seg_p_sum, seg_n) for every standable cell."""
    if method not in DENSE_METHODS:
        raise InputError(f"dense method: expected one of {', '.join(DENSE_METHODS)}, got {method!r}")
    if method == "fft" and space.sensor.occlusion:
        raise InputError("dense method fft: line of sight is not a correlation; use the stencil path")
    rows, cols = np.nonzero(space.standable)
    if method == "fft" or (method == "auto" and not space.sensor.occlusion):
        sums = dense_sums_fft(space, rows, cols)
    else:
        origins = space.scene.flat(rows + space.origin[0], cols + space.origin[1])
        # a heat map's sums: the kernel's own, equal to look()'s search path to round-off
        sums = look(space.scene, space.stencil, origins, space.sensor.occlusion, same_bits=False)
    return (rows + space.origin[0], cols + space.origin[1], *sums)


def dense_sums_fft(space: SearchSpace, rows: np.ndarray, cols: np.ndarray):
    """:func:`~objsearch.visibility.look`'s sums (no occlusion) at window cells (rows, cols), by FFT.

    Σ_{P ∈ A(V)} p(P) is the correlation of p · R(r) with the annulus' indicator, Σ over S(θ_q)
    that with segment q's: 1 + Q kernels, 2 images (p and R(r)), one transform of each image and
    kernel and one inverse per product. Counts are rounded to integers and sums below zero (round
    off where nothing is covered) clipped to 0.
    """
    from scipy import fft

    st = space.stencil
    R = st.radius
    searchable = space.searchable.astype(np.float64)
    images = (space.prob * searchable, searchable)
    H, W = searchable.shape
    shape = (fft.next_fast_len(H + 2 * R, real=True), fft.next_fast_len(W + 2 * R, real=True))
    # correlation: out[V] = Σ_off K[off] · X[V + off] = (X * flip(K))[V]; the flip places offset
    # (dr, dc) at (R - dr, R - dc), and the full convolution's cell V sits at V + R
    kr, kc = R - st.dr[st.annulus], R - st.dc[st.annulus]
    weights = np.column_stack([np.ones(len(st.annulus)), st.sectors])  # (|A|, 1 + Q)
    f_images = [fft.rfft2(img, s=shape, workers=1) for img in images]
    p = np.empty((weights.shape[1], len(rows)))
    n = np.empty_like(p)
    for k in range(weights.shape[1]):  # one kernel at a time: memory stays a few map-sized arrays
        kernel = np.zeros((2 * R + 1, 2 * R + 1))
        kernel[kr, kc] = weights[:, k]
        fk = fft.rfft2(kernel, s=shape, workers=1)
        for dest, fi in zip((p, n), f_images):
            dest[k] = fft.irfft2(fk * fi, s=shape, workers=1)[rows + R, cols + R]
    p = np.maximum(p, 0.0)
    n = np.rint(n)
    return p[0], n[0], p[1:].T, n[1:].T
