"""Does the embedded reader misread because our tasks' object nouns are foreign to its corpus?

    .venv/bin/python benchmarks/reader/reader_nouns.py

Reads the hand-written held-out corrections (tests/critic/heldout_v2.json, heldout_v1.json) as they
are, and with every noun our tasks use for their objects (``olaf.users.separation.task_vocabulary``)
replaced by a corpus noun ("box") or a neutral one ("thing"); prints gripper / motion / both
accuracy per set and variant.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np

from olaf.critic.embedded import EmbeddedReader
from olaf.critic.scene import Scene
from olaf.users.separation import task_vocabulary

HELDOUT = Path(__file__).resolve().parents[2] / "tests" / "critic"


def main() -> None:
    nouns, _, _ = task_vocabulary()
    words = sorted({n.lower() for n in nouns}, key=len, reverse=True)
    pattern = re.compile(r"\b(?:" + "|".join(re.escape(w) for w in words) + r")s?\b", re.I)
    reader, scene = EmbeddedReader(), Scene(robot_pos=np.zeros(3), robot_yaw=0.0)
    variants = {"as written": lambda t: t, "task nouns -> 'box'": lambda t: pattern.sub("box", t),
                "task nouns -> 'thing'": lambda t: pattern.sub("thing", t)}
    print("| set | text | gripper | motion | both |\n|---|---|---|---|---|")
    for name in ("heldout_v2", "heldout_v1"):
        rows = json.loads((HELDOUT / f"{name}.json").read_text())
        for label, change in variants.items():
            read = [(reader.read(change(text), scene)[0], grip, motion) for text, grip, motion in rows]
            g = np.mean([i.gripper == grip for i, grip, _ in read])
            m = np.mean([i.motion == motion for i, _, motion in read])
            b = np.mean([i.gripper == grip and i.motion == motion for i, grip, motion in read])
            print(f"| {name} ({len(rows)}) | {label} | {g:.1%} | {m:.1%} | {b:.1%} |", flush=True)


if __name__ == "__main__":
    main()
