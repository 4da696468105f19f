"""The simulator's truth, clock and metrics on a 12 x 4 cell room (0.5 m cells), by hand.

Cell (row, col) has its centre at x = (col + 0.5) / 2, y = (5.5 - row) / 2 [m]; the target sits
at (6.25, 1.25), cell (3, 12); the robot starts at (1.25, 1.25), cell (3, 2).
"""

from __future__ import annotations

import math
import pytest

from objsearch.planners import make_planner
from objsearch.priors import load_priors
from objsearch.search import RobotModel, SearchConfig, passable_grid
from objsearch.simulation import Placement, run_episode, shortest_success_path, target_visible
from objsearch.visibility import SensorModel, wrap_angle
from objsearch.world import load_world

from .conftest import box, write_ascii_map, write_priors, write_world

OPEN = """
    ##############
    #............#
    #............#
    #............#
    #............#
    ##############
"""


def _art(pillar_col=None):
    rows = OPEN.strip().splitlines()
    if pillar_col is not None:
        r = list(rows[3].strip())
        r[pillar_col] = "#"
        rows[3] = "".join(r)
    return "\n".join(x.strip() for x in rows)


def _world(tmp_path, pillar_col=None):
    m = write_ascii_map(tmp_path, _art(pillar_col), resolution=0.5)
    rooms = [{"id": "r", "type": "kitchen", "polygon": box(0.5, 0.5, 6.5, 2.5), "entrance": [1.25, 1.25]}]
    world = load_world(write_world(tmp_path, m, rooms))
    pri = load_priors(write_priors(tmp_path / "p.json", room_pairs={("cup", "kitchen"): 9}, room_givens={"kitchen": 10},
                                   obj_pairs={}, obj_givens={}, classes_room={"cup"}, classes_obj={"cup"}))
    return world, pri


TARGET = (6.25, 1.25)


def test_truth_range_and_field_of_view(tmp_path):
    world, _ = _world(tmp_path)
    sensor = SensorModel(0.6, 2.0, 58.0, 8)
    vis = lambda x, yaw: target_visible(world, sensor, x, 1.25, yaw, *TARGET, world.opaque)
    assert vis(4.25, 0.0)  # 2.0 m: d_max is inclusive
    assert not vis(3.75, 0.0)  # 2.5 m
    assert not vis(5.75, 0.0)  # 0.5 m < d_min
    # the target lies at bearing 0: inside half the 58-degree FOV, not beyond it
    assert vis(4.25, math.radians(28.9)) and vis(4.25, -math.radians(28.9))
    assert not vis(4.25, math.radians(29.1)) and not vis(4.25, math.radians(180))


def test_truth_walls_block_the_view(tmp_path):
    world, _ = _world(tmp_path, pillar_col=10)  # a pillar at (3, 10), between (3, 8) and the target
    sensor = SensorModel(0.6, 2.0, 58.0, 8)
    assert not target_visible(world, sensor, 4.25, 1.25, 0.0, *TARGET, world.opaque)
    # from (1, 9), offset (2, 3): the parent chain (1, 2) -> (1, 1) -> (0, 0) passes (2, 11), (2, 10)
    yaw = math.atan2(1.25 - 2.25, 6.25 - 4.75)
    assert target_visible(world, sensor, 4.75, 2.25, yaw, *TARGET, world.opaque)


def test_shortest_success_path_needs_line_of_sight(tmp_path):
    """d_max 1 m: the poses 1.2-2 cells from (3, 12) are (3, 10), (2, 11), (4, 11), (1, 12). A pillar
    at (3, 11) hides the target from (3, 10), the nearest; next is (2, 11): 8 straight steps and a
    diagonal from (3, 2), 8 * 0.5 + 0.5 * sqrt(2) = 4.7071 m. Without the pillar: (3, 10), 4.0 m."""
    sensor = SensorModel(0.6, 1.0, 58.0, 8)
    for pillar, ell in ((11, 4.0 + 0.5 * math.sqrt(2)), (None, 4.0)):
        (tmp_path / str(pillar)).mkdir()
        world, _ = _world(tmp_path / str(pillar), pillar)
        passable = passable_grid(world, 0.1)
        got = shortest_success_path(world, sensor, passable, (3, 2), *TARGET, world.opaque)
        assert got == pytest.approx(ell, abs=1e-9)


@pytest.fixture
def room(tmp_path):
    world, pri = _world(tmp_path, pillar_col=11)
    return world, pri, SearchConfig(sensor=SensorModel(0.6, 1.0, 58.0, 8), robot_radius_m=0.1, rho=0.85)


def test_spl_is_the_shortest_path_over_the_path_driven(tmp_path):
    """Open room, d_max 2 m: the nearest pose that sees the target is (3, 8), 6 steps = 3.0 m away."""
    world, pri = _world(tmp_path)
    cfg = SearchConfig(sensor=SensorModel(0.6, 2.0, 58.0, 8), robot_radius_m=0.1, rho=0.85)
    rec = run_episode(world, pri, Placement("cup", *TARGET), cfg, seed=0, start=(1.25, 1.25, 0.0),
                      robot=RobotModel(p_detect=1.0))
    assert rec["success"] and rec["shortest_m"] == 3.0
    assert rec["distance_m"] > 3.0
    assert rec["spl"] == pytest.approx(3.0 / rec["distance_m"], abs=1e-4)
    # seen from the start pose itself, and looked at from there (paper+here): nothing driven, SPL 1
    near = run_episode(world, pri, Placement("cup", *TARGET), cfg, make_planner("utility", {"look_from_here": True}),
                       seed=0, start=(4.25, 1.25, 0.0), robot=RobotModel(p_detect=1.0))
    assert near["success"] and near["shortest_m"] == 0.0 and near["distance_m"] == 0.0 and near["spl"] == 1.0


def test_detector_probabilities_decide_the_outcome(tmp_path):
    """The open room, d_max 2 m: the search sees the target (found with p_detect 1); with
    p_detect 0 the same search never reports it, and with p_false 1 its first look does."""
    world, pri = _world(tmp_path)
    cfg = SearchConfig(sensor=SensorModel(0.6, 2.0, 58.0, 8), robot_radius_m=0.1, rho=0.85)
    episode = lambda **kw: run_episode(world, pri, Placement("cup", *TARGET), cfg, seed=0, start=(1.25, 1.25, 0.0),
                                       robot=RobotModel(**kw))
    assert episode(p_detect=1.0)["success"]
    never = episode(p_detect=0.0)
    assert not never["found"] and not never["success"] and never["spl"] == 0.0 and never["coverage"] > 0.85
    false = episode(p_detect=0.0, p_false=1.0)
    # the first look "detects": found, but a false positive is no success
    assert false["found"] and not false["success"] and false["segments"] == 1 and false["spl"] == 0.0


def test_clock_is_driving_plus_turning_plus_looking(room):
    world, pri, cfg = room
    trace = []
    robot = RobotModel(speed_mps=0.25, turn_radps=0.5, detect_s=3.0, p_detect=0.0)
    rec = run_episode(world, pri, Placement("cup", *TARGET), cfg, seed=1, start=(1.25, 1.25, 0.0), robot=robot,
                      trace=trace)
    yaws = [0.0] + [t["yaw"] for t in trace]
    turning = sum(abs(float(wrap_angle(b - a))) for a, b in zip(yaws, yaws[1:]))
    assert turning > 1.0  # the search turns
    expected = rec["distance_m"] / 0.25 + turning / 0.5 + 3.0 * len(trace)
    assert rec["time_s"] == pytest.approx(expected, abs=2e-3)
    assert rec["segments"] == len(trace)


def test_sample_placements_weigh_supports_by_the_share_of_their_load(tmp_path):
    """A shelf holds cups 1 time in 10 (9 books), a table always cups: P(cup | on c) = 0.1 and 1.0, so
    1 / 1.1 of the cups go on the table (by raw counts, 1 and 2, it would be 2 / 3)."""
    from objsearch.simulation import sample_placements

    from .conftest import box, write_ascii_map, write_world

    art = "\n".join(["#" * 42] + ["#" + "." * 40 + "#"] * 20 + ["#" * 42])
    m = write_ascii_map(tmp_path, art, resolution=0.1)
    w = load_world(write_world(tmp_path, m, [{"id": "r", "type": "kitchen", "polygon": box(0.1, 0.1, 4.1, 2.1)}],
                               objects=[{"id": "s", "class": "shelf", "confidence": 1.0, "footprint": box(0.5, 0.5, 1.0, 1.0)},
                                        {"id": "t", "class": "dining table", "confidence": 1.0,
                                         "footprint": box(2.5, 0.5, 3.5, 1.5)}]))
    rec = {"shelf": {"cup": 1.0, "book": 9.0}, "dining table": {"cup": 2.0}}
    pls = sample_placements(w, rec, "cup", 3000, rng=0)
    on_table = sum(p.support == "t" for p in pls) / len(pls)
    assert on_table == pytest.approx(1 / 1.1, abs=0.02)
    for p in pls:  # each on a cell of its support's footprint
        assert (0.5 <= p.x <= 1.0 and 0.5 <= p.y <= 1.0) if p.support == "s" else (2.5 <= p.x <= 3.5 and 0.5 <= p.y <= 1.5)
