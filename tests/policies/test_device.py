"""Device selection and portability, tested on the CPU (no test may need a GPU)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from olaf.errors import OlafError
from olaf.policies.checkpoint import load_policy, read_checkpoint
from olaf.policies.device import resolve_device
from olaf.train import TrainConfig, train


def test_device_names_resolve_or_fail_in_one_clear_line() -> None:
    assert resolve_device("cpu") == torch.device("cpu")
    expected = "cuda" if torch.cuda.is_available() else "cpu"
    assert resolve_device("auto").type in (expected, "mps")
    for bad, message in (("tpu", "unknown device 'tpu'"), ("cuda:x", "expected cuda or cuda:N")):
        with pytest.raises(OlafError, match=message):
            resolve_device(bad)
    if not torch.cuda.is_available():
        with pytest.raises(OlafError, match="CUDA is not available.*use --device cpu or auto"):
            resolve_device("cuda:0")


@pytest.mark.skipif(torch.cuda.is_available(), reason="checks the message on a machine without CUDA")
def test_train_on_a_missing_gpu_is_one_line(can_demos: Path, tmp_path: Path) -> None:
    args = ["train", "--data", str(can_demos), "--policy", "mlp-gmm", "--epochs", "1", "--steps-per-epoch", "1",
            "--device", "cuda", "--out", str(tmp_path / "r")]
    result = subprocess.run([sys.executable, "-m", "olaf.cli", *args], capture_output=True, text=True, timeout=120)
    assert result.returncode == 2 and "CUDA is not available" in result.stderr and "Traceback" not in result.stderr
    assert not (tmp_path / "r").exists()  # refused before anything is written


def test_checkpoints_are_device_independent_and_a_run_resumes_on_another_device(can_demos: Path,
                                                                                tmp_path: Path) -> None:
    straight = TrainConfig(data=[str(can_demos)], policy="mlp-gmm", epochs=2, steps_per_epoch=3, device="cpu")
    train(straight, tmp_path / "straight", progress=False)
    payload = read_checkpoint(tmp_path / "straight" / "last.pt")
    assert all(t.device.type == "cpu" for t in payload["state_dict"].values())
    first = TrainConfig(data=[str(can_demos)], policy="mlp-gmm", epochs=1, steps_per_epoch=3, device="cpu")
    train(first, tmp_path / "run", progress=False)
    config = json.loads((tmp_path / "straight" / "config.json").read_text())
    (tmp_path / "run" / "config.json").write_text(json.dumps(config))
    resumed = TrainConfig(data=[str(can_demos)], policy="mlp-gmm", epochs=2, steps_per_epoch=3, device="auto")
    train(resumed, tmp_path / "run", resume=True, progress=False)  # the device may change on resume
    a, _ = load_policy(tmp_path / "straight")
    b, _ = load_policy(tmp_path / "run")
    if resolve_device("auto").type == "cpu":  # same device: bit-identical
        for (name, pa), (_, pb) in zip(a.state_dict().items(), b.state_dict().items()):
            torch.testing.assert_close(pa, pb, rtol=0, atol=0, msg=name)


def test_bf16_autocast_trains_close_to_fp32(can_demos: Path, tmp_path: Path) -> None:
    losses = {}
    for precision in ("fp32", "bf16"):
        config = TrainConfig(data=[str(can_demos)], policy="transformer-gmm", epochs=1, steps_per_epoch=5,
                             device="cpu", precision=precision)
        losses[precision] = train(config, tmp_path / precision, progress=False)["epochs"][-1]["loss"]
    assert np.isfinite(losses["bf16"]) and abs(losses["bf16"] - losses["fp32"]) < 0.2 * abs(losses["fp32"]) + 0.5
    with pytest.raises(OlafError, match="unknown precision"):
        TrainConfig(data=[str(can_demos)], precision="fp8")


def test_training_without_evaluation_never_imports_the_simulator(can_demos: Path, tmp_path: Path) -> None:
    code = ("import sys; from olaf.train import TrainConfig, train; "
            f"train(TrainConfig(data=[{str(can_demos)!r}], policy='mlp-gmm', epochs=1, steps_per_epoch=2), "
            f"{str(tmp_path / 'r')!r}, progress=False); "
            "print(sorted(m for m in ('robosuite', 'mujoco') if m in sys.modules))")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr[-2000:]
    assert result.stdout.strip().splitlines()[-1] == "[]"
