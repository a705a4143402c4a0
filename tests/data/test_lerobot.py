"""LeRobotDataset v3.0 export and import: the layout lerobot reads, statistics, and the round trip."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from olaf.data.episode import Episode
from olaf.data.hdf5 import DatasetWriter, iter_episodes
from olaf.data.lerobot import QUANTILES, RunningStats, export_lerobot, feature_stats, import_lerobot
from olaf.data.schema import ActionMode
from olaf.errors import DatasetError, OlafError

pa = pytest.importorskip("pyarrow")
pq = pytest.importorskip("pyarrow.parquet")
ENV_ARGS = {"env_name": "PickPlaceCan", "env_type": 1, "env_kwargs": {"horizon": 300},
            "olaf": {"task": "can", "config": {"task": "can"}}}
TASK = "Pick the can out of its bin and place it in the other bin."


def _episode(n: int, seed: int, images: bool = False, stops: int = 1) -> Episode:
    rng = np.random.default_rng(seed)
    obs = {"robot0_eef_pos": rng.normal(size=(n, 3)), "object": rng.normal(size=(n, 10))}
    if images:
        obs["agentview_image"] = rng.integers(0, 256, size=(n, 32, 32, 3), dtype=np.uint8)
    modes = np.zeros(n, dtype=np.int8)
    modes[n - 3:] = int(ActionMode.INTERVENTION)
    labels = modes.astype(np.int64)
    labels[n - 5:n - 3] = -10
    steps = np.array([n - 3] * stops, dtype=np.int64)
    return Episode(
        obs=obs, next_obs={k: np.concatenate([v[1:], v[-1:] + (v.dtype != np.uint8)]) for k, v in obs.items()},
        actions=rng.uniform(-1, 1, size=(n, 7)), rewards=rng.uniform(size=n), dones=np.r_[np.zeros(n - 1), 1],
        states=rng.normal(size=(n, 20)), action_modes=modes,
        attrs={"seed": seed, "success": bool(seed % 2), "source": "interaction"},
        extras={"intv_labels": labels, "relabel_status": (labels == -10).astype(np.int8),
                "relabel_candidate": np.where(labels == -10, 5, -1).astype(np.int64),
                "relabel_original_actions": rng.uniform(-1, 1, size=(n, 7))},
        tables={"corrections": {"step": steps, "text": np.array(["Move to your left."] * stops, dtype=object),
                                "kind": np.array(["long"] * stops, dtype=object),
                                "state": rng.normal(size=(stops, 20))}},
    )


def _dataset(path: Path, episodes: list[Episode]) -> Path:
    with DatasetWriter(path, ENV_ARGS, attrs={"olaf_interact": json.dumps({"k": 2})}) as writer:
        for episode in episodes:
            writer.add(episode)
    return path


@pytest.fixture()
def exported(tmp_path: Path) -> tuple[Path, list[Episode]]:
    episodes = [_episode(12, 0), _episode(7, 1, stops=0), _episode(9, 2, stops=2)]
    src = _dataset(tmp_path / "olaf.hdf5", episodes)
    export_lerobot(src, tmp_path / "lr", TASK, fps=20, videos=False)
    return tmp_path / "lr", episodes


def test_info_json_has_lerobots_fields(exported) -> None:
    root, episodes = exported
    info = json.loads((root / "meta/info.json").read_text())
    assert info["codebase_version"] == "v3.0" and info["fps"] == 20
    assert info["total_episodes"] == 3 and info["total_frames"] == 28 and info["total_tasks"] == 1
    assert info["chunks_size"] == 1000 and info["splits"] == {"train": "0:3"}
    assert info["data_path"] == "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
    assert info["video_path"] is None
    features = info["features"]
    assert features["observation.state"]["shape"] == [13] and features["observation.state"]["names"][:2] == [
        "object[0]", "object[1]"]
    assert features["action"] == {"dtype": "float32", "shape": [7],
                                  "names": ["dx", "dy", "dz", "droll", "dpitch", "dyaw", "gripper"]}
    assert features["complementary_info.is_intervention"]["dtype"] == "bool"
    assert features["intv_label"]["dtype"] == "int64"
    for key in ("timestamp", "frame_index", "episode_index", "index", "task_index"):
        assert features[key]["shape"] == [1]


def test_parquet_schemas_and_index_continuity(exported) -> None:
    root, episodes = exported
    data = pq.read_table(root / "data/chunk-000/file-000.parquet")
    schema = data.schema
    assert schema.field("observation.state").type == pa.list_(pa.float32(), 13)
    assert schema.field("action").type == pa.list_(pa.float32(), 7)
    assert schema.field("sim_state").type == pa.list_(pa.float64(), 20)
    assert schema.field("complementary_info.is_intervention").type == pa.bool_()
    assert schema.field("timestamp").type == pa.float32()
    cols = data.to_pydict()
    assert cols["index"] == list(range(28))
    assert cols["episode_index"] == [0] * 12 + [1] * 7 + [2] * 9
    assert cols["frame_index"] == list(range(12)) + list(range(7)) + list(range(9))
    assert np.allclose(cols["timestamp"][12:19], np.arange(7) / 20)
    meta = pq.read_table(root / "meta/episodes/chunk-000/file-000.parquet").to_pydict()
    assert meta["length"] == [12, 7, 9] and meta["tasks"] == [[TASK]] * 3
    assert meta["dataset_from_index"] == [0, 12, 19] and meta["dataset_to_index"] == [12, 19, 28]
    assert meta["data/chunk_index"] == [0, 0, 0] and meta["data/file_index"] == [0, 0, 0]
    tasks = pq.read_table(root / "meta/tasks.parquet").to_pandas()
    assert list(tasks.index) == [TASK] and list(tasks["task_index"]) == [0]
    corrections = pq.read_table(root / "meta/olaf_corrections.parquet").to_pydict()
    assert corrections["episode_index"] == [0, 2, 2] and corrections["frame_index"] == [9, 6, 6]
    assert corrections["text"] == ["Move to your left."] * 3 and corrections["timestamp"] == [0.45, 0.3, 0.3]


def test_stats_match_numpy(exported) -> None:
    root, episodes = exported
    stats = json.loads((root / "meta/stats.json").read_text())
    actions = np.concatenate([e.actions for e in episodes]).astype(np.float32).astype(np.float64)
    action = stats["action"]
    assert np.allclose(action["min"], actions.min(0)) and np.allclose(action["max"], actions.max(0))
    assert np.allclose(action["mean"], actions.mean(0)) and np.allclose(action["std"], actions.std(0))
    assert action["count"] == [28]
    # quantiles: lerobot's count-weighted mean of the episodes' quantiles
    per = [np.quantile(e.actions.astype(np.float32).astype(np.float64), 0.5, axis=0) * len(e) for e in episodes]
    assert np.allclose(action["q50"], np.sum(per, axis=0) / 28)
    assert set(action) == {"min", "max", "mean", "std", "count", *(f"q{int(q * 100):02d}" for q in QUANTILES)}
    meta = pq.read_table(root / "meta/episodes/chunk-000/file-000.parquet").to_pydict()
    assert np.allclose(meta["stats/action/mean"][1], episodes[1].actions.astype(np.float32).mean(0))
    assert meta["stats/complementary_info.is_intervention/count"] == [[12], [7], [9]]


def test_running_stats_combine_like_one_pass() -> None:
    rng = np.random.default_rng(0)
    parts = [rng.normal(size=(n, 3)) * (i + 1) for i, n in enumerate((5, 40, 13))]
    running = RunningStats()
    for part in parts:
        running.add(feature_stats(part))
    whole = np.concatenate(parts)
    result = running.result()
    assert np.allclose(result["mean"], whole.mean(0)) and np.allclose(result["std"], whole.std(0))
    image = feature_stats(rng.integers(0, 256, size=(4, 8, 8, 3), dtype=np.uint8), image=True)
    assert image["mean"].shape == (3, 1, 1) and 0 <= image["min"].min() and image["max"].max() <= 1


def test_round_trip_olaf_lerobot_olaf(exported, tmp_path: Path) -> None:
    root, episodes = exported
    report = import_lerobot(root, tmp_path / "back.hdf5")
    assert (report.episodes, report.frames, report.skipped) == (3, 28, [])
    back = [e for _, e in iter_episodes(tmp_path / "back.hdf5")]
    f32 = np.float32
    for a, b in zip(episodes, back):
        assert np.array_equal(a.actions.astype(f32), b.actions.astype(f32))
        assert np.array_equal(a.states, b.states)  # float64: relabeling restores them
        assert all(np.array_equal(a.obs[k].astype(f32), b.obs[k].astype(f32)) for k in a.obs)
        assert all(np.array_equal(a.next_obs[k].astype(f32), b.next_obs[k].astype(f32)) for k in a.obs)
        assert np.array_equal(a.action_modes, b.action_modes) and np.array_equal(a.dones, b.dones)
        assert set(a.extras) == set(b.extras)
        assert np.array_equal(a.extras["intv_labels"], b.extras["intv_labels"])
        assert np.array_equal(a.extras["relabel_status"], b.extras["relabel_status"])
        assert np.array_equal(a.extras["relabel_original_actions"].astype(f32),
                              b.extras["relabel_original_actions"].astype(f32))
        assert a.attrs == b.attrs
        for col, values in a.tables["corrections"].items():
            assert np.array_equal(values, b.tables["corrections"][col]), col
    assert back[1].tables["corrections"]["state"].shape == (0, 20)


def test_videos_are_av1_and_decode_to_the_frames(tmp_path: Path) -> None:
    av = pytest.importorskip("av")
    episodes = [_episode(6, 0, images=True), _episode(5, 1, images=True)]
    src = _dataset(tmp_path / "olaf.hdf5", episodes)
    export_lerobot(src, tmp_path / "lr", TASK, videos=True)
    info = json.loads((tmp_path / "lr/meta/info.json").read_text())
    feature = info["features"]["observation.images.agentview"]
    assert feature["dtype"] == "video" and feature["shape"] == [32, 32, 3]
    assert feature["info"]["video.codec"] == "av1" and feature["info"]["video.pix_fmt"] == "yuv420p"
    meta = pq.read_table(tmp_path / "lr/meta/episodes/chunk-000/file-000.parquet").to_pydict()
    key = "videos/observation.images.agentview"
    assert meta[f"{key}/from_timestamp"] == [0.0, 0.3] and meta[f"{key}/to_timestamp"] == [0.3, 0.55]
    with av.open(str(tmp_path / "lr/videos/observation.images.agentview/chunk-000/file-000.mp4")) as video:
        frames = [f.to_ndarray(format="rgb24") for f in video.decode(video=0)]
    assert len(frames) == 11 and frames[0].shape == (32, 32, 3)
    stats = json.loads((tmp_path / "lr/meta/stats.json").read_text())
    assert np.array(stats["observation.images.agentview"]["mean"]).shape == (3, 1, 1)


@pytest.mark.skipif(not hasattr(os, "sched_getscheduler"), reason="Linux scheduling")
def test_the_av1_encoder_leaves_the_callers_scheduling_alone(tmp_path: Path) -> None:
    """SVT-AV1 run as root moves its calling thread to SCHED_FIFO 99 (a browser started after an
    export then starved the machine); the export gives the thread its policy back."""
    pytest.importorskip("av")
    before = os.sched_getscheduler(0), os.sched_getparam(0)
    src = _dataset(tmp_path / "olaf.hdf5", [_episode(6, 0, images=True), _episode(5, 1, images=True)])
    export_lerobot(src, tmp_path / "lr", TASK, videos=True)
    import_lerobot(tmp_path / "lr", tmp_path / "back.hdf5")
    assert (os.sched_getscheduler(0), os.sched_getparam(0)) == before


def test_images_embedded_without_videos(tmp_path: Path) -> None:
    from io import BytesIO

    from PIL import Image

    episodes = [_episode(4, 0, images=True)]
    export_lerobot(_dataset(tmp_path / "olaf.hdf5", episodes), tmp_path / "lr", TASK, videos=False)
    column = pq.read_table(tmp_path / "lr/data/chunk-000/file-000.parquet").column("observation.images.agentview")
    first = np.asarray(Image.open(BytesIO(column[0].as_py()["bytes"])))
    assert np.array_equal(first, episodes[0].obs["agentview_image"][0])
    report = import_lerobot(tmp_path / "lr", tmp_path / "back.hdf5")
    assert report.skipped == []
    (_, back), = list(iter_episodes(tmp_path / "back.hdf5"))
    assert np.array_equal(back.obs["agentview_image"], episodes[0].obs["agentview_image"])  # PNG: exact
    report = import_lerobot(tmp_path / "lr", tmp_path / "low.hdf5", cameras=False)
    assert report.skipped == ["observation.images.agentview"]
    (_, low), = list(iter_episodes(tmp_path / "low.hdf5"))
    assert "agentview_image" not in low.obs


def test_bad_input_is_one_clear_error_and_out_is_never_half_written(tmp_path: Path, exported) -> None:
    root, _ = exported
    with pytest.raises(OlafError, match="already exists; pass --overwrite"):
        export_lerobot(tmp_path / "olaf.hdf5", root, TASK)
    (tmp_path / "junk.hdf5").write_bytes(b"not hdf5")
    with pytest.raises(DatasetError, match="not a readable HDF5"):
        export_lerobot(tmp_path / "junk.hdf5", tmp_path / "lr2", TASK)
    assert not (tmp_path / "lr2").exists() and not list(tmp_path.glob(".lr2*"))
    with pytest.raises(DatasetError, match="no meta/info.json"):
        import_lerobot(tmp_path, tmp_path / "x.hdf5")
    with pytest.raises(DatasetError, match="not a folder"):
        import_lerobot(tmp_path / "olaf.hdf5", tmp_path / "x.hdf5")
    info = json.loads((root / "meta/info.json").read_text())
    info["codebase_version"] = "v2.1"
    (root / "meta/info.json").write_text(json.dumps(info))
    with pytest.raises(DatasetError, match="'v2.1'; olaf reads v3.0"):
        import_lerobot(root, tmp_path / "x.hdf5")
    info["codebase_version"] = "v3.0"
    info["features"]["action"]["shape"] = [6]
    (root / "meta/info.json").write_text(json.dumps(info))
    with pytest.raises(DatasetError, match="olaf's action is 7 floats"):
        import_lerobot(root, tmp_path / "x.hdf5")
    assert not (tmp_path / "x.hdf5").exists()


def test_an_interrupted_export_leaves_no_out(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from olaf.data import lerobot

    src = _dataset(tmp_path / "olaf.hdf5", [_episode(5, 0), _episode(5, 1)])
    calls = []

    def boom(done: int, total: int) -> None:
        calls.append(done)
        if done == 1:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        lerobot.export_lerobot(src, tmp_path / "lr", TASK, progress=boom)
    assert calls == [1] and not (tmp_path / "lr").exists() and not list(tmp_path.glob(".lr*"))


@pytest.mark.parametrize("flag", ["complementary_info.is_intervention", "intervention"])
def test_a_human_in_the_loop_recording_imports_with_its_intervention_flags(tmp_path: Path, flag: str) -> None:
    """A folder recorded with lerobot's human-in-the-loop tools (no olaf columns; the flag named as
    lerobot 0.4.4 names it, or as olaf's exports did before 2026-12-18): who acted becomes the
    action modes and intervention labels; there are no simulator states."""
    root = tmp_path / "dagger"
    (root / "meta/episodes/chunk-000").mkdir(parents=True)
    (root / "data/chunk-000").mkdir(parents=True)
    features = {"observation.state": {"dtype": "float32", "shape": [6], "names": None},
                "action": {"dtype": "float32", "shape": [7], "names": None},
                flag: {"dtype": "bool", "shape": [1], "names": None},
                **{k: {"dtype": "int64", "shape": [1], "names": None}
                   for k in ("frame_index", "episode_index", "index", "task_index")}}
    (root / "meta/info.json").write_text(json.dumps({"codebase_version": "v3.0", "fps": 30, "features": features,
                                                     "total_episodes": 1, "robot_type": "so100"}))
    n = 5
    pq.write_table(pa.table({"observation.state": [[0.1] * 6] * n, "action": [[0.0] * 7] * n,
                             flag: [False, False, True, True, False], "frame_index": list(range(n)),
                             "episode_index": [0] * n, "index": list(range(n)), "task_index": [0] * n}),
                   root / "data/chunk-000/file-000.parquet")
    pq.write_table(pa.table({"episode_index": [0], "length": [n]}), root / "meta/episodes/chunk-000/file-000.parquet")
    import_lerobot(root, tmp_path / "d.hdf5")
    (_, episode), = list(iter_episodes(tmp_path / "d.hdf5"))
    assert episode.action_modes.tolist() == [0, 0, 1, 1, 0]
    assert episode.extras["intv_labels"].tolist() == [0, 0, 1, 1, 0]
    assert episode.states.shape == (n, 0) and episode.obs["state"].shape == (n, 6)


def test_the_intervention_flag_has_lerobots_name(exported) -> None:
    """lerobot 0.4.4 records "a person acted" as complementary_info.is_intervention (HIL-SERL)."""
    root, episodes = exported
    info = json.loads((root / "meta/info.json").read_text())
    assert info["features"]["complementary_info.is_intervention"] == {"dtype": "bool", "shape": [1], "names": None}
    assert "intervention" not in info["features"]
    data = pq.read_table(root / "data/chunk-000/file-000.parquet").to_pydict()
    want = np.concatenate([e.action_modes == int(ActionMode.INTERVENTION) for e in episodes])
    assert data["complementary_info.is_intervention"] == want.tolist() and "intervention" not in data


def test_a_stop_that_ends_the_episode_joins_on_a_frame_that_exists(tmp_path: Path) -> None:
    """A correction of a stop at the episode's end (step == T) points at the last frame, and keeps its
    true step in its own column, which the import restores exactly."""
    last = _episode(6, 0)
    last.tables["corrections"]["step"] = np.array([6], dtype=np.int64)
    src = _dataset(tmp_path / "olaf.hdf5", [_episode(5, 1), last])
    export_lerobot(src, tmp_path / "lr", TASK, videos=False)
    corrections = pq.read_table(tmp_path / "lr/meta/olaf_corrections.parquet").to_pydict()
    data = pq.read_table(tmp_path / "lr/data/chunk-000/file-000.parquet").to_pydict()
    frames = set(zip(data["episode_index"], data["frame_index"]))
    pairs = list(zip(corrections["episode_index"], corrections["frame_index"]))
    assert pairs == [(0, 2), (1, 5)] and all(pair in frames for pair in pairs)
    assert corrections["step"] == [2, 6]
    import_lerobot(tmp_path / "lr", tmp_path / "back.hdf5")
    back = [e for _, e in iter_episodes(tmp_path / "back.hdf5")]
    assert back[1].tables["corrections"]["step"].tolist() == [6]
    assert back[0].tables["corrections"]["step"].tolist() == [2]


def _foreign(root: Path, n: int = 6, episodes: int = 2, fps: int = 30, camera: str | None = None,
             break_data: str | None = None) -> Path:
    """A folder as lerobot's LeRobotDataset.create + add_frame + save_episode + finalize writes it:
    no olaf columns, two tasks, and optionally one camera (``"video"``: AV1 MP4, ``"image"``: PNG)."""
    (root / "meta/episodes/chunk-000").mkdir(parents=True)
    (root / "data/chunk-000").mkdir(parents=True)
    features = {"observation.state": {"dtype": "float32", "shape": [6], "names": None},
                "action": {"dtype": "float32", "shape": [7], "names": None},
                **{k: {"dtype": "int64", "shape": [1], "names": None}
                   for k in ("frame_index", "episode_index", "index", "task_index")},
                "timestamp": {"dtype": "float32", "shape": [1], "names": None}}
    total = n * episodes
    rng = np.random.default_rng(0)
    # smooth pictures (a lossy codec keeps them close), different in every frame
    yy, xx = np.mgrid[0:32, 0:32]
    frames = np.stack([np.stack([(xx * 8 + 5 * t) % 256, (yy * 8 + 3 * t) % 256, np.full_like(xx, 40 * (t % 6))], -1)
                       for t in range(total)]).astype(np.uint8)
    columns = {"observation.state": rng.normal(size=(total, 6)).astype(np.float32).tolist(),
               "action": rng.uniform(-1, 1, size=(total, 7)).astype(np.float32).tolist(),
               "frame_index": [i % n for i in range(total)], "episode_index": [i // n for i in range(total)],
               "index": list(range(total)), "task_index": [(i // n) % 2 for i in range(total)],
               "timestamp": [float(np.float32((i % n) / fps)) for i in range(total)]}
    meta = {"episode_index": list(range(episodes)), "length": [n] * episodes,
            "tasks": [[["pick the cube", "stack the cubes"][e % 2]] for e in range(episodes)],
            "dataset_from_index": [e * n for e in range(episodes)],
            "dataset_to_index": [(e + 1) * n for e in range(episodes)]}
    if camera == "image":
        from io import BytesIO

        from PIL import Image

        features["observation.images.front"] = {"dtype": "image", "shape": [32, 32, 3],
                                                "names": ["height", "width", "channels"]}
        pngs = []
        for frame in frames:
            buffer = BytesIO()
            Image.fromarray(frame).save(buffer, format="PNG")
            pngs.append({"bytes": buffer.getvalue(), "path": None})
        columns["observation.images.front"] = pngs
    elif camera == "video":
        import av

        features["observation.images.front"] = {"dtype": "video", "shape": [32, 32, 3],
                                                "names": ["height", "width", "channels"]}
        path = root / "videos/observation.images.front/chunk-000/file-000.mp4"
        path.parent.mkdir(parents=True)
        scheduling = os.sched_getscheduler(0), os.sched_getparam(0)  # SVT-AV1 as root changes it
        with av.open(str(path), "w") as container:
            stream = container.add_stream("libsvtav1", rate=fps, options={"g": "2", "crf": "30"})
            stream.pix_fmt, stream.height, stream.width = "yuv420p", 32, 32
            for i, frame in enumerate(frames):
                video_frame = av.VideoFrame.from_ndarray(frame, format="rgb24")
                video_frame.pts = i
                for packet in stream.encode(video_frame):
                    container.mux(packet)
            for packet in stream.encode():
                container.mux(packet)
        os.sched_setscheduler(0, *scheduling)
        key = "videos/observation.images.front"
        meta.update({f"{key}/chunk_index": [0] * episodes, f"{key}/file_index": [0] * episodes,
                     f"{key}/from_timestamp": [e * n / fps for e in range(episodes)],
                     f"{key}/to_timestamp": [(e + 1) * n / fps for e in range(episodes)]})
    info = {"codebase_version": "v3.0", "fps": fps, "features": features, "total_episodes": episodes,
            "total_frames": total, "robot_type": "so100", "data_path": DATA_PATH_TEMPLATE,
            "video_path": "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"}
    (root / "meta/info.json").write_text(json.dumps(info))
    import pandas as pd

    pd.DataFrame({"task_index": [0, 1]}, index=pd.Index(["pick the cube", "stack the cubes"])).to_parquet(
        root / "meta/tasks.parquet")
    data_file = root / "data/chunk-000/file-000.parquet"
    if break_data != "missing":
        pq.write_table(pa.table(columns), data_file)
    if break_data == "corrupt":
        data_file.write_bytes(data_file.read_bytes()[:100])
    pq.write_table(pa.table(meta), root / "meta/episodes/chunk-000/file-000.parquet")
    np.save(root.parent / f"{root.name}_frames.npy", frames)
    return root


DATA_PATH_TEMPLATE = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"


def test_a_lerobot_made_dataset_keeps_its_task_text_and_fps(tmp_path: Path) -> None:
    import h5py

    import_lerobot(_foreign(tmp_path / "lr"), tmp_path / "d.hdf5")
    with h5py.File(tmp_path / "d.hdf5") as f:
        assert int(f["data"].attrs["fps"]) == 30
    episodes = [e for _, e in iter_episodes(tmp_path / "d.hdf5")]
    assert [e.attrs["tasks"] for e in episodes] == [["pick the cube"], ["stack the cubes"]]


@pytest.mark.parametrize("kind", ["image", "video"])
def test_a_lerobot_made_dataset_keeps_its_camera(tmp_path: Path, kind: str) -> None:
    if kind == "video":
        pytest.importorskip("av")
    report = import_lerobot(_foreign(tmp_path / "lr", camera=kind), tmp_path / "d.hdf5")
    assert report.skipped == []
    frames = np.load(tmp_path / "lr_frames.npy")
    got = np.concatenate([e.obs["front_image"] for _, e in iter_episodes(tmp_path / "d.hdf5")])
    assert got.dtype == np.uint8 and got.shape == frames.shape
    error = np.abs(got.astype(float) - frames).mean(axis=(1, 2, 3))
    if kind == "image":
        assert error.max() == 0  # PNG: exact
    else:
        assert error.max() < 12, error  # AV1 at crf 30: close, and each frame is its own (not a neighbour's)
        assert all(error[i] < np.abs(got[i].astype(float) - frames[i + 1]).mean() for i in range(len(frames) - 1))


def test_imported_lerobot_data_trains_with_default_settings(tmp_path: Path) -> None:
    """``olaf import-lerobot`` then ``olaf train --data`` with no --set: training uses the
    observations the imported file has."""
    from olaf.train import TrainConfig, train

    import_lerobot(_foreign(tmp_path / "lr"), tmp_path / "d.hdf5")
    config = TrainConfig(data=[str(tmp_path / "d.hdf5")], policy="mlp-gmm", epochs=1, steps_per_epoch=2)
    metrics = train(config, tmp_path / "run", progress=False)
    assert np.isfinite(metrics["epochs"][-1]["loss"])
    payload = json.loads((tmp_path / "run/config.json").read_text())
    assert payload["policy_overrides"] == {}


def test_keys_that_do_not_match_say_what_to_pass(tmp_path: Path) -> None:
    from olaf.data.sequence import SequenceDataset

    import_lerobot(_foreign(tmp_path / "lr"), tmp_path / "d.hdf5")
    with pytest.raises(DatasetError) as caught:
        SequenceDataset([tmp_path / "d.hdf5"], ["robot0_eef_pos", "object"], 1)
    assert """--set 'obs_keys=["state"]'""" in str(caught.value)


@pytest.mark.parametrize("damage", ["missing", "corrupt"])
def test_a_failed_import_leaves_no_file_behind(tmp_path: Path, damage: str) -> None:
    root = _foreign(tmp_path / "lr", break_data=damage)
    with pytest.raises(DatasetError) as caught:
        import_lerobot(root, tmp_path / "d.hdf5")
    if damage == "corrupt":
        assert str(root / "data/chunk-000/file-000.parquet") in str(caught.value)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["lr", "lr_frames.npy"]  # no file, no temporary
    _foreign(tmp_path / "ok")
    import_lerobot(tmp_path / "ok", tmp_path / "d.hdf5")  # a retry needs no --overwrite


def test_an_interrupted_import_leaves_no_file_and_keeps_the_old_one(exported, tmp_path: Path) -> None:
    root, _ = exported
    out = tmp_path / "back.hdf5"
    out.write_bytes(b"the previous import")

    def boom(done: int, total: int) -> None:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        import_lerobot(root, out, overwrite=True, progress=boom)
    assert out.read_bytes() == b"the previous import"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".back")]
