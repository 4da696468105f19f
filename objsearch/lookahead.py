"""[beyond] A lookahead planner: the sequence of looks that minimises the expected time to find.

For a sequence of looks 1..H, look k costing c_k seconds of robot time (drive from the previous
look's pose, turn, run the detector) and finding the target with probability P_k given that the
looks before it did not::

    E[T] = Σ_k Π_{j<k} (1 − P_j) · c_k        (the expected time spent in the sequence)
    P    = 1 − Π_k (1 − P_k)                  (the chance the sequence finds the target)

A sequence that is cut off after H looks leaves 1 − P of the mass to find later. If the search
went on at the same pace, the time to find would be T = E[T] + (1 − P) · T, so T = E[T] / P: the
planner picks the sequence with the least E[T] / P (the most probability per expected second)
and carries out its first look only, re-planning after every look (receding horizon). With H = 1
this is P_1 / c_1, the rate selection's M / c up to the constant p_detect / (total mass): the
rate selection is the one-step case (tests/test_lookahead.py).

P_k comes from the map: with a detector that finds a visible target with probability p_d, a look
at cells S finds it with probability p_d · u(S) / U_0, u the unnormalised mass left after the
earlier looks of the sequence missed (u ← (1 − p_d) · u on their cells: Bayes' rule, so two
overlapping looks do not count the same mass twice) and U_0 the mass at the start.

The sequences are searched by beam search: a shortlist of the best single looks by rate, every
sequence of the beam extended by every shortlisted look not in it yet, the best ``beam`` kept by
E[T] / P at each depth. Costs between two looks use the straight line between their viewpoints,
or, for viewpoints in different rooms, at least the difference of their path lengths from the
robot (a lower bound that walls cannot shorten).

The search is anytime and its work is bounded: depth 1 (every shortlisted look alone, the rate
selection's answer) is always evaluated; deeper nodes are evaluated, best beam states first,
until ``max_nodes`` nodes (sequences scored, depth 1 included) have been evaluated or the clock
passes ``deadline``; the best sequence found so far is returned. The node budget is a count, so
the cut is the same on every machine; the deadline is a safety net for a machine too slow for
the budget, and :class:`Plan` says which of the two cut the search (a result cut by the deadline
depends on the machine's speed).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable, NamedTuple

import numpy as np

from .errors import InputError

DEFAULT_HORIZON = 3
DEFAULT_BEAM = 8
DEFAULT_SHORTLIST = 12
#: nodes a plan may evaluate: 12 + 8 × 11 + 8 × 10 = 180 is the whole search at the default
#: horizon, beam and shortlist, so the default budget changes nothing there and bounds larger ones
DEFAULT_MAX_NODES = 200


@dataclass(frozen=True)
class Look:
    """One candidate look: where the robot stands and faces, what it sees, and what reaching it costs."""

    x: float  # [m]
    y: float  # [m]
    yaw: float  # [rad]
    cells: np.ndarray  # indices into the planner's mass vector
    d0_m: float  # distance [m] from the robot's pose (path length where the caller has it)
    room: str = ""


def expected_time(p: list[float], c: list[float]) -> float:
    """E[T] = Σ_k Π_{j<k} (1 − P_j) · c_k for conditional find probabilities ``p`` and costs ``c``."""
    t, alive = 0.0, 1.0
    for pk, ck in zip(p, c):
        t += alive * ck
        alive *= 1.0 - pk
    return t


def _turn_s(a: float | None, b: float, turn_radps: float) -> float:
    if a is None:
        return 0.0
    return abs((b - a + math.pi) % (2 * math.pi) - math.pi) / turn_radps


def step_cost(prev: Look | None, look: Look, yaw: float | None, speed_mps: float, turn_radps: float, look_s: float) -> float:
    """c_k: drive from the previous look's viewpoint (the robot's pose for the first), turn, look."""
    if prev is None:
        d = look.d0_m
        turn = _turn_s(yaw, look.yaw, turn_radps)
    else:
        d = math.hypot(look.x - prev.x, look.y - prev.y)
        if prev.room != look.room:
            d = max(d, abs(look.d0_m - prev.d0_m))
        turn = _turn_s(prev.yaw, look.yaw, turn_radps)
    return d / speed_mps + turn + look_s


class Plan(NamedTuple):
    """What :func:`plan` found: the sequence (indices into the looks, first look first), its E[T] / P
    [s], how many nodes (scored sequences) it evaluated, and what cut the search short: None (the
    whole beam search ran), ``"nodes"`` (the node budget) or ``"deadline"`` (the clock)."""

    sequence: list
    score: float
    nodes: int
    cut: str | None


def plan(looks: list[Look], mass: np.ndarray, p_detect: float, speed_mps: float, turn_radps: float, look_s: float,
         yaw: float | None = None, horizon: int = DEFAULT_HORIZON, beam: int = DEFAULT_BEAM,
         total: float | None = None, max_nodes: int | None = DEFAULT_MAX_NODES, deadline: float | None = None,
         clock: Callable[[], float] = time.perf_counter) -> Plan:
    """The sequence with the least E[T] / P over at most ``horizon`` looks (a :class:`Plan`).

    ``mass`` is the map's mass on the cells the looks index; ``total`` is U_0, the mass of
    everything searched (default ``mass.sum()``; mass that no candidate sees still counts as not
    found). Ties keep the lower index (the caller's order). Beyond depth 1 at most ``max_nodes``
    nodes in all are evaluated (None: no budget), and none once ``clock()`` has passed
    ``deadline`` (the same clock's time [s]; None: no deadline).
    """
    if horizon < 1 or beam < 1:
        raise InputError(f"lookahead: horizon and beam must be >= 1, got {horizon}, {beam}")
    if max_nodes is not None and max_nodes < 1:
        raise InputError(f"lookahead: max_nodes must be >= 1, got {max_nodes}")
    if not 0 < p_detect <= 1:
        raise InputError(f"lookahead: p_detect must lie in (0, 1], got {p_detect}")
    if not looks:
        return Plan([], math.inf, 0, None)
    u0 = float(mass.sum() if total is None else total)
    if not u0 > 0:
        return Plan([0], math.inf, 0, None)
    # a state: (sequence, u after it, E[T] so far, probability not yet found)
    states = [((), mass.astype(np.float64), 0.0, 1.0)]
    best: tuple[float, tuple[int, ...]] = (math.inf, ())
    nodes, cut = 0, None
    for depth in range(horizon):
        grown = []
        for seq, u, t, alive in states:
            prev = looks[seq[-1]] if seq else None
            for i, lk in enumerate(looks):
                if i in seq:
                    continue
                if depth > 0:
                    # depth 1 always runs whole: it is the rate selection, the answer to fall back on
                    if max_nodes is not None and nodes >= max_nodes:
                        cut = "nodes"
                        break
                    if deadline is not None and clock() >= deadline:
                        cut = "deadline"
                        break
                nodes += 1
                seen = float(u[lk.cells].sum())
                if not seen > 0:
                    continue
                p_find = p_detect * seen / (alive * u0)  # conditional on the earlier looks having missed
                t2 = t + alive * step_cost(prev, lk, yaw, speed_mps, turn_radps, look_s)
                alive2 = alive * (1.0 - p_find)
                found = 1.0 - alive2
                score = t2 / found
                grown.append((score, seq + (i,), u, t2, alive2, lk.cells))
            if cut:
                break
        if grown:
            grown.sort(key=lambda g: (g[0], g[1]))
            if grown[0][0] < best[0]:  # a longer sequence wins only when strictly better
                best = (grown[0][0], grown[0][1])
        if cut or not grown:
            break
        states = []
        for score, seq, u, t2, alive2, cells in grown[:beam]:
            u2 = u.copy()
            u2[cells] *= 1.0 - p_detect
            states.append((seq, u2, t2, alive2))
    return Plan(list(best[1]), best[0], nodes, cut)
