"""Each weighting scheme gives the weights its definition says, on a small labeled dataset."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from olaf.errors import OlafError
from olaf.policies.weighting import SCHEMES, scheme_weights

# 4 demo, 6 robot, 3 pre-intervention (two relabeled, one failed), 2 intervention samples
LABELS = np.array([-1] * 4 + [0] * 6 + [-10] * 3 + [1] * 2)
STATUS = np.array([0] * 10 + [1, 1, -1] + [0, 0])
DEMO, ROBOT, PRE, INTV = LABELS == -1, LABELS == 0, LABELS == -10, LABELS == 1


def share(weights: np.ndarray, mask: np.ndarray) -> float:
    return float(weights[mask].sum() / weights.sum())


def test_uniform_is_plain_bc() -> None:
    assert np.array_equal(scheme_weights("uniform", LABELS, STATUS), np.ones(15))


def test_hg_dagger_keeps_demos_and_interventions_only() -> None:
    w = scheme_weights("hg-dagger", LABELS, STATUS)
    assert np.all(w[DEMO | INTV] == 1) and np.all(w[ROBOT | PRE] == 0)


def test_iwr_balances_interventions_against_the_rest() -> None:
    w = scheme_weights("iwr", LABELS, STATUS)
    assert share(w, INTV) == pytest.approx(0.5)
    rest = w[~INTV]
    assert np.allclose(rest, rest[0])  # demos and robot samples alike


def test_sirius_class_shares() -> None:
    w = scheme_weights("sirius", LABELS, STATUS)
    assert share(w, INTV) == pytest.approx(0.5)
    assert share(w, DEMO) == pytest.approx(4 / 15)  # demos keep their natural share
    assert np.all(w[PRE] == 0)  # pre-intervention steps are not imitated
    assert share(w, ROBOT) == pytest.approx(1 - 0.5 - 4 / 15)
    assert np.allclose(w[ROBOT], w[ROBOT][0])


def test_sirius_without_interventions_is_demos_plus_robot_at_their_shares() -> None:
    labels = np.array([-1] * 2 + [0] * 8 + [-10] * 2)
    w = scheme_weights("sirius", labels, np.zeros(12))
    assert share(w, labels == -1) == pytest.approx(2 / 12)
    assert share(w, labels == 0) == pytest.approx(10 / 12)
    assert np.all(w[labels == -10] == 0)


def test_olaf_imitates_relabeled_steps_and_drops_failed_relabels() -> None:
    w = scheme_weights("olaf", LABELS, STATUS)
    assert np.all(w[STATUS == 1] == 1)
    assert np.all(w[STATUS == -1] == 0)
    assert np.all(w[DEMO | ROBOT | INTV] == 1)


def test_olaf_sirius_keeps_relabeled_preintervention_down_weighted() -> None:
    sirius = scheme_weights("sirius", LABELS, STATUS)
    w = scheme_weights("olaf-sirius", LABELS, STATUS)
    robot = w[ROBOT][0]
    assert np.allclose(w[PRE & (STATUS == 1)], 0.5 * robot)
    assert np.all(w[STATUS == -1] == 0)
    assert np.allclose(w[~PRE], sirius[~PRE])  # the other classes are Sirius'
    w2 = scheme_weights("olaf-sirius", LABELS, STATUS, preintv_ratio=0.25)
    assert np.allclose(w2[PRE & (STATUS == 1)], 0.25 * robot)


def test_unknown_scheme_and_bad_option_are_named() -> None:
    with pytest.raises(OlafError, match="unknown weighting scheme 'dagger'.*hg-dagger"):
        scheme_weights("dagger", LABELS, STATUS)
    with pytest.raises(OlafError, match="olaf-sirius.*bad options"):
        scheme_weights("olaf-sirius", LABELS, STATUS, ratio=2.0)


def test_every_scheme_gives_finite_nonnegative_weights() -> None:
    for name in SCHEMES:
        w = scheme_weights(name, LABELS, STATUS)
        assert w.shape == (15,) and np.all(np.isfinite(w)) and np.all(w >= 0) and w.sum() > 0, name


def test_training_never_samples_what_a_scheme_drops(can_demos: Path, can_interactions: Path) -> None:
    """Through the dataset: demo steps are labeled -1, interaction steps by their intv_labels, and
    HG-DAgger's sampler never draws a robot step."""
    from olaf.data.sequence import SequenceDataset
    from olaf.train import sample_indices

    data = SequenceDataset([can_demos, can_interactions], ["robot0_eef_pos"], 1)
    n_demo = int(np.sum(data.labels == -1))
    assert n_demo > 0 and np.all(data.labels[:n_demo] == -1)
    assert np.any(data.labels == -10) and np.any(data.labels == 0)
    weights = scheme_weights("hg-dagger", data.labels, data.status)
    drawn = sample_indices(weights, 2000, "sampling", torch.Generator().manual_seed(0))
    assert np.all(data.labels[drawn] == -1)  # no interventions in verbal-only data: demos only


def test_class_mix_counts_samples_and_their_share_of_batches() -> None:
    from olaf.policies.weighting import class_mix

    mix = class_mix(LABELS, scheme_weights("hg-dagger", LABELS, STATUS))
    assert mix["demo"] == {"samples": 4, "share": pytest.approx(4 / 6, abs=1e-4)}
    assert mix["robot"] == {"samples": 6, "share": 0.0}
    assert mix["intervention"]["share"] == pytest.approx(2 / 6, abs=1e-4)


def test_window_share_gives_the_windows_their_share_and_drops_failed_relabels() -> None:
    w = scheme_weights("window-share", LABELS, STATUS)
    kept_pre = PRE & (STATUS != -1)
    assert share(w, kept_pre) == pytest.approx(0.5)
    assert np.all(w[STATUS == -1] == 0)
    rest = w[~PRE]
    assert np.allclose(rest, rest[0])  # demos, robot and intervention samples alike
    w2 = scheme_weights("window-share", LABELS, STATUS, share=0.25)
    assert share(w2, kept_pre) == pytest.approx(0.25)
    # self-imitation's data (no relabels): the same steps, with the robot's own actions, upweighted
    w3 = scheme_weights("window-share", LABELS, np.zeros(15))
    assert share(w3, PRE) == pytest.approx(0.5) and np.allclose(w3[PRE], w3[PRE][0])
    with pytest.raises(OlafError, match="window-share.*share must be in"):
        scheme_weights("window-share", LABELS, STATUS, share=1.5)
