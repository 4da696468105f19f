"""``objsearch probmap``: eq. (1)-(2) for one or many targets."""

from __future__ import annotations

from pathlib import Path

import click

from .options import handle_errors, note, overwrite_opt, priors_opt, profile_of, profile_options, refuse_outputs


@click.command("probmap", context_settings={"help_option_names": ["-h", "--help"]})
@click.argument("world_yaml", type=click.Path(dir_okay=False))
@priors_opt
@click.option("--target", "targets", multiple=True, help="Target class (repeat, or comma-separated, or 'all').")
@click.option("--targets", "targets_list", default=None, help="Comma-separated targets, or 'all' (every class that both an object–room and an object–object "
                   "source know: eq. (1) and (2) both need it).")
@click.option("--room", default=None, help="Room id to search [default: r* of eq. (1)].")
@click.option("--all-rooms", is_flag=True, help="One map over the whole house, rooms weighted by p(target | room).")
@profile_options("eq. (2)'s belief.sigma_m, belief.background_scale and belief.calibration")
@click.option("-o", "--output", required=True, type=click.Path(),
              help="Output YAML (one target) or folder (several: TARGET.yaml each).")
@overwrite_opt
@handle_errors
def probmap(world_yaml, priors, targets, targets_list, room, all_rooms, output, overwrite, **kwargs):
    """Probability map p(target | cell): map-server-style YAML beside a float64 .npy.

    The map is the one `objsearch search` makes for the same inputs: the same profile (the shipped
    default: eq. (2) calibrated by the support model; `--profile paper`: eq. (2) as written). The
    ranked rooms of eq. (1) are printed on stderr and stored in the YAML. How good the maps are
    against known placements: `objsearch probmap evaluate` (its own --help).

    \b
    Examples:
      objsearch probmap examples/small_house/world.yaml --target cup -o cup.yaml
      objsearch probmap examples/small_house/world.yaml --target cup --profile paper -o cup_paper.yaml
      objsearch probmap examples/small_house/world.yaml --targets all --all-rooms -o maps/
    """
    from objsearch.priors import load_priors
    from objsearch.probmap import build_probmap, ranking_text, save_probmap
    from objsearch.vocabulary import normalise
    from objsearch.world import load_world

    if room and all_rooms:
        raise click.UsageError("--room and --all-rooms exclude each other")
    names = [t for spec in list(targets) + ([targets_list] if targets_list else []) for t in spec.split(",") if t.strip()]
    if not names:
        raise click.UsageError("give --target NAME (or --targets a,b / all)")
    profile_path = kwargs.get("profile")
    config = profile_of(kwargs).config
    refuse_outputs([output], [world_yaml, priors, profile_path], overwrite=True)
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
                   [world_yaml, priors, profile_path, world.map.yaml_path, world.map.image_path], overwrite,
                   folders=[] if single else [output])
    if not single:
        Path(output).mkdir(exist_ok=True)
    for i, target in enumerate(names, 1):
        pm, notices = build_probmap(world, p, target, room_id=room, all_rooms=all_rooms, sigma_m=config.sigma_m,
                                    background_scale=config.background_scale, calibration=config.calibration,
                                    rank=config.room_rank)
        for n in dict.fromkeys(notices):
            note(f"note: {n}")
        if len(names) == 1:
            note(ranking_text(target, pm.ranked_rooms))
            note(f"room: {pm.room or 'all rooms'}")
        dest = dests[i - 1]
        save_probmap(pm, dest, overwrite=overwrite)
        note(f"[{i}/{len(names)}] wrote {dest}")


class _MapsOrEvaluate(click.Group):
    """``objsearch probmap WORLD ...`` makes maps, as it always has; ``objsearch probmap evaluate ...``
    scores them against placements. Anything that is not a subcommand's name goes to the map maker."""

    def resolve_command(self, ctx, args):
        if args and args[0] in self.commands:
            return super().resolve_command(ctx, args)
        return None, probmap, args


probmap_group = _MapsOrEvaluate("probmap", help=probmap.help, invoke_without_command=False, no_args_is_help=False,
                                context_settings={"ignore_unknown_options": True, "allow_extra_args": True,
                                                  "help_option_names": []})


@probmap_group.command("evaluate", context_settings={"help_option_names": ["-h", "--help"]})
@click.argument("worlds", nargs=-1, type=click.Path(dir_okay=False))
@click.option("--priors", "priors_files", multiple=True, type=click.Path(dir_okay=False),
              help="Priors file to evaluate; repeat to compare several [default: the shipped priors].")
@click.option("--placements", "placement_files", multiple=True, type=click.Path(dir_okay=False),
              help="Placements per world [default: targets.yaml beside each world].")
@click.option("--corpus", "corpus_path", type=click.Path(dir_okay=False), default=None,
              help="Evaluate a corpus manifest's --split instead of WORLDS.")
@click.option("--split", type=click.Choice(["test", "tune"]), default="test", show_default=True)
@click.option("--houses", type=click.IntRange(min=1), default=None, help="Only the first N generated houses of each group.")
@profile_options("eq. (2)'s belief.sigma_m, belief.background_scale and belief.calibration")
@click.option("-o", "--output", default="-", show_default=True, type=click.Path(dir_okay=False),
              help="CSV of one row per placement and priors file ('-': stdout).")
@click.option("--summary", "summary_path", type=click.Path(dir_okay=False), default=None,
              help="Also a Markdown table of the means per priors file (and per target).")
@overwrite_opt
@handle_errors
def evaluate(worlds, priors_files, placement_files, corpus_path, split, houses, output, summary_path, overwrite,
             **kwargs):
    """Heat-map quality per placement, without driving: the share of the room's and the house's
    probability within 0.5 m of the target, and the share of the area hotter than the target's cell.

    \b
    Columns: priors, world, target, x, y, room, room_mass_0.5m, house_mass_0.5m, room_hotter,
    house_hotter (0 = the target's cell is the hottest, 1 = the coldest), room_rank (eq. 1).
    --summary adds "first room right" (room_rank 1) and "first room, best any ranking": the most
    that a ranking of rooms by house and target could get right on these placements.

    \b
    The maps are those of `objsearch probmap` and `objsearch search` (the same --profile default).

    \b
    Example:
      objsearch probmap evaluate examples/small_house/world.yaml --priors priors/default.json -o quality.csv
      objsearch probmap evaluate --corpus corpora/default.yaml --houses 20 --summary quality.md
      objsearch probmap evaluate examples/small_house/world.yaml --profile paper -o quality_paper.csv
    """
    import sys

    import pandas as pd

    from objsearch.fileio import atomic_text
    from objsearch.heatmap_eval import evaluate as evaluate_maps
    from objsearch.heatmap_eval import first_room_ceiling
    from objsearch.priors import load_priors
    from objsearch.world import check_placements

    from .search_cmd import world_sources

    profile_path = kwargs.get("profile")
    config = profile_of(kwargs).config
    sigma_m, background_scale, calibration = config.sigma_m, config.background_scale, config.calibration
    refuse_outputs([None if output == "-" else output, summary_path],
                   list(priors_files) + list(worlds) + list(placement_files) + [profile_path, corpus_path]
                   + [Path(w).parent / "targets.yaml" for w in worlds], overwrite)
    sources, _ = world_sources(worlds, placement_files, corpus_path, split, houses)
    rows = []
    for pf in priors_files or [None]:
        p = load_priors(pf)
        for src in sources:
            world, pls = src.load()
            # every placement is scored or refused: a NaN, off-map, in-wall or unknown one is an error
            check_placements(world, pls, src.placements or src.key, set(p.targets("object-room")))
            for rec in evaluate_maps(world, p, pls, sigma_m, background_scale, calibration, rank=config.room_rank):
                rows.append({"priors": pf or "default", "world": src.key, **rec})
        note(f"{pf or 'default priors'}: {sum(r['priors'] == (pf or 'default') for r in rows)} placements")
    df = pd.DataFrame(rows)
    text = df.to_csv(index=False, float_format="%.4f")
    if output == "-":
        sys.stdout.write(text)
    else:
        with atomic_text(output, overwrite=overwrite) as fh:
            fh.write(text)
    if summary_path:
        from objsearch.benchmark import markdown_table

        cols = ["room_mass_0.5m", "house_mass_0.5m", "room_hotter", "house_hotter"]
        g = df.groupby("priors", sort=False)
        by_p = g[cols].mean()
        by_p.insert(0, "placements", g.size())
        by_p["first room right"] = g["room_rank"].apply(lambda s: float((s == 1).mean()))
        # what any ranking by house and target could reach on these placements (heatmap_eval)
        ceiling = {k: first_room_ceiling((w, t, r if isinstance(r, str) else None)
                                         for w, t, r in zip(d["world"], d["target"], d["room"]))
                   for k, d in g}
        by_p["first room, best any ranking"] = [ceiling[k] for k in by_p.index]
        g2 = df.groupby(["priors", "target"], sort=False)
        by_t = g2[cols].mean()
        by_t.insert(0, "placements", g2.size())
        with atomic_text(summary_path, overwrite=overwrite) as fh:
            fh.write("## Heat-map quality per priors file (means over placements)\n\n"
                     + markdown_table(by_p.reset_index()) + "\n\n### Per target\n\n"
                     + markdown_table(by_t.reset_index()) + "\n")
