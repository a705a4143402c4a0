"""A training corpus for the embedded critic's intent reader: corrections and their intents.

Written apart from the simulated user's phrase book (:mod:`olaf.users.phrases`): its own verbs
("nudge", "slide", "pivot"; never the phrase book's "move", "go", "shift", "head"), its own
urging, gripper and object clauses, purpose clauses built from verbs that are not our tasks'
stage goals, and object nouns from outside our tasks (no can, bin, nut, peg, ring, needle, pod,
lid...): the task's own names reach the critic only through the scene. Only the direction words
("to your left", "clockwise") are shared, because they are what a correction means. The
separation is a test (``tests/critic/test_corpus.py``): over a large sample, no corpus sentence
equals a phrase-book sentence up to the noun, matches a phrase-book template, or has a clause
that opens with a phrase-book opener. Negations ("you're too far left" means go right) and
distractor clauses that mention a place or direction the user does not ask for ("slide left so
you end up above the cup" is *left*) are part of the grammar. The everyday gripper verbs ("open",
"close", "release", "let go", "grab", "hold"...) each appear in commands for both gripper states
(plain for one, negated for the other; ``tests/critic/test_corpus.py`` checks the balance), so
that no verb alone decides the gripper head's answer; gripper commands may carry a reason ("grab
it, you're right at the cup"). Deterministic for a given seed.
"""

from __future__ import annotations

import random

DIRECTION_WORDS = {
    "forward": ["forward", "forwards", "ahead", "away from your base", "further out", "farther from you",
                "toward the far side", "out a bit", "outward"],
    "backward": ["backward", "backwards", "back", "back toward your base", "closer to your base",
                 "toward yourself", "in toward you", "toward the near side", "inward"],
    "left": ["left", "to the left", "to your left", "leftward", "toward your left side", "over to the left",
             "a bit left", "to the left side", "your left"],
    "right": ["right", "to the right", "to your right", "rightward", "toward your right side",
              "over to the right", "a bit right", "to the right side", "your right"],
    "up": ["up", "upward", "upwards", "higher", "up a bit", "a little higher", "toward the ceiling", "skyward"],
    "down": ["down", "downward", "downwards", "lower", "down a bit", "a little lower", "toward the table",
             "toward the floor"],
}
TURN_WORDS = {
    "rotate_cw": ["clockwise", "a bit clockwise", "clockwise a little", "like a clock's hands"],
    "rotate_ccw": ["counterclockwise", "anticlockwise", "counter-clockwise", "the other way, counterclockwise",
                   "against the clock"],
}
# "you're too far left" asks for the opposite direction
TOO_FAR = {
    "forward": ["too far forward", "too far out", "too far from your base", "overreaching"],
    "backward": ["too far back", "too close to your base", "too near yourself"],
    "left": ["too far left", "too far to the left", "too much to your left", "off to the left"],
    "right": ["too far right", "too far to the right", "too much to your right", "off to the right"],
    "up": ["too high", "way too high", "too far up", "floating too high"],
    "down": ["too low", "too far down", "scraping the table", "dragging along the floor"],
}
OPPOSITE = {"forward": "backward", "backward": "forward", "left": "right", "right": "left", "up": "down",
            "down": "up"}
MOVE_VERBS = ["nudge", "slide", "scoot", "drift", "steer", "ease", "inch", "bring the hand", "take the hand",
              "swing", "sweep", "travel", "glide", "creep", "bring the claw", "reposition yourself", "lean",
              "edge", "budge", "pull the arm", "push the arm", "veer", "carry the hand", "guide the claw",
              "scooch", "float", "wander", "slip", "bear"]
TURN_VERBS = ["pivot", "swivel", "roll the wrist", "crank the wrist", "twirl", "wind the wrist", "revolve",
              "screw the hand around", "rotate the wrist", "turn the hand", "roll the claw"]
HEDGES = ["", "", " a little", " a touch", " slightly", " some more", " a few centimeters", " just a hair",
          " a smidge", " a lot", " quite a bit", " an inch"]
OBJECTS = ["cup", "mug", "bottle", "box", "block", "cube", "ball", "apple", "banana", "bowl", "plate",
           "spoon", "marker", "drawer", "shelf", "basket", "tray", "jar", "hook", "knob", "button",
           "sponge", "tape", "screwdriver", "hammer", "tube", "bolt", "towel", "toy", "carrot", "kettle",
           "pan", "socket", "slot", "stand", "rack", "container", "brick", "lemon", "glass", "crate",
           "wrench", "pencil", "bucket", "switch", "pot", "stapler", "remote", "doll", "coaster"]
# Verbs of a purpose clause: what the move is for, not a command for the gripper ("slide down so you
# can pinch the cup" is *down*, gripper unchanged). None is one of our tasks' stage goals.
PURPOSE_VERBS = ["hover over", "pinch", "hoist", "ferry", "seat", "slot", "hook", "nestle", "poke", "fetch",
                 "snag", "scoop", "tuck", "wedge", "dunk", "drape", "mount", "dock", "straddle", "skewer",
                 "cap", "seal", "tap", "pry", "collect", "clutch", "hang", "stack", "tip over", "sit on"]
# Clauses after the instruction that name places or directions but are not what is asked for.
PURPOSES = ["", "", "", " so you end up over the {obj}", " until you're over the {obj}",
            " so the claw lines up with the {obj}", " before dipping down", " and then descend onto the {obj}",
            " for the {obj}", " so it lands in the {obj}", " until you're on top of the {obj}",
            " so it clears the rim", " before you set it down", " then let it fall in", " so it comes off the {obj}",
            " away from the floor", " because the {obj} is there", ", the {obj} is over there",
            " around the {obj}", " in order to {verb} the {obj}", " so you can {verb} the {obj}",
            "; you still must {verb} the {obj}", ", since you have to {verb} the {obj}",
            " first, then {verb} the {obj}", " for a chance to {verb} the {obj}", " if you want to {verb} the {obj}",
            " and {verb} the {obj}", " until the {obj} is below you", " so the {obj} ends up under the claw",
            " and not downward", " instead of sideways", " past the {obj}", " over the top of the {obj}",
            " along the {obj}", " without bumping the {obj}", " clear of the {obj}"]
# Urging clauses that go with a motion and say nothing about the gripper.
URGING = ["don't freeze", "you've frozen", "no dawdling", "quit idling", "why the pause", "you're idle",
          "stay in motion", "don't linger", "you halted", "you're hanging there", "no pausing", "resume",
          "you're waiting around", "don't sit there", "you gave up early", "why are you idle", "no stalling now",
          "you quit halfway", "it's not over yet", "that was a premature halt"]
PREFIXES = ["", "", "", "Nope, ", "Hey, ", "Whoa, ", "Hang on, ", "Hmm, ", "Please ", "Robot, ", "Alright, ",
            "Ugh, ", "Listen, ", "Okay so ", "Er, ", "Right, so ", "Look, "]
GRIP_OPEN = ["release the claw", "unclench", "let the fingers spread", "spread your fingers", "relax your grip",
             "let it loose", "ungrip", "part the fingers", "widen the claw", "the claw should be open",
             "leave the claw wide", "free it", "let the thing drop", "you clamped too soon, widen",
             "premature grip, loosen up", "stay open for now", "keep the fingers apart", "no clamping yet",
             "loosen the claw", "let it slide out", "the fingers must be apart", "un-pinch"]
GRIP_CLOSE = ["clamp down", "squeeze", "pinch it", "shut the claw", "seize it", "clench", "grip firmly",
              "tighten your grip", "the claw should stay shut", "no letting go", "maintain the grip",
              "retain it", "keep a firm grip", "stay clamped", "close the fingers on it", "keep the jaws shut",
              "hug it tight", "take hold", "the fingers must stay together", "clasp it", "lock the claw",
              "never loosen"]
TOWARD = ["make your way over to the {obj}", "the {obj} is where you want to be", "seek out the {obj}",
          "you are nowhere close to the {obj}", "your target is the {obj}", "wrong spot, find the {obj}",
          "bring yourself near the {obj}", "home in on the {obj}", "navigate over to the {obj}",
          "it's the {obj} you want", "you overshot the {obj}", "you passed the {obj}", "you're off from the {obj}",
          "the {obj} is that way", "travel over to the {obj}", "you need to be by the {obj}",
          "you should be next to the {obj}", "close the gap to the {obj}", "over by the {obj}, please",
          "stay on course for the {obj}", "the {obj} is your destination", "drift over to the {obj}",
          "you wandered off from the {obj}", "nearer the {obj}", "you belong at the {obj}",
          "reach out for the {obj}", "make for the {obj}", "you're far off the {obj}"]
ROTATE = ["your wrist is off relative to the {obj}", "the orientation is wrong for the {obj}",
          "square yourself with the {obj}", "you're skewed", "the claw is crooked", "wrong angle",
          "pivot until it suits the {obj}", "swivel to suit the {obj}", "orient the claw like the {obj}",
          "the heading is off", "you're tilted wrong for the {obj}", "fix the twist", "mirror the {obj}'s heading",
          "the claw and the {obj} disagree in angle", "your wrist needs to suit the {obj}"]
DROPPED = ["the {obj} is lying on the table", "the {obj} tumbled out", "you fumbled the {obj}",
           "the {obj} got away from you", "you no longer have the {obj}", "the {obj} is down there now",
           "recover the {obj}", "fetch the {obj} once more", "scoop up the {obj} again",
           "the {obj} escaped your claw", "where did the {obj} end up? it fell", "collect the {obj} a second time",
           "your claw is empty, the {obj} is on the floor", "the {obj} popped out"]
VAGUE = ["wrong", "nope", "bad", "that is no good", "not what I wanted", "do better", "what was that", "huh",
         "that's a mess", "you messed up", "not great", "redo it", "whoa whoa", "that was bad", "ugh, no",
         "terrible", "that is not it"]
# Negated gripper commands mean the opposite ("don't close" asks to keep it open).
NEGATIONS = ["don't", "do not", "never", "stop trying to", "no need to", "you shouldn't", "please don't",
             "don't you dare", "refrain from trying to", "quit trying to", "there's no reason to"]
OPEN_VERBS = ["loosen", "unclench", "relax", "widen", "spread", "free", "slacken", "unlock", "part"]
CLOSE_VERBS = ["clamp", "squeeze", "pinch", "clench", "grip", "seize", "shut", "close", "clasp"]
NEGATED_OBJECTS = ["", " it", " the {obj}", " now", " here", " the claw", " the fingers", " that",
                   " anything", " so soon", " at this point", " the jaws", " on the {obj}"]
# The everyday gripper verbs in both polarities, so that no verb's mere presence says which way the
# gripper goes: "open" and "release" are in the open commands and, negated, in the close ones, and
# "close" and "grab" the other way round. Their objects are the pronouns and hand nouns only.
PLAIN_OPEN_VERBS = ["open", "release", "drop", "let go of"]
PLAIN_CLOSE_VERBS = ["close", "grab", "grasp", "hold", "take hold of", "clamp down on"]
PLAIN_OBJECTS = [" it", " that", " it now", " your claw", " your gripper", " it just yet", " it at all"]
OPEN_ACTS = ["open the claw", "open the jaws", "open the fingers", "open your gripper", "open your claw",
             "open your fingers", "release the claw", "release your grip", "release it", "let go",
             "let it go", "let go of it", "let the {obj} go", "drop it", "let the {obj} fall", "let the {obj} drop",
             "unclench the gripper", "loosen the gripper", "widen the gripper", "part the jaws", "open wide",
             "set the {obj} free", "make the gripper open", "the gripper needs to open", "your hand must be empty",
             "you should release it", "time to let go of it", "leave the gripper open"]
CLOSE_ACTS = ["close the claw", "close the jaws", "close the fingers", "close your gripper", "close your hand",
              "shut the gripper", "shut your hand", "grab it", "grasp it", "grip it", "take hold of it",
              "clamp the {obj}", "squeeze the {obj}", "hold it", "hold the {obj}", "hang onto it",
              "hold onto it", "clench the gripper", "tighten the gripper", "make the gripper shut",
              "the gripper needs to close", "you should grab it", "time to grasp it", "shut the hand",
              "leave the gripper shut", "close it back", "close it again", "shut the claw again"]
KEEP_HANDS = ["claw", "jaws", "hand", "fingers"]
KEEP_TEMPLATES = ["keep the {hand} {state}", "keep your {hand} {state}", "stay {state}", "leave the {hand} {state}"]
OPEN_STATES = ["open", "wide open", "apart", "spread", "empty"]
CLOSE_STATES = ["shut", "closed", "clamped", "tight", "locked"]
# Why the gripper should be so: said after the command ("grab it, you're right at the cup").
OPEN_REASONS = ["nothing is in the claw", "you're empty-handed", "you aren't at the {obj} yet",
                "you're not above the {obj} yet", "it's where it belongs", "you're over the {obj} now",
                "it has to come out", "there's nothing to {verb}", "the {obj} is in position",
                "you'd only catch air", "that's the drop spot"]
CLOSE_REASONS = ["you're holding the {obj}", "you have the {obj}", "the {obj} is in your claw",
                 "it's still in your grip", "it will slip out", "it's about to fall", "you've got it",
                 "you still have to {verb} the {obj}", "you're not done with the {obj}", "you're carrying it",
                 "you're right at the {obj}", "it's between your fingers", "it'll tumble"]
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


def _gripper_clause(rng: random.Random, gripper: str) -> str:
    """A command for the gripper state ``gripper``: negated for the other state, an everyday verb,
    a state to keep, or one of the descriptive wordings."""
    kind = rng.random()
    if kind < 0.2:  # a negated command for the other gripper state
        verbs = CLOSE_VERBS if gripper == "open" else OPEN_VERBS
        what = rng.choice(NEGATED_OBJECTS).format(obj=rng.choice(OBJECTS))
        return f"{rng.choice(NEGATIONS)} {rng.choice(verbs)}{what}"
    if kind < 0.4:  # the same with an everyday verb
        verbs = PLAIN_CLOSE_VERBS if gripper == "open" else PLAIN_OPEN_VERBS
        return f"{rng.choice(NEGATIONS)} {rng.choice(verbs)}{rng.choice(PLAIN_OBJECTS)}"
    if kind < 0.65:
        return rng.choice(OPEN_ACTS if gripper == "open" else CLOSE_ACTS).format(obj=rng.choice(OBJECTS))
    if kind < 0.8:
        states = OPEN_STATES if gripper == "open" else CLOSE_STATES
        return rng.choice(KEEP_TEMPLATES).format(hand=rng.choice(KEEP_HANDS), state=rng.choice(states))
    return rng.choice(GRIP_OPEN if gripper == "open" else GRIP_CLOSE)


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
        clause = _gripper_clause(rng, gripper)
        if kind >= 0.76 and rng.random() < 0.5:  # gripper and a motion together
            motion = rng.choice(list(DIRECTION_WORDS))
            clauses.append(_motion_clause(rng, motion))
        clauses.insert(0 if rng.random() < 0.6 else len(clauses), clause)
        if rng.random() < 0.25:  # a reason after the gripper command
            reasons = OPEN_REASONS if gripper == "open" else CLOSE_REASONS
            reason = rng.choice(reasons).format(obj=rng.choice(OBJECTS), verb=rng.choice(PURPOSE_VERBS))
            clauses.insert(clauses.index(clause) + 1, reason)
    text = clauses[0]
    for clause in clauses[1:]:
        text += rng.choice(JOINS) + clause
    text = rng.choice(PREFIXES) + text
    text = text[0].upper() + text[1:] + rng.choice([".", ".", "!", ""])
    return text, {"gripper": gripper, "motion": motion, "target": target}


def generate(n: int, seed: int = 0) -> list[tuple[str, dict]]:
    rng = random.Random(seed)
    return [sample(rng) for _ in range(n)]


def recognizer():
    """A compiled pattern that matches (lower-cased) every sentence :func:`sample` can produce, with
    any one- or two-word noun where it puts an object: what "producible by the corpus grammar" means
    in the held-out set's test. Kept beside the grammar it mirrors; a test checks that it accepts
    every generated sentence."""
    import re

    def alt(options, fill: bool = False) -> str:
        parts = []
        for option in sorted(set(options), key=len, reverse=True):
            text = re.escape(option.lower())
            if fill:
                text = text.replace(re.escape("{obj}"), NOUN).replace(re.escape("{verb}"), verb)
            parts.append(text)
        return "(?:" + "|".join(parts) + ")"

    NOUN = r"[\w'-]+(?: [\w'-]+)?"
    verb = alt(PURPOSE_VERBS)
    hedge = alt(HEDGES)
    purpose = alt(PURPOSES, fill=True)
    directions = alt([w for words in DIRECTION_WORDS.values() for w in words])
    turn = f"{alt(TURN_VERBS)} {alt([w for words in TURN_WORDS.values() for w in words])}"
    too_far = f"you're {alt([w for words in TOO_FAR.values() for w in words])}"
    moves = alt(MOVE_VERBS)
    motion = f"(?:{turn}|{too_far}|{moves}{hedge} {directions}{purpose}|{moves} {directions}{hedge}{purpose})"
    keep = "(?:" + "|".join(re.escape(template).replace(re.escape("{hand}"), alt(KEEP_HANDS))
                            .replace(re.escape("{state}"), alt(OPEN_STATES + CLOSE_STATES))
                            for template in KEEP_TEMPLATES) + ")"
    grip = (f"(?:{alt(GRIP_OPEN)}|{alt(GRIP_CLOSE)}|{alt(NEGATIONS)} {alt(OPEN_VERBS + CLOSE_VERBS)}"
            f"{alt(NEGATED_OBJECTS, fill=True)}|{alt(NEGATIONS)} {alt(PLAIN_OPEN_VERBS + PLAIN_CLOSE_VERBS)}"
            f"{alt(PLAIN_OBJECTS)}|{alt(OPEN_ACTS + CLOSE_ACTS, fill=True)}|{keep})")
    clause = (f"(?:{motion}|{alt(URGING)}|{alt(TOWARD, fill=True)}|{alt(ROTATE, fill=True)}|"
              f"{alt(DROPPED, fill=True)}|{alt(VAGUE)}|{grip}|{alt(OPEN_REASONS + CLOSE_REASONS, fill=True)})")
    sentence = f"{alt(PREFIXES)}{clause}(?:{alt(JOINS)}{clause}){{0,3}}[.!]?"
    return re.compile(sentence)


def producible(text: str, pattern=None) -> bool:
    """Whether the corpus grammar can produce ``text`` (any noun in its object slots)."""
    return bool((pattern or recognizer()).fullmatch(text.strip().lower()))
