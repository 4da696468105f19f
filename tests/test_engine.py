"""benchmark on Dask: streaming, --resume, a local cluster and a separately started scheduler with
two workers; and the house-clustered bootstrap, by hand."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from objsearch import benchmark
from objsearch_cli.main import cli

TINY = {"rooms": "1", "size": 0.6, "density": 0.5, "targets": "cup,book", "per_target": 1}


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    d = tmp_path_factory.mktemp("corpus")
    p = d / "tiny.yaml"
    p.write_text(yaml.safe_dump({"name": "tiny", "generator": TINY, "splits": {
        "tune": [{"generate": {"seed": 7, "count": 1}}], "test": [{"generate": {"seed": 8, "count": 2}}]}}))
    return p


def _bench(corpus, out, *extra):
    args = ["benchmark", "--corpus", str(corpus), "--planner", "utility", "--planner", "random", "--seeds", "2",
            "--starts", "home", "-o", str(out), *extra]
    r = CliRunner().invoke(cli, args)
    assert r.exit_code == 0, r.output
    return r


@pytest.fixture(scope="module")
def here(corpus, tmp_path_factory):
    """The reference run: --jobs 1, in this process."""
    out = tmp_path_factory.mktemp("here")
    _bench(corpus, out, "--jobs", "1")
    return out


def test_episodes_stream_with_ids_and_cover_every_combination(here):
    recs = [json.loads(line) for line in (here / "episodes.jsonl").read_text().splitlines()]
    from objsearch.housegen import HouseOptions, generate_house

    opts = HouseOptions(rooms=(1, 1), size=0.6, density=0.5, targets=("cup", "book"), per_target=1)
    n_pl = sum(len(generate_house(8, i, opts).placements) for i in range(2))
    assert len(recs) == n_pl * 2 * 2  # placements x planners x seeds
    assert len({r["episode"] for r in recs}) == len(recs)
    assert {r["world"] for r in recs} == {"s8/house_000", "s8/house_001"}
    assert {r["planner"] for r in recs} == {"utility", "random"}
    for r in recs:  # world|placement|target|planner|seed|start: what --resume matches on
        world, _, target, planner, seed, start = r["episode"].split("|")
        assert (world, target, planner, int(seed), start) == (r["world"], r["target"], r["planner"], r["seed"], r["start"])
        assert r["profile"] == "default" and len(r["settings"]) == 12, r
    md = (here / "summary.md").read_text()
    assert "clustered bootstrap" in md and "SPL (ℓ > 0)" in md and (here / "per_house.png").is_file()


def test_resume_runs_only_the_missing_episodes_and_equals_an_uninterrupted_run(corpus, here, tmp_path):
    lines = (here / "episodes.jsonl").read_text().splitlines(keepends=True)
    kept = [lines[3], lines[0], lines[6]]  # finished in any order, then a line cut by the interruption
    (tmp_path / "episodes.jsonl").write_text("".join(kept) + lines[5][: len(lines[5]) // 2])
    r = _bench(corpus, tmp_path, "--jobs", "1", "--resume")
    assert f"resume: 3 of {len(lines)} episodes already" in r.output
    assert (tmp_path / "episodes.jsonl").read_bytes() == (here / "episodes.jsonl").read_bytes()
    assert (tmp_path / "summary.csv").read_bytes() == (here / "summary.csv").read_bytes()
    # a kept episode is not run again: an altered one survives the resume
    rec = json.loads(lines[0])
    rec["distance_m"] = 12345.0
    (tmp_path / "episodes.jsonl").write_text(json.dumps(rec) + "\n")
    _bench(corpus, tmp_path, "--jobs", "1", "--resume")
    assert "12345.0" in (tmp_path / "episodes.jsonl").read_text()


def test_resume_refuses_a_log_damaged_before_its_last_line(corpus, here, tmp_path):
    lines = (here / "episodes.jsonl").read_text().splitlines(keepends=True)
    damaged = "".join(lines[:2]) + lines[2][:30] + "\n" + "".join(lines[3:5])  # a cut line that is not the last
    (tmp_path / "episodes.jsonl").write_text(damaged)
    r = CliRunner().invoke(cli, ["benchmark", "--corpus", str(corpus), "--planner", "utility", "--planner", "random",
                                 "--seeds", "2", "--starts", "home", "-o", str(tmp_path), "--jobs", "1", "--resume"])
    assert r.exit_code == 1 and "Traceback" not in r.output, r.output
    errors = [x for x in r.output.splitlines() if "error" in x]
    assert len(errors) == 1 and f"{tmp_path / 'episodes.jsonl'}: line 3: not an episode record" in errors[0], r.output
    assert (tmp_path / "episodes.jsonl").read_text() == damaged  # nothing rewritten


def test_resume_refuses_records_of_the_other_protocol(corpus, tmp_path):
    """A whole-house search from the entrance and a search in the target's room have the same episode
    ids (start: entrance); the record's protocol tells them apart, and resume compares it."""
    args = ["benchmark", "--corpus", str(corpus), "--planner", "random", "--seeds", "1", "--jobs", "1", "-o", str(tmp_path)]
    r = CliRunner().invoke(cli, args + ["--protocol", "house", "--starts", "entrance"])
    assert r.exit_code == 0, r.output
    log = tmp_path / "episodes.jsonl"
    recs = [json.loads(line) for line in log.read_text().splitlines()]
    assert {x["protocol"] for x in recs} == {"house"} and {x["start"] for x in recs} == {"entrance"}
    before = log.read_text()
    r = CliRunner().invoke(cli, args + ["--protocol", "room", "--resume"])
    assert r.exit_code == 1 and "Traceback" not in r.output, r.output
    assert f"{log}: line 1: protocol: house is not this run's room (another --protocol)" in r.output
    assert log.read_text() == before  # refused, nothing rewritten
    r = CliRunner().invoke(cli, args + ["--protocol", "house", "--starts", "entrance", "--resume"])
    assert r.exit_code == 0 and f"resume: {len(recs)} of {len(recs)} episodes already" in r.output, r.output
    # a record without the field (written before 0.4.0) is taken as it is; a wrong value is refused
    from objsearch import engine
    from objsearch.errors import InputError

    old = dict(recs[0])
    del old["protocol"]
    log.write_text(json.dumps(old) + "\n")
    assert list(engine.read_done(log, {old["episode"]}, protocol="room")) == [old["episode"]]
    log.write_text(json.dumps({**old, "protocol": "garden"}) + "\n")
    with pytest.raises(InputError, match=r"line 1: not an episode record \(protocol: expected one of room, house"):
        engine.read_done(log, {old["episode"]}, protocol="house")


def test_one_reader_for_both_episode_logs(tmp_path):
    """benchmark's and tune-beta's --resume read their logs by the same rule (fileio.read_log)."""
    from objsearch import engine
    from objsearch.errors import InputError
    from objsearch.fileio import read_log

    log = tmp_path / "e.jsonl"
    whole = ('"target": "cup", "x": 1, "y": 2, "planner": "rate", "profile": "default", "settings": "s", "found": true, '
             '"distance_m": 1, "time_s": 1, "coverage": 0.5, "viewpoints": 1, "segments": 1, "rooms_searched": 1, '
             '"spl": 0.5, "world": "w", "start": "home"')  # read_done checks every field (benchmark.check_record)
    a, b = f'{{"episode": "a", "beta": 1, "seed": 0, {whole}}}', f'{{"episode": "b", "beta": 1, "seed": 1, {whole}}}'
    for text, kept in [(f"{a}\n{b}\n", ["a", "b"]), (f"{a}\n\n{b}", ["a", "b"]), (f"{a}\n{b[:9]}", ["a"]),
                       (f"{a}\n[1, 2", ["a"]), ("", [])]:
        log.write_text(text)
        assert [r["episode"] for _, r in read_log(log)] == kept, text
        assert list(engine.read_done(log, {"a", "b"})) == kept, text
    assert engine.read_done(tmp_path / "none.jsonl", {"a"}) == {}
    log.write_text(f"{a}\n{b}\n")
    with pytest.raises(InputError, match=r"line 1: episode 'a' is not one of this run's"):
        engine.read_done(log, {"b"})  # another run's episodes: refused, never dropped (issue #26)
    for text, line in [(f"{b[:9]}\n{a}\n", 1),  # cut, but not the last line
                       (f"{a}\n{b[:9]}\n", 2),  # the last line, but ended: written whole and wrong
                       (f"{a}\n[1, 2]\n{b}\n", 2), (f'{a}\n{{"episode": 3}}\n{b}\n', 2)]:
        log.write_text(text)
        with pytest.raises(InputError, match=rf"e\.jsonl: line {line}: not an episode record"):
            engine.read_done(log, {"a", "b"})
    log.write_text(f'{a}\n{{"episode": "c"}}\n{b}\n')  # tune-beta's records need beta and seed
    with pytest.raises(InputError, match=r"line 2: not an episode record \(no 'beta'\)"):
        read_log(log, lambda r: (float(r["beta"]), int(r["seed"])))
    log.write_bytes(a.encode() + b"\n\xff\xfe\n" + b.encode())
    with pytest.raises(InputError, match="line 2: not an episode record .not UTF-8"):
        read_log(log)


def _leaves(obj):
    if isinstance(obj, dict):
        for v in obj.values():
            yield from _leaves(v)
    elif isinstance(obj, list):
        for v in obj:
            yield from _leaves(v)
    else:
        yield obj


def test_episode_records_hold_plain_python_numbers():
    """Any JSON tool reads a record as it is (np.float64 is no int, float or bool to a strict
    reader, np.int64 not even to json.dumps): every leaf is a plain int, float, bool, str or None,
    json.dumps needs no hook, and the text reads back to an equal record."""
    from objsearch.simulation import run_episode
    from tests.golden import CASES, episodes

    picks = [0, 4, 13, 15]  # paper (house), random (room), paper+rate, paper+joint
    for k, rec in zip(picks, episodes(cases=[CASES[k] for k in picks])):
        odd = {type(v).__name__ for v in _leaves(rec)} - {"int", "float", "bool", "str", "NoneType"}
        assert not odd, (CASES[k], odd)
        text = json.dumps(rec, sort_keys=True, allow_nan=False)
        assert json.loads(text) == rec
    from objsearch.priors import load_priors
    from objsearch.profile import load_profile
    from objsearch.simulation import load_placements
    from objsearch.world import load_world
    from tests.golden import ROOT

    trace = []
    prof = load_profile(None)
    run_episode(load_world(ROOT / "examples/small_house/world.yaml"), load_priors(None),
                load_placements(ROOT / "examples/small_house/targets.yaml")[3], prof.config, prof.make_planner(),
                seed=1, robot=prof.robot, trace=trace)
    assert trace and {type(v).__name__ for t in trace for v in _leaves(t)} <= {"int", "float", "bool", "str", "NoneType"}


def test_without_resume_or_overwrite_an_existing_output_is_refused(corpus, here):
    r = CliRunner().invoke(cli, ["benchmark", "--corpus", str(corpus), "--seeds", "1", "-o", str(here)])
    assert r.exit_code == 1 and "exists" in r.output and "Traceback" not in r.output


@pytest.mark.slow
def test_local_dask_cluster_gives_the_same_episodes(corpus, here, tmp_path):
    _bench(corpus, tmp_path, "--jobs", "2")
    assert (tmp_path / "episodes.jsonl").read_bytes() == (here / "episodes.jsonl").read_bytes()


@pytest.mark.slow
def test_a_scheduler_and_two_workers_started_as_separate_processes(corpus, here, tmp_path):
    """The multi-machine recipe of docs/performance.md, on 127.0.0.1."""
    dask = str(Path(sys.executable).parent / "dask")
    sched_file = tmp_path / "scheduler.json"
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                               "--scheduler-file", str(sched_file)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              env=env)]
    try:
        for _ in range(300):
            if sched_file.is_file() and sched_file.stat().st_size:
                break
            time.sleep(0.1)
        address = json.loads(sched_file.read_text())["address"]
        for k in range(2):
            procs.append(subprocess.Popen([dask, "worker", address, "--nworkers", "1", "--nthreads", "1",
                                           "--no-dashboard", "--name", f"w{k}"], stdout=subprocess.DEVNULL,
                                          stderr=subprocess.DEVNULL, env=env))
        from dask.distributed import Client

        with Client(address, timeout=30) as c:
            c.wait_for_workers(2, timeout=60)
        out = tmp_path / "out"
        r = _bench(corpus, out, "--scheduler", address)
        assert "dask: 2 workers at " + address in r.output
        assert (out / "episodes.jsonl").read_bytes() == (here / "episodes.jsonl").read_bytes()
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            p.wait(timeout=30)


def test_cluster_bootstrap_by_hand():
    # two houses: a resample is (0, 0), (1, 1) or a mix, with probabilities 1/4, 1/4, 1/2
    a, b = [2.0, 6.0], [4.0, 4.0]
    boot = benchmark.cluster_bootstrap(a, b, n_boot=8000, rng=1)
    values, counts = np.unique(np.round(boot, 12), return_counts=True)
    assert list(values) == [0.5, 1.0, 1.5]  # 2/4, (2+6)/(4+4), 6/4
    assert np.allclose(counts / counts.sum(), [0.25, 0.5, 0.25], atol=0.02)
    # the interval of one house repeated is a point
    assert set(benchmark.cluster_bootstrap([3.0], [2.0], 50, 0)) == {1.5}


def test_first_room_subset_averages_the_same_episodes_for_every_planner():
    def rec(planner, x, seed, first, d):
        return {"world": "h", "target": "cup", "x": x, "y": 0.0, "seed": seed, "start": "entrance", "planner": planner,
                "target_room": "kitchen", "first_room": first, "found": True, "time_s": d, "distance_m": d,
                "coverage": 0.5, "viewpoints": 1, "segments": 1, "spl": 0.5}

    records = [rec("utility", 1.0, 0, "kitchen", 2.0), rec("random", 1.0, 0, "kitchen", 4.0),  # both start in the room
               rec("utility", 1.0, 1, "kitchen", 6.0), rec("random", 1.0, 1, "hall", 30.0),  # random's shuffle: hall first
               rec("utility", 3.0, 0, "hall", 50.0), rec("random", 3.0, 0, "kitchen", 8.0),
               rec("utility", 5.0, 0, "kitchen", 1.0),  # random has no record of this episode
               {**rec("random", 1.0, 0, "kitchen", 99.0), "start": "home"}]  # another start
    fr = benchmark.first_room_subset(records).set_index("planner")
    # each planner's own subset gave utility (2 + 6 + 1) / 3 and random (4 + 8) / 2: other episodes, other n
    assert list(fr.index) == ["utility", "random"] and list(fr["n"]) == [1, 1]
    assert fr.loc["utility", "distance_m"] == 2.0 and fr.loc["random", "distance_m"] == 4.0
    assert len(benchmark.first_room_subset(records, "home")) == 1  # one planner there: its own hits


def test_paired_house_sums_and_the_ratio_table_by_hand():
    def rec(world, planner, seed, d):
        return {"world": world, "target": "cup", "x": 1.0, "y": 2.0, "seed": seed, "start": "home", "planner": planner,
                "distance_m": d, "time_s": d, "segments": 1}

    records = [rec("h1", "utility", 0, 1.0), rec("h1", "random", 0, 2.0), rec("h1", "utility", 1, 3.0),
               rec("h1", "random", 1, 2.0), rec("h2", "utility", 0, 4.0), rec("h2", "random", 0, 8.0),
               rec("h2", "random", 1, 100.0)]  # no utility episode pairs with this one: left out
    houses, sums, n = benchmark.paired_house_sums(records, "utility", start="home")
    assert houses == ["h1", "h2"] and n == 3
    assert list(sums["distance_m"][0]) == [4.0, 4.0] and list(sums["distance_m"][1]) == [4.0, 8.0]
    table = benchmark.cluster_ratio_table(records, "home", keys=("distance_m",))
    # point estimate 8 / 12; resamples give 4/4, 8/8 ... : {1.0, 0.5, 8/12} -> interval [0.5, 1.0]
    assert "| utility / random | 2 | 3 | 0.67 [0.50, 1.00] |" in table


@pytest.mark.slow
@pytest.mark.parametrize("how", ["SIGINT to the process group (Ctrl-C)", "SIGTERM to the command"])
def test_interrupt_leaves_one_line_no_worker_tracebacks_and_resume_finishes(corpus, tmp_path, how):
    import signal

    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "objsearch_cli.main", "benchmark", "--corpus", str(corpus), "--planner", "random",
           "--seeds", "15", "--starts", "home", "--jobs", "2", "-o", str(out)]
    # SIGINT as a terminal delivers it: a shell starts a background job (`pytest &`) with SIGINT
    # ignored, which the command would inherit and then run to the end
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    ep = out / "episodes.jsonl"
    for _ in range(1200):
        if ep.is_file() and ep.read_text().count("\n") >= 2:
            break
        time.sleep(0.05)
    if how.startswith("SIGINT"):
        os.killpg(p.pid, signal.SIGINT)
    else:
        p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 130, err
    assert "Traceback" not in err and "interrupted:" in err and "--resume" in err
    kept = ep.read_text().count("\n")
    r = CliRunner().invoke(cli, cmd[3:-4] + ["--jobs", "1", "-o", str(out), "--resume"])
    assert r.exit_code == 0, r.output
    assert f"resume: {kept} of" in r.output
    ids = [json.loads(line)["episode"] for line in ep.read_text().splitlines()]
    assert len(ids) == len(set(ids)) and len(ids) > kept


def test_the_world_cache_drops_the_least_recently_used(monkeypatch):
    from objsearch import engine

    loads = []

    class Src:
        def __init__(self, key):
            self.key = key

        def load(self):
            loads.append(self.key)
            return self.key, []

    monkeypatch.setattr(engine, "WORLD_CACHE", 2)
    monkeypatch.setattr(engine, "_WORLDS", engine.OrderedDict())
    a, b, c = Src("a"), Src("b"), Src("c")
    for s in (a, b, a, c, a):  # a used again before c comes: b is the least recently used, not a
        assert engine._world(s) == (s.key, [])
    assert loads == ["a", "b", "c"]


def test_jobs_come_world_by_world_with_every_combination_once():
    from objsearch import engine

    srcs = [engine.WorldSource("w1"), engine.WorldSource("w2")]
    pls = {"w1": [benchmark_placement("cup"), benchmark_placement("book")], "w2": [benchmark_placement("cup")]}
    jobs = engine.make_jobs(srcs, pls, ["utility", "random"], [0, 1], ["home", "entrance"])
    assert len(jobs) == (2 + 1) * 2 * 2 * 2 == len({j.id for j in jobs})
    worlds = [j.source.key for j in jobs]
    assert worlds == sorted(worlds) and worlds.count("w1") == 16
    assert {(j.placement, j.target) for j in jobs if j.source.key == "w1"} == {(0, "cup"), (1, "book")}


def benchmark_placement(target):
    from objsearch.simulation import Placement

    return Placement(target, 1.0, 1.0)


@pytest.mark.slow
def test_ordered_records_come_in_job_order_from_a_local_cluster(corpus):
    """simulate and tune-beta ask for records in the order of their jobs: each record waits for those
    before it, and every one comes out, from two workers as from one process."""
    from objsearch import engine
    from objsearch.corpus import load_corpus
    from objsearch.profile import load_profile

    specs = load_corpus(corpus).worlds("test")
    sources = [engine.WorldSource(s.key, s) for s in specs]
    pls = {s.key: s.placements_only() for s in sources}
    jobs = engine.make_jobs(sources, pls, ["utility", "random"], [0, 1, 2], ["home"])
    settings = engine.Settings(None, load_profile("paper"))
    got = []
    engine.run(jobs, settings, workers=2, ordered=True, on_record=lambda r: got.append(r["episode"]))
    assert got == [j.id for j in jobs]
