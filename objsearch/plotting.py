"""Figures: worlds and probability heat maps (the only module that imports matplotlib.pyplot)."""

from __future__ import annotations

import math

import numpy as np

from .fileio import atomic_path


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def extent(info, window=None):
    """imshow extent (left, right, bottom, top) in metres of a map with yaw 0 (or of a (rows, cols)
    window of it)."""
    (r0, r1), (c0, c1) = ((0, info.height), (0, info.width)) if window is None else (
        (window[0].start, window[0].stop), (window[1].start, window[1].stop))
    res = info.resolution
    return (info.origin_x + c0 * res, info.origin_x + c1 * res,
            info.origin_y + (info.height - r1) * res, info.origin_y + (info.height - r0) * res)


FRAME_MARGIN_M = 0.6  # [m] around the rooms


def view_window(world) -> tuple[slice, slice]:
    """The cells shown around the rooms: images are cut to them, so drawing costs the house, not
    the map (the axes' limits hide the rest anyway)."""
    return world.room_box(None, int(math.ceil(FRAME_MARGIN_M / world.map.info.resolution)) + 1)


def _occupancy_rgb(omap) -> np.ndarray:
    grey = np.full(omap.data.shape, 0.80)
    grey[omap.free] = 1.0
    grey[omap.occupied] = 0.15
    return grey


def draw_world(ax, world, labels=True, objects=True):
    """Map in grey, room outlines and names, mapped objects as hatched footprints."""
    from matplotlib.patches import Polygon

    win = view_window(world)
    ax.imshow(_occupancy_rgb(world.map)[win], cmap="gray", vmin=0, vmax=1, extent=extent(world.map.info, win),
              interpolation="nearest", zorder=0)
    for room in world.rooms:
        ax.add_patch(Polygon(room.polygon, closed=True, fill=False, ec="#1f5fa8", lw=1.2, zorder=3))
        if labels:
            pts = np.asarray(room.polygon)
            ax.text(pts[:, 0].mean(), pts[:, 1].max() - 0.25, room.id.replace("_", " "), ha="center", va="top",
                    fontsize=8, fontweight="bold", color="#1f5fa8", zorder=5,
                    bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.7})
    if objects:
        for obj in world.objects:
            ax.add_patch(Polygon(obj.footprint, closed=True, fc="#2e8b57", ec="#1b5e3a", alpha=0.35, lw=0.6, zorder=2))
            if labels:
                pts = np.asarray(obj.footprint)
                # 6 pt is the smallest that stays legible at 150 dpi; drawn below the room names
                ax.text(pts[:, 0].mean(), pts[:, 1].mean(), obj.cls, ha="center", va="center", fontsize=6,
                        color="#0b3d20", zorder=4, clip_on=True)
    _frame(ax, world)


def _frame(ax, world):
    rows, cols = np.nonzero(world.room_labels >= 0)
    if rows.size:
        from .mapio import cell_to_world

        xs, ys = cell_to_world(world.map.info, rows, cols)
        m = FRAME_MARGIN_M
        ax.set_xlim(xs.min() - m, xs.max() + m)
        ax.set_ylim(ys.min() - m, ys.max() + m)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def draw_overlays(ax, records, sensor=None):
    """Overlays from JSON Lines records: viewpoints, selected segments, goals, paths, targets."""
    from matplotlib.patches import Wedge

    d_min = getattr(sensor, "d_min_m", 0.8)
    d_max = getattr(sensor, "d_max_m", 3.5)
    fov = getattr(sensor, "fov_deg", 58.0)
    vps = [r for r in records if "x" in r and "y" in r and ("segments" in r or "row" in r)]
    if vps:
        ax.scatter([v["x"] for v in vps], [v["y"] for v in vps], s=14, c="#00bcd4", ec="k", lw=0.4, zorder=6, label="viewpoints")
    for r in records:
        if "start_xy" in r:
            ax.scatter([r["start_xy"][0]], [r["start_xy"][1]], s=70, marker="o", c="#76ff03", ec="k", lw=0.7, zorder=9,
                       label="start")
        if "path" in r and r["path"]:
            p = np.asarray(r["path"], dtype=float)
            ax.plot(p[:, 0], p[:, 1], "-", color="#00e5ff", lw=1.4, zorder=7, label="path")
        if "best" in r and r.get("best"):
            b = r["best"]
            ax.scatter([b["x"]], [b["y"]], s=60, marker="*", c="#00e5ff", ec="k", lw=0.5, zorder=8, label="best viewpoint V*")
            for s in r.get("best_segments", []):
                yaw = math.degrees(s["yaw"])
                ax.add_patch(Wedge((b["x"], b["y"]), d_max, yaw - fov / 2, yaw + fov / 2, width=d_max - d_min,
                                   fc="#00e5ff", ec="#006064", alpha=0.25, zorder=6))
        if "frame_id" in r and "yaw" in r:
            ax.annotate("", xy=(r["x"] + 0.5 * math.cos(r["yaw"]), r["y"] + 0.5 * math.sin(r["yaw"])), xytext=(r["x"], r["y"]),
                        arrowprops={"arrowstyle": "->", "color": "#00e5ff", "lw": 1.2}, zorder=8)
        if "target" in r and "x" in r and ("support" in r or r.get("kind") == "ground-truth"):
            ax.scatter([r["x"]], [r["y"]], s=90, marker="X", c="#ff1744", ec="white", lw=0.6, zorder=9, label=f"{r['target']} (truth)")
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        uniq = dict(zip(labels, handles))
        # "best": the corner with the fewest markers, lines and footprints under it
        ax.legend(uniq.values(), uniq.keys(), fontsize=6, loc="best", framealpha=0.85)


def plot_world(world, path, dpi=150, overwrite=True):
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 6))
    draw_world(ax, world)
    ax.set_title(f"{world.path.name if world.path else 'world'}: {len(world.rooms)} rooms, {len(world.objects)} objects", fontsize=9)
    _save(fig, path, dpi, overwrite)


def plot_probmap(pm, world, path, overlays=(), sensor=None, dpi=150, overwrite=True, title=None, log=False):
    """Heat map of p(target | cell) over the map, with a colour bar, rooms, objects and overlays."""
    from matplotlib.colors import LogNorm

    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 6))
    if world is not None:
        draw_world(ax, world, labels=True, objects=True)
    win = view_window(world) if world is not None else None
    shown = pm.values if win is None else pm.values[win]
    values = np.ma.masked_where(shown <= 0, shown)
    norm = None
    if log and values.count():
        norm = LogNorm(vmin=max(values.min(), values.max() * 1e-4), vmax=values.max())
    im = ax.imshow(values, cmap="inferno", extent=extent(pm.info, win), interpolation="nearest", alpha=0.85, zorder=1,
                   norm=norm)
    cb = fig.colorbar(im, ax=ax, shrink=0.8)
    # probabilities per cell are ~1e-4: ticks as 2.0 with a x1e-4 offset, not 0.00020
    if norm is None:
        cb.formatter.set_powerlimits((-2, 3))
        cb.update_ticks()
    cb.set_label(f"p({pm.target} | cell): chance the target is in that cell\n"
                 f"(sums to 1 over the map; cell {pm.info.resolution:g} m)", fontsize=8)
    if overlays:
        draw_overlays(ax, overlays, sensor)
    where = pm.room or "all rooms"
    ax.set_title(title or f"p({pm.target} | cell), {where}", fontsize=10)
    if world is None:
        ax.set_aspect("equal")
    _save(fig, path, dpi, overwrite)


def _save(fig, path, dpi, overwrite, bottom=0.08, left=0.08):
    plt = _plt()
    try:
        # fixed margins, one draw: bbox_inches="tight" (and the tight layout engine) draw every
        # figure twice, once to measure it; that was 45 % of the quick start
        fig.subplots_adjust(left=left, right=0.98, bottom=bottom, top=0.94)
        with atomic_path(path, overwrite=overwrite) as tmp:
            # zlib level 1: a third of level 6's time for files ~20 % larger
            fig.savefig(tmp, dpi=dpi, format="png", pil_kwargs={"compress_level": 1})
    finally:
        plt.close(fig)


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
