"""lerobot's feature statistics: per episode exact (numpy; quantiles by linear interpolation), per
dataset the count-weighted combination lerobot's ``aggregate_stats`` computes (exact min, max,
mean and std; quantiles the count-weighted mean of the episodes'). Images: per channel, over the
frames, scaled to [0, 1], shape (3, 1, 1)."""

from __future__ import annotations

from typing import Any

import numpy as np

QUANTILES = (0.01, 0.10, 0.50, 0.90, 0.99)


def feature_stats(array: np.ndarray, image: bool = False) -> dict[str, np.ndarray]:
    """lerobot's per-episode statistics of one feature: ``array`` is (T, D) or, for images,
    (T, H, W, C) uint8 (then per channel in [0, 1], shaped (C, 1, 1))."""
    if image:
        flat = array.reshape(-1, array.shape[-1]).astype(np.float64) / 255.0
    else:
        flat = array.reshape(array.shape[0], -1).astype(np.float64)
    stats = {"min": flat.min(0), "max": flat.max(0), "mean": flat.mean(0), "std": flat.std(0)}
    for q in QUANTILES:
        stats[f"q{int(q * 100):02d}"] = np.quantile(flat, q, axis=0)
    if image:
        stats = {k: v.reshape(-1, 1, 1) for k, v in stats.items()}
    stats["count"] = np.array([array.shape[0]])
    return stats


class RunningStats:
    """The dataset's statistics from its episodes', as lerobot's ``aggregate_stats`` combines them,
    in constant memory: exact min / max / mean / std, count-weighted quantiles."""

    def __init__(self) -> None:
        self.count = 0
        self.parts: dict[str, np.ndarray] = {}

    def add(self, stats: dict[str, np.ndarray]) -> None:
        n = int(stats["count"][0])
        mean, var = stats["mean"], stats["std"] ** 2
        if not self.count:
            self.parts = {"min": stats["min"].copy(), "max": stats["max"].copy(), "mean": mean.copy(),
                          "m2": var * n, **{k: v * n for k, v in stats.items() if k.startswith("q")}}
        else:
            total = self.count + n
            delta = mean - self.parts["mean"]
            self.parts["m2"] = self.parts["m2"] + var * n + delta ** 2 * self.count * n / total
            self.parts["mean"] = self.parts["mean"] + delta * n / total
            self.parts["min"] = np.minimum(self.parts["min"], stats["min"])
            self.parts["max"] = np.maximum(self.parts["max"], stats["max"])
            for k in stats:
                if k.startswith("q"):
                    self.parts[k] = self.parts[k] + stats[k] * n
        self.count += n

    def result(self) -> dict[str, np.ndarray]:
        out = {"min": self.parts["min"], "max": self.parts["max"], "mean": self.parts["mean"],
               "std": np.sqrt(self.parts["m2"] / self.count), "count": np.array([self.count])}
        out.update({k: v / self.count for k, v in self.parts.items() if k.startswith("q")})
        return out


def listed(stats: dict[str, np.ndarray]) -> dict[str, Any]:
    return {k: v.tolist() for k, v in stats.items()}


