"""Options shared by several commands, defined once (the pattern of rasterio's ``rio/options.py``).

=================  ==========================================================================
option             used by
=================  ==========================================================================
``-o/--output``    map grid, world plot, priors build/merge, probmap, plot, search
``--overwrite``    every command that writes files
``--seed``         viewpoints generate, search, simulate
``--memory``       search, simulate, benchmark, serve-robot
profile options    --profile/--set: probmap, viewpoints, plot (search etc.: search_cmd.settings_options)
sensor options     viewpoints generate/score, with --profile/--set
``--priors``       probmap, search
``-q/-v/--debug``  every command, anywhere on the line (:class:`GlobalFlagsGroup`)
=================  ==========================================================================

Exit codes (docs/cli.md): 0 success; 1 bad input or a failed run (one line on stderr naming the
file and field); 2 a usage error (unknown option, value out of its range: click's "Usage:" banner);
70 an internal error (a bug: rerun with --debug for the traceback); 130 interrupted (Ctrl-C);
141 stdout closed by its reader (``| head``); 143 terminated (SIGTERM). ``serve-robot`` adds its own
(docs/robot.md).
"""

from __future__ import annotations

import functools
import math
import sys

import click


#: exit codes, documented in docs/cli.md
EXIT_OK, EXIT_FAIL, EXIT_USAGE, EXIT_INTERNAL, EXIT_INTERRUPTED, EXIT_PIPE = 0, 1, 2, 70, 130, 141

#: flags of the group that may also be given after the subcommand (``objsearch search ... -q``)
GLOBAL_FLAGS = {"-q": "quiet", "--quiet": "quiet", "-v": "verbose", "--verbose": "verbose", "--debug": "debug"}


class GlobalFlagsGroup(click.Group):
    """A group whose -q/-v/--debug may stand anywhere before ``--``: they are moved to the front.

    No command has an option named like them, and none takes a value that starts with '-q' or '-v'
    (a negative number such as ``--from -1,2`` is no flag)."""

    def parse_args(self, ctx, args):
        if ctx.parent is None:
            front, rest = [], []
            for i, a in enumerate(args):
                if a == "--":
                    rest.extend(args[i:])
                    break
                (front if a in GLOBAL_FLAGS else rest).append(a)
            args = front + rest
        return super().parse_args(ctx, args)


def _root_obj() -> dict:
    ctx = click.get_current_context(silent=True)
    if ctx is None:
        return {}
    return ctx.find_root().obj or {}


def fail(message: str, code: int = EXIT_FAIL):
    """Print one line on stderr and exit (no traceback)."""
    click.echo(f"objsearch: error: {message}", err=True)
    sys.exit(code)


def note(message: str) -> None:
    """A notice on stderr: stdout carries data only; -q silences it."""
    if not _root_obj().get("quiet"):
        click.echo(message, err=True)


def detail(message: str) -> None:
    """A notice printed only with -v."""
    obj = _root_obj()
    if obj.get("verbose") and not obj.get("quiet"):
        click.echo(message, err=True)


def progress(iterable=None, total=None, desc=None, unit="it"):
    """A tqdm progress bar on stderr with an ETA; silent when stderr is no terminal or with -q."""
    from tqdm import tqdm

    disable = _root_obj().get("quiet") or not sys.stderr.isatty()
    return tqdm(iterable, total=total, desc=desc, unit=unit, file=sys.stderr, disable=disable, dynamic_ncols=True,
                leave=False)


def echo_json(doc) -> None:
    """``--json`` output: one compact line, as JSON Lines records elsewhere."""
    from objsearch.fileio import dumps_record

    click.echo(dumps_record(doc))


def handle_errors(f):
    """Turn objsearch's own errors (and OS errors on files) into one line and exit code 1."""

    @functools.wraps(f)
    def wrapper(*args, **kwargs):
        from objsearch.errors import ObjsearchError

        try:
            check_path_params()
            return f(*args, **kwargs)
        except (click.ClickException, click.exceptions.Exit, click.Abort, SystemExit):
            raise
        except ObjsearchError as exc:
            fail(str(exc))
        except BrokenPipeError:
            # the reader of our stdout went away (`| head`): stop quietly, as a SIGPIPE'd tool does
            import os

            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
            sys.exit(141)
        except OSError as exc:
            import errno

            name = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
            if not name and exc.errno in (errno.ENOSPC, errno.EFBIG, errno.EDQUOT, errno.EIO):
                name = "stdout: "  # every file output names itself (atomic_path); what is left is the stream
            fail(f"{name}{exc.strerror or exc}")
        except KeyboardInterrupt:
            fail("interrupted", EXIT_INTERRUPTED)
        except MemoryError:
            fail("out of memory (see the size limits in docs/formats.md)")
        except RecursionError:
            fail("input nested too deeply")
        except Exception as exc:  # a bug: one line, and the traceback with --debug
            if _root_obj().get("debug") or _root_obj().get("verbose"):
                raise
            fail(f"internal error: {type(exc).__name__}: {exc} (rerun with --debug for the traceback; please report it)",
                 EXIT_INTERNAL)

    return wrapper


def check_path_params() -> None:
    """What holds for every file or folder option and argument of every command, checked before
    the command runs: a name is not empty (``-o ''`` would write into the current folder), and an
    existing path is a regular file or a folder, never a FIFO or a device (a reader or a writer
    would block on it for ever)."""
    from objsearch.fileio import special_file

    ctx = click.get_current_context(silent=True)
    if ctx is None:
        return
    for param in ctx.command.params:
        if not isinstance(param.type, click.Path):
            continue
        value = ctx.params.get(param.name)
        values = value if isinstance(value, (list, tuple)) else [value]
        name = param.opts[0] if isinstance(param, click.Option) else param.human_readable_name
        for v in values:
            if v is None or str(v) == "-":
                continue
            if not str(v).strip():
                raise click.BadParameter("an empty file name", param_hint=name)
            kind = special_file(v)
            if kind:
                from objsearch.errors import InputError

                raise InputError(f"{name}: {v}: is {kind}, not a regular file or folder")


def refuse_outputs(outputs, inputs=(), overwrite=False, stream_ok=False, folders=(), replaced=()) -> None:
    """Check every output before any work (:func:`objsearch.fileio.check_outputs`, the one rule):
    none exists without --overwrite (``replaced``: those that may), none is an input or another
    output, each one's folder exists (or is one of ``folders``, output folders the command creates,
    whose parent exists), and ``-`` (stdout) only where the command writes one stream."""
    from objsearch.errors import OutputExistsError
    from objsearch.fileio import check_outputs

    outputs = [o for o in outputs if o is not None]
    if not stream_ok and any(str(o) == "-" or str(o).startswith("-/") for o in outputs):
        raise OutputExistsError("-o -: this command writes files, not one stream to stdout: give a file or folder name")
    check_outputs([o for o in outputs if str(o) != "-"], inputs, overwrite, folders, replaced)


#: Dask's address schemes (distributed.comm), and the websocket schemes of rosbridge
DASK_SCHEMES = ("tcp", "tls", "ws", "wss", "ucx", "inproc")


def check_url(value: str, schemes, option: str, default_port: int | None = None) -> tuple[str, str, int]:
    """(scheme, host, port) of a URL given to ``option``, each part checked: a known scheme, a host
    (an IPv6 address in brackets), a port in 1..65535 (or ``default_port``). A bad URL is a usage
    error naming the option (exit 2), never a traceback."""
    from urllib.parse import urlsplit

    text = str(value)
    want = f"{schemes[0]}://HOST:PORT" + (f" (or {', '.join(schemes[1:])})" if len(schemes) > 1 else "")
    try:
        u = urlsplit(text)
        host, port = u.hostname, u.port
    except ValueError as exc:
        raise click.BadParameter(f"expected {want}, got {text!r} ({exc})"[:300], param_hint=option) from None
    if u.scheme not in schemes or not host or u.path not in ("", "/") or u.query or u.fragment:
        raise click.BadParameter(f"expected {want}, got {text!r}"[:300], param_hint=option)
    if port is None:
        port = default_port
    if port is None or not 1 <= port <= 65535:
        raise click.BadParameter(f"expected a port in 1..65535 in {text!r}"[:300], param_hint=option)
    return u.scheme, host, port


def scheduler_url(ctx, param, value):
    """The --scheduler callback: a Dask address (:func:`check_url`)."""
    if value is not None:
        check_url(value, DASK_SCHEMES, "--scheduler")
    return value


output_opt = click.option("-o", "--output", type=click.Path(dir_okay=False), required=True, help="Output file.")
overwrite_opt = click.option("--overwrite", is_flag=True, help="Replace output files that exist.")
#: seeds are numpy's: non-negative, below 2**63 (a seed in a manifest too: objsearch.corpus)
MAX_SEED = 2**63 - 1
seed_type = click.IntRange(0, MAX_SEED)
seed_opt = click.option("--seed", type=seed_type, default=0, show_default=True, help="Random seed (same seed, same output).")
memory_opt = click.option(
    "--memory", "memory_path", type=click.Path(dir_okay=False), default=None,
    help="The house's memory (JSON Lines, docs/memory.md): each search starts from the priors updated by what "
         "the earlier searches of the target in this house found, and appends what it learned. Without it "
         "nothing changes.")


def memory_notes(path) -> None:
    """Each damaged line of the memory file ``path``, as a warning on stderr (it is skipped, never fatal)."""
    if path is None:
        return
    from objsearch.memory import read

    for w in read(path)[1]:
        note(f"warning: {w}")


json_opt = click.option("--json", "as_json", is_flag=True, help="Print JSON instead of a table.")
priors_opt = click.option(
    "--priors", type=click.Path(dir_okay=False), default=None,
    help="Priors file from `objsearch priors build` [default: the shipped priors/default.json].",
)


def profile_options(what="the heat map's settings (belief), the sensor's and the robot's"):
    """--profile and --set without --planner: for the commands that compute a heat map or need the
    sensor and robot settings but plan no search (probmap, viewpoints, plot). Their default is the
    search's (the shipped ``default`` profile), so every command gives the same map for the same
    inputs as ``objsearch search``."""
    def deco(f):
        opts = [
            click.option("--profile", type=click.Path(dir_okay=False), default=None,
                         help=f"Search profile YAML, or a shipped one by name, for {what}: default (what "
                              "`objsearch search` uses: the rate planner, eq. (2) calibrated by the support model) or "
                              "paper (the paper's method exactly: eq. (2) as written, eq. (7)-(9)) [default: default]. "
                              "`objsearch profile show` prints one."),
            set_option("--set belief.calibration=none --set belief.sigma_m=0.5"),
        ]
        for o in reversed(opts):
            f = o(f)
        return f
    return deco


def set_option(example: str):
    """``--set SECTION.KEY=VALUE`` (repeatable): one setting of the profile, ``example`` in its help."""
    return click.option("--set", "sets", multiple=True, metavar="SECTION.KEY=VALUE",
                        help=f"Change one setting of the profile, e.g. {example} (repeatable; keys in docs/formats.md).")


def profile_of(kwargs, default_profile="default", planner=None):
    """The :class:`~objsearch.profile.Profile` of --profile, --set and (given) --planner, popped
    from ``kwargs`` (without --profile, the shipped ``default_profile``: the search's default)."""
    from objsearch.profile import load_profile

    path = kwargs.pop("profile", None)
    sets = kwargs.pop("sets", ())
    planner = kwargs.pop("planner", None) or planner
    return load_profile(path or default_profile, sets, planner)


def profile_range(key: str):
    """A click callback that checks a value against the profile key's range (objsearch.profile.RANGES)."""

    def callback(ctx, param, value):
        from objsearch.errors import InputError
        from objsearch.profile import check_value

        if value is None:
            return None
        try:
            return check_value(key, value, "value")
        except InputError as exc:
            raise click.BadParameter(str(exc).removeprefix("value: ")) from None

    return callback


def range_help(key: str) -> str:
    from objsearch.profile import range_text

    return range_text(key).removeprefix("a number in ").removeprefix("an integer in ")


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
    """--profile, --set and the shortcuts --d-min-m, --d-max-m, --fov-deg, --segments,
    --robot-radius-m, --occlusion/--no-occlusion (each unset: the profile's value)."""
    opts = [
        click.option("--d-min-m", type=float, default=None, callback=profile_range("sensor.d_min_m"),
                     help="Minimum perception distance [m], in [0, 30) [default: the profile's sensor.d_min_m, 0.8]."),
        click.option("--d-max-m", type=float, default=None, callback=profile_range("sensor.d_max_m"),
                     help="Maximum perception distance [m], in (0, 30] [default: the profile's sensor.d_max_m, 3.5]."),
        click.option("--fov-deg", type=float, default=None, callback=profile_range("sensor.fov_deg"),
                     help="Horizontal field of view [deg], in (0, 360] [default: the profile's sensor.fov_deg, 58]."),
        click.option("--segments", type=int, default=None, callback=profile_range("sensor.segments"),
                     help="Camera segments per viewpoint, 1..360 [default: the profile's sensor.segments, 8]."),
        click.option("--robot-radius-m", type=float, default=None, callback=profile_range("robot.radius_m"),
                     help="Robot radius [m], in [0, 5] [default: the profile's robot.radius_m, 0.18]."),
        click.option("--occlusion/--no-occlusion", default=None,
                     help="Count a cell as covered only in line of sight [default: the profile's sensor.occlusion, off]."),
    ]
    for o in reversed(opts):
        f = o(f)
    return profile_options("the sensor and the robot's radius")(f)


def sensor_from(kwargs):
    """SensorModel and robot radius: the sensor options over --profile and --set (popped from
    ``kwargs``; without --profile, the shipped ``default`` profile, as ``objsearch search``)."""
    from objsearch.profile import load_profile

    names = {"d_min_m": "sensor.d_min_m", "d_max_m": "sensor.d_max_m", "fov_deg": "sensor.fov_deg",
             "segments": "sensor.segments", "occlusion": "sensor.occlusion", "robot_radius_m": "robot.radius_m"}
    sets = [f"{key}={str(kwargs[k]).lower() if isinstance(kwargs[k], bool) else kwargs[k]!r}"
            for k, key in names.items() if kwargs.get(k) is not None]
    prof = load_profile(kwargs.pop("profile", None) or "default", [*kwargs.pop("sets", ()), *sets])
    return prof.config.sensor, prof.config.robot_radius_m


def parse_xy(ctx, param, value):
    if value is None:
        return None
    try:
        parts = [float(v) for v in value.split(",")]
    except ValueError:
        raise click.BadParameter(f"expected X,Y or X,Y,YAW in metres, got {value!r}") from None
    if len(parts) not in (2, 3) or not all(math.isfinite(p) and abs(p) <= 1e6 for p in parts):
        raise click.BadParameter(f"expected X,Y or X,Y,YAW in metres, got {value!r}")
    return tuple(parts)
