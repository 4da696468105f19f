"""Options shared by several commands, defined once (the pattern of rasterio's ``rio/options.py``).

=================  ==========================================================================
option             used by
=================  ==========================================================================
``-o/--output``    map grid, world plot, priors build/merge, probmap, plot, search
``--overwrite``    every command that writes files
``--seed``         viewpoints generate, search, simulate
sensor options     viewpoints generate/score/select, search
``--priors``       probmap, search
=================  ==========================================================================
"""

from __future__ import annotations

import functools
import math
import sys

import click


def fail(message: str, code: int = 1):
    """Print one line on stderr and exit (no traceback)."""
    click.echo(f"objsearch: error: {message}", err=True)
    sys.exit(code)


def note(message: str) -> None:
    """A notice on stderr: stdout carries data only."""
    if not click.get_current_context().find_root().obj.get("quiet"):
        click.echo(message, err=True)


def handle_errors(f):
    """Turn objsearch's own errors (and OS errors on files) into one line and exit code 1."""

    @functools.wraps(f)
    def wrapper(*args, **kwargs):
        from objsearch.errors import ObjsearchError

        try:
            return f(*args, **kwargs)
        except ObjsearchError as exc:
            fail(str(exc))
        except BrokenPipeError:
            # the reader of our stdout went away (`| head`): stop quietly, as a SIGPIPE'd tool does
            import os

            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
            sys.exit(141)
        except OSError as exc:
            name = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
            fail(f"{name}{exc.strerror or exc}")
        except KeyboardInterrupt:
            fail("interrupted", 130)

    return wrapper


output_opt = click.option("-o", "--output", type=click.Path(dir_okay=False), required=True, help="Output file.")
overwrite_opt = click.option("--overwrite", is_flag=True, help="Replace output files that exist.")
seed_opt = click.option("--seed", type=int, default=0, show_default=True, help="Random seed (same seed, same output).")
json_opt = click.option("--json", "as_json", is_flag=True, help="Print JSON instead of a table.")
priors_opt = click.option(
    "--priors", type=click.Path(dir_okay=False), default=None,
    help="Priors file from `objsearch priors build` [default: the shipped priors/default.json].",
)


def _positive(ctx, param, value):
    if value is not None and (not math.isfinite(value) or value <= 0):
        raise click.BadParameter(f"must be a positive number, got {value}")
    return value


def _non_negative(ctx, param, value):
    if value is not None and (not math.isfinite(value) or value < 0):
        raise click.BadParameter(f"must be a non-negative number, got {value}")
    return value


def _fraction(ctx, param, value):
    if value is not None and not (0 < value <= 1):
        raise click.BadParameter(f"must lie in (0, 1], got {value}")
    return value


def sensor_options(f):
    """--d-min-m, --d-max-m, --fov-deg, --segments, --robot-radius-m, --occlusion/--no-occlusion."""
    opts = [
        click.option("--d-min-m", type=float, default=None, callback=_non_negative, help="Minimum perception distance [m] (default 0.8)."),
        click.option("--d-max-m", type=float, default=None, callback=_positive, help="Maximum perception distance [m] (default 3.5)."),
        click.option("--fov-deg", type=float, default=None, callback=_positive, help="Horizontal field of view [deg] (default 58)."),
        click.option("--segments", type=click.IntRange(min=1), default=None, help="Camera segments per viewpoint (default 8)."),
        click.option("--robot-radius-m", type=float, default=None, callback=_non_negative, help="Robot radius [m] (default 0.18)."),
        click.option("--occlusion/--no-occlusion", default=None, help="Count a cell as covered only in line of sight (default off: the paper)."),
    ]
    for o in reversed(opts):
        f = o(f)
    return f


def sensor_from(kwargs):
    """SensorModel and robot radius: the sensor options over the paper profile's values."""
    from objsearch.profile import load_profile, override

    keys = ("d_min_m", "d_max_m", "fov_deg", "segments", "occlusion", "robot_radius_m")
    config, _ = override(*load_profile()[:2], **{k: kwargs.get(k) for k in keys})
    return config.sensor, config.robot_radius_m


def parse_xy(ctx, param, value):
    if value is None:
        return None
    try:
        parts = [float(v) for v in value.split(",")]
    except ValueError:
        raise click.BadParameter(f"expected X,Y or X,Y,YAW in metres, got {value!r}") from None
    if len(parts) not in (2, 3) or not all(math.isfinite(p) for p in parts):
        raise click.BadParameter(f"expected X,Y or X,Y,YAW in metres, got {value!r}")
    return tuple(parts)
