"""The correction parser, class by class: each sentence here was written for this test (none is in
the development or held-out sets, the corpus or the phrase book; test_reader_sets checks that)."""

from __future__ import annotations

import pytest

from olaf.critic.intent import Intent
from olaf.critic.parse import correct, normalise, parse
from olaf.critic.scene import parse_state_text, scene_from_state

STATE = ("Robot Position: [2 -25 89]\nRobot Angles: [0 0 10]\nCan Position: [3 -15 84]\n"
         "Target Position: [16 36 80]\nGripper Opening: [71]")
SCENE = scene_from_state(parse_state_text(STATE), {"other bin": "target", "bin": "target"}, stage="approach",
                         stage_target="can")

CASES = {
    "explicit": [
        ("Move a little to your left.", Intent("keep", "left")),
        ("up", Intent("keep", "up")),
        ("clockwise a touch", Intent("keep", "rotate_cw")),
    ],
    "negation and contrast": [
        ("Not left, go right.", Intent("keep", "right")),
        ("go forward not backward", Intent("keep", "forward")),
        ("Not clockwise, the other way.", Intent("keep", "rotate_ccw")),
        ("Don't open the gripper yet.", Intent("close", "none")),
        ("don't let it go", Intent("close", "none")),
        ("Stop squeezing it.", Intent("open", "none")),
        ("You went up when I wanted you to go down.", Intent("keep", "down")),
    ],
    "relative": [
        ("You're too far to the right.", Intent("keep", "left")),
        ("way too high", Intent("keep", "down")),
        ("You've overshot to the left.", Intent("keep", "right")),
        ("The gripper is a bit right of the can.", Intent("keep", "left")),
        ("The can is off to your left.", Intent("keep", "left")),
        ("you're dragging along the table", Intent("keep", "up")),
    ],
    "self-correction": [
        ("Go left, no wait, right.", Intent("keep", "right")),
        ("up, sorry, I mean down", Intent("keep", "down")),
        ("forward, actually back", Intent("keep", "backward")),
    ],
    "verbs": [
        ("Lift it.", Intent("keep", "up")),
        ("Retreat a bit.", Intent("keep", "backward")),
        ("Clamp onto it.", Intent("close", "none")),
        ("Let go of it already.", Intent("open", "none")),
        ("Twist your wrist a bit.", Intent("keep", "rotate")),
        ("back up slightly", Intent("keep", "backward")),
    ],
    "goal object": [
        ("Reach for the can.", Intent("keep", "toward", "can")),
        ("Head over to the other bin.", Intent("keep", "toward", "target")),
        ("Move left toward the can.", Intent("keep", "left")),  # a direction wins over the object
        ("Grab the can.", Intent("close", "none")),  # a gripper verb's object is not a goal
        ("Let go of the can.", Intent("open", "none")),
    ],
    "stay": [
        ("Stay right there.", Intent("keep", "none")),
        ("hold still for me", Intent("keep", "none")),
        ("Don't move, you're right above it.", Intent("keep", "none")),
    ],
    "typos": [
        ("lfet a bit", Intent("keep", "left")),
        ("go rigth", Intent("keep", "right")),
        ("relaese it", Intent("open", "none")),
        ("lowr the arm", Intent("keep", "down")),
        ("grabit", Intent("close", "none")),
    ],
    "speech": [
        ("um go go left a bit", Intent("keep", "left")),
        ("uh you know like move up up", Intent("keep", "up")),
        ("okay so now um let go", Intent("open", "none")),
        ("turn clock wise", Intent("keep", "rotate_cw")),
    ],
    "combined": [
        ("Raise it and keep holding on.", Intent("close", "up")),
        ("go down and close", Intent("close", "down")),
    ],
}


@pytest.mark.parametrize("text,intent", [case for cases in CASES.values() for case in cases],
                         ids=[f"{name}: {text}" for name, cases in CASES.items() for text, _ in cases])
def test_reads_each_class_by_construction(text: str, intent: Intent) -> None:
    assert parse(text, SCENE)[0] == intent


def test_known_words_are_never_corrected_and_typos_keep_their_first_letter() -> None:
    for word in ("letting", "slipped", "bottle", "basket", "crossing", "height", "match", "nowhere"):
        assert correct(word) == word
    assert correct("lfet") == "left" and correct("shft") == "shift" and correct("clsoe") == "close"
    assert correct("xlft") == "xlft"  # nothing near enough with its first letter


def test_fillers_and_repetitions_go_shorthands_expand() -> None:
    assert normalise("um go go left uh") == ["go", "left"]
    assert normalise("ccw n grab") == ["counterclockwise", "and", "grab"]


def test_right_as_an_intensifier_is_not_a_direction() -> None:
    assert parse("You're right over the can, close now.", SCENE)[0] == Intent("close", "none")
    assert parse("That looks right.", SCENE)[0].motion == "none"


def test_the_parser_says_when_it_found_nothing() -> None:
    intent, detail = parse("hmm interesting", SCENE)
    assert intent == Intent() and detail["found"] is False
    assert parse("left", SCENE)[1]["found"] is True
