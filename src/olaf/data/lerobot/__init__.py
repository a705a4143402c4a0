"""olaf datasets as LeRobotDataset v3.0 folders, and back.

The layout is the one lerobot's ``LeRobotDataset.create`` + ``add_frame`` + ``save_episode`` +
``finalize`` write (lerobot 0.4.4, ``CODEBASE_VERSION = "v3.0"``)::

    meta/info.json                      codebase_version, fps, features, totals, path templates
    meta/stats.json                     per feature: min, max, mean, std, count, q01 q10 q50 q90 q99
    meta/tasks.parquet                  task text (the index) -> task_index
    meta/episodes/chunk-000/file-000.parquet   one row per episode: length, from/to indices,
                                        data and video file indices, video timestamps, stats/...
    data/chunk-000/file-000.parquet     one row per frame
    videos/<key>/chunk-000/file-000.mp4 each camera, episodes one after another (AV1, yuv420p)

The mapping: low-dim observations -> ``observation.state`` (float32, named ``key[i]``), each
camera -> ``observation.images.<camera>``, ``actions`` -> ``action`` (float32), rewards and dones
-> ``next.reward`` / ``next.done``; olaf's per-step labels -> ``action_mode`` and ``intv_label``
(int: -1 demo, 0 robot, 1 intervention, -10 pre-intervention) and lerobot's bool
``complementary_info.is_intervention``; a relabeled dataset's ``relabel_status``,
``relabel_candidate`` and ``relabel_original_actions`` (so a relabel can be undone); the simulator
state -> ``sim_state`` (float64 on disk, exact: relabeling restores it). Each stop's correction
(text, kind, step, ...) and every other per-episode table -> ``meta/olaf_<table>.parquet`` (one
row per stop, with ``episode_index`` and the ``frame_index`` / ``timestamp`` of the frame it
joins to: the stop's ``step``, or the last frame for a stop that ends the episode; ``step`` keeps
the true value). Episode attributes, the final ``next_obs`` and the dataset's ``env_args`` ->
``olaf/...`` columns and the ``olaf`` entry of info.json, which lerobot ignores. lerobot 0.4.4 has
no language columns, so the corrections are not written as ``language_events``.

Modules: :mod:`.format` (paths, names, info.json), :mod:`.stats` (lerobot's statistics),
:mod:`.video` (AV1 encode and decode), :mod:`.export` and :mod:`.importer`.
"""

from olaf.data.lerobot.export import ExportReport, export_lerobot
from olaf.data.lerobot.format import CODEBASE_VERSION, DEFAULT_FPS, INTERVENTION_FEATURE, read_info
from olaf.data.lerobot.importer import ImportReport, import_lerobot
from olaf.data.lerobot.stats import QUANTILES, RunningStats, feature_stats

__all__ = ["CODEBASE_VERSION", "DEFAULT_FPS", "INTERVENTION_FEATURE", "QUANTILES", "ExportReport", "ImportReport",
           "RunningStats", "export_lerobot", "feature_stats", "import_lerobot", "read_info"]
