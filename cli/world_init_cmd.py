"""``objsearch world init``: a first world from a SLAM map (registered on the ``world`` group)."""

from __future__ import annotations

import click

from .options import handle_errors, note, overwrite_opt, refuse_outputs


@click.command("init")
@click.argument("map_yaml", type=click.Path(dir_okay=False))
@click.option("-o", "--output", required=True, type=click.Path(file_okay=False),
              help="Folder for world.yaml and rooms.png (created; its parent must exist).")
@click.option("--labels", "labels_path", type=click.Path(dir_okay=False), default=None,
              help="LABELS.yaml: rooms: [{type: kitchen, at: [x, y]}], objects: [{class: table, at: [x, y], "
                   "size: [length, width], yaw: 30}] (metres, map frame; yaw in degrees, length along yaw).")
@click.option("--rooms", "rooms_png", type=click.Path(dir_okay=False), default=None,
              help="A rooms.png to use instead of segmenting (the map's size, one grey value per room, 0 = none): "
                   "edit the one init wrote in a paint program to merge or split rooms.")
@click.option("--robot-radius-m", type=click.FloatRange(0, 5), default=0.18, show_default=True,
              help="Robot radius [m]: entrances and home lie where a robot this wide can stand.")
@overwrite_opt
@handle_errors
def init(map_yaml, output, labels_path, rooms_png, robot_radius_m, overwrite):
    """Segment a map_server map into rooms and write DIR/world.yaml and DIR/rooms.png.

    Rooms come from the occupancy grid (distance transform, watershed, basins merged unless a door
    separates them; docs/world-init.md), doors where rooms meet, each room's entrance a standable
    cell by its widest door, and a home pose in the room with most doors. Rooms without a label
    point get type `unknown` (a notice on stderr names each).

    \b
    Example:
      objsearch world init map.yaml -o house/ --labels labels.yaml
      objsearch world check house/world.yaml
      objsearch world init map.yaml -o house/ --labels labels.yaml --rooms house/rooms.png --overwrite
    """
    from pathlib import Path

    from objsearch.errors import MissingFileError
    from objsearch.worldinit import init_world, read_labels, read_rooms_image, shape_of, write_world_init

    out = Path(output)
    # rooms.png may be read back from the same folder it is rewritten to: reading ends before writing
    replaced = [out / "rooms.png"] if rooms_png and Path(rooms_png).resolve() == (out / "rooms.png").resolve() else []
    refuse_outputs([out / "world.yaml"] + ([] if replaced else [out / "rooms.png"]), [map_yaml, labels_path],
                   overwrite, folders=[out], replaced=replaced)
    if not Path(map_yaml).is_file():
        raise MissingFileError(f"{map_yaml}: map YAML not found")
    labels = read_labels(labels_path) if labels_path else None
    rooms = read_rooms_image(rooms_png, shape_of(map_yaml)) if rooms_png else None
    result = init_world(map_yaml, labels, rooms, labels_path=labels_path or "labels", robot_radius_m=robot_radius_m,
                        world_dir=out)
    for line in result.notices:
        note(f"notice: {line}")
    out.mkdir(exist_ok=True)
    world_path, rooms_path = write_world_init(result, out, overwrite=overwrite or bool(replaced))
    note(f"wrote {world_path} ({len(result.doc['rooms'])} rooms, {len(result.doors)} doors, "
         f"{len(result.doc['objects'])} objects) and {rooms_path}")


@click.command("edit")
@click.argument("world_yaml", type=click.Path(dir_okay=False))
@click.option("--port", type=click.IntRange(0, 65535), default=0, show_default=True,
              help="Port on 127.0.0.1 (0: a free one).")
@handle_errors
def edit(world_yaml, port):
    """Serve a page that edits a world: the map with its rooms and furniture; click a room to set
    its type, entrance or merge it; add, move, turn, resize and delete furniture; Save validates
    as `world check` does, then writes world.yaml (docs/world-init.md lists the page's controls).

    Listens on 127.0.0.1 only, under a random token; prints the page's URL on stdout and serves
    until Ctrl-C.

    \b
    Example:
      objsearch world edit house/world.yaml
    """
    from pathlib import Path

    from objsearch.errors import MissingFileError
    from objsearch.worldinit import editor_server

    if not Path(world_yaml).is_file():
        raise MissingFileError(f"{world_yaml}: world file not found")
    server, url = editor_server(world_yaml, port)
    click.echo(url)
    note("serving until Ctrl-C")
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        server.server_close()
