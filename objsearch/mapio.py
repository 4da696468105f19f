"""ROS map_server maps: read the YAML + image pair, interpret it as ROS 1 map_server does, write it back.

Conventions (see docs/formats.md):

* Arrays are indexed ``(row, col)`` in **image order**: row 0 is the top row of the image file.
  ``nav_msgs/OccupancyGrid`` stores the bottom row first; :meth:`OccupancyMap.ros_grid` gives that
  order. The flip between the two lives in :func:`cell_to_world` / :func:`world_to_cell` only.
* The YAML ``origin`` is the pose ``(x, y, yaw)`` of the lower-left corner of the lower-left pixel,
  in metres and radians, in the map frame. World coordinates refer to cell centres.
* Occupancy values follow ROS 1 map_server (Noetic, ``image_loader.cpp``): 0 free, 100 occupied,
  -1 unknown, 1..99 in scale mode, the raw byte (wrapped to int8) in raw mode.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import InputError, MissingFileError, field_error
from .fileio import atomic_path, atomic_text, read_yaml_mapping

FREE = 0
OCCUPIED = 100
UNKNOWN = -1

MODES = ("trinary", "scale", "raw")

#: the largest map read (docs/formats.md, Limits): 250 m x 250 m at 5 cm. Checked from the image
#: header, before the pixels are decoded: a 12,000 x 12,000 PGM needed over 1 GiB as float64.
MAX_MAP_CELLS = 25_000_000
YAML_KEYS = {"image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh", "mode"}


@dataclass(frozen=True)
class MapInfo:
    """The geometry of a map: what is needed to convert between cells and metres."""

    width: int  # [cells]
    height: int  # [cells]
    resolution: float  # [m / cell]
    origin_x: float  # [m]
    origin_y: float  # [m]
    origin_yaw: float = 0.0  # [rad]

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(x_min, y_min, x_max, y_max) of the map's outer edges in metres (axis-aligned box)."""
        corners = np.array([[0, 0], [self.width, 0], [0, self.height], [self.width, self.height]], float)
        c, s = math.cos(self.origin_yaw), math.sin(self.origin_yaw)
        xs = self.origin_x + self.resolution * (c * corners[:, 0] - s * corners[:, 1])
        ys = self.origin_y + self.resolution * (s * corners[:, 0] + c * corners[:, 1])
        return float(xs.min()), float(ys.min()), float(xs.max()), float(ys.max())


def cell_to_world(info: MapInfo, row, col):
    """Centre of cell ``(row, col)`` (image order, row 0 at the top) in map-frame metres.

    ``x = ox + (col + 0.5) * res`` and ``y = oy + (height - row - 0.5) * res`` when yaw is 0, the
    cell-centre convention of nav2's ``PyCostmap2D.mapToWorld`` with the image's row flip.
    Accepts scalars or arrays; returns ``(x, y)``.
    """
    row = np.asarray(row, dtype=float)
    col = np.asarray(col, dtype=float)
    lx = (col + 0.5) * info.resolution
    ly = (info.height - row - 0.5) * info.resolution
    if info.origin_yaw == 0.0:
        return info.origin_x + lx, info.origin_y + ly
    c, s = math.cos(info.origin_yaw), math.sin(info.origin_yaw)
    return info.origin_x + c * lx - s * ly, info.origin_y + s * lx + c * ly


def world_to_fractional_cell(info: MapInfo, x, y):
    """Continuous ``(row, col)`` of a map-frame point; cell centres sit at integer values."""
    x = np.asarray(x, dtype=float) - info.origin_x
    y = np.asarray(y, dtype=float) - info.origin_y
    if info.origin_yaw != 0.0:
        c, s = math.cos(info.origin_yaw), math.sin(info.origin_yaw)
        x, y = c * x + s * y, -s * x + c * y
    col = x / info.resolution - 0.5
    row = info.height - y / info.resolution - 0.5
    return row, col


def world_to_cell(info: MapInfo, x, y):
    """Integer ``(row, col)`` of the cell containing the map-frame point ``(x, y)`` in metres.

    The result may lie outside the grid; check with :func:`in_bounds`.
    """
    row, col = world_to_fractional_cell(info, x, y)
    return np.floor(row + 0.5).astype(int), np.floor(col + 0.5).astype(int)


def in_bounds(info: MapInfo, row, col):
    row = np.asarray(row)
    col = np.asarray(col)
    return (row >= 0) & (row < info.height) & (col >= 0) & (col < info.width)


@dataclass
class OccupancyMap:
    """A map_server map: its YAML fields and the interpreted occupancy grid.

    ``data`` has shape ``(height, width)``, dtype int8, image order (row 0 = top of the image).
    """

    info: MapInfo
    data: np.ndarray
    mode: str = "trinary"
    negate: bool = False
    occupied_thresh: float = 0.65
    free_thresh: float = 0.196
    image_path: Path | None = None
    yaml_path: Path | None = None
    warnings: list[str] = field(default_factory=list)

    @property
    def free(self) -> np.ndarray:
        """Boolean mask of free cells (value 0)."""
        return self.data == FREE

    @property
    def occupied(self) -> np.ndarray:
        """Cells a camera cannot see through and a robot cannot enter (value 100; in scale mode > 50)."""
        if self.mode == "scale":
            return self.data > 50
        return self.data == OCCUPIED

    @property
    def unknown(self) -> np.ndarray:
        return self.data == UNKNOWN

    def ros_grid(self) -> np.ndarray:
        """The grid in ``nav_msgs/OccupancyGrid`` order: row 0 is the map's bottom row."""
        return np.ascontiguousarray(self.data[::-1])

    def counts(self) -> dict[str, int]:
        d = self.data
        return {
            "free": int(np.count_nonzero(d == FREE)),
            "occupied": int(np.count_nonzero(d == OCCUPIED)),
            "unknown": int(np.count_nonzero(d == UNKNOWN)),
            "other": int(np.count_nonzero((d != FREE) & (d != OCCUPIED) & (d != UNKNOWN))),
        }

    def summary(self) -> dict:
        """Plain-data description used by ``objsearch map show``."""
        i = self.info
        x0, y0, x1, y1 = i.bounds
        return {
            "yaml": str(self.yaml_path) if self.yaml_path else None,
            "image": str(self.image_path) if self.image_path else None,
            "width": i.width,
            "height": i.height,
            "resolution": i.resolution,
            "origin": [i.origin_x, i.origin_y, i.origin_yaw],
            "mode": self.mode,
            "negate": bool(self.negate),
            "occupied_thresh": self.occupied_thresh,
            "free_thresh": self.free_thresh,
            "cells": self.counts(),
            "bounds_m": {"x_min": x0, "y_min": y0, "x_max": x1, "y_max": y1},
            "size_m": [i.width * i.resolution, i.height * i.resolution],
        }


# ---------------------------------------------------------------------------------------------
# Images


_PNM_TOKEN = re.compile(rb"\s*(?:#[^\n]*\n\s*)*(\S+)")


def check_map_size(path, width: int, height: int) -> None:
    """Refuse an image whose header announces more than :data:`MAX_MAP_CELLS` cells."""
    if width <= 0 or height <= 0:
        raise InputError(f"{path}: image header has invalid size {width} x {height}")
    if width * height > MAX_MAP_CELLS:
        raise InputError(f"{path}: {width} x {height} cells is above the limit of {MAX_MAP_CELLS:,} cells "
                         "(docs/formats.md, Limits)")


def image_header_size(path) -> tuple[int, int] | None:
    """(width, height) from a PNG or BMP header without decoding it; None for other formats."""
    import struct

    with open(path, "rb") as fh:
        head = fh.read(32)
    if head[:8] == b"\x89PNG\r\n\x1a\n":
        if len(head) < 24 or head[12:16] != b"IHDR":
            raise InputError(f"{path}: truncated PNG header")
        return struct.unpack(">II", head[16:24])
    if head[:2] == b"BM" and len(head) >= 26:
        w, h = struct.unpack("<ii", head[18:26])
        return w, abs(h)  # a negative height marks a top-down BMP
    return None


def read_pgm(path: str | os.PathLike) -> np.ndarray:
    """Read a PGM (P2 ASCII or P5 binary, maxval up to 65535) as a float array scaled to 0..255.

    A maxval other than 255 is rescaled to 0..255 and rounded, as an 8-bit loader would see it.
    Truncated or malformed files raise :class:`InputError` naming the file.
    """
    path = Path(path)
    raw = path.read_bytes()
    pos = 0
    tokens = []
    for _ in range(4):
        m = _PNM_TOKEN.match(raw, pos)
        if not m:
            raise InputError(f"{path}: truncated PGM header")
        tokens.append(m.group(1))
        pos = m.end()
    magic = tokens[0]
    if magic not in (b"P2", b"P5"):
        raise InputError(f"{path}: not a greyscale PGM (magic {magic[:2]!r}, expected P2 or P5)")
    try:
        width, height, maxval = (int(t) for t in tokens[1:])
    except ValueError:
        raise InputError(f"{path}: malformed PGM header") from None
    if width <= 0 or height <= 0 or not 0 < maxval < 65536:
        raise InputError(f"{path}: PGM header has invalid size {width}x{height} or maxval {maxval}")
    check_map_size(path, width, height)
    n = width * height
    if magic == b"P5":
        pos += 1  # exactly one whitespace byte separates the header from the raster
        dtype = np.dtype(">u2") if maxval > 255 else np.dtype("u1")
        need = n * dtype.itemsize
        if len(raw) - pos < need:
            raise InputError(f"{path}: truncated PGM: {len(raw) - pos} bytes of pixels, expected {need}")
        values = np.frombuffer(raw, dtype=dtype, count=n, offset=pos).astype(np.float64)
    else:
        body = re.sub(rb"#[^\n]*", b"", raw[pos:]).split()
        if len(body) < n:
            raise InputError(f"{path}: truncated PGM: {len(body)} pixels, expected {n}")
        if not all(t.isdigit() for t in body[:n]):
            raise InputError(f"{path}: PGM pixel data must be non-negative integers")
        values = np.array([int(t) for t in body[:n]], dtype=np.float64)
    if values.max(initial=0) > maxval:
        raise InputError(f"{path}: PGM pixel value above maxval {maxval}")
    img = values.reshape(height, width)
    if maxval != 255:
        img = np.rint(img * (255.0 / maxval))
    return img


def read_image_channels(path: str | os.PathLike) -> tuple[np.ndarray, bool]:
    """Read a map image as ``(pixels, has_alpha)``, pixels float of shape (H, W, C) in 0..255."""
    path = Path(path)
    if path.suffix.lower() in (".pgm", ".pnm"):
        return read_pgm(path)[:, :, None], False
    size = image_header_size(path)
    if size is not None:
        check_map_size(path, *size)
    # other formats OpenCV reads: its own pixel limit, set to ours before its first decode
    os.environ.setdefault("OPENCV_IO_MAX_IMAGE_PIXELS", str(MAX_MAP_CELLS))
    import cv2

    try:
        img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    except cv2.error:
        img = None
    if img is None:
        raise InputError(f"{path}: cannot decode image (supported: PGM, PNG, BMP)")
    check_map_size(path, img.shape[1], img.shape[0])
    img = np.asarray(img)
    if img.dtype == np.uint16:
        img = np.rint(img.astype(np.float64) * (255.0 / 65535.0))
    img = img.astype(np.float64)
    if img.ndim == 2:
        return img[:, :, None], False
    return img, img.shape[2] in (2, 4)


def interpret(
    pixels: np.ndarray,
    has_alpha: bool,
    mode: str,
    negate: bool,
    occupied_thresh: float,
    free_thresh: float,
) -> np.ndarray:
    """Occupancy values of ROS 1 map_server (Noetic ``loadMapFromFile``) for an image.

    Parameters
    ----------
    pixels : (H, W, C) float array of 0..255 channel values, image order.
    has_alpha : whether the last channel is alpha.
    mode : ``trinary`` | ``scale`` | ``raw``.

    Notes
    -----
    Channels are averaged (alpha included in trinary mode, as map_server does), ``negate`` flips the
    average, ``occ = (255 - avg) / 255``; ``occ > occupied_thresh`` → 100, ``occ < free_thresh`` → 0,
    otherwise -1 (trinary, or a fully transparent pixel in scale mode) or ``1 + 98 * ratio``
    truncated (scale). Raw mode stores the average truncated to a byte, which int8 wraps above 127.
    """
    n_channels = pixels.shape[2]
    if mode == "trinary" or not has_alpha:
        avg_channels = n_channels
    else:
        avg_channels = n_channels - 1
    # map_server sums integer bytes, then divides in double precision
    color_avg = pixels[:, :, :avg_channels].sum(axis=2) / float(avg_channels)
    if n_channels == 1:
        alpha = np.ones(pixels.shape[:2])
    elif has_alpha:
        alpha = pixels[:, :, -1]
    else:
        # map_server reads the last byte of every multi-channel pixel as alpha; for an RGB image
        # that is blue (OpenCV's channel 0), so scale mode marks blue == 0 pixels unknown. Kept
        # for fidelity to Noetic.
        alpha = pixels[:, :, 0]
    if negate:
        color_avg = 255.0 - color_avg
    if mode == "raw":
        return np.trunc(color_avg).astype(np.uint8).view(np.int8)
    occ = (255.0 - color_avg) / 255.0
    out = np.full(color_avg.shape, UNKNOWN, dtype=np.int8)
    if mode == "scale":
        ratio = (occ - free_thresh) / (occupied_thresh - free_thresh)
        scaled = np.trunc(1.0 + 98.0 * ratio)
        partial = (alpha >= 1.0) & (occ >= free_thresh) & (occ <= occupied_thresh)
        out[partial] = scaled[partial].astype(np.int8)
    out[occ < free_thresh] = FREE
    out[occ > occupied_thresh] = OCCUPIED
    return out


# ---------------------------------------------------------------------------------------------
# YAML


def _number(doc: dict, key: str, path, default=None) -> float:
    if key not in doc:
        if default is None:
            raise field_error(path, key, "missing")
        return default
    v = doc[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise field_error(path, key, f"expected a number, got {v!r}")
    if not math.isfinite(v):
        raise field_error(path, key, f"must be finite, got {v}")
    return float(v)


def parse_map_yaml(doc: dict, path) -> dict:
    """Validate the fields of a map_server YAML; returns them normalised. Errors name the field."""
    if "image" not in doc:
        raise field_error(path, "image", "missing")
    if not isinstance(doc["image"], str) or not doc["image"]:
        raise field_error(path, "image", f"expected a file name, got {doc['image']!r}")
    resolution = _number(doc, "resolution", path)
    if not 0 < resolution <= 100:
        raise field_error(path, "resolution", f"must lie in (0, 100] m/cell, got {resolution}")
    origin = doc.get("origin")
    if origin is None:
        raise field_error(path, "origin", "missing")
    if not isinstance(origin, (list, tuple)) or len(origin) != 3:
        raise field_error(path, "origin", f"expected [x, y, yaw], got {origin!r}")
    for i, v in enumerate(origin):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or abs(v) > 1e6:
            raise field_error(path, f"origin[{i}]", f"expected a finite number within +/-1e6, got {v!r}")
    occ = _number(doc, "occupied_thresh", path)
    free = _number(doc, "free_thresh", path)
    for key, v in (("occupied_thresh", occ), ("free_thresh", free)):
        if not 0.0 <= v <= 1.0:
            raise field_error(path, key, f"must lie in [0, 1], got {v}")
    if free >= occ:
        raise field_error(path, "free_thresh", f"must be below occupied_thresh ({free} >= {occ})")
    negate = doc.get("negate", 0)
    if negate not in (0, 1, True, False):
        raise field_error(path, "negate", f"expected 0 or 1, got {negate!r}")
    mode = doc.get("mode", "trinary")
    if not isinstance(mode, str) or mode.lower() not in MODES:
        raise field_error(path, "mode", f"expected one of {', '.join(MODES)}, got {mode!r}")
    warnings = [f"{path}: {k}: unknown key, ignored" for k in sorted(set(doc) - YAML_KEYS)]
    return {
        "image": doc["image"],
        "resolution": resolution,
        "origin": [float(v) for v in origin],
        "occupied_thresh": occ,
        "free_thresh": free,
        "negate": bool(negate),
        "mode": mode.lower(),
        "warnings": warnings,
    }


def load_map(yaml_path: str | os.PathLike) -> OccupancyMap:
    """Load a map_server map (YAML + image) and interpret it as ROS 1 map_server does.

    The image path is taken relative to the YAML's folder unless absolute.
    """
    yaml_path = Path(yaml_path)
    doc = read_yaml_mapping(yaml_path, "map YAML")
    fields = parse_map_yaml(doc, yaml_path)
    image_path = Path(fields["image"])
    if not image_path.is_absolute():
        image_path = yaml_path.parent / image_path
    if not image_path.is_file():
        raise MissingFileError(f"{yaml_path}: image: file {image_path} not found")
    try:
        pixels, has_alpha = read_image_channels(image_path)
    except InputError as exc:
        raise InputError(f"{yaml_path}: image: {exc}") from None
    data = interpret(
        pixels, has_alpha, fields["mode"], fields["negate"], fields["occupied_thresh"], fields["free_thresh"]
    )
    ox, oy, oyaw = fields["origin"]
    info = MapInfo(data.shape[1], data.shape[0], fields["resolution"], ox, oy, oyaw)
    return OccupancyMap(
        info=info,
        data=data,
        mode=fields["mode"],
        negate=fields["negate"],
        occupied_thresh=fields["occupied_thresh"],
        free_thresh=fields["free_thresh"],
        image_path=image_path,
        yaml_path=yaml_path,
        warnings=fields["warnings"],
    )


def save_map(
    omap: OccupancyMap,
    yaml_path: str | os.PathLike,
    threshold_free: int = 25,
    threshold_occupied: int = 65,
    overwrite: bool = True,
) -> tuple[Path, Path]:
    """Write a map as ROS 1 map_saver does: a trinary P5 PGM (254 free, 0 occupied, 205 unknown).

    A cell with ``0 <= value <= threshold_free`` is free, ``value >= threshold_occupied`` occupied,
    anything else unknown (map_saver's defaults: 25 and 65). The YAML beside it names the image by
    its file name and carries the map's geometry, with the thresholds map_saver writes.
    """
    yaml_path = Path(yaml_path)
    pgm_path = yaml_path.with_suffix(".pgm")
    d = omap.data.astype(np.int16)
    img = np.full(d.shape, 205, dtype=np.uint8)
    img[(d >= 0) & (d <= threshold_free)] = 254
    img[d >= threshold_occupied] = 0
    i = omap.info
    header = f"P5\n# CREATOR: objsearch {i.resolution:.3f} m/pix\n{i.width} {i.height}\n255\n".encode()
    with atomic_path(pgm_path, overwrite=overwrite) as tmp:
        tmp.write_bytes(header + img.tobytes())
        with atomic_text(yaml_path, overwrite=overwrite) as fh:
            fh.write(
                f"image: {pgm_path.name}\nresolution: {i.resolution:.6f}\n"
                f"origin: [{i.origin_x:.6f}, {i.origin_y:.6f}, {i.origin_yaw:.6f}]\n"
                "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n\n"
            )
    return yaml_path, pgm_path
