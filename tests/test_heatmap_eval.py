"""objsearch/heatmap_eval.py: heat-map quality per placement, on a two-room map worked out by hand."""

from __future__ import annotations

import numpy as np
import pytest

from objsearch.heatmap_eval import evaluate
from objsearch.mapio import world_to_cell
from objsearch.priors import load_priors
from objsearch.probmap import rank_rooms
from objsearch.simulation import Placement
from objsearch.world import load_world

from .conftest import box, write_ascii_map, write_priors, write_world


@pytest.fixture
def two_rooms(tmp_path):
    """Kitchen x in [0.1, 1.6], bedroom x in [1.7, 3.2] (a wall column between), y in [0.1, 1.6], 0.1 m
    cells, no objects: eq. (2) is flat, 1/225 on each of a room's 15 x 15 cells."""
    art = "\n".join(["#" * 33] + ["#" + "." * 15 + "#" + "." * 15 + "#"] * 15 + ["#" * 33])
    m = write_ascii_map(tmp_path, art, resolution=0.1)
    rooms = [{"id": "k", "type": "kitchen", "polygon": box(0.1, 0.1, 1.6, 1.6)},
             {"id": "b", "type": "bedroom", "polygon": box(1.7, 0.1, 3.2, 1.6)}]
    world = load_world(write_world(tmp_path, m, rooms))
    pri = load_priors(write_priors(tmp_path / "p.json", room_pairs={("cup", "kitchen"): 6, ("cup", "bedroom"): 2},
                                   room_givens={"kitchen": 10, "bedroom": 10}, obj_pairs={}, obj_givens={},
                                   classes_room={"cup"}, classes_obj={"cup"}))
    return world, pri


def test_two_rooms_by_hand(two_rooms):
    world, pri = two_rooms
    w = {r.room_id: r.probability for r in rank_rooms(world, pri, "cup")}
    share = {k: v / sum(w.values()) for k, v in w.items()}  # eq. (1)'s weights of the whole-house map
    assert share["k"] > share["b"] > 0
    info = world.map.info
    H, W = world.map.data.shape
    value = np.zeros((H, W))  # the house map by hand: share_j / 225 on room j's cells
    for rid in ("k", "b"):
        m = world.searchable(rid)
        assert m.sum() == 225
        value[m] = share[rid] / 225

    def near(x, y):
        r, c = (int(v) for v in world_to_cell(info, x, y))
        rr, cc = np.mgrid[0:H, 0:W]
        return (rr - r) ** 2 + (cc - c) ** 2 <= 25  # 0.5 m = 5 cells

    # the kitchen's centre, the bedroom's centre, a kitchen cell beside the wall (its disc reaches the bedroom)
    pls = [Placement("cup", 0.85, 0.85), Placement("cup", 2.45, 0.85), Placement("cup", 1.55, 0.85)]
    recs = evaluate(world, pri, pls)
    disc = 81  # cells with dr² + dc² <= 25
    k, b, edge = recs
    assert [r["room"] for r in recs] == ["k", "b", "k"]
    assert k["room_mass_0.5m"] == pytest.approx(disc / 225) and b["room_mass_0.5m"] == pytest.approx(disc / 225)
    assert k["house_mass_0.5m"] == pytest.approx(share["k"] * disc / 225)
    assert b["house_mass_0.5m"] == pytest.approx(share["b"] * disc / 225)
    # beside the wall the room's own map counts its own cells, the house's map the bedroom's too
    n = near(1.55, 0.85)
    kit, bed = world.searchable("k"), world.searchable("b")
    assert edge["room_mass_0.5m"] == pytest.approx((n & kit).sum() / 225)
    assert edge["house_mass_0.5m"] == pytest.approx(value[n].sum())
    assert (n & bed).sum() > 0
    # hotter: nothing in a flat room; in the house, the bedroom placement has every kitchen cell above it
    assert k["room_hotter"] == 0.0 == b["room_hotter"]
    assert k["house_hotter"] == 0.0 and b["house_hotter"] == pytest.approx(225 / 450)
    assert (k["room_rank"], b["room_rank"]) == (1, 2)


def test_first_room_ceiling_by_hand():
    """House A: cup in k, k, b (best room k: 2 of 3); laptop in b (1 of 1). House B: cup in k and b
    (1 of 2: a tie is still one placement). A placement in no room is one no ranking gets right.
    (2 + 1 + 1) / 7 placements = 4/7."""
    from objsearch.heatmap_eval import first_room_ceiling

    placed = [("A", "cup", "k"), ("A", "cup", "k"), ("A", "cup", "b"), ("A", "laptop", "b"),
              ("B", "cup", "k"), ("B", "cup", "b"), ("B", "cup", None)]
    assert first_room_ceiling(placed) == pytest.approx(4 / 7)
    # the same room names in another house are another pair: not pooled across houses
    assert first_room_ceiling([("A", "cup", "k"), ("B", "cup", "b")]) == 1.0
    assert np.isnan(first_room_ceiling([]))


def test_summary_reports_the_ceiling_beside_the_share(two_rooms, tmp_path):
    """Two cups in the kitchen, one in the bedroom of one house: the ranking puts the kitchen first
    (p 0.6 against 0.2), so 2 of 3 are right, and no ranking can do better than 2 of 3."""
    import yaml
    from click.testing import CliRunner

    from objsearch_cli.main import cli

    world, _ = two_rooms
    (tmp_path / "targets.yaml").write_text(yaml.safe_dump({"placements": [
        {"target": "cup", "x": 0.85, "y": 0.85}, {"target": "cup", "x": 0.55, "y": 0.55},
        {"target": "cup", "x": 2.45, "y": 0.85}]}))
    res = CliRunner().invoke(cli, ["-q", "probmap", "evaluate", str(tmp_path / "world.yaml"), "--priors",
                                   str(tmp_path / "p.json"), "--profile", "paper", "-o", str(tmp_path / "q.csv"),
                                   "--summary", str(tmp_path / "q.md")])
    assert res.exit_code == 0, res.output
    text = (tmp_path / "q.md").read_text()
    header = next(line for line in text.splitlines() if "first room right" in line)
    row = text.splitlines()[text.splitlines().index(header) + 2]
    cells = dict(zip([c.strip() for c in header.split("|")], [c.strip() for c in row.split("|")]))
    assert float(cells["first room right"]) == pytest.approx(2 / 3, abs=0.005)
    assert float(cells["first room, best any ranking"]) == pytest.approx(2 / 3, abs=0.005)
