"""The house's memory (objsearch/memory.py, docs/memory.md): (M1)-(M3) by hand, forgetting, damaged
lines, two processes appending, and --memory absent or empty changing nothing."""

from __future__ import annotations

import json
import math
import multiprocessing

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from objsearch import memory
from objsearch.memory import Record
from objsearch.priors import load_priors
from objsearch.probmap import build_probmap
from objsearch.search import SearchConfig
from objsearch.world import load_world
from objsearch_cli.main import cli

from .conftest import box, write_ascii_map, write_priors, write_world


def rec(found=True, shares=None, looked=None, target="cup", house="h", search=None, time="2026-12-01T10:00:00Z"):
    at = {"x": 1.0, "y": 2.0, "yaw": 0.0, "room": "k", "support": next(iter(shares or {}), None)} if found else None
    return Record(house, target, time, search or f"s{id(object())}", found, at, dict(shares or {}), dict(looked or {}))


# -- (M1)-(M3) by hand ---------------------------------------------------------------------------


def test_posterior_two_supports_one_find_by_hand():
    # π = (0.25, 0.75), A = 1, one find on a (w = 1): p = ((0.25 + 1) / 2, 0.75 / 2)
    p = memory.posterior({"a": 0.25, "b": 0.75}, [rec(shares={"a": 1.0})], half_life=2.0, strength=1.0, habitual=False)
    assert p == pytest.approx({"a": 0.625, "b": 0.375}, abs=1e-15)
    # A = 3: ((0.75 + 1) / 4, 2.25 / 4)
    p = memory.posterior({"a": 0.25, "b": 0.75}, [rec(shares={"a": 1.0})], half_life=2.0, strength=3.0, habitual=False)
    assert p == pytest.approx({"a": 0.4375, "b": 0.5625}, abs=1e-15)


def test_forgetting_halves_a_find_after_one_half_life():
    assert memory.weights([rec()] * 3, half_life=1.0) == [0.25, 0.5, 1.0]
    assert memory.weights([rec()] * 3, half_life=2.0) == pytest.approx([0.5, 2 ** -0.5, 1.0], abs=1e-15)
    # a find on a, then h = 2 searches that found on b: the find on a weighs 1/2 of a fresh one
    recs = [rec(shares={"a": 1.0}), rec(shares={"b": 1.0}), rec(shares={"b": 1.0})]
    p = memory.posterior({"a": 0.5, "b": 0.5}, recs, half_life=2.0, strength=1.0, habitual=False)
    na, nb = 0.5, 2 ** -0.5 + 1.0
    assert p["a"] == pytest.approx((0.5 + na) / (1 + na + nb), abs=1e-15)


def test_a_search_in_vain_multiplies_by_what_eq10_left():
    # looked at a in vain, eq. (10) left μ = 0.5 of its mass, w = 1: p_a ∝ 0.5 · 0.25, p_b ∝ 0.75
    p = memory.posterior({"a": 0.25, "b": 0.75}, [rec(found=False, looked={"a": 0.5})], half_life=2.0, strength=1.0, habitual=False)
    assert p["a"] == pytest.approx(1 / 7, abs=1e-15)
    # one half-life later it counts as μ^(1/2)
    recs = [rec(found=False, looked={"a": 0.5}), rec(found=False), rec(found=False)]
    p = memory.posterior({"a": 0.25, "b": 0.75}, recs, half_life=2.0, strength=1.0, habitual=False)
    assert p["a"] == pytest.approx(0.25 * 0.5 ** 0.5 / (0.25 * 0.5 ** 0.5 + 0.75), abs=1e-15)


def test_how_habitual_is_learned_from_consecutive_finds_by_hand():
    generic = {"a": 0.5, "b": 0.5}
    # no transition yet: s = 1/2
    assert memory.habit(generic, [rec(shares={"a": 1.0})]) == 0.5
    # a then a, w = 1: posterior ∝ (s · 1 + (1 − s) · 1/2) on the grid of 21 values: 17.675 / 31.5
    two = [rec(shares={"a": 1.0}), rec(shares={"a": 1.0})]
    s = memory.habit(generic, two, half_life=2.0)
    assert s == pytest.approx(17.675 / 31.5, abs=1e-12)
    # (M4): p_a = s · (0.5 + n_a) / (1 + n_a) + (1 − s) · 0.5, n_a = 2^(−1/2) + 1
    n = 2 ** -0.5 + 1
    p = memory.posterior(generic, two, half_life=2.0, strength=1.0, habitual=True)
    assert p["a"] == pytest.approx(s * (0.5 + n) / (1 + n) + (1 - s) * 0.5, abs=1e-12)
    # finds that never repeat: s drops, the generic priors come back
    moving = [rec(shares={"a": 1.0}), rec(shares={"b": 1.0})] * 4
    assert memory.habit(generic, moving, half_life=8.0) < 0.15
    p = memory.posterior(generic, moving, half_life=8.0, strength=1.0, habitual=True)
    assert abs(p["a"] - 0.5) < 0.05


def test_habit_without_habits_tends_to_zero_and_with_habits_to_its_bound_by_hand():
    """(M4) with its own half-life H: never forgetting (H = ∞), ŝ goes to 0 where finds never
    repeat, and to the grid's top value 1 where they always do; with H = h = 1 it stalls."""
    generic = {"a": 0.5, "b": 0.5}

    def moving(n):  # n transitions a → b → a …: L_stay = 0, L_fresh = 1/2, likelihood ∝ (1 − s)
        return [rec(shares={"ab"[i % 2]: 1.0}) for i in range(n + 1)]

    # n = 2, every transition weighs 1: ŝ = Σ s (1 − s)² / Σ (1 − s)² over s = i/20,
    # = Σ i (20 − i)² / (20 Σ j²) = (20 · 2870 − 44100) / (20 · 2870) = 13300 / 57400
    assert memory.habit(generic, moving(2), half_life=math.inf) == pytest.approx(13300 / 57400, abs=1e-12)
    # n large: the grid's two lowest values dominate, ŝ ≈ 0.05 · 0.95^n / (1 + 0.95^n): → 0, by 0.95 a transition
    s200, s201 = (memory.habit(generic, moving(n), half_life=math.inf) for n in (200, 201))
    assert s200 == pytest.approx(0.05 * 0.95 ** 200, rel=1e-3)
    assert s201 / s200 == pytest.approx(0.95, rel=1e-3)
    # H = 1 (the first rule: the habit forgot as fast as the place): the weights sum to < 2, so
    # the posterior never gets past ∝ (1 − s)² and ŝ stays at 13300 / 57400 = 0.2317
    assert memory.habit(generic, moving(200), half_life=1.0) == pytest.approx(13300 / 57400, abs=1e-9)
    # ... and the generic priors come back: p_k − π_k = ŝ ((α_k + n_k) / (A + N) − π_k) → 0 with ŝ
    recs = moving(201)
    p = memory.posterior(generic, recs, half_life=1.0, strength=1.0, habitual=True, habit_half_life=math.inf)
    assert abs(p["b"] - 0.5) < s201 * 0.5 + 1e-12

    # finds always on a (π_a = 1/2): L_stay = 1, L_fresh = 1/2, likelihood ∝ (1 + s) / 2 per transition;
    # 1 − ŝ ≈ 0.05 · 0.975^n: ŝ → 1 (the bound of the grid), 1 − ŝ shrinking by 0.975 a transition
    staying = [rec(shares={"a": 1.0}) for _ in range(402)]
    g = np.arange(21) / 20
    for n in (400, 401):
        w = ((1 + g) / 2) ** n
        assert memory.habit(generic, staying[:n + 1], half_life=math.inf) == pytest.approx(
            (g * w).sum() / w.sum(), abs=1e-12)
    r400, r401 = (1 - memory.habit(generic, staying[:n + 1], half_life=math.inf) for n in (400, 401))
    assert r400 == pytest.approx(0.05 * 0.975 ** 400, rel=2e-3)
    assert r401 / r400 == pytest.approx(0.975, rel=1e-3)


def test_the_habit_half_life_defaults_to_never_forgetting():
    assert memory.DEFAULT_HABIT_HALF_LIFE == math.inf
    generic = {"a": 0.5, "b": 0.5}
    recs = [rec(shares={"ab"[i % 2]: 1.0}) for i in range(11)]
    assert memory.posterior(generic, recs, half_life=1.0) == memory.posterior(
        generic, recs, half_life=1.0, habitual=True, habit_half_life=math.inf)


def hand_world(tmp_path):
    art = "\n".join(["#" * 8] + ["#" + "." * 6 + "#"] * 6 + ["#" * 8])
    m = write_ascii_map(tmp_path, art, resolution=1.0)
    w = write_world(tmp_path, m, rooms=[{"id": "k", "type": "kitchen", "polygon": box(1, 1, 7, 7)}],
                    objects=[{"id": "t", "class": "dining table", "confidence": 0.5, "footprint": box(2, 2, 4, 4)}])
    # p(cup | kitchen) = 1/10, p(cup | dining table) = 6/10
    pri = load_priors(write_priors(
        tmp_path / "p.json", room_pairs={("cup", "bedroom"): 4}, room_givens={"kitchen": 8, "bedroom": 8},
        obj_pairs={("cup", "dining table"): 5, ("dining table", "cup"): 5}, obj_givens={"dining table": 8, "cup": 9},
        classes_room={"cup"}, classes_obj={"cup", "dining table"}))
    return load_world(w), pri


def test_the_adjusted_heat_map_by_hand(tmp_path):
    world, pri = hand_world(tmp_path)
    config = SearchConfig(calibration="none", sigma_m=0.0)
    # eq. (2): 4 table cells 0.5 · 0.6 = 0.3 (mass 1.2), 32 floor cells 0.1 (mass 3.2): π = (3/11, 8/11)
    hm = memory.for_search(world, pri, "cup", config, [rec(house="h", shares={"t": 1.0})], "h", 2.0, 1.0,
                           habitual=False)
    assert hm.generic == pytest.approx({"t": 3 / 11, "floor:k": 8 / 11}, abs=1e-15)
    # p = ((3/11 + 1) / 2, (8/11) / 2) = (7/11, 4/11): F_t = 7/3, F_floor = 1/2
    assert hm.adjust.objects["t"] == pytest.approx(7 / 3, abs=1e-14)
    assert hm.adjust.floors["k"] == pytest.approx(0.5, abs=1e-14)
    pm, _ = build_probmap(world, pri, "cup", sigma_m=0.0, adjust=hm.adjust)
    # table 0.3 · 7/3 = 0.7, floor 0.1 / 2 = 0.05; total 4 · 0.7 + 32 · 0.05 = 4.4
    expected = np.zeros((8, 8))
    expected[1:7, 1:7] = 0.05 / 4.4
    expected[4:6, 2:4] = 0.7 / 4.4
    np.testing.assert_allclose(pm.values, expected, rtol=0, atol=1e-15)
    # the table now holds its posterior share of the room, 7/11
    assert pm.values[4:6, 2:4].sum() == pytest.approx(7 / 11, abs=1e-14)


def test_no_memory_of_this_house_or_target_changes_nothing(tmp_path):
    world, pri = hand_world(tmp_path)
    config = SearchConfig(calibration="none", sigma_m=0.3)
    others = [rec(house="elsewhere", shares={"t": 1.0}), rec(house="h", target="laptop", shares={"t": 1.0})]
    hm = memory.for_search(world, pri, "cup", config, others, "h")
    assert hm.adjust is None and hm.records == []
    a, _ = build_probmap(world, pri, "cup", sigma_m=0.3, adjust=None)
    b, _ = build_probmap(world, pri, "cup", sigma_m=0.3)
    assert np.array_equal(a.values, b.values)


# -- the file ------------------------------------------------------------------------------------


def test_append_read_round_trip_and_damaged_lines_are_skipped_with_their_number(tmp_path):
    path = tmp_path / "m.jsonl"
    memory.append(path, rec(search="one", shares={"t": 1.0}))
    with open(path, "a") as fh:
        fh.write("not json\n")
        fh.write(json.dumps({"memory": 1, "house": "h", "target": "cup"}) + "\n")  # fields missing
        fh.write('{"memory": 1, "house": "h", "target": "cup", "time": "2026-12-01", "search": "cut"')  # no newline
    memory.append(path, rec(search="two", found=False, looked={"t": 0.5}))
    records, warnings = memory.read(path)
    assert [r.search for r in records] == ["one", "two"]
    assert [r.line for r in records] == [1, 5]  # the cut line was ended before "two" was appended
    assert len(warnings) == 3
    assert warnings[0] == f"{path}:2: skipped: not valid JSON"
    assert warnings[1].startswith(f"{path}:3: skipped: time:")
    assert warnings[2].startswith(f"{path}:4: skipped:")
    assert records[1].looked == {"t": 0.5} and records[1].at is None


def test_a_search_recorded_twice_counts_once(tmp_path):
    path = tmp_path / "m.jsonl"
    memory.append(path, rec(search="a", shares={"t": 1.0}))
    memory.append(path, rec(search="b", shares={"t": 1.0}))
    memory.append(path, rec(search="a", shares={"u": 1.0}))
    records, _ = memory.read(path)
    assert [(r.search, r.shares) for r in records] == [("a", {"u": 1.0}), ("b", {"t": 1.0})]


def _appender(path, tag, n):
    for i in range(n):
        memory.append(path, rec(search=f"{tag}-{i}", shares={"t" * (1 + i % 50): 1.0}))


def test_two_processes_appending_lose_nothing(tmp_path):
    path = tmp_path / "m.jsonl"
    ctx = multiprocessing.get_context("spawn")
    procs = [ctx.Process(target=_appender, args=(str(path), tag, 300)) for tag in ("a", "b")]
    for p in procs:
        p.start()
    for p in procs:
        p.join(60)
        assert p.exitcode == 0
    records, warnings = memory.read(path)
    assert warnings == []
    assert sorted(r.search for r in records) == sorted(f"{t}-{i}" for t in "ab" for i in range(300))


def test_forget_by_target_and_date_keeps_the_rest_and_damaged_lines(tmp_path):
    path = tmp_path / "m.jsonl"
    memory.append(path, rec(search="1", time="2026-11-01T08:00:00Z"))
    memory.append(path, rec(search="2", target="laptop", time="2026-12-05T08:00:00Z"))
    with open(path, "a") as fh:
        fh.write("junk\n")
    memory.append(path, rec(search="3", time="2026-12-06T08:00:00Z"))
    assert memory.forget(path, before="2026-12-01") == 1
    assert [r.search for r in memory.read(path)[0]] == ["2", "3"]
    assert memory.forget(path, target="laptop") == 1
    records, warnings = memory.read(path)
    assert [r.search for r in records] == ["3"] and len(warnings) == 1 and "junk" not in warnings[0]


# -- the commands --------------------------------------------------------------------------------


def two_room_house(tmp_path):
    """Two rooms of 3 x 3 m at 0.25 m/cell, a side table in each; cups on the bedroom's."""
    rows = ["#" * 26]
    for _ in range(12):
        rows.append("#" + "." * 11 + "." + "." * 12 + "#")
    rows.append("#" * 26)
    m = write_ascii_map(tmp_path, "\n".join(rows), resolution=0.25)
    rooms = [{"id": "kitchen", "type": "kitchen", "polygon": box(0.25, 0.25, 3.25, 3.25), "entrance": [1.0, 1.75]},
             {"id": "bedroom", "type": "bedroom", "polygon": box(3.25, 0.25, 6.25, 3.25), "entrance": [4.0, 1.75]}]
    objects = [{"id": "table_k", "class": "dining table", "confidence": 1.0, "footprint": box(0.5, 0.5, 1.5, 1.25)},
               {"id": "table_b", "class": "side table", "confidence": 1.0, "footprint": box(5.25, 2.25, 5.75, 2.75)}]
    w = write_world(tmp_path, m, rooms, objects)
    (tmp_path / "targets.yaml").write_text(yaml.safe_dump({"placements": [
        {"target": "cup", "x": 5.5, "y": 2.5, "support": "table_b"}] * 3}))
    return w


def invoke(*args):
    return CliRunner(mix_stderr=False).invoke(cli, [str(a) for a in args], catch_exceptions=False) \
        if "mix_stderr" in CliRunner.__init__.__code__.co_varnames else \
        CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)


def test_simulate_without_memory_or_with_an_empty_one_is_the_same_search(tmp_path):
    w = two_room_house(tmp_path)
    base = ["-q", "simulate", w, "--placements", tmp_path / "targets.yaml", "--set", "stop.max_time_s=600"]
    plain = invoke(*base)
    assert plain.exit_code == 0
    again = invoke(*base)
    assert again.stdout == plain.stdout  # the same code on the same machine: a run repeats itself exactly
    mem = tmp_path / "house.memory.jsonl"
    with_memory = invoke(*base, "--memory", mem)
    assert with_memory.exit_code == 0
    a = [json.loads(x) for x in plain.stdout.splitlines()]
    b = [json.loads(x) for x in with_memory.stdout.splitlines()]
    assert [r["memory_searches"] for r in b] == [0, 1, 2]
    assert {k: v for k, v in b[0].items() if k != "memory_searches"} == a[0]  # an empty memory: the same search
    records, warnings = memory.read(mem)
    assert warnings == [] and len(records) == 3 and all(r.house == f"{tmp_path.name}/world" for r in records)
    assert all(r.found and r.at["room"] == "bedroom" for r in records)
    # the memory helps: the later searches drive no farther than the first
    assert b[2]["distance_m"] <= b[0]["distance_m"]


def test_memory_show_and_forget_commands(tmp_path):
    path = tmp_path / "m.jsonl"
    memory.append(path, rec(search="1", house="h", shares={"t": 1.0}, time="2026-11-01T08:00:00Z"))
    memory.append(path, rec(search="2", house="h", found=False, looked={"t": 0.5}, time="2026-12-02T08:00:00Z"))
    with open(path, "a") as fh:
        fh.write("{broken\n")
    r = invoke("memory", "show", path)
    assert r.exit_code == 0
    rows = [json.loads(x) for x in r.stdout.splitlines()]
    assert len(rows) == 1
    row = rows[0]
    assert (row["house"], row["target"], row["searches"], row["found"]) == ("h", "cup", 2, 1)
    assert row["last_found"]["support"] == "t"
    assert row["finds"] == {"t": 0.5}  # one search since, the half-life of one search
    assert row["looked_in_vain"] == {"t": 0.5}
    assert f"{path}:3: skipped" in r.stderr
    r = invoke("memory", "forget", path, "--before", "tomorrow")
    assert r.exit_code == 2
    r = invoke("memory", "forget", path)
    assert r.exit_code == 2
    r = invoke("memory", "forget", path, "--before", "2026-12-01")
    assert r.exit_code == 0 and "forgot 1 search(es)" in r.stderr
    r = invoke("memory", "forget", path, "--target", "cup")
    assert r.exit_code == 0 and memory.read(path)[0] == []
    r = invoke("memory", "show", tmp_path / "nothing.jsonl")
    assert r.exit_code == 0 and r.stdout == ""


def test_memory_refuses_a_scheduler_and_a_folder(tmp_path):
    w = two_room_house(tmp_path)
    r = invoke("simulate", w, "--placements", tmp_path / "targets.yaml", "--memory", tmp_path / "m.jsonl",
               "--scheduler", "tcp://127.0.0.1:1")
    assert r.exit_code == 2 and "--memory" in r.stderr
    r = invoke("simulate", w, "--placements", tmp_path / "targets.yaml", "--memory", tmp_path)
    assert r.exit_code != 0
