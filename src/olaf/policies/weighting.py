"""Sample weighting schemes over aggregated data (demos + interaction data), by name.

Every scheme maps each training sample's class (demo, robot, pre-intervention, intervention,
from ``intv_labels``) and relabel status to a weight; training samples by weight. Class-share
schemes give a class a share of every batch and split it evenly over that class's samples.

- ``uniform`` (BC, self-imitation): every sample weight 1.
- ``hg-dagger`` (Kelly et al. 2019): demos and intervention samples only.
- ``iwr`` (Mandlekar et al. 2020): intervention samples get half of every batch, the rest
  (demos, the robot's samples) the other half.
- ``sirius`` (Liu et al. 2022, as its code sets the class ratios): interventions 50%, demos
  their natural share of the data, pre-intervention 0, the robot's other samples the rest.
- ``olaf``: every sample weight 1, except failed relabels (the critic gave no answer, so the
  step still holds the mistaken action): 0.
- ``olaf-sirius``: Sirius' shares, but relabeled pre-intervention samples are kept, down-weighted
  to ``preintv_ratio`` (default 0.5) of a robot sample's weight; failed relabels 0.
- ``window-share`` (not in the paper): the K steps before each stop (the pre-intervention
  samples: relabeled in OLAF's data, the robot's own actions in self-imitation's) get ``share``
  (default 0.5, IWR's share for corrected data) of every batch, the other classes the rest in
  their natural proportion; failed relabels 0. On OLAF's data it weights the relabels the way IWR
  weights interventions; on self-imitation's data it is the control that upweights the same
  steps without their relabels.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from olaf.data.interactions import IntvLabel, RelabelStatus
from olaf.errors import OlafError

RELABELED, FAILED = int(RelabelStatus.RELABELED), int(RelabelStatus.FAILED)
DEMO, ROBOT, INTV, PRE = (int(IntvLabel.DEMO), int(IntvLabel.ROBOT), int(IntvLabel.INTERVENTION),
                          int(IntvLabel.PRE_INTERVENTION))


def _class_shares(labels: np.ndarray, shares: dict[int, float]) -> np.ndarray:
    """Per-sample weights that give class ``c`` the fraction ``shares[c]`` of the samples drawn.
    A class with no samples gives its share to the others in proportion to theirs."""
    weights = np.zeros(len(labels), dtype=np.float64)
    present = {c: s for c, s in shares.items() if s > 0 and np.any(labels == c)}
    total = sum(present.values())
    for c, share in present.items():
        mask = labels == c
        weights[mask] = share / total / mask.sum()
    return weights * len(labels)  # mean weight ~1, so the scale reads like uniform


def uniform(labels: np.ndarray, status: np.ndarray) -> np.ndarray:
    return np.ones(len(labels))


def hg_dagger(labels: np.ndarray, status: np.ndarray) -> np.ndarray:
    return np.isin(labels, (DEMO, INTV)).astype(np.float64)


def iwr(labels: np.ndarray, status: np.ndarray) -> np.ndarray:
    merged = np.where(labels == INTV, INTV, ROBOT)  # everything not an intervention is one class
    return _class_shares(merged, {INTV: 0.5, ROBOT: 0.5})


def _sirius_shares(labels: np.ndarray, intv_share: float = 0.5) -> dict[int, float]:
    demo_share = float(np.mean(labels == DEMO))
    intv = intv_share if np.any(labels == INTV) else 0.0
    return {INTV: intv, DEMO: demo_share, ROBOT: max(1.0 - intv - demo_share, 0.0)}


def sirius(labels: np.ndarray, status: np.ndarray) -> np.ndarray:
    return _class_shares(labels, _sirius_shares(labels))


def olaf(labels: np.ndarray, status: np.ndarray) -> np.ndarray:
    return np.where(status == FAILED, 0.0, 1.0)


def olaf_sirius(labels: np.ndarray, status: np.ndarray, preintv_ratio: float = 0.5) -> np.ndarray:
    weights = sirius(labels, status)
    robot = weights[labels == ROBOT]
    robot_weight = float(robot[0]) if len(robot) else 1.0
    kept = (labels == PRE) & (status == RELABELED)
    weights[kept] = preintv_ratio * robot_weight
    return weights


def window_share(labels: np.ndarray, status: np.ndarray, share: float = 0.5) -> np.ndarray:
    if not 0.0 < share < 1.0:
        raise OlafError(f"weighting scheme 'window-share': share must be in (0, 1), got {share}")
    window, rest, dropped = 0, 1, 2
    merged = np.where(labels == PRE, window, rest)  # everything outside the windows is one class
    merged[status == FAILED] = dropped  # a class of its own, given no share
    return _class_shares(merged, {window: share, rest: 1.0 - share})


SCHEMES: dict[str, Callable[..., np.ndarray]] = {
    "uniform": uniform,
    "hg-dagger": hg_dagger,
    "iwr": iwr,
    "sirius": sirius,
    "olaf": olaf,
    "olaf-sirius": olaf_sirius,
    "window-share": window_share,
}


CLASS_NAMES = {DEMO: "demo", ROBOT: "robot", INTV: "intervention", PRE: "pre-intervention"}


def class_mix(labels: np.ndarray, weights: np.ndarray) -> dict[str, dict[str, float]]:
    """Per class present: how many samples, and the share of drawn samples its weights give it."""
    total = float(weights.sum())
    return {name: {"samples": int(mask.sum()), "share": round(float(weights[mask].sum()) / total, 4)}
            for label, name in CLASS_NAMES.items() if (mask := labels == label).any()}


def check_scheme(name: str) -> str:
    if name not in SCHEMES:
        raise OlafError(f"unknown weighting scheme {name!r}; known: {', '.join(SCHEMES)}")
    return name


def scheme_weights(name: str, labels: np.ndarray, status: np.ndarray, **options: float) -> np.ndarray:
    """Weights for samples with ``intv_labels`` ``labels`` and ``relabel_status`` ``status``."""
    try:
        return SCHEMES[check_scheme(name)](np.asarray(labels), np.asarray(status), **options)
    except TypeError as error:
        raise OlafError(f"weighting scheme {name!r}: bad options {options} ({error})") from None
