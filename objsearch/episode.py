"""One episode driver for every body: the simulator, a ROS robot over rosbridge, a dry run.

METHOD.md §4-5 as a loop: the belief (:class:`~objsearch.search.SearchLoop`, handed its planner)
plans a step; the body drives to the viewpoint facing each best segment in turn and runs the
detector there; the belief is told what was seen (eq. 10) and plans again, until the target is
found, the rooms are covered, or the stop rule's budget is spent::

    outcome = episode.run(loop, body, emit=print_event)

A body implements :class:`Body`. Time is the body's: the simulator's clock counts simulated robot
seconds, a real robot's counts wall-clock seconds since the episode began, so ``stop.max_time_s``
means robot time on both.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import Callable, Protocol


class NavResult(Enum):
    """How a goal ended (move_base's terminal states, as nav2_simple_commander's TaskResult)."""

    SUCCEEDED = "succeeded"
    ABORTED = "aborted"
    REJECTED = "rejected"
    PREEMPTED = "preempted"
    LOST = "lost"


@dataclass(frozen=True)
class Sighting:
    """What one look saw: whether the target was detected, how many detections there were in all,
    and the best detection of the target (class, score) when there was one."""

    detected: bool
    detections: int = 0
    best: tuple | None = None  # (class name, score in [0, 1])


class Body(Protocol):
    """What the driver needs of a robot."""

    def pose(self) -> tuple[float, float, float]:
        """(x [m], y [m], yaw [rad]) in the map frame."""

    def go_to(self, x: float, y: float, yaw: float) -> NavResult:
        """Drive to (x, y) and face ``yaw``; blocks until the goal ends."""

    def look(self) -> Sighting:
        """Run the detector where the robot stands and faces."""

    def cancel(self) -> None:
        """Stop the robot's current goal (its own goal only)."""

    def clock(self) -> float:
        """[s] of robot time since the episode began."""


@dataclass
class Outcome:
    """How an episode ended: ``found`` and where (x, y, yaw of the look that found it)."""

    found: bool
    found_at: dict | None = None
    goals: list = field(default_factory=list)  # (x, y, yaw) of every goal sent, in order


def _ignore(kind, **fields):
    pass


def run(loop, body: Body, emit: Callable = _ignore, checkpoint: Callable | None = None,
        on_look: Callable | None = None, on_plan: Callable | None = None, max_steps: int | None = None) -> Outcome:
    """Drive ``body`` through the search that ``loop`` plans; returns the :class:`Outcome`.

    ``emit(kind, **fields)`` gets every event (docs/robot.md lists them: room_covered, planned,
    skipped, unreachable, reached, looked, updated, detected, found, gave_up). ``checkpoint(found_at)``
    is called after every change of the belief (a robot saves its state there). ``on_look(loop, step,
    segment, detected, pose)`` after every look and ``on_plan(step)`` after every plan (traces, live
plots, markers); neither may stop the search. ``max_steps``: stop after that many planned steps
(a dry run plans one).

    A goal outside the map's free space is never sent; a goal the body could not reach blocks its
    viewpoint for the rest of the search. The stop rule is checked before each goal and again on
    arrival: ``max_looks`` and ``max_time_s`` of robot time (:meth:`Body.clock`) end the search
    between two segments too, and no look begins after the budget.
    """
    config = loop.config
    standable = loop.world.standable()
    outcome = Outcome(False)
    save = checkpoint or (lambda found_at=None: None)

    def spent() -> bool:
        t = body.clock()
        return loop.s.looks >= config.max_looks or (config.max_time_s is not None and t >= config.max_time_s)

    steps = 0
    while max_steps is None or steps < max_steps:
        steps += 1
        x, y, yaw = body.pose()
        done_before = set(loop.rooms_done())
        step = loop.plan(x, y, yaw, elapsed_s=body.clock())
        for room in loop.rooms_done():
            if room not in done_before:
                emit("room_covered", room=room, coverage=round(loop.coverage(room), 4))
        if step is None:
            break
        v = step.viewpoint
        emit("planned", room=step.room, viewpoint=v.id, x=v.x, y=v.y, p=v.p,
             segments=[{"q": s.q, "yaw": round(s.yaw, 6), "p": s.p} for s in step.segments])
        if on_plan is not None:
            try:
                on_plan(step)
            except Exception:  # a marker must never stop a search
                pass
        if not standable[v.row, v.col]:  # never send a goal outside the map's free space
            emit("skipped", viewpoint=v.id, reason="not in free space")
            loop.block(v.x, v.y)
            continue
        for seg in step.segments:
            if spent():
                break
            outcome.goals.append((v.x, v.y, seg.yaw))
            result = body.go_to(v.x, v.y, seg.yaw)
            if result is not NavResult.SUCCEEDED:
                emit("unreachable", viewpoint=v.id, x=v.x, y=v.y, result=result.value)
                loop.block(v.x, v.y)
                save()
                break
            emit("reached", viewpoint=v.id, segment=seg.q, yaw=round(seg.yaw, 6))
            if spent():  # the drive took what was left of the budget: no look begins after it
                break
            seen = body.look()
            emit("looked", viewpoint=v.id, segment=seg.q, detections=seen.detections, detected=bool(seen.detected))
            found = loop.looked(step, seg, bool(seen.detected))
            if found:
                outcome.found, outcome.found_at = True, {"x": v.x, "y": v.y, "yaw": round(seg.yaw, 6)}
                save(outcome.found_at)
            else:
                emit("updated", room=step.room, coverage=round(loop.coverage(step.room), 4))
                save()
            if on_look is not None:
                try:
                    on_look(loop, step, seg, bool(seen.detected), body.pose())
                except Exception:  # a plot must never stop a search
                    pass
            if found:
                if seen.best is not None:
                    emit("detected", cls=seen.best[0], score=round(float(seen.best[1]), 4))
                emit("found", **outcome.found_at, looks=loop.s.looks)
                return outcome
    else:
        return outcome  # max_steps reached: the search is not over, only this run of it
    emit("gave_up", rooms=loop.s.rooms_searched, looks=loop.s.looks)
    return outcome
