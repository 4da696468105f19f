"""Figures: worlds and probability heat maps, drawn with Pillow; matplotlib only for the charts.

A heat map is a raster with outlines, markers and a little text. Pillow (ImageDraw, and FreeType
with DejaVu Sans, the font matplotlib ships) draws one in ~0.05 s of CPU, where matplotlib cost
~0.3 s to import and ~0.3 s per figure: the quick start's two PNGs were half of its ~1.4 s
(issue #18). Shapes are drawn at ``SS`` times the resolution and reduced, so their edges are
anti-aliased. matplotlib stays for the benchmark's and the tuner's charts (:func:`_plt`,
:func:`_save`).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from .fileio import atomic_path

#: shapes and text are drawn at SS x the resolution, then reduced (anti-aliasing)
SS = 2
#: largest axes box [pt]; the axes take the rooms' aspect within it
AXES_W_PT, AXES_H_PT = 420.0, 310.0
FRAME_MARGIN_M = 0.6  # [m] around the rooms
#: heat-map opacity over the occupancy grey (the map stays readable under it)
HEAT_ALPHA = 0.85
#: inferno (matplotlib's colour map, CC0: Smith & van der Walt), 256 RGB entries as matplotlib's
#: ``cmap(i, bytes=True)`` gives them; perceptually uniform and legible in grey print
_INFERNO = np.frombuffer(bytes.fromhex(
    "00000300000400000601000701010901010b02010e02021003021204031404031605041806041b07051d08061f090621"
    "0a07230b07260d08280e082a0f092d10092f120a32130a34140b36160b39170b3b190b3e1a0b401c0c431d0c451f0c47"
    "200c4a220b4c240b4e260b50270b52290b542b0a562d0a582e0a5a300a5c32095d34095f3509603709613909623b0964"
    "3c09653e0966400966410967430a68450a69460a69480b6a4a0b6a4b0c6b4d0c6b4f0d6c500d6c520e6c530e6d550f6d"
    "570f6d58106d5a116d5b116e5d126e5f126e60136e62146e63146e65156e66156e68166e6a176e6b176e6d186e6e186e"
    "70196e72196d731a6d751b6d761b6d781c6d7a1c6d7b1d6c7d1d6c7e1e6c801f6b811f6b83206b85206a86216a88216a"
    "8922698b22698d23698e24689024689125679325679526669626669827659928649b28649c29639e2963a02a62a12b61"
    "a32b61a42c60a62c5fa72d5fa92e5eab2e5dac2f5cae305baf315bb1315ab23259b43358b53357b73456b83556ba3655"
    "bb3754bd3753be3852bf3951c13a50c23b4fc43c4ec53d4dc73e4cc83e4bc93f4acb4049cc4148cd4247cf4446d04544"
    "d14643d24742d44841d54940d64a3fd74b3ed94d3dda4e3bdb4f3adc5039dd5238de5337df5436e05634e25733e35832"
    "e45a31e55b30e65c2ee65e2de75f2ce8612be9622aea6428eb6527ec6726ed6825ed6a23ee6c22ef6d21f06f1ff0701e"
    "f1721df2741cf2751af37719f37918f47a16f57c15f57e14f68012f68111f78310f7850ef8870df8880cf88a0bf98c09"
    "f98e08f99008fa9107fa9306fa9506fa9706fb9906fb9b06fb9d06fb9e07fba007fba208fba40afba60bfba80dfbaa0e"
    "fbac10fbae12fbb014fbb116fbb318fbb51afbb71cfbb91efabb21fabd23fabf25fac128f9c32af9c52cf9c72ff8c931"
    "f8cb34f8cd37f7cf3af7d13cf6d33ff6d542f5d745f5d948f4db4bf4dc4ff3de52f3e056f3e259f2e45df2e660f1e864"
    "f1e968f1eb6cf1ed70f1ee74f1f079f1f27df2f381f2f485f3f689f4f78df5f891f6fa95f7fb99f9fc9dfafda0fcfea4"
), np.uint8).reshape(256, 3)
#: occupancy as matplotlib's gray map showed it: unknown 0.8, free 1.0, occupied 0.15
_GREY_UNKNOWN, _GREY_FREE, _GREY_OCCUPIED = 204, 255, 38
MINUS = "\u2212"


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path, dpi, overwrite, bottom=0.08, left=0.08):
    """Write a matplotlib chart (benchmark, tuning) as PNG and close it."""
    plt = _plt()
    try:
        # fixed margins, one draw: bbox_inches="tight" draws every figure twice to measure it
        fig.subplots_adjust(left=left, right=0.98, bottom=bottom, top=0.94)
        with atomic_path(path, overwrite=overwrite) as tmp:
            # zlib level 1: a third of level 6's time for files ~20 % larger
            fig.savefig(tmp, dpi=dpi, format="png", pil_kwargs={"compress_level": 1})
    finally:
        plt.close(fig)


def view_window(world) -> tuple[slice, slice]:
    """The cells shown around the rooms: images are cut to them, so drawing costs the house, not
    the map."""
    return world.room_box(None, int(math.ceil(FRAME_MARGIN_M / world.map.info.resolution)) + 1)


def frame_limits(world=None, info=None) -> tuple[float, float, float, float]:
    """(x0, x1, y0, y1) [m] shown: the rooms' cells plus FRAME_MARGIN_M, or the whole map (yaw 0)."""
    if world is not None:
        info = world.map.info
        win = view_window(world)
        rows, cols = np.nonzero(world.room_labels[win] >= 0)
        if rows.size:
            from .mapio import cell_to_world

            xs, ys = cell_to_world(info, rows + win[0].start, cols + win[1].start)
            m = FRAME_MARGIN_M
            return float(xs.min() - m), float(xs.max() + m), float(ys.min() - m), float(ys.max() + m)
    res = info.resolution
    return info.origin_x, info.origin_x + info.width * res, info.origin_y, info.origin_y + info.height * res


# ---------------------------------------------------------------------------------------------
# Small helpers: colours, fonts, ticks


def _rgba(colour: str, alpha: float = 1.0) -> tuple[int, int, int, int]:
    c = colour.lstrip("#")
    return int(c[0:2], 16), int(c[2:4], 16), int(c[4:6], 16), int(round(alpha * 255))


def png_bytes(rgb: np.ndarray) -> bytes:
    """An (H, W, 3) uint8 image as an 8-bit RGB PNG file, by zlib alone.

    No per-row filter (filter type 0) and zlib level 3: for these flat-coloured figures that is no
    larger than Pillow's ``compress_level=1`` (which tries the five filters on every row) in a
    third of its CPU, and it skips the BMP, GIF, JPEG and PPM plugins that Pillow's ``save``
    imports first (~60 ms of the quick start together).
    """
    import struct
    import zlib

    rgb = np.asarray(rgb)
    if rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"png_bytes: expected an (H, W, 3) uint8 image, got {rgb.dtype} {rgb.shape}")
    H, W, _ = rgb.shape
    rows = np.zeros((H, 1 + 3 * W), dtype=np.uint8)  # each row: its filter type (0), then its pixels
    rows[:, 1:] = rgb.reshape(H, 3 * W)

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    header = struct.pack(">IIBBBBB", W, H, 8, 2, 0, 0, 0)  # 8 bits, truecolour, deflate, the standard filter method, no interlace
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(rows.tobytes(), 3))
            + chunk(b"IEND", b""))


@lru_cache(maxsize=None)
def _font_file(bold: bool) -> str | None:
    import importlib.util
    from pathlib import Path

    # matplotlib's own copy of DejaVu Sans, found without importing matplotlib
    spec = importlib.util.find_spec("matplotlib")
    if spec is None or not spec.submodule_search_locations:
        return None
    f = Path(list(spec.submodule_search_locations)[0]) / "mpl-data" / "fonts" / "ttf" / (
        "DejaVuSans-Bold.ttf" if bold else "DejaVuSans.ttf")
    return str(f) if f.is_file() else None


@lru_cache(maxsize=None)
def _font(size_px: int, bold: bool = False):
    from PIL import ImageFont

    path = _font_file(bold)
    return ImageFont.truetype(path, size_px) if path else ImageFont.load_default(size_px)


def nice_ticks(lo: float, hi: float, max_ticks: int) -> np.ndarray:
    """Ticks in [lo, hi] at the smallest step of {1, 2, 2.5, 5} x 10^k giving at most
    ``max_ticks + 1`` of them (matplotlib's MaxNLocator with its default steps)."""
    if not hi > lo:
        return np.array([lo])
    raw = (hi - lo) / max(max_ticks, 1)
    mag = 10.0 ** math.floor(math.log10(raw))
    step = next(m * mag for m in (1, 2, 2.5, 5, 10) if m * mag >= raw * (1 - 1e-9))
    first = math.ceil(lo / step - 1e-9)
    last = math.floor(hi / step + 1e-9)
    return np.arange(first, last + 1) * step


def tick_labels(ticks) -> list[str]:
    """The same number of decimals for every tick, a true minus sign."""
    ticks = np.asarray(ticks, dtype=float)
    step = float(np.min(np.diff(ticks))) if len(ticks) > 1 else 1.0
    dec = next((d for d in range(7) if abs(round(step * 10 ** d) - step * 10 ** d) < 1e-6 * 10 ** d), 6)
    dec = max(dec, 1) if dec or any(abs(t) < 1 and t != 0 for t in ticks) else 0
    return [f"{0.0 if abs(t) < step * 1e-9 else t:.{dec}f}".replace("-", MINUS) for t in ticks]


# ---------------------------------------------------------------------------------------------
# The figure


class Figure:
    """One axes in metres (equal aspect) with an optional colour bar, drawn on a Pillow image.

    ``limits`` (x0, x1, y0, y1) [m]; sizes are given in points and drawn at ``dpi``. Draw into
    the axes with the methods below, then :meth:`save`. ``info`` says what was drawn (title,
    legend labels, colour-bar ticks), for tests and callers.
    """

    def __init__(self, limits, dpi=150):
        from PIL import Image, ImageDraw

        self.x0, self.x1, self.y0, self.y1 = limits
        dx, dy = self.x1 - self.x0, self.y1 - self.y0
        self.k = dpi / 72.0 * SS  # px per pt at the drawing resolution
        pt_per_m = min(AXES_W_PT / dx, AXES_H_PT / dy)
        self.aw = max(int(round(dx * pt_per_m * self.k)), 2)
        self.ah = max(int(round(dy * pt_per_m * self.k)), 2)
        self.ax = Image.new("RGB", (self.aw, self.ah), "white")
        self.draw = ImageDraw.Draw(self.ax, "RGBA")
        self.legend_entries: dict[str, tuple] = {}
        self.points: list[tuple[float, float]] = []  # markers and path vertices [px], for the legend
        self.boxes: list[tuple[float, float, float, float]] = []  # footprints and labels [px]
        self.cbar = None
        self.info: dict = {}

    # -- coordinates ---------------------------------------------------------------------------
    def px(self, x, y):
        """Axes pixel coordinates (u right, v down) of map-frame points [m]."""
        u = (np.asarray(x, dtype=float) - self.x0) / (self.x1 - self.x0) * self.aw
        v = (self.y1 - np.asarray(y, dtype=float)) / (self.y1 - self.y0) * self.ah
        return u, v

    def pt(self, points: float) -> float:
        return points * self.k

    def _cells(self, info):
        """The map cell under each axes pixel's centre: (rows, cols, inside); with yaw 0 rows
        (ah,) and cols (aw,) (a row of pixels sees one row of cells), else (ah, aw) each."""
        from .mapio import world_to_cell

        xs = self.x0 + (np.arange(self.aw) + 0.5) / self.aw * (self.x1 - self.x0)
        ys = self.y1 - (np.arange(self.ah) + 0.5) / self.ah * (self.y1 - self.y0)
        if info.origin_yaw == 0.0:
            rows, _ = world_to_cell(info, np.full(self.ah, xs[0]), ys)
            _, cols = world_to_cell(info, xs, np.full(self.aw, ys[0]))
            ok_r, ok_c = (rows >= 0) & (rows < info.height), (cols >= 0) & (cols < info.width)
            return np.clip(rows, 0, info.height - 1), np.clip(cols, 0, info.width - 1), ok_r[:, None] & ok_c[None, :]
        rows, cols = world_to_cell(info, *np.meshgrid(xs, ys))
        inside = (rows >= 0) & (rows < info.height) & (cols >= 0) & (cols < info.width)
        return np.clip(rows, 0, info.height - 1), np.clip(cols, 0, info.width - 1), inside

    # -- layers --------------------------------------------------------------------------------
    def raster(self, omap=None, values=None, info=None, norm=None):
        """The occupancy grid in grey and/or a heat map of ``values`` (cells <= 0 left out) with
        ``norm`` (vmin, vmax, log), sampled at each pixel's centre (nearest cell)."""
        from PIL import Image

        info = omap.info if omap is not None else info
        rows, cols, inside = self._cells(info)
        # colours per cell over the cells seen, then one gather to the pixels (uint8)
        win = (slice(int(rows.min()), int(rows.max()) + 1), slice(int(cols.min()), int(cols.max()) + 1))
        shape = (win[0].stop - win[0].start, win[1].stop - win[1].start)
        grey = np.full(shape, _GREY_FREE if omap is None else _GREY_UNKNOWN, dtype=np.uint8)
        if omap is not None:
            grey[omap.free[win]] = _GREY_FREE
            grey[omap.occupied[win]] = _GREY_OCCUPIED
        cell = np.repeat(grey[:, :, None], 3, axis=2)
        if values is not None:
            v = values[win]
            hot = v > 0
            mix = HEAT_ALPHA * _INFERNO[colour_index(v[hot], *norm)] + (1 - HEAT_ALPHA) * cell[hot]
            cell[hot] = np.rint(mix).astype(np.uint8)
        r, c = rows - win[0].start, cols - win[1].start
        # two takes: a third of the time of one fancy index over both axes
        rgb = np.take(np.take(cell, r, axis=0), c, axis=1) if r.ndim == 1 else cell[r, c]
        if not inside.all():
            rgb[~inside] = 255
        self.ax.paste(Image.fromarray(rgb, "RGB"))

    def polygon(self, pts, fill=None, edge=None, lw_pt=1.0, obstacle=True):
        u, v = self.px(*np.asarray(pts, dtype=float).T)
        xy = list(zip(u.tolist(), v.tolist()))
        if len(xy) < 2:
            return
        if fill is not None:
            self.draw.polygon(xy, fill=fill)
        if edge is not None:
            self.draw.line(xy + xy[:1], fill=edge, width=max(int(round(self.pt(lw_pt))), 1), joint="curve")
        if obstacle:
            self.boxes.append((u.min(), v.min(), u.max(), v.max()))

    def line(self, pts, colour, lw_pt, label=None):
        u, v = self.px(*np.asarray(pts, dtype=float).T)
        xy = list(zip(u.tolist(), v.tolist()))
        if len(xy) >= 2:
            self.draw.line(xy, fill=colour, width=max(int(round(self.pt(lw_pt))), 1), joint="curve")
        elif xy:
            self.marker("o", *pts[0], lw_pt ** 2, colour, None, 0)
        self.points += xy
        if label:
            self.legend_entries.setdefault(label, ("line", colour, lw_pt))

    def marker(self, kind, x, y, s, fc, ec, lw_pt, label=None):
        """A scatter marker: ``kind`` o, * or X of area ``s`` [pt^2] (matplotlib's scatter sizes)."""
        (u,), (v,) = self.px([x], [y])
        self._glyph(self.draw, kind, u, v, s, fc, ec, lw_pt)
        self.points.append((u, v))
        if label:
            self.legend_entries.setdefault(label, ("marker", kind, s, fc, ec, lw_pt))

    def _glyph(self, draw, kind, u, v, s, fc, ec, lw_pt):
        r = 0.5 * math.sqrt(s) * self.k
        w = max(int(round(self.pt(lw_pt))), 1) if ec is not None and lw_pt > 0 else 0
        if kind == "o":
            draw.ellipse((u - r, v - r, u + r, v + r), fill=fc, outline=ec if w else None, width=w)
            return
        if kind == "*":  # five points, inner radius 0.382 of the outer (matplotlib's star)
            ang = np.pi / 2 + np.arange(10) * np.pi / 5
            rad = np.where(np.arange(10) % 2 == 0, 1.0, 0.381966) * r
            xy = list(zip((u + rad * np.cos(ang)).tolist(), (v - rad * np.sin(ang)).tolist()))
        else:  # "X": a filled cross, arms half the size wide
            q = [(-0.5, -1), (0, -0.5), (0.5, -1), (1, -0.5), (0.5, 0), (1, 0.5), (0.5, 1), (0, 0.5), (-0.5, 1),
                 (-1, 0.5), (-0.5, 0), (-1, -0.5)]
            xy = [(u + a * r, v + b * r) for a, b in q]
        draw.polygon(xy, fill=fc, outline=ec if w else None, width=w)

    def wedge(self, x, y, r_in, r_out, deg0, deg1, fill, edge, lw_pt=1.0):
        """An annular sector [r_in, r_out] [m] between bearings deg0 and deg1 (counter-clockwise
        from +x): a camera segment's field of view."""
        t = np.radians(np.linspace(deg0, deg1, 33))
        xs = np.concatenate([x + r_out * np.cos(t), x + r_in * np.cos(t[::-1])])
        ys = np.concatenate([y + r_out * np.sin(t), y + r_in * np.sin(t[::-1])])
        self.polygon(np.column_stack([xs, ys]), fill=fill, edge=edge, lw_pt=lw_pt, obstacle=False)

    def arrow(self, x, y, dx, dy, colour, lw_pt):
        u0, v0 = self.px([x], [y])
        u1, v1 = self.px([x + dx], [y + dy])
        u0, v0, u1, v1 = float(u0[0]), float(v0[0]), float(u1[0]), float(v1[0])
        w = max(int(round(self.pt(lw_pt))), 1)
        self.draw.line([(u0, v0), (u1, v1)], fill=colour, width=w)
        a = math.atan2(v1 - v0, u1 - u0)
        head = self.pt(4.0)
        for s in (-1, 1):
            b = a + math.pi - s * math.radians(28)
            self.draw.line([(u1, v1), (u1 + head * math.cos(b), v1 + head * math.sin(b))], fill=colour, width=w)

    def text(self, x, y, s, size_pt, colour, bold=False, anchor="mm", box=None, obstacle=True):
        """Text at map point (x, y); ``anchor`` as Pillow's (mm: centred, mt: top centre); ``box``:
        the fill of a rounded box behind it."""
        (u,), (v,) = self.px([x], [y])
        font = _font(max(int(round(self.pt(size_pt))), 1), bold)
        l, t, r, b = self.draw.textbbox((u, v), s, font=font, anchor=anchor)
        if box is not None:
            pad = 0.15 * self.pt(size_pt)
            self.draw.rounded_rectangle((l - pad, t - pad, r + pad, b + pad), radius=pad, fill=box)
        self.draw.text((u, v), s, font=font, fill=colour, anchor=anchor)
        if obstacle:
            self.boxes.append((l, t, r, b))

    def colorbar(self, norm, label):
        """A vertical colour bar right of the axes for ``norm`` = (vmin, vmax, log)."""
        self.cbar = (norm, label)

    # -- composition ---------------------------------------------------------------------------
    def save(self, path, title, title_pt=10.0, overwrite=True):
        from PIL import Image, ImageDraw

        k, aw, ah = self.k, self.aw, self.ah
        f10 = _font(int(round(self.pt(10))))
        tick_len, pad = self.pt(3.5), self.pt(3.5)
        xt = nice_ticks(self.x0, self.x1, int(np.clip(aw / self.pt(30), 1, 9)))
        yt = nice_ticks(self.y0, self.y1, int(np.clip(ah / self.pt(20), 1, 9)))
        xl, yl = tick_labels(xt), tick_labels(yt)
        probe = ImageDraw.Draw(self.ax)
        text_h = probe.textbbox((0, 0), "0123456789", font=f10, anchor="lt")[3]
        y_label_w = max(probe.textlength(s, font=f10) for s in yl)
        left = self.pt(8) + text_h + self.pt(4) + y_label_w + pad + tick_len
        top = self.pt(10) + self.pt(title_pt) * 1.4
        bottom = tick_len + pad + text_h + self.pt(5) + text_h + self.pt(8)
        right = self.pt(12)
        cb = None
        if self.cbar is not None:
            cb = self._colorbar_layout(probe, f10)
            right = self.pt(14) + cb["width"] + self.pt(10)
        W = int(math.ceil((left + aw + right) / SS)) * SS
        H = int(math.ceil((top + ah + bottom) / SS)) * SS
        img = Image.new("RGB", (W, H), "white")
        x0, y0 = int(round(left)), int(round(top))
        img.paste(self.ax, (x0, y0))
        d = ImageDraw.Draw(img, "RGBA")
        lw = max(int(round(self.pt(0.8))), 1)
        d.rectangle((x0 - lw, y0 - lw, x0 + aw - 1 + lw, y0 + ah - 1 + lw), outline="black", width=lw)
        for t, s in zip(xt, xl):
            u = x0 + (t - self.x0) / (self.x1 - self.x0) * aw
            d.line([(u, y0 + ah + lw), (u, y0 + ah + lw + tick_len)], fill="black", width=lw)
            d.text((u, y0 + ah + tick_len + pad), s, font=f10, fill="black", anchor="mt")
        for t, s in zip(yt, yl):
            v = y0 + (self.y1 - t) / (self.y1 - self.y0) * ah
            d.line([(x0 - lw, v), (x0 - lw - tick_len, v)], fill="black", width=lw)
            d.text((x0 - tick_len - pad - lw, v), s, font=f10, fill="black", anchor="rm")
        d.text((x0 + aw / 2, y0 + ah + tick_len + pad + text_h + self.pt(5)), "x [m]", font=f10, fill="black", anchor="mt")
        _vertical_text(img, "y [m]", f10, x0 - tick_len - pad - y_label_w - self.pt(4), y0 + ah / 2, "rm")
        d.text((x0 + aw / 2, y0 - self.pt(6)), title, font=_font(int(round(self.pt(title_pt)))), fill="black", anchor="md")
        if cb is not None:
            self._draw_colorbar(img, d, cb, x0 + aw + self.pt(14), y0, ah, f10, lw, tick_len, pad)
        if self.legend_entries:
            self._draw_legend(d, x0, y0)
        self.info.update(title=title, legend=list(self.legend_entries), size=(W // SS, H // SS))
        out = img.reduce(SS) if SS > 1 else img
        with atomic_path(path, overwrite=overwrite) as tmp:
            tmp.write_bytes(png_bytes(np.asarray(out)))
        return self.info

    def _colorbar_layout(self, probe, f10):
        (vmin, vmax, log), label = self.cbar
        ah = self.ah
        h = 0.9 * ah
        offset = ""
        if log:
            lo, hi = math.floor(math.log10(vmin) + 1e-9), math.floor(math.log10(vmax) + 1e-9)
            ticks = [10.0 ** e for e in range(lo, hi + 1) if vmin * (1 - 1e-9) <= 10.0 ** e <= vmax * (1 + 1e-9)]
            if len(ticks) < 2:  # less than a decade: 1, 2, 5 times the decades
                ticks = [m * 10.0 ** e for e in range(lo, hi + 1) for m in (1, 2, 5)
                         if vmin * (1 - 1e-9) <= m * 10.0 ** e <= vmax * (1 + 1e-9)]
            if len(ticks) < 2:  # less than a factor 2.5: evenly spaced
                ticks = list(nice_ticks(vmin, vmax, 4))
            labels = [_sci(t) for t in ticks]
        else:
            e = math.floor(math.log10(max(abs(vmin), abs(vmax)))) if max(abs(vmin), abs(vmax)) > 0 else 0
            # ticks read 2.0 with a 1e-4 above the bar, not 0.00020 (matplotlib's power limits -2, 3)
            scale = 10.0 ** e if (e <= -2 or e >= 3) else 1.0
            offset = f"1e{e}".replace("-", MINUS) if scale != 1.0 else ""
            scaled = nice_ticks(vmin / scale, vmax / scale, int(np.clip(h / self.pt(20), 2, 9)))
            ticks = list(scaled * scale)
            labels = tick_labels(scaled)
        lab_w = max([probe.textlength(s, font=f10) for s in labels] + [0])
        f8 = _font(int(round(self.pt(8))))
        lines = label.split("\n")
        lab_h = len(lines) * self.pt(8) * 1.25
        bar_w = max(self.pt(10), h / 20)
        width = bar_w + self.pt(3.5) + self.pt(3.5) + lab_w + self.pt(6) + lab_h
        self.info["colorbar"] = {"ticks": labels, "offset": offset, "label": label}
        return {"h": h, "ticks": ticks, "labels": labels, "offset": offset, "bar_w": bar_w, "lab_w": lab_w,
                "font8": f8, "lines": lines, "width": width, "norm": (vmin, vmax, log)}

    def _draw_colorbar(self, img, d, cb, bx, y0, ah, f10, lw, tick_len, pad):
        from PIL import Image

        h, bar_w = cb["h"], cb["bar_w"]
        by = y0 + (ah - h) / 2
        hpx, wpx = int(round(h)), int(round(bar_w))
        vmin, vmax, log = cb["norm"]
        frac = (np.arange(hpx)[::-1] + 0.5) / hpx
        vals = 10 ** (math.log10(vmin) + frac * (math.log10(vmax) - math.log10(vmin))) if log else vmin + frac * (vmax - vmin)
        col = HEAT_ALPHA * _INFERNO[colour_index(vals, vmin, vmax, log)] + (1 - HEAT_ALPHA) * 255
        strip = np.repeat(np.rint(col).astype(np.uint8)[:, None, :], wpx, axis=1)
        bx, by = int(round(bx)), int(round(by))
        img.paste(Image.fromarray(strip, "RGB"), (bx, by))
        d.rectangle((bx - lw, by - lw, bx + wpx - 1 + lw, by + hpx - 1 + lw), outline="black", width=lw)
        for t, s in zip(cb["ticks"], cb["labels"]):
            f = ((math.log10(t) - math.log10(vmin)) / (math.log10(vmax) - math.log10(vmin)) if log
                 else (t - vmin) / (vmax - vmin)) if vmax > vmin else 0.5
            v = by + hpx - f * hpx
            d.line([(bx + wpx + lw, v), (bx + wpx + lw + tick_len, v)], fill="black", width=lw)
            d.text((bx + wpx + tick_len + pad + lw, v), s, font=f10, fill="black", anchor="lm")
        if cb["offset"]:
            d.text((bx, by - self.pt(4)), cb["offset"], font=f10, fill="black", anchor="ld")
        lx = bx + wpx + tick_len + pad + cb["lab_w"] + self.pt(6)
        _vertical_text(img, "\n".join(cb["lines"]), cb["font8"], lx, by + hpx / 2, "lm", align="center")

    def _draw_legend(self, d, x0, y0):
        f = _font(int(round(self.pt(6))))
        fs = self.pt(6)
        row_h, handle_w, gap, bpad = fs * 1.5, 2.0 * fs, 0.8 * fs, 0.4 * fs
        labels = list(self.legend_entries)
        text_w = max(d.textlength(s, font=f) for s in labels)
        w = bpad * 2 + handle_w + gap + text_w
        h = bpad * 2 + row_h * len(labels)
        m = 0.5 * fs
        aw, ah = self.aw, self.ah
        spots = {"upper right": (aw - m - w, m), "upper left": (m, m), "lower left": (m, ah - m - h),
                 "lower right": (aw - m - w, ah - m - h), "center right": (aw - m - w, (ah - h) / 2),
                 "center left": (m, (ah - h) / 2), "lower center": ((aw - w) / 2, ah - m - h),
                 "upper center": ((aw - w) / 2, m)}
        pts = np.asarray(self.points, dtype=float).reshape(-1, 2)

        def badness(spot):  # what it would hide: markers and path vertices, footprints and labels
            lx, ly = spot
            n = int(((pts[:, 0] >= lx) & (pts[:, 0] <= lx + w) & (pts[:, 1] >= ly) & (pts[:, 1] <= ly + h)).sum())
            return n + sum(1 for (l, t, r, b) in self.boxes if l < lx + w and r > lx and t < ly + h and b > ly)

        where = min(spots, key=lambda s: badness(spots[s]))  # ties: the first, upper right
        lx, ly = spots[where][0] + x0, spots[where][1] + y0
        self.info["legend_loc"] = where
        d.rounded_rectangle((lx, ly, lx + w, ly + h), radius=0.4 * fs, fill=(255, 255, 255, 217),
                            outline=(204, 204, 204, 255), width=max(int(round(self.pt(0.8))), 1))
        for i, (label, style) in enumerate(self.legend_entries.items()):
            cy = ly + bpad + row_h * (i + 0.5)
            hx = lx + bpad + handle_w / 2
            if style[0] == "line":
                _, colour, lw_pt = style
                d.line([(hx - handle_w / 2, cy), (hx + handle_w / 2, cy)], fill=colour, width=max(int(round(self.pt(lw_pt))), 1))
            else:
                _, kind, s, fc, ec, lw_pt = style
                self._glyph(d, kind, hx, cy, s, fc, ec, lw_pt)
            d.text((lx + bpad + handle_w + gap, cy), label, font=f, fill="black", anchor="lm")


def _vertical_text(img, s, font, x, y, anchor, align="left"):
    """Text turned 90 degrees (read bottom to top) with its box's left (``lm``) or right (``rm``)
    edge at x, centred on y."""
    from PIL import Image, ImageDraw

    probe = ImageDraw.Draw(img)
    l, t, r, b = probe.multiline_textbbox((0, 0), s, font=font, align=align)
    tile = Image.new("L", (int(r - l) + 2, int(b - t) + 2), 0)
    ImageDraw.Draw(tile).multiline_text((-l + 1, -t + 1), s, font=font, fill=255, align=align)
    tile = tile.rotate(90, expand=True)
    left = x if anchor == "lm" else x - tile.width
    img.paste((0, 0, 0), (int(round(left)), int(round(y - tile.height / 2))), tile)


def _sci(t: float) -> str:
    """2.5e-3 as 2.5e−3, 1e-4 as 1e−4."""
    mant, exp = f"{t:.1e}".split("e")
    return f"{mant.rstrip('0').rstrip('.')}e{int(exp)}".replace("-", MINUS)


def colour_index(values, vmin, vmax, log=False) -> np.ndarray:
    """Index into the 256-entry colour map of each value, as matplotlib's Normalize (or LogNorm)
    and its lookup table: floor(256 * (v - vmin) / (vmax - vmin)), clipped to 0..255."""
    v = np.asarray(values, dtype=float)
    if log:
        with np.errstate(divide="ignore", invalid="ignore"):
            f = (np.log10(np.maximum(v, vmin)) - math.log10(vmin)) / (math.log10(vmax) - math.log10(vmin))
    else:
        f = (v - vmin) / (vmax - vmin) if vmax > vmin else np.zeros_like(v)
    return np.clip(np.floor(np.nan_to_num(f) * 256), 0, 255).astype(np.intp)


# ---------------------------------------------------------------------------------------------
# Worlds, heat maps, overlays


def draw_world(fig: Figure, world, labels=True, objects=True, grey=True):
    """Room outlines and names, mapped objects as translucent footprints (the map in grey when
    ``grey``; a heat map's :meth:`Figure.raster` draws it itself)."""
    if grey:
        fig.raster(world.map)
    if objects:
        for obj in world.objects:
            fig.polygon(obj.footprint, fill=_rgba("#2e8b57", 0.35), edge=_rgba("#1b5e3a", 0.35), lw_pt=0.6)
    for room in world.rooms:
        fig.polygon(room.polygon, edge=_rgba("#1f5fa8"), lw_pt=1.2, obstacle=False)
    if labels and objects:
        for obj in world.objects:
            pts = np.asarray(obj.footprint)
            # 6 pt is the smallest that stays legible at 150 dpi; drawn below the room names
            fig.text(pts[:, 0].mean(), pts[:, 1].mean(), obj.cls, 6, _rgba("#0b3d20"))
    if labels:
        for room in world.rooms:
            pts = np.asarray(room.polygon)
            fig.text(pts[:, 0].mean(), pts[:, 1].max() - 0.25, room.id.replace("_", " "), 8, _rgba("#1f5fa8"),
                     bold=True, anchor="mt", box=(255, 255, 255, 178))


def draw_overlays(fig: Figure, records, sensor=None):
    """Overlays from JSON Lines records: viewpoints, selected segments, goals, paths, targets."""
    d_min = getattr(sensor, "d_min_m", 0.8)
    d_max = getattr(sensor, "d_max_m", 3.5)
    fov = getattr(sensor, "fov_deg", 58.0)
    for r in records:  # the fields of view first: the markers stay visible over them
        if "best" in r and r.get("best"):
            b = r["best"]
            for s in r.get("best_segments", []):
                yaw = math.degrees(s["yaw"])
                fig.wedge(b["x"], b["y"], d_min, d_max, yaw - fov / 2, yaw + fov / 2, fill=_rgba("#00e5ff", 0.25),
                          edge=_rgba("#006064", 0.25))
    vps = [r for r in records if "x" in r and "y" in r and ("segments" in r or "row" in r)]
    for v in vps:
        fig.marker("o", v["x"], v["y"], 14, _rgba("#00bcd4"), _rgba("#000000"), 0.4, label="viewpoints")
    for r in records:
        if "path" in r and r["path"]:
            fig.line(np.asarray(r["path"], dtype=float), _rgba("#00e5ff"), 1.4, label="path")
    for r in records:
        if "frame_id" in r and "yaw" in r:
            fig.arrow(r["x"], r["y"], 0.5 * math.cos(r["yaw"]), 0.5 * math.sin(r["yaw"]), _rgba("#00e5ff"), 1.2)
        if "best" in r and r.get("best"):
            b = r["best"]
            fig.marker("*", b["x"], b["y"], 60, _rgba("#00e5ff"), _rgba("#000000"), 0.5, label="best viewpoint V*")
    for r in records:
        if "start_xy" in r:
            fig.marker("o", r["start_xy"][0], r["start_xy"][1], 70, _rgba("#76ff03"), _rgba("#000000"), 0.7, label="start")
        if "target" in r and "x" in r and ("support" in r or r.get("kind") == "ground-truth"):
            fig.marker("X", r["x"], r["y"], 90, _rgba("#ff1744"), _rgba("#ffffff"), 0.6, label=f"{r['target']} (truth)")


def plot_world(world, path, dpi=150, overwrite=True):
    """The world: map, rooms, objects. Returns what was drawn (:attr:`Figure.info`)."""
    fig = Figure(frame_limits(world), dpi)
    draw_world(fig, world)
    return fig.save(path, f"{world.path.name if world.path else 'world'}: {len(world.rooms)} rooms, "
                          f"{len(world.objects)} objects", 9, overwrite)


def plot_probmap(pm, world, path, overlays=(), sensor=None, dpi=150, overwrite=True, title=None, log=False):
    """Heat map of p(target | cell) over the map, with a colour bar, rooms, objects and overlays.
    Returns what was drawn (:attr:`Figure.info`: title, legend labels, colour-bar ticks, size)."""
    fig = Figure(frame_limits(world, pm.info), dpi)
    shown = pm.values[view_window(world)] if world is not None else pm.values
    pos = shown[shown > 0]
    norm = None
    if pos.size:
        vmax = float(pos.max())
        vmin = float(pos.min()) if pos.min() < vmax else 0.0  # one value: the bar from 0
        norm = (max(vmin, vmax * 1e-4), vmax, True) if log else (vmin, vmax, False)
    fig.raster(world.map if world is not None else None, pm.values if norm else None, pm.info, norm)
    if world is not None:
        draw_world(fig, world, grey=False)
    if norm:
        fig.colorbar(norm, f"p({pm.target} | cell): chance the target is in that cell\n"
                           f"(sums to 1 over the map; cell {pm.info.resolution:g} m)")
    if overlays:
        draw_overlays(fig, overlays, sensor)
    where = pm.room or "all rooms"
    return fig.save(path, title or f"p({pm.target} | cell), {where}", 10, overwrite)


def episode_overlays(record, trace, placement):
    """Overlays of a finished episode: the path, each look, the ground truth, the detecting look."""
    ov = [{"path": record.get("path", [])}, {"target": placement.target, "x": placement.x, "y": placement.y, "kind": "ground-truth"}]
    if record.get("path"):
        ov.append({"start_xy": list(record["path"][0])})
    ov += [{"x": t["x"], "y": t["y"], "row": 0} for t in trace]
    if record.get("found") and trace:
        last = trace[-1]
        ov.append({"best": {"x": last["x"], "y": last["y"]}, "best_segments": [{"yaw": last["yaw"]}]})
    return ov


def plot_episode_steps(pm, world, record, trace, placement, folder, sensor, dpi=130):
    """One PNG per look: the path so far and the segment being looked at (130 dpi: ~1040 px wide,
    the labels stay legible in the GIF)."""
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
              {"best": {"x": t["x"], "y": t["y"]}, "best_segments": [{"yaw": t["yaw"]}]}]
        plot_probmap(pm, world, folder / f"step_{i:03d}.png", overlays=ov, sensor=sensor, dpi=dpi,
                     title=f"look {i + 1}/{len(trace)}: room {t['room']}, segment {t['segment']}"
                           f"{' - detected' if t['detected'] else ''}")
    frames = sorted(folder.glob("step_*.png"))
    if frames:
        from PIL import Image  # Pillow comes with matplotlib

        images = [Image.open(f).convert("P", palette=Image.ADAPTIVE) for f in frames]
        with atomic_path(folder / "episode.gif") as tmp:
            images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:], duration=700, loop=0)
