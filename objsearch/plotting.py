"""Figures: worlds and probability heat maps, drawn by matplotlib (Agg).

matplotlib is imported by the functions that draw (:func:`_plt`), never when this module is: the
command line's ``--help`` and the library's imports stay free of it. A heat map is the occupancy
grid in grey (``imshow``, the ``gray`` colour map), the probability over it in ``inferno``
(``Normalize`` or ``LogNorm``, cells <= 0 left out) with a colour bar, the rooms and mapped
objects, the overlays of :func:`draw_overlays` and a scale bar. A camera segment is drawn as the
cells it sees in line of sight (:func:`segment_patch`, the library's visibility code), so it stops
at walls and at the map's edge. Labels are placed last, when their sizes are known
(:meth:`Plot.place_labels`). The layout is fixed (no ``bbox_inches="tight"``,
which draws every figure twice) and the PNG carries no software or date field, so the same inputs
write the same bytes.
"""

from __future__ import annotations

import math

import numpy as np

from .fileio import atomic_path

#: largest axes box [pt]; the axes take the rooms' aspect within it
AXES_W_PT, AXES_H_PT = 420.0, 310.0
FRAME_MARGIN_M = 0.6  # [m] around the rooms
#: heat-map opacity over the occupancy grey (the map stays readable under it)
HEAT_ALPHA = 0.85
#: the colour map of every heat map: perceptually uniform and legible in grey print
CMAP = "inferno"
#: occupancy on matplotlib's ``gray`` map (0 black .. 1 white): unknown, free, occupied
GREY_UNKNOWN, GREY_FREE, GREY_OCCUPIED = 0.8, 1.0, 0.15
#: margins around the axes [pt]: left (tick labels, "y [m]"), bottom, top (title), right with and
#: without a colour bar (bar, its tick labels and its two-line label)
_LEFT_PT, _BOTTOM_PT, _TOP_PT, _RIGHT_PT, _RIGHT_CBAR_PT = 52.0, 40.0, 30.0, 14.0, 104.0
#: PNG options: zlib level 1 (a third of level 6's time, files ~20 % larger); no "Software" entry
_PNG = {"format": "png", "metadata": {"Software": None}, "pil_kwargs": {"compress_level": 1}}


def _plt():
    """matplotlib.pyplot on the Agg backend (no display needed), imported on first use."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path, dpi, overwrite, bottom=0.08, left=0.08):
    """Write a matplotlib chart (benchmark, tuning) as PNG through :func:`atomic_path` and close it."""
    plt = _plt()
    try:
        # fixed margins, one draw: bbox_inches="tight" draws every figure twice to measure it
        fig.subplots_adjust(left=left, right=0.98, bottom=bottom, top=0.94)
        with atomic_path(path, overwrite=overwrite) as tmp:
            fig.savefig(tmp, dpi=dpi, **_PNG)
    finally:
        plt.close(fig)


def view_window(world) -> tuple[slice, slice]:
    """The cells shown around the rooms: images are cut to them, so drawing costs the house, not
    the map."""
    return world.room_box(None, int(math.ceil(FRAME_MARGIN_M / world.map.info.resolution)) + 1)


def frame_limits(world=None, info=None) -> tuple[float, float, float, float]:
    """(x0, x1, y0, y1) [m] shown: the rooms' cells plus FRAME_MARGIN_M, or the whole map."""
    if world is not None:
        info = world.map.info
        win = view_window(world)
        rows, cols = np.nonzero(world.room_labels[win] >= 0)
        if rows.size:
            from .mapio import cell_to_world

            xs, ys = cell_to_world(info, rows + win[0].start, cols + win[1].start)
            m = FRAME_MARGIN_M
            return float(xs.min() - m), float(xs.max() + m), float(ys.min() - m), float(ys.max() + m)
    x0, y0, x1, y1 = info.bounds
    return float(x0), float(x1), float(y0), float(y1)


def _map_transform(ax, info):
    """Data transform of the map's own frame (x along its columns, y along its rows, origin at the
    lower-left pixel's corner): the axes' own when the map's yaw is 0."""
    if info.origin_yaw == 0.0:
        return ax.transData
    from matplotlib.transforms import Affine2D

    return Affine2D().rotate_around(info.origin_x, info.origin_y, info.origin_yaw) + ax.transData


def _overlap(a, b) -> bool:
    """Whether two display boxes overlap (touching is not overlapping)."""
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


def _text_box(text, renderer):
    """A text's display box with its background box's padding (``boxstyle`` pad, in font sizes)."""
    box = text.get_window_extent(renderer)
    patch = text.get_bbox_patch()
    if patch is None:
        return box
    from matplotlib.transforms import Bbox

    pad = patch.get_boxstyle().pad * text.get_fontsize() * text.figure.dpi / 72.0
    return Bbox.from_extents(box.x0 - pad, box.y0 - pad, box.x1 + pad, box.y1 + pad)


class Plot:
    """One matplotlib figure: an axes in metres (equal aspect, ``limits`` = (x0, x1, y0, y1))
    sized from the limits, with a colour bar's axes to its right when ``colorbar``.

    Layers are added in the order they should stack (:meth:`z` hands out increasing zorders);
    :meth:`label` gives each legend label once. :meth:`save` writes the PNG and returns what was
    drawn (title, legend labels, colour-bar ticks, size in pixels), for tests and callers.
    """

    def __init__(self, limits, dpi=150, colorbar=False):
        import matplotlib

        matplotlib.use("Agg")  # pyplot, if a caller imports it, draws as this figure does
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        self.x0, self.x1, self.y0, self.y1 = limits
        dx, dy = self.x1 - self.x0, self.y1 - self.y0
        pt_per_m = min(AXES_W_PT / dx, AXES_H_PT / dy)
        aw, ah = dx * pt_per_m, dy * pt_per_m
        right = _RIGHT_CBAR_PT if colorbar else _RIGHT_PT
        W, H = _LEFT_PT + aw + right, _BOTTOM_PT + ah + _TOP_PT
        # a Figure, not pyplot's: nothing to close, nothing kept by the pyplot state machine
        self.fig = Figure(figsize=(W / 72.0, H / 72.0), dpi=dpi)
        FigureCanvasAgg(self.fig)
        self.ax = self.fig.add_axes((_LEFT_PT / W, _BOTTOM_PT / H, aw / W, ah / H))
        self.ax.set_xlim(self.x0, self.x1)
        self.ax.set_ylim(self.y0, self.y1)
        self.ax.set_aspect("equal", adjustable="box")
        self.ax.set_xlabel("x [m]")
        self.ax.set_ylabel("y [m]")
        self.cax = self.cbar = None
        if colorbar:  # 90 % of the axes' height, centred, 14 pt to their right
            bar_w = max(10.0, 0.9 * ah / 20)
            self.cax = self.fig.add_axes(((_LEFT_PT + aw + 14.0) / W, (_BOTTOM_PT + 0.05 * ah) / H, bar_w / W, 0.9 * ah / H))
        self.labels: list[str] = []
        self.extent = None  # the map's outline (a patch), once a raster is drawn: overlays are clipped to it
        #: (MapInfo, opaque (H, W) bool) of the map drawn: camera segments are cut to line of sight on it
        self.grid = None
        #: texts that stay where drawn (room names) and labels that move to avoid them (objects)
        self.fixed_texts: list = []
        self.movable_texts: list = []
        self.marks: list[tuple[float, float, float]] = []  # markers labels keep off: x, y [m], size [pt]
        self._z = 0.0
        self.info: dict = {}

    def z(self) -> float:
        self._z += 1.0
        return self._z

    def label(self, name):
        """``name`` the first time (a legend entry), matplotlib's no-legend label after."""
        if name is None or name in self.labels:
            return "_nolegend_"
        self.labels.append(name)
        return name

    def raster(self, omap=None, values=None, info=None, norm=None, window=None):
        """The occupancy grid in grey and/or a heat map of ``values`` (cells <= 0 left out) with
        ``norm`` (vmin, vmax, log), over the cells of ``window`` (the whole map when None)."""
        from matplotlib.colors import LogNorm, Normalize
        from matplotlib.patches import Rectangle

        info = omap.info if omap is not None else info
        if window is None:
            window = (slice(0, info.height), slice(0, info.width))
        r0, r1 = window[0].start, window[0].stop
        c0, c1 = window[1].start, window[1].stop
        res = info.resolution
        # the window's edges in the map's frame: row 0 is the top of the image
        ext = (info.origin_x + c0 * res, info.origin_x + c1 * res,
               info.origin_y + (info.height - r1) * res, info.origin_y + (info.height - r0) * res)
        tr = _map_transform(self.ax, info)
        self.extent = Rectangle((info.origin_x, info.origin_y), info.width * res, info.height * res, transform=tr)
        common = {"origin": "upper", "extent": ext, "interpolation": "nearest", "transform": tr, "resample": False}
        if omap is not None:
            if self.grid is None:
                self.grid = (info, omap.occupied | omap.unknown)
            # the grey levels' legend entries: patches of no size, drawn nowhere but in the legend
            for grey, name in ((GREY_OCCUPIED, "wall or obstacle (map)"), (GREY_UNKNOWN, "not mapped")):
                self.ax.add_patch(Rectangle((self.x0, self.y0), 0, 0, facecolor=str(grey), edgecolor="0.5",
                                            linewidth=0.5, label=self.label(name)))
            grey = np.full((r1 - r0, c1 - c0), GREY_UNKNOWN)
            grey[omap.free[window]] = GREY_FREE
            grey[omap.occupied[window]] = GREY_OCCUPIED
            self.ax.imshow(grey, cmap="gray", vmin=0.0, vmax=1.0, zorder=self.z(), **common)
        im = None
        if values is not None and norm is not None:
            vmin, vmax, log = norm
            v = np.ma.masked_less_equal(np.asarray(values, dtype=float)[window], 0.0)
            nm = LogNorm(vmin, vmax, clip=True) if log else Normalize(vmin, vmax, clip=True)
            im = self.ax.imshow(v, cmap=CMAP, norm=nm, alpha=HEAT_ALPHA, zorder=self.z(), **common)
        self.ax.set_xlim(self.x0, self.x1)
        self.ax.set_ylim(self.y0, self.y1)
        return im

    def colorbar(self, im, label):
        """The colour bar of ``im`` in the axes made for it, ticks by matplotlib's locators."""
        from matplotlib.colors import LogNorm
        from matplotlib.ticker import LogFormatterSciNotation, LogLocator, MaxNLocator, ScalarFormatter

        cb = self.fig.colorbar(im, cax=self.cax)
        if isinstance(im.norm, LogNorm):
            lo, hi = im.norm.vmin, im.norm.vmax
            # decades; less than two of them: 1, 2, 5 times the decades; less than a factor 2.5: even steps
            for loc in (LogLocator(10.0), LogLocator(10.0, subs=(1.0, 2.0, 5.0)), MaxNLocator(4)):
                t = loc.tick_values(lo, hi)
                if ((t >= lo * (1 - 1e-9)) & (t <= hi * (1 + 1e-9))).sum() >= 2:
                    break
            cb.ax.yaxis.set_major_locator(loc)
            cb.ax.yaxis.set_major_formatter(LogFormatterSciNotation(10.0, labelOnlyBase=False))
            cb.ax.yaxis.set_minor_locator(LogLocator(10.0, subs="auto", numticks=12))
            cb.ax.yaxis.set_minor_formatter(LogFormatterSciNotation(10.0, labelOnlyBase=True))
        else:  # ticks read 2.0 with a 1e-4 above the bar, not 0.00020 (issue #17)
            fmt = ScalarFormatter()
            fmt.set_powerlimits((-2, 3))
            cb.ax.yaxis.set_major_formatter(fmt)
            off = cb.ax.yaxis.get_offset_text()  # above the bar, from its left edge (not over the axes)
            off.set_horizontalalignment("left")
            off.set_x(0.0)
        cb.set_label(label, fontsize=8)
        self.cbar = cb
        return cb

    def scale_bar(self, renderer, avoid):
        """A scale bar of 0.5, 1, 2, 5, ... m (the largest within a fifth of the axes' width) in the
        first corner (lower left, lower right, upper left, upper right) that overlaps none of the
        ``avoid`` boxes [px]; returns its box."""
        from matplotlib.font_manager import FontProperties
        from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar

        width = (self.x1 - self.x0) / 5
        size = max([m * 10.0 ** e for e in range(-2, 4) for m in (1, 2, 5) if m * 10.0 ** e <= width] or [width])
        bar = None
        for loc in ("lower left", "lower right", "upper left", "upper right"):
            if bar is not None:
                bar.remove()
            bar = AnchoredSizeBar(self.ax.transData, size, f"{size:g} m", loc, pad=0.25, borderpad=0.3, sep=2,
                                  color="black", frameon=True, size_vertical=0, label_top=True,
                                  fontproperties=FontProperties(size=6))
            bar.patch.set(facecolor=(1, 1, 1, 0.8), edgecolor="none")
            bar.set_zorder(self.z())
            self.ax.add_artist(bar)
            box = bar.get_window_extent(renderer)
            if not any(_overlap(box, b) for b in avoid):
                break
        self.info["scale_bar_m"] = size
        return box

    def _mark_boxes(self):
        """Display boxes of :attr:`marks`."""
        from matplotlib.transforms import Bbox

        boxes = []
        for x, y, size_pt in self.marks:
            u, v = self.ax.transData.transform((x, y))
            h = 0.5 * size_pt * self.fig.dpi / 72.0
            boxes.append(Bbox([[u - h, v - h], [u + h, v + h]]))
        return boxes

    def place_labels(self, renderer, avoid):
        """Move each of :attr:`movable_texts` (in order) to the first spot near its anchor where
        its box [px] overlaps no room name, no placed label, no marker and none of ``avoid``: on
        the anchor, then 1, 2, 3 steps away in 8 directions, inside the axes; a moved label gets a
        leader line to its anchor. A label with no free spot is hidden (counted in
        ``info["labels_hidden"]``): overlapping labels read as neither."""
        axes_box = self.ax.get_window_extent(renderer)
        px_per_pt = self.fig.dpi / 72.0
        taken = list(avoid) + [_text_box(t, renderer) for t in self.fixed_texts] + self._mark_boxes()
        hidden = 0
        for t in self.movable_texts:
            box = _text_box(t, renderer)
            sx, sy = 0.5 * box.width + 2 * px_per_pt, box.height + 1 * px_per_pt
            spots = [(0.0, 0.0)] + [(k * dx * sx, k * dy * sy) for k in (1, 2, 3)
                                    for dx, dy in ((0, 1), (0, -1), (1, 0), (-1, 0), (1, 1), (-1, 1), (1, -1), (-1, -1))]
            for du, dv in spots:
                cand = box.translated(du, dv)
                if (cand.x0 >= axes_box.x0 and cand.x1 <= axes_box.x1 and cand.y0 >= axes_box.y0
                        and cand.y1 <= axes_box.y1 and not any(_overlap(cand, b) for b in taken)):
                    break
            else:
                t.set_visible(False)
                hidden += 1
                continue
            taken.append(cand)
            if (du, dv) != (0.0, 0.0):
                # a leader from the footprint's centre; the label's opaque box hides its far end
                x, y = t.get_position()
                u, v = self.ax.transData.transform((x, y))
                nx, ny = self.ax.transData.inverted().transform((u + du, v + dv))
                t.set_position((nx, ny))
                self.ax.plot([x, nx], [y, ny], color="#333333", lw=0.5, zorder=t.get_zorder() - 0.5)
        self.info["labels_hidden"] = hidden

    def save(self, path, title, title_pt=10.0, overwrite=True):
        """Title, legend, scale bar and the labels' places, then the PNG at ``path`` (through
        :func:`atomic_path`); returns :attr:`info`."""
        # y given: no automatic title position (it measures the top axis' ticks, ~1/8 of a figure)
        self.ax.set_title(title, fontsize=title_pt, pad=6, y=1.0)
        renderer = self.fig.canvas.get_renderer()
        avoid = []
        if self.labels:
            # matplotlib's "best" avoids the data, not texts: the first place that also leaves every
            # room name and marker visible (a new legend per place: Legend.set_loc needs matplotlib 3.8)
            keep = [_text_box(t, renderer) for t in self.fixed_texts] + self._mark_boxes()
            for loc in ("best", "upper left", "upper right", "lower left", "lower right", "center left",
                        "center right", "upper center", "lower center"):
                legend = self.ax.legend(loc=loc, fontsize=6, framealpha=0.85, borderpad=0.4, handlelength=2.0,
                                        ncols=2 if len(self.labels) > 4 else 1, columnspacing=1.0)
                legend.set_zorder(1e6)  # over every layer (the labels avoid it)
                if not any(_overlap(legend.get_window_extent(renderer), b) for b in keep):
                    break
            avoid.append(legend.get_window_extent(renderer))
        avoid.append(self.scale_bar(renderer, avoid))
        self.place_labels(renderer, avoid)
        with atomic_path(path, overwrite=overwrite) as tmp:
            self.fig.savefig(tmp, dpi=self.fig.dpi, **_PNG)
        r = self.fig.canvas.get_renderer()
        self.info.update(title=title, legend=list(self.ax.get_legend_handles_labels()[1]),
                         size=(int(r.width), int(r.height)))
        if self.cbar is not None:
            yax = self.cbar.ax.yaxis
            self.info["colorbar"] = {"ticks": [t.get_text() for t in yax.get_ticklabels() if t.get_text()],
                                     "offset": yax.get_offset_text().get_text(),
                                     "label": yax.get_label().get_text()}
        return self.info


# ---------------------------------------------------------------------------------------------
# Worlds, heat maps, overlays


def draw_world(plot: Plot, world, labels=True, objects=True, grey=True):
    """Room outlines and names, mapped objects as translucent footprints with their names on light
    boxes, placed by :meth:`Plot.place_labels` (the map in grey when ``grey``; a heat map's
    :meth:`Plot.raster` draws it itself)."""
    from matplotlib.collections import PolyCollection

    ax = plot.ax
    plot.grid = (world.map.info, world.opaque)  # what the simulated camera sees through (furniture)
    if grey:
        plot.raster(world.map, window=view_window(world))
    if objects and world.objects:
        ax.add_collection(PolyCollection([np.asarray(o.footprint, float) for o in world.objects],
                                         facecolors=(0.18, 0.545, 0.341, 0.35), edgecolors=(0.106, 0.369, 0.227, 0.35),
                                         linewidths=0.6, zorder=plot.z(), label=plot.label("mapped furniture")))
    if world.rooms:
        ax.add_collection(PolyCollection([np.asarray(r.polygon, float) for r in world.rooms], facecolors="none",
                                         edgecolors="#1f5fa8", linewidths=1.2, closed=True, zorder=plot.z(),
                                         label=plot.label("room")))
    if labels:
        # over every overlay (Plot.place_labels keeps them off the markers): zorders far above z()'s
        for room in world.rooms:
            pts = np.asarray(room.polygon, float)
            plot.fixed_texts.append(ax.text(
                pts[:, 0].mean(), pts[:, 1].max() - 0.25, room.id.replace("_", " "), fontsize=8, color="#1f5fa8",
                fontweight="bold", ha="center", va="top", zorder=1e5 + 1, clip_on=True,
                bbox={"boxstyle": "round,pad=0.15", "facecolor": (1, 1, 1, 0.8), "edgecolor": "none"}))
    if labels and objects:
        # 6 pt is the smallest that stays legible at 150 dpi; dark on a light box reads over the
        # green footprints, the grey map and any heat colour
        for obj in world.objects:
            pts = np.asarray(obj.footprint, float)
            plot.movable_texts.append(ax.text(
                pts[:, 0].mean(), pts[:, 1].mean(), obj.cls, fontsize=6, color="#1a1a1a", ha="center", va="center",
                zorder=1e5, clip_on=True,
                bbox={"boxstyle": "round,pad=0.15", "facecolor": (1, 1, 1, 0.75), "edgecolor": "none"}))


def segment_cells_seen(info, opaque, sensor, x, y, q):
    """(rows, cols) of the map cells segment ``q`` of a camera at (x, y) [m] sees: in range, in
    its field of view and in line of sight past ``opaque`` (:func:`objsearch.visibility.segment_cells`
    with occlusion on, whatever the sensor model's ``occlusion``: the simulated detection always
    needs line of sight). Off the map nothing is seen. Empty when (x, y) is off the map."""
    from dataclasses import replace

    from .mapio import in_bounds, world_to_cell
    from .visibility import Scene, segment_cells, stencil

    r, c = (int(v) for v in world_to_cell(info, x, y))
    if not in_bounds(info, r, c):
        return np.zeros(0, int), np.zeros(0, int)
    st = stencil(info.resolution, replace(sensor, occlusion=True), info.origin_yaw)
    R = st.radius
    win = (slice(max(0, r - R), min(info.height, r + R + 1)), slice(max(0, c - R), min(info.width, c + R + 1)))
    blocks = opaque[win]
    scene = Scene.build(np.zeros(blocks.shape), ~blocks, blocks, R, (win[0].start, win[1].start))
    return scene.unflat(segment_cells(scene, st, int(scene.flat(r, c)), int(q), True))


def segment_patch(info, opaque, sensor, x, y, q, **kwargs):
    """A :class:`~matplotlib.patches.PathPatch` of the cells :func:`segment_cells_seen` returns:
    their outline (contourpy's level 0.5 of the cell mask: edges between a seen cell and an unseen
    one, corners cut), in map-frame metres; None when no cell is seen."""
    import contourpy
    from matplotlib.patches import PathPatch
    from matplotlib.path import Path

    from .mapio import cell_to_world

    rows, cols = segment_cells_seen(info, opaque, sensor, x, y, q)
    if rows.size == 0:
        return None
    r0, c0 = rows.min() - 1, cols.min() - 1  # a ring of unseen cells: every outline closes
    mask = np.zeros((rows.max() - r0 + 2, cols.max() - c0 + 2))
    mask[rows - r0, cols - c0] = 1.0
    gen = contourpy.contour_generator(np.arange(mask.shape[1]) + c0, np.arange(mask.shape[0]) + r0, mask,
                                      name="serial", fill_type="ChunkCombinedCode")
    (pts,), (codes,) = gen.filled(0.5, 1.5)
    vx, vy = cell_to_world(info, pts[:, 1], pts[:, 0])
    return PathPatch(Path(np.column_stack([vx, vy]), codes), **kwargs)


def draw_overlays(plot: Plot, records, sensor=None):
    """Overlays from JSON Lines records, drawn over the map in this order: the best segments'
    fields of view (what the camera sees of them, :func:`segment_patch`, on a plot with a map;
    the annular wedge [d_min, d_max] x fov cut to the raster otherwise), viewpoints, paths, goal
    arrows, V*, the start (a record's ``start_xy`` [m] with an optional ``start_yaw`` [rad], or a
    selection's ``from``: x, y and optionally yaw) and the ground truth. A record's ``label`` and
    ``segment_label`` name its marker and its segment in the legend (episodes and traces do)."""
    from matplotlib.patches import Wedge

    from .visibility import SensorModel

    ax = plot.ax
    sensor = sensor or SensorModel()
    step = 2 * math.pi / sensor.segments
    z = plot.z()
    for r in records:  # the fields of view first: the markers stay visible over them
        if "best" in r and r.get("best"):
            b = r["best"]
            for s in r.get("best_segments", []):
                style = {"facecolor": (0.0, 0.898, 1.0, 0.25), "edgecolor": (0.0, 0.376, 0.392, 0.6), "linewidth": 0.8,
                         "zorder": z, "label": plot.label(r.get("segment_label", "camera segment (line of sight)"))}
                w = None
                if plot.grid is not None:
                    q = s["q"] if "q" in s else round(s["yaw"] / step) % sensor.segments
                    w = segment_patch(*plot.grid, sensor, b["x"], b["y"], q, **style)
                else:  # no map to see walls on: the sensor's wedge, cut to the raster drawn
                    yaw = math.degrees(s["yaw"])
                    w = Wedge((b["x"], b["y"]), sensor.d_max_m, yaw - sensor.fov_deg / 2, yaw + sensor.fov_deg / 2,
                              width=sensor.d_max_m - sensor.d_min_m, **style)
                if w is not None:
                    ax.add_patch(w)
                    if plot.extent is not None:
                        w.set_clip_path(plot.extent)
    vps = [r for r in records if "x" in r and "y" in r and ("segments" in r or "row" in r)]
    if vps:
        ax.scatter([v["x"] for v in vps], [v["y"] for v in vps], s=14, marker="o", c="#00bcd4", edgecolors="black",
                   linewidths=0.4, zorder=plot.z(), label=plot.label(vps[0].get("label", "viewpoints")))
    z = plot.z()
    for r in records:
        if "path" in r and r["path"]:
            p = np.asarray(r["path"], dtype=float).reshape(-1, 2)
            ax.plot(p[:, 0], p[:, 1], color="#00e5ff", lw=1.4, marker="o" if len(p) == 1 else None, ms=1.4,
                    solid_joinstyle="round", zorder=z, label=plot.label("path"))
    z = plot.z()
    for r in records:
        if "frame_id" in r and "yaw" in r:
            _arrow(ax, r["x"], r["y"], r["yaw"], z)
        if "best" in r and r.get("best"):
            b = r["best"]
            ax.scatter([b["x"]], [b["y"]], s=60, marker="*", c="#00e5ff", edgecolors="black", linewidths=0.5,
                       zorder=z + 0.5, label=plot.label(r.get("label", "chosen viewpoint V*")))
            plot.marks.append((b["x"], b["y"], 9.0))
    z = plot.z()
    for r in records:
        start = r.get("start_xy") or r.get("from")
        if start is not None and len(start) >= 2:
            yaw = r.get("start_yaw", start[2] if len(start) > 2 else None)
            if yaw is not None:
                _arrow(ax, start[0], start[1], yaw, z, colour="#76ff03")
            ax.scatter([start[0]], [start[1]], s=70, marker="o", c="#76ff03", edgecolors="black", linewidths=0.7,
                       zorder=z + 0.5, label=plot.label("start"))
            plot.marks.append((start[0], start[1], 9.0))
        if "target" in r and "x" in r and ("support" in r or r.get("kind") == "ground-truth"):
            ax.scatter([r["x"]], [r["y"]], s=90, marker="X", c="#ff1744", edgecolors="white", linewidths=0.6,
                       zorder=z + 0.6, label=plot.label(f"{r['target']} (truth)"))
            plot.marks.append((r["x"], r["y"], 10.0))


def _arrow(ax, x, y, yaw, z, colour="#00e5ff", length_m=0.5):
    """A heading: an arrow of ``length_m`` from (x, y) [m] along ``yaw`` [rad]."""
    ax.annotate("", xy=(x + length_m * math.cos(yaw), y + length_m * math.sin(yaw)), xytext=(x, y),
                arrowprops={"arrowstyle": "->", "color": colour, "lw": 1.2, "shrinkA": 0, "shrinkB": 0},
                zorder=z, annotation_clip=True)


def plot_world(world, path, dpi=150, overwrite=True):
    """The world: map, rooms, objects, as a PNG at ``dpi``. Returns what was drawn
    (:attr:`Plot.info`: title, legend labels, size in pixels)."""
    plot = Plot(frame_limits(world), dpi)
    draw_world(plot, world)
    return plot.save(path, f"{world.path.name if world.path else 'world'}: {len(world.rooms)} rooms, "
                           f"{len(world.objects)} objects", 9, overwrite)


#: the most lines a bare map's metric grid draws across its larger side
MAX_GRID_LINES = 500


def grid_step_m(extent_m: float, most: int = 25) -> float:
    """The metric grid's spacing [m]: the smallest of 0.1, 0.2, 0.5, 1, 2, 5, ... m that draws at
    most ``most`` lines across ``extent_m`` metres (25 m: 1 m; 4 m: 0.2 m)."""
    for e in range(-1, 7):
        for m in (1, 2, 5):
            if extent_m / (m * 10.0 ** e) <= most:
                return m * 10.0**e
    return 10.0**7


def mapped_limits(omap, margin_m: float = FRAME_MARGIN_M) -> tuple[float, float, float, float]:
    """(x0, x1, y0, y1) [m]: the map's mapped cells (free or occupied) plus ``margin_m``, within
    the map; the whole map when nothing is mapped. SLAM maps are mostly unknown around the house."""
    from .mapio import cell_to_world

    rows, cols = np.nonzero(~omap.unknown)
    if not rows.size:
        return frame_limits(info=omap.info)
    info = omap.info
    r = np.array([rows.min(), rows.min(), rows.max(), rows.max()])
    c = np.array([cols.min(), cols.max(), cols.min(), cols.max()])
    xs, ys = cell_to_world(info, r, c)
    h = info.resolution / 2 + margin_m
    X0, X1, Y0, Y1 = frame_limits(info=info)
    return (max(float(xs.min()) - h, X0), min(float(xs.max()) + h, X1),
            max(float(ys.min()) - h, Y0), min(float(ys.max()) + h, Y1))


def plot_map(omap, path, dpi=150, overwrite=True, grid_m=None):
    """The bare map (free, occupied, unknown in grey) with a metric grid every ``grid_m`` metres
    (default :func:`grid_step_m` of the larger side shown) in the map frame, cut to its mapped
    part (:func:`mapped_limits`), as a PNG: what a person reads room corners and entrances off
    before writing a world. Returns :attr:`Plot.info` with ``grid_m`` added."""
    from matplotlib.ticker import MultipleLocator

    limits = mapped_limits(omap)
    extent = max(limits[1] - limits[0], limits[3] - limits[2])
    step = grid_m or grid_step_m(extent)
    if extent / step > MAX_GRID_LINES:
        from .errors import InputError

        raise InputError(f"grid_m: {step:g} m draws {extent / step:.0f} lines across the map's {extent:g} m "
                         f"(at most {MAX_GRID_LINES})")
    plot = Plot(limits, dpi)
    plot.raster(omap)
    for axis in (plot.ax.xaxis, plot.ax.yaxis):
        axis.set_major_locator(MultipleLocator(step))
    plot.ax.set_axisbelow(False)  # the grid over the map
    plot.ax.grid(True, color="#1f5fa8", linewidth=0.4, alpha=0.5)
    plot.ax.tick_params(labelsize=6)
    plot.ax.tick_params(axis="x", labelrotation=90)
    name = omap.yaml_path.name if omap.yaml_path else "map"
    info = omap.info
    plot.info["grid_m"] = step
    return plot.save(path, f"{name}: {info.width} x {info.height} cells of {info.resolution:g} m, grid {step:g} m",
                     9, overwrite)


def plot_probmap(pm, world, path, overlays=(), sensor=None, dpi=150, overwrite=True, title=None, log=False):
    """Heat map of p(target | cell) over the map, with a colour bar, rooms, objects and overlays
    (:func:`draw_overlays`), as a PNG at ``dpi``. Returns what was drawn (:attr:`Plot.info`:
    title, legend labels, colour-bar ticks, size in pixels)."""
    win = view_window(world) if world is not None else None
    shown = pm.values[win] if win is not None else pm.values
    pos = shown[shown > 0]
    norm = None
    if pos.size:
        vmax = float(pos.max())
        vmin = float(pos.min()) if pos.min() < vmax else 0.0  # one value: the bar from 0
        norm = (max(vmin, vmax * 1e-4), vmax, True) if log else (vmin, vmax, False)
    plot = Plot(frame_limits(world, pm.info), dpi, colorbar=norm is not None)
    im = plot.raster(world.map if world is not None else None, pm.values if norm else None, pm.info, norm, win)
    if world is not None:
        draw_world(plot, world, grey=False)
    if norm:
        plot.colorbar(im, f"p({pm.target} | cell): chance the target is in that cell\n"
                          f"(sums to 1 over the map; cell {pm.info.resolution:g} m)")
    if overlays:
        draw_overlays(plot, overlays, sensor)
    where = pm.room or "all rooms"
    return plot.save(path, title or f"p({pm.target} | cell), {where}", 10, overwrite)


def _look(t, label, segment_label):
    """The overlay of one look of a trace: its viewpoint and the segment it looked at."""
    return {"best": {"x": t["x"], "y": t["y"]}, "best_segments": [{"q": t["segment"], "yaw": t["yaw"]}],
            "label": label, "segment_label": segment_label}


def episode_overlays(record, trace, placement):
    """Overlays of a finished episode: the path, each look, the ground truth, the detecting look."""
    ov = [{"path": record.get("path", [])}, {"target": placement.target, "x": placement.x, "y": placement.y, "kind": "ground-truth"}]
    if record.get("path"):
        ov.append({"start_xy": list(record["path"][0])})
    ov += [{"x": t["x"], "y": t["y"], "row": 0, "label": "viewpoints looked from"} for t in trace]
    if record.get("found") and trace:
        ov.append(_look(trace[-1], f"the look that saw the {placement.target}", "what that look saw"))
    return ov


def _settings(profile, planner):
    """"default settings", or "paper settings, rate planner" when the planner is not the profile's."""
    from .profile import SHIPPED, load_profile

    own = load_profile(profile).planner if profile in SHIPPED else planner
    return f"{profile} settings" + ("" if planner == own else f", {planner} planner")


def episode_title(record, target) -> str:
    """An episode figure's title in a reader's words: "cup found after 48 m, 23 looks (default
    settings)" and which map is drawn under the path."""
    n = record["segments"]
    return (f"{target} {'found' if record['found'] else 'not found'} after {record['distance_m']:.0f} m, "
            f"{n} look{'' if n == 1 else 's'} ({_settings(record['profile'], record['planner'])}); "
            f"map: before the search")


def map_title(pm) -> str:
    """A heat map's title in a reader's words: "the kitchen: where a cup may be"."""
    where = f"the {pm.room.replace('_', ' ')}" if pm.room else "the house"
    return f"{where}: where a {pm.target} may be"


def heatmap_title(pm, looks=1) -> str:
    """The search's heat map's title: which map (a room's, before any look) and the ``looks``
    planned from the start drawn on it."""
    first = {0: "no look left", 1: "the first look"}.get(looks, f"the first viewpoint's {looks} looks")
    return f"{map_title(pm)} before the search, and {first}"


def plot_episode_steps(pm, world, record, trace, placement, folder, sensor, dpi=130):
    """One PNG per look: the path so far and the segment being looked at (130 dpi: ~950 px wide,
    the labels stay legible in the GIF), then ``episode.gif`` of them all (Pillow, 0.7 s a frame)."""
    from pathlib import Path

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = record.get("path", [])
    for i, t in enumerate(trace):
        # the path up to this viewpoint: its last point nearest to the viewpoint
        pts = np.asarray(path) if path else np.zeros((0, 2))
        upto = len(pts)
        if len(pts):
            d = np.hypot(pts[:, 0] - t["x"], pts[:, 1] - t["y"])
            hits = np.flatnonzero(d < 1e-6)
            upto = int(hits[0]) + 1 if hits.size else len(pts)
        ov = [{"path": pts[:upto].tolist()}, {"target": placement.target, "x": placement.x, "y": placement.y, "kind": "ground-truth"},
              _look(t, "this look's viewpoint", "what this look sees")]
        if path:
            ov.append({"start_xy": list(path[0])})
        seen = f"the {placement.target} seen" if t["detected"] else "nothing seen"
        plot_probmap(pm, world, folder / f"step_{i:03d}.png", overlays=ov, sensor=sensor, dpi=dpi,
                     title=f"look {i + 1} of {len(trace)}, in the {t['room'].replace('_', ' ')}: {seen}; "
                           f"map: before the search")
    frames = sorted(folder.glob("step_*.png"))
    if frames:
        from PIL import Image  # Pillow comes with matplotlib (its PNG writer)

        images = []
        for f in frames:
            with Image.open(f) as im:
                images.append(im.convert("RGB").convert("P", palette=Image.ADAPTIVE))
        with atomic_path(folder / "episode.gif") as tmp:
            images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:], duration=700, loop=0)
