from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from olaf.cli import main


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "olaf.cli", *args], capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize(
    "args, message",
    [
        (["--task", "cup", "--n", "2"], "unknown task 'cup'; known: can, coffee, square, threading"),
        (["--task", "can", "--n", "0"], "argument --n: must be >= 1, got 0"),
        (["--task", "can", "--n", "2", "--noise", "3"], "noise must be in [0, 1], got 3.0"),
    ],
)
def test_collect_bad_arguments_give_one_clear_line(args: list[str], message: str, tmp_path: Path) -> None:
    result = _run("collect-demos", *args, "--out", str(tmp_path / "x.hdf5"))
    assert result.returncode == 2
    assert message in result.stderr and "Traceback" not in result.stderr
    assert not (tmp_path / "x.hdf5").exists()


def test_unwritable_and_existing_outputs(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    assert main(["collect-demos", "--task", "can", "--n", "1", "--out", str(tmp_path / "no" / "x.hdf5")]) == 2
    assert "directory" in capsys.readouterr().err
    existing = tmp_path / "x.hdf5"
    existing.write_bytes(b"keep me")
    assert main(["collect-demos", "--task", "can", "--n", "1", "--out", str(existing)]) == 2
    assert "already exists; pass --overwrite" in capsys.readouterr().err
    assert existing.read_bytes() == b"keep me"


def test_validate_command_exit_codes(can_demos: Path, tmp_path: Path) -> None:
    ok = _run("validate", str(can_demos))
    assert ok.returncode == 0 and "OK: 2 episodes" in ok.stdout
    bad = tmp_path / "bad.hdf5"
    bad.write_bytes(b"not hdf5 at all")
    result = _run("validate", str(bad))
    assert result.returncode == 1  # invalid, like any other bad file (and the other files are still checked)
    assert "not a readable HDF5 file" in result.stderr and "Traceback" not in result.stderr


def test_collect_demos_end_to_end(tmp_path: Path) -> None:
    out = tmp_path / "demos.hdf5"
    result = _run("collect-demos", "--task", "square", "--n", "2", "--out", str(out))
    assert result.returncode == 0, result.stderr
    assert "wrote 2 demos" in result.stdout
    assert _run("validate", str(out)).returncode == 0


def test_eval_arguments_that_would_fail_after_the_run_fail_before_it(can_policy: Path, tmp_path: Path) -> None:
    result = _run("eval", "--policy", str(can_policy), "--n", "1", "--json", str(tmp_path / "missing" / "r.json"))
    assert result.returncode == 2 and "does not exist" in result.stderr and "Traceback" not in result.stderr
    result = _run("eval", "--policy", str(can_policy), "--n", "1", "--videos", "-1")
    assert result.returncode == 2 and "must be >= 0" in result.stderr


def test_training_on_all_zero_weights_is_one_line(can_demos: Path, tmp_path: Path) -> None:
    result = _run("train", "--data", str(can_demos), "--data-weight", "0", "--policy", "mlp-gmm", "--epochs", "1",
                  "--steps-per-epoch", "1", "--out", str(tmp_path / "run"))
    assert result.returncode == 2 and "every sample has weight 0" in result.stderr
    assert "Traceback" not in result.stderr


def test_validate_names_every_missing_file_and_a_data_dataset(can_demos: Path, tmp_path: Path) -> None:
    import h5py

    flat = tmp_path / "flat.hdf5"
    with h5py.File(flat, "w") as f:
        f["data"] = [1, 2, 3]
    result = _run("validate", str(tmp_path / "a.hdf5"), str(can_demos), str(tmp_path / "b.hdf5"), str(flat))
    assert result.returncode == 1 and "Traceback" not in result.stderr
    assert "a.hdf5: INVALID" in result.stderr and "b.hdf5: INVALID" in result.stderr
    assert "'data' is a dataset, not a group" in result.stderr and "OK" in result.stdout


def test_an_output_under_a_file_is_one_line(can_demos: Path, tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    result = _run("train", "--data", str(can_demos), "--policy", "mlp-gmm", "--epochs", "1", "--steps-per-epoch", "1",
                  "--out", str(blocker / "run"))
    assert result.returncode == 2 and "Traceback" not in result.stderr and "olaf train: error:" in result.stderr


def test_ctrl_c_in_training_is_one_line_and_keeps_the_checkpoint(can_demos: Path, tmp_path: Path) -> None:
    import signal
    import time

    out = tmp_path / "run"
    process = subprocess.Popen([sys.executable, "-m", "olaf.cli", "train", "--data", str(can_demos), "--policy",
                                "mlp-gmm", "--epochs", "500", "--steps-per-epoch", "20", "--out", str(out)],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.time() + 120
    while not (out / "last.pt").exists() and time.time() < deadline:
        time.sleep(0.1)
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 130 and "interrupted" in err and "Traceback" not in err, err
    assert (out / "last.pt").exists()


def test_an_incomplete_dataset_is_flagged_and_refused_for_training_unless_asked(can_demos: Path,
                                                                                tmp_path: Path) -> None:
    import shutil

    import h5py

    partial = tmp_path / "partial.hdf5"
    shutil.copy(can_demos, partial)
    with h5py.File(partial, "a") as f:
        f["data"].attrs["olaf_incomplete"] = "interrupted (Ctrl-C or SIGTERM) after 2 episodes"
    result = _run("validate", str(can_demos), str(partial))
    assert result.returncode == 3 and "INCOMPLETE (interrupted" in result.stdout
    assert _run("validate", str(can_demos)).returncode == 0
    args = ["train", "--data", str(partial), "--policy", "mlp-gmm", "--epochs", "1", "--steps-per-epoch", "1"]
    result = _run(*args, "--out", str(tmp_path / "a"))
    assert result.returncode == 2 and "is incomplete" in result.stderr and "--allow-incomplete" in result.stderr
    assert _run(*args, "--out", str(tmp_path / "b"), "--allow-incomplete").returncode == 0


@pytest.mark.parametrize("damage", ["no obs", "no num_samples", "env_args a list", "NaN action"])
def test_train_refuses_a_damaged_dataset_in_one_line(damage: str, can_demos: Path, tmp_path: Path) -> None:
    import json
    import shutil

    import h5py

    path = tmp_path / "damaged.hdf5"
    shutil.copy(can_demos, path)
    with h5py.File(path, "a") as f:
        episode = f["data/demo_0"]
        if damage == "no obs":
            del episode["obs"]
        elif damage == "no num_samples":
            del episode.attrs["num_samples"]
        elif damage == "env_args a list":
            f["data"].attrs["env_args"] = json.dumps(["PickPlaceCan"])
        else:
            episode["actions"][3, 1] = np.nan
    result = _run("train", "--data", str(path), "--policy", "mlp-gmm", "--epochs", "1", "--steps-per-epoch", "1",
                  "--out", str(tmp_path / "run"))
    assert result.returncode == 2 and "invalid dataset" in result.stderr and "Traceback" not in result.stderr


@pytest.mark.parametrize(
    "args, message",
    [
        (["serve", "--port", "70000"], "argument --port: must be 0-65535, got 70000"),
        (["serve", "--port", "0", "--hz", "-5"], "argument --hz: must be > 0, got -5"),
        (["serve", "--port", "0", "--display", "100000"], "argument --display: must be 0 or 64-2048, got 100000"),
        (["serve", "--port", "0", "--task", "cann"], "argument --task: unknown task 'cann'"),
        (["interact", "--task", "cann", "--n", "1"], "argument --task: unknown task 'cann'"),
        (["eval", "--task", "cann", "--n", "1"], "argument --task: unknown task 'cann'"),
    ],
)
def test_options_are_checked_before_anything_is_set_up(args: list[str], message: str, can_policy: Path,
                                                       tmp_path: Path) -> None:
    full = [*args, "--policy", str(can_policy)]
    if "--task" not in full:
        full += ["--task", "can"]
    if args[0] != "eval":
        full += ["--out", str(tmp_path / "x.hdf5")]
    try:
        result = subprocess.run([sys.executable, "-m", "olaf.cli", *full], capture_output=True, text=True, timeout=60)
    except subprocess.TimeoutExpired:
        pytest.fail(f"olaf {' '.join(args)} went on to run instead of refusing the option")
    assert result.returncode == 2 and message in result.stderr and "Traceback" not in result.stderr, result.stderr
    assert not (tmp_path / "x.hdf5").exists()


def test_pretrain_eval_n_and_resume_without_a_run_fail_at_once(can_demos: Path, tmp_path: Path) -> None:
    result = _run("pretrain", "--task", "can", "--out", str(tmp_path / "p"), "--eval-n", "-5", "--demos", "1",
                  "--epochs", "1")
    assert result.returncode == 2 and "argument --eval-n: must be >= 0, got -5" in result.stderr, result.stderr
    assert not (tmp_path / "p").exists()
    result = _run("train", "--data", str(can_demos), "--out", str(tmp_path / "run"), "--resume", "--epochs", "1",
                  "--steps-per-epoch", "1", "--policy", "mlp-gmm")
    assert result.returncode == 2 and "holds no run to resume" in result.stderr, result.stderr
    assert not (tmp_path / "run").exists()


def test_an_output_name_longer_than_the_system_allows_is_one_line(can_policy: Path, tmp_path: Path) -> None:
    for name in ("r" * 300 + ".json", "/".join(["d" * 200] * 30) + "/r.json"):
        result = _run("eval", "--policy", str(can_policy), "--n", "1", "--json", str(tmp_path / name))
        assert result.returncode == 2 and "Traceback" not in result.stderr, result.stderr[-1500:]
        assert "argument --json" in result.stderr, result.stderr[-500:]


def test_read_prints_what_each_correction_means(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    path = tmp_path / "mine.txt"
    path.write_text("# my words\num go go left\n\nyoure too far rigth\nreach for the can and grabit\n")
    assert main(["read", str(path), "--task", "can", "--reader", "rules"]) == 0
    out = capsys.readouterr().out
    assert "| um go go left | left | keep the gripper | rules |" in out
    assert "| youre too far rigth | left |" in out
    assert "| reach for the can and grabit | toward the can | close the gripper |" in out
    assert "3 corrections read by the rules reader" in out
    empty = tmp_path / "empty.txt"
    empty.write_text("# nothing\n\n")
    result = _run("read", str(empty), "--task", "can")
    assert result.returncode == 2 and "holds no corrections" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
