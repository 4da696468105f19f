"""Shortest paths on the occupancy grid: the robot's drive and eq. (7)'s d(V) as a path length.

An 8-connected grid over the cells the robot's centre can occupy (robot radius kept), diagonal
steps √2 cells long, solved by Dijkstra from the robot's cell: scipy.sparse.csgraph, or the
compiled bucket-queue kernel objsearch/native/gridpath.c where it is built (the same distances:
each is a minimum over single additions, so no queue order changes it; tests/test_exact_paths.py).
"""

from __future__ import annotations

import math

import numpy as np

from .errors import InputError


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


