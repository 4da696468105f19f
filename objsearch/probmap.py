"""The room probability map p(o_τ | P) of METHOD.md §1: eq. (1) room choice, eq. (2) pixels.

The probability map is the *belief*; the :class:`~objsearch.world.World` is the truth it is built
on. Arrays are (H, W) float64 in the map's image order (row 0 = top), 0 outside the room, in
walls and in unknown space.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import InputError, MissingFileError
from .fileio import atomic_path, atomic_text, read_yaml_mapping
from .mapio import MapInfo
from .priors import Estimate, Priors
from .world import World

DEFAULT_SIGMA_M = 0.3  # [m] Gaussian spread of object probabilities (METHOD.md §1 decision)


@dataclass
class RankedRoom:
    room_id: str
    room_type: str
    probability: float  # p(o_τ | l_j)
    fallback: str | None = None
    #: [beyond] the room's share of the house's mass (``rank="mass"``), None when ranked by eq. (1) alone
    mass: float | None = None


def ranking_text(target: str, ranked) -> str:
    """One line for stderr: the rooms in the order searched, each with eq. (1)'s p(target | room)
    and, when ranked by mass, the room's share of the house's mass (the order's reason)."""
    if ranked and all(r.mass is not None for r in ranked):
        rooms = ", ".join(f"{r.room_id} {r.mass:.3f} (p {r.probability:.3f})" for r in ranked)
        return f"rooms by their share of the mass for {target} (p({target} | room) of eq. (1) beside): {rooms}"
    return f"p({target} | room) of eq. (1), highest first: " + ", ".join(f"{r.room_id} {r.probability:.3f}" for r in ranked)


@dataclass
class ProbMap:
    """A probability map over a world's grid, with where it came from."""

    values: np.ndarray  # (H, W) float64, image order
    info: MapInfo
    target: str
    room: str | None  # None: the whole house (--all-rooms)
    ranked_rooms: list[RankedRoom] = field(default_factory=list)
    meta: dict = field(default_factory=dict)
    world_path: Path | None = None
    path: Path | None = None


RANKS = ("prior", "mass")


@dataclass(frozen=True)
class Adjustment:
    """[beyond] A per-house adjustment of eq. (1)-(2) (objsearch/memory.py, docs/method.md (M3)).

    ``objects``: mapped object id → factor on its p(o_τ | o_s) (eq. 2's first line); ``floors``:
    room id → factor on the room's background (eq. 2's second line); ``rooms``: room id → factor
    on p(o_τ | l_j) when rooms are ranked by eq. (1) alone (``rank="prior"``; ranked by mass, the
    room's mass already holds its objects' and floor's factors). A missing id has factor 1.
    ``None`` instead of an Adjustment is eq. (1)-(2) untouched, bit for bit.
    """

    objects: dict = field(default_factory=dict)
    floors: dict = field(default_factory=dict)
    rooms: dict = field(default_factory=dict)


def rank_rooms(world: World, priors: Priors, target: str, rank: str = "prior", calibration: str = "support",
               background_scale: float = 1.0, adjust: Adjustment | None = None) -> list[RankedRoom]:
    """Eq. (1): rooms sorted by p(o_τ | l_j), highest first; ties keep the world's room order.

    r* = argmax_j p(o_τ | l_j) is the first entry. Room types no source covers use the target's
    marginal over rooms (see :meth:`objsearch.priors.Priors.object_room`).

    [beyond] ``rank="mass"`` sorts by the room's share of the house's unnormalised eq.-(2) values
    instead (:func:`room_mass`): p(o_τ | l_j) times what the room holds to put the target on, so a
    living room with a coffee table, a sofa and shelves outranks an exercise room of the same type
    prior, and a bare corridor of 2 m² is no first choice. ``mass`` then holds the share.

    [beyond] ``adjust`` (a house's memory, (M3)): ranked by prior, each p(o_τ | l_j) is multiplied
    by the room's factor; ranked by mass, each room's mass holds its objects' and floor's factors.
    """
    if rank not in RANKS:
        raise InputError(f"room_rank: expected one of {', '.join(RANKS)}, got {rank!r}")
    ranked = _rank_by_prior(world, priors, target)
    if rank == "prior":
        if adjust is not None and adjust.rooms:
            for r in ranked:
                r.probability *= adjust.rooms.get(r.room_id, 1.0)
            index = {r.id: k for k, r in enumerate(world.rooms)}
            ranked.sort(key=lambda r: (-r.probability, index[r.room_id]))
        return ranked
    masses = {r.room_id: room_mass(world, priors, target, r.room_id, r.probability, background_scale, calibration,
                                   adjust)
              for r in ranked}
    total = sum(masses.values())
    for r in ranked:
        r.mass = masses[r.room_id] / total if total > 0 else 1.0 / len(ranked)
    index = {r.id: k for k, r in enumerate(world.rooms)}
    return sorted(ranked, key=lambda r: (-r.mass, index[r.room_id]))


def room_mass(world: World, priors: Priors, target: str, room_id: str, room_prior: float,
              background_scale: float = 1.0, calibration: str = "support", adjust: Adjustment | None = None) -> float:
    """[beyond] Σ over room ``room_id``'s searchable cells of eq. (2)'s values before the room's
    normalisation: with ``calibration="support"`` p(o_τ | r)/p̄(o_τ) · Σ_P p(on s(P) | o_τ), the
    expected number of the target's placements the room's supports and floor hold, relative to
    the average room (docs/method.md, "Whole-house maps"). 0 for a room with no free cell."""
    window = world.room_box(room_id)
    support = world.searchable(room_id, window)
    if not support.any():
        return 0.0
    raw, _, _ = _room_raw(world, priors, target, room_id, room_prior, background_scale, window, calibration, support,
                          adjust)
    return float(raw[support].sum())


def _rank_by_prior(world: World, priors: Priors, target: str) -> list[RankedRoom]:
    priors.check_target(target)
    ranked, by_type = [], {}
    for room in world.rooms:
        # once per room type: a tiled or large house repeats its types, and a type's estimate
        # (a composition mixture for NYU's rooms) costs more than the rest of a room's ranking
        if room.type not in by_type:
            by_type[room.type] = priors.object_room(target, room.type)
        e = by_type[room.type]
        ranked.append(RankedRoom(room.id, room.type, e.probability, e.fallback))
    order = sorted(range(len(ranked)), key=lambda k: (-ranked[k].probability, k))
    return [ranked[k] for k in order]


CALIBRATIONS = ("none", "support")

#: arrays at least this large [bytes] come from :func:`map_zeros`'s anonymous mapping
LAZY_ZEROS_BYTES = 1 << 20


def map_zeros(shape: tuple[int, int]) -> np.ndarray:
    """A writable (H, W) float64 array of zeros whose memory is touched only where it is written.

    np.zeros of a map (32 MB at 2000 x 2000) costs a pass over the map once the allocator keeps
    freed blocks of that size on its heap (glibc does after the first free, up to 32 MB): calloc
    then clears all of it, 7 ms, more than a room's whole eq. (2). An anonymous mapping is zero
    pages the kernel fills on first write, so a map that holds one room costs that room's rows."""
    import mmap

    n = int(np.prod(shape)) * 8
    if n < LAZY_ZEROS_BYTES:
        return np.zeros(shape, dtype=np.float64)
    return np.frombuffer(mmap.mmap(-1, n), dtype=np.float64).reshape(shape)


def prior_gaps(world: World, priors: Priors) -> list[str]:
    """One line per room type and per mapped-object class of ``world`` that the priors do not know
    (whatever the target): room types no object–room source counts with the targets (eq. 1 then
    uses a composition mixture, a proxy or the average room), classes that neither the object–object nor the support sources have, directly or
    through a proxy (eq. 2 gives their cells the background value)."""
    lines = []
    room_givens = priors.givens("object-room")
    targets = sorted(priors.targets("object-room"))
    for rtype in sorted({r.type for r in world.rooms}):
        missing = [t for t in targets if priors.estimate("object-room", t, rtype) is None]
        if not missing:
            continue
        proxy = priors.proxies.get(rtype)
        mixed = [t for t in missing if priors.room_mixture(t, rtype) is not None]
        if mixed:  # the room's composition is counted (NYU), the targets are not: a mixture, not a guess
            how = "a mixture of the rooms that hold the target, weighted by composition (docs/method.md)"
        else:
            how = f"proxy {proxy!r}" if proxy in room_givens else "the average room"
        which = "no object–room prior" if len(missing) == len(targets) else \
            f"no object–room prior for {len(missing)} of {len(targets)} targets (e.g. {', '.join(missing[:4])})"
        lines.append(f"room type {rtype!r}: {which}, eq. (1) uses {how}")
    oo = priors.givens("object-object")
    for cls in sorted({o.cls for o in world.objects}):
        known, seen, c = False, set(), cls
        while c is not None and c not in seen:
            if c in oo or priors.support_known(c):
                known = True
                break
            seen.add(c)
            c = priors.proxies.get(c)
        if not known:
            lines.append(f"object class {cls!r}: no object–object or support prior, eq. (2) gives it the background value")
    return lines


def object_weights(world: World, priors: Priors, target: str, background: float,
                   indices=None) -> list[tuple[float, Estimate | None]]:
    """p(o_τ | o_s) for each mapped object, or those at ``indices``; ``background`` (eq. (2)'s
    second line, λ · p(o_τ | r*)) where the priors know nothing of c_s."""
    out = []
    for obj in (world.objects if indices is None else [world.objects[i] for i in indices]):
        e = priors.object_object(target, obj.cls)
        out.append((e.probability if e is not None else background, e))
    return out


def calibrated_weights(world: World, priors: Priors, target: str, room_prior: float,
                       indices=None) -> tuple[list[tuple[float, Estimate | None]], float]:
    """[beyond] Eq. (2)'s two branches on one scale (``calibration: support``, docs/method.md).

    The paper's numbers are in different units: p(o_τ | r) counts rooms (iTHOR: 19 of 20 kitchens
    hold a cup), p(o_τ | o_s) counts images (COCO: 40 % of images with a dining table show a cup),
    so a cell of floor outweighs a cell of table. Here every cell gets

        p(o_τ at P) = p(o_τ | r*) / p̄(o_τ) · p(on s(P) | o_τ),

    the room prior relative to the average room p̄ (the target's marginal over rooms), times the
    support model's share of the target's placements that stand on what covers P: a mapped object's
    class (direct or through a proxy), or the floor (count 0, smoothed). A class the support model
    does not have gets COCO's p(o_τ | c_s) times k_τ (:meth:`Priors.support_scale`); a class no
    source knows gets the floor's value. Returns the per-object (value, estimate) and the
    background (floor) value.
    """
    if not priors.has_support():
        raise InputError(f"{priors.path or 'priors'}: calibration support: the priors have no object-support source "
                         f"(build them with `objsearch priors build --receptacles ...`)")
    room = room_prior / priors.room_marginal(target)
    floor = priors.support_floor(target).probability * room
    k = priors.support_scale(target)
    out = []
    for obj in (world.objects if indices is None else [world.objects[i] for i in indices]):
        e = priors.support(target, obj.cls)
        if e is not None:
            out.append((e.probability * room, e))
            continue
        e = priors.object_object(target, obj.cls)
        out.append((k * e.probability * room, e) if e is not None else (floor, None))
    return out, floor


def gaussian_spread(values: np.ndarray, support: np.ndarray, sigma_px: float) -> np.ndarray:
    """Spread probability with a Gaussian of ``sigma_px`` cells, keep it on ``support``, renormalise.

    One filter pass (``scipy.ndimage.gaussian_filter``, ``mode="constant"``, truncated at 4 σ)
    over the support's bounding box, whatever the number of objects: the convolution is linear,
    so blurring the sum equals summing the blurred objects. No padding is needed: outside the
    support ``values`` count as 0, which is what ``mode="constant"`` assumes beyond the window,
    and only cells of the support are kept. Mass that the blur moves off the support (into walls)
    is returned by renormalising, so the result sums to what ``values`` summed to over the support.
    The result agrees with the same formula computed over the whole map to round-off (scipy's
    order of additions is its own; tests/test_fast_paths.py compares within 1e-12 relative).
    """
    from scipy.ndimage import gaussian_filter

    if sigma_px <= 0 or not support.any():
        return values * support
    rows = np.flatnonzero(support.any(axis=1))
    cols = np.flatnonzero(support.any(axis=0))
    window = (slice(rows[0], rows[-1] + 1), slice(cols[0], cols[-1] + 1))
    sub = values[window] * support[window]
    total = sub.sum()
    blurred = gaussian_filter(sub, sigma_px, mode="constant", truncate=4.0) * support[window]
    out = np.zeros_like(values, dtype=np.float64)
    s = blurred.sum()
    if s > 0:
        out[window] = blurred * (total / s)
    return out


def _room_raw(world, priors, target, room_id, room_prior, background_scale, window, calibration, support,
              adjust=None, masses=None):
    """Eq. (2)'s values over ``window`` before normalisation (0 off ``support``), the mask of cells
    that objects cover, and notices.

    ``adjust`` (:class:`Adjustment`): the house memory's factors (M3) on each object's p(o_τ | o_s)
    and on the room's background. ``masses``: a dict filled with each object's share of the sum
    (object id → Σ_P f(o_s, P) p(o_τ | o_s) over the room's cells) and the background's
    (``None`` → background × its cells), the generic masses π of (M1)."""
    notices = []
    f_sum = np.zeros(support.shape, dtype=np.float64)
    weighted = np.zeros(support.shape, dtype=np.float64)
    unknown = set()
    if not (0 < background_scale <= 1):
        raise InputError(f"background_scale: must lie in (0, 1], got {background_scale}")
    if calibration not in CALIBRATIONS:
        raise InputError(f"calibration: expected one of {', '.join(CALIBRATIONS)}, got {calibration!r}")
    # only the objects that reach the window: a room's map costs what its objects cost
    near = world.objects_in(window)
    if calibration == "support":
        weights, background = calibrated_weights(world, priors, target, room_prior, near)
        background *= background_scale
    else:
        background = background_scale * room_prior
        weights = object_weights(world, priors, target, background, near)
    if adjust is not None:
        background *= adjust.floors.get(room_id, 1.0)
    for k, (p_to, est) in zip(near, weights):
        obj, fp = world.objects[k], world.object_footprints[k]
        win, mask = fp.within(window)
        if not mask.any():
            continue
        if adjust is not None and est is not None:
            p_to = p_to * adjust.objects.get(obj.id, 1.0)
        if est is None:
            # a class the priors do not know says nothing: it is no o_s of eq. (2)'s sum, so where it
            # lies alone the second line holds (the background, not confidence x background)
            if (support[win] & mask).any():
                unknown.add(obj.cls)
            continue
        f = mask * obj.confidence
        f_sum[win] += f
        weighted[win] += f * p_to
        if masses is not None:
            masses[obj.id] = masses.get(obj.id, 0.0) + float((f * p_to)[support[win]].sum())
    if unknown:
        notices.append(f"no object–object or support prior for {', '.join(sorted(unknown))}: their cells get the background value")
    raw = np.where(f_sum > 0, weighted, background) * support
    if masses is not None:
        masses[None] = float(background * (support & ~(f_sum > 0)).sum())
    return raw, f_sum > 0, notices


def room_probability(
    world: World,
    priors: Priors,
    target: str,
    room_id: str,
    sigma_m: float = DEFAULT_SIGMA_M,
    room_prior: float | None = None,
    background_scale: float = 1.0,
    window: tuple[slice, slice] | None = None,
    calibration: str = "none",
    adjust: Adjustment | None = None,
) -> tuple[np.ndarray, list[str]]:
    """Eq. (2): p(o_τ | P) over the cells of room ``room_id``, summing to 1 over the room.

    With f(o_s, P) = g(o_s, P) · p(o_s)::

        p(o_τ | P) = Σ_s f(o_s, P) · p(o_τ | o_s)   where Σ_s f(o_s, P) > 0
        p(o_τ | P) = p(o_τ | r*)                   elsewhere in the room

    then normalised over the room; the first line's values (the objects' cells) are spread by a
    Gaussian of ``sigma_m`` metres (:func:`gaussian_spread`: cut to the room, renormalised to the
    objects' share), the second line's background stays as it is.

    [beyond] ``background_scale`` λ multiplies the second line (λ · p(o_τ | r*)); λ = 1 is the
    paper. Object–room priors counted per room (iTHOR) are much larger than per-image object–object
    priors (COCO), which makes empty floor hotter than furniture; λ < 1 restores the contrast.
    [beyond] ``calibration="support"`` puts both lines on one scale instead (:func:`calibrated_weights`);
    ``"none"`` is the paper's eq. (2) as written. The room's cells
    are R(r) = :meth:`World.searchable`. Returns the map and a list of notices (fallbacks used).
    With ``window`` (:meth:`World.room_box`) the map covers that window only: the same values,
    at the cost of the room rather than the map. [beyond] ``adjust``: a house memory's factors
    (:class:`Adjustment`, (M3)); None is eq. (2) exactly.

    Examples
    --------
    A room whose single object has p(o_s) = 0.5 and p(o_τ | o_s) = 0.6, room prior 0.1: the
    object's cells get 0.5 · 0.6 = 0.3, the rest 0.1, before normalisation (tests/test_probmap.py).
    """
    if window is None:
        # computed over the room's box, the same values (the blur stays on the room's cells),
        # then put into a map of zeros that is touched only there
        box = world.room_box(room_id)
        m, n = room_probability(world, priors, target, room_id, sigma_m, room_prior, background_scale, box, calibration,
                                adjust)
        out = map_zeros(world.map.data.shape)
        out[box] = m
        return out, n
    support = world.searchable(room_id, window)
    if not support.any():
        raise InputError(f"{world.path}: rooms: room {room_id!r} has no free cell to search")
    if room_prior is None:
        room_prior = priors.object_room(target, world.room(room_id).type).probability
    raw, on_objects, notices = _room_raw(world, priors, target, room_id, room_prior, background_scale, window,
                                         calibration, support, adjust)
    return _normalised(world, raw, on_objects, support, sigma_m, room_id, notices), notices


def _normalised(world, raw, on_objects, support, sigma_m, room_id, notices) -> np.ndarray:
    """Eq. (2)'s values normalised over the room, objects' share spread by the Gaussian."""
    # summed over the room's cells only, so that the window it is computed on does not round it
    total = raw[support].sum()
    if not total > 0:
        notices.append(f"priors give 0 everywhere in room {room_id!r}: using a uniform map")
        raw = support.astype(np.float64)
        total = raw.sum()
    raw = raw / total
    # the Gaussian spreads each object's probability around it (the sum of per-object blurs); the
    # background of the second line stays flat, so floor by a wall is worth as much as mid-room
    sigma_px = sigma_m / world.map.info.resolution
    return np.where(on_objects, 0.0, raw) + gaussian_spread(np.where(on_objects, raw, 0.0), support, sigma_px)


def build_probmap(
    world: World,
    priors: Priors,
    target: str,
    room_id: str | None = None,
    all_rooms: bool = False,
    sigma_m: float = DEFAULT_SIGMA_M,
    background_scale: float = 1.0,
    calibration: str = "none",
    rank: str = "prior",
    adjust: Adjustment | None = None,
) -> tuple[ProbMap, list[str]]:
    """The probability map a search starts from: room r* by eq. (1) unless ``room_id`` is given
    (``rank``: how rooms are ranked, :func:`rank_rooms`).

    With ``all_rooms`` the map covers the house and a cell's value is the probability that the
    target is in that cell: eq. (2)'s values before each room's normalisation (:func:`room_mass`),
    normalised over the house, each room's objects spread as in its own map. A room's share is
    thus p(o_τ | r) times what it holds to put the target on, and a small bare room is no hot spot
    (issue #29; before 0.3.0 each room summed to p(o_τ | r) / Σ_r' p(o_τ | r'), whatever its size).
    [beyond] ``adjust``: a house memory's factors (:class:`Adjustment`, docs/memory.md).
    """
    if not (isinstance(sigma_m, (int, float)) and math.isfinite(sigma_m) and sigma_m >= 0):
        raise InputError(f"sigma_m: must be a non-negative number of metres, got {sigma_m!r}")
    ranked = rank_rooms(world, priors, target, rank, calibration, background_scale, adjust)
    notices = [f"{r.room_id} ({r.room_type}): no object–room count for the target, {r.fallback}" for r in ranked if r.fallback]
    # each room's map is computed over its own box (the blur stays inside the room), so the house
    # costs the sum of its rooms: linear in cells, not rooms x cells
    margin = 0
    values = map_zeros(world.map.data.shape)
    if all_rooms:
        parts, total = [], 0.0
        for r in ranked:
            win = world.room_box(r.room_id, margin)
            support = world.searchable(r.room_id, win)
            if not support.any():
                notices.append(f"room {r.room_id!r} has no free cell: left out")
                continue
            # eq. (1)'s number before the memory's room factor: the objects and floor carry it here
            rp = r.probability / adjust.rooms.get(r.room_id, 1.0) if adjust is not None and rank == "prior" else r.probability
            raw, on_objects, n = _room_raw(world, priors, target, r.room_id, rp, background_scale, win,
                                           calibration, support, adjust)
            notices.extend(n)
            mass = float(raw[support].sum())
            parts.append((win, mass, _normalised(world, raw, on_objects, support, sigma_m, r.room_id, notices)))
            total += mass
        for win, mass, m in parts:
            values[win] += m * (mass / total if total > 0 else 1.0 / len(parts))
        room = None
    else:
        room = room_id if room_id is not None else ranked[0].room_id
        world.room(room)  # raises for an unknown id
        rp = next(r.probability for r in ranked if r.room_id == room)
        win = world.room_box(room, margin)
        values[win], n = room_probability(world, priors, target, room, sigma_m, rp, background_scale, win, calibration,
                                          adjust)
        notices.extend(n)
    meta = {"sigma_m": sigma_m, "background_scale": background_scale, "calibration": calibration, "room_rank": rank,
            "priors": priors.path, "smoothing_alpha": priors.alpha}
    return ProbMap(values, world.map.info, target, room, ranked, meta, world.path), notices


# ---------------------------------------------------------------------------------------------
# Files: a map-server-style YAML beside a .npy of float64 (lossless)


def save_probmap(pm: ProbMap, yaml_path: str | os.PathLike, overwrite: bool = True) -> Path:
    """Write ``NAME.yaml`` + ``NAME.npy``; the YAML keeps the map's geometry and the provenance."""
    import yaml

    yaml_path = Path(yaml_path)
    npy_path = yaml_path.with_suffix(".npy")
    i = pm.info
    world_rel = None
    if pm.world_path is not None:
        world_rel = os.path.relpath(Path(pm.world_path).resolve(), yaml_path.resolve().parent)
    doc = {
        "image": npy_path.name,
        "resolution": i.resolution,
        "origin": [i.origin_x, i.origin_y, i.origin_yaw],
        "width": i.width,
        "height": i.height,
        "objsearch": {
            "kind": "probability-map",
            "target": pm.target,
            "room": pm.room,
            "world": world_rel,
            "rooms_ranked": [
                {"id": r.room_id, "type": r.room_type, "p": float(r.probability), **({"fallback": r.fallback} if r.fallback else {})}
                for r in pm.ranked_rooms
            ],
            "sum": float(pm.values.sum()),
            **pm.meta,
        },
    }
    with atomic_path(npy_path, overwrite=overwrite) as tmp:
        with open(tmp, "wb") as fh:
            np.save(fh, pm.values.astype(np.float64))
        with atomic_text(yaml_path, overwrite=overwrite) as fh:
            fh.write("# objsearch probability map: p(target | cell), image order (row 0 = top), float64 in the .npy\n")
            yaml.safe_dump(doc, fh, sort_keys=False)
    return npy_path


def _load_npy(yaml_path, npy, shape):
    """The .npy array, its header checked first: shape equal to the YAML's, a real dtype, within
    the map size limit (a header claiming 50,000 x 50,000 is refused before 20 GB are asked for)."""
    from numpy.lib import format as npformat

    from .mapio import MAX_MAP_CELLS

    try:
        with open(npy, "rb") as fh:
            version = npformat.read_magic(fh)
            read = npformat.read_array_header_1_0 if version == (1, 0) else npformat.read_array_header_2_0
            hdr_shape, _, dtype = read(fh)
    except Exception:  # numpy's header parser raises ValueError, SyntaxError, tokenize errors...
        raise InputError(f"{yaml_path}: image: {npy} is not a .npy array") from None
    if len(hdr_shape) != 2 or tuple(hdr_shape) != tuple(shape):
        raise InputError(f"{yaml_path}: image: array of shape {tuple(hdr_shape)} does not match height/width {tuple(shape)}")
    if hdr_shape[0] * hdr_shape[1] > MAX_MAP_CELLS:
        raise InputError(f"{yaml_path}: image: {hdr_shape[1]} x {hdr_shape[0]} cells is above the limit of "
                         f"{MAX_MAP_CELLS:,} cells (docs/formats.md, Limits)")
    if dtype.kind not in "fiu":
        raise InputError(f"{yaml_path}: image: {npy} holds {dtype}, expected float64 probabilities")
    try:
        return np.load(npy, allow_pickle=False)
    except (ValueError, OSError, EOFError):
        raise InputError(f"{yaml_path}: image: {npy} is not a readable .npy array (truncated?)") from None


def load_probmap(yaml_path: str | os.PathLike) -> ProbMap:
    yaml_path = Path(yaml_path)
    doc = read_yaml_mapping(yaml_path, "probability map")
    meta = doc.get("objsearch")
    if not isinstance(meta, dict) or meta.get("kind") != "probability-map":
        raise InputError(f"{yaml_path}: objsearch.kind: not an objsearch probability map (make one with `objsearch probmap`)")
    if not isinstance(doc.get("image"), str) or not doc["image"]:
        raise InputError(f"{yaml_path}: image: expected the name of the .npy beside it, got {doc.get('image')!r}"[:200])
    npy = Path(doc["image"])
    if not npy.is_absolute():
        npy = yaml_path.parent / npy
    if not npy.is_file():
        raise MissingFileError(f"{yaml_path}: image: file {npy} not found")
    values = _load_npy(yaml_path, npy, (doc.get("height"), doc.get("width")))
    if values.ndim != 2 or values.shape != (doc.get("height"), doc.get("width")):
        raise InputError(f"{yaml_path}: image: array of shape {values.shape} does not match width/height")
    if not np.isfinite(values).all() or (values < 0).any():
        raise InputError(f"{yaml_path}: image: probabilities must be finite and non-negative")
    res = doc.get("resolution")
    origin = doc.get("origin")
    if isinstance(res, bool) or not isinstance(res, (int, float)) or not math.isfinite(res) or not 0 < res <= 100:
        raise InputError(f"{yaml_path}: resolution: expected a positive number [m/cell], got {res!r}"[:200])
    if not isinstance(origin, list) or len(origin) != 3 or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and abs(v) <= 1e6 for v in origin):
        raise InputError(f"{yaml_path}: origin: expected [x, y, yaw] finite numbers, got {origin!r}"[:200])
    info = MapInfo(values.shape[1], values.shape[0], float(res), *map(float, origin))
    for key in ("target", "room", "world"):
        if meta.get(key) is not None and not isinstance(meta[key], str):
            raise InputError(f"{yaml_path}: objsearch.{key}: expected a name, got {meta[key]!r}"[:200])
    rooms = meta.get("rooms_ranked") if meta.get("rooms_ranked") is not None else []
    if not isinstance(rooms, list) or not all(
            isinstance(r, dict) and isinstance(r.get("id"), str) and isinstance(r.get("type"), str)
            and isinstance(r.get("p"), (int, float)) and not isinstance(r.get("p"), bool) and 0 <= r["p"] <= 1
            for r in rooms):
        raise InputError(f"{yaml_path}: objsearch.rooms_ranked: expected a list of {{id, type, p in [0, 1]}}")
    ranked = [RankedRoom(r["id"], r["type"], r["p"], r.get("fallback")) for r in rooms]
    world_path = None
    if meta.get("world"):
        world_path = (yaml_path.parent / meta["world"]).resolve()
    extra = {k: v for k, v in meta.items() if k not in {"kind", "target", "room", "world", "rooms_ranked", "sum"}}
    return ProbMap(values.astype(np.float64), info, meta.get("target"), meta.get("room"), ranked, extra, world_path, yaml_path)
