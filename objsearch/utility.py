"""Utility and selection, METHOD.md §4: eq. (7) U(V), eq. (8) V*, eq. (9) best segments θ*."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import InputError
from .viewpoints import Segment, Viewpoint

DEFAULT_BETA = 1.0  # Shubina & Tsotsos 2010, the paper's source for eq. (7)
DEFAULT_SIGMA = 0.9  # best segments: p(θ_q) > σ · max_q p(θ_q) (relative mode)
SIGMA_MODES = ("relative", "absolute")

#: significant digits on which the search compares scores when it picks a best (:func:`tie_key`):
#: float noise is ~1e-16 relative, 7 orders of magnitude below what 9 digits resolve (1e-9 to
#: 1e-8 relative), and two genuinely different viewpoints or segments differ by far more
TIE_DIGITS = 9


def tie_key(values):
    """``values`` rounded to :data:`TIE_DIGITS` significant digits: the key every choice of a best
    among floats ranks on (eq. (8)'s V*, eq. (9)'s θ* and their order, the rate selection's best
    segment), with the index (lower viewpoint id, lower segment q) as the next key.

    Why: a score is a sum or product of many floats, and its last bits depend on the order of the
    additions, which a library (BLAS, scipy's filters, numpy's pairwise sum) picks by CPU, version
    or array size. Compared raw, two viewpoints or segments that tie mathematically (a symmetric
    room, overlapping sectors that see the same cells) are ordered by that noise, and a search takes
    a different path on another machine. Rounded, scores that agree to ~1e-9 relative are equal
    and the tie goes to the lower index on every machine. Rounding is decimal (Python's correctly
    rounded ``%e`` formatting), so the key itself is the same everywhere; ±inf and nan pass through.
    Two values can still straddle a rounding boundary, but only where noise lands within ~1e-16 of
    one (a chance of ~1e-7 per near-tie), not whenever they are within noise of each other.

    A float for a scalar, an array of the same shape for an array.

    Examples
    --------
    >>> tie_key(0.1 + 0.2) == tie_key(0.3), 0.1 + 0.2 == 0.3
    (True, False)
    >>> tie_key(1.0) > tie_key(1.0 - 1e-6)
    True
    """
    a = np.asarray(values, dtype=float)
    fmt = f"{{:.{TIE_DIGITS - 1}e}}"
    out = np.array([float(fmt.format(v)) for v in a.ravel().tolist()], dtype=float).reshape(a.shape)
    return float(out) if a.ndim == 0 else out


def tie_argmax(values: np.ndarray, axis: int = -1) -> np.ndarray:
    """``values.argmax(axis)`` on :func:`tie_key`'s rounded values: the lowest index among those
    that tie with the maximum to :data:`TIE_DIGITS` significant digits."""
    return np.asarray(tie_key(values)).argmax(axis=axis)


def utility(p_v: np.ndarray, d_m: np.ndarray, beta: float, d_floor_m: float) -> np.ndarray:
    """Eq. (7): U(V) = p(o_τ | V) · (1 + β / d(V)).

    ``d(V)`` is clamped below at ``d_floor_m`` (one map cell) so that a viewpoint under the robot
    (d = 0) has a large but finite utility; an unreachable viewpoint (d = inf) gets U = −inf and
    is never selected.
    """
    p_v = np.asarray(p_v, dtype=float)
    d = np.maximum(np.asarray(d_m, dtype=float), d_floor_m)
    u = p_v * (1.0 + beta / d)
    return np.where(np.isfinite(d), u, -np.inf)


def segment_rates(viewpoints: list[Viewpoint], distances_m: np.ndarray, speed_mps: float, turn_radps: float,
                  look_s: float, yaw: float | None = None, weight: float = 1.0) -> np.ndarray:
    """[beyond] The rate selection's score of every segment of every viewpoint, shape (V, Q):

        rate(V, θ_q) = M(θ_q) / (d(V) / v + |ψ_q − ψ| / ω + t_look),   M(θ_q) = Σ_{P ∈ S(θ_q)} p(o_τ | P),

    probability per second; M is eq. (6)'s mean × |S(θ_q)| (times ``weight``), ``yaw`` ψ the robot's
    heading [rad] (None: no turning cost). Unreachable viewpoints and empty segments get −inf.
    """
    if not viewpoints:
        return np.zeros((0, 0))
    if any(v.p is None for v in viewpoints):
        raise InputError("viewpoints: not scored (run `objsearch viewpoints score` first)")
    if not (speed_mps > 0 and turn_radps > 0 and look_s >= 0):
        raise InputError(f"robot: speed and turning rate must be > 0 and the time per look >= 0, got "
                         f"{speed_mps}, {turn_radps}, {look_s}")
    from .visibility import wrap_angle

    q = len(viewpoints[0].segments)
    for v in viewpoints:
        if len(v.segments) != q or not q:
            raise InputError(f"viewpoints: viewpoint {v.id} has {len(v.segments)} segments where viewpoint "
                             f"{viewpoints[0].id} has {q}: every viewpoint needs the same segments, one sensor's")
    mass = weight * np.array([[s.p * s.cells for s in v.segments] for v in viewpoints], dtype=float)
    yaws = np.array([s.yaw for s in viewpoints[0].segments])
    turn = np.zeros_like(mass) if yaw is None else np.abs(wrap_angle(yaws[None, :] - yaw))
    seconds = np.asarray(distances_m, dtype=float)[:, None] / speed_mps + turn / turn_radps + look_s
    with np.errstate(invalid="ignore"):
        return np.where(np.isfinite(seconds) & (mass > 0), mass / seconds, -np.inf)


def rate_order(viewpoints: list[Viewpoint], rate: np.ndarray) -> tuple[list[int], np.ndarray, np.ndarray]:
    """Viewpoints by their best segment's rate (:func:`segment_rates`), highest first:
    ``(order, best q per viewpoint, its rate)``. Rates equal to :data:`TIE_DIGITS` significant
    digits (:func:`tie_key`) tie: the best segment is then the lower q, the order the lower id."""
    best_q = tie_argmax(rate, axis=1)
    best_r = rate[np.arange(len(viewpoints)), best_q]
    key = tie_key(best_r)
    return sorted(range(len(viewpoints)), key=lambda k: (-key[k], viewpoints[k].id)), best_q, best_r


def euclidean_distances(viewpoints: list[Viewpoint], x: float, y: float) -> np.ndarray:
    return np.array([math.hypot(v.x - x, v.y - y) for v in viewpoints])


def path_distances(viewpoints: list[Viewpoint], distance_field) -> np.ndarray:
    """d(V) as the path length [m] on the grid, read from a geodesic distance field."""
    return np.array([distance_field[v.row, v.col] for v in viewpoints], dtype=float)


@dataclass(frozen=True)
class Selection:
    """The outcome of eq. (7)–(9): every viewpoint's utility, V*, and its best segments θ*."""

    ranking: tuple[tuple[Viewpoint, float, float], ...]  # (viewpoint, d [m], U), best first
    best: Viewpoint | None
    best_segments: tuple[Segment, ...]


def best_segments(v: Viewpoint, sigma: float, mode: str = "relative") -> tuple[Segment, ...]:
    """Eq. (9): θ* = {θ_q of V* : p(θ_q) > σ}, in visiting order (highest probability first).

    ``relative`` (default): the threshold is σ · max_q p(θ_q), so σ ∈ (0, 1] is scale-free and the
    best segment is always kept. ``absolute``: the paper's literal rule, p(θ_q) > σ.

    Ties: probabilities and the threshold are compared on :func:`tie_key` (:data:`TIE_DIGITS`
    significant digits), so a segment within float noise of the threshold is in or out alike on
    every machine, and segments equal to that precision are visited lower q first.
    """
    if mode not in SIGMA_MODES:
        raise InputError(f"sigma mode: expected one of {', '.join(SIGMA_MODES)}, got {mode!r}")
    if not v.segments:
        return ()
    p = tie_key([s.p for s in v.segments])
    top = max(s.p for s in v.segments)
    if mode == "relative":
        if not 0 < sigma <= 1:
            raise InputError(f"sigma: in relative mode it must lie in (0, 1], got {sigma}")
        cut = tie_key(sigma * top)
        chosen = [k for k, s in enumerate(v.segments) if p[k] >= cut and s.p > 0] if top > 0 else []
    else:
        cut = tie_key(sigma)
        chosen = [k for k in range(len(v.segments)) if p[k] > cut]
    return tuple(v.segments[k] for k in sorted(chosen, key=lambda k: (-p[k], v.segments[k].q)))


def check_sigma_can_pass(sigma: float, mode: str, p_max: float, where: str) -> None:
    """Refuse an absolute σ of eq. (9) that no segment can pass: p(θ_q) is a mean of cell
    probabilities (eq. 6), so it never exceeds the map's largest cell ``p_max``, and the search
    would end at once with nothing looked at. Pixel probabilities scale with 1 / |R(r)|."""
    if mode == "absolute" and not sigma < p_max:
        raise InputError(f"sigma: {sigma:g} (absolute) is not below the highest cell probability of {where} "
                         f"({p_max:.3g}), so no segment can pass eq. (9); use --set planner.sigma_mode=relative or a "
                         f"sigma below {p_max:.3g}")


def utility_order(viewpoints: list[Viewpoint], distances_m: np.ndarray, beta: float,
                  d_floor_m: float) -> tuple[list[int], np.ndarray]:
    """Eq. (7)-(8): indices of ``viewpoints`` by decreasing U(V), ties to the lower id, and U.

    The one ranking behind :func:`select` and the search loop's choice of V*. Utilities equal to
    :data:`TIE_DIGITS` significant digits (:func:`tie_key`) tie, so V* = argmax_V U(V) does not
    depend on the last bits of a sum (a library's order of additions).
    """
    u = utility([v.p for v in viewpoints], distances_m, beta, d_floor_m)
    key = tie_key(u)
    return sorted(range(len(viewpoints)), key=lambda k: (-key[k], viewpoints[k].id)), u


def select(viewpoints: list[Viewpoint], distances_m: np.ndarray, beta: float = DEFAULT_BETA,
           sigma: float = DEFAULT_SIGMA, sigma_mode: str = "relative", d_floor_m: float = 0.05) -> Selection:
    """Eq. (7)–(9) over scored viewpoints; ties (to :data:`TIE_DIGITS` significant digits,
    :func:`tie_key`) broken by lower viewpoint id, then lower segment q."""
    if not math.isfinite(beta) or beta < 0:
        raise InputError(f"beta: must be a non-negative number, got {beta}")
    if any(v.p is None for v in viewpoints):
        raise InputError("viewpoints: not scored (run `objsearch viewpoints score` first)")
    if not viewpoints:
        return Selection((), None, ())
    order, u = utility_order(viewpoints, distances_m, beta, d_floor_m)
    ranking = tuple((viewpoints[k], float(distances_m[k]), float(u[k])) for k in order)
    best = ranking[0][0] if np.isfinite(ranking[0][2]) else None
    segs = best_segments(best, sigma, sigma_mode) if best is not None else ()
    return Selection(ranking, best, segs)
