"""One search decision (generate → score → select, eq. 3–9) and the search loop (eq. 10, §5)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .errors import InputError
from .mapio import in_bounds, world_to_cell
from .utility import DEFAULT_BETA, DEFAULT_SIGMA, Selection, euclidean_distances, geodesic_distance, path_distances, select
from .viewpoints import DEFAULT_COVERAGE, Generation, SearchSpace, generate, score

DISTANCES = ("euclidean", "path")


@dataclass(frozen=True)
class Decision:
    generation: Generation
    scored: list
    selection: Selection


def passable_grid(world, robot_radius_m: float) -> np.ndarray:
    """Cells the robot's centre can occupy anywhere on the map (free, off objects, radius kept)."""
    from .viewpoints import standable_cells

    free = world.map.free & ~world.object_mask
    return standable_cells(free, np.ones_like(free), world.map.info.resolution, robot_radius_m)


def distances_from(world, viewpoints, x: float, y: float, mode: str, robot_radius_m: float) -> np.ndarray:
    """d(V) of eq. (7): straight line, or the shortest path on the grid with the robot's radius."""
    if mode not in DISTANCES:
        raise InputError(f"distance: expected one of {', '.join(DISTANCES)}, got {mode!r}")
    info = world.map.info
    r, c = world_to_cell(info, x, y)
    if not in_bounds(info, r, c):
        x0, y0, x1, y1 = info.bounds
        raise InputError(f"--from ({x:g}, {y:g}) lies outside the map [{x0:g}, {x1:g}] x [{y0:g}, {y1:g}]")
    if mode == "euclidean":
        return euclidean_distances(viewpoints, x, y)
    field_m = geodesic_distance(passable_grid(world, robot_radius_m), (int(r), int(c)), info.resolution)
    return path_distances(viewpoints, field_m)


def decide(world, space: SearchSpace, start_xy, rho=DEFAULT_COVERAGE, beta=DEFAULT_BETA, sigma=DEFAULT_SIGMA,
           sigma_mode="relative", distance="euclidean", robot_radius_m=0.18, rng=None, already_covered=None) -> Decision:
    """Generate viewpoints over the room, score them and pick V* and θ* from ``start_xy``."""
    gen = generate(space, rho=rho, rng=rng, already_covered=already_covered)
    scored = score(space, gen.viewpoints)
    d = distances_from(world, scored, start_xy[0], start_xy[1], distance, robot_radius_m)
    sel = select(scored, d, beta=beta, sigma=sigma, sigma_mode=sigma_mode, d_floor_m=world.map.info.resolution)
    return Decision(gen, scored, sel)
