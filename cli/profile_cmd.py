"""``objsearch profile show``: the effective settings of a search, and the planners."""

from __future__ import annotations

import click

from .options import handle_errors
from .search_cmd import profile_from, settings_options


@click.group("profile")
def profile_group():
    """Search profiles: every setting of a search (docs/formats.md, "Search profiles")."""


@profile_group.command("show")
@settings_options()
@click.option("--digest", "digest_only", is_flag=True, help="Print only the digest that episode records carry.")
@handle_errors
def show(digest_only, **kwargs):
    """Print the effective settings (YAML): the profile with --planner and --set applied, every
    default filled in, and the digest that episode records carry as `settings`.

    \b
    Examples:
      objsearch profile show                                   # the command line's defaults
      objsearch profile show --profile paper                   # the paper's method
      objsearch profile show --planner utility --set planner.beta=2 --set stop.max_time_s=600
    """
    import yaml

    from objsearch.fileio import _clean

    profile = profile_from(kwargs)
    if digest_only:
        click.echo(profile.digest())
        return
    click.echo(f"# profile {profile.label()}: settings {profile.digest()}")
    click.echo(yaml.safe_dump(_clean(profile.settings()), sort_keys=False), nl=False)


@profile_group.command("planners")
@handle_errors
def planners():
    """List the planners with their parameters and defaults.

    \b
    Example:
      objsearch profile planners
    """
    from objsearch.planners import PLANNERS, REFERENCES, accepted

    for name in list(PLANNERS) + list(REFERENCES):
        summary = PLANNERS[name].summary if name in PLANNERS else REFERENCES[name][1]
        click.echo(f"{name}: {summary}")
        for k, p in accepted(name).items():
            click.echo(f"  {k} = {p.default!r}: {p.help}")
