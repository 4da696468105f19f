"""Seeded mutation testing of objsearch's core: does the test suite notice a wrong search?

Each mutant is one deliberate bug, written by hand where a plausible slip would change the
method (a sign, a bound, a unit, a dropped term), found in the source by its text (not by line
number, so the list survives refactoring) and applied to a copy of the project in a temporary
folder. Each mutant runs only against the test files of its module (``TESTS``), with ``-x``;
a mutant is *killed* when that run fails, *survived* when it passes. Mutants marked
``equivalent`` cannot change any result (the reason is given) and are left out of the score.

    nice -n 10 python benchmarks/mutation.py                 # all mutants, table on stdout
    nice -n 10 python benchmarks/mutation.py --only S2,Si1   # some of them
    python benchmarks/mutation.py --list                     # check every mutant still applies

Not part of the CI run (about 15 minutes on 2 cores). docs/testing.md holds the last table.
mutmut and cosmic-ray were not used: both mutate in place (the worktree is shared) and
generate thousands of operator swaps, most of them in I/O code, which this machine cannot run
against a 3-minute suite; the seeded list targets the method.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

#: module -> the test files that speak about it
TESTS = {
    "probmap": ["tests/test_probmap.py", "tests/test_method.py"],
    "viewpoints": ["tests/test_viewpoints.py", "tests/test_geometry.py"],
    "visibility": ["tests/test_viewpoints.py", "tests/test_geometry.py", "tests/test_simulation.py"],
    "utility": ["tests/test_viewpoints.py", "tests/test_geometry.py", "tests/test_exact_paths.py"],
    "search": ["tests/test_method.py", "tests/test_search.py"],
    "simulation": ["tests/test_simulation.py", "tests/test_method.py", "tests/test_search.py"],
    "tuning": ["tests/test_tuning.py"],
    "mapio": ["tests/test_mapio.py"],
    "priors": ["tests/test_priors.py", "tests/test_method.py"],
}


@dataclass(frozen=True)
class Mutant:
    id: str
    module: str
    old: str
    new: str
    what: str
    equivalent: str = ""  # why no result can change, for mutants kept to document that


M = Mutant
MUTANTS = [
    # eq. (1)-(2)
    M("P1", "probmap", "sigma_px = sigma_m / world.map.info.resolution", "sigma_px = sigma_m * world.map.info.resolution",
      "σ metres → cells multiplied instead of divided"),
    M("P2", "probmap", "return np.where(on_objects, 0.0, raw) + gaussian_spread(np.where(on_objects, raw, 0.0), support, sigma_px)",
      "return gaussian_spread(raw, support, sigma_px)", "the background blurred too"),
    M("P3", "probmap", "out[window] = blurred * (total / s)", "out[window] = blurred", "blur not renormalised (mass lost into walls)"),
    M("P4", "probmap", "    raw /= total\n", "    raw /= 1.0\n", "eq. (2) not normalised over the room"),
    M("P5", "probmap", "background = background_scale * room_prior", "background = room_prior", "λ ignored"),
    M("P6", "probmap", "f = mask * obj.confidence", "f = mask * 1.0", "p(o_s) ignored in f(o_s, P)"),
    M("P7", "probmap", "key=lambda k: (-ranked[k].probability, k)", "key=lambda k: (ranked[k].probability, k)",
      "eq. (1): least likely room first"),
    M("P8", "probmap", "values[win] += m * (r.probability / total)", "values[win] += m", "all rooms: rooms not weighted by eq. (1)"),
    M("P9", "probmap", "raw = np.where(f_sum > 0, weighted, background) * support",
      "raw = np.where(f_sum > 0, weighted + background, background) * support", "object cells get the background on top"),
    # eq. (3)-(6)
    M("V1", "viewpoints", "new = cells[~covered[cells]]", "new = cells", "coverage counts overlaps twice"),
    M("V2", "viewpoints", "return len(covered_flat) / float(space.searchable.sum())",
      "return len(covered_flat) / float(space.standable.sum())", "C(r) over F(r) instead of R(r)"),
    M("V3", "viewpoints", "disk = (np.hypot(dd_r, dd_c) < rad - 1e-9)", "disk = (np.hypot(dd_r, dd_c) < 0.5)",
      "viewpoints not kept d_min apart"),
    M("V4", "viewpoints", "pv = np.where(n > 0, p_sum / np.maximum(n, 1), 0.0)\n        ps",
      "pv = np.where(n > 0, p_sum, 0.0)\n        ps", "eq. (5): sum instead of mean"),
    M("V5", "viewpoints", "ps = np.where(sn > 0, sp / np.maximum(sn, 1), 0.0)\n    for k",
      "ps = np.where(sn > 0, sp, 0.0)\n    for k", "eq. (6): sum instead of mean"),
    M("V6", "viewpoints", "while n_cov / total <= rho", "while n_cov / total < rho", "generation stops at C = ρ"),
    # camera model
    M("Vi1", "visibility", "return np.sign(x) * np.floor(np.abs(x) + 0.5)", "return np.round(x)",
      "line of sight rounds half to even"),
    M("Vi2", "visibility", "bearing = np.arctan2(-dr[annulus], dc[annulus]) + map_yaw",
      "bearing = np.arctan2(-dr[annulus], dc[annulus]) - map_yaw", "the map's yaw turned the wrong way"),
    M("Vi3", "visibility", "sectors = (diff <= half + eps)", "sectors = (diff <= 2 * half + eps)", "segments twice the FOV"),
    M("Vi4", "visibility", "annulus = np.flatnonzero((dist >= sensor.d_min_m - eps)",
      "annulus = np.flatnonzero((dist >= 0.0 - eps)", "d_min ignored"),
    M("Vi5", "visibility", "clear[:, a:b] = vis[:, a:b] & ~scene.opaque[origins[:, None] + off[None, a:b]]",
      "clear[:, a:b] = vis[:, a:b]", "walls do not block the stencil's line of sight"),
    M("Vi6", "visibility", "if not (0 <= r < H and 0 <= c < W) or opaque[r, c]:", "if not (0 <= r < H and 0 <= c < W):",
      "walls do not block the reference line of sight"),
    M("Vi7", "visibility", "    if q is not None:\n        keep &= st.sectors[:, q] > 0\n", "",
      "a segment's cells are the whole annulus"),
    M("Vi8", "visibility", "    if occlusion:\n        keep &= visible_annulus(scene, st, np.array([origin]))[0]\n    return cells[keep]",
      "    return cells[keep]", "coverage and segments ignore occlusion"),
    # eq. (7)-(9), paths
    M("U1", "utility", "u = p_v * (1.0 + beta / d)", "u = p_v * (1.0 + beta * d)", "eq. (7): β · d instead of β / d"),
    M("U2", "utility", "d = np.maximum(np.asarray(d_m, dtype=float), d_floor_m)", "d = np.maximum(np.asarray(d_m, dtype=float), 1.0)",
      "d(V) clamped at 1 m instead of one cell"),
    M("U3", "utility", "return np.where(np.isfinite(d), u, -np.inf)", "return u", "unreachable viewpoints keep U = p"),
    M("U4", "utility", "s.p >= sigma * top and s.p > 0", "s.p >= sigma * top / 2 and s.p > 0", "relative σ halved"),
    M("U5", "utility", "chosen = [s for s in v.segments if s.p > sigma]", "chosen = [s for s in v.segments if s.p >= sigma]",
      "absolute σ inclusive"),
    M("U6", "utility", "return tuple(sorted(chosen, key=lambda s: (-s.p, s.q)))", "return tuple(sorted(chosen, key=lambda s: s.q))",
      "best segments not visited best first"),
    M("U7", "utility", "best = ranking[0][0] if np.isfinite(ranking[0][2]) else None", "best = ranking[0][0]",
      "an unreachable V* is chosen"),
    M("U8", "utility", "key=lambda k: (-u[k], viewpoints[k].id)", "key=lambda k: (-u[k], -viewpoints[k].id)",
      "ties broken by the higher id"),
    M("U9", "utility", "math.hypot(dr, dc) * resolution", "max(abs(dr), abs(dc)) * resolution",
      "diagonal steps cost 1 cell (scipy's graph, the fallback)"),
    M("U12", "utility", "math.hypot(1, 1) * self.resolution", "1.0 * self.resolution",
      "diagonal steps cost 1 cell (the compiled kernel's)"),
    M("U10", "utility", "/ speed_mps + turn / turn_radps + look_s", "/ speed_mps + look_s", "rate: turning free"),
    M("U11", "utility", "[[s.p * s.cells for s in v.segments]", "[[s.p for s in v.segments]", "rate: mean instead of mass"),
    # the loop, eq. (10)
    M("S1", "search", "out.ravel()[explored] *= 0.5", "out.ravel()[explored] *= 0.25", "eq. (10) quarters"),
    M("S2", "search", "prob = update_halve(prob, fresh)", "prob = update_halve(prob, flat)", "eq. (10) once per look, not per visit"),
    M("S3", "search", "prob = update_halve(prob, fresh)", "prob = prob", "eq. (10) never applied"),
    M("S4", "search", "z = total - (1 - miss_rate) * seen", "z = total - 0.5 * seen", "Bayes' Z with m = 0.5"),
    M("S5", "search", "flat[explored] *= miss_rate", "flat[explored] *= 0.5", "Bayes with m = 0.5"),
    M("S6", "search", "            self.rng.shuffle(order)\n", "            pass\n", "random: rooms not shuffled"),
    M("S7", "search", 'if not segs and self.chooser == "random":', "if False:", "random: no fallback segments"),
    M("S8", "search", "if self._new_cells(sp, v, s.q, explored) > 0]\n            if not segs",
      "if True]\n            if not segs", "segments showing nothing new are looked at"),
    M("S9", "search", "if self.coverage(room) > self.config.rho:", "if self.coverage(room) > 0.5 * self.config.rho:",
      "rooms left at half of ρ"),
    M("S10", "search", "order = sorted(ok, key=lambda k: (d[k], scored[k].id))", "order = sorted(ok, key=lambda k: (-d[k], scored[k].id))",
      "nearest: the farthest viewpoint"),
    M("S11", "search", '"greedy": (True, "utility", 0.0)', '"greedy": (True, "utility", 1.0)', "greedy uses β = 1"),
    M("S12", "search", "if stop != self.s.last_stop:", "if True:", "a viewpoint counted once per plan, not per stop"),
    M("S13", "search", "check_sigma_can_pass(self.config.sigma", "(lambda *a: None)(self.config.sigma",
      "an impossible absolute σ not refused"),
    # the simulator
    M("Si1", "simulation", "spl = ell / max(dist, ell) if", "spl = 1.0 - ell / max(dist, ell) if", "SPL inverted"),
    M("Si2", "simulation", "(visible and rng.random() < robot.p_detect)", "(visible)", "p_detect ignored"),
    M("Si3", "simulation", "> math.radians(sensor.fov_deg) / 2 + 1e-9", "> math.radians(sensor.fov_deg) + 1e-9",
      "the truth's FOV doubled"),
    M("Si4", "simulation", "<= sensor.d_max_m + 1e-9 and reference_line_of_sight(opaque, r, c, int(rt), int(ct))",
      "<= sensor.d_max_m + 1e-9", "ℓ without line of sight"),
    M("Si5", "simulation", "return reference_line_of_sight(opaque, int(r0), int(c0), int(r1), int(c1))", "return True",
      "walls do not block the truth"),
    M("Si6", "simulation", "t += abs(float(wrap_angle(seg.yaw - yaw))) / robot.turn_radps + robot.detect_s",
      "t += robot.detect_s", "turning free"),
    M("Si7", "simulation", "    if not sensor.d_min_m - 1e-9 <= d <= sensor.d_max_m + 1e-9:\n        return False",
      "    if not d <= sensor.d_max_m + 1e-9:\n        return False", "the truth ignores d_min"),
    M("Si8", "simulation", "start_pose(world, start, start_room(world, priors, placement.target, room))",
      "start_pose(world, start, loop.room)", "random starts at its own first room"),
    M("Si9", "simulation", "success = loop.found and target_visible_any(", "success = loop.found or target_visible_any(",
      "a false positive counts as success"),
    M("Si10", "simulation", "t += leg / robot.speed_mps", "t += leg", "driving at 1 m/s"),
    M("Si11", "simulation", "(not visible and rng.random() < robot.p_false)", "(False)", "p_false ignored"),
    # tuning beta
    M("T1", "tuning", "rss_const = float(np.sum((d - group_mean[gi]) ** 2))", "rss_const = float(np.sum((d - d.mean()) ** 2))",
      "F-test against the pooled mean, not the offsets"),
    M("T2", "tuning", "p = float(stats.f.sf(F, 2, n - k))", "p = float(stats.f.sf(F, 1, n - k))", "F with 1 numerator dof"),
    M("T3", "tuning", "    if b <= 0:\n", "    if False:\n", "no 'no minimum' warning"),
    M("T4", "tuning", "F = ((rss_const - rss) / 2) / (rss / (n - k))", "F = ((rss_const - rss) / 2) / (rss / n)",
      "F's denominator dof n"),
    M("T5", "tuning", "    if p > 0.05:\n", "    if p > 0.5:\n", "F-test warning at p > 0.5"),
    M("T6", "tuning", "return self.beta_range[0] <= self.beta_star <= self.beta_range[1]", "return True", "β* always inside"),
    M("T7", "tuning", "std = float(math.sqrt(cov[1, 1]))", "std = float(math.sqrt(cov[0, 0]))", "β*'s std from b's variance"),
    # the map layer
    M("M1", "mapio", 'if mode == "trinary" or not has_alpha:', "if not has_alpha:", "trinary RGBA: alpha left out of the average"),
    M("M2", "mapio", "alpha = pixels[:, :, 0]", "alpha = np.full(pixels.shape[:2], 255.0)", "RGB: blue not read as alpha"),
    M("M3", "mapio", "partial = (alpha >= 1.0) & (occ >= free_thresh)", "partial = (occ >= free_thresh)",
      "scale: transparent pixels scaled"),
    M("M4", "mapio", "img[(d >= 0) & (d <= threshold_free)] = 254", "img[(d >= 0) & (d < threshold_free)] = 254",
      "map_saver: free threshold exclusive"),
    M("M5", "mapio", "out[occ > occupied_thresh] = OCCUPIED", "out[occ >= occupied_thresh] = OCCUPIED",
      "occupied threshold inclusive"),
    M("M6", "mapio", "out[occ < free_thresh] = FREE", "out[occ <= free_thresh] = FREE", "free threshold inclusive"),
    M("M7", "mapio", "scaled = np.trunc(1.0 + 98.0 * ratio)", "scaled = np.round(1.0 + 98.0 * ratio)", "scale: rounded, not truncated"),
    M("M8", "mapio", "img[d >= threshold_occupied] = 0", "img[d > threshold_occupied] = 0", "map_saver: occupied threshold exclusive"),
    M("M9", "mapio", "lx = (col + 0.5) * info.resolution", "lx = col * info.resolution", "cell corners instead of centres"),
    # priors
    M("Pr1", "priors", 'if cell is None and kind == "object-object" and given in self.proxies:', "if False:",
      "object proxies ignored"),
    M("Pr2", "priors", "return (n_both + self.alpha) / (n_given + 2.0 * self.alpha)",
      "return (n_both + self.alpha) / (n_given + self.alpha)", "smoothing denominator α instead of 2α"),
    M("Pr3", "priors", "proxy = self.proxies.get(room_type)", "proxy = None", "room proxies ignored"),
]


def copy_project(dest: Path) -> None:
    for name in ("objsearch", "tests", "priors", "examples"):
        shutil.copytree(ROOT / name, dest / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "figures"))
    shutil.copy2(ROOT / "pyproject.toml", dest / "pyproject.toml")


def run_tests(work: Path, tests: list[str], timeout: int) -> tuple[str, float]:
    env = dict(os.environ, PYTHONPATH=str(work), PYTHONDONTWRITEBYTECODE="1")
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-W", "error", "-p", "no:cacheprovider", *tests]
    t0 = time.monotonic()
    try:
        r = subprocess.run(cmd, cwd=work, env=env, capture_output=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return "killed (timeout)", time.monotonic() - t0
    return ("survived" if r.returncode == 0 else "killed"), time.monotonic() - t0


def apply(work: Path, m: Mutant, text: str) -> Path:
    """Write the mutant of ``text`` (the module as copied) into the copy."""
    path = work / "objsearch" / f"{m.module}.py"
    n = text.count(m.old)
    if n != 1:
        raise LookupError(f"{m.id}: the text to mutate occurs {n} times in objsearch/{m.module}.py")
    path.write_text(text.replace(m.old, m.new))
    return path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", help="comma-separated mutant ids")
    ap.add_argument("--list", action="store_true", help="check that every mutant applies, run nothing")
    ap.add_argument("--timeout", type=int, default=600, help="seconds per mutant run")
    args = ap.parse_args(argv)
    chosen = [m for m in MUTANTS if not args.only or m.id in args.only.split(",")]
    stale = []
    for m in chosen:
        text = (ROOT / "objsearch" / f"{m.module}.py").read_text()
        if text.count(m.old) != 1:
            stale.append(m.id)
    if args.list:
        for m in chosen:
            print(f"{m.id:5s} {m.module:11s} {'STALE ' if m.id in stale else ''}{m.what}")
        return 1 if stale else 0
    if stale:
        print(f"stale mutants (text not found once): {', '.join(stale)}", file=sys.stderr)
    with tempfile.TemporaryDirectory(prefix="objsearch-mut-") as tmp:
        work = Path(tmp)
        copy_project(work)
        # the baseline: every test set passes unmutated, and the copy is what gets imported
        for tests in sorted({tuple(TESTS[m.module]) for m in chosen}):
            status, secs = run_tests(work, list(tests), args.timeout)
            print(f"baseline {' '.join(tests)}: {'pass' if status == 'survived' else 'FAIL'} ({secs:.0f} s)", file=sys.stderr)
            if status != "survived":
                return 2
        rows = []
        for i, m in enumerate(chosen, 1):
            if m.id in stale:
                rows.append((m, "stale", 0.0))
                continue
            original = (work / "objsearch" / f"{m.module}.py").read_text()
            path = apply(work, m, original)
            try:
                status, secs = run_tests(work, TESTS[m.module], args.timeout)
            finally:
                path.write_text(original)
            rows.append((m, status, secs))
            print(f"[{i}/{len(chosen)}] {m.id} {status} ({secs:.0f} s)", file=sys.stderr)
    print("| id | module | mutation | result |\n|---|---|---|---|")
    for m, status, _ in rows:
        shown = "equivalent" if m.equivalent else status
        print(f"| {m.id} | {m.module} | {m.what} | {shown} |")
    scored = [(m, s) for m, s, _ in rows if not m.equivalent and s != "stale"]
    killed = sum(s.startswith("killed") for _, s in scored)
    print(f"\n{killed} of {len(scored)} non-equivalent mutants killed ({100 * killed / max(len(scored), 1):.0f} %); "
          f"{sum(1 for m, _, _ in rows if m.equivalent)} equivalent, {len(stale)} stale.")
    survivors = [m.id for m, s in scored if s == "survived"]
    if survivors:
        print(f"survivors: {', '.join(survivors)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
