"""Eq. (1)-(2) on worlds small enough to compute by hand."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from objsearch.errors import InputError
from objsearch.priors import load_priors
from objsearch.probmap import room_mass, build_probmap, load_probmap, rank_rooms, save_probmap
from objsearch.world import load_world

from .conftest import box, write_ascii_map, write_priors, write_world


def hand_priors(tmp_path, alpha=1.0):
    # p(cup | kitchen) = (0 + 1) / (8 + 2) = 0.1; p(cup | bedroom) = (4 + 1) / (8 + 2) = 0.5
    # p(cup | dining table) = (5 + 1) / (8 + 2) = 0.6
    return load_priors(write_priors(
        tmp_path / "p.json",
        room_pairs={("cup", "bedroom"): 4}, room_givens={"kitchen": 8, "bedroom": 8},
        obj_pairs={("cup", "dining table"): 5, ("dining table", "cup"): 5}, obj_givens={"dining table": 8, "cup": 9},
        classes_room={"cup"}, classes_obj={"cup", "dining table"}, alpha=alpha))


def test_eq2_every_pixel_by_hand(six_room, tmp_path):
    world = load_world(six_room)
    pm, _ = build_probmap(world, hand_priors(tmp_path), "cup", sigma_m=0.0)
    # 36 room cells; 4 under the table with f = 0.5 -> 0.5 * 0.6 = 0.3, 32 others at 0.1; total 4.4
    expected = np.zeros((8, 8))
    expected[1:7, 1:7] = 0.1 / 4.4
    expected[4:6, 2:4] = 0.3 / 4.4  # table at x 2..4, y 2..4 -> image rows 4, 5 and columns 2, 3
    np.testing.assert_allclose(pm.values, expected, rtol=0, atol=1e-15)
    assert pm.room == "k"


def test_gaussian_keeps_mass_in_room(six_room, tmp_path):
    world = load_world(six_room)
    pm, _ = build_probmap(world, hand_priors(tmp_path), "cup", sigma_m=1.0)
    assert pm.values.sum() == pytest.approx(1.0, abs=1e-12)
    assert (pm.values[0, :] == 0).all() and (pm.values[:, 0] == 0).all()  # walls stay 0
    assert pm.values[1, 6] < pm.values[4, 2]
    # the background is not blurred: the objects' cells keep their share of the mass, 1.2 / 4.4
    assert pm.values[1:7, 1:7].sum() - 32 * 0.1 / 4.4 == pytest.approx(1.2 / 4.4, abs=1e-12)


def test_gaussian_spreads_each_object_and_leaves_the_background_flat(tmp_path):
    """A 9x9 room at 0.5 m per cell, one cell of dining table in the middle, sigma = 0.5 m = 1 cell.

    Before the blur: the table 0.6 / 8.6, each of the 80 other cells 0.1 / 8.6. The blur uses
    scipy's kernel w(k) = exp(-k^2 / 2) / sum_{j=-4..4} exp(-j^2 / 2) (truncated at 4 sigma, which
    is exactly the room), so nothing leaves the room and every cell gets
    background + 0.6 / 8.6 * w(dr) * w(dc); the table's own cell gets no background.
    """
    art = "\n".join(["#" * 11] + ["#" + "." * 9 + "#"] * 9 + ["#" * 11])
    m = write_ascii_map(tmp_path, art, resolution=0.5)
    w = write_world(tmp_path, m, rooms=[{"id": "k", "type": "kitchen", "polygon": box(0.5, 0.5, 5.0, 5.0)}],
                    objects=[{"id": "t", "class": "dining table", "confidence": 1.0,
                              "footprint": box(2.5, 2.5, 3.0, 3.0)}])
    pm, _ = build_probmap(load_world(w), hand_priors(tmp_path), "cup", sigma_m=0.5)
    k = np.arange(-4, 5)
    wk = np.exp(-k**2 / 2) / np.exp(-k**2 / 2).sum()
    expected = np.zeros((11, 11))
    expected[1:10, 1:10] = 0.1 / 8.6 + 0.6 / 8.6 * np.outer(wk, wk)
    expected[5, 5] = 0.6 / 8.6 * wk[4] ** 2
    np.testing.assert_allclose(pm.values, expected, rtol=1e-12, atol=0)
    # sigma in cells is sigma_m / resolution: the next cell holds exp(-1/2) of the centre's blur
    assert (pm.values[5, 6] - 0.1 / 8.6) / pm.values[5, 5] == pytest.approx(np.exp(-0.5), rel=1e-12)


def two_rooms(tmp_path, objects=()):
    art = """
        ###########
        #....#....#
        #....#....#
        #.........#
        #....#....#
        ###########
    """
    m = write_ascii_map(tmp_path, art, resolution=1.0)
    rooms = [{"id": "k", "type": "kitchen", "polygon": box(1, 1, 5, 5)}, {"id": "b", "type": "bedroom", "polygon": box(5, 1, 10, 5)}]
    return load_world(write_world(tmp_path, m, rooms, list(objects)))


def test_eq1_picks_the_room_a_hand_calculation_picks(tmp_path):
    world = two_rooms(tmp_path)
    ranked = rank_rooms(world, hand_priors(tmp_path), "cup")
    assert [r.room_id for r in ranked] == ["b", "k"]  # 0.5 > 0.1
    assert ranked[0].probability == pytest.approx(0.5)


def test_all_rooms_map_is_eq2_normalised_over_the_house(tmp_path):
    """Issue #29: a cell's value is the probability that the target is there. Without objects every
    cell of room r holds eq. (2)'s second line p(cup | r) (kitchen 0.1, bedroom 0.5), divided by
    the house's sum Z = 0.1 n_k + 0.5 n_b: a kitchen cell is worth a fifth of a bedroom cell
    whatever the rooms' sizes, and each room's share grows with its area."""
    world = two_rooms(tmp_path)
    pm, _ = build_probmap(world, hand_priors(tmp_path), "cup", all_rooms=True, sigma_m=0.0)
    n_k, n_b = int(world.searchable("k").sum()), int(world.searchable("b").sum())
    z = 0.1 * n_k + 0.5 * n_b
    np.testing.assert_allclose(pm.values[world.searchable("k")], 0.1 / z, rtol=1e-12)
    np.testing.assert_allclose(pm.values[world.searchable("b")], 0.5 / z, rtol=1e-12)
    assert pm.values.sum() == pytest.approx(1.0, abs=1e-12)


def test_mass_ranking_puts_the_room_with_the_table_first(tmp_path):
    """rank="mass": Σ of eq. (2)'s values over the room. p(cup | kitchen) = 0.1, p(cup | bedroom)
    = (2 + 1) / (8 + 2) = 0.3, p(cup | dining table) = 0.6. The kitchen's 16 cells, 12 under a
    4 x 3 table (f = 1), hold 12 x 0.6 + 4 x 0.1 = 7.6; the bare bedroom 0.3 per cell, 5.1 for its
    17 (the door's cell included): the kitchen is searched first, though eq. (1) alone ranks the
    bedroom first."""
    table = {"id": "t", "class": "dining table", "confidence": 1.0, "footprint": box(1, 1, 5, 4)}
    world = two_rooms(tmp_path, [table])
    pri = load_priors(write_priors(
        tmp_path / "p.json", room_pairs={("cup", "bedroom"): 2}, room_givens={"kitchen": 8, "bedroom": 8},
        obj_pairs={("cup", "dining table"): 5, ("dining table", "cup"): 5}, obj_givens={"dining table": 8, "cup": 9},
        classes_room={"cup"}, classes_obj={"cup", "dining table"}, alpha=1.0))
    assert [r.room_id for r in rank_rooms(world, pri, "cup")] == ["b", "k"]
    ranked = rank_rooms(world, pri, "cup", rank="mass", calibration="none")
    n_k, n_b = int(world.searchable("k").sum()), int(world.searchable("b").sum())
    mass_k = room_mass(world, pri, "cup", "k", 0.1, calibration="none")
    mass_b = room_mass(world, pri, "cup", "b", 0.3, calibration="none")
    assert n_k == 16 and mass_k == pytest.approx(12 * 0.6 + 4 * 0.1)
    assert n_b == 17 and mass_b == pytest.approx(0.3 * 17)
    assert [r.room_id for r in ranked] == ["k", "b"]
    assert ranked[0].mass == pytest.approx(mass_k / (mass_k + mass_b))
    assert rank_rooms(world, pri, "cup")[0].mass is None


@given(st.lists(st.tuples(st.integers(1, 8), st.integers(1, 3), st.floats(0.05, 1.0)), min_size=1, max_size=4), st.randoms())
@settings(max_examples=25, deadline=None)
def test_properties_non_negative_zero_outside_order_invariant(tmp_path_factory, objs, rnd):
    tmp = tmp_path_factory.mktemp("w")
    objects = [{"id": f"o{i}", "class": "dining table", "confidence": c, "footprint": box(x, y, x + 1, y + 1)}
               for i, (x, y, c) in enumerate(objs)]
    shuffled = objects[:]
    rnd.shuffle(shuffled)
    pri = hand_priors(tmp)
    a = build_probmap(two_rooms(tmp, objects), pri, "cup", room_id="b", sigma_m=0.5)[0].values
    b = build_probmap(two_rooms(tmp, shuffled), pri, "cup", room_id="b", sigma_m=0.5)[0].values
    assert (a >= 0).all() and a.sum() == pytest.approx(1.0)
    world = two_rooms(tmp, objects)
    assert (a[~world.searchable("b")] == 0).all()
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-15)


def test_save_load_exact(six_room, tmp_path):
    world = load_world(six_room)
    pm, _ = build_probmap(world, hand_priors(tmp_path), "cup", sigma_m=0.3)
    (tmp_path / "out").mkdir()  # outputs never create folders (issue #26)
    save_probmap(pm, tmp_path / "out" / "cup.yaml")
    back = load_probmap(tmp_path / "out" / "cup.yaml")
    assert (back.values == pm.values).all() and back.target == "cup" and back.room == "k"
    assert back.world_path == six_room.resolve()
    assert back.info == pm.info


def test_bad_input(six_room, tmp_path):
    world = load_world(six_room)
    pri = hand_priors(tmp_path)
    with pytest.raises(InputError, match="unknown target class 'cupp'.*nearest known: cup"):
        build_probmap(world, pri, "cupp")
    with pytest.raises(InputError, match="no room with id 'garage'"):
        build_probmap(world, pri, "cup", room_id="garage")


def test_priors_that_give_zero_fall_back_to_uniform(six_room, tmp_path):
    from objsearch.probmap import room_probability

    world = load_world(six_room)
    pri = hand_priors(tmp_path)
    world.objects.clear()
    world.__dict__.pop("object_footprints", None)
    world.__dict__.pop("object_mask", None)
    values, notices = room_probability(world, pri, "cup", "k", sigma_m=0.0, room_prior=0.0)
    assert any("0 everywhere" in n for n in notices)
    np.testing.assert_allclose(values[world.searchable("k")], 1 / 36)


def table_and_corner_room(tmp_path, corner_class):
    """A 6 x 3-cell kitchen at 1 m/cell: a dining table in cell (x 1..2, y 1..2) = image row 3, column 1,
    and an object of ``corner_class`` in cell (x 6..7, y 3..4) = image row 1, column 6."""
    art = "########\n#......#\n#......#\n#......#\n########"
    m = write_ascii_map(tmp_path, art, resolution=1.0)
    w = write_world(tmp_path, m, rooms=[{"id": "k", "type": "kitchen", "polygon": box(1, 1, 7, 4)}],
                    objects=[{"id": "t", "class": "dining table", "confidence": 1.0, "footprint": box(1, 1, 2, 2)},
                             {"id": "u", "class": corner_class, "confidence": 1.0, "footprint": box(6, 3, 7, 4)}])
    return load_world(w)


def test_background_scale_and_unknown_objects_by_hand(tmp_path):
    world = table_and_corner_room(tmp_path, "zorblax")
    pm, notices = build_probmap(world, hand_priors(tmp_path), "cup", sigma_m=0.0, background_scale=0.5)
    # 18 cells: the table cell 0.6, the unknown object and the 16 others the background 0.5 * 0.1 = 0.05
    total = 0.6 + 17 * 0.05
    assert pm.values[3, 1] == pytest.approx(0.6 / total)  # table at x 1..2, y 1..2 -> image row 3, column 1
    assert pm.values[1, 6] == pytest.approx(0.05 / total)  # the unknown "zorblax" gets the background
    assert pm.values[2, 3] == pytest.approx(0.05 / total)
    assert any("zorblax" in n for n in notices)


def test_support_calibration_by_hand_on_a_two_object_room(tmp_path):
    """Eq. (2) with ``calibration: support``: a table the support model knows, a tv only COCO knows."""
    from objsearch.priors import Priors, Source

    world = table_and_corner_room(tmp_path, "tv")
    rooms = Source("r", "object-room", "rooms", {"cup"}, {"kitchen": 8, "bedroom": 8}, {("cup", "kitchen"): 4})
    coco = Source("c", "object-object", "images", {"cup"}, {"dining table": 8, "tv": 10},
                  {("cup", "dining table"): 5, ("cup", "tv"): 2})
    support = Source("s", "object-support", "objects on receptacles", {"cup"}, {"dining table": 20, "desk": 10},
                     {("cup", "dining table"): 6, ("cup", "desk"): 2})
    pri = Priors([rooms, coco, support])
    # p(cup | kitchen) = 5/10, the average room 5/18: the room factor 1.8 multiplies every cell (cancels here).
    # support, K = 2 classes + the floor, 8 cups: p(on table | cup) = 7/11, p(on desk) = 3/11, p(floor) = 1/11.
    # COCO p(cup | dining table) = 6/10, p(cup | tv) = 3/12; k = (7/11) / (6/10) = 35/33 (the one shared class).
    assert pri.support("cup", "dining table").probability == pytest.approx(7 / 11)
    assert pri.support_floor("cup").probability == pytest.approx(1 / 11)
    assert pri.support_scale("cup") == pytest.approx(35 / 33)
    pm, _ = build_probmap(world, pri, "cup", sigma_m=0.0, calibration="support")
    # cells: table 7/11 = 84/132, tv 35/33 * 3/12 = 35/132, 16 floor cells 1/11 = 12/132 each; total 311/132
    assert pm.values[3, 1] == pytest.approx(84 / 311)
    assert pm.values[1, 6] == pytest.approx(35 / 311)
    assert pm.values[2, 3] == pytest.approx(12 / 311)
    assert pm.values.sum() == pytest.approx(1.0)
    # the paper's eq. (2) as written: table 0.6, tv 0.25, floor p(cup | kitchen) = 0.5: hardly hotter than the floor
    paper, _ = build_probmap(world, pri, "cup", sigma_m=0.0)
    assert paper.values[3, 1] / paper.values[2, 3] == pytest.approx(0.6 / 0.5)
    assert pm.values[3, 1] / pm.values[2, 3] == pytest.approx(7.0)


def test_support_calibration_needs_a_support_source(six_room, tmp_path):
    with pytest.raises(InputError, match="object-support"):
        build_probmap(load_world(six_room), hand_priors(tmp_path), "cup", calibration="support")


def test_ranking_text_gives_the_reason_for_the_order():
    from objsearch.probmap import RankedRoom, ranking_text

    by_mass = [RankedRoom("office", "office", 0.375, mass=0.41), RankedRoom("kitchen", "kitchen", 0.823, mass=0.3)]
    assert ranking_text("cup", by_mass) == ("rooms by their share of the mass for cup (p(cup | room) of eq. (1) "
                                            "beside): office 0.410 (p 0.375), kitchen 0.300 (p 0.823)")
    by_prior = [RankedRoom("kitchen", "kitchen", 0.823), RankedRoom("office", "office", 0.375)]
    assert ranking_text("cup", by_prior) == "p(cup | room) of eq. (1), highest first: kitchen 0.823, office 0.375"
