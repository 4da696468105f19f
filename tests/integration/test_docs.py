"""Every shell block of README.md and docs/*.md (```bash, ```sh, ```console) as a user types it
(issue #29).

Each block is checked three ways: ``bash -n`` (it parses as written), every ``objsearch`` command
it names exists and takes every option the block gives it (click's own parser, and ``--help``
exits 0), and every repository file it reads exists. Then it runs, with ``bash -e -o pipefail``, in
a copy of the repository (its ``out/``, ``figures/``, ``docs/figures/`` are the copy's), unless the
tables below say otherwise, each with its reason:

- :data:`NOT_RUN`: blocks that need what a test machine lacks (a robot, root, a cluster, model
  downloads); they are still parsed and their commands checked.
- :data:`REWRITES`: the few words of a block that cannot run inside a test (installing into a
  fresh virtual environment, the whole suite), replaced by ``:``.
- :data:`SLOW`: benchmarks. Marked ``slow``; they run with the sizes the block's own flags reduce
  (``--houses 1``), or, where no flag makes them small, are only checked.

Commands quoted in the prose (`` `objsearch ...` `` code spans) are fragments more often than not:
they are checked as a block's commands are, not run.

A new block in the docs runs by default: the tables name exceptions, never silently.
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCS = [ROOT / "README.md"] + sorted((ROOT / "docs").glob("*.md"))
SHELLS = ("bash", "sh", "console", "shell")

#: (file, a text the block contains): why it is not run
NOT_RUN = {
    ("docs/robot.md", "objsearch sim-robot"): "two terminals: a simulated robot that serves until stopped and a "
                                              "search against it (tests/integration/test_robot.py runs the pair)",
    ("docs/robot.md", "setup_ros1.sh"): "needs root, apt-get and the ROS 1 archives of ../shared/vendor; "
                                        "tests/integration/test_ros1.py runs that stack",
    ("docs/performance.md", "dask scheduler"): "needs a Dask scheduler and workers on other machines",
    ("docs/detector.md", "objsearch detect"): "needs a YOLO model file and camera frames (downloads)",
    ("docs/detector.md", "yolo export"): "needs ultralytics and the yolov8n.pt weights (downloads)",
    ("README.md", "--index-url https://download.pytorch.org/whl/cpu"): "downloads torch from PyTorch's index",
    ("docs/own-house.md", "objsearch serve-robot"): "needs a robot (or sim-robot serving in another terminal) "
                                                   "behind rosbridge; tests/integration/test_robot.py runs the pair",
}
#: (file, a text the block contains): [(words as written, what runs instead, why)]
REWRITES = {
    ("README.md", "python3 -m venv .venv"): [
        ("python3 -m venv .venv && . .venv/bin/activate && pip install -e . && ", "",
         "the test runs in the installed environment; a fresh one needs the package index"),
        ("pip install torch==2.13.0 -e '.[test,detect]' && pytest -W error", ":",
         "the whole suite, of which this test is a part"),
    ],
    ("README.md", "--planner rate --planner random"): [
        ("--planner rate --planner random --seeds 1", "--planner rate --seeds 1 --targets cup",
         "random, from home, drives the whole house for each of the 18 placements: minutes on one core; "
         "the command as written is checked, and rate runs it on the cup's 3 placements (a minute of "
         "CI's 20 on all 18)"),
    ],
}
#: (file, a text the block contains): the block's own flags that make it small, or why it is only
#: checked (each reduced run costs 10-25 s on one core; the file stays within about 2 minutes)
SLOW = {
    ("docs/results.md", "-o docs/figures/corpus_room_paper"): {"--houses": "1", "--jobs": "1"},
    ("docs/results.md", "-o docs/figures/corpus_room "): "the same command as corpus_room_paper's (run above) "
                                                        "with five planners: 2 min even at --houses 1",
    ("docs/results.md", "-o docs/figures/real_room"): "the real houses' test split: three houses of 18 "
                                                      "placements, no flag makes it small",
    ("docs/results.md", "-o docs/figures/real_house"): "the real houses' test split from home: no flag makes "
                                                       "it small",
    ("docs/tuning.md", "objsearch tune-beta"): "17 betas x 18 placements x 4 seeds; --betas and --seeds are "
                                              "the fit itself, not its size",
    ("docs/memory.md", "benchmarks/lived_in.py"): "sequences of 20 searches per house, target and p_stay, with "
                                                 "and without memory: minutes even at --houses 1",
    # 28 IPA maps take about 5 minutes; one map shows the script runs
    ("docs/world-init.md", "benchmarks/segmentation.py"): {"--maps": "Freiburg52_scan"},
}
#: words of the docs that stand for a command: ``objsearch COMMAND --help``
PLACEHOLDERS = {"COMMAND"}
#: commands the docs name that cli/main.py may not register yet: checked once it does
UNREGISTERED: dict = {}
#: options that take a path the command writes: what follows them need not exist
OUTPUT_OPTS = {"-o", "--output", "--plot", "--report", "--state", "--summary", "--memory", "--save"}
#: repository files a block may read
REPO_PATH = re.compile(r"^(examples|tests|corpora|priors|benchmarks)/\S+\.(py|sh|yaml|json|pgm)$")


@dataclass(frozen=True)
class Block:
    doc: str  # path relative to the repository
    line: int
    text: str

    @property
    def id(self):
        return f"{self.doc}:{self.line}"

    def named(self, table) -> bool:
        return any(doc == self.doc and needle in self.text for doc, needle in table)

    def entry(self, table):
        """The value of the first key of ``table`` that names this block, else None."""
        return next((v for (doc, needle), v in table.items() if doc == self.doc and needle in self.text), None)


def blocks() -> list[Block]:
    out = []
    fence = re.compile(r"^```(\w*)[ \t]*\n(.*?)^```", re.S | re.M)
    for path in DOCS:
        text = path.read_text(encoding="utf-8")
        for m in fence.finditer(text):
            if m.group(1) in SHELLS:
                body = m.group(2)
                if m.group(1) == "console":  # the commands only: "$ " lines, not what they print
                    body = "".join(ln[2:] + "\n" for ln in body.splitlines() if ln.startswith("$ "))
                out.append(Block(str(path.relative_to(ROOT)), text[: m.start()].count("\n") + 1, body))
    return out


BLOCKS = blocks()


def commands(text: str) -> list[list[str]]:
    """The simple commands of a block: its lines joined at backslashes, comments dropped, split at
    pipes, ``&&``, ``||``, ``;``, ``&`` and redirections (a redirection's target is dropped)."""
    out = []
    for line in text.replace("\\\n", " ").splitlines():
        lex = shlex.shlex(line, posix=True, punctuation_chars=True)
        lex.whitespace_split = True
        lex.commenters = "#"
        cur, skip = [], False
        for tok in lex:
            if tok in {"|", "&&", "||", ";", "&", ";;"}:
                out.append(cur)
                cur = []
            elif set(tok) <= set("<>&"):
                skip = True  # the next word is a redirection's file
            elif skip:
                skip = False
            else:
                cur.append(tok)
        out.append(cur)
    return [c for c in out if c]


def _objsearch_argv(cmd):
    """The arguments after ``objsearch`` of a command that runs it (through ``nice``, ``env`` or
    variable assignments), else None."""
    i = 0
    while i < len(cmd) and (re.match(r"^\w+=", cmd[i]) or cmd[i] in ("env", "nice", "time")):
        i += 3 if cmd[i] == "nice" and i + 1 < len(cmd) and cmd[i + 1] == "-n" else 1
    return cmd[i + 1:] if i < len(cmd) and cmd[i] == "objsearch" else None


@pytest.fixture(scope="module")
def repo_copy(tmp_path_factory):
    """The repository without .git, virtual environments and build outputs: the blocks' outputs
    (``out/``, ``docs/figures/``, ``houses/``) land in it, never in the checkout."""
    dest = tmp_path_factory.mktemp("docs") / "repo"
    skip = shutil.ignore_patterns(".git", ".venv", "venv", "build", "out", "__pycache__", "*.egg-info", "node_modules",
                                  ".pytest_cache", ".hypothesis")
    shutil.copytree(ROOT, dest, ignore=skip, symlinks=True)
    return dest


def _env():
    """The test's environment with its interpreter's scripts first on PATH (``objsearch``)."""
    env = dict(os.environ, MPLBACKEND="Agg")
    env["PATH"] = os.pathsep.join([str(Path(sys.executable).parent), env.get("PATH", "")])
    return env


GLOBAL_FLAGS = ("-q", "-v", "--quiet", "--verbose", "--debug")


def check_objsearch(argv, where):
    """The ``objsearch`` command ``argv`` names exists (``--help`` exits 0) and takes every option
    given; a word of :data:`PLACEHOLDERS` or a command of :data:`UNREGISTERED` ends the check."""
    import click
    from click.testing import CliRunner

    from objsearch_cli.main import cli

    argv = [a for a in argv if a not in GLOBAL_FLAGS]  # they may stand anywhere (docs/cli.md)
    # the command the words name, as click resolves it (``probmap`` is a group and a command)
    cmd, rest, path = cli, argv, []
    while isinstance(cmd, click.Group) and rest and rest[0] != "--help":
        if rest[0] in PLACEHOLDERS or (rest[0] in UNREGISTERED and rest[0] not in cli.commands):
            return
        try:
            name, cmd, rest = cmd.resolve_command(click.Context(cmd), rest)
        except click.UsageError as exc:
            pytest.fail(f"{where}: objsearch {' '.join(argv[:len(path) + 1])}: {exc}")
        path += [name] if name else []
    h = CliRunner().invoke(cli, path + ["--help"])
    assert h.exit_code == 0, f"{where}: objsearch {' '.join(path)} --help: {h.output}"
    known = {o for p in cmd.params for o in (*p.opts, *p.secondary_opts)} | {"--help"}
    for word in rest:
        if word.startswith("-") and word != "-" and not re.match(r"^-?\d", word):
            assert word.split("=", 1)[0] in known, f"{where}: objsearch {' '.join(path)} has no option {word}"


@pytest.mark.parametrize("block", BLOCKS, ids=[b.id for b in BLOCKS])
def test_block_parses_and_names_real_commands_options_and_files(block):
    r = subprocess.run(["bash", "-n"], input=block.text, capture_output=True, text=True)
    assert r.returncode == 0, f"{block.id}: not valid shell: {r.stderr}"
    for cmd in commands(block.text):
        for i, word in enumerate(cmd):
            if REPO_PATH.match(word) and (i == 0 or cmd[i - 1] not in OUTPUT_OPTS):
                assert (ROOT / word).exists(), f"{block.id}: {word} does not exist"
        argv = _objsearch_argv(cmd)
        if argv is not None:
            check_objsearch(argv, block.id)


def inline_commands():
    """The ``objsearch ...`` code spans of the docs' prose (outside fenced blocks): (where, text)."""
    out = []
    for path in DOCS:
        text = re.sub(r"^```.*?^```", lambda m: "\n" * m.group(0).count("\n"), path.read_text(encoding="utf-8"),
                      flags=re.S | re.M)
        for m in re.finditer(r"`(objsearch [^`]+)`", text):
            line = text.count("\n", 0, m.start()) + 1
            out.append((f"{path.relative_to(ROOT)}:{line}", m.group(1).replace("\n", " ")))
    return out


INLINE = inline_commands()


@pytest.mark.parametrize("where, text", INLINE, ids=[w for w, _ in INLINE])
def test_inline_command_names_a_real_command_and_options(where, text):
    """A command quoted in a sentence is checked as a block's are, not run (it is often a fragment)."""
    for cmd in commands(text):
        argv = _objsearch_argv(cmd)
        if argv is not None:
            check_objsearch(argv, where)


def _runnable(block):
    text = block.text
    for old, new, _why in block.entry(REWRITES) or ():
        assert old in text, f"{block.id}: REWRITES names words the block no longer has: {old!r}"
        text = text.replace(old, new)
    return text


def _run(block, text, repo_copy):
    r = subprocess.run(["bash", "-e", "-o", "pipefail", "-c", text], cwd=repo_copy, env=_env(),
                       capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, f"{block.id}: exit {r.returncode}\n{text}\n{r.stderr[-3000:]}"


FAST = [b for b in BLOCKS if not b.named(NOT_RUN) and not b.named(SLOW)]


@pytest.mark.parametrize("block", FAST, ids=[b.id for b in FAST])
def test_block_runs_as_written(block, repo_copy):
    _run(block, _runnable(block), repo_copy)


SMALL = [b for b in BLOCKS if isinstance(b.entry(SLOW), dict)]


@pytest.mark.slow
@pytest.mark.parametrize("block", SMALL, ids=[b.id for b in SMALL])
def test_benchmark_block_runs_at_a_reduced_size(block, repo_copy):
    """A benchmark block with the block's own size flags turned down (``--houses 1``), the rest
    as written."""
    text = _runnable(block)
    for opt, value in block.entry(SLOW).items():
        assert re.search(rf"{opt}[ =]\S+", text), f"{block.id}: SLOW reduces {opt}, which the block no longer has"
        text = re.sub(rf"{opt}[ =]\S+", f"{opt} {value}", text)
    _run(block, text, repo_copy)


def test_every_exception_names_a_block_and_a_reason():
    """The tables name blocks that exist (an exception for a block that is gone hides nothing
    but rots), and every block is run, reduced, or not run for a stated reason."""
    for table in (NOT_RUN, REWRITES, SLOW):
        for doc, needle in table:
            assert any(b.named({(doc, needle): 0}) for b in BLOCKS), f"no block of {doc} contains {needle!r}"
    assert all(isinstance(why, str) and why for why in NOT_RUN.values())
    for name in UNREGISTERED:
        assert any(f"objsearch {name}" in text for _, text in INLINE) or any(f"objsearch {name}" in b.text for b in BLOCKS)
    assert all(isinstance(v, dict) or (isinstance(v, str) and v) for v in SLOW.values())
    assert len(BLOCKS) >= 10 and {b.doc for b in BLOCKS} >= {"README.md", "docs/results.md", "docs/corpus.md"}
