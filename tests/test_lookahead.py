"""The lookahead planner: E[T] by hand, and the rate planner as its one-step case."""

from __future__ import annotations

import numpy as np
import pytest

from objsearch.lookahead import Look, expected_time, plan
from objsearch.errors import InputError
from objsearch.planners import LookaheadPlanner, make_planner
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
    seq, score, nodes, cut = plan(looks, mass, horizon=1, **kw)
    assert seq == [0] and score == pytest.approx(20.0) and nodes == 3 and cut is None
    # three steps. Costs: B->A 7 + 1, A->C 0.5 + 1, B->C 8.5, C->A 1.5. Going for the pair first:
    #   A, C:    E[T] = 7 + 0.7 * 1.5 = 8.05, P = 0.6              -> 13.417 (the best)
    #   B, A, C: E[T] = 2 + 0.9 * 8 + 0.6 * 1.5 = 10.1, P = 0.7   -> 14.429
    #   C, A:    E[T] = 7.5 + 0.7 * 1.5 = 8.55, P = 0.6           -> 14.25
    #   A, C, B: E[T] = 7 + 0.7 * 1.5 + 0.4 * 8.5 = 11.45, P = 0.7 -> 16.357
    seq, score, nodes, cut = plan(looks, mass, horizon=3, **kw)
    # nodes: 3 at depth 1, 3 x 2 at depth 2, 6 x 1 at depth 3 (beam 8 keeps every sequence)
    assert seq == [1, 2] and score == pytest.approx(8.05 / 0.6) and nodes == 15 and cut is None
    assert expected_time([0.3, 0.3 / 0.7], [7.0, 1.5]) == pytest.approx(8.05)
    # a detector that misses half the time: A, C 8.275 / 0.3 = 27.6 beats B, A, C 10.8 / 0.35 = 30.9 and B 2 / 0.05
    seq, *_ = plan(looks, mass, p_detect=0.5, speed_mps=1.0, turn_radps=1.0, look_s=1.0, total=1.0, horizon=3)
    assert seq[0] == 1


def test_overlapping_looks_do_not_count_the_same_mass_twice():
    # two looks of the same cell from one place: after a sure miss-free first look nothing is left to find
    same = [Look(0.0, 0.0, 0.0, np.array([0]), 0.0), Look(0.0, 0.0, 0.0, np.array([0]), 0.0)]
    seq, score, *_ = plan(same, np.array([0.5]), p_detect=1.0, speed_mps=1.0, turn_radps=1.0, look_s=1.0, total=1.0)
    assert seq == [0] and score == pytest.approx(1.0 / 0.5)


def test_node_budget_cuts_the_search_where_counted():
    looks, mass = three_looks()
    kw = dict(p_detect=1.0, speed_mps=1.0, turn_radps=1.0, look_s=1.0, total=1.0, horizon=3)
    # depth 2 is evaluated from the best beam state first: B (20), then A (23.3), then C (25).
    # 5 nodes = depth 1 (3) + B, A and B, C (E[T] 2 + 0.9 * 8 = 9.2 and 2 + 0.9 * 8.5 = 9.65, P 0.4: 23, 24.1);
    # neither beats B alone (20), so the cut plan is the rate selection's B
    seq, score, nodes, cut = plan(looks, mass, max_nodes=5, **kw)
    assert (seq, nodes, cut) == ([0], 5, "nodes") and score == pytest.approx(20.0)
    # 7 nodes reach A, C (8.05 / 0.6 = 13.4, the best of the whole search) after B's two and A, B
    seq, score, nodes, cut = plan(looks, mass, max_nodes=7, **kw)
    assert (seq, nodes, cut) == ([1, 2], 7, "nodes") and score == pytest.approx(8.05 / 0.6)
    # a budget below the shortlist still evaluates depth 1 whole: the rate selection is always there
    seq, score, nodes, cut = plan(looks, mass, max_nodes=1, **kw)
    assert (seq, nodes, cut) == ([0], 3, "nodes")
    # 15 nodes are the whole search: no cut
    assert plan(looks, mass, max_nodes=15, **kw)[2:] == (15, None)
    with pytest.raises(InputError, match="max_nodes"):
        plan(looks, mass, max_nodes=0, **kw)


def test_deadline_returns_the_best_so_far_and_says_so():
    looks, mass = three_looks()
    kw = dict(p_detect=1.0, speed_mps=1.0, turn_radps=1.0, look_s=1.0, total=1.0, horizon=3, max_nodes=None)
    ticks = iter(range(100))  # a clock that advances one second per reading: no real time is measured
    # deadline 3: the clock is read before each node beyond depth 1 and reads 0, 1, 2, 3: three nodes
    # of depth 2 (B, A; B, C; A, B) run, then the cut; A, B scores (7 + 0.7 * 8) / 0.4 = 31.5: B stays best
    seq, score, nodes, cut = plan(looks, mass, deadline=3, clock=lambda: next(ticks), **kw)
    assert (seq, nodes, cut) == ([0], 6, "deadline") and score == pytest.approx(20.0)
    ticks = iter(range(100))
    seq, _, nodes, cut = plan(looks, mass, deadline=5, clock=lambda: next(ticks), **kw)
    assert (seq, nodes, cut) == ([1, 2], 8, "deadline")  # five nodes of depth 2 ran, A, C the fourth
    # a deadline already past: depth 1 only, the rate selection's answer
    seq, _, nodes, cut = plan(looks, mass, deadline=-1.0, **kw)
    assert (seq, nodes, cut) == ([0], 3, "deadline")


def test_search_loop_counts_deadline_cuts(hall):
    world, pri, cfg = hall
    never = RobotModel(p_detect=0.0)
    # a deadline no decision can meet: every lookahead falls back to depth 1 (the rate selection's
    # look) and is counted; a generous one cuts nothing
    tight = SearchLoop(world, pri, "cup", cfg, make_planner("lookahead", {"plan_deadline_s": 1e-9}), rng=5, robot=never)
    rate = SearchLoop(world, pri, "cup", cfg, "rate", rng=5, robot=never)
    step, want = tight.plan(1.0, 1.5, 0.0), rate.plan(1.0, 1.5, 0.0)
    assert tight.plan_cuts == 1 and tight.planner.last_plan.cut == "deadline"
    assert (step.viewpoint.row, step.viewpoint.col, step.segments[0].q) == (want.viewpoint.row, want.viewpoint.col,
                                                                          want.segments[0].q)
    free = SearchLoop(world, pri, "cup", cfg, make_planner("lookahead", {"plan_deadline_s": 60.0}), rng=5, robot=never)
    free.plan(1.0, 1.5, 0.0)
    assert isinstance(free.planner, LookaheadPlanner) and free.planner.plan_nodes == 200
    assert free.plan_cuts == 0 and free.planner.last_plan.cut is None and free.planner.last_plan.nodes <= 200
    with pytest.raises(InputError, match="plan_nodes"):
        make_planner("lookahead", {"plan_nodes": 0})
    with pytest.raises(InputError, match="plan_deadline_s"):
        make_planner("lookahead", {"plan_deadline_s": 0.0})


@pytest.mark.parametrize("rooms", ["in_order", "joint"])
def test_one_step_horizon_is_the_rate_selection(hall, rooms):
    world, pri, cfg = hall
    never = RobotModel(p_detect=0.0)

    def looks(name, horizon=None):
        params = {"rooms": rooms, **({"horizon": horizon} if horizon is not None else {})}
        loop = SearchLoop(world, pri, "cup", cfg, make_planner(name, params), rng=5, robot=never)
        x, y, yaw, out = 1.0, 1.5, 0.0, []
        while (step := loop.plan(x, y, yaw)) is not None:
            seg = step.segments[0]
            out.append((step.room, step.viewpoint.row, step.viewpoint.col, seg.q))
            loop.looked(step, seg, False)
            x, y, yaw = step.viewpoint.x, step.viewpoint.y, seg.yaw
        return out

    rate = looks("rate")
    assert len(rate) > 3
    assert looks("lookahead", 1) == rate
    assert looks("lookahead", 3) != rate  # a longer horizon does plan differently here


# ---------------------------------------------------------------------------------------------
# A second implementation: every sequence enumerated, with unconditional find probabilities


def _brute_force(looks, mass, p_detect, speed, turn_radps, look_s, yaw, horizon, total):
    """min over every sequence of distinct looks (length 1..horizon) of E[T] / P, written from the
    unconditional chance f_k that look k is the first to find the target: f_k = p_d · u_k(S_k) / U_0,
    u_k the mass after the earlier looks missed (u <- (1 - p_d) u on each earlier look's cells),
    E[T] = Σ_k (1 - Σ_{j<k} f_j) · c_k, P = Σ_k f_k. Ties: the shorter, then the lower sequence."""
    import itertools
    import math

    def turn(a, b):
        if a is None:
            return 0.0
        d = (b - a) % (2 * math.pi)
        return min(d, 2 * math.pi - d) / turn_radps

    def cost(prev, lk):
        if prev is None:
            return lk.d0_m / speed + turn(yaw, lk.yaw) + look_s
        d = math.dist((prev.x, prev.y), (lk.x, lk.y))
        if prev.room != lk.room:
            d = max(d, abs(lk.d0_m - prev.d0_m))
        return d / speed + turn(prev.yaw, lk.yaw) + look_s

    best = None
    for n in range(1, horizon + 1):
        for seq in itertools.permutations(range(len(looks)), n):
            u = np.array(mass, dtype=float)
            found, t, prev = 0.0, 0.0, None
            ok = True
            for i in seq:
                f = p_detect * u[looks[i].cells].sum() / total
                if not f > 0:
                    ok = False
                    break
                t += (1.0 - found) * cost(prev, looks[i])
                found += f
                u[looks[i].cells] *= 1.0 - p_detect
                prev = looks[i]
            if not ok:
                continue
            key = (t / found, n, seq)
            if best is None or key[0] < best[0] * (1 - 1e-12) or (abs(key[0] - best[0]) <= 1e-12 * best[0] and key[1:] < best[1:]):
                best = key
    return best


@pytest.mark.parametrize("seed", range(6))
def test_plan_equals_every_sequence_enumerated(seed):
    # five looks over eight cells that overlap, two rooms, headings on both sides of ±π, a detector
    # that misses, and mass (0.25 of it) that no look sees: the exhaustive beam must find the same best
    rng = np.random.default_rng(seed)
    looks = []
    for k in range(5):
        cells = np.sort(rng.choice(8, size=int(rng.integers(1, 4)), replace=False))
        x, y = rng.uniform(-4, 4, 2)
        looks.append(Look(float(x), float(y), float(rng.choice([-3.0, 3.0, 0.5, -0.5])), cells,
                          float(np.hypot(x, y) * rng.uniform(1.0, 1.5)), "ab"[k % 2]))
    mass = rng.uniform(0.1, 1.0, 8)
    mass *= 0.75 / mass.sum()
    kw = dict(p_detect=0.7, speed_mps=0.5, turn_radps=0.8, look_s=2.0, yaw=2.9)
    want = _brute_force(looks, mass, 0.7, 0.5, 0.8, 2.0, 2.9, 3, 1.0)
    got = plan(looks, mass, horizon=3, beam=10_000, total=1.0, max_nodes=None, **kw)
    assert got.score == pytest.approx(want[0], rel=1e-9)
    assert tuple(got.sequence) == want[2]
    # the one-step plan is the best single look
    one = plan(looks, mass, horizon=1, total=1.0, **kw)
    assert one.score == pytest.approx(_brute_force(looks, mass, 0.7, 0.5, 0.8, 2.0, 2.9, 1, 1.0)[0], rel=1e-9)


def test_a_longer_sequence_that_only_ties_does_not_win():
    # A alone: c = 1 m / 1 m/s + 1 s = 2 s, P = 0.5 -> 4. A then B (1 m on, 1 s look): E[T] = 2 + 0.5 * 2 = 3,
    # P = 0.75 -> 4 exactly, a tie: the shorter sequence is kept. B alone: 3 / 0.25 = 12; B, A: 4.5 / 0.75 = 6
    a = Look(1.0, 0.0, 0.0, np.array([0]), 1.0)
    b = Look(2.0, 0.0, 0.0, np.array([1]), 2.0)
    got = plan([a, b], np.array([0.5, 0.25]), p_detect=1.0, speed_mps=1.0, turn_radps=1.0, look_s=1.0, horizon=2,
               total=1.0)
    assert got.sequence == [0] and got.score == 4.0


def test_unseen_mass_counts_as_not_found():
    # one look showing 0.2 of a total of 1 (0.8 unseen): P = 0.2, E[T] / P = 2 / 0.2 = 10; with the total left
    # out it would read 0.2 / 0.2 = 1 and the score 2
    lk = Look(1.0, 0.0, 0.0, np.array([0]), 1.0)
    got = plan([lk], np.array([0.2]), p_detect=1.0, speed_mps=1.0, turn_radps=1.0, look_s=1.0, total=1.0)
    assert got.score == pytest.approx(10.0)


def test_turning_cost_takes_the_short_way_round():
    # facing 3.0 rad, a look at -3.0 rad is 2π - 6 = 0.283 rad away, not 6 rad: c = 0 + 0.283 / 1 + 1
    lk = Look(0.0, 0.0, -3.0, np.array([0]), 0.0)
    got = plan([lk], np.array([1.0]), p_detect=1.0, speed_mps=1.0, turn_radps=1.0, look_s=1.0, yaw=3.0, total=1.0)
    assert got.score == pytest.approx(2 * np.pi - 6.0 + 1.0)
