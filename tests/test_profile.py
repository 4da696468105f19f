"""Search profiles and the one settings system: profile show, --planner, --set, the digest that
records carry, and profiles of objsearch before 0.2."""

from __future__ import annotations

import json

import pytest
import yaml
from click.testing import CliRunner

from objsearch.planners import accepted, planner_names
from objsearch.profile import SECTIONS, load_profile
from objsearch_cli.main import cli

from .conftest import EXAMPLE


def run(*args):
    return CliRunner().invoke(cli, [str(a) for a in args])


def one_line_error(r, *words):
    assert r.exit_code == 1, (r.exit_code, r.output)
    assert "Traceback" not in r.output and r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("objsearch: error:"), r.stderr
    for w in words:
        assert w in lines[0], (w, lines[0])


@pytest.mark.parametrize("args", [[], ["--profile", "paper"], ["--profile", "paper", "--planner", "lookahead"],
                                  ["--planner", "utility", "--set", "planner.beta=2", "--set", "stop.max_time_s=600"]])
def test_show_prints_every_section_and_the_digest(args):
    r = run("profile", "show", *args)
    assert r.exit_code == 0, r.output
    head, _, body = r.stdout.partition("\n")
    prof = load_profile(*_profile_args(args))
    assert head == f"# profile {prof.label()}: settings {prof.digest()}"
    shown = yaml.safe_load(body)
    assert list(shown) == [s for s in SECTIONS if s != "meta"]
    assert shown == json.loads(json.dumps(prof.settings()))  # every value, defaults filled in
    assert set(shown["planner"]["params"]) == set(accepted(shown["planner"]["name"]))
    d = run("profile", "show", *args, "--digest")
    assert d.exit_code == 0 and d.stdout == prof.digest() + "\n"
    assert len(prof.digest()) == 12 and int(prof.digest(), 16) >= 0


def _profile_args(args):
    """(path, sets, planner) of a profile show command line."""
    path, sets, planner = "default", [], None
    for flag, value in zip(args[::2], args[1::2]):
        if flag == "--profile":
            path = value
        elif flag == "--set":
            sets.append(value)
        else:
            planner = value
    return path, sets, planner


def test_show_values_follow_the_sets():
    r = run("profile", "show", "--profile", "paper", "--set", "planner.beta=2", "--set", "sensor.occlusion=true",
            "--set", "stop.max_time_s=600", "--set", "belief.update=bayes")
    assert r.exit_code == 0, r.output
    shown = yaml.safe_load(r.stdout)
    assert shown["planner"]["params"]["beta"] == 2.0 and shown["sensor"]["occlusion"] is True
    assert shown["stop"]["max_time_s"] == 600.0 and shown["belief"]["update"] == "bayes"
    assert r.stdout.startswith("# profile paper: settings ")


def test_planners_lists_every_planner_and_its_parameters():
    r = run("profile", "planners")
    assert r.exit_code == 0, r.output
    for name in planner_names():
        assert f"\n{name}: " in "\n" + r.stdout, name
    assert "  beta = 1.0: " in r.stdout and "  horizon = 3: " in r.stdout


@pytest.mark.parametrize("command", ["show", "search", "simulate"])
@pytest.mark.parametrize("args, key", [
    (["--set", "nowhere.beta=2"], "'nowhere'"),  # unknown section
    (["--set", "sensor.bogus=2"], "sensor.bogus"),  # unknown key
    (["--set", "belief.rho=2"], "belief.rho"),  # out of range
    (["--set", "robot.p_detect=-0.5"], "robot.p_detect"),
    (["--set", "sensor.segments=2.5"], "sensor.segments"),
    (["--planner", "utility", "--set", "planner.beta=-1"], "beta"),
    (["--set", "planner.beta=2"], "planner.params.beta"),  # the default profile's rate planner takes no beta
    (["--planner", "random", "--set", "planner.sigma=0.5"], "planner.params.sigma"),
    (["--set", "beta=2"], "beta=2"),  # no section at all
])
def test_set_errors_are_one_line_naming_the_key(tmp_path, command, args, key):
    if command == "show":
        cmd = ["profile", "show"]
    elif command == "search":
        cmd = ["search", EXAMPLE, "--target", "cup", "-o", tmp_path / "o"]
    else:
        cmd = ["simulate", EXAMPLE, "--placements", EXAMPLE.parent / "targets.yaml", "--targets", "cup", "--jobs", "1"]
    r = run(*cmd, *args)
    one_line_error(r, key)
    assert not (tmp_path / "o").exists()


def test_set_out_of_range_says_the_range():
    r = run("profile", "show", "--set", "belief.rho=0")
    one_line_error(r, "belief.rho", "(0, 1]", "got 0")


@pytest.mark.parametrize("planner", planner_names())
def test_another_planner_keeps_the_profile_params_it_takes(tmp_path, planner):
    p = tmp_path / "p.yaml"
    given = {"beta": 2.5, "sigma": 0.7, "distance": "path", "look_from_here": True}
    p.write_text(yaml.safe_dump({"planner": {"name": "utility", "params": given}}))
    prof = load_profile(p, planner=planner)
    table = accepted(planner)
    assert prof.planner == planner
    assert prof.params == {k: v for k, v in given.items() if k in table}
    r = run("profile", "show", "--profile", p, "--planner", planner)
    assert r.exit_code == 0, r.output
    params = yaml.safe_load(r.stdout)["planner"]["params"]
    assert params == {k: given.get(k, t.default) for k, t in table.items()}
    assert params["distance"] == "path"  # every planner takes distance: the profile's is kept
    # and a profile run with its own planner is the same as naming it
    assert load_profile(p, planner="utility").digest() == load_profile(p).digest()


def test_another_planner_refuses_a_set_param_it_does_not_take(tmp_path):
    p = tmp_path / "p.yaml"
    p.write_text("planner: {name: utility, params: {beta: 2.5}}\n")
    r = run("profile", "show", "--profile", p, "--planner", "rate", "--set", "planner.beta=3")
    one_line_error(r, "planner.params.beta", "rate")
    r = run("profile", "show", "--profile", p, "--planner", "lookahead", "--set", "planner.horizon=5")
    assert r.exit_code == 0 and yaml.safe_load(r.stdout)["planner"]["params"]["horizon"] == 5


@pytest.mark.parametrize("legacy, new", [
    ({"search": {"beta": 2.0, "sigma": 0.8, "rho": 0.7, "distance": "path", "update": "bayes", "stop": "budget",
                 "max_time_s": 900.0, "calibration": "support", "sigma_m": 0.25}, "robot": {"detect_s": 10.0},
      "sensor": {"occlusion": True}},
     {"belief": {"rho": 0.7, "update": "bayes", "calibration": "support", "sigma_m": 0.25},
      "stop": {"rule": "budget", "max_time_s": 900.0}, "robot": {"detect_s": 10.0}, "sensor": {"occlusion": True},
      "planner": {"name": "utility", "params": {"beta": 2.0, "sigma": 0.8, "distance": "path"}}}),
    ({"search": {"selection": "ahead", "horizon": 4, "beta": 3.0, "rooms": "joint"}},  # beta: not lookahead's
     {"planner": {"name": "lookahead", "params": {"horizon": 4, "rooms": "joint"}}}),
    ({"search": {"selection": "rate", "sigma_mode": "absolute", "max_looks": 50}},
     {"planner": {"name": "rate"}, "stop": {"max_looks": 50}}),
])
def test_a_legacy_profile_has_the_digest_of_its_new_format_equivalent(tmp_path, legacy, new):
    (tmp_path / "old.yaml").write_text(yaml.safe_dump(legacy))
    (tmp_path / "new.yaml").write_text(yaml.safe_dump(new))
    old, now = load_profile(tmp_path / "old.yaml"), load_profile(tmp_path / "new.yaml")
    assert old.settings() == now.settings() and old.digest() == now.digest()
    a = run("profile", "show", "--profile", tmp_path / "old.yaml", "--digest")
    b = run("profile", "show", "--profile", tmp_path / "new.yaml", "--digest")
    assert a.exit_code == b.exit_code == 0 and a.stdout == b.stdout == now.digest() + "\n"
    # --set applies to a legacy profile as to a new one
    assert load_profile(tmp_path / "old.yaml", ["belief.rho=0.6"]).digest() == \
        load_profile(tmp_path / "new.yaml", ["belief.rho=0.6"]).digest()


def test_a_legacy_profile_with_an_unknown_key_is_refused(tmp_path):
    (tmp_path / "old.yaml").write_text("search: {beta: 1.0, btea: 2.0}\n")
    r = run("profile", "show", "--profile", tmp_path / "old.yaml")
    one_line_error(r, "search.btea", "unknown key")


def test_same_effective_settings_same_digest(tmp_path):
    from objsearch.profile import read_profile_doc

    paper = load_profile("paper")
    (tmp_path / "empty.yaml").write_text("meta: {note: every value the default}\n")
    (tmp_path / "full.yaml").write_text(yaml.safe_dump(read_profile_doc("paper")[0]))
    (tmp_path / "shuffled.yaml").write_text(  # another order, ints for floats, the planner's defaults spelt out
        "stop: {max_looks: 200}\nsensor: {fov_deg: 58, d_max_m: 3.5}\n"
        "planner: {params: {sigma_mode: relative, beta: 1}, name: utility}\nbelief: {rho: 0.85}\n")
    for name in ("empty.yaml", "full.yaml", "shuffled.yaml"):
        prof = load_profile(tmp_path / name)
        assert prof.digest() == paper.digest(), name
    assert load_profile("paper", ["planner.beta=1.0", "robot.detect_s=20"]).digest() == paper.digest()
    # the default profile named and the default profile given as a file are the same settings too
    from objsearch.profile import save_profile

    save_profile(load_profile("default"), tmp_path / "d.yaml")
    assert load_profile(tmp_path / "d.yaml").digest() == load_profile("default").digest()


def _other(key, value):
    """A valid value of ``key`` other than ``value``."""
    from objsearch.planners import PLANNERS
    from objsearch.profile import _choices

    if isinstance(value, bool):
        return not value
    choices = dict(_choices())
    for entry in PLANNERS.values():
        for k, p in entry.params.items():
            if isinstance(p.kind, tuple):
                choices[f"planner.params.{k}"] = p.kind
    if key in choices:
        return next(c for c in choices[key] if c != value)
    if value is None:
        return 600.0
    if isinstance(value, int):
        return value + 1
    return value / 2 if value else 0.5


def _leaves(doc, prefix=""):
    for k, v in doc.items():
        if isinstance(v, dict):
            yield from _leaves(v, f"{prefix}{k}.")
        else:
            yield f"{prefix}{k}", v


@pytest.mark.parametrize("base, planner", [("paper", None), ("default", None), ("paper", "lookahead")])
def test_any_changed_value_changes_the_digest(base, planner):
    prof = load_profile(base, planner=planner)
    seen = {prof.digest()}
    leaves = dict(_leaves(prof.settings()))
    assert len(leaves) >= 20
    for key, value in leaves.items():
        if key == "planner.name":
            continue
        new = _other(key, value)
        text = str(new).lower() if isinstance(new, bool) else str(new)
        changed = load_profile(base, [f"{key}={text}"], planner=planner)
        assert dict(_leaves(changed.settings()))[key] == new, key
        assert changed.digest() not in seen, (key, value, new)
        seen.add(changed.digest())
    for other in planner_names():
        if other != prof.planner:
            assert load_profile(base, planner=other).digest() not in seen, other
    # meta and the profile's name are not settings
    from dataclasses import replace

    assert replace(prof, meta={"note": "x"}, name="elsewhere.yaml").digest() == prof.digest()


@pytest.mark.slow
def test_simulate_records_carry_planner_profile_and_the_show_digest(tmp_path):
    common = ["--profile", "paper", "--set", "belief.rho=0.5", "--set", "stop.max_looks=6"]
    r = run("simulate", EXAMPLE, "--placements", EXAMPLE.parent / "targets.yaml", "--targets", "cup",
            "--planner", "utility", "--planner", "rate", "--jobs", "1", *common)
    assert r.exit_code == 0, r.output
    recs = [json.loads(x) for x in r.stdout.splitlines()]
    assert recs and {x["planner"] for x in recs} == {"utility", "rate"}
    for name in ("utility", "rate"):
        d = run("profile", "show", *common, "--planner", name, "--digest")
        assert d.exit_code == 0, d.output
        mine = [x for x in recs if x["planner"] == name]
        assert mine and all(x["profile"] == "paper" and x["settings"] == d.stdout.strip() for x in mine), name
        keys = list(mine[0])
        assert keys[keys.index("planner") + 1: keys.index("planner") + 3] == ["profile", "settings"]
    digests = {x["settings"] for x in recs}
    assert len(digests) == 2  # two planners, two settings
    # a profile file: its stem is the record's profile
    p = tmp_path / "mine.yaml"
    p.write_text("planner: {name: utility, params: {beta: 2.0}}\nstop: {max_looks: 4}\n")
    r = run("simulate", EXAMPLE, "--placements", EXAMPLE.parent / "targets.yaml", "--targets", "cup", "--jobs", "1",
            "--profile", p)
    assert r.exit_code == 0, r.output
    d = run("profile", "show", "--profile", p, "--digest").stdout.strip()
    assert {(x["planner"], x["profile"], x["settings"]) for x in map(json.loads, r.stdout.splitlines())} == \
        {("utility", "mine", d)}


def test_a_planner_parameter_goes_to_the_planners_of_a_run_that_take_it(tmp_path):
    """simulate --planner utility --planner rate --set planner.beta=2: the utility episodes run with
    β = 2 (their settings digest is profile show's for utility with β = 2), the rate episodes without
    it, a note says so; a parameter none of the planners takes is an error naming it."""
    from .conftest import EXAMPLE

    base = ["simulate", str(EXAMPLE), "--placements", str(EXAMPLE.parent / "targets.yaml"), "--targets", "cup",
            "--set", "stop.max_looks=2"]
    r = CliRunner().invoke(cli, base + ["--planner", "utility", "--planner", "rate", "--set", "planner.beta=2"])
    assert r.exit_code == 0, r.output
    recs = [json.loads(x) for x in r.stdout.splitlines()]
    digest = {}
    for planner, sets in (("utility", ["planner.beta=2"]), ("rate", [])):
        args = ["profile", "show", "--digest", "--planner", planner, "--set", "stop.max_looks=2"]
        for s in sets:
            args += ["--set", s]
        digest[planner] = CliRunner().invoke(cli, args).stdout.strip()
    assert digest["utility"] != CliRunner().invoke(cli, ["profile", "show", "--digest", "--planner", "utility", "--set",
                                                          "stop.max_looks=2"]).stdout.strip()
    assert {(r["planner"], r["settings"]) for r in recs} == {("utility", digest["utility"]), ("rate", digest["rate"])}
    assert "applies to utility; rate take no 'beta'" in r.stderr
    bad = CliRunner().invoke(cli, base + ["--planner", "random", "--planner", "rate", "--set", "planner.beta=2"])
    assert bad.exit_code == 1 and "planner.params.beta: none of the planners (random, rate)" in bad.stderr


def test_every_belief_value_reaches_the_settings_and_the_digest(tmp_path):
    # each belief key given in a file (not through --set) shows in settings() and moves the digest
    paper = load_profile("paper")
    for key, value in {"rho": 0.5, "sigma_m": 0.2, "background_scale": 0.5, "calibration": "support",
                       "update": "bayes", "miss_rate": 0.3}.items():
        (tmp_path / "p.yaml").write_text(yaml.safe_dump({"belief": {key: value}}))
        prof = load_profile(tmp_path / "p.yaml")
        assert prof.settings()["belief"][key] == value and getattr(prof.config, key) == value, key
        assert prof.digest() != paper.digest(), key


def test_set_fills_a_section_the_file_leaves_empty(tmp_path):
    (tmp_path / "p.yaml").write_text("stop:\nplanner:\n  name: utility\n  params:\n")
    prof = load_profile(tmp_path / "p.yaml", ["stop.max_looks=7", "planner.beta=3"])
    assert prof.config.max_looks == 7 and prof.params == {"beta": 3.0}


def test_with_planner_keeps_the_parameters_the_other_planner_takes(tmp_path):
    (tmp_path / "p.yaml").write_text(yaml.safe_dump({"planner": {"name": "utility", "params": {
        "beta": 2.5, "distance": "path", "sigma": 0.7}}}))
    prof = load_profile(tmp_path / "p.yaml")
    assert prof.with_planner("nearest").params == {"distance": "path", "sigma": 0.7}
    assert prof.with_planner("rate").params == {"distance": "path"}
    assert prof.with_planner("utility").params == {"beta": 2.5, "distance": "path", "sigma": 0.7}
    # what a run of each planner gets: the same as --planner on the command line
    for name in ("nearest", "rate", "lookahead"):
        assert prof.with_planner(name).digest() == load_profile(tmp_path / "p.yaml", planner=name).digest(), name
