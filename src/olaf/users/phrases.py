"""What a simulated user says: many phrasings per situation, long (directional, in the robot's
frame) and short (high-level, object-centric), as the paper's two kinds of feedback.

Fields: ``{dir}`` a direction in the robot's frame ("to your left"), ``{rot}`` a turn
("counterclockwise"), ``{purpose}`` what the stage is for ("get above the can"), ``{obj}`` what
the gripper should head for ("can"), ``{item}`` the object being manipulated.
"""

from __future__ import annotations

# The robot's frame: x forward (away from its base), y to its left, z up.
DIRECTIONS = {
    ("x", 1): "forward",
    ("x", -1): "backward",
    ("y", 1): "to your left",
    ("y", -1): "to your right",
    ("z", 1): "up",
    ("z", -1): "down",
}
ROTATIONS = {1: "counterclockwise", -1: "clockwise"}

LONG = {
    "motion": [
        "Move {dir} to {purpose}.",
        "You should move {dir} to {purpose}.",
        "Go a bit {dir} so you can {purpose}.",
        "Stop, move {dir} to {purpose}.",
        "Try moving {dir}; you need to {purpose}.",
        "Shift {dir} to {purpose}.",
        "Head {dir}, you have to {purpose}.",
        "No, go {dir} to {purpose}.",
        "Move your gripper {dir} to {purpose}.",
        "You need to go {dir} to {purpose}.",
        "Wrong way, move {dir} to {purpose}.",
        "Please move {dir} so that you {purpose}.",
    ],
    "stalling": [
        "Don't stop there, move {dir} to {purpose}.",
        "Keep going {dir} to {purpose}.",
        "You're stuck; move {dir} to {purpose}.",
        "Move {dir}, you still have to {purpose}.",
        "Come on, go {dir} to {purpose}.",
        "Don't wait, move {dir} and {purpose}.",
        "You stopped too early, go {dir} to {purpose}.",
        "Continue {dir} to {purpose}.",
        "Keep moving {dir}; you need to {purpose}.",
        "Get moving {dir} to {purpose}.",
    ],
    "rotation": [
        "Rotate your gripper {rot} to line up with the {obj}.",
        "Turn the gripper {rot} so it matches the {obj}.",
        "You need to rotate {rot} to align with the {obj}.",
        "Twist {rot} a bit to face the {obj} properly.",
        "Rotate {rot}; you are not aligned with the {obj}.",
        "Turn {rot} before you {purpose}.",
        "Your angle is off, rotate {rot} to match the {obj}.",
        "Spin the gripper {rot} to line it up with the {obj}.",
        "Rotate {rot} so the fingers fit the {obj}.",
        "Turn {rot} to get aligned with the {obj}.",
    ],
    "early_close": [
        "You should not close the gripper now, move {dir} to {purpose} first.",
        "Don't close the gripper yet; go {dir} to {purpose}.",
        "Open the gripper, you are not at the {obj} yet; move {dir}.",
        "Too early to grab; move {dir} to {purpose} first.",
        "Keep the gripper open and move {dir} to {purpose}.",
        "Wait with the gripper, first move {dir} to {purpose}.",
        "Don't grab yet, you need to go {dir} to {purpose}.",
        "Open up again and move {dir} to {purpose}.",
        "You closed too soon; open it and go {dir} to {purpose}.",
        "Hold off on closing, move {dir} to {purpose}.",
    ],
    "opened_while_carrying": [
        "Keep the gripper closed, you are holding the {item}.",
        "Don't open the gripper, you still need to {purpose}.",
        "Close the gripper again, you are carrying the {item}.",
        "Do not let go of the {item} yet; keep the gripper closed.",
        "Keep holding the {item}, you have to {purpose}.",
        "Don't release the {item} here, keep it gripped.",
        "Stop opening the gripper, the {item} will fall.",
        "Hold on to the {item} until you {purpose}.",
        "Keep your fingers closed on the {item}.",
        "No, don't drop the {item}; keep the gripper closed.",
    ],
    "dropped_object": [
        "You dropped the {item}; open the gripper and move {dir} to pick it up again.",
        "The {item} fell, go {dir} and grab it again.",
        "You lost the {item}. Open up and move {dir} to get it.",
        "Pick the {item} up again, it is {dir} from you.",
        "The {item} slipped out; move {dir} to {purpose}.",
        "You let go of the {item}; go {dir} and grab it.",
        "Go back {dir} to the {item} and pick it up.",
        "You need to pick up the {item} again, move {dir}.",
        "Oops, the {item} dropped; move {dir} and grasp it again.",
        "Open the gripper and go {dir} to get the {item} back.",
    ],
}

SHORT = {
    "motion": [
        "Move closer to the {obj}.",
        "Go toward the {obj}.",
        "Get closer to the {obj}.",
        "Head for the {obj}.",
        "Aim for the {obj}.",
        "You're missing the {obj}.",
        "Go to the {obj}.",
        "Approach the {obj}.",
        "Toward the {obj}, please.",
        "That is not where the {obj} is; go to it.",
        "Focus on the {obj}.",
    ],
    "rotation": [
        "Turn to match the {obj}.",
        "Line up with the {obj}.",
        "Align with the {obj}.",
        "Your angle doesn't match the {obj}.",
        "Rotate to fit the {obj}.",
        "Match the {obj}'s angle.",
        "You're not aligned with the {obj}.",
        "Get the angle right for the {obj}.",
        "Face the {obj} properly.",
        "Fix your angle to the {obj}.",
    ],
    "early_close": [
        "Not yet, open the gripper.",
        "Don't grab yet.",
        "Too early to close.",
        "Keep the gripper open.",
        "Wait, don't close.",
        "Open up, you're not at the {obj}.",
        "Don't grab the air.",
        "Hold off on closing.",
        "You're not at the {obj} yet.",
        "Open your hand.",
    ],
    "opened_while_carrying": [
        "Don't let go of the {item}.",
        "Keep holding the {item}.",
        "Don't drop the {item}.",
        "Hold on to the {item}.",
        "Keep it gripped.",
        "Don't release it yet.",
        "Keep the gripper closed.",
        "Hang on to the {item}.",
        "Not here, keep the {item}.",
        "Don't open up.",
    ],
    "dropped_object": [
        "Pick the {item} back up.",
        "You dropped the {item}.",
        "Get the {item} again.",
        "Grab the {item} again.",
        "The {item} fell, pick it up.",
        "Go back for the {item}.",
        "You lost the {item}.",
        "Retrieve the {item}.",
        "Pick it up again.",
        "Don't leave the {item} there.",
    ],
}
SHORT["stalling"] = SHORT["motion"]

VAGUE = [
    "That's not right.",
    "No, not like that.",
    "Try again.",
    "Careful.",
    "Hmm, something's off.",
    "Stop, that's wrong.",
    "Not quite.",
    "Fix that.",
    "That won't work.",
    "No no no.",
]

# Which phrase family a mistake is corrected with.
FAMILY = {
    "moving_away": "motion",
    "lateral_drift": "motion",
    "stalling": "stalling",
    "yaw_misalignment": "rotation",
    "early_close": "early_close",
    "opened_while_carrying": "opened_while_carrying",
    "dropped_object": "dropped_object",
}
