from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from olaf.errors import OlafError
from olaf.evaluate import evaluate, mean_std


def test_evaluation_on_fixed_seeds_is_deterministic(can_policy: Path) -> None:
    a = evaluate(can_policy, n=2, horizon=40, progress=False)
    b = evaluate(can_policy, n=2, horizon=40, progress=False)
    assert a.task == "can" and a.n == 2
    assert a.episodes == b.episodes
    assert [e["seed"] for e in a.episodes] == [100_000, 100_001]
    assert all(e["length"] == 40 for e in a.episodes if not e["success"])


def test_parallel_workers_give_the_same_result(can_policy: Path) -> None:
    one = evaluate(can_policy, n=3, horizon=25, workers=1, progress=False)
    two = evaluate(can_policy, n=3, horizon=25, workers=2, progress=False)
    assert one.episodes == two.episodes


def test_a_rollout_records_the_observations_it_acted_on_and_scores_as_evaluate_does(can_policy: Path) -> None:
    import numpy as np

    from olaf.envs import make_env
    from olaf.envs.base import EnvConfig
    from olaf.evaluate import rollout
    from olaf.policies.checkpoint import load_policy
    from olaf.policies.runner import PolicyRunner

    policy, _ = load_policy(can_policy)
    env = make_env(EnvConfig(task="can", horizon=25))
    try:
        seen: list[dict] = []
        episode = rollout(env, PolicyRunner(policy), 100_000, observations=seen)
        first = env.reset(seed=100_000)
    finally:
        env.close()
    assert episode == evaluate(can_policy, n=1, horizon=25, progress=False).episodes[0]
    assert len(seen) == episode["length"]  # one per action taken
    assert np.array_equal(seen[0]["robot0_eef_pos"], first["robot0_eef_pos"])
    positions = np.array([o["robot0_eef_pos"] for o in seen])
    assert np.abs(np.diff(positions, axis=0)).max() > 0  # copies, not one reused buffer


def test_policy_from_another_task_is_refused(can_policy: Path) -> None:
    with pytest.raises(OlafError, match="trained for task 'can', not 'square'"):
        evaluate(can_policy, "square", n=1)


def test_rollout_video_is_written(can_policy: Path, tmp_path: Path) -> None:
    import av

    result = evaluate(can_policy, n=1, horizon=12, video_dir=tmp_path / "videos", progress=False)
    assert len(result.videos) == 1 and result.videos[0].endswith(".mp4")
    with av.open(result.videos[0]) as container:
        frames = [f.to_ndarray(format="rgb24") for f in container.decode(video=0)]
    assert len(frames) == 12 and frames[0].shape == (252, 252, 3)
    assert not list((tmp_path / "videos").glob("*.tmp"))  # written atomically


def test_video_written_from_a_thread_after_pyav_use_on_the_main_thread() -> None:
    """The CI hang of the page pipeline: PyAV caches a reformatter in the main thread's thread-local;
    a writer that forked ffmpeg (with a pre-exec hook) from another thread freed it in the child
    and deadlocked there. Writing in-process cannot hang so."""
    script = """
import threading, numpy as np, av
from pathlib import Path
from olaf.evaluate import _write_video
frame = av.VideoFrame.from_ndarray(np.zeros((64, 64, 3), np.uint8), format="rgb24")
frame.reformat(format="yuv420p").to_ndarray(format="rgb24")
path = Path(__import__("sys").argv[1])
thread = threading.Thread(target=_write_video, args=(path, [np.zeros((9, 9, 3), np.uint8)] * 5), daemon=True)
thread.start()
thread.join(60)
print("hung" if thread.is_alive() else "ok", path.stat().st_size if path.exists() else 0)
"""
    with tempfile.TemporaryDirectory() as folder:
        result = subprocess.run([sys.executable, "-c", script, str(Path(folder) / "v.mp4")], capture_output=True,
                                text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    verdict, size = result.stdout.split()
    assert verdict == "ok" and int(size) > 0  # 27x27 frames (odd sides) padded to even for yuv420p


def _olaf(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "olaf.cli", *args], capture_output=True, text=True, timeout=300)


def test_cli_train_and_eval_bad_input(can_policy: Path, tmp_path: Path) -> None:
    result = _olaf("eval", "--policy", str(tmp_path / "nope.pt"), "--n", "1")
    assert result.returncode == 2 and "no such checkpoint" in result.stderr
    result = _olaf("eval", "--policy", str(can_policy), "--task", "coffee", "--n", "1")
    assert result.returncode == 2 and "trained for task 'can', not 'coffee'" in result.stderr
    result = _olaf("train", "--data", str(tmp_path / "missing.hdf5"), "--out", str(tmp_path / "r"))
    assert result.returncode == 2 and "no such file" in result.stderr
    result = _olaf("train", "--data", str(tmp_path / "missing.hdf5"), "--out", str(tmp_path / "r"),
                   "--policy", "lstm")
    assert result.returncode == 2 and "unknown policy 'lstm'" in result.stderr
    assert "Traceback" not in result.stderr


def test_cli_train_then_eval(can_demos: Path, tmp_path: Path) -> None:
    out = tmp_path / "run"
    result = _olaf("train", "--data", str(can_demos), "--policy", "mlp-gmm", "--set", "hidden=[32,32]",
                   "--epochs", "2", "--steps-per-epoch", "5", "--eval-every", "2", "--eval-n", "1",
                   "--out", str(out))
    assert result.returncode == 0, result.stderr
    assert (out / "epoch_2.pt").exists() and (out / "metrics.json").exists()
    assert "best_success_rate" in result.stdout
    result = _olaf("eval", "--policy", str(out), "--n", "1", "--json", str(tmp_path / "r.json"))
    assert result.returncode == 0, result.stderr
    assert "can: success" in result.stdout and (tmp_path / "r.json").exists()


def test_mean_std_formats_like_the_paper() -> None:
    assert mean_std([0.7, 0.74, 0.78]) == "74.0 ± 3.3"


def test_tiny_image_policy_trains_and_rolls_out(tmp_path: Path) -> None:
    from olaf.collect import CollectConfig, collect_demos
    from olaf.train import TrainConfig, train

    demos = tmp_path / "camera_demos.hdf5"
    collect_demos(CollectConfig(task="can", n=1, cameras=True), demos, progress=False)
    keys = ["robot0_eef_pos", "robot0_gripper_qpos", "agentview_image", "robot0_eye_in_hand_image"]
    config = TrainConfig(data=[str(demos)], policy="transformer-gmm", preset="cpu", epochs=1, steps_per_epoch=3,
                         policy_overrides={"obs_keys": keys, "embed_dim": 16, "num_layers": 1, "num_heads": 2,
                                           "context": 2, "resnet_width": 8, "batch_size": 4})
    train(config, tmp_path / "run", progress=False)
    result = evaluate(tmp_path / "run", n=1, horizon=8, progress=False)
    assert result.n == 1 and result.episodes[0]["length"] == 8
