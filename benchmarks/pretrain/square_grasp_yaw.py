"""How much grasp-yaw error Square's grasp tolerates: Square's teacher driven from reset with its
yaw target off by a fixed offset (and no yaw gate), success over seeds, per offset.

    .venv/bin/python benchmarks/pretrain/square_grasp_yaw.py [--seeds 8] [--offsets 0 0.15 0.25 0.35 0.5]

The measurement behind ``SquareTeacher.turn_ok`` (how turned a gripper may be and still go down
onto the handle and close).
"""

from __future__ import annotations

import argparse

from olaf.collect import run_expert_episode
from olaf.envs import make_env
from olaf.envs.square import SquareTeacher


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=8)
    parser.add_argument("--offsets", type=float, nargs="+", default=[0.0, 0.15, 0.25, 0.35, 0.5])
    args = parser.parse_args()
    env = make_env("square")
    print("| grasp yaw offset (rad) | success |\n|---|---|")
    for offset in args.offsets:
        class Offset(SquareTeacher):
            turn_ok = 10.0  # no gate: go down and close whatever the yaw

            def grasp_yaw(self, env, offset=offset):
                return super().grasp_yaw(env) + offset

        wins = sum(run_expert_episode(env, Offset(env), seed=s).attrs["success"] for s in range(args.seeds))
        print(f"| {offset:.2f} | {wins}/{args.seeds} |", flush=True)
    env.close()


if __name__ == "__main__":
    main()
