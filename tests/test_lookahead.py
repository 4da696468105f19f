"""The lookahead planner (selection: ahead): E[T] by hand, and the rate selection as its one-step case."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from objsearch.lookahead import Look, expected_time, plan
from objsearch.search import RobotModel, SearchLoop

from .test_search import hall  # noqa: F401  (fixture)


def test_expected_time_by_hand():
    # E[T] = c1 + (1 - P1) c2 + (1 - P1)(1 - P2) c3 = 11 + 0.5 * 2 + 0.5 * 0.4 * 3 = 12.6
    assert expected_time([0.5, 0.6, 1.0], [11.0, 2.0, 3.0]) == pytest.approx(12.6)
    assert expected_time([], []) == 0.0


def three_looks():
    """Robot at x = 0 facing nowhere (no turn cost), 1 m/s, 1 s per look, a detector that never misses.
    B at x = -1 shows mass 0.1; A at x = 6 and C at x = 6.5 show 0.3 each; 0.3 is seen by none."""
    b = Look(-1.0, 0.0, 0.0, np.array([0]), 1.0)
    a = Look(6.0, 0.0, 0.0, np.array([1]), 6.0)
    c = Look(6.5, 0.0, 0.0, np.array([2]), 6.5)
    return [b, a, c], np.array([0.1, 0.3, 0.3])


def test_three_viewpoints_by_hand():
    looks, mass = three_looks()
    kw = dict(p_detect=1.0, speed_mps=1.0, turn_radps=1.0, look_s=1.0, total=1.0)
    # one step: E[T] / P = c / P: B 2 / 0.1 = 20, A 7 / 0.3 = 23.3, C 7.5 / 0.3 = 25 -> B (the rate selection's pick)
    seq, score = plan(looks, mass, horizon=1, **kw)
    assert seq == [0] and score == pytest.approx(20.0)
    # three steps. Costs: B->A 7 + 1, A->C 0.5 + 1, B->C 8.5, C->A 1.5. Going for the pair first:
    #   A, C:    E[T] = 7 + 0.7 * 1.5 = 8.05, P = 0.6              -> 13.417 (the best)
    #   B, A, C: E[T] = 2 + 0.9 * 8 + 0.6 * 1.5 = 10.1, P = 0.7   -> 14.429
    #   C, A:    E[T] = 7.5 + 0.7 * 1.5 = 8.55, P = 0.6           -> 14.25
    #   A, C, B: E[T] = 7 + 0.7 * 1.5 + 0.4 * 8.5 = 11.45, P = 0.7 -> 16.357
    seq, score = plan(looks, mass, horizon=3, **kw)
    assert seq == [1, 2] and score == pytest.approx(8.05 / 0.6)
    assert expected_time([0.3, 0.3 / 0.7], [7.0, 1.5]) == pytest.approx(8.05)
    # a detector that misses half the time: A, C 8.275 / 0.3 = 27.6 beats B, A, C 10.8 / 0.35 = 30.9 and B 2 / 0.05
    seq, _ = plan(looks, mass, p_detect=0.5, speed_mps=1.0, turn_radps=1.0, look_s=1.0, total=1.0, horizon=3)
    assert seq[0] == 1


def test_overlapping_looks_do_not_count_the_same_mass_twice():
    # two looks of the same cell from one place: after a sure miss-free first look nothing is left to find
    same = [Look(0.0, 0.0, 0.0, np.array([0]), 0.0), Look(0.0, 0.0, 0.0, np.array([0]), 0.0)]
    seq, score = plan(same, np.array([0.5]), p_detect=1.0, speed_mps=1.0, turn_radps=1.0, look_s=1.0, total=1.0)
    assert seq == [0] and score == pytest.approx(1.0 / 0.5)


@pytest.mark.parametrize("rooms", ["in_order", "joint"])
def test_one_step_horizon_is_the_rate_selection(hall, rooms):
    world, pri, cfg = hall
    never = RobotModel(p_detect=0.0)

    def looks(selection, horizon):
        c = replace(cfg, selection=selection, horizon=horizon, rooms=rooms)
        loop = SearchLoop(world, pri, "cup", c, rng=5, robot=never)
        x, y, yaw, out = 1.0, 1.5, 0.0, []
        while (step := loop.plan(x, y, yaw)) is not None:
            seg = step.segments[0]
            out.append((step.room, step.viewpoint.row, step.viewpoint.col, seg.q))
            loop.looked(step, seg, False)
            x, y, yaw = step.viewpoint.x, step.viewpoint.y, seg.yaw
        return out

    rate = looks("rate", 1)
    assert len(rate) > 3
    assert looks("ahead", 1) == rate
    assert looks("ahead", 3) != rate  # a longer horizon does plan differently here
