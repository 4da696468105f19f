"""Compiled kernels (``objsearch/native/*.c``, built by ``setup.py`` when a C compiler is there).

A kernel stands in for a numpy / scipy path that stays in the library as the reference: callers
ask :func:`load` and fall back to that path when it returns None. ``OBJSEARCH_NATIVE=0`` makes
:func:`load` return None (to run or time the reference path); ``OBJSEARCH_REQUIRE_NATIVE=1``
makes a kernel that failed to build an error instead of a silent fallback (CI sets it).
"""

from __future__ import annotations

import importlib
import os
from types import ModuleType


def load(name: str) -> ModuleType | None:
    """The compiled module ``objsearch.native.<name>``, or None where it is not built or disabled."""
    if os.environ.get("OBJSEARCH_NATIVE", "1") == "0":
        return None
    try:
        return importlib.import_module(f"{__name__}.{name}")
    except ImportError:
        if os.environ.get("OBJSEARCH_REQUIRE_NATIVE") == "1":
            raise
        return None
