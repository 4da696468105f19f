"""objsearch/paths.py: shortest paths on tiny grids by hand, through the kernel and through scipy."""

from __future__ import annotations

import math

import numpy as np
import pytest

from objsearch import paths


@pytest.fixture(params=["native", "scipy"])
def backend(request, monkeypatch):
    if request.param == "scipy":
        monkeypatch.setenv("OBJSEARCH_NATIVE", "0")
    paths._GRAPH_CACHE.clear()
    yield request.param
    paths._GRAPH_CACHE.clear()


def test_a_line_and_a_diagonal_by_hand(backend):
    g = np.ones((3, 4), dtype=bool)
    f = np.asarray(paths.geodesic_distance(g, (0, 0), 0.5))
    # (r, c): max(r, c) - min(r, c) straight steps and min(r, c) diagonal ones, 0.5 m a cell
    want = np.array([[0.5 * (max(r, c) - min(r, c) + math.sqrt(2) * min(r, c)) for c in range(4)] for r in range(3)])
    assert np.allclose(f, want, rtol=1e-12)


def test_each_start_gets_its_own_field_and_each_resolution_its_own_graph(backend):
    g = np.ones((1, 5), dtype=bool)
    assert list(np.asarray(paths.geodesic_distance(g, (0, 0), 1.0))[0]) == [0, 1, 2, 3, 4]
    assert list(np.asarray(paths.geodesic_distance(g, (0, 4), 1.0))[0]) == [4, 3, 2, 1, 0]
    assert list(np.asarray(paths.geodesic_distance(g, (0, 4), 0.5))[0]) == [2, 1.5, 1, 0.5, 0]
    assert list(np.asarray(paths.geodesic_distance(g, (0, 0), 0.5))[0]) == [0, 0.5, 1, 1.5, 2]


def test_a_start_on_a_blocked_cell_is_where_the_robot_stands(backend):
    # the robot's cell is always passable: from the wall cell (0, 2) both sides are reachable
    g = np.array([[True, True, False, True, True]])
    f = np.asarray(paths.geodesic_distance(g, (0, 2), 1.0))
    assert list(f[0]) == [2, 1, 0, 1, 2]
    # from (0, 0) the wall cuts the line
    f = np.asarray(paths.geodesic_distance(g, (0, 0), 1.0))
    assert list(f[0][:2]) == [0, 1] and np.isinf(f[0][2:]).all()
