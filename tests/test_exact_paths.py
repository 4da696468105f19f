"""Paths: the compiled grid Dijkstra (objsearch/native/gridpath.c) against
scipy.sparse.csgraph's, the same cells reachable and every distance within ``PATH_RTOL``; the
eq.-(2) Gaussian and the clearance masks (scipy.ndimage) against the formulas worked by hand or by
brute force."""

from __future__ import annotations

import math

import numpy as np
import pytest

from objsearch.native import load
from objsearch.paths import _GRAPH_CACHE, geodesic_distance

from .conftest import EXAMPLE


@pytest.fixture(scope="module")
def house():
    from objsearch.world import load_world

    return load_world(EXAMPLE)


def both_fields(monkeypatch, passable, start, resolution):
    """(scipy's field, the kernel's field) of geodesic_distance."""
    if load("gridpath") is None:
        pytest.skip("objsearch.native.gridpath is not built")
    _GRAPH_CACHE.clear()
    monkeypatch.setenv("OBJSEARCH_NATIVE", "0")
    want = geodesic_distance(passable, start, resolution)
    monkeypatch.setenv("OBJSEARCH_NATIVE", "1")
    got = geodesic_distance(passable, start, resolution)
    return want, got


#: distances of the kernel against scipy's: each is a sum of a few hundred steps of 1 or √2 cells,
#: whose round-off (~1e-14 relative) is far below a cell; a wrong path is off by a whole step
PATH_RTOL = 1e-12


def assert_same_field(want, got):
    assert got.shape == want.shape and got.window == want.window
    assert got.values.dtype == np.float64 and got.values.shape == want.values.shape
    for a, b in ((got.values, want.values), (np.asarray(got), np.asarray(want))):
        np.testing.assert_array_equal(np.isinf(a), np.isinf(b))  # the same cells unreachable
        np.testing.assert_allclose(a, b, rtol=PATH_RTOL, atol=0)


@pytest.mark.parametrize("radius", [0.0, 0.2, 0.35])
def test_kernel_field_equals_scipy_on_the_house(monkeypatch, house, radius):
    passable = house.passable(radius)
    cells = np.argwhere(passable)
    rng = np.random.default_rng(int(radius * 100))
    starts = [tuple(int(v) for v in cells[k]) for k in rng.choice(len(cells), 4, replace=False)]
    starts.append(tuple(int(v) for v in np.argwhere(~passable)[0]))  # a wall cell: made passable for the robot
    longest = 0.0
    for start in starts:
        want, got = both_fields(monkeypatch, passable, start, house.map.info.resolution)
        assert_same_field(want, got)
        longest = max(longest, float(np.max(got.values[np.isfinite(got.values)])))
    # the long paths of the house are sums of hundreds of steps: equal bits are not a coincidence
    assert longest > 5.0


@pytest.mark.parametrize("seed", range(40))
def test_kernel_field_equals_scipy_on_random_grids(monkeypatch, seed):
    rng = np.random.default_rng(seed)
    H, W = (int(v) for v in rng.integers(1, 40, 2))
    passable = rng.random((H, W)) < rng.uniform(0.2, 0.95)  # from many small components to one
    if seed % 5 == 0:
        passable[:, W // 2] = False  # a wall: two components side by side
    start = (int(rng.integers(H)), int(rng.integers(W)))
    if seed % 4 == 1:
        start = (0, W - 1)  # a corner
    if seed % 7 == 2:
        passable[start] = False  # standing on an obstacle
    resolution = float(rng.choice([0.025, 0.05, 0.1, 0.3, 1.0]))
    want, got = both_fields(monkeypatch, passable, start, resolution)
    assert_same_field(want, got)


@pytest.mark.parametrize("grid, start", [
    (np.ones((1, 1), bool), (0, 0)), (np.zeros((1, 1), bool), (0, 0)), (np.zeros((3, 4), bool), (1, 2)),
    (np.ones((1, 9), bool), (0, 4)), (np.ones((9, 1), bool), (8, 0)), (np.eye(6, dtype=bool), (5, 5)),
    (np.ones((7, 7), bool), (3, 3)),
])
def test_kernel_field_equals_scipy_on_small_cases(monkeypatch, grid, start):
    want, got = both_fields(monkeypatch, grid, start, 0.05)
    assert_same_field(want, got)


def test_kernel_field_by_hand():
    """A 3 x 3 grid of 1 m cells from a corner, with and without its centre: a diagonal step costs
    math.hypot(1, 1), the sums are made step by step from the start."""
    kernel = load("gridpath")
    if kernel is None:
        pytest.skip("objsearch.native.gridpath is not built")
    out = np.empty((3, 3))
    grid = np.ones((3, 3), bool)
    grid[1, 1] = False
    s = math.hypot(1, 1)
    assert kernel.dijkstra(grid, 3, 3, 0, 0, 1.0, s, out) == 8
    # diagonal steps pass the hole's corners, as _grid_graph's edges do
    np.testing.assert_array_equal(out, [[0, 1, 2], [1, np.inf, 1 + s], [2, 1 + s, (1 + s) + 1]])
    grid[1, 1] = True
    kernel.dijkstra(grid, 3, 3, 0, 0, 1.0, s, out)
    np.testing.assert_array_equal(out, [[0, 1, 2], [1, s, s + 1], [2, s + 1, s + s]])
    labels = np.empty((3, 3), np.int32)
    grid = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 0]], bool)
    assert kernel.components(grid, 3, 3, labels) == [(0, 2, 0, 2)]  # diagonal neighbours connect
    grid[1, 1], grid[2, 2] = False, True
    assert kernel.components(grid, 3, 3, labels) == [(0, 1, 0, 1), (2, 3, 2, 3)]
    np.testing.assert_array_equal(labels, [[0, -1, -1], [-1, -1, -1], [-1, -1, 1]])


def test_kernel_refuses_bad_buffers():
    kernel = load("gridpath")
    if kernel is None:
        pytest.skip("objsearch.native.gridpath is not built")
    grid, out = np.ones((4, 5), bool), np.empty((4, 5))
    frozen = np.empty((4, 5))
    frozen.flags.writeable = False
    cases = [  # (the message's words, the arguments)
        ("passable: expected 4 x 6", (grid, 4, 6, 0, 0, 1.0, 1.5, np.empty((4, 6)))),  # the grid is not h x w
        ("passable: expected 4 x 5", (grid.astype(np.float64), 4, 5, 0, 0, 1.0, 1.5, out)),  # not bytes
        ("out: expected 20", (grid, 4, 5, 0, 0, 1.0, 1.5, np.empty((4, 5), np.float32))),  # not float64
        ("out: expected 20", (grid, 4, 5, 0, 0, 1.0, 1.5, np.empty((4, 4)))),  # the wrong size
        ("outside", (grid, 4, 5, 4, 0, 1.0, 1.5, out)),
        ("outside", (grid, 4, 5, 0, -1, 1.0, 1.5, out)),
        ("step costs", (grid, 4, 5, 0, 0, 0.0, 1.5, out)),  # a step costs nothing
        ("step costs", (grid, 4, 5, 0, 0, 1.0, math.inf, out)),
        ("step costs", (grid, 4, 5, 0, 0, math.nan, 1.5, out)),
        ("grid shape", (grid, 0, 5, 0, 0, 1.0, 1.5, out)),
        ("contiguous", (grid[:, ::2], 4, 3, 0, 0, 1.0, 1.5, np.empty((4, 3)))),  # numpy's own refusal
        ("read-only", (grid, 4, 5, 0, 0, 1.0, 1.5, frozen)),  # numpy's own refusal
    ]
    for words, args in cases:
        with pytest.raises(ValueError, match=words):
            kernel.dijkstra(*args)
    with pytest.raises(TypeError):
        kernel.dijkstra([True] * 20, 4, 5, 0, 0, 1.0, 1.5, out)  # no buffer
    with pytest.raises(ValueError, match="labels: expected 20"):
        kernel.components(grid, 4, 5, np.empty((4, 5), np.int64))
    with pytest.raises(ValueError, match="passable: expected 5 x 5"):
        kernel.components(grid, 5, 5, np.empty((5, 5), np.int32))


def test_gaussian_spread_by_hand():
    """One unit impulse, σ = 1 cell (scipy truncates at 4 σ): the outer product of the 9 normalised
    weights exp(-x²/2) / Σ, zero beyond 4 cells; next to a wall the mass it moves off the support
    comes back by renormalising (the sum stays 1)."""
    from objsearch.probmap import gaussian_spread

    image = np.zeros((11, 11))
    image[5, 5] = 1.0
    support = np.ones(image.shape, bool)
    w = np.exp(-0.5 * np.arange(-4, 5) ** 2)
    w /= w.sum()
    got = gaussian_spread(image, support, 1.0)
    # to round-off: 9 terms per axis, whatever order scipy adds them in
    np.testing.assert_allclose(got[1:10, 1:10], np.outer(w, w), rtol=1e-13)
    assert got[[0, 10], :].sum() == 0 and got[:, [0, 10]].sum() == 0
    np.testing.assert_array_equal(gaussian_spread(image, support, 0.0), image)  # σ = 0: no blur
    support[:, 7:] = False  # a wall two cells east of the impulse
    got = gaussian_spread(image, support, 1.0)
    assert not got[:, 7:].any() and got.sum() == pytest.approx(1.0, rel=1e-14)
    inside = np.outer(w, w)[:, :6]  # columns 1..6 of the blur, rescaled by the mass kept
    np.testing.assert_allclose(got[1:10, 1:7], inside / inside.sum(), rtol=1e-13)


def brute_within(mask, resolution, limit):
    """Cells within ``limit`` metres of a True cell: every pair of cells, centre to centre."""
    H, W = mask.shape
    rr, cc = np.nonzero(mask)
    out = np.zeros((H, W), bool)
    for r in range(H):
        for c in range(W):
            out[r, c] = bool(rr.size) and any(
                math.sqrt((r - a) ** 2 + (c - b) ** 2) * resolution <= limit for a, b in zip(rr, cc))
    return out


@pytest.mark.parametrize("seed", range(12))
def test_within_distance_by_brute_force(seed):
    from objsearch.world import within_distance

    rng = np.random.default_rng(seed)
    shape = tuple(int(v) for v in rng.integers(1, 16, 2))
    mask = rng.random(shape) < float(rng.choice([0.02, 0.1, 0.4]))
    if not mask.any():
        mask[tuple(int(rng.integers(n)) for n in shape)] = True
    resolution = float(rng.choice([0.025, 0.05, 0.1, 0.3]))
    limit = float(rng.choice([0.0, 0.05, 0.15 + 1e-9, 0.18, 0.35, rng.uniform(0.0, 1.0)]))
    np.testing.assert_array_equal(within_distance(mask, resolution, limit), brute_within(mask, resolution, limit))


def test_within_distance_on_the_rim():
    """Limits exactly on a cell's distance: sqrt(5) * 0.1 is in, one ulp less is not (the square
    root of an integer, correctly rounded, times the resolution: the same float everywhere)."""
    from objsearch.world import within_distance

    mask = np.zeros((9, 9), bool)
    mask[4, 4] = True
    for limit in (math.sqrt(5) * 0.1, np.nextafter(math.sqrt(5) * 0.1, 0), 0.3, 0.3 - 1e-12, 0.1, 0.0):
        np.testing.assert_array_equal(within_distance(mask, 0.1, limit), brute_within(mask, 0.1, limit))
    assert within_distance(mask, 0.1, math.sqrt(5) * 0.1)[4 + 1, 4 + 2]
    assert not within_distance(mask, 0.1, np.nextafter(math.sqrt(5) * 0.1, 0))[4 + 1, 4 + 2]
    assert within_distance(mask, 0.1, 0.1).sum() == 5  # the cell and its 4 neighbours
    assert not within_distance(np.zeros((5, 5), bool), 0.1, 1.0).any()  # nothing to be near


@pytest.mark.parametrize("resolution", [0.05, 0.03, 0.1])
def test_world_opaque_and_passable_equal_the_distance_transform(tmp_path, resolution):
    """The house's map at its own and other resolutions (same grid, another scale), several radii."""
    from scipy.ndimage import distance_transform_edt

    from objsearch.world import World, load_world

    house = load_world(EXAMPLE)
    if resolution != house.map.info.resolution:
        import dataclasses

        info = dataclasses.replace(house.map.info, resolution=resolution)
        house = World(dataclasses.replace(house.map, info=info), house.rooms, house.objects, house.home, house.path)
        house.__dict__["object_mask"] = load_world(EXAMPLE).object_mask  # the same cells under objects
    objects, free = house.object_mask, house.map.free
    near = distance_transform_edt(~objects) * resolution <= house.FOOTPRINT_MARGIN_M + 1e-9
    np.testing.assert_array_equal(house.opaque, (house.map.occupied | house.map.unknown) & ~near)
    clearance = distance_transform_edt(free & ~objects) * resolution
    np.testing.assert_array_equal(house.clearance_m, clearance)
    for radius in (0.0, 0.05, 0.18, 0.2, 0.25, 0.35, 0.6):
        want = free & ~objects if radius <= 0 else clearance > radius
        got = house.passable(radius)
        assert want.any() and not want.all()
        np.testing.assert_array_equal(got, want)


def test_passable_on_a_map_without_obstacles():
    """Every cell free and no object: every cell is passable, at any radius (the distance
    transform, with no background, would measure from a phantom cell above the map)."""
    from objsearch.mapio import MapInfo, OccupancyMap
    from objsearch.world import World

    info = MapInfo(12, 9, 0.05, 0.0, 0.0, 0.0)
    grid = np.zeros((9, 12), dtype=np.int8)
    world = World(OccupancyMap(info, grid), [], [], None, None)
    for radius in (0.0, 0.2, 1.0):
        assert world.passable(radius).all()
    assert not world.opaque.any()


@pytest.mark.parametrize("seed", range(20))
def test_mask_union_is_numpys_union_and_difference(seed):
    """search._union (a mask) against np.union1d / np.setdiff1d, dtype included."""
    from objsearch.search import _union

    rng = np.random.default_rng(seed)
    size = int(rng.integers(1, 500))
    a = np.unique(rng.integers(0, size, int(rng.integers(0, 300)))).astype(np.int64)
    b = rng.integers(0, size, int(rng.integers(0, 300))).astype(np.int32 if seed % 2 else np.int64)  # repeats, unsorted
    for got, want in ((_union(size, a, b), np.union1d(a, b).astype(np.int64)),
                      (_union(size, b, minus=a), np.setdiff1d(b, a).astype(np.int64)),
                      (_union(size, a), a)):
        assert got.dtype == np.int64
        np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("native", ["0", "1"])
def test_the_last_field_is_kept_read_only(monkeypatch, house, native):
    if native == "1" and load("gridpath") is None:
        pytest.skip("objsearch.native.gridpath is not built")
    monkeypatch.setenv("OBJSEARCH_NATIVE", native)
    _GRAPH_CACHE.clear()
    passable = house.passable(0.2)
    a, b = (tuple(int(v) for v in c) for c in np.argwhere(passable)[[0, 500]])
    first = geodesic_distance(passable, a, 0.05)
    assert geodesic_distance(passable, a, 0.05) is first  # asked again from the same start
    with pytest.raises(ValueError):
        first.values[0, 0] = 1.0  # shared, so nobody may change it
    other = geodesic_distance(passable, b, 0.05)
    assert other is not first and other[b] == 0 and other[a] > 0
    again = geodesic_distance(passable, a, 0.05)
    assert again is not first and np.array_equal(again.values, first.values)
