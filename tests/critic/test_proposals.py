from __future__ import annotations

import numpy as np
import pytest

from olaf.critic.intent import ONEDIM_MOVES
from olaf.critic.proposals import Proposal, gripper_value, to_ints
from olaf.errors import OlafError


def test_onedim_candidates_follow_the_paper() -> None:
    proposal = Proposal()
    ints = [to_ints(c) for c in proposal.candidates(-1.0)]
    assert ints[0] == [20, 0, 0, 0, 0, 0, -100] and ints[3] == [0, 0, 0, 0, 0, 20, -100]
    assert ints[5] == [0, -20, 0, 0, 0, 0, -100] and ints[7] == [0, 0, 0, 0, 0, -20, -100]
    assert len(ints) == len(ONEDIM_MOVES) == 8
    text = proposal.choices_text(None, np.zeros(7))
    assert "Action 6: [   0    0  -20    0    0    0 grip]" in text


def test_onedim_plus_original_adds_and_clips() -> None:
    original = np.array([0.9, -0.3, 0.1, 0.0, 0.0, 0.05, -1.0])
    action = Proposal("onedim+original").apply(original, index=0, grip=1.0)
    assert np.allclose(action, [1.0, -0.3, 0.1, 0.0, 0.0, 0.05, 1.0])  # 0.9 + 0.2 clipped to 1
    action = Proposal("onedim+original").apply(original, index=5, grip=-1.0)
    assert np.allclose(action, [0.9, -0.5, 0.1, 0, 0, 0.05, -1.0])


def test_onedim_plus_aligned_moves_the_corrected_way() -> None:
    """A step moving right (y -0.36) corrected to "left": onedim+original leaves it moving right
    (-0.36 + 0.2 = -0.16); onedim+aligned makes it move left at the unit move, keeps a faster move
    the right way, and leaves the other dimensions as the policy had them."""
    original = np.array([0.3, -0.36, 0.1, 0.0, 0.0, 0.05, -1.0])
    left = ONEDIM_MOVES.index(("y", 1))
    assert Proposal("onedim+original").apply(original, index=left, grip=-1.0)[1] < 0  # still moving right
    action = Proposal("onedim+aligned").apply(original, index=left, grip=1.0)
    assert np.allclose(action, [0.3, 0.2, 0.1, 0.0, 0.0, 0.05, 1.0])
    forward = ONEDIM_MOVES.index(("x", 1))
    assert np.allclose(Proposal("onedim+aligned", 0.2).apply(original, index=forward, grip=-1.0), original)
    down = ONEDIM_MOVES.index(("z", -1))
    assert Proposal("onedim+aligned", 0.35).apply(original, index=down, grip=-1.0)[2] == pytest.approx(-0.35)
    turn = ONEDIM_MOVES.index(("yaw", -1))
    assert Proposal("onedim+aligned").apply(original, index=turn, grip=-1.0)[5] == pytest.approx(-0.2)
    for index in range(len(ONEDIM_MOVES)):  # whatever the original, the step moves the chosen way
        axis, sign = ONEDIM_MOVES[index]
        j = {"x": 0, "y": 1, "z": 2, "yaw": 5}[axis]
        for value in (-1.0, -0.5, 0.0, 0.5, 1.0):
            original = np.zeros(7)
            original[j] = value
            assert Proposal("onedim+aligned").apply(original, index=index, grip=1.0)[j] * sign >= 0.2


def test_onedim_replaces_the_action() -> None:
    action = Proposal("onedim", scale=0.3).apply(np.full(7, 0.5), index=6, grip=-1.0)
    assert np.allclose(action, [0, 0, -0.3, 0, 0, 0, -1.0])


def test_gripper_keep_follows_the_policy() -> None:
    assert gripper_value("keep", np.array([0, 0, 0, 0, 0, 0, 0.4])) == 1.0
    assert gripper_value("keep", np.array([0, 0, 0, 0, 0, 0, -0.2])) == -1.0
    assert gripper_value("open", np.ones(7)) == -1.0 and gripper_value("close", -np.ones(7)) == 1.0


def test_bad_proposals_are_named() -> None:
    with pytest.raises(OlafError, match="unknown proposal method 'best'"):
        Proposal("best")
    with pytest.raises(OlafError, match="scale must be in"):
        Proposal(scale=0.0)
