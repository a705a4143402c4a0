"""Paired comparisons of success rates: a bootstrap confidence interval and an exact test.

Methods compared on the same pipeline seeds (same pretrained policy and interactions) and the
same evaluation rollout seeds give paired 0/1 outcomes ``(seeds, rollouts)``. The difference is
only a result with its uncertainty: :func:`paired_bootstrap` resamples seeds, then rollouts
within each seed (both sources of noise), and :func:`mcnemar_exact` tests the per-episode
pairs (how often one method succeeds where the other fails; it counts a seed's episodes as
independent though they share one trained policy, so its p is too small wherever seeds differ,
and :func:`t_test_p` is the test over seeds). With few seeds the bootstrap's
interval is too narrow (three seeds have only 10 distinct resamples, and it never reaches past the
most extreme seed), so :func:`paired_bootstrap` also gives Student's t interval over the seeds'
mean differences (each seed one observation, ``seeds - 1`` degrees of freedom), which widens as it
should when seeds are few. :func:`wilson_interval` is the interval of one success rate (e.g. a
pretrained policy's, over its evaluation rollouts).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PairedDifference:
    mean: float  # in points (percent)
    low: float
    high: float
    level: float
    seeds: int
    rollouts: int
    # McNemar's exact test over all paired episodes: it counts a seed's episodes as independent,
    # though they share one trained policy, so it is too small wherever seeds differ
    p_value: float
    # Student's t interval over the seeds' mean differences and its two-sided p (each seed one
    # observation; NaN with one seed, and in results written before they existed)
    t_low: float = math.nan
    t_high: float = math.nan
    t_p: float = math.nan

    def to_json(self) -> dict[str, float | int | None]:
        """Its fields for strict JSON: a NaN (no p, no t interval) as null."""
        return {k: None if isinstance(v, float) and math.isnan(v) else v for k, v in self.__dict__.items()}

    @classmethod
    def from_json(cls, data: dict[str, float | int | None]) -> PairedDifference:
        """The inverse of :meth:`to_json`; also reads results written before the t interval (or with NaN)."""
        return cls(**{k: math.nan if v is None else v for k, v in data.items()})

    def text(self) -> str:
        # no p where the outcomes were averaged over training runs without the runs themselves
        p = "" if math.isnan(self.p_value) else f"McNemar p = {self.p_value:.3f}; "
        t = "" if math.isnan(self.t_low) else f"; t over seeds [{self.t_low:+.1f}, {self.t_high:+.1f}]"
        t += "" if math.isnan(self.t_p) else f", p = {self.t_p:.3f}"
        return (f"{self.mean:+.1f} [{self.low:+.1f}, {self.high:+.1f}]{t} ({p}"
                f"{self.seeds} seeds x {self.rollouts} rollouts)")


def paired_bootstrap(a: np.ndarray, b: np.ndarray, n_boot: int = 10_000, level: float = 0.95,
                     seed: int = 0) -> PairedDifference:
    """``a - b`` in points for paired outcomes of shape (seeds, rollouts), with a hierarchical
    bootstrap interval (seeds resampled, then rollouts within each resampled seed).

    Outcomes of shape (seeds, runs, rollouts) are cells of several training runs, each scored on
    the same rollouts: the interval resamples seeds and rollouts of each rollout's success averaged
    over the runs (a seed's runs stay together, so their spread enters through the seeds), and
    McNemar's test pairs run ``j`` of ``a`` with run ``j`` of ``b`` (the same training seed)."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if a.shape != b.shape or a.ndim not in (2, 3) or 0 in a.shape:
        raise ValueError("paired outcomes need the same (seeds, rollouts) or (seeds, runs, rollouts) shape, "
                         f"got {a.shape} and {b.shape}")
    if not 0 < level < 1:
        raise ValueError(f"level must be in (0, 1), got {level}")
    episodes_a, episodes_b = a.ravel(), b.ravel()
    if a.ndim == 3:
        a, b = a.mean(axis=1), b.mean(axis=1)
    d = a - b
    seeds, rollouts = d.shape
    rng = np.random.default_rng(seed)
    pick_seeds = rng.integers(0, seeds, size=(n_boot, seeds))
    pick_rollouts = rng.integers(0, rollouts, size=(n_boot, seeds, rollouts))
    boot = d[pick_seeds[..., None], pick_rollouts].mean(axis=(1, 2))
    low, high = np.quantile(boot, [(1 - level) / 2, 1 - (1 - level) / 2])
    binary = np.isin(episodes_a, (0, 1)).all() and np.isin(episodes_b, (0, 1)).all()
    p_value = mcnemar_exact(episodes_a > 0.5, episodes_b > 0.5) if binary else float("nan")
    t_low, t_high = t_interval(d.mean(axis=1), level)
    return PairedDifference(100 * float(d.mean()), 100 * float(low), 100 * float(high), level, seeds, rollouts,
                            p_value, 100 * t_low, 100 * t_high, t_test_p(d.mean(axis=1)))


def t_interval(values: np.ndarray, level: float = 0.95) -> tuple[float, float]:
    """Student's t interval of the mean of ``values`` (one per seed): mean -/+ t * sd / sqrt(n),
    with ``n - 1`` degrees of freedom; (NaN, NaN) for fewer than two values."""
    values = np.asarray(values, dtype=np.float64).ravel()
    if not 0 < level < 1:
        raise ValueError(f"level must be in (0, 1), got {level}")
    n = len(values)
    if n < 2:
        return math.nan, math.nan
    half = t_quantile(1 - (1 - level) / 2, n - 1) * float(values.std(ddof=1)) / math.sqrt(n)
    return float(values.mean()) - half, float(values.mean()) + half


def t_test_p(values: np.ndarray) -> float:
    """Two-sided p of Student's one-sample t test that the mean of ``values`` (one per seed) is 0;
    NaN for fewer than two values, 1 or 0 where they do not vary (all zero, or not)."""
    values = np.asarray(values, dtype=np.float64).ravel()
    n = len(values)
    if n < 2:
        return math.nan
    sd = float(values.std(ddof=1))
    if sd == 0.0:
        return 1.0 if float(values.mean()) == 0.0 else 0.0
    t = abs(float(values.mean())) / (sd / math.sqrt(n))
    return min(1.0, max(0.0, 2.0 * (1.0 - t_cdf(t, n - 1))))


def t_cdf(t: float, df: int) -> float:
    """P(T <= t) for Student's t with ``df`` degrees of freedom and ``t >= 0`` (Simpson's rule on
    the density; to ~1e-6, no SciPy needed)."""
    if t < 0 or df < 1:
        raise ValueError(f"need t >= 0 and df >= 1, got t={t}, df={df}")
    if t == 0:
        return 0.5
    log_c = math.lgamma((df + 1) / 2) - math.lgamma(df / 2) - 0.5 * math.log(df * math.pi)
    x = np.linspace(0.0, t, 4001)
    f = np.exp(log_c - (df + 1) / 2 * np.log1p(x * x / df))
    h = t / 4000
    return min(1.0, 0.5 + h / 3 * float(f[0] + f[-1] + 4 * f[1:-1:2].sum() + 2 * f[2:-1:2].sum()))


def t_quantile(q: float, df: int) -> float:
    """Student's t quantile for ``0.5 <= q < 1`` and ``df`` degrees of freedom, by bisection on its
    CDF (Simpson's rule on the density; to ~1e-6, no SciPy needed)."""
    if not 0.5 <= q < 1 or df < 1:
        raise ValueError(f"need 0.5 <= q < 1 and df >= 1, got q={q}, df={df}")
    return _invert(lambda t: t_cdf(t, df), q, 1.0, steps=60)


def _invert(cdf: Callable[[float], float], q: float, high: float, steps: int) -> float:
    """The x >= 0 where the increasing ``cdf`` reaches ``q``: double ``high`` until it does, then bisect."""
    low = 0.0
    while cdf(high) < q:
        high *= 2
    for _ in range(steps):
        mid = (low + high) / 2
        low, high = (mid, high) if cdf(mid) < q else (low, mid)
    return (low + high) / 2


def std_interval(values: np.ndarray, level: float = 0.95) -> tuple[float, float]:
    """The chi-square interval of the true standard deviation behind ``values`` (e.g. one success
    rate per training seed), for normal data: five values' std is itself uncertain, within
    [0.60, 2.87] x the sample's at 95%. (NaN, NaN) for fewer than two values."""
    values = np.asarray(values, dtype=np.float64).ravel()
    if len(values) < 2:
        return math.nan, math.nan
    return chi2_std_interval(float(values.std(ddof=1)), len(values) - 1, level)


def pooled_std(groups: list[np.ndarray]) -> tuple[float, int]:
    """The standard deviation pooled over ``groups`` (each about its own mean: the root of their
    variances weighted by degrees of freedom) and its degrees of freedom, sum(n_i - 1)."""
    groups = [np.asarray(g, dtype=np.float64).ravel() for g in groups]
    if any(len(g) == 0 for g in groups):
        raise ValueError("a pooled std's groups must each hold a value")
    df = sum(len(g) - 1 for g in groups)
    if df < 1:
        raise ValueError("a pooled std needs a group of at least two values")
    return math.sqrt(sum(float(((g - g.mean()) ** 2).sum()) for g in groups) / df), df


def chi2_std_interval(std: float, df: int, level: float = 0.95) -> tuple[float, float]:
    """The chi-square interval of a true std estimated as ``std`` on ``df`` degrees of freedom:
    std * sqrt(df / chi2_q) at q = 1 - a/2 and a/2."""
    if not 0 < level < 1:
        raise ValueError(f"level must be in (0, 1), got {level}")
    tail = (1 - level) / 2
    return std * math.sqrt(df / chi2_quantile(1 - tail, df)), std * math.sqrt(df / chi2_quantile(tail, df))


def chi2_cdf(x: float, df: int) -> float:
    """P(X <= x) for the chi-square distribution with ``df`` degrees of freedom: the regularized lower
    incomplete gamma P(df/2, x/2), by its series (to ~1e-12; no SciPy needed)."""
    if not x >= 0 or df < 1:  # NaN too
        raise ValueError(f"need x >= 0 and df >= 1, got x={x}, df={df}")
    if x == 0:
        return 0.0
    a, z = df / 2, x / 2
    if z > a + 40 * math.sqrt(a) + 50:  # past the mean by 40 sd and more: 1 to double precision
        return 1.0
    term = total = 1.0 / a
    k = 0
    while abs(term) > 1e-15 * abs(total) and k < 10_000:
        k += 1
        term *= z / (a + k)
        total += term
    return min(1.0, math.exp(a * math.log(z) - z - math.lgamma(a)) * total)


def chi2_quantile(q: float, df: int) -> float:
    """The chi-square quantile for ``0 < q < 1`` by bisection on :func:`chi2_cdf`."""
    if not 0 < q < 1 or df < 1:
        raise ValueError(f"need 0 < q < 1 and df >= 1, got q={q}, df={df}")
    return _invert(lambda x: chi2_cdf(x, df), q, float(df), steps=100)


def mcnemar_exact(a: np.ndarray, b: np.ndarray) -> float:
    """Two-sided exact McNemar p-value for paired successes ``a`` and ``b`` (booleans)."""
    a, b = np.asarray(a, dtype=bool), np.asarray(b, dtype=bool)
    only_a, only_b = int(np.sum(a & ~b)), int(np.sum(~a & b))
    n = only_a + only_b
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, k) for k in range(min(only_a, only_b) + 1)) / 2 ** n
    return min(1.0, 2 * tail)


def wilson_interval(successes: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a success rate ``successes / n`` (as fractions in [0, 1])."""
    if n <= 0 or not 0 <= successes <= n:
        raise ValueError(f"need 0 <= successes <= n and n > 0, got successes={successes}, n={n}")
    if not 0 < level < 1:
        raise ValueError(f"level must be in (0, 1), got {level}")
    z = _normal_quantile(1 - (1 - level) / 2)
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def _normal_quantile(q: float) -> float:
    """The standard normal's quantile by bisection on ``erf`` (exact to ~1e-12; no SciPy needed)."""
    low, high = -10.0, 10.0
    for _ in range(100):
        mid = (low + high) / 2
        if 0.5 * (1 + math.erf(mid / math.sqrt(2))) < q:
            low = mid
        else:
            high = mid
    return (low + high) / 2
