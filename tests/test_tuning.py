"""β tuning: the LM fit recovers a known optimum; degenerate data gets a clear message."""

import numpy as np
import pytest

from objsearch.errors import InputError
from objsearch.tuning import fit_beta, parse_grid


@pytest.mark.parametrize("true_beta", [0.7, 1.8, 2.9])
def test_recovers_known_beta_within_its_uncertainty(true_beta):
    rng = np.random.default_rng(42)
    beta = np.repeat(parse_grid("0:4:0.25"), 8)
    d = 10 + 1.5 * (beta - true_beta) ** 2 + rng.normal(0, 1.0, len(beta))
    fit = fit_beta(beta, d)
    assert abs(fit.beta_star - true_beta) < 2 * fit.beta_std
    assert 0 < fit.beta_std < 0.3
    assert fit.inside and fit.f_pvalue < 1e-6 and not fit.warnings
    assert fit.params[0] == pytest.approx(1.5, rel=0.2)


def test_group_offsets_separate_placements_from_beta():
    rng = np.random.default_rng(3)
    beta = np.tile(parse_grid("0:4:0.5"), 12)
    groups = np.repeat(np.arange(12), 9)
    offsets = rng.uniform(5, 80, 12)  # placements far apart dwarf beta's effect
    d = offsets[groups] + 2.0 * (beta - 1.6) ** 2 + rng.normal(0, 1.0, len(beta))
    pooled = fit_beta(beta, d)
    fit = fit_beta(beta, d, groups)
    assert abs(fit.beta_star - 1.6) < 2 * fit.beta_std and fit.beta_std < 0.2
    assert fit.f_pvalue < 1e-6 and pooled.beta_std > 3 * fit.beta_std


def test_uncertainty_matches_the_spread_of_refits():
    rng = np.random.default_rng(0)
    beta = np.repeat(parse_grid("0:4:0.5"), 6)
    fits = [fit_beta(beta, 5 + (beta - 2) ** 2 + rng.normal(0, 2.0, len(beta))) for _ in range(60)]
    spread = np.std([f.beta_star for f in fits])
    stated = np.median([f.beta_std for f in fits])
    assert 0.6 < spread / stated < 1.5


def test_degenerate_data():
    with pytest.raises(InputError, match="every distance is 3"):
        fit_beta([0, 1, 2, 3], [3, 3, 3, 3])
    with pytest.raises(InputError, match="distinct beta"):
        fit_beta([1, 1, 1, 1], [1, 2, 3, 4])
    with pytest.raises(InputError, match="non-finite"):
        fit_beta([0, 1, 2, 3], [1, np.nan, 3, 4])


def test_flat_or_monotone_data_is_flagged():
    rng = np.random.default_rng(1)
    beta = np.repeat(parse_grid("0:4:0.5"), 5)
    fit = fit_beta(beta, 10 - 2 * beta + rng.normal(0, 0.1, len(beta)))  # keeps falling: optimum beyond the grid
    assert not fit.inside and fit.beta_star > 4
    assert [w for w in fit.warnings if "outside the sampled range [0, 4]" in w]
    noise = fit_beta(beta, 10 + rng.normal(0, 1, len(beta)))
    assert fit.f_pvalue < 0.05 and noise.f_pvalue > 0.05
    assert [w for w in noise.warnings if "better than a constant" in w]


def _grouped(rng, curve, noise=1.5):
    beta = np.tile(np.repeat(parse_grid("0:4:0.5"), 2), 3)
    groups = np.repeat(["a", "b", "c"], 18)
    offsets = {"a": 10.0, "b": 30.0, "c": 55.0}
    return beta, groups, np.array([offsets[g] for g in groups]) + curve(beta) + rng.normal(0, noise, len(beta))


def test_f_test_against_the_offsets_alone_by_a_second_implementation():
    """d = a_j + b beta^2 + e beta is linear in (a_j, b, e): ordinary least squares gives the RSS
    that LM must reach. The null is the group means (beta explains nothing); the curve adds 2
    parameters, so F has (2, n - J - 2) = (2, 49) degrees of freedom."""
    from scipy import stats

    rng = np.random.default_rng(7)
    beta, groups, d = _grouped(rng, lambda b: 0.3 * (b - 2.0) ** 2)
    fit = fit_beta(beta, d, groups)
    X = np.column_stack([(groups == g).astype(float) for g in "abc"] + [beta ** 2, beta])
    coef = np.linalg.lstsq(X, d, rcond=None)[0]
    rss = float(((X @ coef - d) ** 2).sum())
    means = {g: d[groups == g].mean() for g in "abc"}
    rss0 = float(sum((x - means[g]) ** 2 for x, g in zip(d, groups)))
    assert fit.rss == pytest.approx(rss, rel=1e-8) and fit.rss_const == pytest.approx(rss0, rel=1e-12)
    p = stats.f.sf(((rss0 - rss) / 2) / (rss / 49), 2, 49)
    assert 1e-6 < p < 0.5  # a p-value where the degrees of freedom matter
    assert fit.f_pvalue == pytest.approx(p, rel=1e-6)
    assert fit.beta_star == pytest.approx(-coef[4] / (2 * coef[3]), rel=1e-6)


def test_grouped_data_without_a_minimum_warns():
    rng = np.random.default_rng(8)
    beta, groups, d = _grouped(rng, lambda b: -2.0 * (b - 2.0) ** 2, noise=0.5)  # distance peaks at beta 2
    fit = fit_beta(beta, d, groups)
    assert fit.params[0] < 0
    assert [w for w in fit.warnings if w.startswith("the fitted curve has no minimum")]
    b, g, d = _grouped(rng, lambda b: 0.0 * b)  # beta has no effect at all
    flat = fit_beta(b, d, g)
    assert flat.f_pvalue > 0.05 and [w for w in flat.warnings if "better than a constant" in w]


def test_parse_grid():
    assert parse_grid("0:1:0.25") == [0, 0.25, 0.5, 0.75, 1.0]
    assert parse_grid("0,2,5") == [0, 2, 5]
    with pytest.raises(InputError):
        parse_grid("a:b")


def test_profiles_round_trip_and_reject_unknown_keys(tmp_path):
    from dataclasses import replace

    from objsearch.profile import load_profile, save_profile

    prof = load_profile()
    config, robot = prof.config, prof.robot
    assert (prof.planner, prof.params["beta"], config.rho, config.sensor.fov_deg, robot.speed_mps) == \
        ("utility", 1.0, 0.85, 58.0, 0.2)
    changed = load_profile(None, ["planner.beta=2.5", "sensor.d_max_m=4.0", "robot.p_detect=0.5"])
    assert (changed.params["beta"], changed.config.sensor.d_max_m, changed.robot.p_detect) == (2.5, 4.0, 0.5)
    assert changed.digest() != prof.digest()
    changed = replace(changed, meta={"note": "test"})
    save_profile(changed, tmp_path / "p.yaml")
    back = load_profile(tmp_path / "p.yaml")
    assert back.config == changed.config and back.robot == changed.robot and back.meta == {"note": "test"}
    assert (back.planner, back.params) == (changed.planner, changed.params) and back.digest() == changed.digest()
    (tmp_path / "bad.yaml").write_text("search: {beta: 1, gamma: 2}\n")  # a profile of objsearch before 0.2
    with pytest.raises(InputError, match="search.gamma: unknown key"):
        load_profile(tmp_path / "bad.yaml")
    (tmp_path / "bad1.yaml").write_text("planner: {params: {beta: 1, gamma: 2}}\n")
    with pytest.raises(InputError, match="planner.params.gamma: planner utility takes no 'gamma'"):
        load_profile(tmp_path / "bad1.yaml")
    (tmp_path / "bad2.yaml").write_text("planer: {}\n")
    with pytest.raises(InputError, match="unknown section"):
        load_profile(tmp_path / "bad2.yaml")


def test_f_test_warning_at_a_p_value_between_5_and_50_percent():
    rng = np.random.default_rng(5)
    beta = np.repeat(parse_grid("0:4:0.5"), 5)
    fit = fit_beta(beta, 10 + 0.08 * (beta - 2) ** 2 + rng.normal(0, 1, len(beta)))
    assert 0.1 < fit.f_pvalue < 0.4
    assert [w for w in fit.warnings if "better than a constant (F-test p = 0.16)" in w]
