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
    assert any("outside the sampled range" in w or "no minimum" in w for w in fit.warnings)
    noise = fit_beta(beta, 10 + rng.normal(0, 1, len(beta)))
    assert any("better than a constant" in w for w in noise.warnings) or not noise.inside


def test_parse_grid():
    assert parse_grid("0:1:0.25") == [0, 0.25, 0.5, 0.75, 1.0]
    assert parse_grid("0,2,5") == [0, 2, 5]
    with pytest.raises(InputError):
        parse_grid("a:b")


def test_profiles_round_trip_and_reject_unknown_keys(tmp_path):
    from objsearch.profile import load_profile, override, save_profile

    config, robot, _ = load_profile()
    assert (config.beta, config.rho, config.sensor.fov_deg, robot.speed_mps) == (1.0, 0.85, 58.0, 0.2)
    config2, robot2 = override(config, robot, beta=2.5, d_max_m=4.0, p_detect=0.5)
    save_profile(config2, robot2, tmp_path / "p.yaml", meta={"note": "test"})
    back, rb, meta = load_profile(tmp_path / "p.yaml")
    assert back == config2 and rb == robot2 and meta == {"note": "test"}
    (tmp_path / "bad.yaml").write_text("search: {beta: 1, gamma: 2}\n")
    with pytest.raises(InputError, match="search.gamma: unknown key"):
        load_profile(tmp_path / "bad.yaml")
    (tmp_path / "bad2.yaml").write_text("planner: {}\n")
    with pytest.raises(InputError, match="unknown section"):
        load_profile(tmp_path / "bad2.yaml")
