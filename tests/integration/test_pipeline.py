"""The README's pipeline and ``objsearch search`` give the same heat map (issue #29): every command
that computes a map takes the same profile with the same default (the shipped ``default``), and
``--profile paper`` on both gives eq. (2) as written, again the same on both. The goal lists hold
quaternions of the exact yaw (issue #29, item 4)."""

from __future__ import annotations

import json
import math
import re
import shlex
import subprocess
import sys

import numpy as np
import pytest
import yaml

from ..conftest import ROOT

pytestmark = pytest.mark.slow


def _readme_commands() -> tuple[list[str], str]:
    """(the pipeline's commands from ``objsearch probmap`` to ``objsearch plot``, the quick start's
    ``objsearch search``), as README.md writes them: continuation lines joined, comments dropped."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```bash\n(.*?)```", text, re.S)
    lines = []
    for block in blocks:
        joined = re.sub(r"\\\n\s*", " ", block)
        lines += [re.sub(r"\s+#.*$", "", line).strip() for line in joined.splitlines()]
    pipeline = [cmd for cmd in lines if cmd.startswith(("objsearch probmap ", "objsearch viewpoints generate ",
                                                          "objsearch plot "))]
    assert [c.split()[1] for c in pipeline] == ["probmap", "viewpoints", "plot"], pipeline
    assert "objsearch goals -" in pipeline[1] and "viewpoints select" in pipeline[1]
    quick = [m.group(0) for line in lines for m in [re.search(r"objsearch search [^&|;]*", line)] if m]
    assert quick, "README.md: no `objsearch search` in the quick start"
    return pipeline, quick[0].strip()


def _with_profile(cmd: str, profile: str | None) -> str:
    """``cmd`` with ``--profile P`` on every objsearch command of it that computes a map or selects."""
    if profile is None:
        return cmd
    out = []
    for part in re.split(r"(\|)", cmd):
        words = part.split()
        if len(words) > 1 and words[0] == "objsearch" and words[1] in ("probmap", "viewpoints", "plot", "search"):
            part = part.rstrip() + f" --profile {profile} "
        out.append(part)
    return "".join(out)


def _sh(cmd: str, cwd) -> subprocess.CompletedProcess:
    script = f'set -eo pipefail\nobjsearch() {{ {shlex.quote(sys.executable)} -m objsearch_cli.main "$@"; }}\n{cmd}\n'
    r = subprocess.run(["bash", "-c", script], cwd=cwd, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, f"{cmd}\n{r.stderr[-2000:]}"
    return r


def _run_both(tmp_path, profile):
    """Run the README's pipeline and its quick start's search in ``tmp_path`` (examples/ and priors/
    linked there, so the commands run as written), with --profile ``profile`` added if given."""
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    (tmp_path / "priors").symlink_to(ROOT / "priors")
    pipeline, quick = _readme_commands()
    outs = [_sh(_with_profile(cmd, profile), tmp_path) for cmd in pipeline]
    _sh(_with_profile(quick, profile), tmp_path)
    return outs


def _check_goals(goals, segments=8):
    """Each goal's quaternion is of the exact yaw: a unit quaternion, the yaw recovered from it,
    and the yaw is the segment's (2 pi q / Q wrapped to [-pi, pi)), each within 1e-12."""
    from objsearch.visibility import SensorModel

    yaws = SensorModel(segments=segments).segment_yaws()
    assert goals
    for g in goals:
        assert g["qz"] ** 2 + g["qw"] ** 2 == pytest.approx(1.0, abs=1e-12)
        assert g["yaw"] == pytest.approx(float(yaws[g["segment"]]), abs=1e-12)
        back = 2 * math.atan2(g["qz"], g["qw"])
        assert abs((back - g["yaw"] + math.pi) % (2 * math.pi) - math.pi) < 1e-12


def _maps(d):
    from objsearch.probmap import load_probmap

    return load_probmap(d / "cup.yaml"), load_probmap(d / "out" / "cup.yaml")


@pytest.mark.parametrize("profile", [None, "paper"])
def test_readme_pipeline_and_search_give_the_same_map(tmp_path, profile):
    outs = _run_both(tmp_path, profile)
    pipe, search = _maps(tmp_path)
    assert pipe.room == search.room == "kitchen"  # the heat map's first room, eq. (1)
    assert pipe.ranked_rooms[0].room_id == search.ranked_rooms[0].room_id
    a, b = np.load(tmp_path / "cup.npy"), np.load(tmp_path / "out" / "cup.npy")
    assert a.shape == b.shape and np.abs(a - b).max() <= 1e-12
    assert (tmp_path / "figures" / "cup.png").exists()
    # the goal lists: the pipeline's (objsearch goals on stdout) and the search's goals.yaml
    piped = yaml.safe_load(outs[1].stdout)["goals"]
    searched = yaml.safe_load((tmp_path / "out" / "goals.yaml").read_text())["goals"]
    _check_goals(piped)
    _check_goals(searched)
    selection = json.loads((tmp_path / "selection.json").read_text())
    assert len(piped) == len(selection["best_segments"])
    if profile is None:
        # the default profile's rate planner: one pose, the next look (README, docs/formats.md)
        assert len(piped) == 1 and len(searched) == 1 and selection.get("selection") == "rate"
    else:
        # the paper's eq. (7)-(9): one pose per best segment of V*, all at V*
        assert "selection" not in selection and len({(g["x"], g["y"]) for g in piped}) == 1
        assert len({(g["x"], g["y"]) for g in searched}) == 1


def test_paper_profile_changes_the_map(tmp_path):
    """--profile paper (eq. (2) as written) gives another map than the default (calibrated)."""
    d1, d2 = tmp_path / "d", tmp_path / "p"
    d1.mkdir(), d2.mkdir()
    (d1 / "examples").symlink_to(ROOT / "examples")
    (d2 / "examples").symlink_to(ROOT / "examples")
    probmap = _readme_commands()[0][0]
    _sh(probmap, d1)
    _sh(_with_profile(probmap, "paper"), d2)
    a, b = np.load(d1 / "cup.npy"), np.load(d2 / "cup.npy")
    assert a.shape == b.shape and np.abs(a - b).max() > 1e-6
    # the same map as --set belief.calibration=none on the default profile (their other belief settings agree)
    _sh(probmap.replace("-o cup.yaml", "-o none.yaml") + " --set belief.calibration=none", d1)
    assert np.abs(np.load(d1 / "none.npy") - b).max() <= 1e-12


def test_scored_yaws_are_exact_and_a_goal_facing_minus_pi_is_a_unit_quaternion(tmp_path):
    """Records carry each segment's yaw unrounded (round(-pi, 6) made qw = -1.7e-07), and goals
    take their quaternion from it."""
    from click.testing import CliRunner

    from objsearch.visibility import SensorModel
    from objsearch_cli.main import cli

    from ..conftest import EXAMPLE

    def run(*args, input=None):
        r = CliRunner().invoke(cli, [str(a) for a in args], input=input, catch_exceptions=False)
        assert r.exit_code == 0, r.output
        return r.stdout

    pm = tmp_path / "cup.yaml"
    run("probmap", EXAMPLE, "--target", "cup", "-o", pm)
    scored = run("viewpoints", "score", pm, "-", input=run("viewpoints", "generate", pm, "--seed", 1))
    yaws = SensorModel().segment_yaws()
    recs = [json.loads(line) for line in scored.splitlines()]
    assert all(s["yaw"] == float(yaws[s["q"]]) for r in recs for s in r["segments"])
    best = recs[0]
    sel = {"best": best, "best_segments": [s for s in best["segments"] if s["q"] == 4]}  # yaw -pi
    goals = yaml.safe_load(run("goals", "-", input=json.dumps(sel) + "\n"))["goals"]
    assert goals[0]["yaw"] == -math.pi and goals[0]["qz"] == -1.0 and abs(goals[0]["qw"]) < 1e-16
    _check_goals(goals)
