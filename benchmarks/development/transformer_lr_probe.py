"""Is the transformer under-trained at the tasks' schedule? Its training loss at each learning rate.

Retrains one cell's training run (its ``config.json``: data, schedule, recipe, training seed) at
each ``--lr``, with no evaluation, and prints the training loss every few epochs side by side,
with each learning rate's final loss minus the first one's. Success is not measured here: this
only says whether the loss is still falling at the end of the schedule, and how fast each rate
gets there.

    .venv/bin/python benchmarks/development/transformer_lr_probe.py \\
        runs/exp/can_transformer_93/can/seed93/bc-self-imitation-transformer-ema-recipe-last-checkpoint \\
        --lr 1e-4 --lr 3e-4 --lr 1e-3 --out runs/exp/transformer_lr_probe \\
        --json benchmarks/results/development/can_recipe_transformer_93/lr_probe.json

With ``--json``, each learning rate's per-epoch losses are written beside the archive of the run
retrained (its training run 0 at the preset's rate is the same training: the losses pair with it).
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path

from olaf.errors import OlafError
from olaf.train import TrainConfig, train


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run", type=Path, help="a training run's folder (its config.json is retrained)")
    parser.add_argument("--lr", type=float, action="append", required=True, help="a learning rate (repeat)")
    parser.add_argument("--out", type=Path, required=True, help="where each learning rate's run is written")
    parser.add_argument("--every", type=int, default=5, help="print the loss every this many epochs")
    parser.add_argument("--json", type=Path, default=None, help="write each learning rate's losses here")
    args = parser.parse_args(argv)
    source = args.run / "config.json"
    if not source.is_file():
        raise SystemExit(f"{args.run} has no config.json (a training run's folder is needed)")
    try:
        base = TrainConfig.from_dict(json.loads(source.read_text()))
    except (ValueError, OlafError) as exc:
        raise SystemExit(f"{source}: {exc}") from None
    if base.epochs < 6:
        raise SystemExit(f"{source}: {base.epochs} epochs; the probe compares the last five epochs' fall")
    losses: dict[float, list[float]] = {}
    seconds: dict[float, float] = {}
    for lr in args.lr:
        config = replace(base, eval_every=0, policy_overrides={**base.policy_overrides, "lr": lr})
        folder = args.out / f"lr{lr:g}"
        if (folder / "config.json").is_file() and TrainConfig.from_dict(
                json.loads((folder / "config.json").read_text())) != config:
            raise SystemExit(f"{folder} holds another run (its config.json differs): a fresh --out is needed")
        metrics = train(config, folder, resume=True, progress=False)
        seconds[lr] = sum(e["seconds"] for e in metrics["epochs"])  # a resumed run's too
        losses[lr] = [e["loss"] for e in metrics["epochs"]]
    if args.json is not None:
        args.json.write_text(json.dumps({
            "source": str(args.run), "policy": base.policy, "preset": base.preset, "train_seed": base.seed,
            "epochs": base.epochs, "steps_per_epoch": base.steps_per_epoch, "run_lr": base.policy_config().lr,
            "runs": [{"lr": lr, "loss": [round(v, 4) for v in losses[lr]], "minutes": round(seconds[lr] / 60, 1)}
                     for lr in args.lr]}, indent=1) + "\n")
    epochs = len(next(iter(losses.values())))
    shown = sorted({*range(args.every, epochs + 1, args.every), 1, epochs})
    print(f"{base.policy} ({base.preset}), {base.epochs} epochs x {base.steps_per_epoch} steps, training seed "
          f"{base.seed}, recipe ema_decay {base.ema_decay} / {base.lr_schedule}; training loss (mean over the epoch)")
    print("| epoch | " + " | ".join(f"lr {lr:g}" for lr in args.lr) + " |")
    print("|---|" + "---|" * len(args.lr))
    for epoch in shown:
        print(f"| {epoch} | " + " | ".join(f"{losses[lr][epoch - 1]:.2f}" for lr in args.lr) + " |")
    first = args.lr[0]
    print("| last 5 epochs' fall | " + " | ".join(f"{losses[lr][-6] - losses[lr][-1]:.2f}" for lr in args.lr) + " |")
    print(f"| final − lr {first:g}'s | " + " | ".join(f"{losses[lr][-1] - losses[first][-1]:+.2f}" for lr in args.lr)
          + " |")
    print("| training min (shared CPU) | " + " | ".join(f"{seconds[lr] / 60:.1f}" for lr in args.lr) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
