"""One test per class of issue #26's fault campaign, each failing on the code before it: outputs
that overwrite inputs or create folders, resume that deletes records, records read back unchecked
(episode logs, robot states), unbounded inputs (hangs), internal errors (exit 70) on URLs and
seeds, and nonsense accepted with exit 0.

The contract everywhere: one line on stderr naming the file and the field, exit 1 (2 for a usage
error), within seconds, no input changed, no output left behind.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import socket
import threading
import time

import pytest
import yaml
from click.testing import CliRunner

from objsearch_cli.main import cli

from ..conftest import EXAMPLE, PRIORS, ROOT

HOUSE = EXAMPLE.parent
PLACEMENTS = HOUSE / "targets.yaml"


def run(*args, input=None, quiet=True):
    """The command in this process; ``quiet``: with -q (notes off: an error is then the one line)."""
    return CliRunner().invoke(cli, ["-q"] * quiet + [str(a) for a in args], input=input, catch_exceptions=True)


def refused(r, *needles, code=1):
    """Exit ``code`` with one line on stderr that holds every needle, no traceback, nothing on stdout."""
    assert r.exit_code == code, (r.exit_code, r.output[-1500:])
    assert "Traceback" not in r.output and "internal error" not in r.output, r.output[-1500:]
    assert r.stdout == "", r.stdout[:300]
    if code == 1:
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and len(lines[0]) < 600, r.stderr[-1500:]
    for n in needles:
        assert n in r.stderr, (n, r.stderr[-1500:])
    return r.stderr


@pytest.fixture
def house(tmp_path):
    """A copy of the example house (map, world, placements, profile) to damage freely."""
    d = tmp_path / "house"
    shutil.copytree(HOUSE, d)
    return d


def _listing(folder):
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


# -- 1. one rule for outputs -------------------------------------------------------------------------------------


def test_no_output_is_an_input_by_any_spelling_whatever_overwrite_says(house, tmp_path):
    world = house / "world.yaml"
    before = world.read_bytes()
    os.link(world, tmp_path / "hard.yaml")
    os.symlink(world, tmp_path / "soft.yaml")
    for spelling in (world, house / "." / "world.yaml", tmp_path / "hard.yaml", tmp_path / "soft.yaml",
                     house / "map.pgm"):
        refused(run("serve-robot", world, "--target", "cup", "--bridge", "ws://127.0.0.1:1", "--plot", spelling),
                "is also an input")
        refused(run("serve-robot", world, "--target", "cup", "--bridge", "ws://127.0.0.1:1", "--state", spelling),
                "is also an input")
    assert world.read_bytes() == before
    placements = (house / "targets.yaml").read_bytes()
    refused(run("probmap", "evaluate", world, "-o", house / "targets.yaml", "--overwrite"), "is also an input")
    assert (house / "targets.yaml").read_bytes() == placements
    # priors build: --receptacles and --vocabulary are inputs too
    rec = tmp_path / "r.json"
    rec.write_text(json.dumps({"CounterTop": {"Mug": {"count": 3, "p": 1.0}}}))
    voc = tmp_path / "v.yaml"
    shutil.copy(PRIORS.parent / "vocabulary.yaml", voc)
    saved = rec.read_bytes(), voc.read_bytes()
    os.link(rec, tmp_path / "r2.json")
    refused(run("priors", "build", "--receptacles", rec, "-o", rec, "--overwrite"), "is also an input")
    refused(run("priors", "build", "--receptacles", tmp_path / "r2.json", "-o", rec, "--overwrite"), "is also an input")
    refused(run("priors", "build", "--receptacles", rec, "--vocabulary", voc, "-o", voc, "--overwrite"),
            "is also an input")
    assert (rec.read_bytes(), voc.read_bytes()) == saved
    # two outputs of one command that are the same file
    out = tmp_path / "b"
    refused(run("benchmark", world, "-o", out, "--report", out / "episodes.jsonl", "--jobs", "1"), "written twice")
    refused(run("tune-beta", world, "-o", tmp_path / "t.yaml", "--plot", tmp_path / "t.yaml"), "written twice")
    assert not out.exists()


def test_outputs_never_create_folders_and_never_have_empty_names(house, tmp_path):
    world = house / "world.yaml"
    missing = tmp_path / "no" / "such"
    for args in [("simulate", world, "--placements", house / "targets.yaml", "--trace", missing / "trace"),
                 ("serve-robot", world, "--target", "cup", "--bridge", "ws://127.0.0.1:1", "--state", missing / "s.json"),
                 ("serve-robot", world, "--target", "cup", "--bridge", "ws://127.0.0.1:1", "--plot", missing / "p.png"),
                 ("world", "plot", world, "-o", missing / "x.png")]:
        refused(run(*args), "does not exist")
    assert not (tmp_path / "no").exists()
    from objsearch.errors import OutputExistsError
    from objsearch.fileio import atomic_text

    with pytest.raises(OutputExistsError, match="does not exist"):  # the last line of defence
        with atomic_text(missing / "x.txt") as fh:
            fh.write("x")
    assert not (tmp_path / "no").exists()
    here = os.getcwd()
    os.chdir(tmp_path)
    try:
        r = run("world", "generate", "-o", "")
    finally:
        os.chdir(here)
    refused(r, "empty file name", code=2)
    assert not list(tmp_path.glob("house_*"))


@pytest.fixture(scope="module")
def bench(tmp_path_factory):
    """A small finished benchmark run: its folder and its episode log's lines."""
    d = tmp_path_factory.mktemp("bench")
    # three placements: a run's identity, not its size, is what these tests resume against
    doc = yaml.safe_load((HOUSE / "targets.yaml").read_text())
    key = next(k for k, v in doc.items() if isinstance(v, list))
    (d / "targets.yaml").write_text(yaml.safe_dump({**doc, key: doc[key][:3]}, sort_keys=False))
    args = ["benchmark", str(EXAMPLE), "--placements", str(d / "targets.yaml"), "--planner", "rate", "--seeds", "1",
            "--starts", "entrance", "--jobs", "1"]
    r = run(*args, "-o", d / "run")
    assert r.exit_code == 0, r.output
    return args, (d / "run" / "episodes.jsonl").read_text().splitlines(keepends=True)


def _resume(bench, tmp_path, text, *extra, planner="rate"):
    args, _ = bench
    args = [planner if a == "rate" else a for a in args]
    out = tmp_path / "run"
    out.mkdir(exist_ok=True)
    (out / "episodes.jsonl").write_text(text)
    r = run(*args, "-o", out, "--resume", *extra)
    assert (out / "episodes.jsonl").read_text() == text, "resume changed the log"
    assert sorted(p.name for p in out.iterdir()) == ["episodes.jsonl"], "a refused resume wrote files"
    return r


def test_resume_never_deletes_records_of_another_run(bench, tmp_path):
    _, lines = bench
    text = "".join(lines)
    refused(_resume(bench, tmp_path, text, planner="random"), "line 1", "is not one of this run's")
    refused(_resume(bench, tmp_path, text, "--set", "stop.max_time_s=600"), "line 1: settings")
    refused(_resume(bench, tmp_path, text, "--protocol", "house", "--starts", "home"), "is not one of this run's")


def test_tune_beta_resume_refuses_episodes_of_another_planner(bench, tmp_path):
    _, lines = bench
    log = tmp_path / "tuned.episodes.jsonl"
    greedy = [{**json.loads(x), "planner": "greedy", "beta": 0.0, "phase": "fit"} for x in lines[:3]]
    for rec in greedy:
        rec.pop("episode")
    log.write_text("".join(json.dumps(x) + "\n" for x in greedy))
    before = log.read_bytes()
    r = run("tune-beta", EXAMPLE, "--betas", "0,1", "--jobs", "1", "-o", tmp_path / "tuned.yaml", "--resume")
    refused(r, f"{log}: line 1: planner", "greedy")
    assert log.read_bytes() == before and not (tmp_path / "tuned.yaml").exists()


# -- 2. records read back are input --------------------------------------------------------------------------------


def _edit(line, **fields):
    rec = json.loads(line)
    for k, v in fields.items():
        if v is KeyError:
            del rec[k]
        else:
            rec[k] = v
    return json.dumps(rec) + "\n"


def test_resumed_episode_records_are_checked_like_input(bench, tmp_path):
    _, lines = bench
    for fields, needle in [({"distance_m": -5e9}, "line 3: not an episode record (distance_m"),
                           ({"distance_m": "far"}, "(distance_m: expected a finite number"),
                           ({"found": "yes"}, "(found: expected true or false"),
                           ({"start": KeyError}, "(no 'start')"),
                           ({"seed": 1.5}, "(seed: expected an integer")]:
        text = "".join(lines[:2]) + _edit(lines[2], **fields) + "".join(lines[3:])
        refused(_resume(bench, tmp_path, text), str(tmp_path / "run" / "episodes.jsonl"), needle)
    junk = "".join(lines) + "x" * (5 * 2**20)  # no newline: a cut line would be dropped, junk is not
    refused(_resume(bench, tmp_path, junk), f"line {len(lines) + 1}:", "MiB")


def _loop_and_state():
    from objsearch.priors import load_priors
    from objsearch.profile import load_profile
    from objsearch.robot import state_identity
    from objsearch.search import SearchLoop
    from objsearch.world import load_world

    world, profile = load_world(EXAMPLE), load_profile("default")

    def loop():
        return SearchLoop(world, load_priors(None), "cup", profile.config, profile.make_planner(), rng=0,
                          robot=profile.robot)

    step = (first := loop()).plan(*world.rooms[0].entrance, 0.0)
    first.looked(step, step.segments[0], False)
    return loop, {"format": "objsearch-search-state", "loop": first.state(), **state_identity(world, "cup")}


def test_robot_states_are_checked_against_the_world(tmp_path):
    from objsearch.errors import InputError
    from objsearch.robot import check_loop_state, load_state, state_identity

    loop, doc = _loop_and_state()
    room = next(iter(doc["loop"]["prob"]))
    check_loop_state(doc["loop"], loop(), "s.json")  # the real thing passes
    n = len(doc["loop"]["prob"][room])
    cases = [("prob", {room: ["x"] * n}, f"loop.prob.{room}: expected numbers"),
             ("prob", {room: [-0.1] * n}, "finite probabilities in [0, 1]"),
             ("prob", {room: [0.1] * (n + 1)}, "values of the room's window"),
             ("prob", {"attic": [0.1]}, "loop.prob.attic: not a room"),
             ("explored", {room: [10**9]}, f"loop.explored.{room}: expected cell indices"),
             ("explored", {room: [5, 3]}, "increasing"),
             ("room_index", -1, "loop.room_index"), ("room_index", 99, "loop.room_index"),
             ("looks", -3, "loop.looks"), ("blocked", "garbage", "loop.blocked"), ("blocked", [[1, "a"]], "loop.blocked"),
             ("room_order", ["kitchen", "kitchen"], "listed twice"), ("rooms_searched", ["attic"], "loop.rooms_searched"),
             ("visit", ["attic", 1, 2], "loop.visit"), ("rng", {"bit_generator": "PCG64"}, "loop.rng")]
    for key, value, needle in cases:
        bad = json.loads(json.dumps(doc["loop"]))
        bad[key] = value
        with pytest.raises(InputError, match=None) as exc:
            check_loop_state(bad, loop(), "s.json")
        assert str(exc.value).startswith("s.json: ") and needle in str(exc.value), (key, str(exc.value))
    # identity: by content, never by the path's spelling, and never missing
    identity = state_identity(loop().world, "cup")
    for key in ("target", "world_sha256_16", "rooms", "map"):
        f = tmp_path / f"no_{key}.json"
        f.write_text(json.dumps({k: v for k, v in doc.items() if k != key}))
        with pytest.raises(InputError, match=rf"no_{key}\.json: {key}: missing"):
            load_state(f, identity)
    f = tmp_path / "other.json"
    f.write_text(json.dumps({**doc, "world": "/somewhere/else/world.yaml"}))  # another spelling: the same world
    assert load_state(f, identity)["loop"] == doc["loop"]
    f.write_text(json.dumps({**doc, "world_sha256_16": "0" * 16}))
    with pytest.raises(InputError, match="world_sha256_16: the saved search was made on another world file"):
        load_state(f, identity)


def test_serve_robot_refuses_a_corrupt_state_before_connecting(tmp_path):
    _, doc = _loop_and_state()
    room = next(iter(doc["loop"]["prob"]))
    for change in ({"prob": {room: [float("nan")] * len(doc["loop"]["prob"][room])}},
                   {"prob": {room: [-1.0] * len(doc["loop"]["prob"][room])}}, {"room_index": -1}):
        state = tmp_path / "s.json"
        state.write_text(json.dumps({**doc, "loop": {**doc["loop"], **change}}))
        before = state.read_bytes()
        t0 = time.monotonic()
        r = run("serve-robot", EXAMPLE, "--target", "cup", "--bridge", "ws://127.0.0.1:1", "--state", state)
        refused(r, str(state))
        assert time.monotonic() - t0 < 30 and state.read_bytes() == before


# -- 3. everything bounded -------------------------------------------------------------------------------------------


@pytest.mark.parametrize("count", [1e9, 1e300, 2 * 10**6])
def test_receptacle_counts_are_bounded(tmp_path, count):
    rec = tmp_path / "r.json"
    rec.write_text(json.dumps({"CounterTop": {"Mug": {"count": count, "p": 1.0}}}))
    t0 = time.monotonic()
    r = run("priors", "build", "--receptacles", rec, "--receptacles-half", "prior", "-o", tmp_path / "p.json")
    refused(r, f"{rec}: CounterTop.Mug.count")
    assert time.monotonic() - t0 < 20 and not (tmp_path / "p.json").exists()


def test_fifos_are_refused_for_every_file_option(tmp_path):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    t0 = time.monotonic()
    for args in [("serve-robot", EXAMPLE, "--target", "cup", "--state", fifo),
                 ("serve-robot", EXAMPLE, "--target", "cup", "--plot", fifo),
                 ("simulate", EXAMPLE, "--placements", fifo), ("world", "check", fifo),
                 ("priors", "build", "--receptacles", fifo, "-o", tmp_path / "p.json"),
                 ("probmap", EXAMPLE, "--target", "cup", "--priors", fifo, "-o", tmp_path / "c.yaml"),
                 ("sim-robot", EXAMPLE, "--placements", PLACEMENTS, "--index", "0", "--log", fifo)]:
        refused(run(*args), "is a FIFO")
    assert time.monotonic() - t0 < 60


class _Silent:
    """A TCP server that accepts connections and never answers (a hung scheduler)."""

    def __init__(self):
        self.sock = socket.create_server(("127.0.0.1", 0))
        self.port = self.sock.getsockname()[1]
        self.conns = []
        threading.Thread(target=self._accept, daemon=True).start()

    def _accept(self):
        while True:
            try:
                self.conns.append(self.sock.accept()[0])
            except OSError:
                return

    def close(self):
        for c in self.conns:
            c.close()
        self.sock.close()


def test_a_scheduler_that_never_answers_is_given_up(tmp_path):
    pytest.importorskip("distributed")
    from objsearch import engine
    from objsearch.errors import InputError

    silent = _Silent()
    try:
        t0 = time.monotonic()
        with pytest.raises(InputError, match=rf"--scheduler tcp://127.0.0.1:{silent.port}: no Dask scheduler answered"):
            engine.connect(f"tcp://127.0.0.1:{silent.port}", timeout_s=1.0)
        assert time.monotonic() - t0 < 10
    finally:
        silent.close()


@pytest.mark.parametrize("args", [
    ("serve-robot", EXAMPLE, "--target", "cup", "--bridge", "ws://127.0.0.1:99999"),
    ("serve-robot", EXAMPLE, "--target", "cup", "--bridge", "ws://[::1"),
    ("serve-robot", EXAMPLE, "--target", "cup", "--bridge", "http://127.0.0.1:9090"),
    ("simulate", EXAMPLE, "--placements", PLACEMENTS, "--scheduler", "notaurl"),
    ("simulate", EXAMPLE, "--placements", PLACEMENTS, "--scheduler", "http://127.0.0.1:8786"),
    ("benchmark", EXAMPLE, "-o", "x", "--scheduler", "tcp://127.0.0.1:0"),
    ("world", "generate", "-o", "x", "--seed", "-1"),
    ("simulate", EXAMPLE, "--placements", PLACEMENTS, "--seeds", "1", "--set", "stop.max_time_s=1", "--start", "home",
     "--jobs", "1", "--planner", "rate", "--scheduler", "tcp://[::1"),
])
def test_urls_ports_and_seeds_are_usage_errors_not_internal_ones(args, tmp_path):
    r = run(*args)
    assert r.exit_code == 2 and "internal error" not in r.output and "Traceback" not in r.output, r.output


@pytest.mark.parametrize("generate, needle", [
    ({"seed": -1, "count": 2}, "seed: an integer in [0"),
    ({"seed": 1, "count": 10**9}, "count: an integer in [1"),
    ({"seed": 1, "count": 2, "start": -5}, "start: an integer"),
    ({"seed": 1, "count": 2, "houses": 3}, "generate.houses: unknown key"),
    ({"seed": "1", "count": 2}, "seed: an integer"),
])
def test_manifest_counts_and_seeds_are_bounded(tmp_path, generate, needle):
    m = tmp_path / "c.yaml"
    m.write_text(yaml.safe_dump({"name": "c", "splits": {"test": [{"generate": generate}]}}))
    refused(run("benchmark", "--corpus", m, "-o", tmp_path / "out"), f"{m}: splits.test[0].", needle)


# -- 4. strict manifests and options, nothing silent ---------------------------------------------------------------


@pytest.mark.parametrize("entry, needle", [
    ({"generate": {"seed": 1, "count": 1}, "world": str(EXAMPLE)}, "not both"),
    ({"world": str(EXAMPLE), "colour": "red"}, "splits.test[0].colour: unknown key"),
    ({"world": str(EXAMPLE), "name": [1, 2]}, "splits.test[0].name: expected a name"),
    ({"world": 7}, "splits.test[0].world: expected a file name"),
])
def test_corpus_manifests_are_strict(tmp_path, entry, needle):
    m = tmp_path / "c.yaml"
    m.write_text(yaml.safe_dump({"name": "c", "splits": {"test": [entry]}}))
    refused(run("benchmark", "--corpus", m, "-o", tmp_path / "out"), str(m), needle)


def test_a_world_tuned_on_is_recognised_by_content_not_by_its_key(house, tmp_path):
    from objsearch.fileio import file_digest

    prof = tmp_path / "tuned.yaml"
    r = run("profile", "show", "--profile", "default")
    assert r.exit_code == 0, r.output
    doc = yaml.safe_load(r.stdout)
    doc["meta"] = {"tuned_on": {"worlds": ["small_house/world"], "digests": [file_digest(house / "world.yaml")]}}
    prof.write_text(yaml.safe_dump(doc))
    m = tmp_path / "c.yaml"
    m.write_text(yaml.safe_dump({"name": "c", "splits": {"test": [{"name": "another_name", "world": str(house / "world.yaml")}]}}))
    refused(run("benchmark", "--corpus", m, "--profile", prof, "-o", tmp_path / "out", "--jobs", "1"),
            "meta.tuned_on", "another_name")


def test_starts_are_checked(tmp_path):
    for value in ("kitchen", "entrance,kitchen", "", "home,home"):
        r = run("benchmark", EXAMPLE, "--starts", value, "-o", tmp_path / "out")
        assert r.exit_code == 2 and "--starts" in r.output, r.output
    assert not (tmp_path / "out").exists()


def test_quiet_silences_world_checks_notes():
    r = run("world", "check", EXAMPLE)
    assert r.exit_code == 0 and r.stderr == "", r.stderr
    assert "note:" in run("world", "check", EXAMPLE, quiet=False).stderr


def _coco(tmp_path, name, edit):
    src = (ROOT / "tests" / "data" / "coco" / "instances_val2014_100.json").read_bytes()
    f = tmp_path / name
    f.write_bytes(edit(src))
    return f


def test_coco_files_are_strict_json(tmp_path):
    def at_area(src, value):
        i = src.index(b'"area"')
        j = src.index(b":", i) + 1
        return src[:j] + value + src[j:].lstrip()[len(src[j:].lstrip().split(b",")[0]):]

    def dup_category_key(src):
        k = src.index(b"{", src.index(b'"categories"'))
        return src[:k + 1] + b'"id": 999999, ' + src[k + 1:]

    def dup_top_key(src):
        i = src.index(b"{")
        return src[:i + 1] + b'"images": [], ' + src[i + 1:]

    for name, edit, needle in [("latin1.json", lambda s: at_area(s, b"12\xe93"), "not UTF-8"),
                               ("inf.json", lambda s: at_area(s, b"Infinity"), "Infinity is not JSON"),
                               ("dup.json", dup_category_key, "duplicate key 'id'"),
                               ("dup_top.json", dup_top_key, "images: the key is repeated")]:
        f = _coco(tmp_path, name, edit)
        refused(run("priors", "build", "--coco", f, "-o", tmp_path / "p.json"), str(f), needle)
        assert not (tmp_path / "p.json").exists()


def test_a_20000_vertex_polygon_is_one_short_line(house):
    doc = yaml.safe_load((house / "world.yaml").read_text())
    doc["rooms"][0]["polygon"] = [[1, "a"]] * 20_000
    (house / "world.yaml").write_text(yaml.safe_dump(doc))
    r = run("world", "check", house / "world.yaml")
    assert r.exit_code == 1 and len(r.stderr.splitlines()) == 2 and len(r.stderr) < 600, r.stderr[:2000]
    refused(run("world", "show", house / "world.yaml"), "rooms[0].polygon[0]", "19999 more")
    doc["objects"][0].pop("footprint", None)
    doc["objects"][0]["box"] = {"x": math.nan, "y": 1.0, "yaw": 0.0, "length": 1.0, "width": 1.0}
    doc["rooms"][0]["polygon"] = yaml.safe_load((HOUSE / "world.yaml").read_text())["rooms"][0]["polygon"]
    (house / "world.yaml").write_text(yaml.safe_dump(doc))
    refused(run("world", "show", house / "world.yaml"), "objects[0].box")


def test_probmap_evaluate_refuses_placements_it_cannot_score(house, tmp_path):
    from objsearch.mapio import cell_to_world
    from objsearch.world import load_world

    w = load_world(house / "world.yaml")
    wall = next((r, c) for r in range(w.map.info.height) for c in range(w.map.info.width)
                if not w.map.free[r, c] and w.room_at(*cell_to_world(w.map.info, r, c)) is not None
                and not w.searchable()[r, c])
    outside = next((r, c) for r in range(w.map.info.height) for c in range(w.map.info.width)
                   if w.room_at(*cell_to_world(w.map.info, r, c)) is None)
    doc = yaml.safe_load((house / "targets.yaml").read_text())
    for change, needle in [({"x": math.nan}, "x, y: expected finite numbers"), ({"x": 1e4}, "outside the map"),
                           (dict(zip("xy", map(float, cell_to_world(w.map.info, *wall)))), "in a wall"),
                           (dict(zip("xy", map(float, cell_to_world(w.map.info, *outside)))), "outside every room"),
                           ({"target": "unicorn"}, "target: 'unicorn' is not a class")]:
        bad = json.loads(json.dumps(doc, default=float))
        bad["placements"][1].update(change)
        pl = tmp_path / "t.yaml"
        pl.write_text(yaml.safe_dump(bad))
        refused(run("probmap", "evaluate", house / "world.yaml", "--placements", pl, "-o", tmp_path / "q.csv"),
                f"{pl}: placements[1]", needle)
        assert not (tmp_path / "q.csv").exists()
