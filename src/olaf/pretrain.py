"""Make a task's pretrained policy with its calibrated defaults: collect demos, train, evaluate."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from olaf.collect import CollectConfig, collect_demos
from olaf.envs import pretrain_defaults
from olaf.seeds import demo_seed
from olaf.train import TrainConfig, train


def pretrain(task: str, out: str | Path, seed: int = 0, eval_n: int = 50, workers: int = 1,
             overwrite: bool = False, progress: bool = True, **overrides: Any) -> dict[str, Any]:
    """Demos in ``out/demos.hdf5`` and the policy in ``out/policy``; returns the training metrics.

    Demo seeds come from :func:`olaf.seeds.demo_seed`, so pretrained policies of different seeds
    see different demonstrations.
    """
    settings = pretrain_defaults(task, **overrides)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    demos = out / "demos.hdf5"
    collect = CollectConfig(task=task, n=settings.demos, seed=demo_seed(seed), noise=settings.noise,
                            jitter=settings.jitter)
    summary = collect_demos(collect, demos, overwrite=overwrite, progress=progress)
    if progress:
        print(summary.text())
    config = TrainConfig(data=[str(demos)], policy=settings.policy, preset=settings.preset,
                         epochs=settings.epochs, steps_per_epoch=settings.steps_per_epoch, seed=seed,
                         eval_every=settings.epochs if eval_n else 0, eval_n=max(eval_n, 1),
                         eval_workers=workers)
    return train(config, out / "policy", overwrite=overwrite, progress=progress)
