"""``make demo``: the whole OLAF loop on Can, offline, and the BC vs OLAF table it measures.

For each seed: scripted-expert demonstrations, a pretrained BC policy (the task's calibrated
defaults) and its success rate; interaction episodes in which the simulated user stops the
policy and says what it should have done (long feedback, verbal only); the 15 steps before each
stop relabeled by the embedded (offline, no key) critic with the paper's rule and with the grounded
rule; then BC (self-imitation) and OLAF retrained on demos + those episodes, as is and relabeled,
and scored on test rollouts every method shares. It is ``olaf experiment demo`` with a running
commentary; rerunning it resumes (``--fresh`` restarts).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from olaf.critic.intent import ONEDIM_MOVES
from olaf.experiments.config import load_config
from olaf.experiments.layout import Layout
from olaf.experiments.runner import run_experiment
from olaf.stats import PairedDifference


def _move_text(decision: dict) -> str:
    if not decision["ok"]:
        return f"failed: {decision['error']}"
    axis, sign = ONEDIM_MOVES[decision["index"]]
    grip = {None: "", -1.0: ", open gripper", 1.0: ", close gripper"}.get(decision["grip"], "")
    return f"{'+' if sign > 0 else '-'}{axis}{grip}"


def correction_table(audit: Path, limit: int = 8) -> str:
    """What the critic made of the first corrections: text -> intent read -> chosen move."""
    lines = ["| correction | intent read | chosen move |", "|---|---|---|"]
    for line in audit.read_text().splitlines()[:limit]:
        record = json.loads(line)
        intent = record["audit"].get("intent") or {}
        what = f"{intent.get('gripper')}, {intent.get('motion')}" + (
            f" ({intent['target']})" if intent.get("target") else "")
        lines.append(f"| {record['correction']} | {what} | {_move_text(record['decision'])} |")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m olaf.demo", description=__doc__)
    parser.add_argument("--out", default="demo_out", help="results folder (default demo_out)")
    parser.add_argument("--workers", type=int, default=2, help="parallel jobs (default 2, one per core)")
    parser.add_argument("--seeds", default="0,1", help="comma-separated seeds (default 0,1)")
    parser.add_argument("--fresh", action="store_true", help="delete an earlier demo's results first")
    args = parser.parse_args(argv)
    start = time.time()
    config = load_config("demo", {"seeds": [int(s) for s in args.seeds.split(",")]})
    layout = Layout(Path(args.out))
    retrain = config.retrain
    recipes = ", ".join(sorted({config.recipe_of(task, method) for task in config.tasks for method in config.methods}))
    scored = (f"each retrained policy's last checkpoint ({recipes} recipe) scored on {retrain.test_n} shared "
              "test rollouts" if retrain.select == "last" else
              f"retraining evaluated every {retrain.eval_every} epochs on {retrain.eval_n} rollouts")
    print(f"olaf demo: {config.description}\n"
          f"Seeds {config.seeds}; {config.interactions} interaction episodes per seed; {scored}.\n")
    results = run_experiment(config, layout.root, workers=args.workers, overwrite=args.fresh)
    task, seed = config.tasks[0], config.seeds[0]
    audits = layout.audits(task, seed)
    if audits:
        print(f"\nWhat the {config.critic} critic made of the simulated user's corrections (seed {seed}):\n")
        print(correction_table(audits[0]))
    print("\n" + layout.results_md.read_text())
    summary = results["summary"][task]
    base = config.methods[0].name  # the table's baseline (BC); every other row is compared with it
    for method in config.methods[1:]:
        bc, olaf = summary[base], summary[method.name]
        paired = results.get("paired", {}).get(task, {}).get(method.name)
        if paired:  # test rollouts shared by both: the gap with its 95% interval
            print(f"{method.name} - {base}: {PairedDifference.from_json(paired).text()}.")
        elif bc["mean"] is not None and olaf["mean"] is not None:
            gap = 100 * (olaf["mean"] - bc["mean"])
            print(f"{method.name} - {base}: {gap:+.1f} points (mean over {len(olaf['rates'])} seeds, best over "
                  f"checkpoints, no interval; per seed {[round(100 * r) for r in olaf['rates']]} vs "
                  f"{[round(100 * r) for r in bc['rates']]}).")
    print(f"Plot: {layout.curves(task)}. Everything is in {layout.root}/ ({(time.time() - start) / 60:.1f} min).")
    return 1 if results["missing"] else 0


if __name__ == "__main__":
    sys.exit(main())
