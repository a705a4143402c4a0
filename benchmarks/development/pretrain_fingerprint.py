"""Which pretrainings made the same policy: success, per-rollout outcomes and weights, side by side.

Each argument is a pretraining: a policy folder (``olaf pretrain --out X`` writes ``X/policy``), a
pretrain folder, or an archive's ``pretrain.done.json`` (an experiment archive keeps no weights, only
the outcomes of its pretraining rollouts, and since 2026-12-24 the weights' fingerprint). Two
pretrainings evaluated on the same rollout seed made the same policy only if their outcomes agree
rollout by rollout; the weights' fingerprints (``olaf.policies.checkpoint.weights_fingerprint``) say
it directly. Rows with the same outcomes share a group letter.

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
    """The last evaluation (seed, outcomes) and the weights' fingerprint of one pretraining."""
    if source.is_file():
        record = json.loads(source.read_text())
        return {"eval": record["evals"][-1], "weights": record.get("weights")}
    policy = source / "policy" if (source / "policy").is_dir() else source
    if not (policy / "metrics.json").exists():
        raise OlafError(f"{source}: neither a pretrain.done.json nor a policy folder with metrics.json")
    metrics = json.loads((policy / "metrics.json").read_text())
    return {"eval": metrics["evals"][-1], "weights": weights_fingerprint(policy)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("sources", nargs="+", type=Path)
    args = parser.parse_args(argv)
    try:
        rows = [(source, read(source)) for source in args.sources]
    except (OlafError, OSError, KeyError, json.JSONDecodeError) as exc:
        print(f"pretrain_fingerprint: {exc}", file=sys.stderr)
        return 2
    groups: dict[tuple, str] = {}
    print("| pretraining | rollout seed | successes | outcomes | weights | group |")
    print("|---|---|---|---|---|---|")
    for source, row in rows:
        ev = row["eval"]
        key = (ev["seed"], tuple(ev["outcomes"]))
        group = groups.setdefault(key, "ABCDEFGHIJKLMNOPQRSTUVWXYZ"[len(groups) % 26])
        print(f"| {source} | {ev['seed']} | {ev['successes']}/{ev['n']} | {''.join(map(str, ev['outcomes']))} "
              f"| {row['weights'] or 'not recorded'} | {group} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
