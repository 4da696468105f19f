"""Utility and selection, METHOD.md §4: eq. (7) U(V), eq. (8) V*, eq. (9) best segments θ*."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import InputError
from .viewpoints import Segment, Viewpoint

DEFAULT_BETA = 1.0  # Shubina & Tsotsos 2010, the paper's source for eq. (7)
DEFAULT_SIGMA = 0.9  # best segments: p(θ_q) > σ · max_q p(θ_q) (relative mode)
SIGMA_MODES = ("relative", "absolute")

#: significant digits on which the search compares scores when it picks a best (:func:`tie_key`):
#: float noise is ~1e-16 relative, 7 orders of magnitude below what 9 digits resolve (1e-9 to
#: 1e-8 relative), and two genuinely different viewpoints or segments differ by far more
TIE_DIGITS = 9


def tie_key(values):
    """``values`` rounded to :data:`TIE_DIGITS` significant digits: the key every choice of a best
    among floats ranks on (eq. (8)'s V*, eq. (9)'s θ* and their order, the rate selection's best
    segment), with the index (lower viewpoint id, lower segment q) as the next key.

    Why: a score is a sum or product of many floats, and its last bits depend on the order of the
    additions, which a library (BLAS, scipy's filters, numpy's pairwise sum) picks by CPU, version
    or array size. Compared raw, two viewpoints or segments that tie mathematically (a symmetric
    room, overlapping sectors that see the same cells) are ordered by that noise, and a search takes
    a different path on another machine. Rounded, scores that agree to ~1e-9 relative are equal
    and the tie goes to the lower index on every machine. Rounding is decimal (Python's correctly
    rounded ``%e`` formatting), so the key itself is the same everywhere; ±inf and nan pass through.
    Two values can still straddle a rounding boundary, but only where noise lands within ~1e-16 of
    one (a chance of ~1e-7 per near-tie), not whenever they are within noise of each other.

    A float for a scalar, an array of the same shape for an array.

    Examples
    --------
    >>> tie_key(0.1 + 0.2) == tie_key(0.3), 0.1 + 0.2 == 0.3
    (True, False)
    >>> tie_key(1.0) > tie_key(1.0 - 1e-6)
    True
    """
    a = np.asarray(values, dtype=float)
    fmt = f"{{:.{TIE_DIGITS - 1}e}}"
    out = np.array([float(fmt.format(v)) for v in a.ravel().tolist()], dtype=float).reshape(a.shape)
    return float(out) if a.ndim == 0 else out


def tie_argmax(values: np.ndarray, axis: int = -1) -> np.ndarray:
    """``values.argmax(axis)`` on :func:`tie_key`'s rounded values: the lowest index among those
    that tie with the maximum to :data:`TIE_DIGITS` significant digits."""
    return np.asarray(tie_key(values)).argmax(axis=axis)


def utility(p_v: np.ndarray, d_m: np.ndarray, beta: float, d_floor_m: float) -> np.ndarray:
    """Eq. (7): U(V) = p(o_τ | V) · (1 + β / d(V)).

    ``d(V)`` is clamped below at ``d_floor_m`` (one map cell) so that a viewpoint under the robot
    (d = 0) has a large but finite utility; an unreachable viewpoint (d = inf) gets U = −inf and
    is never selected.
    """
    p_v = np.asarray(p_v, dtype=float)
    d = np.maximum(np.asarray(d_m, dtype=float), d_floor_m)
    u = p_v * (1.0 + beta / d)
    return np.where(np.isfinite(d), u, -np.inf)


def segment_rates(viewpoints: list[Viewpoint], distances_m: np.ndarray, speed_mps: float, turn_radps: float,
                  look_s: float, yaw: float | None = None, weight: float = 1.0) -> np.ndarray:
    """[beyond] The rate selection's score of every segment of every viewpoint, shape (V, Q):

        rate(V, θ_q) = M(θ_q) / (d(V) / v + |ψ_q − ψ| / ω + t_look),   M(θ_q) = Σ_{P ∈ S(θ_q)} p(o_τ | P),

    probability per second; M is eq. (6)'s mean × |S(θ_q)| (times ``weight``), ``yaw`` ψ the robot's
    heading [rad] (None: no turning cost). Unreachable viewpoints and empty segments get −inf.
    """
    if not viewpoints:
        return np.zeros((0, 0))
    if any(v.p is None for v in viewpoints):
        raise InputError("viewpoints: not scored (run `objsearch viewpoints score` first)")
    if not (speed_mps > 0 and turn_radps > 0 and look_s >= 0):
        raise InputError(f"robot: speed and turning rate must be > 0 and the time per look >= 0, got "
                         f"{speed_mps}, {turn_radps}, {look_s}")
    from .visibility import wrap_angle

    mass = weight * np.array([[s.p * s.cells for s in v.segments] for v in viewpoints], dtype=float)
    yaws = np.array([s.yaw for s in viewpoints[0].segments])
    turn = np.zeros_like(mass) if yaw is None else np.abs(wrap_angle(yaws[None, :] - yaw))
    seconds = np.asarray(distances_m, dtype=float)[:, None] / speed_mps + turn / turn_radps + look_s
    with np.errstate(invalid="ignore"):
        return np.where(np.isfinite(seconds) & (mass > 0), mass / seconds, -np.inf)


def rate_order(viewpoints: list[Viewpoint], rate: np.ndarray) -> tuple[list[int], np.ndarray, np.ndarray]:
    """Viewpoints by their best segment's rate (:func:`segment_rates`), highest first:
    ``(order, best q per viewpoint, its rate)``. Rates equal to :data:`TIE_DIGITS` significant
    digits (:func:`tie_key`) tie: the best segment is then the lower q, the order the lower id."""
    best_q = tie_argmax(rate, axis=1)
    best_r = rate[np.arange(len(viewpoints)), best_q]
    key = tie_key(best_r)
    return sorted(range(len(viewpoints)), key=lambda k: (-key[k], viewpoints[k].id)), best_q, best_r


def euclidean_distances(viewpoints: list[Viewpoint], x: float, y: float) -> np.ndarray:
    return np.array([math.hypot(v.x - x, v.y - y) for v in viewpoints])


def path_distances(viewpoints: list[Viewpoint], distance_field) -> np.ndarray:
    """d(V) as the path length [m] on the grid, read from a geodesic distance field."""
    return np.array([distance_field[v.row, v.col] for v in viewpoints], dtype=float)


def _grid_graph(passable: np.ndarray, resolution: float):
    """(ids, cells, CSR graph) of the 8-connected grid over ``passable``; diagonals cost √2 cells."""
    from scipy.sparse import coo_matrix

    H, W = passable.shape
    ids = -np.ones((H, W), dtype=np.int64)
    cells = np.flatnonzero(passable)
    ids.ravel()[cells] = np.arange(len(cells))
    rows_i, cols_i, w = [], [], []
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        # shifted views: a holds cell (r, c), b its neighbour (r + dr, c + dc)
        r_lo, r_hi = max(0, -dr), H - max(0, dr)
        c_lo, c_hi = max(0, -dc), W - max(0, dc)
        a = ids[r_lo:r_hi, c_lo:c_hi]
        b = ids[r_lo + dr : r_hi + dr, c_lo + dc : c_hi + dc]
        ok = (a >= 0) & (b >= 0)
        rows_i.append(a[ok])
        cols_i.append(b[ok])
        w.append(np.full(int(ok.sum()), math.hypot(dr, dc) * resolution))
    n = len(cells)
    g = coo_matrix((np.concatenate(w), (np.concatenate(rows_i), np.concatenate(cols_i))), shape=(n, n)).tocsr()
    return ids, cells, g


class _GridGraph:
    """The 8-connected graph of one passable grid, made symmetric once (so Dijkstra runs
    ``directed=True`` and does not re-symmetrise per call), split into connected components so that
    a shortest-path field costs the start's component (one house), not the whole map."""

    def __init__(self, passable: np.ndarray, resolution: float):
        from scipy.sparse.csgraph import connected_components

        self.passable, self.resolution = passable, resolution
        self.ids, self.cells, g = _grid_graph(passable, resolution)
        self.graph = (g + g.T).tocsr()
        _, self.labels = connected_components(self.graph, directed=False)
        self._parts: dict = {}

    def part(self, node: int):
        """(node indices, subgraph, window, flat indices in the window) of the component that holds ``node``."""
        lab = int(self.labels[node])
        if lab not in self._parts:
            nodes = np.flatnonzero(self.labels == lab)
            r, c = np.divmod(self.cells[nodes], self.passable.shape[1])
            window = (slice(int(r.min()), int(r.max()) + 1), slice(int(c.min()), int(c.max()) + 1))
            local = (r - window[0].start) * (window[1].stop - window[1].start) + (c - window[1].start)
            self._parts[lab] = (nodes, self.graph[nodes][:, nodes].tocsr(), window, local)
        return self._parts[lab]


class DistanceField:
    """A shortest-path field over the whole map that stores only the start's component's bounding
    box (inf everywhere else): indexing by ``[row, col]`` or ``[rows, cols]`` slices and
    ``np.asarray`` behave as on the full (H, W) array, at the cost of one house, not the map."""

    def __init__(self, shape: tuple[int, int], window: tuple[slice, slice], values: np.ndarray):
        self.shape, self.window, self.values = tuple(shape), window, values

    def __getitem__(self, key):
        r, c = key
        (r0, r1), (c0, c1) = (self.window[0].start, self.window[0].stop), (self.window[1].start, self.window[1].stop)
        if not isinstance(r, slice) and not isinstance(c, slice):
            r, c = int(r), int(c)
            if r < 0 or c < 0:  # numpy's negative indices count from the end
                r, c = r % self.shape[0], c % self.shape[1]
            return self.values[r - r0, c - c0] if r0 <= r < r1 and c0 <= c < c1 else np.float64(np.inf)
        rs = range(*(r if isinstance(r, slice) else slice(r, r + 1)).indices(self.shape[0]))
        cs = range(*(c if isinstance(c, slice) else slice(c, c + 1)).indices(self.shape[1]))
        if rs.step != 1 or cs.step != 1:
            return np.asarray(self)[key]
        out = np.full((len(rs), len(cs)), np.inf)
        a0, a1 = max(rs.start, r0), min(rs.stop, r1)
        b0, b1 = max(cs.start, c0), min(cs.stop, c1)
        if a1 > a0 and b1 > b0:
            out[a0 - rs.start : a1 - rs.start, b0 - cs.start : b1 - cs.start] = self.values[a0 - r0 : a1 - r0, b0 - c0 : b1 - c0]
        if not isinstance(r, slice):
            out = out[0]
        elif not isinstance(c, slice):
            out = out[:, 0]
        return out

    def __array__(self, dtype=None, copy=None):
        out = np.full(self.shape, np.inf)
        out[self.window] = self.values
        return out if dtype is None else out.astype(dtype)


class _NativeGrid:
    """One passable grid's 8-connected components for the compiled kernel (objsearch/native/gridpath.c):
    labels and bounding boxes, found once; Dijkstra then runs on the start's component's box."""

    def __init__(self, passable: np.ndarray, resolution: float, kernel):
        self.passable, self.resolution, self.kernel = passable, resolution, kernel
        H, W = passable.shape
        self.labels = np.empty((H, W), dtype=np.int32)
        self.boxes = kernel.components(np.ascontiguousarray(passable, dtype=bool), H, W, self.labels)

    def field(self, start: tuple[int, int]) -> DistanceField:
        r0, r1, c0, c1 = self.boxes[int(self.labels[start])]
        window = (slice(r0, r1), slice(c0, c1))
        values = np.empty((r1 - r0, c1 - c0))
        # the weights exactly as _grid_graph computes them: the same floats added in the same order
        self.kernel.dijkstra(np.ascontiguousarray(self.passable[window]), r1 - r0, c1 - c0, start[0] - r0,
                             start[1] - c0, math.hypot(0, 1) * self.resolution, math.hypot(1, 1) * self.resolution, values)
        return DistanceField(self.passable.shape, window, values)


# the last grid seen: a search asks for many distance fields on the same grid, and building its
# graph (or its components) costs more than one Dijkstra
_GRAPH_CACHE: dict = {}


def _graph_for(passable: np.ndarray, resolution: float, kernel=None):
    """The cached :class:`_GridGraph` (scipy) or, given the compiled ``kernel``, :class:`_NativeGrid` of a grid."""
    kind = _GridGraph if kernel is None else _NativeGrid
    g = _GRAPH_CACHE.get("last")
    # the world hands out one read-only grid per robot radius: identity is enough, and cheap
    if g is not None and isinstance(g, kind) and g.resolution == resolution and (
            g.passable is passable or (g.passable.shape == passable.shape and np.array_equal(g.passable, passable))):
        return g
    grid = passable if not passable.flags.writeable else passable.copy()
    g = _GridGraph(grid, resolution) if kernel is None else _NativeGrid(grid, resolution, kernel)
    _GRAPH_CACHE["last"] = g
    return g


def geodesic_distance(passable: np.ndarray, start: tuple[int, int], resolution: float) -> DistanceField:
    """Shortest 8-connected path length [m] from ``start`` to every passable cell (inf elsewhere).

    Dijkstra over the passable cells of the start's connected component only; diagonal steps cost
    √2 cells. The start cell is always treated as passable (the robot is standing on it). The
    components (or graph) of the last grid seen are kept, so repeated calls on one grid only run
    Dijkstra, and so is its last field (asked again from the same start, it is returned as it is).
    The field is a :class:`DistanceField` (index it as an (H, W) array; its values are read-only).

    The compiled kernel (objsearch/native/gridpath.c) gives the same field bit for bit as the
    reference, scipy.sparse.csgraph's ``dijkstra`` on :func:`_grid_graph`'s graph, which runs
    where the kernel is not built or with ``OBJSEARCH_NATIVE=0`` (tests/test_exact_paths.py
    compares them): each distance is the minimum over neighbours of one IEEE addition, which no
    order of the heap changes, so this equality is arithmetic, not an imitation of scipy's order.
    """
    from .native import load

    H, W = passable.shape
    sr, sc = start
    if not (0 <= sr < H and 0 <= sc < W):
        raise InputError(f"start cell {start} lies outside the map")
    passable = np.asarray(passable, dtype=bool)
    if not passable[sr, sc]:
        passable = passable.copy()
        passable[sr, sc] = True
    kernel = load("gridpath")
    g = _graph_for(passable, float(resolution), kernel)
    start = (int(sr), int(sc))
    last = getattr(g, "last_field", None)
    # the search plans from where the robot stands and the simulator then drives from there: the
    # same start twice in a row (12 of the quick start's 24 fields); the field is read-only
    if last is not None and last[0] == start:
        return last[1]
    if kernel is not None:
        field = g.field(start)
    else:
        from scipy.sparse.csgraph import dijkstra

        nodes, sub, window, local = g.part(int(g.ids[sr, sc]))
        start_node = int(np.searchsorted(nodes, g.ids[sr, sc]))
        dist = dijkstra(sub, directed=True, indices=start_node)
        values = np.full((window[0].stop - window[0].start, window[1].stop - window[1].start), np.inf)
        values.ravel()[local] = dist
        field = DistanceField((H, W), window, values)
    field.values.flags.writeable = False
    g.last_field = (start, field)
    return field


@dataclass(frozen=True)
class Selection:
    """The outcome of eq. (7)–(9): every viewpoint's utility, V*, and its best segments θ*."""

    ranking: tuple[tuple[Viewpoint, float, float], ...]  # (viewpoint, d [m], U), best first
    best: Viewpoint | None
    best_segments: tuple[Segment, ...]


def best_segments(v: Viewpoint, sigma: float, mode: str = "relative") -> tuple[Segment, ...]:
    """Eq. (9): θ* = {θ_q of V* : p(θ_q) > σ}, in visiting order (highest probability first).

    ``relative`` (default): the threshold is σ · max_q p(θ_q), so σ ∈ (0, 1] is scale-free and the
    best segment is always kept. ``absolute``: the paper's literal rule, p(θ_q) > σ.

    Ties: probabilities and the threshold are compared on :func:`tie_key` (:data:`TIE_DIGITS`
    significant digits), so a segment within float noise of the threshold is in or out alike on
    every machine, and segments equal to that precision are visited lower q first.
    """
    if mode not in SIGMA_MODES:
        raise InputError(f"sigma mode: expected one of {', '.join(SIGMA_MODES)}, got {mode!r}")
    if not v.segments:
        return ()
    p = tie_key([s.p for s in v.segments])
    top = max(s.p for s in v.segments)
    if mode == "relative":
        if not 0 < sigma <= 1:
            raise InputError(f"sigma: in relative mode it must lie in (0, 1], got {sigma}")
        cut = tie_key(sigma * top)
        chosen = [k for k, s in enumerate(v.segments) if p[k] >= cut and s.p > 0] if top > 0 else []
    else:
        cut = tie_key(sigma)
        chosen = [k for k in range(len(v.segments)) if p[k] > cut]
    return tuple(v.segments[k] for k in sorted(chosen, key=lambda k: (-p[k], v.segments[k].q)))


def check_sigma_can_pass(sigma: float, mode: str, p_max: float, where: str) -> None:
    """Refuse an absolute σ of eq. (9) that no segment can pass: p(θ_q) is a mean of cell
    probabilities (eq. 6), so it never exceeds the map's largest cell ``p_max``, and the search
    would end at once with nothing looked at. Pixel probabilities scale with 1 / |R(r)|."""
    if mode == "absolute" and not sigma < p_max:
        raise InputError(f"sigma: {sigma:g} (absolute) is not below the highest cell probability of {where} "
                         f"({p_max:.3g}), so no segment can pass eq. (9); use --sigma-mode relative or a "
                         f"sigma below {p_max:.3g}")


def utility_order(viewpoints: list[Viewpoint], distances_m: np.ndarray, beta: float,
                  d_floor_m: float) -> tuple[list[int], np.ndarray]:
    """Eq. (7)-(8): indices of ``viewpoints`` by decreasing U(V), ties to the lower id, and U.

    The one ranking behind :func:`select` and the search loop's choice of V*. Utilities equal to
    :data:`TIE_DIGITS` significant digits (:func:`tie_key`) tie, so V* = argmax_V U(V) does not
    depend on the last bits of a sum (a library's order of additions).
    """
    u = utility([v.p for v in viewpoints], distances_m, beta, d_floor_m)
    key = tie_key(u)
    return sorted(range(len(viewpoints)), key=lambda k: (-key[k], viewpoints[k].id)), u


def select(viewpoints: list[Viewpoint], distances_m: np.ndarray, beta: float = DEFAULT_BETA,
           sigma: float = DEFAULT_SIGMA, sigma_mode: str = "relative", d_floor_m: float = 0.05) -> Selection:
    """Eq. (7)–(9) over scored viewpoints; ties (to :data:`TIE_DIGITS` significant digits,
    :func:`tie_key`) broken by lower viewpoint id, then lower segment q."""
    if not math.isfinite(beta) or beta < 0:
        raise InputError(f"beta: must be a non-negative number, got {beta}")
    if any(v.p is None for v in viewpoints):
        raise InputError("viewpoints: not scored (run `objsearch viewpoints score` first)")
    if not viewpoints:
        return Selection((), None, ())
    order, u = utility_order(viewpoints, distances_m, beta, d_floor_m)
    ranking = tuple((viewpoints[k], float(distances_m[k]), float(u[k])) for k in order)
    best = ranking[0][0] if np.isfinite(ranking[0][2]) else None
    segs = best_segments(best, sigma, sigma_mode) if best is not None else ()
    return Selection(ranking, best, segs)
