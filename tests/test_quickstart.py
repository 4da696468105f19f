"""The quick start's costs (issue #18) without changing its results: worlds are rasterised without
matplotlib, exactly as matplotlib's ``Path.contains_points`` did; the figures are drawn without
matplotlib and stay legible (colour bar, title, legend, start marker)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from .conftest import EXAMPLE


def _mpl_inside(tx, ty, vx, vy):
    from matplotlib.path import Path

    return Path(np.column_stack([vx, vy])).contains_points(np.column_stack([tx, ty]))


def test_points_in_polygon_is_matplotlibs_contains_points_on_and_off_the_edges():
    from objsearch.world import points_in_polygon

    rng = np.random.default_rng(3)
    gx, gy = np.meshgrid(np.arange(-3, 13, dtype=float), np.arange(-3, 13, dtype=float))
    tx, ty = gx.ravel(), gy.ravel()
    checked = on_edge = 0
    for trial in range(300):
        n = int(rng.integers(3, 9))
        # vertices on the grid of test points (edges through cell centres, horizontal and vertical
        # edges along rows of them), on half cells, and anywhere: every tie the crossings test has
        v = [rng.integers(0, 10, (n, 2)).astype(float), rng.integers(0, 20, (n, 2)) / 2.0,
             rng.uniform(-1, 11, (n, 2))][trial % 3]
        if trial % 7 == 0:
            v = np.vstack([v, v[:1]])  # closed explicitly: a zero-length closing edge
        got = points_in_polygon(tx, ty, v[:, 0], v[:, 1])
        assert (got == _mpl_inside(tx, ty, v[:, 0], v[:, 1])).all(), v
        checked += got.sum()
        on_edge += trial % 3 == 0
    assert checked > 1000 and on_edge  # the comparison saw insides, and grid-aligned polygons
    # fewer than 3 vertices enclose nothing, as in matplotlib
    assert not points_in_polygon(tx, ty, [0.0, 5.0], [0.0, 5.0]).any()
    # a hand-checked square [0, 2] x [0, 2]: inside (1, 1); outside (3, 1)
    assert points_in_polygon([1.0, 3.0], [1.0, 1.0], [0, 2, 2, 0], [0, 0, 2, 2]).tolist() == [True, False]


def test_example_world_rasterises_as_with_matplotlib():
    from objsearch.mapio import world_to_fractional_cell
    from objsearch.world import load_world

    w = load_world(EXAMPLE)
    for poly, fp in [(r.polygon, f) for r, f in zip(w.rooms, w.room_footprints)] + \
                    [(o.footprint, f) for o, f in zip(w.objects, w.object_footprints)]:
        pts = np.asarray(poly, dtype=float)
        rows, cols = world_to_fractional_cell(w.map.info, pts[:, 0], pts[:, 1])
        rr, cc = np.mgrid[fp.row0: fp.row0 + fp.mask.shape[0], fp.col0: fp.col0 + fp.mask.shape[1]]
        assert (fp.mask.ravel() == _mpl_inside(cc.ravel(), rr.ravel(), cols, rows)).all()
        assert fp.mask.any()


def _modules_after(code):
    probe = code + "; print(sorted({m.split('.')[0] for m in sys.modules} & {'matplotlib', 'cv2', 'pandas', 'torch'}))"
    return subprocess.run([sys.executable, "-c", "import sys; " + probe], capture_output=True, text=True,
                          check=True).stdout.strip()


def test_loading_a_world_imports_no_matplotlib():
    assert _modules_after(f"from objsearch.world import load_world; w = load_world({str(EXAMPLE)!r}); "
                          "w.room_footprints; w.object_footprints; w.room_labels") == "[]"
