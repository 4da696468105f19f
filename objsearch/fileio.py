"""Small I/O helpers shared by every module: atomic writes, YAML and JSON Lines."""

from __future__ import annotations

import contextlib
import json
import math
import os
import sys
import tempfile
from pathlib import Path
from typing import IO, Any, Iterator

import yaml

from .errors import InputError, MissingFileError, OutputExistsError


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, overwrite: bool = True) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` only on success.

    A reader never sees half a file and a failed command leaves nothing behind.
    """
    path = Path(path)
    if not overwrite and path.exists():
        raise OutputExistsError(f"{path}: exists (use --overwrite to replace it)")
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp" + path.suffix, dir=path.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp_path, 0o666 & ~umask)  # mkstemp makes 0600; outputs get the user's usual mode
    try:
        yield tmp_path
        os.replace(tmp_path, path)
    finally:
        if tmp_path.exists():
            tmp_path.unlink()


@contextlib.contextmanager
def atomic_text(path: str | os.PathLike, overwrite: bool = True) -> Iterator[IO[str]]:
    """Open a text file for writing that appears at ``path`` only when the block succeeds."""
    with atomic_path(path, overwrite=overwrite) as tmp:
        with open(tmp, "w", encoding="utf-8", newline="\n") as fh:
            yield fh


def read_yaml_mapping(path: str | os.PathLike, what: str = "file") -> dict:
    """Read a YAML file that must hold a mapping; errors name the file."""
    path = Path(path)
    if not path.is_file():
        raise MissingFileError(f"{path}: {what} not found")
    try:
        with open(path, encoding="utf-8") as fh:
            doc = yaml.safe_load(fh)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" (line {mark.line + 1})" if mark is not None else ""
        raise InputError(f"{path}: not valid YAML{where}") from None
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a text file") from None
    if not isinstance(doc, dict):
        raise InputError(f"{path}: expected a YAML mapping at the top level, got {type(doc).__name__}")
    return doc


def _clean(obj: Any) -> Any:
    """Make numpy scalars and tuples JSON-friendly; NaN/inf become null (JSON has neither)."""
    import numpy as np

    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [_clean(v) for v in obj.tolist()]
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.floating, float)):
        f = float(obj)
        return f if math.isfinite(f) else None
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def dumps_record(record: dict) -> str:
    """One JSON Lines record, keys in insertion order, no trailing newline."""
    return json.dumps(_clean(record), separators=(",", ":"), allow_nan=False)


def read_jsonl(source: str | os.PathLike | IO[str], what: str = "records") -> list[dict]:
    """Read JSON Lines from a path or ``-`` (stdin); a single JSON array/document also works.

    Errors name the source and the line.
    """
    if source == "-" or source is None:
        name, text = "<stdin>", sys.stdin.read()
    elif hasattr(source, "read"):
        name, text = getattr(source, "name", "<stream>"), source.read()
    else:
        p = Path(source)
        if not p.is_file():
            raise MissingFileError(f"{p}: {what} file not found")
        name, text = str(p), p.read_text(encoding="utf-8")
    stripped = text.strip()
    if stripped.startswith("["):
        try:
            doc = json.loads(stripped)
        except json.JSONDecodeError as exc:
            raise InputError(f"{name}: line {exc.lineno}: not valid JSON ({exc.msg})") from None
        records = doc
    else:
        records = []
        for lineno, line in enumerate(text.splitlines(), 1):
            if not line.strip():
                continue
            try:
                records.append(json.loads(line))
            except json.JSONDecodeError as exc:
                raise InputError(f"{name}: line {lineno}: not valid JSON ({exc.msg})") from None
    for i, rec in enumerate(records, 1):
        if not isinstance(rec, dict):
            raise InputError(f"{name}: record {i}: expected a JSON object")
    return records
