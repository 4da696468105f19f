"""Tuning β of eq. (7) with Levenberg–Marquardt (METHOD.md §4, docs/method.md "Tuning β").

The distance travelled until the target is found is, for one episode (fixed seed and target), a
step function of β: β only changes which viewpoint wins an argmax. LM needs derivatives, so it is
not run through the simulator. Instead a smooth model of the distance as a function of β is fitted
to the cloud of measured points (β_i, d_i) of many episodes::

    d_j(β) = a_j + b · (β − β*)²        (b > 0: a bowl with its minimum at β*)

with ``scipy.optimize.least_squares(method='lm')``. a_j is one offset per group (a placement of a
target): the distance to a cup on the far side of the house dwarfs what β changes, so without the
offsets the curve would be fitted to the spread between placements rather than to β's effect.
β* and its standard error come from the Jacobian at the solution (cov = s² (JᵀJ)⁻¹,
s² = RSS / (n − J − 2) for J groups). The fit is checked: β* must lie inside the sampled range,
b must be positive, and the curve must explain the data better than the offsets alone (an F-test
with (2, n − J − 2) degrees of freedom against the group means); each failed check is a warning.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .errors import InputError


def model(params, beta, group_index=None):
    """a_j + b (β − β*)²; ``params`` = (b, β*, a_0, a_1, ...)."""
    b, c = params[0], params[1]
    a = np.asarray(params[2:])
    offset = a[group_index] if group_index is not None else a[0]
    return offset + b * (np.asarray(beta, dtype=float) - c) ** 2


@dataclass
class Fit:
    beta_star: float
    beta_std: float
    params: tuple  # (b [m], β*, a_0 [m], a_1, ...): one offset per group
    cov: np.ndarray
    n: int
    rss: float
    rss_const: float
    f_pvalue: float
    beta_range: tuple[float, float]
    residuals: np.ndarray
    warnings: list[str] = field(default_factory=list)

    @property
    def inside(self) -> bool:
        return self.beta_range[0] <= self.beta_star <= self.beta_range[1]

    @property
    def r2(self) -> float:
        return 1.0 - self.rss / self.rss_const if self.rss_const > 0 else 0.0

    @property
    def groups(self) -> int:
        return len(self.params) - 2

    def curve(self, beta):
        """The fitted curve with the mean offset (for plots)."""
        return float(np.mean(self.params[2:])) + self.params[0] * (np.asarray(beta, dtype=float) - self.params[1]) ** 2

    def summary(self) -> dict:
        b, c = self.params[:2]
        return {"beta_star": self.beta_star, "beta_std": self.beta_std, "b_m": b, "groups": self.groups,
                "mean_offset_m": float(np.mean(self.params[2:])), "n": self.n,
                "rss": self.rss, "rss_constant": self.rss_const, "r2": self.r2, "f_test_p": self.f_pvalue,
                "beta_range": list(self.beta_range), "inside_range": self.inside, "warnings": self.warnings}


def fit_beta(beta, distance, groups=None) -> Fit:
    """Fit d_j(β) = a_j + b (β − β*)² by Levenberg–Marquardt; raises on data that cannot determine β*.

    ``groups`` (optional, one label per point) gives each placement its own offset a_j.
    """
    from scipy import stats
    from scipy.optimize import least_squares

    beta = np.asarray(beta, dtype=float)
    d = np.asarray(distance, dtype=float)
    if beta.shape != d.shape or beta.ndim != 1:
        raise InputError("measurements: beta and distance_m must be columns of equal length")
    ok = np.isfinite(beta) & np.isfinite(d)
    if not ok.all():
        raise InputError(f"measurements: {int((~ok).sum())} rows have a missing or non-finite beta or distance_m")
    levels = np.unique(beta)
    if len(levels) < 3:
        raise InputError(f"measurements: {len(levels)} distinct beta value(s); need at least 3 to fit a curve")
    if groups is None:
        gi = np.zeros(len(d), dtype=int)
    else:
        _, gi = np.unique(np.asarray(groups).astype(str), return_inverse=True)
    ng = int(gi.max()) + 1
    if len(d) < ng + 3:
        raise InputError(f"measurements: {len(d)} data points for {ng + 2} parameters; need more")
    if np.ptp(d) == 0:
        raise InputError(f"measurements: every distance is {d[0]:g} m: beta has no measurable effect, no beta can be fitted")
    group_mean = np.bincount(gi, weights=d) / np.bincount(gi)
    within = d - group_mean[gi]
    means = np.array([within[beta == v].mean() for v in levels])
    c0 = levels[int(np.argmin(means))]
    try:
        q = np.polyfit(beta, within, 2)
    except (np.linalg.LinAlgError, ValueError):
        q = [0.0]
    b0 = q[0] if q[0] > 0 else max(np.ptp(means), 1e-6) / max(np.ptp(levels) ** 2, 1e-6)

    def resid(p):
        return model(p, beta, gi) - d

    x0 = np.concatenate([[b0, c0], group_mean - b0 * np.mean((beta - c0) ** 2)])
    try:
        sol = least_squares(resid, x0=x0, method="lm")
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise InputError(f"measurements: the fit failed ({exc}); check the beta and distance_m columns") from None
    b, c = sol.x[:2]
    n, k = len(d), len(sol.x)
    rss = float(np.sum(sol.fun ** 2))
    rss_const = float(np.sum((d - group_mean[gi]) ** 2))  # the offsets alone: beta explains nothing
    J = sol.jac
    s2 = rss / max(n - k, 1)
    try:
        cov = s2 * np.linalg.inv(J.T @ J)
    except np.linalg.LinAlgError:
        cov = np.full((k, k), np.inf)
    std = float(math.sqrt(cov[1, 1])) if np.isfinite(cov[1, 1]) and cov[1, 1] >= 0 else math.inf
    # F-test of the curve (2 more parameters) against the offsets alone
    if rss > 0 and n > k:
        F = ((rss_const - rss) / 2) / (rss / (n - k))
        p = float(stats.f.sf(F, 2, n - k))
    else:
        p = 0.0
    fit = Fit(float(c), std, tuple(float(v) for v in sol.x), cov, n, rss, rss_const, p,
              (float(levels.min()), float(levels.max())), sol.fun.copy())
    if b <= 0:
        fit.warnings.append(f"the fitted curve has no minimum (b = {b:.3g} <= 0): distance does not fall and rise with beta")
    if not fit.inside:
        fit.warnings.append(f"beta* = {c:.3g} lies outside the sampled range [{levels.min():g}, {levels.max():g}]: widen --betas")
    if p > 0.05:
        fit.warnings.append(f"the curve does not explain the data better than a constant (F-test p = {p:.2f})")
    if fit.r2 < MIN_R2:
        fit.warnings.append(f"the curve explains only {fit.r2:.1%} of the distance's variance within placements "
                            f"(R^2 < {MIN_R2:g}): beta changes the distance little, beta* is not a reliable choice")
    return fit


#: below this share of explained variance a fit "explains almost nothing" and tune-beta writes its
#: beta* only with --force (R^2 = 0.098 gave a beta* that lost to beta = 1 on held-out seeds)
MIN_R2 = 0.2


def parse_grid(spec: str) -> list[float]:
    """``0:4:0.25`` → [0, 0.25, ..., 4]; ``0,0.5,1`` → a list."""
    from .planners import PLANNERS

    try:
        if ":" in spec:
            lo, hi, step = (float(v) for v in spec.split(":"))
            if not all(math.isfinite(v) for v in (lo, hi, step)) or step <= 0 or hi < lo:
                raise ValueError
            n = math.floor((hi - lo) / step + 1e-9) + 1
            values = None if n > MAX_GRID else [round(lo + i * step, 10) for i in range(n)]
        else:
            values = [float(v) for v in spec.split(",") if v.strip()]
    except (ValueError, OverflowError):
        raise InputError(f"--betas: expected START:STOP:STEP or a comma-separated list, got {spec!r}") from None
    if values is None:
        raise InputError(f"--betas: {spec!r} has {n:.3g} values; at most {MAX_GRID} (raise STEP)")
    if not values or len(values) > MAX_GRID:
        raise InputError(f"--betas: expected 1 to {MAX_GRID} values, got {len(values)}")
    beta = PLANNERS["utility"].params["beta"]  # beta's range is the utility planner's (eq. (7))
    return [beta.check("beta", v, "--betas") for v in values]


#: each grid value costs a whole set of simulated searches
MAX_GRID = 200


def plot_fit(beta, d, fit: Fit, path, overwrite=True, groups=None):
    from .plotting import _plt, _save

    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 4))
    beta = np.asarray(beta)
    d = np.asarray(d, dtype=float)
    if groups is not None and fit.groups > 1:  # show what was fitted: distances less their placement's offset
        _, gi = np.unique(np.asarray(groups).astype(str), return_inverse=True)
        d = d - np.asarray(fit.params[2:])[gi] + float(np.mean(fit.params[2:]))
    jitter = (np.random.default_rng(0).random(len(beta)) - 0.5) * 0.04 * max(np.ptp(beta), 1)
    ax.scatter(beta + jitter, d, s=8, alpha=0.35, label="episodes")
    levels = np.unique(beta)
    ax.plot(levels, [d[beta == v].mean() for v in levels], "o", color="k", ms=4, label="mean per beta")
    xs = np.linspace(levels.min(), levels.max(), 200)
    ax.plot(xs, fit.curve(xs), "-", color="C3", label="LM fit a_j + b (beta - beta*)^2 (mean a_j)")
    ax.axvline(fit.beta_star, color="C3", ls="--", lw=1)
    ax.set_xlabel("beta")
    ax.set_ylabel("distance until found [m]")
    ax.set_title(f"beta* = {fit.beta_star:.2f} +/- {fit.beta_std:.2f}  (R^2 {fit.r2:.2f}, n = {fit.n})", fontsize=9)
    ax.legend(fontsize=7)
    _save(fig, path, 130, overwrite)
