"""[beyond] The house remembers: a memory of past searches per house and the priors it gives
(docs/memory.md; equations (M1)-(M3) of docs/method.md).

A memory file is JSON Lines, one record per search (docs/formats.md, "Memory"): which house and
target, whether and where the target was found, and where the search looked in vain. The next
search of that target in that house starts from a posterior instead of the generic priors:

(M1) the generic priors as a Dirichlet prior over the house's *categories* k (each mapped object,
     and the floor of each room): pseudo-counts α_k = A · π_k, with π_k the share of the house's
     unnormalised eq.-(2) mass that falls on k (:func:`generic_masses`, Σ_k π_k = 1) and A the
     prior strength (:data:`DEFAULT_STRENGTH`);
(M2) each past search i is weighted by w_i = 2^(−a_i / h): a_i the number of searches of the same
     target in the same house recorded after it (0 for the last), h the half-life in searches
     (:data:`DEFAULT_HALF_LIFE`); a find adds w_i · s_ik to n_k (s_ik: the share of the finding
     look's mass on k), a search that did not find multiplies k's weight by μ_ik^w_i, μ_ik = the
     factor eq. (10) left on k's mass by the end of that search (halved where it looked);
(M3) p_k = Π_i μ_ik^w_i · (α_k + n_k) / Z, and the heat map of eq. (1)-(2) is built as before with
     each object's p(o_τ | o_s), and each room's background, multiplied by F_k = p_k / π_k
     (:class:`objsearch.probmap.Adjustment`); ranked by eq. (1) alone, a room's p(o_τ | l_j) is
     multiplied by Σ_{k in room} p_k / Σ_{k in room} π_k;
(M4) how habitual the target is, ŝ (:func:`habit`), learned from consecutive finds with its own,
     longer half-life (:data:`DEFAULT_HABIT_HALF_LIFE`): (M3)'s
     (α_k + n_k) / (A + N) is mixed with the generic π_k as ŝ · … + (1 − ŝ) · π_k, so a target that
     is put anywhere gets the generic priors back (:data:`DEFAULT_HABIT`).

Without a memory nothing changes: the search is built with ``adjust=None``, which is eq. (1)-(2)
bit for bit. An empty memory gives F_k = 1 exactly.

Reading is tolerant (a robot's search never fails on its memory): a damaged line is skipped with a
warning naming ``FILE:LINE``. Appending is one ``write()`` of a whole line to a file opened with
``O_APPEND``, under an exclusive ``flock``, so two processes appending lose nothing.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

from .errors import InputError

#: h of (M2), in searches of the same target in the same house: set on the tune split's houses
#: (benchmarks/lived_in.py --tune, docs/memory.md: 1 and 4 tried, with and without (M4); 1 with (M4)
#: travelled least, averaged over p_stay 0, 0.5 and 0.8)
DEFAULT_HALF_LIFE = 1.0
#: A of (M1): the generic priors weigh as much as this many finds
DEFAULT_STRENGTH = 1.0
#: (M4): learn from the memory how habitual the target is (True), or take it as always habitual (False);
#: chosen on the tune split with the half-life (docs/memory.md)
DEFAULT_HABIT = True
#: (M4)'s own half-life H, in searches: how long the evidence of whether finds repeat is kept. Where
#: the target was forgets fast (h); whether the house has habits at all is a property of the house
#: and the target that changes slowly, and with H = h = 1 ŝ rested on the last two or three finds
#: and stalled at 0.23 in a house without habits; with H = ∞ it goes to 0 there. Set on the tune
#: split (benchmarks/lived_in.py --tune --habit-half-lives 1,4,inf, docs/memory.md): 1 and ∞ tied on
#: the objective (0.650, 0.651), ∞ met both of the issue's targets there with its whole interval
DEFAULT_HABIT_HALF_LIFE = math.inf
#: (M4)'s grid of stay probabilities s (uniform prior)
HABIT_GRID = tuple(i / 20 for i in range(21))
#: the record format's version (the ``memory`` field)
VERSION = 1
FLOOR = "floor:"  # a room's floor category is "floor:ROOM_ID"
#: cells within this many σ of eq. (2)'s spread from an object count as the object's (the blur spreads it there)
NEAR_SIGMAS = 2.0


def floor_key(room_id: str) -> str:
    return FLOOR + room_id


def house_key(world_path) -> str:
    """A world file's name in a memory: ``FOLDER/STEM`` (``small_house/world``), as benchmark keys worlds."""
    p = Path(world_path)
    return f"{p.parent.name}/{p.stem}"


# ---------------------------------------------------------------------------------------------
# Records


@dataclass(frozen=True)
class Record:
    """One search as the memory holds it (one line of the file)."""

    house: str
    target: str
    time: str  # ISO 8601, UTC
    search: str  # the search's id: a resumed search is one search
    found: bool
    at: dict | None = None  # {x, y, yaw (the finding look's pose), room, support (object id or null: floor)}
    shares: dict = field(default_factory=dict)  # category → share of the finding look's mass (Σ = 1)
    looked: dict = field(default_factory=dict)  # category → μ in (0, 1): what eq. (10) left of its mass
    line: int = 0  # where it was read from (0: not read)

    def to_dict(self) -> dict:
        return {"memory": VERSION, "house": self.house, "target": self.target, "time": self.time,
                "search": self.search, "found": self.found, "at": self.at, "shares": self.shares,
                "looked": self.looked}


def _check(rec) -> Record:
    """A record read back, checked field by field (ValueError naming the field)."""
    if not isinstance(rec, dict):
        raise ValueError("not a JSON object")
    if rec.get("memory") != VERSION:
        raise ValueError(f"memory: expected {VERSION}, got {rec.get('memory')!r}"[:120])
    for key in ("house", "target", "time", "search"):
        if not isinstance(rec.get(key), str) or not rec[key]:
            raise ValueError(f"{key}: expected a non-empty string")
    parse_time(rec["time"], "time")
    if not isinstance(rec.get("found"), bool):
        raise ValueError("found: expected true or false")
    at = rec.get("at")
    if rec["found"]:
        if not isinstance(at, dict):
            raise ValueError("at: a found search needs {x, y, yaw, room, support}")
        for key in ("x", "y", "yaw"):
            v = at.get(key)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"at.{key}: expected a finite number")
    elif at is not None:
        raise ValueError("at: expected null for a search that did not find")
    for key, lo, hi in (("shares", 0.0, 1.0), ("looked", 0.0, 1.0)):
        d = rec.get(key, {})
        if not isinstance(d, dict) or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and lo <= v <= hi for v in d.values()):
            raise ValueError(f"{key}: expected {{category: number in [{lo:g}, {hi:g}]}}")
    return Record(rec["house"], rec["target"], rec["time"], rec["search"], rec["found"], at,
                  dict(rec.get("shares", {})), dict(rec.get("looked", {})))


def parse_time(text: str, name: str = "time") -> datetime:
    """An ISO 8601 date or time (``2026-12-18``, ``2026-12-18T09:30:00Z``), as UTC."""
    try:
        t = datetime.fromisoformat(text.replace("Z", "+00:00"))
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected an ISO 8601 date or time, got {text!r}"[:120]) from None
    return t.replace(tzinfo=timezone.utc) if t.tzinfo is None else t.astimezone(timezone.utc)


def now() -> str:
    return datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


def read(path) -> tuple[list[Record], list[str]]:
    """(records in file order, warnings). A missing file is an empty memory. A line that is not a
    record is skipped with a warning ``FILE:LINE: skipped: why``; a search recorded twice (same
    ``search`` id) keeps its last record, at its first place."""
    path = Path(path)
    if not path.exists():
        return [], []
    if path.is_dir():
        raise InputError(f"{path}: memory: is a folder, expected a memory file (JSON Lines)")
    from .fileio import MAX_JSONL_BYTES, STRICT_JSON

    if path.stat().st_size > MAX_JSONL_BYTES:
        raise InputError(f"{path}: memory: larger than {MAX_JSONL_BYTES >> 20} MiB (docs/formats.md, Limits)")
    out, warnings, where = [], [], {}
    for i, raw in enumerate(path.read_bytes().split(b"\n"), 1):
        if not raw.strip():
            continue
        try:
            rec = _check(json.loads(raw.decode("utf-8"), **STRICT_JSON))
        except (ValueError, TypeError, RecursionError) as exc:
            why = "not valid JSON" if isinstance(exc, json.JSONDecodeError) else \
                "not UTF-8 text" if isinstance(exc, UnicodeDecodeError) else str(exc)
            warnings.append(f"{path}:{i}: skipped: {why}"[:300])
            continue
        rec = Record(**{**rec.__dict__, "line": i})
        if rec.search in where:
            out[where[rec.search]] = rec
        else:
            where[rec.search] = len(out)
            out.append(rec)
    return out, warnings


@contextlib.contextmanager
def _locked(path: Path):
    """An fd of ``path`` opened O_APPEND (created if need be) under an exclusive flock; reopened if
    :func:`forget` replaced the file while we waited for the lock."""
    import fcntl

    while True:
        fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX)
            try:
                same = os.fstat(fd).st_ino == os.stat(path).st_ino
            except FileNotFoundError:
                same = False
            if same:
                yield fd
                return
        finally:
            os.close(fd)  # closing releases the lock


def append(path, record: Record | dict) -> None:
    """Append one record as one line: a single ``write()`` to an ``O_APPEND`` file under ``flock``.
    A last line left without its newline (a writer killed mid-line) is ended first, so that this
    record stays a line of its own."""
    path = Path(path)
    doc = record.to_dict() if isinstance(record, Record) else record
    _check(doc)
    from .fileio import dumps_record

    data = (dumps_record(doc) + "\n").encode("utf-8")
    try:
        with _locked(path) as fd:
            size = os.fstat(fd).st_size
            if size:
                with open(path, "rb") as fh:
                    fh.seek(size - 1)
                    if fh.read(1) != b"\n":
                        data = b"\n" + data
            n = os.write(fd, data)
            if n != len(data):
                raise OSError(28, f"wrote {n} of {len(data)} bytes", str(path))
    except OSError as exc:
        raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from None


def forget(path, target: str | None = None, before: str | None = None, house: str | None = None) -> int:
    """Remove the records of ``target`` (and/or of ``house``) and/or those older than ``before``
    (an ISO date or time) from the memory file; returns how many were removed. The file is
    rewritten atomically under the appenders' lock; lines that are not records are kept as they are."""
    if target is None and before is None and house is None:
        raise InputError("memory forget: give --target, --house or --before (or delete the file)")
    path = Path(path)
    cut = None
    if before is not None:
        try:
            cut = parse_time(before, "--before")
        except ValueError as exc:
            raise InputError(str(exc)) from None
    if not path.exists():
        return 0
    from .fileio import STRICT_JSON, atomic_path

    removed = 0
    with _locked(path):
        lines = path.read_bytes().split(b"\n")
        keep = []
        for raw in lines:
            try:
                rec = _check(json.loads(raw.decode("utf-8"), **STRICT_JSON)) if raw.strip() else None
            except (ValueError, TypeError, RecursionError):
                rec = None
            if rec is not None and (target is None or rec.target == target) and (house is None or rec.house == house) \
                    and (cut is None or parse_time(rec.time) < cut):
                removed += 1
                continue
            keep.append(raw)
        if removed:
            with atomic_path(path, overwrite=True) as tmp:
                tmp.write_bytes(b"\n".join(keep))
    return removed


def weights(records: list[Record], half_life: float = DEFAULT_HALF_LIFE) -> list[float]:
    """(M2): w_i = 2^(−a_i / h), a_i = how many of ``records`` (one house's, one target's, in
    order) come after record i."""
    if not (half_life > 0):
        raise InputError(f"memory: half_life: must be a positive number of searches, got {half_life!r}")
    n = len(records)
    return [2.0 ** (-(n - 1 - i) / half_life) for i in range(n)]


def summary(records: list[Record], half_life: float = DEFAULT_HALF_LIFE) -> list[dict]:
    """What the memory knows, per (house, target): searches, finds, the last find, and per support
    the decayed weight of its finds (M2's n_k) and of its misses."""
    groups: dict[tuple, list[Record]] = {}
    for r in records:
        groups.setdefault((r.house, r.target), []).append(r)
    out = []
    for (house, target), recs in sorted(groups.items()):
        w = weights(recs, half_life)
        finds: dict[str, float] = {}
        vain: dict[str, float] = {}
        for wi, r in zip(w, recs):
            for k, s in r.shares.items():
                finds[k] = finds.get(k, 0.0) + wi * s
            if not r.found:
                for k, mu in r.looked.items():
                    vain[k] = vain.get(k, 0.0) + wi * (1.0 - mu)
        last = next((r for r in reversed(recs) if r.found), None)
        out.append({"house": house, "target": target, "searches": len(recs), "found": sum(r.found for r in recs),
                    "last_search": recs[-1].time,
                    "last_found": None if last is None else {"time": last.time, **(last.at or {})},
                    "finds": {k: round(v, 4) for k, v in sorted(finds.items(), key=lambda kv: -kv[1])},
                    "looked_in_vain": {k: round(v, 4) for k, v in sorted(vain.items(), key=lambda kv: -kv[1])}})
    return out


# ---------------------------------------------------------------------------------------------
# The posterior


def habit(generic: dict, records: list[Record], half_life: float = DEFAULT_HABIT_HALF_LIFE) -> float:
    """(M4): ŝ, the posterior mean of the probability s that the target stays where it was last found.

    Each pair of consecutive finds (i, j) is a transition whose likelihood is s · L_stay + (1 − s) ·
    L_fresh, L_stay = Σ_k s_ik s_jk (found again where it was), L_fresh = Σ_k π_k s_jk (placed afresh
    by the generic priors); its log-likelihood is weighted by w_j of (M2) with (M4)'s own half-life
    H (``half_life``, default :data:`DEFAULT_HABIT_HALF_LIFE`; ``math.inf``: every transition
    weighs 1). Uniform prior on s over :data:`HABIT_GRID`. With no transition yet ŝ = 1/2.

    With H = ∞ and n transitions between finds that never overlap (L_stay = 0) the posterior is ∝
    (1 − s)^n, so ŝ = Σ s (1 − s)^n / Σ (1 − s)^n over the grid, ≈ 1 / (n + 2) (the continuous
    Beta(1, n + 1) mean) and → 0; finds that always repeat (L_stay = 1, L_fresh = π < 1) give ∝
    (s + (1 − s) π)^n, whose mass gathers on the grid's top value, so ŝ → 1.

    Examples
    --------
    π = (0.5, 0.5), finds on a then a, w = 1: L_stay = 1, L_fresh = 1/2, so the posterior is ∝
    (1 + s) / 2 and ŝ = Σ s(1 + s) / Σ (1 + s) over the grid = 17.675 / 31.5 = 0.5611 (tests/test_memory.py).
    """
    import numpy as np

    w = weights(records, half_life)
    grid = np.array(HABIT_GRID)
    logp = np.zeros_like(grid)
    prev, transitions = None, 0
    for wi, r in zip(w, records):
        if not r.found or not r.shares:
            continue
        if prev is not None:
            stay = sum(prev.get(k, 0.0) * s for k, s in r.shares.items())
            fresh = sum(generic.get(k, 0.0) * s for k, s in r.shares.items())
            with np.errstate(divide="ignore"):
                logp += wi * np.log(grid * stay + (1 - grid) * fresh)
            transitions += 1
        prev = r.shares
    if not transitions or not np.isfinite(logp).any():
        return 0.5
    post = np.exp(logp - logp[np.isfinite(logp)].max())
    post[~np.isfinite(post)] = 0.0
    return float((grid * post).sum() / post.sum())


def posterior(generic: dict, records: list[Record], half_life: float = DEFAULT_HALF_LIFE,
              strength: float = DEFAULT_STRENGTH, habitual: bool | None = None,
              habit_half_life: float = DEFAULT_HABIT_HALF_LIFE) -> dict:
    """(M1)-(M3): p_k = Π_i μ_ik^w_i · (A π_k + n_k) / Z over the categories of ``generic``
    ({category: π_k}, Σ π = 1); ``records``: one house's searches of one target, in order.
    (M4), with ``habitual`` (default :data:`DEFAULT_HABIT`): p_k = Π_i μ_ik^w_i · [ŝ (A π_k + n_k) /
    (A + N) + (1 − ŝ) π_k] / Z, N = Σ_k n_k, ŝ = :func:`habit` with its own half-life
    ``habit_half_life``: a target that is not kept in one place (ŝ → 0) gets the generic priors back.

    Categories a record names that ``generic`` lacks (an object since removed from the map) are
    ignored. A find that names none of the house's categories adds nothing.

    Examples
    --------
    Two supports with π = (0.25, 0.75), A = 1, one find on the first (share 1, w = 1):
    p = ((0.25 + 1) / 2, 0.75 / 2) = (0.625, 0.375) (tests/test_memory.py).
    """
    if not (strength > 0):
        raise InputError(f"memory: strength: must be positive, got {strength!r}")
    habitual = DEFAULT_HABIT if habitual is None else habitual
    w = weights(records, half_life)
    score = {k: strength * p for k, p in generic.items()}
    factor = dict.fromkeys(generic, 1.0)
    for wi, r in zip(w, records):
        if r.found:
            for k, s in r.shares.items():
                if k in score:
                    score[k] += wi * s
        else:
            for k, mu in r.looked.items():
                if k in factor:
                    factor[k] *= max(mu, 1e-12) ** wi
    if habitual:
        s = habit(generic, records, habit_half_life)
        total = sum(score.values())
        score = {k: s * v / total + (1 - s) * generic[k] for k, v in score.items()}
    raw = {k: factor[k] * score[k] for k in generic}
    z = sum(raw.values())
    return {k: v / z for k, v in raw.items()} if z > 0 else dict(generic)


def generic_masses(world, priors, target: str, config) -> tuple[dict, dict]:
    """(M1)'s π: ({category: share of the house's unnormalised eq.-(2) mass}, {category: room id}).

    Each room's eq. (2) before normalisation (the ``calibration`` and λ of ``config``, the room
    prior of eq. (1)) is split into each mapped object's part Σ_P f(o_s, P) p(o_τ | o_s) and the
    background's; an object in two rooms sums its parts and belongs to the room holding most of it."""
    from .probmap import _rank_by_prior, _room_raw

    masses, room_of, best = {}, {}, {}
    for r in _rank_by_prior(world, priors, target):
        win = world.room_box(r.room_id)
        support = world.searchable(r.room_id, win)
        if not support.any():
            continue
        m = {}
        _room_raw(world, priors, target, r.room_id, r.probability, config.background_scale, win, config.calibration,
                  support, None, m)
        for k, v in m.items():
            key = floor_key(r.room_id) if k is None else k
            masses[key] = masses.get(key, 0.0) + v
            if v >= best.get(key, -1.0):
                best[key], room_of[key] = v, r.room_id
    total = sum(masses.values())
    if not total > 0:
        return {}, room_of
    return {k: v / total for k, v in masses.items()}, room_of


@dataclass
class HouseMemory:
    """One house's memory of one target, ready for a search: the records, the generic π, the
    posterior and the :class:`~objsearch.probmap.Adjustment` it gives (None when nothing is known)."""

    house: str
    target: str
    records: list
    generic: dict
    room_of: dict
    posterior: dict
    adjust: object  # Adjustment | None


def for_search(world, priors, target: str, config, records: list[Record], house: str,
               half_life: float = DEFAULT_HALF_LIFE, strength: float = DEFAULT_STRENGTH,
               habitual: bool | None = None, habit_half_life: float = DEFAULT_HABIT_HALF_LIFE) -> HouseMemory:
    """The memory of ``house`` and ``target`` among ``records`` as a search's priors (M1)-(M4)."""
    from .probmap import Adjustment

    mine = [r for r in records if r.house == house and r.target == target]
    generic, room_of = generic_masses(world, priors, target, config)
    if not mine or not generic:
        return HouseMemory(house, target, mine, generic, room_of, dict(generic), None)
    post = posterior(generic, mine, half_life, strength, habitual, habit_half_life)
    objects, floors, num, den = {}, {}, {}, {}
    for k, pi in generic.items():
        f = post[k] / pi if pi > 0 else 1.0
        if k.startswith(FLOOR):
            floors[k[len(FLOOR):]] = f
        else:
            objects[k] = f
        room = room_of.get(k)
        num[room] = num.get(room, 0.0) + post[k]
        den[room] = den.get(room, 0.0) + pi
    rooms = {r: num[r] / den[r] for r in num if r is not None and den[r] > 0}
    return HouseMemory(house, target, mine, generic, room_of, post, Adjustment(objects, floors, rooms))


# ---------------------------------------------------------------------------------------------
# What a search learned


def _window(sp):
    """The map window (row slice, col slice) a search space's arrays cover."""
    h, w = sp.prob.shape
    return slice(sp.origin[0], sp.origin[0] + h), slice(sp.origin[1], sp.origin[1] + w)


def _labels(world, room_id, window, sigma_m):
    """(window-shaped int array: index into world.objects of the category each cell counts for,
    −1 for the room's floor; the room's searchable mask). A cell counts for the object covering it,
    else for the nearest object within NEAR_SIGMAS σ (eq. 2's blur spreads the object's mass there)."""
    import numpy as np
    from scipy.ndimage import distance_transform_edt

    shape = (window[0].stop - window[0].start, window[1].stop - window[1].start)
    lab = np.full(shape, -1, dtype=np.int64)
    for k in world.objects_in(window):
        win, mask = world.object_footprints[k].within(window)
        if mask.any():
            lab[win][mask] = k
    support = world.searchable(room_id, window)
    if (lab >= 0).any() and sigma_m > 0:
        d, (ir, ic) = distance_transform_edt(lab < 0, return_indices=True)
        near = d * world.map.info.resolution <= NEAR_SIGMAS * sigma_m
        lab = np.where(near, lab[ir, ic], -1)
    return lab, support


def _category_sums(world, room_id, window, sigma_m, values) -> dict:
    """{category: Σ of ``values`` (window-shaped) over its cells of the room}."""
    import numpy as np

    lab, support = _labels(world, room_id, window, sigma_m)
    out = {}
    cells = lab[support]
    v = values[support]
    for k in np.unique(cells):
        key = floor_key(room_id) if k < 0 else world.objects[int(k)].id
        out[key] = out.get(key, 0.0) + float(v[cells == k].sum())
    return out


def learned(loop, found_look=None, pose=None) -> dict:
    """What a finished search (a :class:`~objsearch.search.SearchLoop`) tells the memory: the
    ``found``, ``at``, ``shares`` and ``looked`` fields of its record.

    ``found_look``: (step, segment) of the look that found the target. The robot knows where it
    looked, not where in the segment the target stood: ``shares`` splits the find over the
    categories by the belief's mass in the segment's cells at that look. ``looked``: per category
    of the rooms searched, μ = Σ current / Σ initial of its cells' mass, what eq. (10) left of it
    (recorded where μ < 0.999)."""
    sigma = loop.config.sigma_m
    looked = {}
    for room, prob in loop.s.prob.items():
        sp = loop._spaces.get(room)
        if sp is None:
            continue
        start = _category_sums(loop.world, room, _window(sp), sigma, sp.prob)
        end = _category_sums(loop.world, room, _window(sp), sigma, prob.reshape(sp.prob.shape))
        for k, s0 in start.items():
            if s0 > 0 and end[k] / s0 < 0.999:
                looked[k] = round(min(end[k] / s0, 1.0), 4)
    rec = {"found": bool(loop.found and found_look is not None), "at": None, "shares": {}, "looked": looked}
    if rec["found"]:
        import numpy as np

        step, seg = found_look
        sp = loop.space(step.room)
        cells = sp.scene.local(loop.segment_cells(sp, step.viewpoint, seg.q))
        mask = np.zeros(sp.prob.size)
        mask[cells] = 1.0
        values = loop.s.prob[step.room] * mask
        sums = {k: v for k, v in _category_sums(loop.world, step.room, _window(sp), sigma,
                                                 values.reshape(sp.prob.shape)).items() if v > 0}
        total = sum(sums.values())
        shares = {k: v / total for k, v in sums.items() if v / total >= 0.01} if total > 0 else {}
        t = sum(shares.values())
        shares = {k: round(v / t, 4) for k, v in sorted(shares.items(), key=lambda kv: -kv[1])}
        best = next(iter(shares), None)
        x, y, yaw = pose if pose is not None else (step.viewpoint.x, step.viewpoint.y, seg.yaw)
        rec["at"] = {"x": round(float(x), 3), "y": round(float(y), 3), "yaw": round(float(yaw), 4), "room": step.room,
                     "support": None if best is None or best.startswith(FLOOR) else best}
        rec["shares"] = shares
        rec["looked"] = {k: v for k, v in looked.items() if k not in shares}
    return rec


def record(house: str, target: str, search: str, fields: dict, time: str | None = None) -> Record:
    """A :class:`Record` of :func:`learned`'s ``fields``."""
    return Record(house, target, time or now(), search, fields["found"], fields["at"], fields["shares"],
                  fields["looked"])
