"""A loop that does not give up (stop: budget, max_time_s) and d_min kept for every cell a look claims."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from objsearch.errors import InputError
from objsearch.search import RobotModel, SearchConfig, SearchLoop
from objsearch.simulation import Placement, run_episode
from objsearch.visibility import segment_cells

from .test_search import hall  # noqa: F401  (fixture)

NEVER = RobotModel(p_detect=0.0)  # a detector that never fires: the search must run to its end


def test_paper_rule_ends_at_coverage_and_budget_goes_on_until_the_time_is_spent(hall):
    world, pri, cfg = hall
    pl = Placement("cup", 6.0, 1.5)
    paper = run_episode(world, pri, pl, cfg, seed=1, start=(1.0, 1.5, 0.0), robot=NEVER)
    assert not paper["found"] and paper["rooms_searched"] == 2
    budget_s = 3 * paper["time_s"]
    go_on = run_episode(world, pri, pl, replace(cfg, stop="budget", max_time_s=budget_s), seed=1, start=(1.0, 1.5, 0.0),
                        robot=NEVER)
    assert not go_on["found"] and go_on["passes"] >= 2
    # it went on past the covering pass and ended at the budget: the last look began before it ran out, and
    # one look (turn <= pi / 0.5 rad/s + 20 s) or one drive across the hall (< 8 m / 0.2 m/s) is all it can overrun
    assert go_on["segments"] > paper["segments"] and go_on["time_s"] > 2 * paper["time_s"]
    assert budget_s <= go_on["time_s"] < budget_s + math.pi / 0.5 + 20.0 + 8.0 / 0.2


def test_budget_finds_what_a_missed_look_hid_and_changes_nothing_before_coverage(hall):
    world, pri, cfg = hall
    pl = Placement("cup", 2.0, 1.5)  # in the first room searched
    weak = RobotModel(p_detect=0.3)
    found = {"covered": 0, "budget": 0}
    for seed in range(12):
        a = run_episode(world, pri, pl, cfg, seed=seed, start=(1.0, 1.5, 0.0), robot=weak)
        # 10 000 s: seed 2 misses 15 looks that see the target (0.7^15, about 0.5 %) before 5000 s and finds it at 5105 s
        b = run_episode(world, pri, pl, replace(cfg, stop="budget", max_time_s=10000.0), seed=seed, start=(1.0, 1.5, 0.0),
                        robot=weak)
        found["covered"] += a["found"]
        found["budget"] += b["found"]
        if a["found"]:  # the same draws until the paper's rule would have ended the search
            assert (b["distance_m"], b["segments"], b["passes"]) == (a["distance_m"], a["segments"], 1)
    assert found["budget"] == 12 and found["covered"] < 12


def test_a_budget_is_robot_time_and_ends_planning():
    cfg = SearchConfig(max_time_s=100.0)
    with pytest.raises(InputError, match="max_time_s"):
        SearchConfig(max_time_s=-1.0)
    with pytest.raises(InputError, match="stop"):
        SearchConfig(stop="never")
    assert cfg.stop == "covered"  # the paper's rule stays the default


def test_budget_reached_returns_no_step(hall):
    world, pri, cfg = hall
    loop = SearchLoop(world, pri, "cup", replace(cfg, max_time_s=50.0), rng=0)
    assert loop.plan(1.0, 1.5, 0.0, elapsed_s=49.9) is not None
    assert loop.plan(1.0, 1.5, 0.0, elapsed_s=50.0) is None


@pytest.mark.parametrize("planner", ["utility", "rate"])
def test_every_cell_a_look_claims_lies_between_d_min_and_d_max(hall, planner):
    """The cells a look marks explored (and halves) are the ones its camera sees: none nearer than d_min.
    Distances by hand from the cell indices (0.5 m cells), for every look of a whole never-firing search."""
    world, pri, cfg = hall
    loop = SearchLoop(world, pri, "cup", cfg, planner, rng=3)
    x, y, yaw, looks = 1.0, 1.5, 0.0, 0
    while (step := loop.plan(x, y, yaw)) is not None:
        sp = loop.space(step.room)
        v = step.viewpoint
        for seg in step.segments:
            cells = segment_cells(sp.scene, sp.stencil, int(sp.scene.flat(v.row, v.col)), seg.q, False)
            r, c = sp.scene.unflat(cells)
            d = 0.5 * np.hypot(np.asarray(r) - v.row, np.asarray(c) - v.col)
            assert len(d) and d.min() >= cfg.sensor.d_min_m - 1e-9 and d.max() <= cfg.sensor.d_max_m + 1e-9
            loop.looked(step, seg, False)
            looks += 1
            yaw = seg.yaw
        x, y = v.x, v.y
    assert looks > 3
