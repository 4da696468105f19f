"""The ``objsearch`` command group. Built-in commands are registered explicitly below."""

from __future__ import annotations

import os

# Threads chosen on purpose (docs/performance.md, "Threads"): numpy's one BLAS call in a search is
# look()'s (64 x |A|) @ (|A| x 8) product, where a second OpenBLAS thread doubles the CPU for no
# gain when the cores are idle and makes it 2-3x slower when they are busy. Set before numpy is
# first imported (every command imports it lazily, below this line); a value the user set wins.
for _var in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import click  # noqa: E402

from objsearch import __version__  # noqa: E402

from .options import GlobalFlagsGroup


@click.group(cls=GlobalFlagsGroup, context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100})
@click.version_option(__version__, "--version", prog_name="objsearch")
@click.option("-q", "--quiet", is_flag=True, help="No notices or progress on stderr (anywhere on the line).")
@click.option("-v", "--verbose", is_flag=True, help="More detail on stderr, and the traceback of an internal error.")
@click.option("--debug", is_flag=True, help="The traceback of an internal error (for a bug report).")
@click.pass_context
def cli(ctx, quiet, verbose, debug):
    """Find an object that is not on the map: co-occurrence priors, probability heat maps,
    viewpoints and segments scored by eq. (1)-(10) of Hernandez et al., IROS 2020.

    \b
    Quick start on the bundled example house:
      objsearch search examples/small_house/world.yaml --target cup -o out/ --overwrite
    \b
    A pipeline, one step per command:
      objsearch probmap examples/small_house/world.yaml --target cup -o cup.yaml
      objsearch viewpoints generate cup.yaml --seed 1 \\
        | objsearch viewpoints score cup.yaml - \\
        | objsearch viewpoints select - --from -1.9,-0.8 \\
        | objsearch goals - --format yaml

    Exit codes: 0 done, 1 bad input or failed run, 2 usage error, 70 internal error, 130
    interrupted (docs/cli.md). Shell completion: eval "$(_OBJSEARCH_COMPLETE=bash_source objsearch)".
    """
    import logging
    import sys

    ctx.ensure_object(dict)
    ctx.obj.update(quiet=quiet, verbose=verbose, debug=debug)
    # stderr only: stdout carries data
    logging.basicConfig(level=logging.ERROR if quiet else logging.DEBUG if verbose else logging.WARNING,
                        format="objsearch: %(message)s", stream=sys.stderr)


from .map_cmd import map_group  # noqa: E402
from .world_cmd import world_group  # noqa: E402
from .priors_cmd import priors_group  # noqa: E402
from .probmap_cmd import probmap_group  # noqa: E402
from .plot_cmd import plot  # noqa: E402
from .viewpoints_cmd import viewpoints_group, goals  # noqa: E402
from .search_cmd import benchmark_cmd, search, simulate  # noqa: E402
from .tune_cmd import tune_beta  # noqa: E402
from .robot_cmd import serve_robot, sim_robot  # noqa: E402
from .detect_cmd import detect  # noqa: E402
from .profile_cmd import profile_group  # noqa: E402
from .doctor_cmd import doctor  # noqa: E402
from .memory_cmd import memory_group  # noqa: E402
from .vocabulary_cmd import vocabulary  # noqa: E402


cli.add_command(map_group)
cli.add_command(world_group)
from .world_init_cmd import edit as world_edit, init as world_init  # noqa: E402

world_group.add_command(world_init)
world_group.add_command(world_edit)
cli.add_command(priors_group)
cli.add_command(probmap_group)
cli.add_command(plot)
cli.add_command(viewpoints_group)
cli.add_command(goals)
cli.add_command(search)
cli.add_command(simulate)
cli.add_command(benchmark_cmd)
cli.add_command(tune_beta)
cli.add_command(sim_robot)
cli.add_command(serve_robot)
cli.add_command(detect)
cli.add_command(profile_group)
cli.add_command(doctor)
cli.add_command(memory_group)
cli.add_command(vocabulary)


if __name__ == "__main__":  # pragma: no cover
    cli()
