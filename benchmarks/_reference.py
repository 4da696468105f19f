"""The code before issue #18 (or any git revision), importable beside today's: the reference that
the performance scripts measure in the same run.

``reference_path(rev)`` extracts ``rev`` (git archive) into a temporary folder laid out as
installed (``objsearch``, ``objsearch_cli`` = cli/, ``objsearch_priors`` = priors/) and returns it;
put it first on PYTHONPATH of a child process to run the old code. With ``native=True`` its
compiled kernels are built in place (``setup.py build_ext --inplace``, as ``pip install`` would),
so the old code is timed as installed, not on its numpy / scipy fallbacks.
"""

from __future__ import annotations

import atexit
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: main just before the speed-ups of issue #18 landed
BEFORE_18 = "1ddd4cb"


def reference_path(rev: str = BEFORE_18, native: bool = False) -> Path:
    d = Path(tempfile.mkdtemp(prefix=f"objsearch-{rev}-"))
    atexit.register(shutil.rmtree, d, True)
    tree = d / "tree"
    tree.mkdir()
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev], check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(tree)], input=archive, check=True)
    if native and (tree / "setup.py").exists():
        subprocess.run([sys.executable, "setup.py", "-q", "build_ext", "--inplace"], cwd=tree, check=True,
                       capture_output=True)
    lib = d / "lib"
    lib.mkdir()
    for name, src in (("objsearch", "objsearch"), ("objsearch_cli", "cli"), ("objsearch_priors", "priors")):
        (lib / name).symlink_to(tree / src)
    return lib
