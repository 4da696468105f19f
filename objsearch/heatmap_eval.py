"""Heat-map quality per placement, without driving (``objsearch probmap evaluate``).

For a target placed at P in room r:

* ``room_mass_0.5m``: the share of room r's probability map (eq. 2, normalised over r) within
  0.5 m of P;
* ``house_mass_0.5m``: the same share of the whole-house map (a cell's value is the probability
  that the target is there, :func:`~objsearch.probmap.build_probmap`);
* ``room_hotter`` / ``house_hotter``: the share of the searchable area (room r's / the house's)
  whose probability is strictly higher than at P's cell: how much a search that looks at the
  hottest cells first must look at before it reaches the target (0 = first, 1 = last);
* ``room_rank``: r's place in the ranking of rooms (1 = searched first; eq. (1), or by mass with
  ``rank="mass"``).

:func:`first_room_ceiling` says how often *any* ranking of rooms could put the target's room first
on a set of placements: the bound that a "first room right" share is to be read against.

So priors can be compared in seconds: a better prior puts more mass near the targets and fewer
cells above them.
"""

from __future__ import annotations

import numpy as np

RADIUS_M = 0.5


def evaluate(world, priors, placements, sigma_m=0.3, background_scale=1.0, calibration="none",
             radius_m: float = RADIUS_M, rank: str = "prior") -> list[dict]:
    """One record per placement (see the module's docstring)."""
    from .mapio import in_bounds, world_to_cell
    from .probmap import build_probmap

    info = world.map.info
    H, W = world.map.data.shape
    rows, cols = np.mgrid[0:H, 0:W]
    out = []
    maps: dict = {}
    for pl in placements:
        room = world.room_at(pl.x, pl.y)
        r, c = (int(v) for v in world_to_cell(info, pl.x, pl.y))
        rec = {"target": pl.target, "x": pl.x, "y": pl.y, "room": room.id if room else None}
        if room is None or not in_bounds(info, r, c):
            out.append({**rec, "room_mass_0.5m": float("nan"), "house_mass_0.5m": float("nan"),
                        "room_hotter": float("nan"), "house_hotter": float("nan"), "room_rank": None})
            continue
        key = (pl.target, room.id)
        if key not in maps:
            pm_room, _ = build_probmap(world, priors, pl.target, room_id=room.id, sigma_m=sigma_m,
                                       background_scale=background_scale, calibration=calibration)
            if (pl.target, None) not in maps:
                maps[(pl.target, None)] = build_probmap(world, priors, pl.target, all_rooms=True, sigma_m=sigma_m,
                                                        background_scale=background_scale, calibration=calibration,
                                                        rank=rank)[0]
            maps[key] = pm_room
        pm_room, pm_house = maps[key], maps[(pl.target, None)]
        near = (rows - r) ** 2 + (cols - c) ** 2 <= (radius_m / info.resolution) ** 2
        room_mask = world.searchable(room.id)
        house_mask = world.searchable(None)
        rv, hv = pm_room.values, pm_house.values
        ranked = [x.room_id for x in pm_house.ranked_rooms]
        out.append({
            **rec,
            "room_mass_0.5m": _share(rv, near & room_mask),
            "house_mass_0.5m": _share(hv, near & house_mask),
            "room_hotter": float((rv[room_mask] > rv[r, c]).mean()),
            "house_hotter": float((hv[house_mask] > hv[r, c]).mean()),
            "room_rank": ranked.index(room.id) + 1,
        })
    return out


def first_room_ceiling(placed) -> float:
    """[beyond] The largest share of ``placed`` whose room a ranking of rooms can put first when the
    ranking depends on the house and the target alone, as eq. (1) and every room ranking here do:
    for each (house, target) the room that holds most of its placements, summed over the pairs,
    over the number of placements.

    ``placed``: ``(house, target, room)`` triples, one per placement (a ``None`` room counts as a
    placement no ranking gets right). A target placed three times in three rooms of a house caps
    that house's share for it at 1/3, however good the priors: a "first room right" share near the
    ceiling is as good as rankings get on those placements. NaN for no placements.
    """
    from collections import Counter

    by_pair: dict = {}
    n = 0
    for house, target, room in placed:
        n += 1
        if room is not None:
            by_pair.setdefault((house, target), Counter())[room] += 1
    if not n:
        return float("nan")
    return sum(c.most_common(1)[0][1] for c in by_pair.values()) / n


def _share(values, mask) -> float:
    total = float(values.sum())
    return float(values[mask].sum() / total) if total > 0 else float("nan")
