"""``objsearch probmap``: eq. (1)-(2) for one or many targets."""

from __future__ import annotations

from pathlib import Path

import click

from .options import handle_errors, note, overwrite_opt, priors_opt, profile_range, refuse_outputs


@click.command("probmap")
@click.argument("world_yaml", type=click.Path(dir_okay=False))
@priors_opt
@click.option("--target", "targets", multiple=True, help="Target class (repeat, or comma-separated, or 'all').")
@click.option("--targets", "targets_list", default=None, help="Comma-separated targets, or 'all' (every class the priors know).")
@click.option("--room", default=None, help="Room id to search [default: r* of eq. (1)].")
@click.option("--all-rooms", is_flag=True, help="One map over the whole house, rooms weighted by p(target | room).")
@click.option("--sigma-m", type=float, default=0.3, show_default=True, callback=profile_range("search.sigma_m"),
              help="Gaussian spread around objects [m], in [0, 5].")
@click.option("--background-scale", type=float, default=1.0, show_default=True, callback=profile_range("search.background_scale"),
              help="lambda: eq. (2)'s room prior off objects times lambda (1 = the paper; the example profile uses 0.02).")
@click.option("--calibration", type=click.Choice(["none", "support"]), default="none", show_default=True,
              help="none: eq. (2) as written; support: its two lines on one scale by the support model (docs/method.md).")
@click.option("-o", "--output", required=True, type=click.Path(),
              help="Output YAML (one target) or folder (several: TARGET.yaml each).")
@overwrite_opt
@handle_errors
def probmap(world_yaml, priors, targets, targets_list, room, all_rooms, sigma_m, background_scale, calibration, output, overwrite):
    """Probability map p(target | cell): map-server-style YAML beside a float64 .npy.

    The ranked rooms of eq. (1) are printed on stderr and stored in the YAML.

    \b
    Examples:
      objsearch probmap examples/small_house/world.yaml --target cup -o cup.yaml
      objsearch probmap examples/small_house/world.yaml --targets all --all-rooms -o maps/
    """
    from objsearch.priors import load_priors
    from objsearch.probmap import build_probmap, save_probmap
    from objsearch.vocabulary import normalise
    from objsearch.world import load_world

    if room and all_rooms:
        raise click.UsageError("--room and --all-rooms exclude each other")
    names = [t for spec in list(targets) + ([targets_list] if targets_list else []) for t in spec.split(",") if t.strip()]
    if not names:
        raise click.UsageError("give --target NAME (or --targets a,b / all)")
    refuse_outputs([output], [world_yaml, priors], overwrite=True)
    p = load_priors(priors)
    world = load_world(world_yaml)
    if any(n.strip().lower() == "all" for n in names):
        names = sorted(p.targets("object-room") & p.targets("object-object"))
    names = [normalise(n) for n in names]
    for n in names:
        p.check_target(n)
    if room is not None:
        world.room(room)
    single = len(names) == 1 and str(output).endswith((".yaml", ".yml"))
    dests = [Path(output)] if single else [Path(output) / f"{t.replace(' ', '_')}.yaml" for t in names]
    if not single and Path(output).is_file():
        raise click.UsageError(f"{output}: is a file; several maps need a folder (or one --target and -o NAME.yaml)")
    refuse_outputs([d for dest in dests for d in (dest, dest.with_suffix(".npy"))],
                   [world_yaml, priors, world.map.yaml_path, world.map.image_path], overwrite)
    if not single:
        Path(output).mkdir(parents=True, exist_ok=True)
    for i, target in enumerate(names, 1):
        pm, notices = build_probmap(world, p, target, room_id=room, all_rooms=all_rooms, sigma_m=sigma_m,
                                    background_scale=background_scale, calibration=calibration)
        for n in dict.fromkeys(notices):
            note(f"note: {n}")
        if len(names) == 1:
            ranking = ", ".join(f"{r.room_id} {r.probability:.3f}" for r in pm.ranked_rooms)
            note(f"p({target} | room): {ranking}")
            note(f"room: {pm.room or 'all rooms'}")
        dest = dests[i - 1]
        save_probmap(pm, dest, overwrite=overwrite)
        note(f"[{i}/{len(names)}] wrote {dest}")
