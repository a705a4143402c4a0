import numpy as np
import pytest

from olaf.stats import mcnemar_exact, paired_bootstrap, t_interval, t_quantile, wilson_interval


def test_the_interval_covers_a_known_difference_about_95_percent_of_the_time() -> None:
    """Simulated paired outcomes whose true difference is +10 points: the 95% interval should
    contain it in roughly 95% of repetitions (binomial tolerance), and exclude 0 most of the time."""
    rng = np.random.default_rng(1)
    covered = excludes_zero = 0
    trials = 200
    for t in range(trials):
        seed_skill = rng.uniform(0.2, 0.6, size=(5, 1))  # seeds differ, as pretrained policies do
        base = rng.random((5, 200)) < seed_skill
        better = base | (rng.random((5, 200)) < 0.10 / (1 - seed_skill))  # +10 points in expectation
        result = paired_bootstrap(better, base, n_boot=2000, seed=t)
        truth = 100 * float(np.mean(0.10 / (1 - seed_skill) * (1 - seed_skill)))
        covered += result.low <= truth <= result.high
        excludes_zero += result.low > 0
    assert 0.88 * trials <= covered <= trials
    assert excludes_zero >= 0.9 * trials


def test_no_difference_gives_an_interval_around_zero_and_a_large_p() -> None:
    rng = np.random.default_rng(0)
    a = rng.random((3, 200)) < 0.4
    result = paired_bootstrap(a, a.copy())
    assert result.mean == result.low == result.high == 0.0 and result.p_value == 1.0


def test_mcnemar_on_hand_counts() -> None:
    a = np.array([1] * 10 + [0] * 2 + [1] * 5, dtype=bool)
    b = np.array([0] * 10 + [1] * 2 + [1] * 5, dtype=bool)
    # 10 vs 2 discordant pairs: p = 2 * P(X <= 2), X ~ Bin(12, 0.5) = 2 * 79 / 4096
    assert mcnemar_exact(a, b) == pytest.approx(2 * 79 / 4096)
    with pytest.raises(ValueError, match="same"):
        paired_bootstrap(np.zeros((2, 3)), np.zeros((2, 4)))


def test_wilson_interval_matches_the_textbook_values() -> None:
    # 7 of 30 and 23 of 30 at 95% (z = 1.95996): the formula's values to 4 decimals.
    assert wilson_interval(7, 30) == pytest.approx((0.1179, 0.4093), abs=1e-4)
    assert wilson_interval(23, 30) == pytest.approx((0.5907, 0.8821), abs=1e-4)
    low, high = wilson_interval(0, 30)
    assert low == 0.0 and high == pytest.approx(0.1135, abs=1e-4)
    assert wilson_interval(15, 30, level=0.5)[1] - wilson_interval(15, 30, level=0.5)[0] < 0.15


def test_wilson_interval_covers_the_true_rate_about_95_percent_of_the_time() -> None:
    rng = np.random.default_rng(0)
    hits = 0
    for rate in np.linspace(0.1, 0.9, 9):
        for successes in rng.binomial(30, rate, size=200):
            low, high = wilson_interval(int(successes), 30)
            hits += low <= rate <= high
    assert 0.92 * 1800 <= hits <= 0.98 * 1800


@pytest.mark.parametrize("successes, n, level", [(-1, 30, 0.95), (31, 30, 0.95), (0, 0, 0.95), (3, 30, 1.0)])
def test_wilson_interval_refuses_bad_input(successes: int, n: int, level: float) -> None:
    with pytest.raises(ValueError):
        wilson_interval(successes, n, level)


def test_runs_of_a_cell_are_averaged_for_the_interval_and_paired_run_by_run_for_mcnemar() -> None:
    rng = np.random.default_rng(3)
    a = (rng.random((3, 2, 40)) < 0.6).astype(int)
    b = (rng.random((3, 2, 40)) < 0.4).astype(int)
    runs = paired_bootstrap(a, b)
    mean = paired_bootstrap(a.mean(axis=1), b.mean(axis=1))
    assert (runs.mean, runs.low, runs.high) == pytest.approx((mean.mean, mean.low, mean.high))
    assert runs.p_value == pytest.approx(mcnemar_exact(a.ravel() > 0, b.ravel() > 0))
    assert np.isnan(mean.p_value) and "McNemar" not in mean.text()  # averaged outcomes are no McNemar pairs
    with pytest.raises(ValueError, match="seeds, runs, rollouts"):
        paired_bootstrap(a, b[:, :1])


def test_t_quantile_matches_the_textbook_table() -> None:
    for df, value in [(1, 12.706), (2, 4.303), (3, 3.182), (5, 2.571), (8, 2.306), (30, 2.042)]:
        assert t_quantile(0.975, df) == pytest.approx(value, abs=1e-3)
    assert t_quantile(0.995, 2) == pytest.approx(9.925, abs=1e-3)
    low, high = t_interval(np.array([1.0, 2.0, 3.0]))
    assert (low, high) == pytest.approx((2 - 4.303 / np.sqrt(3), 2 + 4.303 / np.sqrt(3)), abs=1e-3)
    assert np.isnan(t_interval(np.array([1.0]))).all()
    with pytest.raises(ValueError, match="df"):
        t_quantile(0.975, 0)


def test_with_three_seeds_whose_effects_differ_the_t_interval_covers_and_the_bootstrap_falls_short() -> None:
    """The effect varies from seed to seed (as OLAF - BC does: its pretrained policy and
    interactions differ), and the claim is about its mean over seeds. With three seeds the bootstrap
    cannot reach past the most extreme seed and covers the mean far less than 95% of the time;
    Student's t over the seeds' differences covers it about 95% of the time."""
    rng = np.random.default_rng(3)
    trials, boot_covered, t_covered = 300, 0, 0
    for t in range(trials):
        base_rate = rng.uniform(0.3, 0.5, size=(3, 1))
        effect = rng.normal(0.05, 0.08, size=(3, 1))  # the truth is its mean, +5 points
        u = rng.random((3, 100))
        result = paired_bootstrap(u < base_rate + effect, u < base_rate, n_boot=1000, seed=t)
        boot_covered += result.low <= 5.0 <= result.high
        t_covered += result.t_low <= 5.0 <= result.t_high
    assert t_covered >= 0.9 * trials
    assert boot_covered <= t_covered - 0.1 * trials


def test_a_paired_difference_round_trips_through_strict_json_without_nan() -> None:
    import json
    import math

    from olaf.stats import PairedDifference

    rng = np.random.default_rng(0)
    one_seed = paired_bootstrap(rng.random((1, 20)) < 0.5, rng.random((1, 20)) < 0.4, n_boot=200)
    assert math.isnan(one_seed.t_low)  # one seed: no t interval
    text = json.dumps(one_seed.to_json(), allow_nan=False)
    back = PairedDifference.from_json(json.loads(text))
    assert back.text() == one_seed.text() and "t over seeds" not in back.text()
    old = {k: v for k, v in one_seed.to_json().items() if not k.startswith("t_")}  # written before the t interval
    assert PairedDifference.from_json(old).text() == one_seed.text()
    three = paired_bootstrap(rng.random((3, 20)) < 0.5, rng.random((3, 20)) < 0.4, n_boot=200)
    assert "t over seeds [" in PairedDifference.from_json(json.loads(json.dumps(three.to_json()))).text()


def test_the_t_test_over_seeds_matches_students_and_says_what_mcnemar_does_not() -> None:
    import math

    from olaf.stats import t_interval, t_test_p

    # reference values from scipy.stats.ttest_1samp (two-sided)
    assert t_test_p(np.array([1.0, 2.0, 3.0])) == pytest.approx(0.0741799, abs=1e-5)
    assert t_test_p(np.array([24, -11, 8, 6, -2, 35])) == pytest.approx(0.2066307, abs=1e-5)
    assert t_test_p(np.array([-1.0, -2.0, -3.0])) == t_test_p(np.array([1.0, 2.0, 3.0]))  # two-sided
    assert math.isnan(t_test_p(np.array([5.0])))
    assert t_test_p(np.zeros(3)) == 1.0 and t_test_p(np.full(3, 0.1)) == 0.0
    # p < 0.05 exactly where the 95% t interval leaves out 0
    rng = np.random.default_rng(1)
    for _ in range(50):
        values = rng.normal(0.5, 1.0, size=int(rng.integers(2, 8)))
        low, high = t_interval(values)
        assert (t_test_p(values) < 0.05) == (low > 0 or high < 0)
    # seeds that disagree (+40, +35, -5 points): McNemar's p counts the 300 episodes as independent
    # and is tiny; over three seeds the gap is not established, and the t test says so
    a = np.zeros((3, 100))
    b = np.zeros((3, 100))
    a[0, :60], b[0, :20] = 1, 1
    a[1, :55], b[1, :20] = 1, 1
    a[2, :10], b[2, :15] = 1, 1
    d = paired_bootstrap(a, b, n_boot=500)
    assert d.p_value < 1e-6 and d.t_p > 0.1 and d.t_low < 0
    assert f"McNemar p = {d.p_value:.3f}" in d.text() and f", p = {d.t_p:.3f}" in d.text()


def test_the_std_interval_is_the_chi_square_one_and_covers_the_true_spread_95_percent_of_the_time() -> None:
    import math

    from olaf.stats import chi2_cdf, chi2_quantile, std_interval

    # textbook chi-square quantiles
    assert chi2_quantile(0.025, 4) == pytest.approx(0.484419, abs=1e-5)
    assert chi2_quantile(0.975, 4) == pytest.approx(11.143287, abs=1e-5)
    assert chi2_quantile(0.5, 1) == pytest.approx(0.454936, abs=1e-5)
    assert chi2_quantile(0.975, 30) == pytest.approx(46.979242, abs=1e-4)
    values = np.array([45.0, 46.0, 39.0, 45.0, 41.0])
    low, high = std_interval(values)
    sd = values.std(ddof=1)
    assert low < sd < high
    assert (low, high) == pytest.approx((sd * math.sqrt(4 / 11.143287), sd * math.sqrt(4 / 0.484419)), rel=1e-5)
    assert all(math.isnan(v) for v in std_interval(np.array([3.0])))
    rng = np.random.default_rng(0)
    covered = 0
    for _ in range(2000):
        low, high = std_interval(rng.normal(40.0, 6.0, size=5))
        covered += low <= 6.0 <= high
    assert 0.93 <= covered / 2000 <= 0.97
    assert chi2_cdf(1e6, 3) == 1.0 and chi2_cdf(2.0, 2) == pytest.approx(1 - math.exp(-1.0), abs=1e-12)
    with pytest.raises(ValueError, match="need x >= 0"):
        chi2_cdf(math.nan, 3)


def test_a_pooled_std_weights_each_cells_variance_by_its_degrees_of_freedom() -> None:
    import math

    from olaf.stats import pooled_std

    # cells at different means: pooling is about each cell's own mean, not the grand mean
    std, df = pooled_std([np.array([10.0, 12.0, 14.0]), np.array([50.0, 51.0])])
    assert df == 3 and std == pytest.approx(math.sqrt((8.0 + 0.5) / 3))
    one = np.array([45.0, 46.0, 39.0, 45.0, 41.0])
    assert pooled_std([one]) == (pytest.approx(one.std(ddof=1)), 4)
    with pytest.raises(ValueError, match="at least two"):
        pooled_std([np.array([1.0])])
    with pytest.raises(ValueError, match="must each hold a value"):
        pooled_std([one, np.array([])])
