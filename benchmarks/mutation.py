"""Seeded mutation testing of objsearch's core: does the test suite notice a wrong search?

Each mutant is one deliberate bug, written by hand where a plausible slip would change the
method (a sign, a bound, a unit, a dropped term), found in the source by its text (not by line
number, so the list survives refactoring) and applied to a copy of the project in a temporary
folder. Each mutant runs only against the test files of its module (``TESTS``), with ``-x``;
a mutant is *killed* when that run fails, *survived* when it passes. Mutants marked
``equivalent`` cannot change any result (the reason is given) and are left out of the score.

    nice -n 10 python benchmarks/mutation.py                 # all mutants, table on stdout
    nice -n 10 python benchmarks/mutation.py --only S2,Si1   # some of them
    nice -n 10 python benchmarks/mutation.py --new           # the set written for issue #23 (--old: the rest)
    python benchmarks/mutation.py --list                     # check every mutant still applies

Not part of the CI run (about 30 minutes on 2 loaded cores, 10 of them baselines). The log names
the test that killed each mutant. docs/testing.md holds the last table.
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
    "visibility": ["tests/test_viewpoints.py", "tests/test_geometry.py", "tests/test_simulation.py", "tests/test_native_look.py"],
    "utility": ["tests/test_viewpoints.py", "tests/test_geometry.py", "tests/test_exact_paths.py"],
    "search": ["tests/test_search.py::test_the_second_pass_goes_to_the_room_with_most_weighted_mass_and_forgets_coverage",
               "tests/test_search.py::test_no_plan_once_the_robot_time_reaches_the_budget_exactly",
               "tests/test_method.py", "tests/test_search.py", "tests/test_episode.py"],
    "planners": ["tests/test_planners.py", "tests/test_lookahead.py", "tests/test_references.py", "tests/test_search.py",
                 "tests/test_method.py::test_absolute_sigma_that_no_segment_can_pass_is_refused"],
    "lookahead": ["tests/test_lookahead.py"],
    "episode": ["tests/test_episode.py"],
    "simulation": ["tests/test_simulation.py", "tests/test_method.py", "tests/test_search.py", "tests/test_episode.py"],
    "engine": ["tests/test_engine.py::test_the_world_cache_drops_the_least_recently_used",
               "tests/test_engine.py::test_jobs_come_world_by_world_with_every_combination_once", "tests/test_engine.py"],
    "paths": ["tests/test_paths.py", "tests/test_exact_paths.py", "tests/test_geometry.py"],
    "benchmark": ["tests/test_benchmark.py", "tests/test_engine.py::test_cluster_bootstrap_by_hand",
                  "tests/test_engine.py::test_paired_house_sums_and_the_ratio_table_by_hand", "tests/test_references.py"],
    "housegen": ["tests/test_housegen.py::test_series_do_not_share_houses",
                 "tests/test_housegen.py::test_materialised_houses_are_cached_per_series",
                 "tests/test_housegen.py::test_targets_go_only_to_rooms_procthor_puts_them_in", "tests/test_housegen.py"],
    "corpus": ["tests/integration/test_corpus.py"],
    "heatmap_eval": ["tests/test_heatmap_eval.py", "tests/test_references.py"],
    "profile": ["tests/test_profile.py::test_every_belief_value_reaches_the_settings_and_the_digest",
                "tests/test_profile.py::test_set_fills_a_section_the_file_leaves_empty",
                "tests/test_profile.py::test_with_planner_keeps_the_parameters_the_other_planner_takes", "tests/test_profile.py"],
    # the robot's end-to-end tests start a simulated robot each (minutes in all): the goal-level ones
    "robot": ["tests/integration/test_robot.py::test_move_base_status_keeps_a_goal_alive_and_ends_it_when_the_result_is_lost",
              "tests/integration/test_robot.py::test_no_status_and_no_pose_cancels_the_goal",
              "tests/integration/test_robot.py::test_aborted_goal_marks_viewpoint_unreachable",
              "tests/integration/test_robot.py::test_connection_dropped_mid_goal_reconnects_and_finds",
              "tests/integration/test_robot.py::test_pose_stops_cancels_and_stops_safely"],
    "fileio": ["tests/test_fileio.py", "tests/integration/test_inputs.py"],
    "native/look.c": ["tests/test_native_look.py"],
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
    fresh: bool = False  # written for issue #23 (scored apart)

    @property
    def path(self) -> str:
        """The mutated file under objsearch/: ``paths`` is paths.py, ``native/look.c`` is itself."""
        return self.module if "." in self.module else f"{self.module}.py"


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
    M("V2", "viewpoints", "return len(covered_flat) / float(np.count_nonzero(space.searchable))",
      "return len(covered_flat) / float(np.count_nonzero(space.standable))", "C(r) over F(r) instead of R(r)"),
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
    M("U4", "utility", "cut = tie_key(sigma * top)", "cut = tie_key(sigma * top / 2)", "relative σ halved"),
    M("U5", "utility", "chosen = [k for k in range(len(v.segments)) if p[k] > cut]",
      "chosen = [k for k in range(len(v.segments)) if p[k] >= cut]",
      "absolute σ inclusive"),
    M("U6", "utility", "sorted(chosen, key=lambda k: (-p[k], v.segments[k].q))", "sorted(chosen, key=lambda k: v.segments[k].q)",
      "best segments not visited best first"),
    M("U7", "utility", "best = ranking[0][0] if np.isfinite(ranking[0][2]) else None", "best = ranking[0][0]",
      "an unreachable V* is chosen"),
    M("U8", "utility", "key=lambda k: (-key[k], viewpoints[k].id)), u", "key=lambda k: (-key[k], -viewpoints[k].id)), u",
      "ties broken by the higher id"),
    M("U9", "paths", "math.hypot(dr, dc) * resolution", "max(abs(dr), abs(dc)) * resolution",
      "diagonal steps cost 1 cell (scipy's graph, the fallback)"),
    M("U12", "paths", "math.hypot(1, 1) * self.resolution", "1.0 * self.resolution",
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
    M("S7", "planners", "return segs or [s for s in v.segments if belief.new_cells(sp, v, s.q, explored) > 0]",
      "return segs", "random: no fallback segments"),
    M("S8", "planners", "return [s for s in best_segments(v, self.sigma, self.sigma_mode) if belief.new_cells(sp, v, s.q, explored) > 0]",
      "return list(best_segments(v, self.sigma, self.sigma_mode))", "segments showing nothing new are looked at"),
    M("S9", "search", "if self.coverage(room) > self.config.rho:", "if self.coverage(room) > 0.5 * self.config.rho:",
      "rooms left at half of ρ"),
    M("S10", "planners", "return sorted(ok, key=lambda k: (tie_key(d[k]), scored[k].id))",
      "return sorted(ok, key=lambda k: (-tie_key(d[k]), scored[k].id))",
      "nearest: the farthest viewpoint"),
    M("S11", "planners", 'FixedBetaPlanner("greedy", 0.0, **p)', 'FixedBetaPlanner("greedy", 1.0, **p)', "greedy uses β = 1"),
    M("S12", "search", "if stop != self.s.last_stop:", "if True:", "a viewpoint counted once per plan, not per stop"),
    M("S13", "planners", "check_sigma_can_pass(self.sigma", "(lambda *a: None)(self.sigma",
      "an impossible absolute σ not refused"),
    # the simulator
    M("Si1", "simulation", "spl = ell / max(dist, ell) if", "spl = 1.0 - ell / max(dist, ell) if", "SPL inverted"),
    M("Si2", "simulation", "(visible and self.rng.random() < self.robot.p_detect)", "(visible)", "p_detect ignored"),
    M("Si3", "simulation", "> math.radians(sensor.fov_deg) / 2 + 1e-9", "> math.radians(sensor.fov_deg) + 1e-9",
      "the truth's FOV doubled"),
    M("Si4", "simulation", "<= sensor.d_max_m + 1e-9 and reference_line_of_sight(opaque, r, c, int(rt), int(ct))",
      "<= sensor.d_max_m + 1e-9", "ℓ without line of sight"),
    M("Si5", "simulation", "return reference_line_of_sight(opaque, int(r0), int(c0), int(r1), int(c1))", "return True",
      "walls do not block the truth"),
    M("Si6", "simulation", "self.t += abs(float(wrap_angle(yaw - self.yaw))) / self.robot.turn_radps",
      "self.t += 0.0", "turning free"),
    M("Si7", "simulation", "    if not sensor.d_min_m - 1e-9 <= d <= sensor.d_max_m + 1e-9:\n        return False",
      "    if not d <= sensor.d_max_m + 1e-9:\n        return False", "the truth ignores d_min"),
    M("Si8", "simulation", "start_pose(world, start, start_room(world, priors, placement.target, room))",
      "start_pose(world, start, loop.room)", "random starts at its own first room"),
    M("Si9", "simulation", "success = loop.found and target_visible_any(", "success = loop.found or target_visible_any(",
      "a false positive counts as success"),
    M("Si10", "simulation", "self.t += leg / self.robot.speed_mps", "self.t += leg", "driving at 1 m/s"),
    M("Si11", "simulation", "(not visible and self.rng.random() < self.robot.p_false)", "(False)", "p_false ignored"),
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

#: mutants written for issue #23 (2026-12-18), kept apart from the list above so that the score of
#: the areas the issue names as weak can be read on its own (``--new``)
N = lambda *a, **k: Mutant(*a, **k, fresh=True)  # noqa: E731
NEW_MUTANTS = [
    # the lookahead's belief over several looks
    N("L1", "lookahead", "u2[cells] *= 1.0 - p_detect", "u2[cells] *= p_detect", "a missed look leaves p_d of the mass, not 1 − p_d"),
    N("L2", "lookahead", "u2 = u.copy()\n", "u2 = u\n", "sibling sequences share one u (no copy before the update)"),
    N("L3", "lookahead", "p_find = p_detect * seen / (alive * u0)", "p_find = p_detect * seen / u0",
      "P_k not conditional on the earlier looks having missed"),
    N("L4", "lookahead", "t2 = t + alive * step_cost(", "t2 = t + step_cost(", "E[T]: a later look's cost not weighted by survival"),
    N("L5", "lookahead", "        t += alive * ck\n        alive *= 1.0 - pk\n", "        alive *= 1.0 - pk\n        t += alive * ck\n",
      "expected_time: survival updated before the look's cost"),
    N("L7", "lookahead", "if grown[0][0] < best[0]:", "if grown[0][0] <= best[0]:", "a longer sequence wins a tie"),
    N("L9", "lookahead", "u0 = float(mass.sum() if total is None else total)", "u0 = float(mass.sum())",
      "U_0 ignores the mass no candidate sees"),
    N("L10", "lookahead", "return abs((b - a + math.pi) % (2 * math.pi) - math.pi) / turn_radps", "return abs(b - a) / turn_radps",
      "turn cost not wrapped to [−π, π]"),
    # planners
    N("Pl1", "planners", "values.append(c.weight * c.space.scene.prob[cells])", "values.append(c.space.scene.prob[cells])",
      "lookahead: joint rooms' eq. (1) weight dropped from the mass"),
    N("Pl3", "planners", "key=lambda t: (tie_key(t[0]), t[1:])", "key=lambda t: (t[0], t[1:])",
      "rate: raw rates ranked (float noise breaks ties, not the lower index)"),
    N("Pl4", "planners", "            if (~c.explored[cells]).any():\n", "            if True:\n",
      "rate: a segment that shows nothing new is shortlisted"),
    N("Pl5", "planners", "return segs or [s for s in v.segments if belief.new_cells(sp, v, s.q, explored) > 0]",
      "return segs or list(v.segments)", "random: the fallback looks at segments that show nothing new"),
    N("Pl6", "planners", "return Reference(name, REFERENCES[name][0], PLANNERS[base].build(full))",
      'return Reference(name, "priors", PLANNERS[base].build(full))', "references plan on the priors' map"),
    N("Pl8", "planners", "if np.isfinite(d[k]) and not belief.blocked(scored[k])]", "if np.isfinite(d[k])]",
      "ranking planners plan blocked viewpoints again"),
    N("Pl9", "planners", "later = belief.s.passes > 1", "later = belief.s.passes >= 1",
      "rate: the robot's cell never drawn first, even in the first pass"),
    # the budget's second pass
    N("B1", "search", "key=lambda r: (-mass[r], order.index(r))", "key=lambda r: (mass[r], order.index(r))",
      "second pass: the room with the least mass left first"),
    N("B2", "search", "        self.s.explored = {r: np.zeros(0, dtype=np.int64) for r in self.s.explored}\n", "",
      "second pass: coverage not reset"),
    N("B3", "search", "mass = {r: self._room_p.get(r, 1.0) * float(self.s.prob[r].sum())", "mass = {r: float(self.s.prob[r].sum())",
      "second pass: eq. (1)'s room weight left out of the order"),
    N("B5", "search", "if budget is not None and elapsed_s is not None and elapsed_s >= budget:",
      "if budget is not None and elapsed_s is not None and elapsed_s > budget:", "a plan at exactly max_time_s"),
    # the time budget inside a viewpoint's segments, blocked and skipped goals, found_at
    N("E1", "episode", "            if spent():  # the drive took", "            if False:  # the drive took",
      "a look begins after the drive spent the budget"),
    N("E2", "episode", "        for seg in step.segments:\n            if spent():", "        for seg in step.segments:\n            if False:",
      "no budget check before the next segment's goal"),
    N("E3", "episode", "t >= config.max_time_s)", "t > config.max_time_s)", "budget spent only past max_time_s"),
    N("E5", "episode", "                loop.block(v.x, v.y)\n                save()", "                save()",
      "an unreachable viewpoint is not blocked"),
    N("E6", "episode", "if not standable[v.row, v.col]:", "if False:", "goals outside free space are sent"),
    N("E7", "episode", '{"x": v.x, "y": v.y, "yaw": round(seg.yaw, 6)}', '{"x": v.x, "y": v.y, "yaw": round(step.segments[0].yaw, 6)}',
      "found_at: the first segment's yaw"),
    N("E9", "episode", "result = body.go_to(v.x, v.y, seg.yaw)", "result = body.go_to(v.x, v.y, step.segments[0].yaw)",
      "every goal of a viewpoint faces its first segment"),
    # the engine: episode ids and job order
    N("En1", "engine", "|{self.seed}|{self.start}\"", "|{self.seed}\"", "episode ids collide across starts"),
    N("En2", "engine", "for src in sources for start in starts for s in planners", "for src in sources for s in planners for start in starts",
      "jobs: planners outside starts"),
    N("En3", "engine", "            while next_k in waiting:\n", "            if next_k in waiting:\n",
      "ordered: one record released per completion"),
    N("En4", "engine", "        _WORLDS.move_to_end(source.key)\n", "", "world cache: first in, first out instead of LRU"),
    # house seeds, corpus keys, room weights in target placement
    N("H1", "housegen", "rng = np.random.default_rng([int(seed), int(index)])", "rng = np.random.default_rng(int(seed) + int(index))",
      "house streams seed + index: series collide"),
    N("H2", "corpus", "WorldSpec(f\"s{g['seed']}/house_{j:03d}\"", "WorldSpec(f\"house_{j:03d}\"", "world keys without the series"),
    N("H3", "housegen", "tag = f\"s{seed}_{", "tag = f\"s_{", "materialised houses cached without their seed"),
    N("H4", "housegen", "w = np.array(w_rec) * np.array(w_room, dtype=float)", "w = np.array(w_rec, dtype=float)",
      "placement on supports ignores the room's weight"),
    N("H5", "housegen", "rw = np.array([obj[\"rooms\"].get(r.type, 0) for r in house_rooms], dtype=float)",
      "rw = np.ones(len(house_rooms))", "floor placement ignores room weights"),
    N("H7", "simulation", "weights.append(counts.get(target, 0.0) / total if total else 0.0)",
      "weights.append(counts.get(target, 0.0) if total else 0.0)", "sample_placements: counts not divided by the support's total"),
    N("H8", "corpus", "for j in range(start, start + g[\"count\"]):", "for j in range(start, g[\"count\"]):",
      "generate.start eats into count"),
    # the bootstrap's ratio of sums
    N("Bo1", "benchmark", "return a[idx].sum(axis=1) / b[idx].sum(axis=1)", "return (a[idx] / b[idx]).mean(axis=1)",
      "bootstrap: mean of ratios, not ratio of sums"),
    N("Bo2", "benchmark", "idx = rng.integers(0, len(a), (n_boot, len(a)))", "idx = rng.integers(0, len(a) - 1, (n_boot, len(a)))",
      "bootstrap: the last house never drawn"),
    N("Bo3", "benchmark", "pair = [c for c in PAIR if c in df.columns]\n    base = df[df.planner == reference]",
      "pair = [c for c in PAIR if c in df.columns and c != \"seed\"]\n    base = df[df.planner == reference]",
      "episodes paired without their seed"),
    N("Bo4", "benchmark", "row[k] = f\"{a.sum() / b.sum():.2f}", "row[k] = f\"{np.mean(a / b):.2f}", "ratio table: mean of per-house ratios"),
    # profile settings dropped
    N("Pf1", "profile", "if k in table or k in from_sets}", "if k in from_sets}", "--planner drops the profile's shared parameters"),
    N("Pf2", "profile", "params = {k: v for k, v in self.params.items() if k in table}\n", "params = {}\n",
      "with_planner drops every parameter"),
    N("Pf3", "profile", "            if node.get(p) is None:\n", "            if p not in node:\n", "--set into a null section"),
    N("Pf4", "profile", '"background_scale": c.background_scale,\n', "\n", "settings/digest blind to background_scale"),
    N("Pf5", "profile", "json.dumps(self.settings(), sort_keys=True", "json.dumps(self.to_dict(), sort_keys=True",
      "digest depends on meta"),
    N("Pf6", "profile", "        stop[\"rule\"] = q.pop(\"stop\")\n", "        q.pop(\"stop\")\n", "legacy profile's stop rule dropped"),
    N("Pf10", "profile", "robot_radius_m=float(r.get(\"radius_m\", 0.18))", "robot_radius_m=0.18", "robot.radius_m dropped"),
    # the heat-map evaluation's cache
    N("He1", "heatmap_eval", "key = (pl.target, room.id)", "key = (pl.target,)", "cache keyed by target only: rooms share a map"),
    N("He2", "heatmap_eval", "(hv[house_mask] > hv[r, c]).mean()", "(hv[house_mask] >= hv[r, c]).mean()", "house_hotter counts ties"),
    N("He3", "heatmap_eval", "_share(hv, near & house_mask)", "_share(hv, near & room_mask)", "house mass near P over the room only"),
    # robot liveness from move_base's status
    N("R1", "robot", "            self._status_t = time.monotonic()\n", "", "move_base's status not counted as liveness"),
    N("R2", "robot", "self._results.setdefault(gid, st)", "pass", "a lost result never recovered from the status stream"),
    N("R3", "robot", "and self._status_t > t_sent\n                            and gid not in self._goal_status):",
      "and self._status_t > t_sent):", "a goal move_base reports is sent again after the grace"),
    # stdin size limits
    N("F1", "fileio", "    if len(data) > max_bytes:\n", "    if len(data) >= max_bytes:\n", "stdin of exactly the limit refused"),
    N("F2", "fileio", "fh.buffer.read(max_bytes + 1) if hasattr(fh, \"buffer\") else fh.read(max_bytes + 1)",
      "fh.buffer.read(max_bytes) if hasattr(fh, \"buffer\") else fh.read(max_bytes)", "stdin above the limit cut silently"),
    N("F3", "fileio", "text = _read_stream(sys.stdin, name, MAX_JSONL_BYTES)", "text = sys.stdin.read()", "stdin read without a limit"),
    # the look kernel's border check
    N("K1", "native/look.c", "origins[k] >= L - hi", "origins[k] > L - hi", "look.c: a stencil one cell past the end passes"),
    N("K2", "native/look.c", "origins[k] < -lo ||", "origins[k] < 0 ||", "look.c: a stencil before the start passes"),
    N("K3", "visibility", "        P = pad + 1\n", "        P = pad\n", "numpy scene: border one cell thinner",
      equivalent="the stencil spans offsets of at most ±R = pad cells, so a border of pad cells already holds every "
                 "cell a look from the window reads (the extra ring is a margin that no index reaches)"),
    # paths
    N("Pa1", "paths", "    if not passable[sr, sc]:\n", "    if False:\n", "a start cell off the passable grid not made passable"),
    N("Pa2", "paths", "if last is not None and last[0] == start:", "if last is not None:", "the last field returned for any start"),
    N("Pa3", "paths", "isinstance(g, kind) and g.resolution == resolution and (", "isinstance(g, kind) and (",
      "the cached graph reused at another resolution"),
]


MUTANTS += NEW_MUTANTS


def copy_project(dest: Path, tests_at: str | None = None) -> None:
    """The project under ``dest``; ``tests_at``: the tests as they were at that git revision."""
    for name in ("objsearch", "tests", "priors", "examples", "corpora", "docs"):
        if (ROOT / name).exists():
            shutil.copytree(ROOT / name, dest / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "figures"))
    shutil.copy2(ROOT / "pyproject.toml", dest / "pyproject.toml")
    if tests_at:
        shutil.rmtree(dest / "tests")
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", tests_at, "tests"], check=True, capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(dest)], input=archive, check=True)


def _exists(work: Path, test: str) -> bool:
    """Whether a test file, or a test function named as ``file::name``, is in the copy."""
    path, _, name = test.partition("::")
    if not (work / path).exists():
        return False
    return not name or f"def {name.split('[')[0]}(" in (work / path).read_text()


def run_tests(work: Path, tests: list[str], timeout: int) -> tuple[str, float]:
    env = dict(os.environ, PYTHONPATH=str(work), PYTHONDONTWRITEBYTECODE="1")
    tests = [t for t in tests if _exists(work, t)]  # a module's own test file may not be written yet
    if not tests:
        raise FileNotFoundError("no test file of this module exists")
    # one process (-n 0): most runs stop at their first failure, and workers would each import numpy and scipy
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-n", "0", "-W", "error", "-p", "no:cacheprovider", *tests]
    t0 = time.monotonic()
    try:
        r = subprocess.run(cmd, cwd=work, env=env, capture_output=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return "killed (timeout)", time.monotonic() - t0
    if r.returncode != 0:  # say what killed it: the first failing test (or pytest's own complaint)
        out = r.stdout.decode(errors="replace").splitlines() + r.stderr.decode(errors="replace").splitlines()
        why = next((x for x in out if x.startswith(("FAILED", "ERROR"))), out[-1] if out else f"exit {r.returncode}")
        print(f"    {why[:160]}", file=sys.stderr)
    return ("survived" if r.returncode == 0 else "killed"), time.monotonic() - t0


def build_native(work: Path, source: Path) -> None:
    """Compile one kernel of the copy in place (``objsearch/native/<name>.c`` → its extension module)."""
    import sysconfig

    out = source.with_name(source.stem + sysconfig.get_config_var("EXT_SUFFIX"))
    cc = os.environ.get("CC", "cc")
    subprocess.run([cc, "-O2", "-shared", "-fPIC", f"-I{sysconfig.get_paths()['include']}", str(source), "-o", str(out)],
                   check=True, capture_output=True)


def apply(work: Path, m: Mutant, text: str) -> Path:
    """Write the mutant of ``text`` (the file as copied) into the copy (and rebuild a kernel)."""
    path = work / "objsearch" / m.path
    n = text.count(m.old)
    if n != 1:
        raise LookupError(f"{m.id}: the text to mutate occurs {n} times in objsearch/{m.path}")
    path.write_text(text.replace(m.old, m.new))
    if path.suffix == ".c":
        build_native(work, path)
    return path


def score(rows, new: bool | None) -> tuple[int, int]:
    scored = [s for m, s, _ in rows if not m.equivalent and s != "stale" and (new is None or m.fresh == new)]
    return sum(s.startswith("killed") for s in scored), len(scored)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", help="comma-separated mutant ids")
    ap.add_argument("--new", action="store_true", help="only the mutants written for issue #23")
    ap.add_argument("--old", action="store_true", help="only the mutants written before issue #23")
    ap.add_argument("--list", action="store_true", help="check that every mutant applies, run nothing")
    ap.add_argument("--timeout", type=int, default=300, help="seconds per mutant run")
    ap.add_argument("--tests-at", metavar="REV", help="run against the tests as they were at git revision REV "
                                                       "(a first pass against an older suite)")
    ap.add_argument("--skip-baseline", action="store_true", help="do not first run each test set unmutated")
    ap.add_argument("--tests", help="comma-separated test files or node ids to run instead of TESTS (a quick check "
                                     "of one new test against its mutants; no baseline)")
    args = ap.parse_args(argv)
    chosen = [m for m in MUTANTS if (not args.only or m.id in args.only.split(",")) and (not args.new or m.fresh) and (not args.old or not m.fresh)]
    stale = []
    for m in chosen:
        text = (ROOT / "objsearch" / m.path).read_text()
        if text.count(m.old) != 1:
            stale.append(m.id)
    if args.list:
        for m in chosen:
            print(f"{m.id:5s} {m.module:13s} {'STALE ' if m.id in stale else ''}{m.what}")
        return 1 if stale else 0
    if stale:
        print(f"stale mutants (text not found once): {', '.join(stale)}", file=sys.stderr)
    t_start = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="objsearch-mut-") as tmp:
        work = Path(tmp)
        copy_project(work, args.tests_at)
        # the baseline: every test set passes unmutated, and the copy is what gets imported
        broken = set()  # test sets that fail unmutated: their mutants are not scored
        tests_of = (lambda m: args.tests.split(",")) if args.tests else (lambda m: TESTS[m.module])
        for tests in ([] if args.tests or args.skip_baseline else sorted({tuple(TESTS[m.module]) for m in chosen if not m.equivalent})):
            status, secs = run_tests(work, list(tests), args.timeout)
            print(f"baseline {' '.join(tests)}: {'pass' if status == 'survived' else 'FAIL'} ({secs:.0f} s)", file=sys.stderr,
                  flush=True)
            if status != "survived":
                broken.add(tests)
        rows = []
        for i, m in enumerate(chosen, 1):
            if m.id in stale:
                rows.append((m, "stale", 0.0))
                continue
            if m.equivalent:  # not run: nothing it changes can be seen
                rows.append((m, "equivalent", 0.0))
                continue
            if tuple(tests_of(m)) in broken:
                rows.append((m, "stale", 0.0))  # its tests fail unmutated: not scored
                continue
            path = work / "objsearch" / m.path
            original = path.read_text()
            kernel = None
            if path.suffix == ".c":
                import sysconfig

                so = path.with_name(path.stem + sysconfig.get_config_var("EXT_SUFFIX"))
                kernel = (so, so.read_bytes())
            try:
                apply(work, m, original)
                status, secs = run_tests(work, tests_of(m), args.timeout)
            finally:
                path.write_text(original)
                if kernel is not None:
                    kernel[0].write_bytes(kernel[1])
            rows.append((m, status, secs))
            print(f"[{i}/{len(chosen)}] {m.id} {status} ({secs:.0f} s)", file=sys.stderr, flush=True)
    wall = time.monotonic() - t_start
    print("| id | module | mutation | set | result |\n|---|---|---|---|---|")
    for m, status, _ in rows:
        shown = f"equivalent ({m.equivalent})" if m.equivalent else status
        print(f"| {m.id} | {m.module} | {m.what} | {'new' if m.fresh else 'old'} | {shown} |")
    print()
    for label, new in (("new (issue #23)", True), ("old", False), ("all", None)):
        k, n = score(rows, new)
        if n:
            print(f"{label}: {k} of {n} non-equivalent mutants killed ({100 * k / n:.0f} %)")
    print(f"{sum(1 for m, _, _ in rows if m.equivalent)} equivalent, {len(stale)} stale; wall time {wall / 60:.1f} min.")
    survivors = [m.id for m, s, _ in rows if s == "survived"]
    if survivors:
        print(f"survivors: {', '.join(survivors)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
