from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

import h5py
import numpy as np
import pytest
import torch

from olaf.data.sequence import SequenceDataset
from olaf.errors import DatasetError, OlafError
from olaf.policies.base import Normalization
from olaf.policies.checkpoint import build_policy, load_policy, read_checkpoint, save_checkpoint, weights_fingerprint
from olaf.policies.mlp_gmm import MLPGMMConfig
from olaf.policies.resnet import ResNet18Trunk
from olaf.policies.transformer_gmm import TransformerGMMConfig
from olaf.train import TrainConfig, sample_indices, train

TINY = {
    "mlp-gmm": {"hidden": [64, 64], "batch_size": 32, "lr": 1e-3},
    "transformer-gmm": {"embed_dim": 32, "num_layers": 2, "num_heads": 2, "context": 4, "batch_size": 16,
                        "lr": 1e-3},
}


def _config(policy: str, data: Path, **kw) -> TrainConfig:
    return TrainConfig(data=[str(data)], policy=policy, preset="cpu", policy_overrides=TINY[policy],
                       epochs=kw.pop("epochs", 2), steps_per_epoch=kw.pop("steps_per_epoch", 30), **kw)


@pytest.mark.parametrize("policy", ["mlp-gmm", "transformer-gmm"])
def test_loss_falls(policy: str, can_demos: Path, tmp_path: Path) -> None:
    metrics = train(_config(policy, can_demos, epochs=3, steps_per_epoch=40), tmp_path / "run", progress=False)
    losses = [e["loss"] for e in metrics["epochs"]]
    assert losses[-1] < losses[0] - 0.5, losses


@pytest.mark.parametrize("policy", ["mlp-gmm", "transformer-gmm"])
def test_checkpoint_alone_rebuilds_the_policy(policy: str, can_demos: Path, tmp_path: Path) -> None:
    train(_config(policy, can_demos, epochs=1), tmp_path / "run", progress=False)
    first, info = load_policy(tmp_path / "run")
    second, _ = load_policy(tmp_path / "run" / "last.pt")
    assert info.task == "can" and info.policy == policy
    data = SequenceDataset([can_demos], first.config.obs_keys, first.config.history)
    obs, _, _ = data.batch(np.arange(0, 40, 3))
    obs = {k: torch.as_tensor(v) for k, v in obs.items()}
    a = first.act(obs, torch.Generator().manual_seed(1))
    b = second.act(obs, torch.Generator().manual_seed(1))
    torch.testing.assert_close(a, b, rtol=0, atol=0)
    assert a.shape == (14, 7) and float(a.abs().max()) <= 1.0


def test_resume_reaches_the_same_weights(can_demos: Path, tmp_path: Path) -> None:
    straight = _config("transformer-gmm", can_demos, epochs=3, steps_per_epoch=15)
    train(straight, tmp_path / "a", progress=False)
    first_part = _config("transformer-gmm", can_demos, epochs=3, steps_per_epoch=15)
    first_part.epochs = 1
    train(first_part, tmp_path / "b", progress=False)
    (tmp_path / "b" / "config.json").write_text((tmp_path / "a" / "config.json").read_text())
    train(straight, tmp_path / "b", resume=True, progress=False)
    a, _ = load_policy(tmp_path / "a")
    b, _ = load_policy(tmp_path / "b")
    for (name, pa), (_, pb) in zip(a.state_dict().items(), b.state_dict().items()):
        torch.testing.assert_close(pa, pb, rtol=0, atol=0, msg=name)


def test_the_same_training_twice_gives_the_same_weights_fingerprint(can_demos: Path, tmp_path: Path) -> None:
    for name, seed in (("a", 0), ("b", 0), ("other_seed", 1)):
        train(_config("mlp-gmm", can_demos, epochs=1, seed=seed), tmp_path / name, progress=False)
    prints = {name: weights_fingerprint(tmp_path / name) for name in ("a", "b", "other_seed")}
    assert prints["a"] == prints["b"] != prints["other_seed"] and len(prints["a"]) == 16
    policy, info = load_policy(tmp_path / "a")  # the same weights saved with other metadata: the same print
    save_checkpoint(tmp_path / "resaved.pt", policy, info.task, info.env_args, extra={"note": "other"})
    assert weights_fingerprint(tmp_path / "resaved.pt") == prints["a"]
    name, weight = next(iter(policy.named_parameters()))
    assert name in read_checkpoint(tmp_path / "a")["state_dict"]
    with torch.no_grad():
        weight.view(-1)[0] = torch.nextafter(weight.view(-1)[0], torch.tensor(float("inf")))
    save_checkpoint(tmp_path / "nudged.pt", policy, info.task, info.env_args)
    assert weights_fingerprint(tmp_path / "nudged.pt") != prints["a"]  # one weight's last bit tells


def test_existing_run_needs_resume_or_overwrite(can_demos: Path, tmp_path: Path) -> None:
    train(_config("mlp-gmm", can_demos, epochs=1, steps_per_epoch=2), tmp_path / "run", progress=False)
    with pytest.raises(OlafError, match="already holds a run"):
        train(_config("mlp-gmm", can_demos, epochs=1, steps_per_epoch=2), tmp_path / "run", progress=False)


def test_zero_weights_exclude_samples() -> None:
    weights = np.array([1.0, 0.0, 2.0, 0.0, 1.0])
    for weighting in ("sampling", "loss"):
        drawn = sample_indices(weights, 2000, weighting, torch.Generator().manual_seed(0))
        assert set(drawn.tolist()) == {0, 2, 4}
    by_sampling = sample_indices(weights, 4000, "sampling", torch.Generator().manual_seed(0))
    assert 1.7 < np.mean(by_sampling == 2) / np.mean(by_sampling == 0) < 2.3
    with pytest.raises(OlafError, match="weight 0"):
        sample_indices(np.zeros(3), 5, "sampling", torch.Generator())


def test_per_step_weights_are_read_from_datasets(can_demos: Path, tmp_path: Path) -> None:
    path = tmp_path / "weighted.hdf5"
    path.write_bytes(can_demos.read_bytes())
    with h5py.File(path, "a") as f:
        n = f["data/demo_0"].attrs["num_samples"]
        f["data/demo_0"].create_dataset("weights", data=np.zeros(n))
    data = SequenceDataset([path, can_demos], ["object"], 1, dataset_weights=[1.0, 3.0])
    assert np.all(data.weights[:n] == 0) and np.all(data.weights[len(data) // 2 + n:] == 3.0)


def test_history_windows_pad_at_episode_start(can_demos: Path) -> None:
    data = SequenceDataset([can_demos], ["robot0_eef_pos"], history=4)
    with h5py.File(can_demos) as f:
        n0 = f["data/demo_0"].attrs["num_samples"]
    np.testing.assert_array_equal(data.windows[0], [0, 0, 0, 0])
    np.testing.assert_array_equal(data.windows[2], [0, 0, 1, 2])
    np.testing.assert_array_equal(data.windows[n0 + 1], [n0, n0, n0, n0 + 1])


def test_missing_obs_keys_are_named(can_demos: Path) -> None:
    with pytest.raises(DatasetError, match=r"lacks \['agentview_image'\]"):
        SequenceDataset([can_demos], ["object", "agentview_image"], 1)


def test_corrupt_and_foreign_checkpoints(tmp_path: Path) -> None:
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"\x00garbage")
    with pytest.raises(OlafError, match="not a readable olaf checkpoint"):
        load_policy(bad)
    other = tmp_path / "other.pt"
    torch.save({"weights": torch.zeros(2)}, other)
    with pytest.raises(OlafError, match="not an olaf policy checkpoint"):
        load_policy(other)
    with pytest.raises(OlafError, match="no such checkpoint"):
        load_policy(tmp_path / "missing.pt")


def test_presets_match_the_paper_and_validate() -> None:
    gpu = TransformerGMMConfig.preset("gpu")
    assert (gpu.context, gpu.embed_dim, gpu.num_layers, gpu.num_heads, gpu.dropout, gpu.batch_size) == (
        10, 512, 6, 8, 0.1, 16)
    assert gpu.num_modes == 5 and gpu.activation == "gelu"
    with pytest.raises(ValueError, match="divisible"):
        TransformerGMMConfig(embed_dim=30, num_heads=4)
    with pytest.raises(ValueError, match="unknown MLPGMMConfig keys"):
        MLPGMMConfig.from_dict({"hiden": [3]})
    with pytest.raises(ValueError, match="unknown preset"):
        MLPGMMConfig.preset("tpu")


def test_resnet18_has_the_standard_size() -> None:
    trunk = ResNet18Trunk(64)
    n = sum(p.numel() for p in trunk.parameters())
    assert 11_000_000 < n < 11_300_000  # torchvision's resnet18 minus its 513k-parameter classifier
    assert trunk(torch.zeros(1, 3, 76, 76)).shape == (1, 512, 3, 3)


def test_tiny_image_policy_trains_and_acts(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    shapes = {"robot0_eef_pos": (3,), "agentview_image": (84, 84, 3)}
    config = TransformerGMMConfig(obs_keys=("robot0_eef_pos", "agentview_image"), embed_dim=16, num_layers=1,
                                  num_heads=2, context=2, resnet_width=8, image_feature_dim=8)
    norm = Normalization.fit({"robot0_eef_pos": rng.normal(size=(10, 3))})
    policy = build_policy("transformer-gmm", asdict(config), shapes, norm)
    obs = {"robot0_eef_pos": torch.randn(4, 2, 3),
           "agentview_image": torch.as_tensor(rng.integers(0, 255, size=(4, 2, 84, 84, 3), dtype=np.uint8))}
    actions = torch.rand(4, 7) * 2 - 1
    optimizer = torch.optim.Adam(policy.parameters(), lr=1e-2)
    losses = []
    for _ in range(15):
        loss = policy.nll(obs, actions).mean()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        losses.append(float(loss.detach()))
    assert losses[-1] < losses[0]
    policy.eval()
    save_checkpoint(tmp_path / "img.pt", policy, "can", {"env_name": "PickPlaceCan"})
    loaded, _ = load_policy(tmp_path / "img.pt")
    torch.testing.assert_close(loaded.act(obs, torch.Generator().manual_seed(0)),
                               policy.act(obs, torch.Generator().manual_seed(0)))


def test_init_fine_tunes_a_checkpoint(can_demos: Path, can_policy: Path, tmp_path: Path) -> None:
    """--init starts from the checkpoint's weights (one Adam step moves them by about lr), and
    refuses a checkpoint of another architecture."""
    start, _ = load_policy(can_policy)
    config = TrainConfig(data=[str(can_demos)], policy="mlp-gmm", epochs=1, steps_per_epoch=1, init=str(can_policy))
    train(config, tmp_path / "tuned", progress=False)
    tuned, _ = load_policy(tmp_path / "tuned")
    drift = max(float((a - b).abs().max()) for a, b in zip(start.state_dict().values(), tuned.state_dict().values()))
    assert 0 < drift < 5 * start.config.lr
    wrong = TrainConfig(data=[str(can_demos)], policy="transformer-gmm", epochs=1, steps_per_epoch=1,
                        init=str(can_policy))
    with pytest.raises(OlafError, match="is a mlp-gmm policy; this run trains transformer-gmm"):
        train(wrong, tmp_path / "wrong", progress=False)


def test_resume_may_change_speed_settings_but_not_the_run(can_demos: Path, tmp_path: Path) -> None:
    straight = TrainConfig(data=[str(can_demos)], policy="mlp-gmm", epochs=2, steps_per_epoch=3)
    train(straight, tmp_path / "straight", progress=False)
    config = TrainConfig(data=[str(can_demos)], policy="mlp-gmm", epochs=1, steps_per_epoch=3)
    train(config, tmp_path / "run", progress=False)
    faster = TrainConfig(data=[str(can_demos)], policy="mlp-gmm", epochs=2, steps_per_epoch=4, eval_workers=4)
    with pytest.raises(OlafError, match="differs from this run's config"):
        train(faster, tmp_path / "run", resume=True, progress=False)  # steps differ: another run
    (tmp_path / "run" / "config.json").write_text((tmp_path / "straight" / "config.json").read_text())
    # threads stay 1: 2 threads are not bit-equal to 1 on every CPU (this failed on 2026-12-17 at 5c9bf44)
    resumed = TrainConfig(data=[str(can_demos)], policy="mlp-gmm", epochs=2, steps_per_epoch=3, eval_workers=4,
                          threads=1)
    train(resumed, tmp_path / "run", resume=True, progress=False)  # only eval_workers differs
    a, _ = load_policy(tmp_path / "straight")
    b, _ = load_policy(tmp_path / "run")
    for (name, pa), (_, pb) in zip(a.state_dict().items(), b.state_dict().items()):
        torch.testing.assert_close(pa, pb, rtol=0, atol=0, msg=name)  # the same weights as never stopping


@pytest.mark.parametrize("where", ["weights", "normalization"])
def test_a_checkpoint_with_nan_values_is_refused_at_load(can_policy: Path, tmp_path: Path, where: str) -> None:
    payload = torch.load(can_policy / "last.pt", map_location="cpu", weights_only=True)
    if where == "weights":
        name = next(k for k, v in payload["state_dict"].items() if v.is_floating_point())
        payload["state_dict"][name] = torch.full_like(payload["state_dict"][name], float("nan"))
    else:
        key = next(iter(payload["normalization"]))
        payload["normalization"][key][0][0] = float("nan")
    broken = tmp_path / "nan.pt"
    torch.save(payload, broken)
    with pytest.raises(OlafError, match="NaN or infinite values in"):
        load_policy(broken)
