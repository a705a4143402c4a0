"""Training recipes: the weight average, the learning-rate schedule and gradient clipping."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

import olaf.train
from olaf.errors import ConfigError, OlafError
from olaf.experiments.config import load_config
from olaf.policies.checkpoint import load_policy, read_checkpoint
from olaf.policies.recipe import (
    COSINE_FLOOR,
    DEFAULT_CHECKPOINT,
    DEFAULT_RECIPE,
    POLICY_RECIPES,
    RECIPES,
    WeightAverage,
    default_recipe,
    lr_factor,
    recipe_scales,
    recipe_settings,
)
from olaf.retrain import retrain_config
from olaf.train import TrainConfig, train

TINY = {"hidden": [64, 64], "batch_size": 32, "lr": 1e-3}


def _config(data: Path, **kw) -> TrainConfig:
    return TrainConfig(data=[str(data)], policy="mlp-gmm", preset="cpu", policy_overrides=TINY,
                       epochs=kw.pop("epochs", 2), steps_per_epoch=kw.pop("steps_per_epoch", 20), **kw)


def test_the_schedule_warms_up_then_decays_to_its_floor() -> None:
    total, warm = 1000, 100
    assert lr_factor(0, total, "cosine", warm) == pytest.approx(1 / warm)
    assert lr_factor(warm - 1, total, "cosine", warm) == pytest.approx(1.0)
    assert lr_factor(warm, total, "cosine", warm) == pytest.approx(1.0)
    assert lr_factor(total, total, "cosine", warm) == pytest.approx(COSINE_FLOOR)
    factors = [lr_factor(s, total, "cosine", warm) for s in range(warm, total)]
    assert all(a >= b for a, b in zip(factors, factors[1:]))  # never rises after the warm-up
    assert {lr_factor(s, total, "constant", 0) for s in range(total)} == {1.0}


def test_the_average_follows_the_weights_and_swaps_back() -> None:
    model = torch.nn.Linear(3, 1)
    average = WeightAverage(model, decay=0.9)
    start = model.weight.detach().clone()
    with torch.no_grad():
        model.weight.add_(1.0)
    for _ in range(200):
        average.update(model)
    torch.testing.assert_close(average.shadow["weight"], start + 1.0, rtol=0, atol=1e-6)  # converged to the weights
    with torch.no_grad():
        model.weight.add_(1.0)
    average.update(model)
    own = model.weight.detach().clone()
    with average.applied(model):
        assert torch.allclose(model.weight, start + 1.1, atol=1e-5)  # 0.9 * (w + 1) + 0.1 * (w + 2)
    torch.testing.assert_close(model.weight.detach(), own, rtol=0, atol=0)


def test_a_stable_run_saves_the_average_and_resumes_to_the_same_weights(can_demos: Path, tmp_path: Path,
                                                                        monkeypatch) -> None:
    stable = recipe_settings("stable") | {"warmup_steps": 5}
    straight = _config(can_demos, epochs=3, **stable)
    train(straight, tmp_path / "a", progress=False)
    payload = read_checkpoint(tmp_path / "a")
    raw, saved = payload["train_state"]["weights"], payload["state_dict"]
    assert any(not torch.equal(raw[k], saved[k]) for k in raw if raw[k].dtype.is_floating_point)

    whole = olaf.train.train_epoch

    def killed_in_epoch_2(*args, **kwargs):  # the same run, interrupted after its first epoch
        if args[4] == 2:
            raise KeyboardInterrupt
        return whole(*args, **kwargs)

    monkeypatch.setattr(olaf.train, "train_epoch", killed_in_epoch_2)
    with pytest.raises(KeyboardInterrupt):
        train(straight, tmp_path / "b", progress=False)
    monkeypatch.setattr(olaf.train, "train_epoch", whole)
    train(straight, tmp_path / "b", resume=True, progress=False)
    a, _ = load_policy(tmp_path / "a")
    b, _ = load_policy(tmp_path / "b")
    for (name, pa), (_, pb) in zip(a.state_dict().items(), b.state_dict().items()):
        torch.testing.assert_close(pa, pb, rtol=0, atol=0, msg=name)


def test_the_gradient_is_clipped_when_asked(can_demos: Path, tmp_path: Path, monkeypatch) -> None:
    norms: list[float] = []
    original = torch.nn.utils.clip_grad_norm_

    def recording(parameters, max_norm, *args, **kwargs):
        parameters = list(parameters)
        total = original(parameters, max_norm, *args, **kwargs)
        norms.append(float(torch.linalg.vector_norm(torch.stack([p.grad.norm() for p in parameters]))))
        return total

    monkeypatch.setattr(torch.nn.utils, "clip_grad_norm_", recording)
    train(_config(can_demos, epochs=1, steps_per_epoch=5), tmp_path / "plain", progress=False)
    assert norms == []
    train(_config(can_demos, epochs=1, steps_per_epoch=5, grad_clip=0.01), tmp_path / "clipped", progress=False)
    assert len(norms) == 5 and max(norms) <= 0.01 + 1e-6


def test_plain_is_the_recipe_earlier_results_were_trained_with() -> None:
    defaults = TrainConfig(data=["x.hdf5"])
    assert {k: getattr(defaults, k) for k in RECIPES["plain"]} == RECIPES["plain"]
    config = retrain_config("can", ["demos.hdf5"], recipe="stable")
    assert (config.ema_decay, config.lr_schedule, config.grad_clip) == (0.999, "cosine", 1.0)


def test_retraining_defaults_to_the_weight_average_and_pretraining_stays_plain() -> None:
    from olaf.experiments.config import RetrainSpec

    assert DEFAULT_RECIPE == "ema" and default_recipe("mlp-gmm") == "ema"
    assert RetrainSpec().recipe is None  # the retrained policy's default
    assert retrain_config("can", ["demos.hdf5"]).ema_decay == RECIPES["ema"]["ema_decay"] > 0
    assert TrainConfig(data=["x.hdf5"]).ema_decay == 0.0  # pretraining and `olaf train`
    demo = load_config("demo")
    assert demo.retrain.recipe == DEFAULT_RECIPE and demo.retrain.select == DEFAULT_CHECKPOINT
    table = Path(__file__).parents[2] / "benchmarks/table1/can_long_19-22.json"
    assert load_config(str(table)).retrain.recipe == "plain"


def test_the_transformer_retrains_longer_and_faster_where_nothing_names_its_schedule() -> None:
    """Its default, ema-long, is the schedule can_recipe_transformer_lr_93 ran (40 epochs at Adam 3e-4,
    named there explicitly), and it scales only what no one names: the old transformer cells that
    name recipe ema keep the task's 20 epochs at the preset's 1e-4."""
    from dataclasses import replace

    assert POLICY_RECIPES == {"transformer-gmm": "ema-long"} and recipe_scales("ema") == {"epochs_scale": 1,
                                                                                         "lr_scale": 1.0}
    benchmarks = Path(__file__).parents[2] / "benchmarks/development"
    measured = load_config(str(benchmarks / "can_recipe_transformer_lr_93.json"))
    old = load_config(str(benchmarks / "can_recipe_transformer_93.json"))
    cells = {name: config.train_config("can", ["demos.hdf5"], 93, method=config.methods[0])
             for name, config in (("measured", measured), ("old", old))}
    # the measured config with nothing named but the policy: its default recipe, epochs and learning rate
    default = replace(measured, retrain=replace(measured.retrain, recipe=None, epochs=None, settings={}))
    cells["default"] = default.train_config("can", ["demos.hdf5"], 93, method=replace(measured.methods[0], recipe=None))
    assert cells["default"] == cells["measured"]  # the same TrainConfig, so the same runs
    assert (cells["default"].epochs, cells["default"].policy_config().lr) == (40, 3e-4)
    assert (cells["old"].epochs, cells["old"].policy_config().lr, cells["old"].ema_decay) == (20, 1e-4, 0.999)
    named = retrain_config("can", ["demos.hdf5"], policy="transformer-gmm", epochs=7, policy_settings={"lr": 5e-4})
    assert (named.epochs, named.policy_config().lr) == (7, 5e-4)  # named settings are not scaled
    mlp = retrain_config("can", ["demos.hdf5"])
    assert (mlp.epochs, mlp.policy_config().lr) == (20, 1e-3)  # the mlp's default is unchanged


def test_the_page_retrains_a_taught_transformer_at_its_default_schedule(can_demos: Path, tmp_path: Path) -> None:
    """The page retrains like the taught checkpoint and names no epochs (ServeConfig.epochs None), so a
    transformer gets twice the task's epochs at three times its preset's learning rate, whatever rate
    the checkpoint trained at (one retrained so does not scale again); an mlp the task's schedule."""
    from olaf.serve import ServeConfig

    assert ServeConfig(task="can", policy="p", out="o").epochs is None
    small = {"context": 2, "embed_dim": 16, "num_layers": 1, "num_heads": 2, "batch_size": 8, "lr": 6e-4}
    train(TrainConfig(data=[str(can_demos)], policy="transformer-gmm", preset="cpu", policy_overrides=small,
                      epochs=1, steps_per_epoch=2), tmp_path / "taught", progress=False)
    page = retrain_config("can", [str(can_demos)], like=tmp_path / "taught")
    assert (page.policy, page.epochs, page.policy_config().lr, page.ema_decay) == ("transformer-gmm", 40, 3e-4, 0.999)
    assert page.policy_config().embed_dim == 16  # the taught architecture
    assert retrain_config("can", [str(can_demos)], like=tmp_path / "taught", epochs=5).epochs == 5
    train(_config(can_demos, epochs=1, steps_per_epoch=2), tmp_path / "mlp", progress=False)
    mlp = retrain_config("can", [str(can_demos)], like=tmp_path / "mlp")
    assert (mlp.epochs, mlp.policy_config().lr) == (20, TINY["lr"])


def test_the_recipe_scales_only_a_run_from_scratch_of_the_policy_it_is_for() -> None:
    """A transformer pretrained by the config (not named in retrain.policy) gets its default too; a
    fine-tuning (init) keeps the pretraining's epochs and rate; an mlp named to ema-long is scaled."""
    config = load_config("tiny", {"pretrain": {"policy": "transformer-gmm", "epochs": 3},
                                  "retrain": {"recipe": None, "epochs": None}})
    assert {config.recipe_of("can", m) for m in config.methods} == {"ema-long"}
    cell = config.train_config("can", ["demos.hdf5"], 0, method=config.methods[0])
    assert (cell.policy, cell.epochs, cell.policy_config().lr) == ("transformer-gmm", 6, 3e-4)  # the pretraining's x 2
    tuned = retrain_config("can", ["demos.hdf5"], policy="transformer-gmm", init="pretrained.pt")
    assert (tuned.epochs, tuned.policy_config().lr, tuned.ema_decay) == (20, 1e-4, 0.999)
    mlp = retrain_config("can", ["demos.hdf5"], recipe="ema-long")
    assert (mlp.epochs, mlp.policy_config().lr) == (40, 3e-3)


def test_bad_recipes_are_named() -> None:
    with pytest.raises(ConfigError, match="unknown training recipe 'stabel'; known: plain, stable"):
        recipe_settings("stabel")
    with pytest.raises(ConfigError, match="ema_decay must be in"):
        TrainConfig(data=["x.hdf5"], ema_decay=1.0)
    with pytest.raises(ConfigError, match="lr_schedule must be one of"):
        TrainConfig(data=["x.hdf5"], lr_schedule="linear")
    with pytest.raises(OlafError, match="retrain.recipe: unknown training recipe"):
        load_config("tiny", {"retrain": {"recipe": "stabel"}})
