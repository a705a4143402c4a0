"""Which pretrainings trained the same weights, and which acted the same: side by side.

Each argument is a pretraining: a policy folder (``olaf pretrain --out X`` writes ``X/policy``), a
pretrain folder, a checkpoint file in one, or an archive's ``pretrain.done.json`` (an experiment
archive keeps no weights, only the outcomes of its pretraining rollouts and, since 2026-12-24, the
weights' fingerprint, ``olaf.policies.checkpoint.weights_fingerprint``). Two columns group the rows:
the same weights (where both rows have a fingerprint), and the same outcomes rollout by rollout on
the same rollout seed. The same weights can act otherwise where inference rounds otherwise, so
other outcomes alone do not show other weights.

    .venv/bin/python benchmarks/development/pretrain_fingerprint.py runs/repro/pre_head \\
        benchmarks/results/development/can_ten_epochs_95/can/seed95/pretrain.done.json
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from olaf.errors import OlafError
from olaf.policies.checkpoint import weights_fingerprint


def read(source: Path) -> dict:
    """The last evaluation (rollout seed, outcomes) and the weights' fingerprint of one pretraining."""
    if not source.exists():
        raise OlafError(f"{source}: no such file or folder")
    if source.suffix == ".pt":
        source = source.parent
    if source.is_file():
        try:
            record = json.loads(source.read_text())
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise OlafError(f"{source}: not a pretrain.done.json (not JSON: {exc})") from None
        if not isinstance(record, dict) or not str(record.get("stage", "")).endswith("/pretrain"):
            raise OlafError(f"{source}: not a pretraining stage's done.json (its stage is "
                            f"{record.get('stage') if isinstance(record, dict) else None!r})")
        evals, fingerprint = record.get("evals") or [], record.get("weights_fingerprint")
    else:
        policy = source / "policy" if (source / "policy").is_dir() else source
        if not (policy / "metrics.json").exists():
            raise OlafError(f"{source}: a folder without metrics.json (neither a policy folder nor a pretrain folder)")
        evals, fingerprint = json.loads((policy / "metrics.json").read_text()).get("evals") or [], \
            weights_fingerprint(policy)
    if not evals or "outcomes" not in evals[-1]:
        raise OlafError(f"{source}: the pretraining recorded no evaluation rollouts (eval-n 0?)")
    return {"eval": evals[-1], "weights": fingerprint}


def _group(groups: dict, key: object) -> str:
    return groups.setdefault(key, str(len(groups) + 1))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("sources", nargs="+", type=Path)
    args = parser.parse_args(argv)
    rows = []
    for source in args.sources:
        try:
            rows.append((source, read(source)))
        except (OlafError, OSError) as exc:
            print(f"pretrain_fingerprint: {exc}", file=sys.stderr)
            return 2
    weights: dict = {}
    outcomes: dict = {}
    print("| pretraining | rollout seed | successes | outcomes | weights | same weights | same outcomes |")
    print("|---|---|---|---|---|---|---|")
    for source, row in rows:
        ev = row["eval"]
        same_weights = _group(weights, row["weights"]) if row["weights"] else "-"
        same_outcomes = _group(outcomes, (ev["seed"], tuple(ev["outcomes"])))
        print(f"| {source} | {ev['seed']} | {ev['successes']}/{ev['n']} | {''.join(map(str, ev['outcomes']))} "
              f"| {row['weights'] or 'not recorded'} | {same_weights} | {same_outcomes} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
