"""``objsearch world show | plot | check | generate | init | edit``."""

from __future__ import annotations


import click

from .options import (_positive, echo_json, fail, handle_errors, json_opt, note, output_opt, overwrite_opt, priors_opt,
                      profile_of, profile_options, refuse_outputs, seed_opt)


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
        echo_json(s)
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
@click.option("--grid-m", type=float, default=None, callback=_positive,
              help="Spacing of the metric grid on a bare map [m] [default: 0.1, 0.2, 0.5, 1, 2, 5... m, at most 25 lines across its mapped part].")
@handle_errors
def plot(world_yaml, output, overwrite, dpi, grid_m):
    """Draw the map with room outlines and names and the mapped objects, as a PNG.

    Given a map_server map YAML instead of a world, draws the bare map with a metric grid (map
    frame, metres): read room corners, entrances and furniture off it to write a world.

    \b
    Example:
      objsearch world plot examples/small_house/world.yaml -o world.png
      objsearch world plot examples/small_house/map.yaml -o map.png
    """
    from objsearch.fileio import read_yaml_mapping
    from objsearch.world import is_map_yaml, load_world

    refuse_outputs([output], [world_yaml], overwrite)
    if is_map_yaml(read_yaml_mapping(world_yaml, "world or map file")):
        from objsearch.mapio import load_map
        from objsearch.plotting import plot_map

        m = load_map(world_yaml)
        refuse_outputs([output], [world_yaml, m.yaml_path, m.image_path], overwrite)
        for msg in m.warnings:
            note(f"warning: {msg}")
        info = plot_map(m, output, dpi=dpi, overwrite=overwrite, grid_m=grid_m)
        note(f"wrote {output} (the bare map, grid every {info['grid_m']:g} m)")
        return
    from objsearch.plotting import plot_world

    w = load_world(world_yaml)
    refuse_outputs([output], [world_yaml, w.map.yaml_path, w.map.image_path], overwrite)
    plot_world(w, output, dpi=dpi, overwrite=overwrite)
    note(f"wrote {output}")


@world_group.command("check")
@click.argument("world_yaml", type=click.Path(dir_okay=False))
@priors_opt
@profile_options("the robot's radius (reachability, rooms too narrow)")
@handle_errors
def check(world_yaml, priors, **kwargs):
    """Validate a world file and list every problem found, one line each; exit 0 when valid, 1 otherwise.

    An error is what `search`, `simulate` or `serve-robot` would refuse or silently misuse: a home
    or an entrance on a wall, in unknown space, under furniture, too close to them for the robot
    or cut off from the rest; a room without an entrance, too narrow for the robot or out of its
    reach; overlapping rooms; furniture outside the map; misspelt room types and classes (with a
    did-you-mean). Warnings: free space in no room, furniture reaching across a wall, names not
    in the vocabulary. Room types and object classes the priors do not know are listed as notes
    (eq. (1)-(2) fall back for them). The list is in docs/formats.md, "Checks".

    \b
    Example:
      objsearch world check examples/small_house/world.yaml && echo valid
    """
    from objsearch.priors import load_priors
    from objsearch.probmap import prior_gaps
    from objsearch.world import check_world, load_world

    radius = profile_of(kwargs).config.robot_radius_m
    errors, warnings = check_world(world_yaml, robot_radius_m=radius)
    if not errors:
        for line in prior_gaps(load_world(world_yaml, check=False), load_priors(priors)):
            note(f"note: {line}")  # -q silences notes, as everywhere
    for w in warnings:
        click.echo(f"warning: {w}", err=True)
    for e in errors:
        click.echo(f"error: {e}", err=True)
    if errors:
        fail(f"{world_yaml}: {len(errors)} problem(s) found")
    click.echo(f"{world_yaml}: valid")


@world_group.command("generate")
@click.option("-o", "--output", required=True, type=click.Path(file_okay=False), help="Folder: one house_NNN/ per house.")
@click.option("--count", type=click.IntRange(min=1), default=1, show_default=True, help="How many houses.")
@click.option("--start", type=click.IntRange(min=0), default=0, show_default=True,
              help="Index of the first house (house i of a seed is the same whatever --count).")
@click.option("--rooms", default="1-8", show_default=True, help="Rooms per house: N or MIN-MAX (uniform).")
@click.option("--size", type=float, default=1.0, show_default=True, help="Scale of every room's area (0.5-3).")
@click.option("--density", type=float, default=1.0, show_default=True,
              help="Scale of the furniture count (0-3; 1 = 0.3 pieces per m² of floor; 0 = only a bed, a couch, a counter...).")
@click.option("--targets", default=None,
              help="Comma-separated target classes to place (each on ProcTHOR receptacles) "
                   "[default: objsearch.housegen.DEFAULT_TARGETS: cup, laptop, bowl, book, remote, bottle].")
@click.option("--per-target", type=click.IntRange(min=1), default=3, show_default=True, help="Placements per target class.")
@click.option("--style", type=click.Choice(["home", "procthor"]), default="home", show_default=True,
              help="home: calibrated to real homes (more room types, corridors, larger rooms, targets out of "
                   "the door's view as often as in real houses); procthor: the old corpus's houses, byte for byte.")
@seed_opt
@overwrite_opt
@handle_errors
def generate(output, count, start, rooms, size, density, targets, per_target, style, seed, overwrite):
    """Procedural houses from ProcTHOR's data: map_server PGM/YAML, world.yaml and targets.yaml each.

    Rooms split a rectangle, joined by 0.9 m doors (home: seven room types, corridors, partition
    walls; procthor: ProcTHOR's four); furniture of real sizes along walls and in the open, none
    overlapping and all reachable by a robot of radius 0.18 m; targets on receptacles by
    receptacles.json (docs/corpus.md). Same seed, same bytes.

    \b
    Example:
      objsearch world generate -o houses/ --count 6 --seed 1 --rooms 3-6
      objsearch world plot houses/house_000/world.yaml -o house.png
    """
    # imported here, not for the option's default: `objsearch --help` loads click only
    from objsearch.housegen import DEFAULT_TARGETS, HouseOptions, generate as generate_houses, parse_rooms
    from objsearch.vocabulary import load_vocabulary

    refuse_outputs([], folders=[output])  # the output folder is created, its parent must exist
    targets = ",".join(DEFAULT_TARGETS) if targets is None else targets

    vocab = load_vocabulary()
    names = tuple(vocab.map(t) or t.strip() for t in targets.split(",") if t.strip())
    opts = HouseOptions(rooms=parse_rooms(rooms), size=size, density=density, targets=names, per_target=per_target,
                        style=style)
    paths = generate_houses(output, count, seed, opts, overwrite=overwrite, start=start,
                            progress=lambda i, h: note(f"{h.name}: {len(h.rooms)} rooms, {len(h.items)} objects, "
                                                       f"{len(h.placements)} placements"))
    note(f"wrote {len(paths)} house(s) under {output}/")
