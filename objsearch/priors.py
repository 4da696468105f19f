"""Co-occurrence priors p(o | o') (object–object) and p(o | r) (object–room), METHOD.md §1.

Counts are kept per source, in the unit the source counts (images, rooms), so that priors from
several builds can be merged and audited. Probabilities come from counts by additive smoothing of
a Bernoulli event ("target appears where ``given`` appears")::

    p(o | g) = (n(o, g) + α) / (n(g) + 2α)

with n(g) the number of images (or rooms) containing ``given`` (a class, or a room type) and
n(o, g) those that also contain ``o``. Counts are summed over the sources that can observe both
``o`` and ``g``: NYU's 13 coarse classes have no ``cup``, so NYU's kitchen images do not count as
kitchens without a cup.

A room type that no source observing the target covers, but that a source of room compositions
does (NYU's dining rooms, playrooms, offices: images without cups), gets a mixture of the rooms that
do hold the target, weighted by how alike their compositions are (:meth:`Priors.room_mixture`,
docs/method.md). A room type in no source at all is looked up through the vocabulary's hand
proxies, else the target's marginal over all rooms; never zero.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field, replace
from pathlib import Path

from .errors import InputError, MissingFileError
from .fileio import atomic_text

KINDS = ("object-object", "object-room", "object-support")
FORMAT = "objsearch-priors"
DEFAULT_ALPHA = 1.0


@dataclass
class Source:
    """Counts from one dataset.

    ``classes``: target classes the source can observe. ``givens``: given name → n(g).
    ``pairs``: (target, given) → n(target, given).
    """

    name: str
    kind: str
    unit: str
    classes: set[str]
    givens: dict[str, float]
    pairs: dict[tuple[str, str], float]
    meta: dict = field(default_factory=dict)

    def validate(self, where: str) -> None:
        if self.kind not in KINDS:
            raise InputError(f"{where}: kind: expected one of {', '.join(KINDS)}, got {self.kind!r}")
        for what, names in (("name", [self.name]), ("unit", [self.unit]), ("classes", self.classes),
                            ("givens", self.givens), ("pairs", [x for tg in self.pairs for x in tg])):
            bad = [n for n in names if not isinstance(n, str) or not n.strip()]
            if bad:
                raise InputError(f"{where}: {what}: expected names (strings), got {bad[0]!r}"[:200])
        if not isinstance(self.meta, dict):
            raise InputError(f"{where}: meta: expected a mapping")
        for g, n in self.givens.items():
            # 1e12: more images or rooms than exist; 1e308 made every sum overflow
            if isinstance(n, bool) or not isinstance(n, (int, float)) or not math.isfinite(n) or not 0 <= n <= MAX_COUNT:
                raise InputError(f"{where}: givens[{g!r}]: count must be a finite non-negative number <= {MAX_COUNT:g}, got {n!r}")
        for (t, g), n in self.pairs.items():
            if isinstance(n, bool) or not isinstance(n, (int, float)) or not math.isfinite(n) or n < 0:
                raise InputError(f"{where}: pairs[{t!r}, {g!r}]: count must be a finite non-negative number, got {n!r}")
            if g not in self.givens:
                raise InputError(f"{where}: pairs[{t!r}, {g!r}]: given {g!r} has no count")
            if n > self.givens[g] + 1e-9:
                raise InputError(
                    f"{where}: pairs[{t!r}, {g!r}]: count {n:g} exceeds the count of {g!r} ({self.givens[g]:g})"
                )


#: the largest count a source may hold (more images or rooms than exist)
MAX_COUNT = 1e12


@dataclass
class Estimate:
    """One prior with the counts behind it."""

    target: str
    given: str
    count_both: float
    count_given: float
    probability: float
    fallback: str | None = None  # why a fallback was used, None when estimated directly
    mixture: dict[str, float] | None = None  # room type → weight, for a room estimated as a mixture


@dataclass
class Priors:
    sources: list[Source]
    alpha: float = DEFAULT_ALPHA
    proxies: dict[str, str] = field(default_factory=dict)
    path: str | None = None
    manifest: dict = field(default_factory=dict)

    def __post_init__(self):
        if not (isinstance(self.alpha, (int, float)) and math.isfinite(self.alpha) and self.alpha > 0):
            raise InputError(f"{self.path or 'priors'}: smoothing: alpha must be a positive number, got {self.alpha!r}")
        # class pairs are summed per (kind, target) when first asked for (:meth:`_row`): a search
        # asks for one target, and summing every pair of every source was ~45 % of loading
        self._rows: dict[tuple[str, str], dict[str, list[float]]] = {}
        self._margins: dict[tuple[str, str], list[float] | None] = {}
        # (target, room type, α) → room_mixture's estimate: eq. (1) asks it for every room of the
        # map on every probmap, and it depends only on the counts
        self._mixtures: dict[tuple[str, str, float], Estimate | None] = {}
        # the support model (what stands on what): per target, its placements on each support class
        self._support: dict[str, dict[str, float]] = {}
        self._supports: set[str] = set()
        for s in self.sources:
            if s.kind == "object-support":
                self._supports |= set(s.givens)
                for (t, g), n in s.pairs.items():
                    row = self._support.setdefault(t, {})
                    row[g] = row.get(g, 0.0) + n

    # -- queries ------------------------------------------------------------------------------

    def targets(self, kind: str | None = None) -> set[str]:
        kinds = [kind] if kind else list(KINDS)
        return {t for k in kinds for s in self.sources if s.kind == k for t in s.classes}

    def givens(self, kind: str) -> set[str]:
        return {g for s in self.sources if s.kind == kind for g in s.givens}

    def _p(self, n_both, n_given):
        return (n_both + self.alpha) / (n_given + 2.0 * self.alpha)

    def _row(self, kind: str, target: str) -> dict[str, list[float]]:
        """given → [n(target, given), n(given)] summed over the ``kind`` sources that observe
        ``target``, in source order (so the sums are those of an eager pass, bit for bit)."""
        row = self._rows.get((kind, target))
        if row is None:
            row = {}
            for s in self.sources:
                if s.kind != kind or target not in s.classes:
                    continue
                for g, n in s.givens.items():
                    if g == target:
                        continue
                    cell = row.setdefault(g, [0.0, 0.0])
                    cell[0] += s.pairs.get((target, g), 0.0)
                    cell[1] += n
            self._rows[(kind, target)] = row
        return row

    def _margin(self, kind: str, target: str) -> list[float] | None:
        """[Σ n(target, g), Σ n(g)] over every given of the ``kind`` sources observing ``target``;
        None when none does."""
        key = (kind, target)
        if key not in self._margins:
            m = None
            for s in self.sources:
                if s.kind != kind or target not in s.classes:
                    continue
                m = m or [0.0, 0.0]
                m[1] += sum(s.givens.values())
                for (t, g), n in s.pairs.items():
                    if t == target and g != target:
                        m[0] += n
            self._margins[key] = m
        return self._margins[key]

    def estimate(self, kind: str, target: str, given: str) -> Estimate | None:
        """p(target | given) with its counts, or None when no source observes the pair.

        For ``object-object`` an unknown ``given`` is looked up through the vocabulary's proxies.
        """
        cell = self._row(kind, target).get(given)
        if cell is None and kind == "object-object" and given in self.proxies:
            proxy = self.proxies[given]
            e = self.estimate(kind, target, proxy)
            if e is not None:
                e.given, e.fallback = given, f"proxy {proxy!r}"
            return e
        if cell is None:
            return None
        return Estimate(target, given, cell[0], cell[1], self._p(cell[0], cell[1]))

    def object_room(self, target: str, room_type: str) -> Estimate:
        """p(o_τ | l_j) of eq. (1). A room type no source observes with the target is estimated as a
        mixture of the rooms that hold it, by composition (:meth:`room_mixture`); one in no source
        at all through the vocabulary's proxies (``exercise room`` → ``living room``), else the
        target's marginal over rooms (never 0)."""
        e = self.estimate("object-room", target, room_type)
        if e is not None:
            return e
        e = self.room_mixture(target, room_type)
        if e is not None:
            return e
        proxy = self.proxies.get(room_type)
        if proxy is not None and proxy != room_type:
            e = self.estimate("object-room", target, proxy)
            if e is not None:
                e.given, e.fallback = room_type, f"room type in no source: proxy {proxy!r}"
                return e
        m = self._margin("object-room", target)
        if m is None:
            raise InputError(self._no_room_source(target))
        return Estimate(target, room_type, m[0], m[1], self._p(m[0], m[1]), fallback="room type in no source: marginal over all rooms")

    def room_mixture(self, target: str, room_type: str) -> Estimate | None:
        """p(τ | r) for a room type r that the sources observing τ do not cover, from the object–room
        sources that count r's composition but not τ (NYU's 13 classes: dining rooms, playrooms,
        offices have images, none labels a cup)::

            p(τ | r) = Σ_k w_k(r) p(τ | k),   w_k(r) ∝ exp Σ_c [f_rc log f_kc + (1 − f_rc) log(1 − f_kc)]

        over the room types k that hold τ in some source and whose composition the same source
        counts (the four iTHOR rooms), c the composition source's classes (bed, chair, sofa, table,
        tv, ...), f_gc = (n(c, g) + α) / (n(g) + 2α). The weight is the posterior of k, under a
        uniform prior over the k, for an image of r: its log-likelihood under k's class
        frequencies averaged over r's images, the classes taken as independent (so a room of 2
        images, smoothed towards ½, weighs the k more evenly than one of 55). Several composition
        sources add their log-likelihoods. ``count_both`` and ``count_given`` are the
        weighted counts Σ w_k n(τ, k) and Σ w_k n(k), for audit; ``mixture`` the weights.
        None when no source counts r's composition together with a room that holds τ.
        """
        key = (target, room_type, self.alpha)
        if key not in self._mixtures:
            self._mixtures[key] = self._room_mixture(target, room_type)
        e = self._mixtures[key]
        # a copy: callers may set .given or .fallback on what they get
        return None if e is None else replace(e, mixture=dict(e.mixture))

    def _room_mixture(self, target: str, room_type: str) -> Estimate | None:
        holds = set(self._row("object-room", target))
        comps = [s for s in self.sources if s.kind == "object-room" and target not in s.classes
                 and s.givens.get(room_type, 0) > 0 and s.classes]
        refs = sorted({k for k in holds for s in comps if s.givens.get(k, 0) > 0})
        refs = [k for k in refs if all(s.givens.get(k, 0) > 0 for s in comps)]
        if not refs:
            return None
        loglik = dict.fromkeys(refs, 0.0)
        for s in comps:
            def freq(c, g, s=s):
                return self._p(s.pairs.get((c, g), 0.0), s.givens[g])
            for c in sorted(s.classes):
                f = freq(c, room_type)
                for k in refs:
                    q = freq(c, k)
                    loglik[k] += f * math.log(q) + (1.0 - f) * math.log(1.0 - q)
        top = max(loglik.values())
        z = sum(math.exp(v - top) for v in loglik.values())
        w = {k: math.exp(loglik[k] - top) / z for k in refs}
        parts = {k: self.estimate("object-room", target, k) for k in refs}
        p = sum(w[k] * parts[k].probability for k in refs)
        nb = sum(w[k] * parts[k].count_both for k in refs)
        ng = sum(w[k] * parts[k].count_given for k in refs)
        names = "+".join(s.name for s in comps)
        mix = ", ".join(f"{k} {w[k]:.2f}" for k in sorted(refs, key=lambda k: -w[k]))
        return Estimate(target, room_type, nb, ng, p, mixture=w,
                        fallback=f"estimated as a mixture of {mix} by the rooms' composition ({names})")

    def room_marginal(self, target: str) -> float:
        """The target's marginal over every room of the object–room sources (the average room)."""
        m = self._margin("object-room", target)
        if m is None:
            raise InputError(self._no_room_source(target))
        return self._p(m[0], m[1])

    def support_scale(self, target: str) -> float:
        """k_τ that puts COCO's p(τ | c) on the support model's scale p(on c | τ): Σ p(on c | τ) / Σ p(τ | c)
        over the support classes that COCO has a category for (ratio of sums; 0 when none is shared)."""
        num = den = 0.0
        for c in sorted(self._supports):
            cell = self._row("object-object", target).get(c)
            if cell is None or c == target:
                continue
            num += self.support(target, c).probability
            den += self._p(cell[0], cell[1])
        return num / den if den > 0 else 0.0

    def object_object(self, target: str, given: str) -> Estimate | None:
        """p(o_τ | o_s) of eq. (2), or None when neither ``given`` nor its proxy is known."""
        if target == given:
            return None
        return self.estimate("object-object", target, given)

    # -- the support model (what an object stands on) -----------------------------------------

    def has_support(self) -> bool:
        return bool(self._supports)

    def support_known(self, given: str) -> bool:
        return given in self._supports

    def support(self, target: str, given: str) -> Estimate | None:
        """p(on ``given`` | target): the share of the target's placements that stand on a ``given``,
        a categorical over the K support classes and the floor, smoothed with α:
        (n(target on given) + α) / (n(target) + (K + 1) α). None when ``given`` (or its proxy) is
        no support class of any source."""
        if given not in self._supports:
            seen, proxy = {given}, self.proxies.get(given)
            while proxy is not None and proxy not in seen and proxy not in self._supports:
                seen.add(proxy)
                proxy = self.proxies.get(proxy)
            if proxy is None or proxy in seen:
                return None
            e = self.support(target, proxy)
            e.given, e.fallback = given, f"proxy {proxy!r}"
            return e
        row = self._support.get(target, {})
        total = sum(row.values())
        k = len(self._supports) + 1
        n = row.get(given, 0.0)
        return Estimate(target, given, n, total, (n + self.alpha) / (total + k * self.alpha))

    def support_floor(self, target: str) -> Estimate:
        """p(on the floor | target) in the same categorical: no support source counts the floor,
        so its count is 0 and the estimate is α / (n(target) + (K + 1) α)."""
        row = self._support.get(target, {})
        total = sum(row.values())
        k = len(self._supports) + 1
        return Estimate(target, "floor", 0.0, total, self.alpha / (total + k * self.alpha))

    def _no_room_source(self, target: str) -> str:
        others = sorted(s.name for s in self.sources if target in s.classes)
        close = self.nearest(target, kind="object-room")
        return (f"{self.path or 'priors'}: target {target!r} is known to the object–object source(s) "
                f"{', '.join(others)} but to no object–room source, so p({target} | room) of eq. (1) has no data "
                f"(nearest object–room targets: {close.removeprefix('nearest known: ')})")

    def nearest(self, name: str, n: int = 5, kind: str | None = None) -> str:
        import difflib

        known = sorted(self.targets(kind) - {name})
        close = difflib.get_close_matches(name, known, n=n, cutoff=0.5)
        return "nearest known: " + ", ".join(close) if close else f"{len(known)} known targets, see `objsearch priors show`"

    def check_target(self, target: str) -> None:
        if target not in self.targets():
            raise InputError(f"unknown target class {target!r} in {self.path or 'priors'} ({self.nearest(target)})")
        if self._margin("object-room", target) is None:
            raise InputError(self._no_room_source(target))

    def rows(self, kind: str) -> list[Estimate]:
        """Every (target, given) pair the sources observe, sorted, for ``priors table``."""
        out = []
        for t in sorted(self.targets(kind)):
            row = self._row(kind, t)
            out.extend(Estimate(t, g, *row[g], self._p(*row[g])) for g in sorted(row))
        return out

    def ranked(self, target: str) -> dict[str, list[Estimate]]:
        """Rooms and object classes ranked by p(target | ·), highest first (ties by name)."""
        out = {}
        for kind in KINDS:
            if kind == "object-support":  # p(on g | target): where the target stands, floor included
                rows = [self.support(target, g) for g in self._supports] + ([self.support_floor(target)] if self._supports else [])
            else:
                rows = [Estimate(target, g, nb, ng, self._p(nb, ng)) for g, (nb, ng) in self._row(kind, target).items()]
                if kind == "object-room":  # room types counted without the target: their mixture estimate
                    direct = {e.given for e in rows}
                    rows += [e for g in sorted(self.givens(kind) - direct)
                             if (e := self.room_mixture(target, g)) is not None]
            rows.sort(key=lambda e: (-e.probability, e.given))
            out[kind] = rows
        return out


# ---------------------------------------------------------------------------------------------
# Files


def _source_to_json(s: Source) -> dict:
    return {
        "name": s.name,
        "kind": s.kind,
        "unit": s.unit,
        "meta": s.meta,
        "classes": sorted(s.classes),
        "givens": {g: s.givens[g] for g in sorted(s.givens)},
        "pairs": [[t, g, n] for (t, g), n in sorted(s.pairs.items()) if n],
    }


def save_priors(priors: Priors, path: str | os.PathLike, manifest: dict | None = None, overwrite: bool = True) -> None:
    doc = {
        "format": FORMAT,
        "version": 1,
        "smoothing": {"method": "additive (Bernoulli)", "alpha": priors.alpha,
                      "formula": "p(o|g) = (n(o,g) + alpha) / (n(g) + 2 alpha)"},
        "proxies": priors.proxies,
        "manifest": manifest or priors.manifest,
        "sources": [_source_to_json(s) for s in priors.sources],
    }
    with atomic_text(path, overwrite=overwrite) as fh:
        json.dump(doc, fh, indent=1, allow_nan=False)
        fh.write("\n")


def load_priors(path: str | os.PathLike | None = None) -> Priors:
    """Load a priors file; ``None`` loads the shipped default (priors/default.json)."""
    if path is None:
        from importlib import resources

        ref = resources.files("objsearch_priors").joinpath("default.json")
        with resources.as_file(ref) as p:
            return load_priors(p)
    path = Path(path)
    if not path.is_file():
        raise MissingFileError(f"{path}: priors file not found")
    from .fileio import read_json

    doc = read_json(path, "priors file")
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise InputError(f"{path}: format: not an objsearch priors file (build one with `objsearch priors build`)")
    raw_sources = doc.get("sources")
    if not isinstance(raw_sources, list) or not raw_sources:
        raise InputError(f"{path}: sources: expected a non-empty list of sources")
    sources = []
    for i, sd in enumerate(raw_sources):
        where = f"{path}: sources[{i}]"
        try:
            pairs = {}
            for t, g, n in sd["pairs"]:
                pairs[(t, g)] = n
            s = Source(sd["name"], sd["kind"], sd.get("unit", "images"), set(sd["classes"]),
                       dict(sd["givens"]), pairs, sd.get("meta") if sd.get("meta") is not None else {})
        except (KeyError, TypeError, ValueError, AttributeError):
            raise InputError(f"{where}: malformed source (needs name, kind, classes, givens, pairs)") from None
        s.validate(where)
        sources.append(s)
    smoothing = doc.get("smoothing") if doc.get("smoothing") is not None else {}
    if not isinstance(smoothing, dict):
        raise InputError(f"{path}: smoothing: expected a mapping, got {smoothing!r}"[:200])
    alpha = smoothing.get("alpha", DEFAULT_ALPHA)
    if isinstance(alpha, bool) or not isinstance(alpha, (int, float)) or not math.isfinite(alpha) or not 0 < alpha <= 1e6:
        raise InputError(f"{path}: smoothing.alpha: must be a positive number, got {alpha!r}")
    proxies = doc.get("proxies") if doc.get("proxies") is not None else {}
    if not isinstance(proxies, dict) or not all(isinstance(a, str) and isinstance(b, str) for a, b in proxies.items()):
        raise InputError(f"{path}: proxies: expected a mapping of class name: class name, got {proxies!r}"[:200])
    manifest = doc.get("manifest") if doc.get("manifest") is not None else {}
    if not isinstance(manifest, dict):
        raise InputError(f"{path}: manifest: expected a mapping")
    return Priors(sources, alpha=alpha, proxies=proxies, path=str(path), manifest=manifest)


def merge(priors: list[Priors], alpha: float | None = None) -> Priors:
    """Priors whose sources are those of all inputs (counts add up in every estimate)."""
    sources = [s for p in priors for s in p.sources]
    proxies = {}
    for p in priors:
        proxies.update(p.proxies)
    return Priors(sources, alpha=alpha if alpha is not None else priors[0].alpha, proxies=proxies)
