"""Episodes as tasks on Dask (``dask.distributed``): a local cluster or any running scheduler.

Each task is one episode (:class:`Job`): a world source (a generated house's seed and index, or a
world file), a placement, a planner, a seed and a start. A worker builds or loads each world once
and keeps it (:data:`WORLD_CACHE` worlds, least recently used first out): a world's map, clearance
and path graph are the expensive part, an episode the cheap one. Tasks are submitted world by world
so that a worker's consecutive tasks mostly share one world.

A generated house travels as its seed and index and is built on the worker, so a remote worker
needs only objsearch installed, not the corpus's files; a world file must be readable at the same
path on every worker (docs/performance.md has the multi-machine recipe).
"""

from __future__ import annotations

from collections import OrderedDict
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable

WORLD_CACHE = 16  #: worlds a worker keeps (a house of 8 rooms with its caches is a few MB)
SCHEDULER_TIMEOUT_S = 30.0  #: a --scheduler that has not connected and answered by then is refused


@dataclass(frozen=True)
class WorldSource:
    """Where a world comes from: a corpus entry (generated or a file) or a world + placements file."""

    key: str
    spec: object = None  # objsearch.corpus.WorldSpec
    world: str | None = None
    placements: str | None = None
    inline: tuple | None = None  # the placements themselves (sampled ones, simulate's --targets)

    @property
    def world_file(self) -> str | None:
        """The world file (None for a generated house)."""
        if self.spec is not None:
            return None if self.spec.generated else str(self.spec.world)
        return self.world

    def load(self, cache_dir=None):
        from .simulation import load_placements
        from .world import load_world

        if self.inline is not None:
            return load_world(self.world), list(self.inline)
        if self.spec is not None:
            from .corpus import default_cache

            return self.spec.load(cache_dir or default_cache())
        return load_world(self.world), load_placements(self.placements)

    def placements_only(self):
        """The placements, without building the world's rasters (the scheduler side needs no more)."""
        from .simulation import Placement, load_placements

        if self.inline is not None:
            return list(self.inline)
        spec = self.spec
        if spec is not None and spec.generated:
            from .housegen import generate_house, targets_doc

            doc = targets_doc(generate_house(spec.seed, spec.index, spec.options))
            return [Placement(p["target"], p["x"], p["y"], p["support"]) for p in doc["placements"]]
        return load_placements(spec.placements if spec is not None else self.placements)


@dataclass(frozen=True)
class Job:
    source: WorldSource
    placement: int  # index into the world's placements
    target: str
    planner: str
    seed: int
    start: str

    @property
    def id(self) -> str:
        """The episode's name in episodes.jsonl: what --resume matches on."""
        return f"{self.source.key}|{self.placement}|{self.target}|{self.planner}|{self.seed}|{self.start}"


@dataclass(frozen=True)
class Settings:
    """What every task shares: priors file, the profile (objsearch/profile.py), protocol, cameras."""

    priors: str | None
    profile: object  # Profile
    in_room: bool = False
    keep_path: bool = False
    cameras: dict | None = None  # target → ImageCamera (a real detector on images): run in this process
    #: [beyond] a memory file (objsearch/memory.py): each episode reads it and appends what it learned,
    #: so the episodes run in this process, in order
    memory: str | None = None


_WORLDS: OrderedDict = OrderedDict()
_PRIORS: dict = {}


def _world(source: WorldSource):
    if source.key in _WORLDS:
        _WORLDS.move_to_end(source.key)
        return _WORLDS[source.key]
    loaded = source.load()
    _WORLDS[source.key] = loaded
    while len(_WORLDS) > WORLD_CACHE:
        _WORLDS.popitem(last=False)
    return loaded


def _priors(path):
    if path not in _PRIORS:
        from .priors import load_priors

        _PRIORS[path] = load_priors(path)
    return _PRIORS[path]


def _start_spec(start: str):
    """A job's start as run_episode takes it: entrance, home, or an (x, y, yaw) tuple from "x,y,yaw"."""
    if start in ("entrance", "home"):
        return start
    return tuple(float(v) for v in start.split(","))


def run_job(job: Job, settings: Settings, loaded=None, priors=None) -> dict:
    """One episode, as the record benchmark writes (with its ``episode`` id and ``world`` key).

    ``loaded``: (world, placements) already in memory (a run in this process), else built from the
    job's source and kept (:data:`WORLD_CACHE`); ``priors``: loaded priors, else read once per worker."""
    from .simulation import run_episode

    world, placements = loaded if loaded is not None else _world(job.source)
    pl = placements[job.placement]
    profile = settings.profile.with_planner(job.planner)
    cameras = settings.cameras or {}
    priors = priors if priors is not None else _priors(settings.priors)
    extra = {}
    if settings.memory is not None:
        from . import memory

        house = memory_house(job.source)
        hm = memory.for_search(world, priors, pl.target, profile.config, memory.read(settings.memory)[0], house)
        extra = {"adjust": hm.adjust, "learned": {}}
    rec = run_episode(world, priors, pl, profile.config,
                      profile.make_planner(), seed=job.seed, start=_start_spec(job.start), robot=profile.robot,
                      in_room=settings.in_room, camera=cameras.get(pl.target), **extra)
    if settings.memory is not None:
        import uuid

        memory.append(settings.memory, memory.record(house, pl.target, f"{job.id}#{uuid.uuid4().hex[:12]}",
                                                     extra["learned"]))
        rec["memory_searches"] = len(hm.records)
    # after planner, as search's records have them (simulate's help lists them there)
    out = {}
    for k, v in rec.items():
        out[k] = v
        if k == "planner":
            out["profile"], out["settings"] = profile.label(), profile.digest()
    rec = out
    rec["world"] = job.source.key
    rec["start"] = job.start
    # the id does not say it (a room search starts at the entrance, as a house search may): resume
    # compares it (read_done)
    rec["protocol"] = "room" if settings.in_room else "house"
    if not settings.keep_path:
        rec.pop("path", None)
    return {"episode": job.id, **rec}


def memory_house(source: WorldSource) -> str:
    """The house's name in a memory file: ``FOLDER/STEM`` of its world file, a generated house's key."""
    from .memory import house_key

    return house_key(source.world_file) if source.world_file else source.key


def make_jobs(sources: Iterable[WorldSource], placements: dict, planners, seeds, starts) -> list[Job]:
    """Every combination, world by world (the order of the final episodes.jsonl)."""
    return [Job(src, i, pl.target, s, int(seed), start) for src in sources for start in starts for s in planners
            for i, pl in enumerate(placements[src.key]) for seed in seeds]


def run(jobs: list[Job], settings: Settings, workers: int = 1, scheduler: str | None = None,
        on_record: Callable[[dict], None] = lambda r: None, on_start: Callable[[str], None] = lambda s: None,
        ordered: bool = False, loaded: dict | None = None, priors=None, client=None) -> None:
    """Run ``jobs``; ``on_record(record)`` as each finishes: in completion order, or with ``ordered``
    in the order of ``jobs`` (a finished record waits for those before it).

    ``scheduler`` (``tcp://HOST:PORT``): an existing Dask cluster. Otherwise ``workers`` > 1 starts
    a local cluster of that many single-threaded worker processes; ``workers`` == 1 (or cameras,
    whose detectors stay in this process) runs here, with no cluster to start, on the worlds in
    ``loaded`` ({source key: (world, placements)}) and ``priors`` when given. ``client``: a client
    of ``scheduler`` already connected (:func:`connect`, checked before the caller wrote anything);
    run closes it.
    """
    if not jobs:
        if client is not None:
            client.close()
        return
    if (scheduler is None and workers <= 1) or settings.cameras or settings.memory:
        loaded = loaded or {}
        for job in jobs:
            on_record(run_job(job, settings, loaded.get(job.source.key), priors))
        return
    import logging

    from dask.distributed import Client, LocalCluster, as_completed

    # their log lines would drown the progress bar, and a stopped run's shutdown makes workers log
    # lost heartbeats with tracebacks; a task's own failure still reaches us as its exception
    # distributed sets tornado.application to ERROR on import: it logs the callbacks a stopping
    # cluster cancels ("Exception in callback ...") with their tracebacks
    for name in ("distributed", "dask", "tornado", "tornado.application", "asyncio"):
        logging.getLogger(name).setLevel(logging.CRITICAL)
    cluster = None
    if scheduler is None:
        # processes, one thread each: the search is pure Python + numpy, threads would share the GIL
        # no dashboard, and the scheduler's small HTTP server on a free port: a fixed 8787 clashes with
        # any other cluster on the machine (and warns)
        with _sigint_ignored():  # inherited by the worker processes: Ctrl-C reaches only this one, which stops them
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                                   silence_logs=logging.CRITICAL, scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                                   host="127.0.0.1")
        client = Client(cluster)
        info = client.scheduler_info()
    else:
        client, info = (client, client.scheduler_info()) if client is not None else connect(scheduler)
    on_start(f"dask: {len(info.get('workers', {}))} workers at {client.scheduler.address}")
    futures = []
    term = _exit_on_sigterm()
    try:
        futures = client.map(run_job, jobs, settings=settings, pure=False, key=[f"episode-{k}" for k in range(len(jobs))])
        index = {fut.key: k for k, fut in enumerate(futures)}
        waiting, next_k = {}, 0
        for fut in as_completed(futures):
            rec = fut.result()
            fut.release()
            if not ordered:
                on_record(rec)
                continue
            waiting[index[fut.key]] = rec
            while next_k in waiting:
                on_record(waiting.pop(next_k))
                next_k += 1
    finally:
        if futures:
            client.cancel(futures)
        client.close()
        if cluster is not None:
            cluster.close()
        term()


def connect(address: str, timeout_s: float = SCHEDULER_TIMEOUT_S):
    """(Client, scheduler_info) of the Dask scheduler at ``address``, or an InputError naming it.

    Dask's own ``timeout`` does not cover a server that accepts the connection and never answers
    (its handshake waits for ever): the connection and the first answer run in a thread that is
    given up after ``timeout_s``."""
    import threading

    from .errors import InputError

    box = {}

    def attempt():
        from dask.distributed import Client

        try:
            client = Client(address, timeout=timeout_s)
            box["ok"] = (client, client.scheduler_info())
        except Exception as exc:  # refused, unreachable, not a Dask scheduler: one line below
            box["error"] = exc

    worker = threading.Thread(target=attempt, name="objsearch-dask-connect", daemon=True)
    worker.start()
    worker.join(timeout_s + 1.0)
    if "ok" in box:
        return box["ok"]
    why = f"{type(box['error']).__name__}: {box['error']}" if "error" in box else "no answer"
    raise InputError(f"--scheduler {address}: no Dask scheduler answered within {timeout_s:g} s ({why})"[:300])


def _exit_on_sigterm():
    """SIGTERM as SystemExit(143) while a cluster runs, so that ``run``'s cleanup stops the workers
    and the command exits 143 (docs/cli.md), unless the caller handles SIGTERM itself (benchmark);
    returns the function that puts the old handler back."""
    import signal

    def terminated(signum, frame):
        raise SystemExit(128 + signum)

    try:
        previous = signal.getsignal(signal.SIGTERM)
        if previous not in (signal.SIG_DFL, None):
            return lambda: None
        signal.signal(signal.SIGTERM, terminated)
    except ValueError:  # not the main thread
        return lambda: None
    return lambda: signal.signal(signal.SIGTERM, previous)


@contextmanager
def _sigint_ignored():
    """SIGINT ignored while child processes start (a terminal's Ctrl-C goes to the whole process
    group; workers that took it would each print a traceback)."""
    import signal

    try:
        old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:  # not the main thread: nothing to do
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


def _episode_record(rec: dict) -> None:
    from .benchmark import check_record

    if not isinstance(rec.get("episode"), str):
        raise KeyError("episode")
    check_record(rec)


def read_done(path: Path, wanted: set[str], digests: dict[str, str] | None = None,
              protocol: str | None = None) -> dict[str, dict]:
    """Episodes already in a (possibly interrupted) episodes.jsonl, by id, for ``--resume``.

    :func:`objsearch.fileio.read_log`'s rule, tune-beta's too: a cut last line is dropped, a damaged
    line anywhere else is an InputError naming the file and line; every record is checked as input
    (:func:`objsearch.benchmark.check_record`). Resume never deletes a record: one that is not in
    ``wanted`` (another world, planner, seed or start), or whose settings digest is not the one of
    ``digests`` ({planner: digest}) for its planner, or whose ``protocol`` is not ``protocol``
    (``room`` or ``house``; a record written before 0.4.0 has none and is taken as it is), makes it
    refuse, naming the line.
    """
    from .errors import InputError
    from .fileio import read_log

    done = {}
    for line, rec in read_log(path, _episode_record):
        if rec["episode"] not in wanted:
            raise InputError(f"{path}: line {line}: episode {rec['episode']!r} is not one of this run's (other "
                             "worlds, placements, planners, seeds or starts): resume with the run's own options, or "
                             "write to another -o"[:400])
        want = (digests or {}).get(rec["planner"])
        if want is not None and rec["settings"] != want:
            raise InputError(f"{path}: line {line}: settings: {rec['settings']} is not this run's {want} for planner "
                             f"{rec['planner']} (another profile or --set): resume with the same settings, or write "
                             "to another -o")
        if protocol is not None and rec.get("protocol", protocol) != protocol:
            raise InputError(f"{path}: line {line}: protocol: {rec['protocol']} is not this run's {protocol} "
                             "(another --protocol): resume with the same protocol, or write to another -o")
        done[rec["episode"]] = rec
    return done
