"""objsearch/benchmark.py: the house-clustered bootstrap is a ratio of sums, by hand."""

from __future__ import annotations

import numpy as np
import pytest

from objsearch import benchmark


def test_cluster_bootstrap_resamples_houses_and_takes_the_ratio_of_their_sums():
    # house 1: 1 / 1, house 2: 1 / 3. Resamples (1, 1) -> 2 / 2 = 1, (2, 2) -> 2 / 6 = 1/3, mixed -> 2 / 4 = 0.5
    # (a mean of the houses' ratios would give (1 + 1/3) / 2 = 2/3 for the mixed ones)
    boot = benchmark.cluster_bootstrap([1.0, 1.0], [1.0, 3.0], n_boot=4000, rng=3)
    values, counts = np.unique(np.round(boot, 12), return_counts=True)
    assert list(values) == pytest.approx([1 / 3, 0.5, 1.0])
    assert np.allclose(counts / counts.sum(), [0.25, 0.5, 0.25], atol=0.03)
    # three houses: every house is drawn (each is in about 1 - (2/3)^3 = 70 % of the resamples)
    boot = benchmark.cluster_bootstrap([1.0, 2.0, 4.0], [1.0, 1.0, 1.0], n_boot=3000, rng=0)
    assert boot.max() == pytest.approx(4.0) and boot.min() == pytest.approx(1.0)


def test_paired_house_sums_pair_by_seed_and_weigh_houses_by_their_totals():
    def rec(world, planner, seed, d):
        return {"world": world, "target": "cup", "x": 1.0, "y": 2.0, "seed": seed, "start": "home", "planner": planner,
                "distance_m": d}

    # h1: seeds 0 and 1 pair 1 with 1 and 5 with 2; h2: one pair 2 with 6
    records = [rec("h1", "utility", 0, 1.0), rec("h1", "random", 0, 1.0), rec("h1", "utility", 1, 5.0),
               rec("h1", "random", 1, 2.0), rec("h2", "utility", 0, 2.0), rec("h2", "random", 0, 6.0)]
    houses, sums, n = benchmark.paired_house_sums(records, "utility", start="home")
    assert houses == ["h1", "h2"] and n == 3
    assert list(sums["distance_m"][0]) == [6.0, 2.0] and list(sums["distance_m"][1]) == [3.0, 6.0]
    table = benchmark.cluster_ratio_table(records, "home", keys=("distance_m",))
    # the point estimate 8 / 9 = 0.89, not the mean of the houses' ratios (2 + 1/3) / 2 = 1.17
    assert "| utility / random | 2 | 3 | 0.89 [" in table
