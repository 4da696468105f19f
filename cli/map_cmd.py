"""``objsearch map show`` and ``objsearch map grid``."""

from __future__ import annotations


import click

from .options import echo_json, handle_errors, json_opt, note, output_opt, overwrite_opt, refuse_outputs


@click.group("map")
def map_group():
    """Inspect ROS map_server maps (YAML + PGM/PNG/BMP)."""


@map_group.command("show")
@click.argument("map_yaml", type=click.Path(dir_okay=False))
@json_opt
@handle_errors
def show(map_yaml, as_json):
    """Size, resolution, origin, mode, cell counts and bounds of a map.

    \b
    Example:
      objsearch map show examples/small_house/map.yaml
      objsearch map show examples/small_house/map.yaml --json | jq .cells
    """
    from objsearch.mapio import load_map

    m = load_map(map_yaml)
    for w in m.warnings:
        note(f"warning: {w}")
    s = m.summary()
    if as_json:
        echo_json(s)
        return
    b = s["bounds_m"]
    c = s["cells"]
    click.echo(f"map:         {s['yaml']}")
    click.echo(f"image:       {s['image']}")
    click.echo(f"size:        {s['width']} x {s['height']} cells ({s['size_m'][0]:g} x {s['size_m'][1]:g} m)")
    click.echo(f"resolution:  {s['resolution']:g} m/cell")
    click.echo(f"origin:      x={s['origin'][0]:g} y={s['origin'][1]:g} yaw={s['origin'][2]:g}")
    click.echo(f"mode:        {s['mode']} (negate {int(s['negate'])}, free < {s['free_thresh']:g}, occupied > {s['occupied_thresh']:g})")
    click.echo(f"cells:       free {c['free']}, occupied {c['occupied']}, unknown {c['unknown']}, other {c['other']}")
    click.echo(f"bounds [m]:  x {b['x_min']:g} .. {b['x_max']:g}, y {b['y_min']:g} .. {b['y_max']:g}")


@map_group.command("grid")
@click.argument("map_yaml", type=click.Path(dir_okay=False))
@output_opt
@overwrite_opt
@handle_errors
def grid(map_yaml, output, overwrite):
    """Write the occupancy values as nav_msgs/OccupancyGrid carries them, as a .npy array.

    int8 of shape (height, width): 0 free, 100 occupied, -1 unknown, 1-99 in scale mode, the
    wrapped byte in raw mode. Row 0 is the map's bottom row (ROS order), not the image's top row.

    \b
    Example:
      objsearch map grid examples/small_house/map.yaml -o grid.npy
      python -c "import numpy; print(numpy.load('grid.npy').shape)"
    """
    import numpy as np

    from objsearch.fileio import atomic_path
    from objsearch.mapio import load_map

    import sys

    refuse_outputs([output], [map_yaml], overwrite, stream_ok=True)
    m = load_map(map_yaml)
    refuse_outputs([output], [map_yaml, m.image_path], overwrite, stream_ok=True)
    if output == "-":  # one stream: the .npy bytes on stdout
        np.save(sys.stdout.buffer, m.ros_grid())
        sys.stdout.buffer.flush()
        return
    with atomic_path(output, overwrite=overwrite) as tmp:
        with open(tmp, "wb") as fh:
            np.save(fh, m.ros_grid())
    note(f"wrote {output}: {m.info.height} x {m.info.width} int8, ROS order (row 0 = bottom)")
