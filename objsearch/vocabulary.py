"""One set of class names across datasets: ``tvmonitor`` / ``television`` → ``tv``, ``Mug`` → ``cup``.

A vocabulary (YAML, see priors/vocabulary.yaml) has:

* ``canonical``: the names objsearch knows (COCO's 80 classes, room types, furniture classes);
* ``aliases``: dataset name → canonical name (chains are followed; a cycle is an error);
* ``ignore``: names known and deliberately not used (``wall``, ``floor``); reported, not counted;
* ``proxies``: for object–object look-ups, a canonical class that the priors lack → a class they
  have (``coffee table`` → ``dining table``: COCO labels every table ``dining table``).

Every name is first normalised: CamelCase split, ``_``/``-`` to spaces, lower case, trimmed, so
iTHOR's ``RemoteControl`` and NYU's ``living_room`` need no alias of their own.
"""

from __future__ import annotations

import re
from collections import Counter
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from .errors import InputError
from .fileio import read_yaml_mapping

_CAMEL = re.compile(r"(?<=[a-z0-9])(?=[A-Z])|(?<=[A-Z])(?=[A-Z][a-z])")


def normalise(name: str) -> str:
    """``RemoteControl`` → ``remote control``; ``living_room`` → ``living room``."""
    name = _CAMEL.sub(" ", str(name).strip())
    return " ".join(name.replace("_", " ").replace("-", " ").lower().split())


@dataclass
class Vocabulary:
    canonical: set[str] = field(default_factory=set)
    aliases: dict[str, str] = field(default_factory=dict)
    ignore: set[str] = field(default_factory=set)
    proxies: dict[str, str] = field(default_factory=dict)
    path: str = "<built-in>"
    unknown: Counter = field(default_factory=Counter)
    ignored: Counter = field(default_factory=Counter)

    def map(self, name: str) -> str | None:
        """Canonical name of ``name``; None for ignored names. Unknown names are kept and counted."""
        n = normalise(name)
        seen = [n]
        while n in self.aliases:
            n = self.aliases[n]
            if n in seen:  # load() rejects cycles; this guards hand-built vocabularies
                raise InputError(f"{self.path}: aliases: cycle {' -> '.join(seen + [n])}")
            seen.append(n)
        if n in self.ignore:
            self.ignored[n] += 1
            return None
        if self.canonical and n not in self.canonical:
            self.unknown[n] += 1
        return n

    def suggest(self, name: str, n: int = 1, cutoff: float = 0.8) -> list[str]:
        """Canonical names close to ``name`` (a did-you-mean: ``dinning room`` → ``dining room``),
        best first: :func:`difflib.get_close_matches` over the canonical names and the aliases
        (an alias suggests the name it stands for). ``cutoff`` is difflib's similarity ratio; 0.8
        catches a dropped, doubled or swapped letter (``tabel``: 0.8) without offering ``dining table``
        for ``dining bench`` (0.75)."""
        import difflib

        n_ = normalise(name)
        names = sorted(self.canonical | set(self.aliases))
        out = []
        for m in difflib.get_close_matches(n_, names, n=len(names), cutoff=cutoff):
            c = self.aliases.get(m, m)
            if c in self.canonical and c not in out:
                out.append(c)
        return out[:n]

    def report(self) -> list[str]:
        """Human-readable lines about names that were not in the vocabulary or were ignored."""
        lines = []
        if self.unknown:
            items = ", ".join(f"{k} ({v})" for k, v in sorted(self.unknown.items(), key=lambda kv: (-kv[1], kv[0])))
            lines.append(f"{len(self.unknown)} names not in the vocabulary {self.path}, kept as they are: {items}")
        if self.ignored:
            items = ", ".join(f"{k} ({v})" for k, v in sorted(self.ignored.items()))
            lines.append(f"{len(self.ignored)} names ignored by the vocabulary: {items}")
        return lines


def _names(doc, key, path) -> list[str]:
    v = doc.get(key, [])
    if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
        raise InputError(f"{path}: {key}: expected a list of names")
    return [normalise(x) for x in v]


def _mapping(doc, key, path) -> dict[str, str]:
    v = doc.get(key, {}) or {}
    if not isinstance(v, dict) or not all(isinstance(a, str) and isinstance(b, str) for a, b in v.items()):
        raise InputError(f"{path}: {key}: expected a mapping of name: name")
    return {normalise(a): normalise(b) for a, b in v.items()}


def resolve_aliases(aliases: dict[str, str], path) -> dict[str, str]:
    """Each alias mapped straight to the end of its chain, in linear time (a chain of 20,000 names
    took minutes when every name walked it); a cycle is an error naming it."""
    final: dict[str, str] = {}
    for start in aliases:
        if start in final:
            continue
        chain, on_chain, n = [], set(), start
        while n in aliases and n not in final and aliases[n] != n:
            if n in on_chain:
                cyc = chain[chain.index(n):] + [n]
                shown = cyc if len(cyc) <= 6 else cyc[:3] + ["..."] + cyc[-2:]
                raise InputError(f"{path}: aliases: cycle {' -> '.join(shown)}")
            on_chain.add(n)
            chain.append(n)
            n = aliases[n]
        end = final.get(n, n)
        for c in chain:
            final[c] = end
    return final


def load_vocabulary(path: str | Path | None = None) -> Vocabulary:
    """Load a vocabulary YAML; ``None`` loads the one shipped in priors/vocabulary.yaml."""
    if path is None:
        ref = resources.files("objsearch_priors").joinpath("vocabulary.yaml")
        with resources.as_file(ref) as p:
            return load_vocabulary(p)
    doc = read_yaml_mapping(path, "vocabulary")
    for k in set(doc) - {"canonical", "aliases", "ignore", "proxies", "description"}:
        raise InputError(f"{path}: {k}: unknown key (expected canonical, aliases, ignore, proxies)")
    aliases = resolve_aliases(_mapping(doc, "aliases", path), path)
    vocab = Vocabulary(
        canonical=set(_names(doc, "canonical", path)),
        aliases={a: b for a, b in aliases.items() if a != b},
        ignore=set(_names(doc, "ignore", path)),
        proxies=_mapping(doc, "proxies", path),
        path=str(path),
    )
    return vocab
