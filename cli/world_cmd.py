"""``objsearch world show | plot | check``."""

from __future__ import annotations

import json

import click

from .options import fail, handle_errors, json_opt, note, output_opt, overwrite_opt


@click.group("world")
def world_group():
    """Inspect, plot and validate semantic worlds (map + rooms + mapped objects)."""


@world_group.command("show")
@click.argument("world_yaml", type=click.Path(dir_okay=False))
@json_opt
@handle_errors
def show(world_yaml, as_json):
    """Rooms (id, type, area, free area) and mapped objects (class, confidence, footprint).

    \b
    Example:
      objsearch world show examples/small_house/world.yaml
    """
    from objsearch.world import load_world

    w = load_world(world_yaml)
    for msg in w.warnings:
        note(f"warning: {msg}")
    s = w.summary()
    if as_json:
        click.echo(json.dumps(s, indent=2))
        return
    m = s["map"]
    click.echo(f"world: {s['world']}  map: {m['yaml']} ({m['width']}x{m['height']} @ {m['resolution']:g} m)")
    if s["home"]:
        click.echo(f"home:  x={s['home']['x']:g} y={s['home']['y']:g} yaw={s['home']['yaw']:g}")
    click.echo(f"\n{'room':<16} {'type':<16} {'area m2':>8} {'free m2':>8} {'objects':>7}")
    for r in s["rooms"]:
        click.echo(f"{r['id']:<16} {r['type']:<16} {r['area_m2']:>8.2f} {r['free_area_m2']:>8.2f} {r['objects']:>7}")
    click.echo(f"\n{'object':<24} {'class':<18} {'p(o_s)':>6} {'m2':>6}  room")
    for o in s["objects"]:
        click.echo(f"{o['id']:<24} {o['class']:<18} {o['confidence']:>6.2f} {o['footprint_m2']:>6.2f}  {o['room']}")


@world_group.command("plot")
@click.argument("world_yaml", type=click.Path(dir_okay=False))
@output_opt
@overwrite_opt
@click.option("--dpi", type=click.IntRange(min=20), default=150, show_default=True)
@handle_errors
def plot(world_yaml, output, overwrite, dpi):
    """Draw the map with room outlines and names and the mapped objects, as a PNG.

    \b
    Example:
      objsearch world plot examples/small_house/world.yaml -o world.png
    """
    from objsearch.plotting import plot_world
    from objsearch.world import load_world

    w = load_world(world_yaml)
    plot_world(w, output, dpi=dpi, overwrite=overwrite)
    note(f"wrote {output}")


@world_group.command("check")
@click.argument("world_yaml", type=click.Path(dir_okay=False))
@handle_errors
def check(world_yaml):
    """Validate a world file and list every problem found; exit 0 when valid, 1 otherwise.

    \b
    Example:
      objsearch world check examples/small_house/world.yaml && echo valid
    """
    from objsearch.world import check_world

    errors, warnings = check_world(world_yaml)
    for w in warnings:
        click.echo(f"warning: {w}", err=True)
    for e in errors:
        click.echo(f"error: {e}", err=True)
    if errors:
        fail(f"{world_yaml}: {len(errors)} problem(s) found")
    click.echo(f"{world_yaml}: valid")
