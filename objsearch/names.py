"""The names a priors file knows, as a world file writes them: room types (a room's ``type:``),
object classes (a mapped object's ``class:``) and targets (``--target``), each with the
vocabulary's aliases (``objsearch vocabulary`` prints them).

A room type is *counted* when an object–room source counts rooms of that type (eq. (1) has data
for it, directly or as a mixture by composition), else known through a *proxy* (the priors'
hand proxies, ``exercise room`` → ``living room``). An object class is known to eq. (2) when the
object–object sources (COCO's images) or the support sources (what a target stands on) have it,
directly or through a proxy (``coffee table`` → ``dining table``); a class they do not know gets
the background value. A target is a class an object–room source observes (``check_target``).
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class Name:
    """One known name: ``how`` is ``counted`` / ``object-object`` / ``support`` /
    ``object-object, support`` / ``proxy``; ``proxy`` the name it is looked up as (None unless
    ``how == "proxy"``); ``aliases`` the vocabulary's other spellings that map to it, sorted."""

    name: str
    how: str
    proxy: str | None = None
    aliases: tuple[str, ...] = field(default_factory=tuple)

    def record(self) -> dict:
        return {"name": self.name, "how": self.how, "proxy": self.proxy, "aliases": list(self.aliases)}


def _chain_end(name: str, proxies: dict, known) -> str | None:
    """The first name on ``name``'s proxy chain that ``known(name)`` accepts (None: none does)."""
    seen, c = {name}, proxies.get(name)
    while c is not None and c not in seen:
        if known(c):
            return c
        seen.add(c)
        c = proxies.get(c)
    return None


def known_names(priors, vocabulary=None) -> dict[str, list[Name]]:
    """``{"room_types": [...], "object_classes": [...], "targets": [...]}`` of :class:`Name`,
    each sorted by name: what ``priors`` (a :class:`~objsearch.priors.Priors`) knows, with the
    aliases of ``vocabulary`` (a :class:`~objsearch.vocabulary.Vocabulary`; default the shipped
    one). Aliases are spellings the vocabulary maps to the name; a world file writes the name
    itself (``world check`` says so for an alias)."""
    if vocabulary is None:
        from .vocabulary import load_vocabulary

        vocabulary = load_vocabulary()
    by_name: dict[str, list[str]] = {}
    for alias, canon in vocabulary.aliases.items():
        if alias != canon:
            by_name.setdefault(canon, []).append(alias)

    def make(name, how, proxy=None):
        return Name(name, how, proxy, tuple(sorted(by_name.get(name, ()))))

    proxies = priors.proxies
    rooms_counted = priors.givens("object-room")
    rooms = [make(r, "counted") for r in rooms_counted]
    for r in set(proxies) - rooms_counted:
        end = _chain_end(r, proxies, lambda c: c in rooms_counted)
        if end is not None:
            rooms.append(make(r, "proxy", end))

    oo = priors.givens("object-object")

    def cls_known(c):
        return c in oo or priors.support_known(c)

    classes = []
    for c in oo | {g for s in priors.sources if s.kind == "object-support" for g in s.givens}:
        how = ", ".join(k for k, ok in (("object-object", c in oo), ("support", priors.support_known(c))) if ok)
        classes.append(make(c, how))
    for c in set(proxies) - {n.name for n in classes} - set(rooms_counted) - {r.name for r in rooms}:
        end = _chain_end(c, proxies, cls_known)
        if end is not None:
            classes.append(make(c, "proxy", end))

    targets = [make(t, "counted") for t in priors.targets("object-room")]
    return {key: sorted(v, key=lambda n: n.name) for key, v in
            (("room_types", rooms), ("object_classes", classes), ("targets", targets))}
