"""The ``olaf`` command: one subcommand per verb of the pipeline."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from olaf.errors import OlafError


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def _cmd_collect_demos(args: argparse.Namespace) -> int:
    from olaf.collect import CollectConfig, collect_demos

    config = CollectConfig(task=args.task, n=args.n, seed=args.seed, noise=args.noise,
                           jitter=args.jitter, cameras=args.cameras,
                           keep_failures=args.keep_failures)
    summary = collect_demos(config, args.out, overwrite=args.overwrite)
    print(summary.text())
    return 130 if summary.interrupted else 0


def _cmd_validate(args: argparse.Namespace) -> int:
    from olaf.data.validate import validate_dataset

    failed = 0
    for path in args.files:
        report = validate_dataset(path)
        if report.ok:
            print(report.summary())
        else:
            failed += 1
            print(f"{path}: INVALID", file=sys.stderr)
            for problem in report.problems:
                print(f"  - {problem}", file=sys.stderr)
    return 1 if failed else 0


def _cmd_tasks(args: argparse.Namespace) -> int:
    from olaf.envs import TASKS

    for name in TASKS.names():
        cls = TASKS.load(name)
        print(f"{name:10s} horizon {cls.default_horizon:4d}  stages: {', '.join(cls.stages)}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="olaf", description="Teach a robot by talking to it.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("collect-demos", help="record scripted-expert demonstrations")
    p.add_argument("--task", required=True, help="task name (see 'olaf tasks')")
    p.add_argument("--n", type=_positive_int, default=50, help="number of demos to keep (default 50)")
    p.add_argument("--out", required=True, help="output HDF5 file")
    p.add_argument("--seed", type=int, default=0, help="first episode seed (default 0)")
    p.add_argument("--noise", type=float, default=0.0, help="expert action noise std, 0-1 (default 0)")
    p.add_argument("--jitter", type=float, default=0.0, help="expert waypoint jitter std in metres")
    p.add_argument("--cameras", action="store_true", help="also record 84x84 agentview + wrist images")
    p.add_argument("--keep-failures", action="store_true", help="keep episodes where the expert failed")
    p.add_argument("--overwrite", action="store_true", help="replace an existing output file")
    p.set_defaults(func=_cmd_collect_demos)

    p = sub.add_parser("validate", help="check dataset files and name what is wrong")
    p.add_argument("files", nargs="+", help="HDF5 dataset files")
    p.set_defaults(func=_cmd_validate)

    p = sub.add_parser("tasks", help="list the tasks")
    p.set_defaults(func=_cmd_tasks)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except (OlafError, ValueError) as exc:
        print(f"olaf {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
