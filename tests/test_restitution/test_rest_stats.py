"""Per-condition statistics: intervals against closed forms and coverage, grouping, outliers."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pandas as pd
import pytest

from restitution.condition import stats
from restitution.condition.stats import (
    SMALL_SAMPLE,
    bootstrap_mean_ci,
    mean_ci,
    outlier_mask,
    summarise,
    wilson_interval,
)


def test_wilson_interval_matches_the_closed_form() -> None:
    # reference values of the Wilson score interval (z = 1.96): 0/10 -> [0, 0.2775],
    # 5/10 -> [0.2366, 0.7634], 50/50 -> [0.9287, 1]
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.27753), abs=1e-4)
    assert wilson_interval(5, 10) == pytest.approx((0.23659, 0.76341), abs=1e-4)
    assert wilson_interval(50, 50) == pytest.approx((0.92865, 1.0), abs=1e-4)
    assert all(np.isnan(wilson_interval(0, 0)))


def test_bootstrap_ci_covers_the_true_mean_at_about_95_percent() -> None:
    rng = np.random.default_rng(3)
    true_mean, hits, trials = 0.5, 0, 200
    for _ in range(trials):
        sample = rng.beta(5, 5, size=50)  # bounded, like e_n; mean 0.5
        low, high = bootstrap_mean_ci(sample, n_resamples=500, seed=int(rng.integers(1 << 30)))
        hits += low <= true_mean <= high
    # 200 trials of a 95 % interval: binomial sd 1.5 %; the percentile bootstrap is known to
    # undercover slightly at n = 50, so accept 90-99 %
    assert 0.90 <= hits / trials <= 0.99


@pytest.mark.parametrize("n, chunk_values", [(10, 1 << 18), (37, 1000), (1000, 3000), (5000, 4999)])
def test_the_bootstrap_drawn_in_blocks_is_the_single_draw(monkeypatch: pytest.MonkeyPatch, n: int,
                                                          chunk_values: int) -> None:
    # one block of all 4000 rows; blocks of 27 rows (4000 = 148 x 27 + 4), of 3 rows and of 1
    # row (fewer values a block than n): the same resamples as one (n_resamples, n) draw, so
    # the same interval bit for bit
    monkeypatch.setattr(stats, "BOOTSTRAP_CHUNK_VALUES", chunk_values)
    sample = np.random.default_rng(n).beta(5, 5, size=n)
    rng = np.random.default_rng(0)
    single = np.percentile(sample[rng.integers(0, n, size=(stats.N_BOOTSTRAP, n))].mean(axis=1), [2.5, 97.5])
    assert bootstrap_mean_ci(sample) == (float(single[0]), float(single[1]))


def test_the_bootstrap_memory_does_not_grow_with_the_drops() -> None:
    # 5000 drops: one (4000, 5000) draw held 320 MB (indices and values); in blocks, a few MB
    sample = np.random.default_rng(1).beta(5, 5, size=5000)
    tracemalloc.start()
    try:
        bootstrap_mean_ci(sample)
        peak_bytes = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak_bytes < 2.5 * 8 * stats.BOOTSTRAP_CHUNK_VALUES  # 4 MB of blocks, plus the means


def test_the_ci_of_a_few_drops_covers_the_true_mean_at_about_95_percent() -> None:
    # 3 drops (the sample data): the bootstrap would give their range (75 % coverage); the
    # t interval holds 95 %. 2000 trials: binomial sd 0.5 %; accept 93-97 %.
    rng = np.random.default_rng(4)
    hits, trials = 0, 2000
    for _ in range(trials):
        low, high = mean_ci(rng.normal(0.5, 0.02, size=3))
        hits += low <= 0.5 <= high
    assert 0.93 <= hits / trials <= 0.97
    sample = rng.beta(5, 5, size=SMALL_SAMPLE)
    assert mean_ci(sample) == bootstrap_mean_ci(sample)  # from SMALL_SAMPLE on: the bootstrap
    assert mean_ci(np.zeros(3)) == (0.0, 0.0)  # a condition where every drop stuck


def test_outliers_are_flagged_by_tukey_fences() -> None:
    values = np.array([0.50, 0.51, 0.49, 0.50, 0.52, 0.48, 0.10])
    assert outlier_mask(values).tolist() == [False] * 6 + [True]


def test_per_condition_groups_counts_and_sticking() -> None:
    drops = pd.DataFrame({
        "video": [f"d{i}" for i in range(7)],
        "status": ["ok"] * 6 + ["error"],
        "e_n": [0.6, 0.62, 0.58, 0.0, 0.3, 0.32, np.nan],
        "e_n_err": [0.01] * 7,
        "stuck": [False, False, False, True, False, False, False],
        "v_impact_m_s": [2.36] * 7,
        "rupture_height_mm": [1.5, 1.6, 1.4, np.nan, 2.0, 2.1, np.nan],
        "layer_thickness_mm": [0.1, 0.1, 0.1, 0.1, 0.5, 0.5, 0.5],
    })
    table, members = summarise(drops, ["layer_thickness_mm"])
    stats = table.set_index("layer_thickness_mm")
    thin, thick = stats.loc[0.1], stats.loc[0.5]
    assert (thin["n"], thin["n_ok"], thin["n_stuck"]) == (4, 4, 1)
    assert (thick["n"], thick["n_ok"], thick["n_failed"]) == (3, 2, 1)
    assert thin["e_n_mean"] == pytest.approx(np.mean([0.6, 0.62, 0.58, 0.0]))  # stuck counts as 0
    assert thin["stuck_fraction"] == pytest.approx(0.25)
    assert thin["stuck_ci_low"] < 0.25 < thin["stuck_ci_high"]
    assert thin["rupture_height_mean_mm"] == pytest.approx(1.5)  # stuck drops have no rupture
    assert thin["e_n_ci_low"] <= thin["e_n_mean"] <= thin["e_n_ci_high"]
    # which drop is in which condition: one row a drop, in the order of drops.csv
    assert members["video"].tolist() == drops["video"].tolist()
    assert members.loc[members["layer_thickness_mm"] == 0.5, "video"].tolist() == ["d4", "d5", "d6"]
    assert members["condition_label"].tolist() == ["layer_thickness_mm=0.1"] * 4 + ["layer_thickness_mm=0.5"] * 3
    # the stuck drop's e_n = 0 is outside the fences of 0.58-0.62
    assert members["outlier"].tolist() == [False, False, False, True, False, False, False]
    assert thin["n_outliers"] == 1 and thick["n_outliers"] == 0


def test_drops_without_any_condition_get_a_readable_label() -> None:
    from restitution.condition.stats import UNKNOWN_CONDITION

    drops = pd.DataFrame([
        {"video": "good", "status": "ok", "e_n": 0.6, "e_n_err": 0.001, "stuck": False, "v_impact_m_s": 2.36,
         "rupture_height_mm": 2.0, "condition": "h200", "layer_thickness_mm": 0.2},
        # its sidecar was invalid JSON: process could not read a single condition field
        {"video": "broken", "status": "error", "e_n": np.nan, "e_n_err": np.nan, "stuck": False,
         "v_impact_m_s": np.nan, "rupture_height_mm": np.nan, "condition": np.nan, "layer_thickness_mm": np.nan},
    ])
    stats, members = summarise(drops, ["condition", "layer_thickness_mm"])
    assert members.set_index("video").loc["good", "condition_label"] == "h200"
    assert members.set_index("video").loc["broken", "condition_label"] == UNKNOWN_CONDITION  # was "nan"
    table = stats.set_index("condition_label")
    assert table.loc[UNKNOWN_CONDITION, "n_failed"] == 1 and table.loc["h200", "n_ok"] == 1
