"""Readers on labelled correction sets, each sentence read at a reset scene of its task.

    .venv/bin/python benchmarks/reader/read_sets.py SET.json [SET.json ...] --readers keyword embedded rules \
        [--failures] [--json OUT]

A set is a JSON list of ``{"text", "task", "motion", "gripper", "target", "style", "classes"}``
(benchmarks/reader/sets/). A motion is read as meant when the reader's motion is the label's (and,
for "toward", its object is the label's object as the scene names it); a gripper command when
the gripper value is the label's. Prints, per reader: motions, gripper commands (the sentences
that give one) and all gripper values, per style, per class and per task, and the seconds per
correction (model loading apart).
"""

from __future__ import annotations

import argparse
import collections
import json
import time
from pathlib import Path

from olaf.critic.sets import load_set, read_set, reset_scene


def make_reader(name: str):
    from olaf.critic.readers import make_reader as make

    return make(name)


def share(items: list[dict], key: str) -> str:
    if not items:
        return "-"
    right = sum(i[key] for i in items)
    return f"{right}/{len(items)} ({right / len(items):.0%})"


def report(name: str, scored: list[dict], seconds: float) -> list[str]:
    commands = [r for r in scored if r["gripper"] != "keep"]
    both = sum(r["motion_ok"] and r["gripper_ok"] for r in scored)
    return [f"| {name} | {share(scored, 'motion_ok')} | {share(commands, 'gripper_ok')} | "
            f"{share(scored, 'gripper_ok')} | {both}/{len(scored)} | {seconds:.3f} |"]


def breakdown(name: str, scored: list[dict], field: str) -> list[str]:
    groups: dict[str, list[dict]] = collections.defaultdict(list)
    for row in scored:
        values = row.get(field) or []
        for value in ([values] if isinstance(values, str) else values):
            groups[value].append(row)
    return [f"| {name} | {field} | {value} | {share(rows, 'motion_ok')} | "
            f"{share([r for r in rows if r['gripper'] != 'keep'], 'gripper_ok')} |"
            for value, rows in sorted(groups.items())]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("sets", nargs="+", type=Path)
    parser.add_argument("--readers", nargs="+", default=["keyword", "embedded"])
    parser.add_argument("--failures", action="store_true", help="print every sentence a reader got wrong")
    parser.add_argument("--json", type=Path, help="write every reading here")
    args = parser.parse_args()
    rows = [row for path in args.sets for row in load_set(path)]
    scenes = {task: reset_scene(task) for task in sorted({r["task"] for r in rows})}
    everything = {}
    head = ["| reader | motion | gripper command | gripper (all) | both | s / correction |",
            "|---|---|---|---|---|---|"]
    table, details = [], []
    for name in args.readers:
        reader = make_reader(name)
        start = time.perf_counter()
        reader.read("warm up", scenes[next(iter(scenes))])
        load = time.perf_counter() - start
        scored, seconds = read_set(reader, rows, scenes)
        everything[name] = scored
        table += report(f"{name} (load {load:.1f} s)", scored, seconds)
        for field in ("style", "classes", "task"):
            details += breakdown(name, scored, field)
        if args.failures:
            for r in scored:
                if not (r["motion_ok"] and r["gripper_ok"]):
                    print(f"[{name}] {r['text']!r} ({r['task']}): want {r['motion']}/{r['gripper']}"
                          f"{'/' + str(r.get('target')) if r['motion'] == 'toward' else ''}, read "
                          f"{r['read_motion']}/{r['read_gripper']}"
                          f"{'/' + str(r['read_target']) if r['read_motion'] == 'toward' else ''}")
    print(f"\n{len(rows)} corrections from {', '.join(str(p) for p in args.sets)}\n")
    print("\n".join(head + table))
    print("\n| reader | by | group | motion | gripper command |\n|---|---|---|---|---|")
    print("\n".join(details))
    if args.json:
        args.json.write_text(json.dumps(everything, indent=1))


if __name__ == "__main__":
    main()
