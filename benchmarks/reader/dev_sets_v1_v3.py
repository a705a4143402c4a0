"""Readers on the 2026-12-17 development sets (tests/critic/heldout_v1..v3.json: ``[text, gripper,
motion]``), each sentence read at an empty scene (no object names: a "toward" can only come from
the model's heads there).

    .venv/bin/python benchmarks/reader/dev_sets_v1_v3.py [--readers rules embedded heads keyword]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from olaf.critic.readers import make_reader
from olaf.critic.scene import Scene

SETS = Path(__file__).resolve().parents[2] / "tests" / "critic"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--readers", nargs="+", default=["rules", "embedded"])
    args = parser.parse_args()
    scene = Scene(robot_pos=np.zeros(3), robot_yaw=0.0)
    print("| set | reader | motion | gripper | read by the heads |\n|---|---|---|---|---|")
    readers = {name: make_reader(name) for name in args.readers}
    for v in (1, 2, 3):
        rows = json.loads((SETS / f"heldout_v{v}.json").read_text())
        for name, reader in readers.items():
            motion = gripper = heads = 0
            for text, grip, move in rows:
                intent, detail = reader.read(text, scene)
                motion += intent.motion == move
                gripper += intent.gripper == grip
                heads += detail.get("source") == "heads"
            print(f"| v{v} ({len(rows)}) | {name} | {motion} | {gripper} | {heads} |")


if __name__ == "__main__":
    main()
