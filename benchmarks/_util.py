"""Helpers for the benchmark scripts: run a function in a fresh process, report time and peak RSS."""

from __future__ import annotations

import multiprocessing as mp
import resource
import time


def _child(q, fn, args):
    t = time.perf_counter()
    fn(*args)
    q.put((time.perf_counter() - t, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0))


def measure(fn, *args):
    """(seconds, peak MiB) of ``fn(*args)`` in a fresh forked process (peak includes the interpreter)."""
    ctx = mp.get_context("fork")
    q = ctx.Queue()
    p = ctx.Process(target=_child, args=(q, fn, args))
    p.start()
    out = q.get()
    p.join()
    return out


def load_average(when: str) -> str:
    """One line for the report: the machine's load (other processes on the cores slow every timing)."""
    import os

    return f"load average {when}: {' '.join(f'{v:.2f}' for v in os.getloadavg())} ({os.cpu_count()} cores)"
