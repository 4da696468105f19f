"""Build hook for objsearch's compiled kernels; everything else is declared in pyproject.toml.

Each ``objsearch/native/<name>.c`` becomes the extension module ``objsearch.native.<name>``. They
are written against the stable C API and Python's buffer protocol only (no numpy headers, no
Cython), so building them needs nothing beyond a C compiler. They are optional: where none is
found the install still succeeds and :func:`objsearch.native.load` returns None, so the numpy /
scipy paths they speed up run instead (the tests compare the two).

Their float results are compared with the numpy / scipy paths within stated tolerances
(docs/testing.md, Tolerances), not bit for bit, so no floating-point flag is needed.
"""

from pathlib import Path

from setuptools import Extension, setup

setup(
    ext_modules=[
        Extension(f"objsearch.native.{src.stem}", [src.as_posix()], optional=True,
                  extra_compile_args=["-O2"])
        for src in sorted(Path("objsearch/native").glob("*.c"))
    ]
)
