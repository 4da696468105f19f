"""``objsearch memory show`` and ``objsearch memory forget``: what a house's memory knows (docs/memory.md)."""

from __future__ import annotations

import sys

import click

from .options import handle_errors, memory_notes, note


@click.group("memory")
def memory_group():
    """A house's memory of past searches (--memory FILE of search, simulate, benchmark, serve-robot)."""


@memory_group.command("show")
@click.argument("memory_file", type=click.Path(dir_okay=False))
@click.option("--target", default=None, help="Only this target.")
@click.option("--house", default=None, help="Only this house (as the memory names it: FOLDER/STEM of its world file).")
@click.option("--half-life", type=click.FloatRange(min=0, min_open=True), default=None,
              help="Half-life in searches of (M2) for the decayed weights [default: the search's, docs/memory.md].")
@handle_errors
def show(memory_file, target, house, half_life):
    """Per house and target, one JSON line: searches, finds, the last find (time, pose, room,
    support), and per support the decayed weight of its finds and of the looks there in vain.
    A damaged line is skipped with a warning naming FILE:LINE.

    \b
    Example:
      objsearch memory show house.memory.jsonl --target cup
    """
    from objsearch import memory
    from objsearch.fileio import dumps_record
    from objsearch.vocabulary import normalise

    records, _ = memory.read(memory_file)
    memory_notes(memory_file)
    if target is not None:
        target = normalise(target)
    records = [r for r in records if (target is None or r.target == target) and (house is None or r.house == house)]
    rows = memory.summary(records, half_life or memory.DEFAULT_HALF_LIFE)
    for row in rows:
        sys.stdout.write(dumps_record(row) + "\n")
    if not rows:
        note(f"{memory_file}: no searches" + (f" of {target}" if target else "") + (f" in {house}" if house else ""))


def _date(ctx, param, value):
    if value is None:
        return value
    from objsearch.memory import parse_time

    try:
        parse_time(value, "--before")
    except ValueError:
        raise click.BadParameter(f"expected an ISO 8601 date or time (2026-12-01, 2026-12-01T08:00:00Z), got {value!r}")
    return value


@memory_group.command("forget")
@click.argument("memory_file", type=click.Path(dir_okay=False))
@click.option("--target", default=None, help="Forget every search of this target.")
@click.option("--house", default=None, help="Forget every search in this house (with --target: of that target there).")
@click.option("--before", default=None, metavar="DATE", callback=_date,
              help="Forget the searches before this ISO 8601 date or time (2026-12-01, 2026-12-01T08:00:00Z).")
@handle_errors
def forget(memory_file, target, house, before):
    """Remove searches from the memory (the file is rewritten atomically; lines that are not
    records are kept as they are). The options combine: --target cup --before 2026-12-01 forgets
    the cup's searches before that date.

    \b
    Examples:
      objsearch memory forget house.memory.jsonl --target cup
      objsearch memory forget house.memory.jsonl --before 2026-12-01
    """
    from objsearch import memory
    from objsearch.vocabulary import normalise

    if target is None and house is None and before is None:
        raise click.UsageError("give --target, --house or --before")
    n = memory.forget(memory_file, normalise(target) if target else None, before, house)
    note(f"{memory_file}: forgot {n} search(es)")
