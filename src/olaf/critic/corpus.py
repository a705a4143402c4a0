"""A training corpus for the embedded critic's intent reader: corrections and their intents.

Its own verbs, direction words, hedges, clause orders, negations ("you're too far left" means go
right) and distractor clauses that mention a direction the user does not ask for ("move left so
you end up above the can" is *left*). It is NOT independent of the simulated user's phrase book
(``olaf.users.phrases``): its noun list includes our tasks' objects (can, bin, lid, peg, ring,
handle, pod, holder, needle, nut), its stage verbs overlap the phrasebook's, and some of its
templates produce phrasebook sentences word for word (issue 19 measures and removes the
overlap). Deterministic for a given seed.
"""

from __future__ import annotations

import random

DIRECTION_WORDS = {
    "forward": ["forward", "forwards", "ahead", "away from your base", "further out", "farther from you",
                "toward the far side", "out a bit"],
    "backward": ["backward", "backwards", "back", "back toward your base", "closer to your base",
                 "toward yourself", "in toward you", "toward the near side"],
    "left": ["left", "to the left", "to your left", "leftward", "toward your left side", "over to the left",
             "a bit left", "to the left side"],
    "right": ["right", "to the right", "to your right", "rightward", "toward your right side",
              "over to the right", "a bit right", "to the right side"],
    "up": ["up", "upward", "upwards", "higher", "up a bit", "a little higher", "toward the ceiling"],
    "down": ["down", "downward", "downwards", "lower", "down a bit", "a little lower", "toward the table"],
}
TURN_WORDS = {
    "rotate_cw": ["clockwise", "a bit clockwise", "clockwise a little"],
    "rotate_ccw": ["counterclockwise", "anticlockwise", "counter-clockwise", "the other way, counterclockwise"],
}
# "you're too far left" asks for the opposite direction
TOO_FAR = {
    "forward": ["too far forward", "too far out", "too far from your base"],
    "backward": ["too far back", "too close to your base"],
    "left": ["too far left", "too far to the left", "too much to your left"],
    "right": ["too far right", "too far to the right", "too much to your right"],
    "up": ["too high", "way too high", "too far up"],
    "down": ["too low", "too far down", "scraping the table"],
}
OPPOSITE = {"forward": "backward", "backward": "forward", "left": "right", "right": "left", "up": "down",
            "down": "up"}
MOVE_VERBS = ["move", "go", "shift", "slide", "nudge", "bring the gripper", "take it", "head", "steer",
              "drift", "come", "scoot", "reposition", "adjust", "step", "travel", "carry it", "pull",
              "push", "guide the hand", "move the arm", "move your hand", "get"]
TURN_VERBS = ["rotate", "turn", "twist", "spin", "rotate the wrist", "turn your hand", "roll the wrist around"]
HEDGES = ["", "", " a little", " a bit", " slightly", " some more", " a few centimeters", " just a touch",
          " more", " a lot"]
OBJECTS = ["cup", "mug", "bottle", "box", "block", "cube", "ball", "apple", "banana", "bowl", "plate",
           "spoon", "marker", "drawer", "shelf", "basket", "tray", "bin", "can", "jar", "lid", "peg", "ring",
           "hook", "handle", "knob", "button", "sponge", "tape", "screwdriver", "hammer", "tube", "pod",
           "holder", "needle", "nut", "bolt", "towel", "toy", "carrot", "kettle", "pan", "socket", "hole",
           "target", "goal", "slot", "stand", "rack", "container"]
# Clauses after the instruction that name places or directions but are not what is asked for.
PURPOSES = ["", "", "", " to reach the {obj}", " so you are above the {obj}", " to get over the {obj}",
            " so the fingers line up with the {obj}", " before going down", " and then come down on the {obj}",
            " to be over the {obj}", " so it lands on the {obj}", " until you are on top of the {obj}",
            " so you can go down onto the {obj}", " toward the {obj}", " to line up with the {obj}",
            " and then lift it", " before you lower it", " to get it into the {obj}", " then drop it in",
            " so it clears the edge", ", the {obj} is there", " to get around the {obj}",
            " before lifting up", " and not down", " to {verb} the {obj}", " to {verb} the {obj}",
            " so you can {verb} the {obj}", " and {verb} the {obj}", "; you have to {verb} the {obj}",
            ", you still need to {verb} the {obj}", " first, then {verb} the {obj}", " to get it off the table",
            " to raise it off the table", " so it comes off the {obj}", " to set it on the table",
            " away from the table", " to take it out of the {obj}", " to get it up from the {obj}"]
# Verbs of the task that purpose clauses mention: they name what the move is for, not a command
# for the gripper ("move down to grab the can" is *down*, gripper unchanged).
PURPOSE_VERBS = ["grab", "grasp", "close", "open", "pick up", "lift", "push", "put down", "place", "insert",
                 "press", "reach", "hang up", "slide", "drop off", "line up with", "get above", "get under",
                 "get behind", "get in front of", "clear", "hold", "release", "catch", "thread", "stack",
                 "fit", "touch", "flip", "shut"]
# Urging clauses that go with a motion and say nothing about the gripper.
URGING = ["keep going", "keep moving", "don't stop", "you stopped", "don't wait", "you're stuck", "continue",
          "get moving", "you froze", "you're stalling", "don't hesitate", "you stopped too soon", "go on",
          "you paused", "stop hovering", "no waiting", "keep at it", "you're not moving", "why did you stop"]
PREFIXES = ["", "", "", "No, ", "Stop. ", "Hey, ", "Wait, ", "Oops, ", "Careful, ", "Okay, ", "Hmm, ",
            "Nope, ", "Please ", "Robot, ", "Alright, ", "Ugh, "]
GRIP_OPEN = ["open the gripper", "open up", "release it", "let go", "open your hand", "unclench",
             "spread your fingers", "drop it", "open the fingers", "don't close yet", "do not grab yet",
             "stop grabbing", "not yet, keep it open", "keep the gripper open", "don't grasp it yet",
             "you closed too early, open", "no need to grip yet", "keep your hand open", "don't squeeze yet"]
GRIP_CLOSE = ["close the gripper", "grab it", "grasp it", "hold on", "don't drop it", "keep it closed",
              "don't let go", "squeeze", "don't release", "keep holding it", "grip it tight", "close your hand",
              "pick it up", "clamp down", "keep your fingers shut", "do not open", "don't open up",
              "hang on to it", "take hold of it", "stop opening"]
TOWARD = ["go to the {obj}", "reach for the {obj}", "you need to get to the {obj}", "closer to the {obj}",
          "you're missing the {obj}", "head to the {obj}", "find the {obj}", "the {obj} is over there",
          "aim at the {obj}", "get the {obj}", "target the {obj}", "go after the {obj}",
          "that's not where the {obj} is", "bring it to the {obj}", "over to the {obj}", "go near the {obj}",
          "it belongs at the {obj}", "toward the {obj}", "move to the {obj}", "put it by the {obj}",
          "move closer to the {obj}", "get closer to the {obj}", "go near the {obj}", "approach the {obj}",
          "come to the {obj}", "nearer to the {obj}", "close in on the {obj}", "you are far from the {obj}"]
ROTATE = ["rotate to match the {obj}", "fix the angle", "turn to align with the {obj}", "your angle is wrong",
          "match the orientation of the {obj}", "twist to fit the {obj}", "square up with the {obj}",
          "get the rotation right", "you're crooked", "align your fingers with the {obj}"]
DROPPED = ["you dropped the {obj}", "the {obj} fell", "you lost the {obj}", "the {obj} slipped",
           "pick the {obj} up again", "grab the {obj} again", "get the {obj} back", "the {obj} is on the table now",
           "go back for the {obj}", "retrieve the {obj}", "pick it up again", "you let the {obj} fall"]
VAGUE = ["that's wrong", "try again", "not like that", "no", "careful", "you're doing it wrong", "hmm, no",
         "that's not good", "not quite", "do it better", "what are you doing", "come on"]
# Negated gripper commands mean the opposite ("don't close" asks to keep it open).
NEGATIONS = ["don't", "do not", "never", "stop trying to", "no need to", "wait, don't", "not yet, don't",
             "you shouldn't", "please don't", "don't you dare", "hold off, don't"]
OPEN_VERBS = ["open", "open up", "release", "let go of", "drop", "loosen", "unclench", "let it go", "relax the grip"]
CLOSE_VERBS = ["close", "close up", "grab", "grasp", "grip", "squeeze", "clamp", "take", "pinch", "shut"]
NEGATED_OBJECTS = ["", " it", " the {obj}", " yet", " now", " here", " the air", " the gripper", " the fingers",
                   " that", " it yet", " anything yet", " too soon"]
JOINS = [", ", "; ", " and ", ", then ", ". ", " - ", ", and "]


def _motion_clause(rng: random.Random, motion: str) -> str:
    if motion in TURN_WORDS:
        return f"{rng.choice(TURN_VERBS)} {rng.choice(TURN_WORDS[motion])}"
    if rng.random() < 0.15:  # "you're too far left" -> right
        source = OPPOSITE[motion]
        return f"you're {rng.choice(TOO_FAR[source])}"
    verb, hedge = rng.choice(MOVE_VERBS), rng.choice(HEDGES)
    purpose = rng.choice(PURPOSES).format(obj=rng.choice(OBJECTS), verb=rng.choice(PURPOSE_VERBS))
    words = rng.choice(DIRECTION_WORDS[motion])
    if rng.random() < 0.5:
        return f"{verb}{hedge} {words}{purpose}"
    return f"{verb} {words}{hedge}{purpose}"


def sample(rng: random.Random) -> tuple[str, dict]:
    """One correction and its intent ``{"gripper", "motion", "target"}``."""
    obj = rng.choice(OBJECTS)
    kind = rng.random()
    gripper, motion, target, clauses = "keep", "none", None, []
    if kind < 0.42:
        motion = rng.choice(list(DIRECTION_WORDS) + list(TURN_WORDS))
        clauses.append(_motion_clause(rng, motion))
        if rng.random() < 0.25:
            clauses.insert(0 if rng.random() < 0.7 else 1, rng.choice(URGING))
    elif kind < 0.56:
        motion, target = "toward", obj
        clauses.append(rng.choice(TOWARD).format(obj=obj))
    elif kind < 0.63:
        motion, target = "rotate", obj
        clauses.append(rng.choice(ROTATE).format(obj=obj))
    elif kind < 0.70:
        gripper, motion, target = "open", "toward", obj
        clauses.append(rng.choice(DROPPED).format(obj=obj))
    elif kind < 0.76:
        clauses.append(rng.choice(VAGUE))
    if 0.76 <= kind or (kind < 0.63 and rng.random() < 0.3):
        gripper = rng.choice(["open", "close"])
        if rng.random() < 0.4:  # a negated command for the other gripper state
            verbs = CLOSE_VERBS if gripper == "open" else OPEN_VERBS
            what = rng.choice(NEGATED_OBJECTS).format(obj=rng.choice(OBJECTS))
            clause = f"{rng.choice(NEGATIONS)} {rng.choice(verbs)}{what}"
        else:
            clause = rng.choice(GRIP_OPEN if gripper == "open" else GRIP_CLOSE)
        if kind >= 0.76 and rng.random() < 0.5:  # gripper and a motion together
            motion = rng.choice(list(DIRECTION_WORDS))
            clauses.append(_motion_clause(rng, motion))
        clauses.insert(0 if rng.random() < 0.6 else len(clauses), clause)
    text = clauses[0]
    for clause in clauses[1:]:
        text += rng.choice(JOINS) + clause
    text = rng.choice(PREFIXES) + text
    text = text[0].upper() + text[1:] + rng.choice([".", ".", "!", ""])
    return text, {"gripper": gripper, "motion": motion, "target": target}


def generate(n: int, seed: int = 0) -> list[tuple[str, dict]]:
    rng = random.Random(seed)
    return [sample(rng) for _ in range(n)]
