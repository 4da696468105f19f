"""objsearch/fileio.py: the size limit on a stream (stdin) is the same as on a file."""

from __future__ import annotations

import io
import sys

import pytest

from objsearch import fileio
from objsearch.errors import InputError


class _Stdin(io.TextIOWrapper):
    def isatty(self):
        return False


def _stdin(data: bytes):
    return _Stdin(io.BytesIO(data), encoding="utf-8")


def test_stdin_at_the_limit_is_read_and_one_byte_more_is_refused(monkeypatch):
    line = b'{"a": 1}\n'
    monkeypatch.setattr(fileio, "MAX_JSONL_BYTES", 3 * len(line))
    monkeypatch.setattr(sys, "stdin", _stdin(3 * line))
    assert fileio.read_jsonl("-") == [{"a": 1}] * 3
    monkeypatch.setattr(sys, "stdin", _stdin(3 * line + b" "))
    with pytest.raises(InputError, match="<stdin>: more than the .* limit"):
        fileio.read_jsonl("-")


def test_a_stream_above_the_limit_is_refused_not_cut(monkeypatch):
    # cut at the limit, the stream would end inside a record (or worse, at a line end, silently shorter)
    monkeypatch.setattr(fileio, "MAX_JSONL_BYTES", 18)
    with pytest.raises(InputError, match="limit"):
        fileio.read_jsonl(io.StringIO('{"a": 1}\n{"b": 2}\n{"c": 3}\n'))
