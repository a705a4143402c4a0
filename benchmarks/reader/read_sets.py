"""Readers on labelled correction sets, each sentence read at a reset scene of its task.

    .venv/bin/python benchmarks/reader/read_sets.py SET.json [SET.json ...] --readers keyword embedded rules \
        [--failures] [--json OUT]
    .venv/bin/python benchmarks/reader/read_sets.py SET.json --readings OUT   # the table again, no reading

A set is a JSON list of ``{"text", "task", "motion", "gripper", "target", "style", "classes"}``
(benchmarks/reader/sets/). A motion is read as meant when the reader's motion is the label's (and,
for "toward", its object is the label's object as the scene names it); a gripper command when
the gripper value is the label's. Prints, per reader: motions, gripper commands (the sentences
that give one) and all gripper values, with Wilson 95% intervals; each reader minus the first,
paired by sentence (bootstrap 95%); per style, per class and per task; and the seconds per
correction (model loading apart).
"""

from __future__ import annotations

import argparse
import collections
import json
import time
from pathlib import Path

import numpy as np

from olaf.critic.readers import make_reader
from olaf.critic.sets import counts, load_set, read_set, reset_scene
from olaf.stats import paired_bootstrap, wilson_interval


def share(items: list[dict], key: str, interval: bool = False) -> str:
    if not items:
        return "-"
    right = sum(i[key] for i in items)
    text = f"{right}/{len(items)} ({right / len(items):.0%}"
    if interval:  # Wilson's 95% interval
        low, high = wilson_interval(right, len(items))
        text += f", [{100 * low:.0f}, {100 * high:.0f}]"
    return text + ")"


def report(name: str, scored: list[dict], seconds: float | None) -> list[str]:
    commands = [r for r in scored if r["gripper"] != "keep"]
    both = counts(scored)["both"]
    spent = "-" if seconds is None else f"{seconds:.3f}"
    return [f"| {name} | {share(scored, 'motion_ok', True)} | {share(commands, 'gripper_ok', True)} | "
            f"{share(scored, 'gripper_ok')} | {both}/{len(scored)} | {spent} |"]


def paired(name: str, scored: list[dict], base_name: str, base: list[dict]) -> str:
    """``name`` - ``base_name`` in points, paired by sentence, with a bootstrap 95% interval."""
    cells = []
    for key, keep in (("motion_ok", lambda r: True), ("gripper_ok", lambda r: r["gripper"] != "keep")):
        a = np.array([[float(r[key]) for r in scored if keep(r)]])
        b = np.array([[float(r[key]) for r in base if keep(r)]])
        d = paired_bootstrap(a, b)
        cells.append(f"{d.mean:+.1f} [{d.low:+.1f}, {d.high:+.1f}]")
    return f"| {name} - {base_name} | " + " | ".join(cells) + " |"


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
    parser.add_argument("--base", nargs="+", help="readers the others are paired against (default: the first)")
    parser.add_argument("--readings", type=Path,
                        help="tabulate the readings a --json run wrote instead of reading the sets again")
    args = parser.parse_args()
    rows = [row for path in args.sets for row in load_set(path)]
    head = ["| reader | motion (Wilson 95%) | gripper command (Wilson 95%) | gripper (all) | both | s / correction |",
            "|---|---|---|---|---|---|"]
    table, details = [], []
    if args.readings:  # no reader runs: what was read then, counted again
        everything = json.loads(args.readings.read_text())
        if any(len(v) != len(rows) or [r["text"] for r in v] != [r["text"] for r in rows] for v in everything.values()):
            raise SystemExit(f"{args.readings} holds readings of other sentences than {args.sets}")
        for name, scored in everything.items():
            table += report(name, scored, None)
    else:
        scenes = {task: reset_scene(task) for task in sorted({r["task"] for r in rows})}
        everything = {}
        for name in args.readers:
            reader = make_reader(name)
            start = time.perf_counter()
            reader.read("warm up", scenes[next(iter(scenes))])
            load = time.perf_counter() - start
            scored, seconds = read_set(reader, rows, scenes)
            everything[name] = scored
            table += report(f"{name} (load {load:.1f} s)", scored, seconds)
    names = list(everything)
    for name in names:
        for field in ("style", "classes", "task"):
            details += breakdown(name, everything[name], field)
        if args.failures:
            for r in everything[name]:
                if not (r["motion_ok"] and r["gripper_ok"]):
                    print(f"[{name}] {r['text']!r} ({r['task']}): want {r['motion']}/{r['gripper']}"
                          f"{'/' + str(r.get('target')) if r['motion'] == 'toward' else ''}, read "
                          f"{r['read_motion']}/{r['read_gripper']}"
                          f"{'/' + str(r['read_target']) if r['read_motion'] == 'toward' else ''}")
    print(f"\n{len(rows)} corrections from {', '.join(str(p) for p in args.sets)}\n")
    print("\n".join(head + table))
    print("\nPaired by sentence (points, bootstrap 95%):\n\n| readers | motion | gripper command |\n|---|---|---|")
    for base in args.base or names[:1]:
        print("\n".join(paired(name, everything[name], base, everything[base]) for name in names if name != base))
    print("\n| reader | by | group | motion | gripper command |\n|---|---|---|---|---|")
    print("\n".join(details))
    if args.json:
        args.json.write_text(json.dumps(everything, indent=1))


if __name__ == "__main__":
    main()
