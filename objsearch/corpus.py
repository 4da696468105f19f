"""A corpus manifest: named worlds with their placements, split into ``tune`` and ``test``.

A manifest is YAML (corpora/default.yaml, docs/corpus.md)::

    name: default
    generator: {style: procthor, rooms: 1-8, size: 1.0, density: 1.0, targets: cup,laptop, per_target: 3}
    splits:
      tune:
        - generate: {seed: 1001, count: 200}
      test:
        - generate: {seed: 2002, count: 200}
        - {name: small_house, world: ../examples/small_house/world.yaml}

Generated houses are not files of the corpus: each is built from its seed and index when needed
(``objsearch.housegen``), so the manifest stays a few lines. ``generator.style`` names the
generator's style (``home``, the calibrated default, when it is left out; ``procthor``, the corpus
of docs/results.md): a manifest that states it builds the same houses whatever the default. A world's key (``s1001/house_007``,
``small_house``) names it in episode records, in reports and in a tuned profile's
``meta.tuned_on``, so that a benchmark can tell a world a profile was tuned on.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from .errors import InputError
from .fileio import is_whole, read_yaml_mapping
from .housegen import DEFAULT_STYLE, DEFAULT_TARGETS, HouseOptions, parse_rooms

SPLITS = ("tune", "test")
CORPUS_KEYS = {"name", "description", "generator", "splits"}
GENERATOR_KEYS = {"style", "rooms", "size", "density", "targets", "per_target"}
GENERATE_KEYS = {"seed", "count", "start"}
WORLD_ENTRY_KEYS = {"world", "placements", "name"}
MAX_HOUSES = 100_000  #: generated houses of one entry (a house takes ~20 ms to build: half an hour)
MAX_SEED = 2**63 - 1  #: numpy's seeds: non-negative, below 2**63


def _entry(e: dict, f: str, path: Path, s: str, opts) -> list[WorldSpec]:
    """The worlds of one entry of a split: ``generate: {seed, count[, start]}`` or ``world: PATH``
    (with ``placements`` and ``name``), each key checked, nothing else allowed."""
    kinds = [k for k in ("generate", "world") if k in e]
    if len(kinds) != 1:
        raise InputError(f"{path}: {f}: expected `generate: {{seed, count}}` or `world: PATH`"
                         + (", not both" if len(kinds) > 1 else ""))
    known = {"generate"} if kinds == ["generate"] else WORLD_ENTRY_KEYS
    for k in sorted(set(e) - known, key=str):
        raise InputError(f"{path}: {f}.{k}: unknown key (known: {', '.join(sorted(known))})")
    if kinds == ["generate"]:
        g = e["generate"]
        if not isinstance(g, dict):
            raise InputError(f"{path}: {f}.generate: expected {{seed: INT, count: INT >= 1}}")
        for k in sorted(set(g) - GENERATE_KEYS, key=str):
            raise InputError(f"{path}: {f}.generate.{k}: unknown key (known: {', '.join(sorted(GENERATE_KEYS))})")
        for k, lo, hi, need in (("seed", 0, MAX_SEED, True), ("count", 1, MAX_HOUSES, True),
                                ("start", 0, MAX_SEED - MAX_HOUSES, False)):
            if (need or k in g) and not is_whole(g.get(k), lo, hi):
                raise InputError(f"{path}: {f}.generate: expected {{seed: INT, count: INT >= 1}}: {k}: an integer in "
                                 f"[{lo}, {hi}], got {g.get(k)!r}"[:300])
        start = g.get("start", 0)
        return [WorldSpec(f"s{g['seed']}/house_{j:03d}", s, g["seed"], j, opts) for j in range(start, start + g["count"])]
    for k in ("world", "placements", "name"):
        if k in e and (not isinstance(e[k], str) or not e[k].strip()):
            raise InputError(f"{path}: {f}.{k}: expected a {'name' if k == 'name' else 'file name'}, got {e[k]!r}"[:300])
    w = Path(e["world"])
    w = w if w.is_absolute() else path.parent / w
    if not w.is_file():
        raise InputError(f"{path}: {f}.world: {w} not found")
    pl = Path(e.get("placements", w.parent / "targets.yaml"))
    pl = pl if pl.is_absolute() or "placements" not in e else path.parent / pl
    if not pl.is_file():
        raise InputError(f"{path}: {f}.placements: {pl} not found")
    return [WorldSpec(e.get("name") or f"{w.parent.name}/{w.stem}", s, world=w, placements=pl)]


@dataclass(frozen=True)
class WorldSpec:
    """One world of a corpus: a generated house (seed, index) or a world file with placements."""

    key: str
    split: str
    seed: int | None = None
    index: int | None = None
    options: HouseOptions | None = None
    world: Path | None = None
    placements: Path | None = None

    @property
    def generated(self) -> bool:
        return self.world is None

    def paths(self, cache_dir) -> tuple[Path, Path]:
        """(world.yaml, targets.yaml); a generated house is written under ``cache_dir`` once."""
        if self.generated:
            from .housegen import materialise

            w = materialise(self.seed, self.index, self.options, cache_dir)
            return w, w.parent / "targets.yaml"
        return self.world, self.placements

    def load(self, cache_dir):
        """(World, placements)."""
        from .simulation import load_placements
        from .world import load_world

        w, p = self.paths(cache_dir)
        return load_world(w), load_placements(p)


@dataclass
class Corpus:
    name: str
    path: Path
    options: HouseOptions
    splits: dict[str, list[WorldSpec]]

    def worlds(self, split: str, houses: int | None = None) -> list[WorldSpec]:
        """The split's worlds; ``houses``: only the first N generated houses of each group (a subset
        for a quick run; world files are always kept)."""
        if split not in self.splits:
            raise InputError(f"{self.path}: splits: no split {split!r} (known: {', '.join(self.splits)})")
        out, seen = [], {}
        for spec in self.splits[split]:
            if spec.generated and houses is not None:
                group = spec.seed
                seen[group] = seen.get(group, 0) + 1
                if seen[group] > houses:
                    continue
            out.append(spec)
        return out

    def split_of(self, key: str) -> str | None:
        for s, specs in self.splits.items():
            if any(w.key == key for w in specs):
                return s
        return None


def _options(doc, path) -> HouseOptions:
    g = doc.get("generator") or {}
    if not isinstance(g, dict):
        raise InputError(f"{path}: generator: expected a mapping")
    for k in sorted(set(g) - GENERATOR_KEYS):
        raise InputError(f"{path}: generator.{k}: unknown key (known: {', '.join(sorted(GENERATOR_KEYS))})")
    try:
        targets = g.get("targets", ",".join(DEFAULT_TARGETS))
        targets = targets.split(",") if isinstance(targets, str) else list(targets)
        if not all(isinstance(t, str) for t in targets):
            raise InputError(f"{path}: generator.targets: expected names (a comma-separated string or a list of strings)")
        opts = HouseOptions(rooms=parse_rooms(g.get("rooms", "1-8")), size=float(g.get("size", 1.0)),
                            density=float(g.get("density", 1.0)), targets=tuple(t.strip() for t in targets),
                            per_target=int(g.get("per_target", 3)), style=str(g.get("style", DEFAULT_STYLE)))
    except (TypeError, ValueError) as exc:
        raise InputError(f"{path}: generator: {exc}") from None
    try:
        return opts.validate()
    except InputError as exc:
        raise InputError(f"{path}: generator.{exc}") from None


def load_corpus(path: str | os.PathLike) -> Corpus:
    """Read and validate a manifest; paths of world files are relative to the manifest."""
    path = Path(path)
    doc = read_yaml_mapping(path, "corpus manifest")
    for k in sorted(set(doc) - CORPUS_KEYS, key=str):
        raise InputError(f"{path}: {k}: unknown key (known: {', '.join(sorted(CORPUS_KEYS))})")
    opts = _options(doc, path)
    splits_doc = doc.get("splits")
    if not isinstance(splits_doc, dict) or not splits_doc:
        raise InputError(f"{path}: splits: expected a mapping of split name to a list of worlds")
    for s in splits_doc:
        if s not in SPLITS:
            raise InputError(f"{path}: splits.{s}: unknown split (known: {', '.join(SPLITS)})")
    splits: dict[str, list[WorldSpec]] = {}
    keys: dict[str, str] = {}
    for s, entries in splits_doc.items():
        if not isinstance(entries, list) or not entries:
            raise InputError(f"{path}: splits.{s}: expected a non-empty list")
        specs = []
        for i, e in enumerate(entries):
            f = f"splits.{s}[{i}]"
            if not isinstance(e, dict):
                raise InputError(f"{path}: {f}: expected a mapping")
            specs.extend(_entry(e, f, path, s, opts))
        for spec in specs:
            if spec.key in keys:
                raise InputError(f"{path}: splits.{s}: world {spec.key!r} is also in split {keys[spec.key]!r}")
            keys[spec.key] = s
        splits[s] = specs
    for k in ("name", "description"):
        if doc.get(k) is not None and not isinstance(doc[k], str):
            raise InputError(f"{path}: {k}: expected text, got {doc[k]!r}"[:300])
    return Corpus(str(doc.get("name") or path.stem), path, opts, splits)


def tuned_on(meta: dict) -> set[str]:
    """The world keys a profile's ``meta.tuned_on`` names (empty for an untuned profile), with the
    content digests of its world files (``digests``: a world is the same world however its path or
    its name in a manifest is spelled)."""
    t = (meta or {}).get("tuned_on") or {}
    worlds = t.get("worlds") if isinstance(t, dict) else t
    digests = t.get("digests") if isinstance(t, dict) else None
    return {str(w) for w in list(worlds or []) + list(digests or [])}


def world_digests(files: dict) -> dict:
    """{key: content digest} of the world files among ``files`` ({key: path or None})."""
    from .fileio import file_digest

    return {k: file_digest(p) for k, p in files.items() if p is not None}


_CACHE: list[Path] = []


def default_cache() -> Path:
    """A folder for this process's generated houses, removed when it exits (a house takes ~20 ms to
    build, so nothing is kept across runs and a changed generator never meets stale files)."""
    if not _CACHE:
        import atexit
        import shutil
        import tempfile

        _CACHE.append(Path(tempfile.mkdtemp(prefix="objsearch-houses-")))
        atexit.register(shutil.rmtree, _CACHE[0], True)
    return _CACHE[0]


def load_worlds(specs: list[WorldSpec], cache_dir=None) -> tuple[dict, dict]:
    """({key: World}, {key: [Placement]}) of ``specs``, in their order."""
    cache_dir = cache_dir or default_cache()
    ws, pls = {}, {}
    for spec in specs:
        ws[spec.key], pls[spec.key] = spec.load(cache_dir)
    return ws, pls


def holdout_check(profile_meta: dict, keys, allow: bool, profile_path=None, files=None) -> str | None:
    """Refuse (InputError) to report worlds a profile was tuned on, unless ``allow``; then the line
    the report's header must carry. None when every world is held out. ``files``: {key: world file
    or None}: a world file is recognised by its content digest too, whatever its key."""
    tuned = tuned_on(profile_meta)
    digests = world_digests(files or {})
    overlap = sorted(k for k in set(keys) if k in tuned or digests.get(k) in tuned)
    if not overlap:
        return None
    name = profile_path or "the profile"
    shown = ", ".join(overlap[:3]) + (f" and {len(overlap) - 3} more" if len(overlap) > 3 else "")
    if not allow:
        raise InputError(f"{name}: meta.tuned_on: the profile was tuned on {len(overlap)} of the worlds to report "
                         f"({shown}); report held-out worlds, or pass --allow-tuned to say so in the report")
    return (f"**Not held out:** {name} was tuned on {len(overlap)} of these worlds ({shown}); "
            "their numbers measure the tuning data, not new houses.")
