"""``objsearch vocabulary``: the room types, object classes and targets the priors know."""

from __future__ import annotations

import json
import sys
import textwrap

import click

from .options import handle_errors, priors_opt

SECTIONS = {
    "room_types": "room types: a room's `type:` in world.yaml, a room's type in a labels file",
    "object_classes": "object classes: a mapped object's `class:` in world.yaml (furniture)",
    "targets": "targets: --target of search, simulate, serve-robot",
}


@click.command("vocabulary")
@priors_opt
@click.option("--vocabulary", "vocabulary_path", type=click.Path(dir_okay=False), default=None,
              help="Vocabulary YAML whose aliases are listed [default: the shipped priors/vocabulary.yaml].")
@click.option("--json", "as_json", is_flag=True, help="One JSON object: {priors, vocabulary, room_types, "
                                                      "object_classes, targets}, each a list of {name, how, proxy, aliases}.")
@handle_errors
def vocabulary(priors, vocabulary_path, as_json):
    """The names a world file can use: room types, object classes and targets the priors know.

    A room type is `counted` (an object-room source counts rooms of that type) or looked up
    through a `proxy` (`exercise room -> living room`); an object class is known to the
    object-object or support sources, or through a proxy; a name the priors do not know still
    works, with the fallback `world check` notes. Aliases are other spellings the vocabulary maps
    to a name (`world check` asks for the name itself).

    \b
    Examples:
      objsearch vocabulary
      objsearch vocabulary --json | python3 -c 'import json, sys; print(len(json.load(sys.stdin)["targets"]))'
      objsearch vocabulary --priors priors/default.json
    """
    from objsearch.names import known_names
    from objsearch.priors import load_priors
    from objsearch.vocabulary import load_vocabulary

    p = load_priors(priors)
    vocab = load_vocabulary(vocabulary_path)
    names = known_names(p, vocab)
    if as_json:
        doc = {"priors": p.path, "vocabulary": vocab.path,
               **{key: [n.record() for n in names[key]] for key in SECTIONS}}
        sys.stdout.write(json.dumps(doc, ensure_ascii=False) + "\n")
        return
    lines = [f"# priors {p.path}; aliases from {vocab.path}"]
    for key, title in SECTIONS.items():
        items = names[key]
        lines += ["", f"# {title} ({len(items)})"]
        if key == "targets":  # hundreds: one wrapped list, aliases left to --json
            lines += textwrap.wrap(", ".join(n.name for n in items), width=100, break_on_hyphens=False)
            continue
        width = max(len(n.name) for n in items) if items else 0
        for n in items:
            how = f"proxy {n.proxy}" if n.how == "proxy" else n.how
            text = f"{n.name:<{width}}  {how}"
            if n.aliases:
                text += "  (aliases: " + ", ".join(n.aliases) + ")"
            lines.append(text.rstrip())
    sys.stdout.write("\n".join(lines) + "\n")
