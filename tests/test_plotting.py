"""Figures drawn by matplotlib: sizes, colours, overlays, atomic writes, same bytes, late import.

Each check reads the written PNG back (matplotlib.image) and asserts what any font renderer would
give: the pixel size for the dpi asked, inferno's end colours where the map is hottest and
coldest, the wedge's colour inside the map and none outside it.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from .conftest import EXAMPLE, write_ascii_map


def _grid(tmp_path, n=10, resolution=1.0):
    from objsearch.mapio import load_map

    return load_map(write_ascii_map(tmp_path, "\n".join(["." * n] * n), resolution=resolution))


def _rgb(path):
    from matplotlib.image import imread

    img = imread(path)  # float RGBA in [0, 1]
    return np.rint(img[:, :, :3] * 255).astype(int), img


def _hot_cold(m):
    """A 10x10 map: cells (1..3, 1..3) at the top of the scale, (6..8, 6..8) at its bottom."""
    from objsearch.probmap import ProbMap

    values = np.zeros((10, 10))
    values[1:4, 1:4] = 2e-2
    values[6:9, 6:9] = 1e-3
    return ProbMap(values, m.info, "cup", None)


def _blend(rgba, under=(1.0, 1.0, 1.0)):
    """A heat colour at HEAT_ALPHA over ``under`` (white: nothing drawn below), as 0..255 ints."""
    from objsearch.plotting import HEAT_ALPHA

    c = np.asarray(rgba[:3]) * HEAT_ALPHA + np.asarray(under) * (1 - HEAT_ALPHA)
    return np.rint(c * 255).astype(int)


def _count(rgb, colour, tol=3):
    return int((np.abs(rgb - np.asarray(colour)).max(axis=2) <= tol).sum())


def test_probability_map_size_and_inferno_ends(tmp_path):
    from matplotlib import colormaps

    from objsearch import plotting

    m = _grid(tmp_path)
    pm = _hot_cold(m)
    sizes = {}
    for dpi in (72, 144):
        info = plotting.plot_probmap(pm, None, tmp_path / f"m{dpi}.png", dpi=dpi)
        rgb, img = _rgb(tmp_path / f"m{dpi}.png")
        assert (img.shape[1], img.shape[0]) == info["size"]
        sizes[dpi] = info["size"]
        # the axes box is square (a square map) and AXES_H_PT high: margins around it in points
        want_w = (plotting._LEFT_PT + plotting.AXES_H_PT + plotting._RIGHT_CBAR_PT) * dpi / 72
        want_h = (plotting._BOTTOM_PT + plotting.AXES_H_PT + plotting._TOP_PT) * dpi / 72
        assert abs(info["size"][0] - want_w) <= 1 and abs(info["size"][1] - want_h) <= 1
        # 9 cells each of a 10-cell-wide axes AXES_H_PT high: their pixels, less the edges
        cells_px = 9 * (plotting.AXES_H_PT * dpi / 72 / 10) ** 2
        inferno = colormaps["inferno"]
        hot, cold = _count(rgb, _blend(inferno(1.0))), _count(rgb, _blend(inferno(0.0)))
        assert 0.8 * cells_px <= hot <= 1.1 * cells_px
        assert 0.8 * cells_px <= cold <= 1.1 * cells_px
        assert info["title"] == "p(cup | cell), all rooms" and info["legend"] == []
        assert len(info["colorbar"]["ticks"]) >= 2 and "p(cup | cell)" in info["colorbar"]["label"]
    assert abs(sizes[144][0] - 2 * sizes[72][0]) <= 1 and abs(sizes[144][1] - 2 * sizes[72][1]) <= 1


def test_log_scale_keeps_the_ends(tmp_path):
    from matplotlib import colormaps

    from objsearch.plotting import plot_probmap

    info = plot_probmap(_hot_cold(_grid(tmp_path)), None, tmp_path / "log.png", dpi=72, log=True)
    rgb, _ = _rgb(tmp_path / "log.png")
    assert _count(rgb, _blend(colormaps["inferno"](1.0))) > 500
    assert _count(rgb, _blend(colormaps["inferno"](0.0))) > 500
    assert len(info["colorbar"]["ticks"]) >= 2  # 1e-3..2e-2: the decade 1e-2 and 2, 5 times


def test_same_inputs_same_bytes_and_no_software_entry(tmp_path):
    from objsearch.plotting import plot_probmap, plot_world
    from objsearch.world import load_world

    pm = _hot_cold(_grid(tmp_path))
    plot_probmap(pm, None, tmp_path / "a.png", dpi=60)
    plot_probmap(pm, None, tmp_path / "b.png", dpi=60)
    a = (tmp_path / "a.png").read_bytes()
    assert a == (tmp_path / "b.png").read_bytes() and b"Software" not in a and b"atplotlib" not in a
    w = load_world(EXAMPLE)
    plot_world(w, tmp_path / "w1.png", dpi=50)
    plot_world(w, tmp_path / "w2.png", dpi=50)
    assert (tmp_path / "w1.png").read_bytes() == (tmp_path / "w2.png").read_bytes()


def test_a_failed_write_leaves_no_file(tmp_path, monkeypatch):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from objsearch.errors import OutputExistsError
    from objsearch.plotting import plot_probmap

    pm = _hot_cold(_grid(tmp_path))
    out = tmp_path / "out"

    def half_then_fail(self, filename, **kwargs):
        with open(filename, "wb") as fh:
            fh.write(b"\x89PNG half")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(FigureCanvasAgg, "print_png", half_then_fail)
    with pytest.raises(OSError, match="No space left"):
        plot_probmap(pm, None, out / "m.png", dpi=40)
    assert list(out.iterdir()) == []
    monkeypatch.undo()
    (out / "m.png").write_bytes(b"old")
    with pytest.raises(OutputExistsError, match="m.png: exists"):
        plot_probmap(pm, None, out / "m.png", dpi=40, overwrite=False)
    assert [p.name for p in out.iterdir()] == ["m.png"] and (out / "m.png").read_bytes() == b"old"


def test_selection_overlay_shows_start_wedge_in_legend_and_clips_it_to_the_map(tmp_path):
    """A selection's ``from`` is the start marker; the best segment's wedge has a legend entry and
    stops at the map's edge even where the axes go on."""
    from objsearch.plotting import Plot, draw_overlays

    m = _grid(tmp_path)  # 10 m x 10 m, 1 m cells, free
    plot = Plot((-3.0, 13.0, -3.0, 13.0), dpi=72, colorbar=False)
    plot.raster(m)  # free cells: white
    sel = {"from": [2.0, 5.0, 0.0], "best": {"x": 8.0, "y": 5.0},
           "best_segments": [{"yaw": 0.0}]}  # the wedge: 0.8..3.5 m east of (8, 5), past x = 10
    draw_overlays(plot, [sel])
    info = plot.save(tmp_path / "sel.png", "a selection")
    assert info["legend"] == ["segment looked at", "best viewpoint V*", "start"]
    rgb, img = _rgb(tmp_path / "sel.png")
    H = img.shape[0]

    def at(x, y):
        u, v = plot.ax.transData.transform((x, y))
        return rgb[int(H - v), int(u)]

    fill = np.rint((np.array([0.0, 0.898, 1.0]) * 0.25 + 0.75) * 255).astype(int)  # the wedge over white
    assert np.abs(at(9.5, 5.0) - fill).max() <= 3  # inside the map
    assert at(11.0, 5.0).tolist() == [255, 255, 255]  # outside it: clipped
    assert np.abs(at(2.0, 5.0) - [0x76, 0xFF, 0x03]).max() <= 3  # the start marker's centre


def test_episode_overlays_mark_the_start_the_truth_and_the_path(tmp_path):
    from objsearch.plotting import episode_overlays, plot_probmap
    from objsearch.probmap import ProbMap
    from objsearch.simulation import Placement
    from objsearch.world import load_world

    w = load_world(EXAMPLE)
    rec = {"path": [[5.2, 1.0], [6.0, 1.0]], "found": False}
    ov = episode_overlays(rec, [], Placement("cup", 6.9, 0.85))
    values = np.where(w.room_labels >= 0, 1.0, 0.0) * np.linspace(1e-4, 3e-4, w.room_labels.shape[1])[None, :]
    info = plot_probmap(ProbMap(values, w.map.info, "cup", None), w, tmp_path / "e.png", overlays=ov, dpi=100)
    assert sorted(info["legend"]) == ["cup (truth)", "path", "start"]
    # ticks read 2.0 with 1e-4 above the bar, not 0.00020 (issue #17)
    assert info["colorbar"]["offset"] == "1e\u22124" and "2.0" in info["colorbar"]["ticks"]
    rgb, _ = _rgb(tmp_path / "e.png")
    assert _count(rgb, [0x76, 0xFF, 0x03], 8) > 20  # start
    assert _count(rgb, [0xFF, 0x17, 0x44], 8) > 20  # truth


def test_importing_plotting_imports_no_matplotlib():
    code = ("import sys, objsearch.plotting, objsearch_cli.main; "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('matplotlib', 'PIL')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
