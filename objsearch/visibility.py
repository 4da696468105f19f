"""The camera model: which cells a viewpoint covers, A(V), and its Q segments S(θ_q) (METHOD.md §2–3).

A cell P is covered from viewpoint V when ``d_min ≤ |P − V| ≤ d_max`` (cell centres, metres) and,
with occlusion on, when the line of sight reaches it. Segment q (q = 0..Q−1) faces yaw
ψ_q = 2π q / Q in the map frame and holds the covered cells whose bearing lies within ±FOV/2 of
ψ_q; with Q = 8 and a 58° FOV neighbouring segments overlap by 13°.

Line of sight is defined on the grid by a *parent chain*: the parent of offset (dr, dc) with
n = max(|dr|, |dc|) is ``round_half_away((dr, dc) · (n − 1) / n)``, one ring closer to V along the
straight line. P is visible when no cell strictly between V and P on its chain is opaque
(occupied or unknown, or off the map). The chain is a digital line (each link within half a cell
of the true ray), and the same rule is used by the fast stencil code and the per-cell reference,
which is what lets them agree exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from . import native
from .errors import InputError

# TurtleBot 2's Asus Xtion Pro Live
D_MIN_M = 0.8  # [m]
D_MAX_M = 3.5  # [m]
FOV_DEG = 58.0  # [deg] horizontal
SEGMENTS = 8


@dataclass(frozen=True)
class SensorModel:
    d_min_m: float = D_MIN_M
    d_max_m: float = D_MAX_M
    fov_deg: float = FOV_DEG
    segments: int = SEGMENTS
    occlusion: bool = False

    def __post_init__(self):
        if not (0 <= self.d_min_m < self.d_max_m) or not math.isfinite(self.d_max_m):
            raise InputError(f"sensor: need 0 <= d_min_m < d_max_m, got {self.d_min_m}, {self.d_max_m}")
        if not (0 < self.fov_deg <= 360):
            raise InputError(f"sensor: fov_deg must lie in (0, 360], got {self.fov_deg}")
        if not (isinstance(self.segments, int) and self.segments >= 1):
            raise InputError(f"sensor: segments must be a positive integer, got {self.segments}")

    def segment_yaws(self) -> np.ndarray:
        """ψ_q [rad] in the map frame, q = 0..Q−1."""
        return np.array([wrap_angle(2 * math.pi * q / self.segments) for q in range(self.segments)])


def wrap_angle(a):
    """Angle(s) wrapped to [−π, π)."""
    return (np.asarray(a) + math.pi) % (2 * math.pi) - math.pi


def _round_half_away(x: np.ndarray) -> np.ndarray:
    return np.sign(x) * np.floor(np.abs(x) + 0.5)


def parent_offset(dr: int, dc: int) -> tuple[int, int]:
    """The parent of offset (dr, dc) on its line of sight to (0, 0) (see module docstring)."""
    n = max(abs(dr), abs(dc))
    if n <= 1:
        return 0, 0
    f = (n - 1) / n
    return int(_round_half_away(np.array(dr * f))), int(_round_half_away(np.array(dc * f)))


@dataclass(frozen=True)
class Stencil:
    """Offsets around a viewpoint, sorted by ring, with parents and sector membership.

    ``dr, dc``: every offset with max(|dr|, |dc|) ≤ radius (ring order, origin first).
    ``parent``: index of each offset's parent. ``annulus``: indices whose distance lies in
    [d_min, d_max]. ``sectors``: (len(annulus), Q) float 0/1 membership of S(θ_q).
    """

    radius: int
    dr: np.ndarray
    dc: np.ndarray
    parent: np.ndarray
    ring_starts: np.ndarray
    annulus: np.ndarray
    distance_m: np.ndarray  # of the annulus offsets
    sectors: np.ndarray
    # the line-of-sight tree cut to what the annulus needs (its cells and their ancestors), ring
    # order: indices into dr/dc, each one's parent within the cut, ring starts, where the annulus lies
    los_cells: np.ndarray = None
    los_parent: np.ndarray = None
    los_ring_starts: np.ndarray = None
    los_annulus: np.ndarray = None
    los_inner: np.ndarray = None  # positions in los_cells of the cells outside the annulus
    #: (len(annulus), Q + 1) float32: ``sectors`` and a column of ones; 0/1 counts up to 2^24
    #: are exact in float32, so one product gives every segment's count and the annulus'
    count_weights: np.ndarray = None
    # the compiled look kernel's view of the sectors: membership as bytes, and the annulus
    # grouped by its row of sectors (each group's sum serves every segment it is in): the
    # positions of the annulus in group order, and where each group starts among them
    sector_bytes: np.ndarray = None
    group_order: np.ndarray = None
    group_starts: np.ndarray = None


@lru_cache(maxsize=16)
def stencil(resolution: float, sensor: SensorModel, map_yaw: float = 0.0) -> Stencil:
    """Build (and cache) the stencil of a sensor model at a map resolution [m/cell]."""
    R = int(math.floor(sensor.d_max_m / resolution + 1e-9))
    rr, cc = np.mgrid[-R : R + 1, -R : R + 1]
    dr, dc = rr.ravel(), cc.ravel()
    ring = np.maximum(np.abs(dr), np.abs(dc))
    order = np.lexsort((dc, dr, ring))
    dr, dc, ring = dr[order], dc[order], ring[order]
    index = np.empty((2 * R + 1, 2 * R + 1), dtype=np.int64)  # offset (dr, dc) -> its position in ring order
    index[dr + R, dc + R] = np.arange(len(dr))
    n = np.maximum(ring, 1)
    f = (n - 1) / n
    pr = _round_half_away(dr * f).astype(int)
    pc = _round_half_away(dc * f).astype(int)
    parent = index[pr + R, pc + R]
    parent[0] = 0
    ring_starts = np.searchsorted(ring, np.arange(R + 2))
    dist = resolution * np.hypot(dr, dc)
    eps = 1e-9
    annulus = np.flatnonzero((dist >= sensor.d_min_m - eps) & (dist <= sensor.d_max_m + eps) & (ring > 0))
    # bearing in the map frame: +col is +x, −row is +y (image order), plus the map's own yaw
    bearing = np.arctan2(-dr[annulus], dc[annulus]) + map_yaw
    half = math.radians(sensor.fov_deg) / 2
    yaws = sensor.segment_yaws()
    diff = np.abs(wrap_angle(bearing[:, None] - yaws[None, :]))
    sectors = (diff <= half + eps).astype(np.float64)
    need = np.zeros(len(dr), dtype=bool)
    need[annulus] = True
    for k in range(R, 0, -1):  # parents lie one ring in: mark them ring by ring, outside in
        a, b = ring_starts[k], ring_starts[k + 1]
        need[parent[a + np.flatnonzero(need[a:b])]] = True
    need[0] = True
    cells = np.flatnonzero(need)
    remap = np.full(len(dr), -1, dtype=np.int64)
    remap[cells] = np.arange(len(cells))
    los_parent = remap[parent[cells]]
    los_starts = np.searchsorted(ring[cells], np.arange(R + 2))
    in_annulus = np.zeros(len(cells), dtype=bool)
    in_annulus[remap[annulus]] = True
    weights = np.column_stack([sectors, np.ones(len(annulus))]).astype(np.float32)
    sector_bytes = np.ascontiguousarray(sectors > 0, dtype=np.uint8)
    group_order = group_starts = np.zeros(0, dtype=np.int64)
    if len(annulus):
        # each row packed to bytes, compared as one value: np.unique(axis=0)'s groups in its
        # (lexicographic) order, 5 ms instead of ~80 on the Xtion's stencil
        packed = np.packbits(sector_bytes, axis=1)
        group = np.unique(packed.view(f"V{packed.shape[1]}").ravel(), return_inverse=True)[1].ravel()
        group_order = np.argsort(group, kind="stable").astype(np.int64)
        group_starts = np.searchsorted(group[group_order], np.arange(group.max() + 2)).astype(np.int64)
    return Stencil(R, dr, dc, parent, ring_starts, annulus, dist[annulus], sectors,
                   cells, los_parent, los_starts, remap[annulus], np.flatnonzero(~in_annulus), weights,
                   sector_bytes, group_order, group_starts)


@dataclass
class Scene:
    """Everything a viewpoint needs to look at a probability map: padded flat arrays.

    The arrays cover a window of the map whose top-left cell is ``origin`` (row, col): a room's
    bounding box plus the sensor's reach, so that a look costs what the room costs. ``flat`` and
    ``unflat`` speak map cells; ``local`` gives indices into the window's own (unpadded) arrays.
    """

    prob: np.ndarray  # padded, flat float64
    searchable: np.ndarray  # padded, flat bool (1 byte a cell: a whole-house scene is read and written once per look)
    opaque: np.ndarray  # padded, flat bool
    width: int  # padded width
    pad: int
    shape: tuple[int, int]  # of the window
    origin: tuple[int, int] = (0, 0)  # map cell of the window's top-left cell

    @classmethod
    def build(cls, prob: np.ndarray, searchable: np.ndarray, opaque: np.ndarray, pad: int,
              origin: tuple[int, int] = (0, 0)) -> "Scene":
        """The scene of a window; its ``prob`` is ``prob · searchable`` (zero off R(r)), computed
        straight into the padded array (:meth:`prob_window` views it without the border)."""
        H, W = prob.shape
        P = pad + 1
        padded_prob = cls.padded(None, P, 0.0, np.float64, (H, W))
        np.multiply(prob, searchable, out=padded_prob.reshape(H + 2 * P, W + 2 * P)[P : P + H, P : P + W])
        return cls(padded_prob, cls.padded(searchable, P, False, bool),
                   cls.padded(opaque, P, True, bool), W + 2 * P, P, (H, W), (int(origin[0]), int(origin[1])))

    def prob_window(self) -> np.ndarray:
        """(H, W) view of ``prob`` over the window, without the border."""
        (H, W), P = self.shape, self.pad
        return self.prob.reshape(H + 2 * P, self.width)[P : P + H, P : P + W]

    @staticmethod
    def padded(a, P, fill, dtype, shape=None) -> np.ndarray:
        """``a`` inside a border of ``P`` cells of ``fill``, flat; each cell is written once (the
        interior is not filled first: on a map of millions of cells that pass is DRAM traffic).
        ``a`` None: the interior (of ``shape``) is left for the caller to write."""
        H, W = a.shape if a is not None else shape
        out = np.empty((H + 2 * P, W + 2 * P), dtype=dtype)
        out[:P] = fill
        out[P + H :] = fill
        out[P : P + H, :P] = fill
        out[P : P + H, P + W :] = fill
        if a is not None:
            out[P : P + H, P : P + W] = a
        return out.ravel()

    def offsets(self, st: "Stencil") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Flat offsets on this scene of ``st``'s annulus, of its line-of-sight cells and of those
        of them outside the annulus, kept per stencil (a look or a draw used to recompute them: a
        third of one draw's time)."""
        cache = self.__dict__.setdefault("_offsets", {})
        key = id(st)
        if key not in cache:
            off = st.dr * self.width + st.dc
            los = off[st.los_cells]
            cache[key] = (st, off[st.annulus], los, los[st.los_inner])  # st kept: its id stays its own
        return cache[key][1:]

    def codes(self) -> np.ndarray:
        """Padded flat uint8, bit 0 searchable and bit 1 opaque: one gather reads both (kept)."""
        c = self.__dict__.get("_codes")
        if c is None:
            c = self.__dict__["_codes"] = self.searchable.view(np.uint8) | (self.opaque.view(np.uint8) << 1)
        return c

    def with_prob(self, prob: np.ndarray) -> "Scene":
        """The same scene over another (window-sized) probability map, which is padded as given;
        what is kept per scene (offsets, codes) is shared, the grids being the same."""
        from dataclasses import replace

        out = replace(self, prob=self.padded(prob, self.pad, 0.0, np.float64))
        out.__dict__.update({k: v for k, v in self.__dict__.items() if k in ("_offsets", "_codes", "_kernel")})
        return out

    def flat(self, rows, cols) -> np.ndarray:
        return ((np.asarray(rows) - self.origin[0] + self.pad) * self.width
                + (np.asarray(cols) - self.origin[1] + self.pad))

    def unflat(self, idx):
        r, c = np.divmod(np.asarray(idx), self.width)
        return r - self.pad + self.origin[0], c - self.pad + self.origin[1]

    def local(self, idx) -> np.ndarray:
        """Flat indices into the window's (H, W) arrays of padded flat indices ``idx``."""
        r, c = np.divmod(np.asarray(idx), self.width)
        return (r - self.pad) * self.shape[1] + (c - self.pad)


def visible_mask(scene: Scene, st: Stencil, origins: np.ndarray) -> np.ndarray:
    """(B, len(st.dr)) bool: whether each stencil cell is in line of sight of each origin (the
    plain form of :func:`visible_annulus`, which the searches use; tests compare the two).

    Computed ring by ring: the path to a cell is clear when its parent's path is clear and the
    parent is not opaque; one vectorised step per ring, for all B viewpoints at once.
    """
    off = st.dr * scene.width + st.dc
    B = len(origins)
    clear = np.zeros((B, len(off)), dtype=bool)  # path clear up to and including the cell
    vis = np.zeros((B, len(off)), dtype=bool)
    clear[:, 0] = True
    vis[:, 0] = True
    for k in range(1, st.radius + 1):
        a, b = st.ring_starts[k], st.ring_starts[k + 1]
        par = st.parent[a:b]
        vis[:, a:b] = clear[:, par]
        clear[:, a:b] = vis[:, a:b] & ~scene.opaque[origins[:, None] + off[None, a:b]]
    return vis


def _walk_rings(st: Stencil, through: np.ndarray) -> np.ndarray:
    """Visibility over :attr:`Stencil.los_cells` from ``through`` (cells that do not block), ring
    by ring: a cell is visible when its parent is, and its path is clear onward when it is visible
    and does not block. ``through`` is (S, B) bool or (S,) uint64 (64 viewpoints per word); the
    origin (index 0) is visible and clear."""
    clear = np.empty_like(through)
    vis = np.empty_like(through)
    clear[0] = vis[0] = ~np.zeros((), dtype=through.dtype)
    for k in range(1, st.radius + 1):
        a, b = st.los_ring_starts[k], st.los_ring_starts[k + 1]
        v = clear[st.los_parent[a:b]]
        vis[a:b] = v
        clear[a:b] = v & through[a:b]
    return vis


def _pack(bits: np.ndarray) -> np.ndarray:
    """(B, n) uint8 0/1, B ≤ 64 → (n,) uint64 whose bit j is row j. Shifts and ORs over the rows
    (np.packbits along the rows' axis walks it with a stride: 7× slower here)."""
    B, n = bits.shape
    if B < 64:
        bits = np.concatenate([bits, np.zeros((64 - B, n), dtype=np.uint8)])
    rows = bits.reshape(8, 8, n)  # rows[b, i] = row 8 b + i: bit i of byte b of each word
    octets = rows[:, 0].copy()
    for i in range(1, 8):
        octets |= rows[:, i] << i
    return np.ascontiguousarray(octets.T).view("<u8").ravel()  # little-endian: byte b is bits 8b..8b+7


def _unpack(words: np.ndarray, B: int) -> np.ndarray:
    """The inverse of :func:`_pack`: (n,) uint64 → (B, n) uint8 0/1."""
    octets = np.ascontiguousarray(words.view(np.uint8).reshape(-1, 8).T)  # (8, n)
    out = np.empty((8, 8, len(words)), dtype=np.uint8)
    for i in range(8):
        np.right_shift(octets, i, out=out[:, i])
        out[:, i] &= 1
    return out.reshape(64, -1)[:B]


def _clear_bits(scene: Scene, st: Stencil, origins: np.ndarray, opaque_annulus: np.ndarray) -> np.ndarray:
    """(B, len(st.annulus)) uint8 0/1: line of sight from each of ≤ 64 origins, 64 viewpoints to
    a uint64 word per stencil cell; ``opaque_annulus`` (B, len(annulus)) 0/1 is the annulus' part
    of the opaque cells, already gathered by the caller, the rest of the line-of-sight cells are
    gathered here."""
    inner = scene.offsets(st)[2]
    through = np.empty(len(st.los_cells), dtype=np.uint64)
    through[st.los_annulus] = ~_pack(opaque_annulus)
    through[st.los_inner] = ~_pack(scene.opaque[origins[:, None] + inner[None, :]].view(np.uint8))
    return _unpack(_walk_rings(st, through)[st.los_annulus], len(origins))


def visible_annulus(scene: Scene, st: Stencil, origins: np.ndarray) -> np.ndarray:
    """(B, len(st.annulus)) bool: the annulus cells in line of sight of each origin.

    The same rule as :func:`visible_mask`, computed with the viewpoints as bits: 64 origins share
    one uint64 word per stencil cell, so each ring's step is one gather and one AND over words
    rather than over bytes of every origin, and only the cells the annulus needs (it and its
    ancestors, :attr:`Stencil.los_cells`) are visited.
    """
    origins = np.asarray(origins, dtype=np.int64)
    off_a, off_los, _ = scene.offsets(st)
    if len(origins) < 8:  # a few viewpoints (one look's segment): bytes beat packing 64 bits
        return _walk_rings(st, ~scene.opaque[off_los[:, None] + origins[None, :]])[st.los_annulus].T
    out = np.empty((len(origins), len(st.annulus)), dtype=bool)
    for s in range(0, len(origins), 64):
        o = origins[s : s + 64]
        out[s : s + len(o)] = _clear_bits(scene, st, o, scene.opaque[o[:, None] + off_a[None, :]].view(np.uint8))
    return out


def look(scene: Scene, st: Stencil, origins: np.ndarray, occlusion: bool, chunk: int = 64, same_bits: bool = True):
    """Sums over A(V) and over each S(θ_q) for viewpoints at padded flat indices ``origins``.

    Returns ``(p_sum, n_cells, seg_p_sum, seg_n_cells)`` of shapes (B,), (B,), (B, Q), (B, Q):
    the sum of p(o_τ | P) and the number of searchable cells covered.

    With the compiled kernel (``objsearch/native/look.c``; :func:`look_numpy` where it is not
    built or ``OBJSEARCH_NATIVE=0``) each viewpoint walks its stencil once, line of sight and
    mask in one pass, and sums as it goes. Against :func:`look_numpy`, its reference: the counts
    are the same integers; the probability sums add in another order (plain sums in C, numpy's
    pairwise sum and a BLAS product), so they agree to round-off, within 1e-12 relative
    (tests/test_native_look.py). The search's choices rank on :func:`objsearch.utility.tie_key`,
    so they do not depend on which path ran. ``chunk`` is :func:`look_numpy`'s; ``same_bits`` is
    accepted for callers written when searches needed numpy's bits, and changes nothing.
    """
    origins = np.ascontiguousarray(origins, dtype=np.int64)
    kernel = native.load("look")
    tables = _kernel_tables(scene, st) if kernel is not None else None
    if tables is None:
        return look_numpy(scene, st, origins, occlusion, chunk)
    B, Q = len(origins), st.sectors.shape[1]
    n, sn, p_sum, sp = np.empty(B), np.empty((B, Q)), np.empty(B), np.empty((B, Q))
    kernel.look(scene.codes(), scene.prob, *tables, origins, occlusion, n, sn, p_sum, sp)
    return p_sum, n, sp, sn


def _kernel_tables(scene: Scene, st: Stencil):
    """The stencil as ``native.look`` takes it, kept per scene: line-of-sight offsets on this
    scene, then the stencil's own tables (parents, the annulus' places among the line-of-sight
    cells, :attr:`Stencil.sector_bytes`, :attr:`Stencil.group_order`, :attr:`Stencil.group_starts`).
    None where the kernel cannot take the stencil (no annulus; offsets beyond ±2³⁰ cells)."""
    cache = scene.__dict__.setdefault("_kernel", {})
    key = id(st)
    if key not in cache:
        los = scene.offsets(st)[1]
        tables = None
        if len(st.annulus) and np.abs(los).max() < 2**30:
            tables = (np.ascontiguousarray(los, dtype=np.int64), st.los_parent, st.los_annulus, st.sector_bytes,
                      st.group_order, st.group_starts)
        cache[key] = (st, tables)  # st kept: its id stays its own
    return cache[key][1]


def look_numpy(scene: Scene, st: Stencil, origins: np.ndarray, occlusion: bool, chunk: int = 64):
    """:func:`look` in numpy: the fallback where the kernel is not built, and its reference.

    ``chunk`` viewpoints are gathered at a time: 64 keeps the temporaries (64 × |annulus| doubles, ~7 MB at d_max 3.5 m)
    near the cache; 256 was 1.65× slower without occlusion and 1.86× with (measured 2026-12-16, git history of docs/performance.md).
    With occlusion a chunk of up to 64 is one word of :func:`_clear_bits`.

    One gather of :meth:`Scene.codes` gives a chunk both R(r) and the opaque cells; buffers are
    reused across chunks (``np.take`` into them, not a fresh 7 MB array each time); counts come
    from one float32 product (exact). The probability sums are the same operations, in the same
    order, as the plain form (tests/test_fast_paths.py).
    """
    origins = np.asarray(origins, dtype=np.int64)
    B, Q = len(origins), st.sectors.shape[1]
    chunk = min(chunk, 64) if occlusion else chunk
    p_sum, sp = np.zeros(B), np.zeros((B, Q))
    counts = np.zeros((B, Q + 1), dtype=np.float32)
    off_a = scene.offsets(st)[0]
    codes = scene.codes()
    m = min(chunk, B)
    cells_buf = np.empty((m, len(off_a)), dtype=np.int64)
    code_buf = np.empty((m, len(off_a)), dtype=np.uint8)
    p_buf = np.empty((m, len(off_a)))
    for s in range(0, B, chunk):
        o = origins[s : s + chunk]
        b = len(o)
        cells = np.add(o[:, None], off_a[None, :], out=cells_buf[:b])
        w = np.take(codes, cells, out=code_buf[:b], mode="clip")  # "clip": no buffered copy; indices are in range
        if occlusion and b < 8:  # a few viewpoints: packing 64 bits for them is the larger cost
            w &= visible_annulus(scene, st, o).view(np.uint8)
        elif occlusion:
            w &= _clear_bits(scene, st, o, w >> 1)
        w &= 1  # searchable (and in line of sight)
        p = np.take(scene.prob, cells, out=p_buf[:b], mode="clip")
        p *= w
        p_sum[s : s + b] = p.sum(axis=1)
        sp[s : s + b] = p @ st.sectors
        counts[s : s + b] = w @ st.count_weights
    return p_sum, counts[:, Q].astype(np.float64), sp, counts[:, :Q].astype(np.float64)


def covered_cells(scene: Scene, st: Stencil, origin: int, occlusion: bool, q: int | None = None) -> np.ndarray:
    """Padded flat indices of A(V) ∩ R(r), the searchable cells viewpoint ``origin`` covers; with
    ``q``, only those of segment S(θ_q)."""
    cells = origin + scene.offsets(st)[0]
    keep = scene.searchable[cells]
    if q is not None:
        keep &= st.sectors[:, q] > 0
    if occlusion:
        keep &= visible_annulus(scene, st, np.array([origin]))[0]
    return cells[keep]


def segment_cells(scene: Scene, st: Stencil, origin: int, q: int, occlusion: bool) -> np.ndarray:
    """Padded flat indices of the searchable cells of segment q of a viewpoint (:func:`covered_cells`)."""
    return covered_cells(scene, st, origin, occlusion, q)


# ---------------------------------------------------------------------------------------------
# Reference implementation: per viewpoint, per cell, plain Python. Slow and obvious on purpose;
# tests/test_viewpoints.py checks the stencil code above against it.


def reference_look(prob, searchable, opaque, resolution, sensor: SensorModel, row, col, map_yaw=0.0):
    """p sums and cell counts over A(V) and each S(θ_q) for one viewpoint at cell (row, col)."""
    H, W = prob.shape
    half = math.radians(sensor.fov_deg) / 2
    yaws = [2 * math.pi * q / sensor.segments for q in range(sensor.segments)]
    p_sum = n = 0.0
    sp = [0.0] * sensor.segments
    sn = [0.0] * sensor.segments
    R = int(math.floor(sensor.d_max_m / resolution + 1e-9))  # no cell farther than d_max can count
    for r in range(max(0, row - R), min(H, row + R + 1)):
        for c in range(max(0, col - R), min(W, col + R + 1)):
            if not searchable[r, c]:
                continue
            dr, dc = r - row, c - col
            d = resolution * math.hypot(dr, dc)
            if max(abs(dr), abs(dc)) == 0 or d < sensor.d_min_m - 1e-9 or d > sensor.d_max_m + 1e-9:
                continue
            if sensor.occlusion and not reference_line_of_sight(opaque, row, col, r, c):
                continue
            p_sum += prob[r, c]
            n += 1
            bearing = math.atan2(-dr, dc) + map_yaw
            for q, yaw in enumerate(yaws):
                diff = abs((bearing - yaw + math.pi) % (2 * math.pi) - math.pi)
                if diff <= half + 1e-9:
                    sp[q] += prob[r, c]
                    sn[q] += 1
    return p_sum, n, sp, sn


def reference_line_of_sight(opaque, r0, c0, r1, c1) -> bool:
    """Walk the parent chain from (r1, c1) back to (r0, c0); any opaque cell in between blocks."""
    H, W = opaque.shape
    dr, dc = parent_offset(r1 - r0, c1 - c0)
    while (dr, dc) != (0, 0):
        r, c = r0 + dr, c0 + dc
        if not (0 <= r < H and 0 <= c < W) or opaque[r, c]:
            return False
        dr, dc = parent_offset(dr, dc)
    return True
