"""Coverage, line of sight, map yaw, eq. (9)'s threshold, reachability and path lengths, each on a
grid small enough to work out by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from objsearch.paths import geodesic_distance
from objsearch.utility import best_segments, select
from objsearch.viewpoints import SearchSpace, Segment, Viewpoint, coverage_fraction, generate, score
from objsearch.visibility import SensorModel, reference_line_of_sight, stencil, visible_mask

from .test_viewpoints import open_space


def test_generation_counts_the_union_of_what_viewpoints_cover():
    """C(r) of eq. (4) counts a cell once however many viewpoints cover it: recount the union."""
    space = open_space(n=9, sensor=SensorModel(1.5, 2.5, 90, 4))
    gen = generate(space, rho=0.99, rng=3)
    assert len(gen.viewpoints) >= 2
    union = set()
    for v in gen.viewpoints:
        for r in range(9):
            for c in range(9):
                if 1.5 <= math.hypot(r - v.row, c - v.col) <= 2.5:  # 1 m cells
                    union.add((r, c))
    assert sum(v.cells for v in gen.viewpoints) > len(union)  # overlaps do occur
    assert gen.coverage == pytest.approx(len(union) / 81, abs=1e-12)
    assert len(gen.covered) == len(union)


def test_coverage_is_over_every_room_cell_objects_included():
    """|R(r)| counts the cells under objects (searchable, not standable): 81, not 81 - 9."""
    space = open_space(n=9, sensor=SensorModel(1.5, 2.5, 90, 4))
    standable = space.standable.copy()
    standable[3:6, 3:6] = False  # a 3x3 table: searchable, the robot cannot stand there
    room = SearchSpace(space.prob, space.searchable, standable, space.opaque, space.info, space.sensor)
    assert coverage_fraction(room, np.arange(27)) == pytest.approx(27 / 81)


def test_line_of_sight_rounds_half_away_from_zero():
    """From (5, 5) to (6, 7): offset (1, 2), parent (0.5, 1) -> (1, 1) rounding half away from zero
    (banker's rounding would give (0, 1)). So a pillar at (6, 6) hides it and one at (5, 6) does not."""
    opaque = np.zeros((11, 11), bool)
    opaque[6, 6] = True
    assert not reference_line_of_sight(opaque, 5, 5, 6, 7)
    other = np.zeros((11, 11), bool)
    other[5, 6] = True
    assert reference_line_of_sight(other, 5, 5, 6, 7)
    # the stencil code agrees
    for pillar, seen in ((opaque, False), (other, True)):
        space = open_space(n=11, opaque=pillar, sensor=SensorModel(0.5, 4.5, 360, 1, occlusion=True))
        st = space.stencil
        k = next(i for i, (a, b) in enumerate(zip(st.dr, st.dc)) if (a, b) == (1, 2))
        assert visible_mask(space.scene, st, np.array([space.scene.flat(5, 5)]))[0, k] == seen


def test_segments_follow_the_map_yaw():
    """With the map's origin yaw at +90°, image +col points along the map frame's +y: the cell three
    columns right of the viewpoint lies in segment q = 2 (facing 90°) only."""
    sensor = SensorModel(0.5, 2.0, 58.0, 8)
    for yaw, q in ((0.0, 0), (math.pi / 2, 2), (-math.pi / 2, 6)):
        st = stencil(0.5, sensor, yaw)
        k = next(i for i, a in enumerate(st.annulus) if (st.dr[a], st.dc[a]) == (0, 3))
        assert st.sectors[k].tolist() == [1.0 if j == q else 0.0 for j in range(8)]


def test_segment_probabilities_by_hand_on_a_map_with_a_hot_spot():
    """The 9x9 room of test_empty_square_room_by_hand with 0.5 on cell (4, 6), two east of the
    viewpoint, and 0.5 / 80 elsewhere: segment 0 (east) holds (4, 6), (3, 6), (5, 6)."""
    prob = np.full((9, 9), 0.5 / 80)
    prob[4, 6] = 0.5
    space = open_space(prob=prob)
    (v,) = score(space, [Viewpoint(0, 4.5, 4.5, 4, 4)])
    low = 0.5 / 80
    assert v.segments[0].p == pytest.approx((0.5 + 2 * low) / 3)
    for q in (1, 2, 3):
        assert v.segments[q].p == pytest.approx(low)
    assert v.p == pytest.approx((0.5 + 11 * low) / 12)


def _vp(ps):
    return Viewpoint(0, 0.0, 0.0, 0, 0, 10, 0.1, tuple(Segment(q, 0.0, p, 5) for q, p in enumerate(ps)))


def test_relative_threshold_keeps_segments_within_sigma_of_the_best():
    v = _vp([0.5, 0.45, 0.449, 0.3, 0.0, 0.25, 0.46, 0.1])
    # sigma 0.9: threshold 0.45, inclusive; 0.449 is below it
    assert [s.q for s in best_segments(v, 0.9)] == [0, 6, 1]
    assert [s.q for s in best_segments(v, 0.5)] == [0, 6, 1, 2, 3, 5]
    assert [s.q for s in best_segments(v, 0.9, "absolute")] == []
    assert [s.q for s in best_segments(v, 0.3, "absolute")] == [0, 6, 1, 2]  # 0.3 itself is not > 0.3


def test_select_with_every_viewpoint_unreachable_picks_nothing():
    vps = [_vp([0.5] * 8), Viewpoint(1, 1.0, 0.0, 0, 1, 10, 0.2, _vp([0.4] * 8).segments)]
    sel = select(vps, np.array([np.inf, np.inf]))
    assert sel.best is None and sel.best_segments == ()
    assert [u for _, _, u in sel.ranking] == [-np.inf, -np.inf]
    sel = select(vps, np.array([np.inf, 2.0]))
    assert sel.best.id == 1 and sel.ranking[0][2] == pytest.approx(0.2 * (1 + 1 / 2.0))


def test_geodesic_distance_by_hand():
    """8-connected, 0.5 m cells, diagonals 0.5 * sqrt(2); a wall at column 2 with a gap in row 0."""
    passable = np.ones((4, 5), bool)
    passable[1:, 2] = False
    d = geodesic_distance(passable, (3, 0), 0.5)
    s = 0.5 * math.sqrt(2)
    assert d[3, 0] == 0 and d[3, 1] == pytest.approx(0.5) and d[2, 1] == pytest.approx(s)
    # around the wall: (3,0) -> (2,1) -> (1,1) -> (0,2) -> (1,3) -> (2,4) -> (3,4)
    assert d[0, 2] == pytest.approx(2 * s + 0.5)
    assert d[3, 4] == pytest.approx(4 * s + 1.0)
    assert d[3, 3] == pytest.approx(3 * s + 1.5)  # (0,2) -> (1,3) -> (2,3) -> (3,3)
    assert np.isinf(d[2, 2])  # in the wall
    open_ = geodesic_distance(np.ones((3, 3), bool), (0, 0), 1.0)
    assert open_[2, 2] == pytest.approx(2 * math.sqrt(2)) and open_[2, 1] == pytest.approx(math.sqrt(2) + 1)


def test_segment_cells_are_the_sector_by_hand():
    """test_empty_square_room_by_hand's viewpoint: segment 0 (east, ±45°) holds the offsets (0, 2)
    and (∓1, 2); segment 1 (north) holds (-2, 0) and (-2, ±1)."""
    from objsearch.visibility import covered_cells, segment_cells

    space = open_space()
    origin = int(space.scene.flat(4, 4))

    def cells(idx):
        r, c = space.scene.unflat(idx)
        return sorted(zip((r - 4).tolist(), (c - 4).tolist()))

    assert cells(segment_cells(space.scene, space.stencil, origin, 0, False)) == [(-1, 2), (0, 2), (1, 2)]
    assert cells(segment_cells(space.scene, space.stencil, origin, 1, False)) == [(-2, -1), (-2, 0), (-2, 1)]
    assert len(covered_cells(space.scene, space.stencil, origin, False)) == 12


def test_segment_rates_by_hand():
    """rate = p * cells / (d / v + |psi_q - psi| / omega + t_look): v = 0.5 m/s, omega = 0.25 rad/s,
    t_look = 2 s, the robot facing psi = 0."""
    from objsearch.utility import segment_rates

    segs = (Segment(0, 0.0, 0.01, 10), Segment(1, math.pi / 2, 0.02, 4), Segment(2, math.pi, 0.0, 0),
            Segment(3, -math.pi / 2, 0.005, 8))
    vps = [Viewpoint(0, 1.0, 0.0, 0, 0, 22, 0.01, segs), Viewpoint(1, 0.0, 0.0, 0, 0, 22, 0.01, segs)]
    rate = segment_rates(vps, np.array([1.0, np.inf]), 0.5, 0.25, 2.0, yaw=0.0)
    turn = [0.0, (math.pi / 2) / 0.25, math.pi / 0.25, (math.pi / 2) / 0.25]
    mass = [0.1, 0.08, 0.0, 0.04]
    for q in range(4):
        want = mass[q] / (2.0 + turn[q] + 2.0) if mass[q] > 0 else -np.inf
        assert rate[0, q] == pytest.approx(want, rel=1e-12)
    assert (rate[1] == -np.inf).all()  # unreachable
    # without a heading there is no turning cost
    assert segment_rates(vps, np.array([1.0, 1.0]), 0.5, 0.25, 2.0)[0, 1] == pytest.approx(0.08 / 4.0)


def test_generation_goes_on_while_coverage_equals_rho():
    """Eq. (4)'s rule is C(r) > rho: one viewpoint at (4, 4) covers 12 of 81 cells, exactly rho = 12/81,
    so a second one is drawn."""
    space = open_space()
    gen = generate(space, rho=12 / 81, rng=0, first_cell=(4, 4))
    assert gen.viewpoints[0].cells == 12 and len(gen.viewpoints) >= 2 and gen.reached
    assert generate(space, rho=11 / 81, rng=0, first_cell=(4, 4)).viewpoints[0].cells == 12
    assert len(generate(space, rho=11 / 81, rng=0, first_cell=(4, 4)).viewpoints) == 1
