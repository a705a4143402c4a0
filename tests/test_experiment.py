"""The experiment runner: configs, the plan, a tiny grid end to end, resuming, Ray."""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from olaf.errors import OlafError
from olaf.experiments.config import PRESETS, ExperimentConfig, load_config, slug
from olaf.experiments.plan import plan
from olaf.experiments.provenance import machine as this_machine
from olaf.experiments.provenance import numerics
from olaf.experiments.report import machines
from olaf.experiments.runner import run_experiment
from olaf.policies.base import Normalization
from olaf.policies.checkpoint import build_policy, save_checkpoint, weights_fingerprint


def test_every_preset_loads() -> None:
    for name in PRESETS:
        config = load_config(name)
        assert config.methods and config.tasks


@pytest.fixture(scope="module")
def benchmark_configs() -> list[tuple[Path, ExperimentConfig]]:
    root = Path(__file__).parents[1] / "benchmarks"
    # a config is a JSON file in a question's folder; results/ holds archives, "_" files are bases
    paths = sorted(p for p in root.glob("*/*.json") if p.parent.name != "results" and not p.name.startswith("_"))
    assert paths, "no configs under benchmarks/"
    return [(path, load_config(str(path))) for path in paths]


def test_every_benchmark_config_loads_and_plans(benchmark_configs: list[tuple[Path, ExperimentConfig]]) -> None:
    for path, config in benchmark_configs:
        assert config.methods and config.tasks, path.name
        assert any(s.kind == "cell" for s in plan(config)), path.name


def test_no_test_config_runs_a_development_seed(benchmark_configs: list[tuple[Path, ExperimentConfig]]) -> None:
    """RESULTS calls seeds 'test seeds that no choice looked at': a config that is not a development
    one (benchmarks/development/) must not run a pipeline seed any development config of the same task ran."""
    dev: dict[str, set[int]] = {}
    for path, config in benchmark_configs:
        if path.parent.name == "development":
            for task in config.tasks:
                dev.setdefault(task, set()).update(config.seeds)
    assert dev, "no development configs found"
    for path, config in benchmark_configs:
        if path.parent.name != "development":
            for task in config.tasks:
                shared = dev.get(task, set()) & set(config.seeds)
                assert not shared, f"{path.name} runs development seeds {sorted(shared)} on {task}"


def test_no_config_reruns_a_read_test_seed(benchmark_configs: list[tuple[Path, ExperimentConfig]]) -> None:
    """Test seeds whose data was read (benchmarks/read_seeds.json) are run by the configs that read
    them and no other, so no later choice is tested on them as if they were fresh."""
    import json

    read = json.loads((Path(__file__).parents[1] / "benchmarks" / "read_seeds.json").read_text())["seeds"]
    names = {path.name for path, _ in benchmark_configs}
    for entry in read:
        assert set(entry["read_by"]) <= names, f"read_seeds.json names configs that do not exist: {entry['read_by']}"
        for path, config in benchmark_configs:
            shared = set(entry["seeds"]) & set(config.seeds) if entry["task"] in config.tasks else set()
            assert not shared or path.name in entry["read_by"], (
                f"{path.name} runs {entry['task']} seeds {sorted(shared)}, read by {entry['read_by']}")


def test_table1_plan_shares_interactions_between_methods() -> None:
    config = load_config("table1")
    stages = plan(config)
    pretrain, interact, relabel, cells = ([s for s in stages if s.kind == kind]
                                          for kind in ("pretrain", "interact", "relabel", "cell"))
    per_seed = len(config.tasks) * len(config.seeds)
    assert len(pretrain) == per_seed
    assert len(interact) == 2 * per_seed  # long and short feedback, shared by all methods
    assert len(cells) == len(config.methods) * per_seed
    keys = {s.key for s in relabel}
    assert any("nofb" in k for k in keys) and any("oracle" in k for k in keys)
    assert all(s.job.interactions in {i.key for i in interact} for s in relabel)
    # every dependency comes earlier in the plan, and a cell waits for its own data only
    seen: set[str] = set()
    for stage in stages:
        assert set(stage.deps) <= seen, stage.label
        seen.add(stage.label)
    olaf_long = next(c for c in cells if c.key == "olaf-long-feedback" and c.seed == 1)
    assert olaf_long.deps[-1].startswith("relabel can/seed1/interact_long__relabel_embedded")


def test_a_failed_stage_holds_back_only_what_needs_it(tmp_path: Path) -> None:
    from olaf.experiments.executors import LocalExecutor
    from olaf.experiments.plan import Stage

    ran: list[str] = []

    def fake(config: dict, out: str, job: Stage, progress: bool, rollouts) -> dict:
        ran.append(job.key)
        if job.key == "bad":
            raise RuntimeError("boom")
        return {"stage": job.label}

    a = Stage("pretrain", "can", 0, "bad")
    b = Stage("cell", "can", 0, "needs-bad", deps=(a.label,))
    c = Stage("pretrain", "can", 1, "fine")
    d = Stage("cell", "can", 1, "needs-fine", deps=(c.label,))
    with pytest.raises(OlafError, match=r"(?s)2 job\(s\) failed.*bad: RuntimeError: boom.*needs-bad: not started"):
        LocalExecutor(workers=1).run(fake, {}, str(tmp_path), [a, b, c, d], progress=False)
    assert ran == ["bad", "fine", "needs-fine"]


def test_a_worker_job_shows_its_own_progress_line(tmp_path: Path) -> None:
    """A job in a worker runs its progress bars into its log; its latest bar line is what the parent
    shows under the jobs bar, while it runs."""
    from tqdm import tqdm

    from olaf.experiments import executors
    from olaf.experiments.plan import Stage

    job = Stage("pretrain", "can", 3, "pretrain")
    status = tmp_path / f"{executors.status_name(job.label)}.status"
    seen: list[str] = []

    def fake(config: dict, out: str, job: Stage, progress: bool, rollouts) -> dict:
        assert progress  # a worker's bars run (into its stream), whatever the parent passed
        for _ in tqdm(range(4), desc="train epochs", disable=not progress, mininterval=0):
            time.sleep(executors.STATUS_INTERVAL + 0.05)
            seen.append(status.read_text())
        print("a warning the job printed", file=sys.stderr)
        return {"stage": job.label}

    stderr = sys.stderr
    assert executors._guarded(fake, {}, str(tmp_path), job, False, None, str(tmp_path)) == {"stage": job.label}
    assert sys.stderr is stderr and not status.exists()  # restored; the status goes with the job
    assert seen[0].startswith("train epochs:") and "1/4" in seen[1] and "3/4" in seen[-1], seen
    log = (tmp_path / f"{executors.status_name(job.label)}.log").read_text()
    assert "4/4" in log and "a warning the job printed" in log  # nothing the job wrote is lost

    scheduler = executors._Scheduler([], 2, progress=True)
    status.write_text("eval can: 12/50")
    scheduler.show([job], tmp_path)
    assert scheduler.lines[0].desc == "  pretrain can/seed3/pretrain: eval can: 12/50"
    scheduler.finish()


def test_config_errors_name_the_problem(tmp_path: Path) -> None:
    with pytest.raises(OlafError, match="not a preset"):
        load_config(str(tmp_path / "missing.json"))
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(OlafError, match="not valid JSON"):
        load_config(str(bad))
    with pytest.raises(OlafError, match="unknown ExperimentConfig keys.*'sedes'"):
        load_config("tiny", {"sedes": [1]})
    with pytest.raises(OlafError, match="unknown task 'cann'"):
        load_config("tiny", {"tasks": ["cann"]})
    for methods in ([5], {"a": 1}, "BC"):
        with pytest.raises(OlafError, match="methods must be a list of objects"):
            load_config("tiny", {"methods": methods})
    base = tmp_path / "base.json"
    base.write_text("[1, 2]")
    child = tmp_path / "child.json"
    child.write_text('{"extends": "base.json"}')
    with pytest.raises(OlafError, match="base.json: a config is a JSON object of settings, got a JSON list"):
        load_config(str(child))
    child.write_text('{"extends": "missing.json"}')
    with pytest.raises(OlafError, match="extends 'missing.json', which is not a file"):
        load_config(str(child))
    child.write_text('{"extends": "child.json"}')
    with pytest.raises(OlafError, match="'extends' loops back to itself"):
        load_config(str(child))
    with pytest.raises(OlafError, match="llm-gives.*needs an LLM.*openai"):
        load_config("table4", {"critic": "embedded"})
    with pytest.raises(OlafError, match="method names must be distinct"):
        load_config("tiny", {"methods": [{"name": "A"}, {"name": "a"}]})
    with pytest.raises(OlafError, match="unknown weighting scheme 'sirus'"):
        load_config("tiny", {"methods": [{"name": "A", "scheme": "sirus"}]})
    with pytest.raises(OlafError, match="reasons.k must be a non-empty line"):
        load_config("tiny", {"reasons": {"k": " "}})
    with pytest.raises(OlafError, match="user: unknown SimulatedUserConfig keys.*'refrence'"):
        load_config("tiny", {"user": {"refrence": "teacher"}})
    with pytest.raises(OlafError, match="user: reference must be one of"):
        load_config("tiny", {"user": {"reference": "oracle"}})
    with pytest.raises(OlafError, match="user: feedback is set per method"):
        load_config("tiny", {"user": {"feedback": "short"}})
    with pytest.raises(OlafError, match="pretrain.demos: the number of demos M is the top-level 'demos'"):
        load_config("tiny", {"pretrain": {"demos": 50}})
    with pytest.raises(OlafError, match=r"pretrain: unknown setting\(s\) \['nois'\]; known: noise, jitter"):
        load_config("tiny", {"pretrain": {"nois": 0.5}})
    with pytest.raises(OlafError, match="pretrain.noise must be a number >= 0, got -0.1"):
        load_config("tiny", {"pretrain": {"noise": -0.1}})
    with pytest.raises(OlafError, match="pretrain.policy must be a registered policy, got 'mlp'"):
        load_config("tiny", {"pretrain": {"policy": "mlp"}})
    with pytest.raises(OlafError, match="pretrain.epochs must be an integer >= 1, got 2.5"):
        load_config("tiny", {"pretrain": {"epochs": 2.5}})


def test_pretraining_gets_the_configs_settings_beside_m(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import olaf.pretrain
    from olaf.evaluate import Rollouts
    from olaf.experiments.layout import Layout
    from olaf.experiments.plan import Stage
    from olaf.experiments.stages import StageContext, pretrain_stage

    seen: dict = {}

    def fake_pretrain(task: str, out: Path, **kwargs: object) -> dict:
        seen.update(kwargs, task=task)
        # the stage fingerprints the policy the pretraining wrote, so the stand-in writes a real one
        policy = build_policy("mlp-gmm", {"obs_keys": ["robot0_eef_pos"], "hidden": [8]}, {"robot0_eef_pos": (3,)},
                              Normalization({"robot0_eef_pos": ([0.0] * 3, [1.0] * 3)}))
        (out / "policy").mkdir(parents=True, exist_ok=True)
        save_checkpoint(out / "policy" / "last.pt", policy, task, {})
        return {"last_success_rate": 0.5, "evals": []}

    monkeypatch.setattr(olaf.pretrain, "pretrain", fake_pretrain)
    config = load_config("tiny", {"demos": 50, "pretrain": {"noise": 0.6, "jitter": 0.02}})
    ctx = StageContext(config, Layout(tmp_path), Rollouts())
    stage = Stage("pretrain", "can", 0, "pretrain")
    done = pretrain_stage(ctx, stage)
    assert done["weights_fingerprint"] == weights_fingerprint(Layout(tmp_path).pretrained_policy("can", 0))
    assert seen["task"] == "can" and seen["demos"] == 50 and seen["noise"] == 0.6 and seen["jitter"] == 0.02
    seen.clear()
    pretrain_stage(StageContext(load_config("tiny"), Layout(tmp_path), Rollouts()), stage)
    assert seen["demos"] == 3 and "noise" not in seen  # the tiny preset's M, the task's calibrated noise


def test_cells_retrain_the_experiments_own_pretraining_policy_or_the_one_retrain_names(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import olaf.train
    from olaf.evaluate import Rollouts
    from olaf.experiments.layout import Layout
    from olaf.experiments.stages import StageContext, _train

    seen: list = []
    monkeypatch.setattr(olaf.train, "train", lambda config, out, **kwargs: seen.append(config) or {})

    def retrained(overrides: dict) -> object:
        config = load_config("tiny", overrides)
        _train(StageContext(config, Layout(tmp_path), Rollouts()), "can", 0, config.methods[0], ["d.hdf5"],
               tmp_path / "cell", None)
        return seen[-1]

    task = retrained({})
    assert (task.policy, task.preset) == ("mlp-gmm", "cpu")  # the task's calibrated pretraining policy
    # an experiment that pretrains a transformer retrains a transformer, on its own schedule
    own = retrained({"pretrain": {"policy": "transformer-gmm", "steps_per_epoch": 7}, "retrain": {"epochs": 2}})
    assert (own.policy, own.steps_per_epoch, own.epochs) == ("transformer-gmm", 7, 2)
    other = retrained({"retrain": {"policy": "transformer-gmm", "epochs": 2}})  # pretrained mlp, retrained transformer
    assert (other.policy, other.preset) == ("transformer-gmm", "cpu")
    assert other.policy_config().embed_dim == 256
    from olaf.seeds import VALIDATION_SEED_BASE

    chosen = load_config("tiny", {"retrain": {"select": "last", "test_n": 10}})
    assert chosen.train_config("can", ["d.hdf5"], 0).eval_every == 0  # "last": no validation rollouts
    forced = chosen.train_config("can", ["d.hdf5"], 0, select="validation")  # a caller's own checkpoint rule
    assert forced.eval_seed == VALIDATION_SEED_BASE and forced.eval_every == chosen.retrain.eval_every
    paper_sized = retrained({"retrain": {"preset": "gpu"}})  # the pretrained architecture at another preset
    assert (paper_sized.policy, paper_sized.preset) == ("mlp-gmm", "gpu")
    with pytest.raises(OlafError, match="retrain.policy: unknown policy 'mlp'; known: mlp-gmm, transformer-gmm"):
        load_config("tiny", {"retrain": {"policy": "mlp"}})
    with pytest.raises(OlafError, match=r"tiny: retrain.preset for the retrained transformer-gmm: unknown preset 'bi"):
        load_config("tiny", {"retrain": {"policy": "transformer-gmm", "preset": "big"}})
    with pytest.raises(OlafError, match="retrain.policy, retrain.preset and retrain.settings retrain from scratch"):
        load_config("tiny", {"retrain": {"policy": "transformer-gmm", "init": "pretrained"}})
    # one setting replaced on top of the retrained architecture's preset, the others the preset's
    faster = retrained({"retrain": {"policy": "transformer-gmm", "settings": {"lr": 3e-4}}})
    assert faster.policy_config().lr == 3e-4 and faster.policy_config().embed_dim == 256
    assert retrained({"retrain": {"settings": {"lr": 3e-4}}}).policy_config().lr == 3e-4  # the task's mlp
    with pytest.raises(OlafError, match=r"tiny: retrain.settings for the retrained transformer-gmm: .*lrr"):
        load_config("tiny", {"retrain": {"policy": "transformer-gmm", "settings": {"lrr": 3e-4}}})
    with pytest.raises(OlafError, match="retrain.settings retrain from scratch"):
        load_config("tiny", {"retrain": {"settings": {"lr": 3e-4}, "init": "pretrained"}})
    with pytest.raises(OlafError, match=r"retrain.settings must map policy settings to values.*'lr=3e-4'"):
        load_config("tiny", {"retrain": {"settings": "lr=3e-4"}})
    with pytest.raises(OlafError, match=r"tiny: retrain.settings for the retrained policy: "):
        load_config("tiny", {"retrain": {"settings": {"lr": "fast"}}})
    with pytest.raises(OlafError, match=r"tiny: retrain.preset for the retrained transformer-gmm: unknown preset"):
        load_config("tiny", {"retrain": {"policy": "transformer-gmm", "preset": "big", "settings": {"lr": 3e-4}}})



def test_the_page_retrains_the_taught_policys_architecture_unless_told_another(can_policy: Path) -> None:
    from olaf.retrain import retrain_config

    like = retrain_config("can", ["d.hdf5"], like=can_policy)
    assert like.policy == "mlp-gmm" and like.policy_overrides  # the checkpoint's own settings
    other = retrain_config("can", ["d.hdf5"], like=can_policy, policy="transformer-gmm")
    # none of the mlp's settings: the transformer's preset, at its default recipe's rate (ema-long: 3 x 1e-4)
    assert other.policy == "transformer-gmm" and other.policy_overrides == {"lr": 3e-4}
    assert retrain_config("can", ["d.hdf5"], like=can_policy, preset="gpu").policy_overrides == {}


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("experiment") / "tiny"
    results = run_experiment(load_config("tiny"), out, workers=2, progress=False)
    return out, results


def test_tiny_grid_runs_end_to_end_and_writes_its_tables(tiny_run: tuple[Path, dict]) -> None:
    out, results = tiny_run
    assert not results["missing"]
    config = json.loads((out / "config.json").read_text())
    assert config["name"] == "tiny"
    table = (out / "results.md").read_text()
    for row in ("| Pretrained policy |", "| BC (self-imitation) |", "| OLAF (long feedback) |"):
        assert row in table
    assert (out / "curves_can.png").read_bytes()[:4] == b"\x89PNG"
    paired = table.split("Paired by seed")[1].split("Per seed")[0]
    cells = {c["method"]: c["best_success_rate"] for c in results["cells"]}
    gap = 100 * (cells["OLAF (long feedback)"] - cells["BC (self-imitation)"])
    assert f"| OLAF (long feedback) | {gap:+.1f} ± 0.0 (1 seeds) |" in paired
    cells = {c["method"]: c for c in results["cells"]}
    assert set(cells) == {"BC (self-imitation)", "OLAF (long feedback)"}
    for cell in cells.values():
        assert [p[0] for p in cell["curve"]] == [1, 2]  # evaluated every epoch
        assert 0.0 <= cell["best_success_rate"] <= 1.0
        assert cell["rollouts"] == "processes x1"
    # both methods train on the same demos + interactions; OLAF's pre-intervention steps relabeled
    assert cells["BC (self-imitation)"]["data"] == cells["OLAF (long feedback)"]["data"]
    relabeled = next(d for d in results["data"] if "relabel" in d["key"])
    assert relabeled["relabeled_steps"] > 0 and relabeled["failed_stops"] == 0
    # the critic's cost per stop is printed with it (Table V compares it between Basic and Full)
    per_stop = relabeled["seconds"] / relabeled["stops"]
    assert f"calls per stop {relabeled['critic_calls'] / relabeled['stops']:.2f}" in table
    assert f"seconds per stop {per_stop:.2f}" in table
    marker = out / "can" / "seed0" / "olaf-long-feedback.done.json"
    assert json.loads(marker.read_text())["best_epoch"] in (1, 2)


def test_rerun_skips_finished_jobs_and_refuses_another_config(tiny_run: tuple[Path, dict]) -> None:
    out, results = tiny_run
    markers = sorted(out.rglob("*.done.json"))
    stamps = {p: p.stat().st_mtime_ns for p in markers}
    start = time.time()
    again = run_experiment(load_config("tiny"), out, workers=1, progress=False)
    assert time.time() - start < 30
    assert {p: p.stat().st_mtime_ns for p in markers} == stamps  # nothing recomputed
    assert again["summary"] == results["summary"]
    runs = json.loads((out / "runs.json").read_text())
    assert len(runs) >= 2 and again["runs"] == len(runs)  # wall time adds up over resumed runs
    assert abs(again["wall_seconds"] - sum(r["seconds"] for r in runs)) < 1e-6
    assert f"over {len(runs)} run(s)" in (out / "results.md").read_text()
    machine = runs[-1]["machine"]  # where each run ran, so a rerun elsewhere that disagrees can be told apart
    import torch

    assert machine["torch_cpu_capability"] == torch.backends.cpu.get_cpu_capability()
    assert machine["packages"]["torch"] == torch.__version__ and machine["cores"] == os.cpu_count()
    assert machine["olaf"] is None or len(machine["olaf"]["commit"]) == 40
    said = (out / "results.md").read_text()  # the family-model-stepping's place is the fixture test's below
    assert f"Ran on: {machine['cpu']}" in said and f"({machine['torch_cpu_capability']}, " in said
    assert machine["numerics"] == numerics()  # what else decides the floats (the test below reads it)
    pretrained = json.loads((out / "can" / "seed0" / "pretrain.done.json").read_text())
    assert pretrained["weights_fingerprint"] == weights_fingerprint(out / "can" / "seed0" / "pretrain" / "policy")
    with pytest.raises(OlafError, match="different experiment.*interactions"):
        run_experiment(load_config("tiny", {"interactions": 4}), out, progress=False)
    # a folder written before a config key existed (here: reasons) resumes; the key at its default
    saved = json.loads((out / "config.json").read_text())
    del saved["reasons"]
    (out / "config.json").write_text(json.dumps(saved))
    run_experiment(load_config("tiny"), out, workers=1, progress=False)
    # reasons given are a difference, and they are printed with the tables
    with pytest.raises(OlafError, match=r"different experiment \(keys \['reasons'\]"):
        run_experiment(load_config("tiny", {"reasons": {"k": "the paper's"}}), out, progress=False)


def test_a_run_records_what_besides_the_code_decides_its_floats(tmp_path: Path,
                                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    cpuinfo = tmp_path / "cpuinfo"
    cpuinfo.write_text("processor\t: 0\nvendor_id\t: GenuineIntel\ncpu family\t: 6\nmodel name\t: Some Xeon\n"
                       "model\t\t: 143\nstepping\t: 8\nflags\t\t: fpu sse2 fma avx avx2 avx512bw\n\n"
                       "processor\t: 1\nvendor_id\t: GenuineIntel\n")
    monkeypatch.setenv("MKL_CBWR", "COMPATIBLE")
    monkeypatch.delenv("ATEN_CPU_CAPABILITY", raising=False)
    found = numerics(cpuinfo)
    assert found["cpu_vendor"] == "GenuineIntel"
    assert found["simd"] == ["fma", "avx2"]  # avx512bw is not avx512f: a flag is matched whole
    assert found["cpu_id"] == "6-143-8"  # the microarchitecture the model name may hide ("model" is not "model name")
    other = tmp_path / "other"  # one more instruction: another digest; the flags' order: the same one
    other.write_text(cpuinfo.read_text().replace("avx512bw", "avx512bw avx512_fp16"))
    shuffled = tmp_path / "shuffled"
    shuffled.write_text(cpuinfo.read_text().replace("fpu sse2 fma", "fma sse2 fpu"))
    assert len(found["flags_digest"]) == 16
    assert numerics(other)["flags_digest"] != found["flags_digest"] == numerics(shuffled)["flags_digest"]
    assert found["env"]["MKL_CBWR"] == "COMPATIBLE" and "ATEN_CPU_CAPABILITY" not in found["env"]
    missing = numerics(tmp_path / "none")  # not Linux: nothing guessed
    assert missing["cpu_vendor"] is None and missing["simd"] is None
    assert missing["cpu_id"] is None and missing["flags_digest"] is None
    (said,) = machines([{"machine": this_machine()}])  # results.md's "Ran on" says a numerics setting that is set
    assert "MKL_CBWR=COMPATIBLE" in said and f"numpy {np.__version__}" in said
    recorded = {**this_machine(), "cpu": "Some Xeon", "numerics": found}  # a machine of the fixture
    (fixture,) = machines([{"machine": recorded}])
    assert fixture.startswith("Some Xeon 6-143-8 (")  # the family-model-stepping beside the model name
    (older,) = machines([{"machine": {**recorded, "numerics": {}}}])  # a record from before cpu_id
    assert older.startswith("Some Xeon (")


def _olaf(*args: str) -> list[str]:
    return [sys.executable, "-m", "olaf.cli", *args]


@pytest.mark.slow
def test_killed_run_continues_where_it_stopped(tmp_path: Path) -> None:
    out = tmp_path / "killed"
    cmd = _olaf("experiment", "tiny", "--out", str(out), "--workers", "1")
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    pretrain_marker = out / "can" / "seed0" / "pretrain.done.json"
    deadline = time.time() + 300
    while not pretrain_marker.exists() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.2)
    assert pretrain_marker.exists(), "the pretrain stage never finished"
    os.killpg(proc.pid, signal.SIGKILL)  # no chance to clean up
    proc.wait()
    stamp = pretrain_marker.stat().st_mtime_ns
    assert not (out / "results.json").exists()
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    assert pretrain_marker.stat().st_mtime_ns == stamp  # the finished stage was not redone
    results = json.loads((out / "results.json").read_text())
    assert not results["missing"] and len(results["cells"]) == 2


@pytest.mark.slow
def test_tiny_grid_on_a_local_ray_instance(tmp_path: Path) -> None:
    pytest.importorskip("ray")
    out = tmp_path / "ray"
    results = run_experiment(load_config("tiny", {"retrain": {"epochs": 1, "steps_per_epoch": 5, "eval_every": 1,
                                                              "eval_n": 4}}),
                             out, executor="ray", workers=2, progress=False)
    assert not results["missing"] and len(results["cells"]) == 2
    assert "| OLAF (long feedback) |" in (out / "results.md").read_text()
    # each cell ran as a Ray task, and its evaluation's rollouts as Ray tasks too
    assert all(c["rollouts"] == "ray x4" for c in results["cells"])


def test_cli_names_a_bad_config_in_one_line(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    from olaf.cli import main

    assert main(["experiment", "table9", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("olaf experiment: error: table9: no such config file") and "Traceback" not in err
    assert main(["experiment", "tiny", "--out", str(tmp_path / "x"), "--seeds", "0,0"]) == 2
    assert "seeds must be distinct" in capsys.readouterr().err
    assert main(["report", str(tmp_path)]) == 2
    assert "not an experiment folder" in capsys.readouterr().err


def test_report_rewrites_tables_from_a_finished_folder(tiny_run: tuple[Path, dict],
                                                       capsys: pytest.CaptureFixture[str]) -> None:
    from olaf.cli import main

    out, _ = tiny_run
    (out / "results.md").unlink()
    assert main(["report", str(out)]) == 0
    assert "| OLAF (long feedback) |" in capsys.readouterr().out
    assert (out / "results.md").exists()


@pytest.mark.slow
def test_multi_round_olaf_collects_again_with_the_updated_policy(tmp_path: Path) -> None:
    retrain = {"epochs": 2, "steps_per_epoch": 5, "eval_every": 1, "eval_n": 1, "select": "validation", "test_n": 2}
    config = load_config("tiny", {"rounds": 2, "retrain": retrain,
                                  "methods": [{"name": "OLAF", "scheme": "olaf", "relabel": {}}]})
    assert [s.kind for s in plan(config)] == ["pretrain", "cell"]  # each cell collects its own data
    out = tmp_path / "rounds"
    results = run_experiment(config, out, workers=1, progress=False)
    (cell,) = results["cells"]
    assert [r["round"] for r in cell["rounds"]] == [1, 2]
    # every round's chosen checkpoint is scored on the shared test rollouts; the cell's score is round 2's
    for r, entry in enumerate(cell["rounds"], start=1):
        assert len(entry["test_outcomes"]) == 2 and entry["test_seed"] == cell["test_seed"]
        marker = json.loads((out / "can" / "seed0" / "olaf" / f"round{r}" / "test.done.json").read_text())
        assert marker["test_outcomes"] == entry["test_outcomes"]
    assert cell["test_outcomes"] == cell["rounds"][1]["test_outcomes"]
    report = (out / "results.md").read_text()
    assert "| Round 1 | Round 2 | Round 2 − round 1 |" in report and "| can | OLAF |" in report
    assert [p[0] for p in cell["curve"]] == [1, 2, 3, 4]  # round 2's epochs follow round 1's
    folder = out / "can" / "seed0" / "olaf"
    for r in (1, 2):
        assert json.loads((folder / f"round{r}" / "relabeled.done.json").read_text())["relabeled_steps"] > 0
    # round 2 collected with round 1's best checkpoint and trained on demos + both rounds' data
    attrs = json.loads((folder / "round2" / "train" / "config.json").read_text())
    assert attrs["data"][1:] == [str(folder / "round1" / "relabeled.hdf5"), str(folder / "round2" / "relabeled.hdf5")]
    from olaf.data.hdf5 import decode_attr, open_dataset

    with open_dataset(folder / "round2" / "interactions.hdf5") as f:
        policy = decode_attr(f["data"].attrs["olaf_interact"])["policy"]
    assert policy.startswith(str(folder / "round1" / "train" / "epoch_"))


def test_validation_chooses_the_checkpoint_and_shared_test_rollouts_score_it(tmp_path: Path) -> None:
    from olaf.seeds import EVAL_SEED_BASE, VALIDATION_SEED_BASE

    retrain = {"epochs": 2, "steps_per_epoch": 5, "eval_every": 1, "eval_n": 2, "select": "validation", "test_n": 3}
    config = load_config("tiny", {"retrain": retrain, "reasons": {"retrain.select": "no test rollout chooses"}})
    results = run_experiment(config, tmp_path / "v", workers=2, progress=False)
    assert not results["missing"]
    for cell in results["cells"]:
        metrics = json.loads((tmp_path / "v" / "can" / "seed0" / slug(cell["method"]) / "metrics.json").read_text())
        assert {e["seed"] for e in metrics["evals"]} == {VALIDATION_SEED_BASE}  # choosing never sees test rollouts
        assert cell["selected_epoch"] == metrics["best_epoch"] and cell["test_seed"] == EVAL_SEED_BASE
        assert len(cell["test_outcomes"]) == 3 and cell["test_success_rate"] == sum(cell["test_outcomes"]) / 3
    paired = results["paired"]["can"]["OLAF (long feedback)"]
    assert paired["seeds"] == 1 and paired["rollouts"] == 3 and paired["low"] <= paired["mean"] <= paired["high"]
    table = (tmp_path / "v" / "results.md").read_text()
    assert "95% bootstrap interval" in table and "checkpoint chosen on validation rollouts" in table
    assert "- `retrain.select`: no test rollout chooses" in table
    with pytest.raises(OlafError, match="test_n"):
        load_config("tiny", {"retrain": {**retrain, "test_n": 0}})


def _as_seed(src: Path, dst: Path, seed: int) -> None:
    """A copy of a finished one-seed folder (seed 0) as if it had run ``seed``: its config and the
    markers of its stages say so (what pooling reads; the training files are not needed)."""
    import shutil

    config = json.loads((src / "config.json").read_text())
    (dst / "can").mkdir(parents=True)
    (dst / "config.json").write_text(json.dumps(config | {"seeds": [seed], "name": f"tiny {seed}"}))
    shutil.copy(src / "runs.json", dst / "runs.json")
    (dst / "can" / f"seed{seed}").mkdir()
    for marker in (src / "can" / "seed0").glob("*.done.json"):
        done = json.loads(marker.read_text())
        done = done | {"seed": seed, "stage": done["stage"].replace("seed0", f"seed{seed}")}
        (dst / "can" / f"seed{seed}" / marker.name).write_text(json.dumps(done))


def test_report_pools_folders_of_one_config_on_disjoint_seeds(tiny_run: tuple[Path, dict], tmp_path: Path,
                                                            capsys: pytest.CaptureFixture[str]) -> None:
    from olaf.cli import main
    from olaf.experiments.report import open_report, pool, write_report
    out, _ = tiny_run
    _as_seed(out, tmp_path / "s1", 1)
    _as_seed(out, tmp_path / "s2", 2)
    assert main(["report", str(tmp_path / "s1"), str(tmp_path / "s2"), "--out", str(tmp_path / "pooled")]) == 0
    assert "report in" in capsys.readouterr().out
    results = json.loads((tmp_path / "pooled" / "results.json").read_text())
    assert sorted({c["seed"] for c in results["cells"]}) == [1, 2] and not results["missing"]
    runs = len(json.loads((out / "runs.json").read_text()))  # the tiny folder's runs (other tests rerun it)
    assert len(results["cells"]) == 4 and results["runs"] == 2 * runs  # each folder's runs counted once
    # the same numbers as the two folders' cells taken together
    rates = [c["best_success_rate"] for c in results["cells"] if c["method"] == "BC (self-imitation)"]
    assert results["summary"]["can"]["BC (self-imitation)"]["rates"] == rates and len(rates) == 2
    # the pooled folder reports again from its sources alone
    config, layout = open_report(tmp_path / "pooled")
    assert config.seeds == [1, 2] and write_report(config, layout)["cells"] == results["cells"]
    # what cannot be pooled is named
    with pytest.raises(OlafError, match="seed 1 is in both"):
        pool([tmp_path / "s1", tmp_path / "s1"], tmp_path / "p2")
    config = json.loads((tmp_path / "s2" / "config.json").read_text())
    (tmp_path / "s2" / "config.json").write_text(json.dumps(config | {"k": 30}))
    with pytest.raises(OlafError, match="ran another config.*differs in: k"):
        pool([tmp_path / "s1", tmp_path / "s2"], tmp_path / "p2")
    methods = [m | {"scheme": "iwr"} if m["name"] == "OLAF (long feedback)" else m for m in config["methods"]]
    (tmp_path / "s2" / "config.json").write_text(json.dumps(config | {"methods": methods}))
    with pytest.raises(OlafError, match="'OLAF \\(long feedback\\)' has other settings"):
        pool([tmp_path / "s1", tmp_path / "s2"], tmp_path / "p2")
    with pytest.raises(OlafError, match="a folder of its own"):
        pool([tmp_path / "s1", tmp_path / "s2"], tmp_path / "s1")
    with pytest.raises(OlafError, match="is a pooled report"):
        pool([tmp_path / "s1", tmp_path / "pooled"], tmp_path / "p2")
    assert main(["report", str(tmp_path / "s1"), str(tmp_path / "s2")]) == 2
    assert "name its folder with --out" in capsys.readouterr().err


def test_compare_pairs_two_folders_on_the_same_seeds(tiny_run: tuple[Path, dict], tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    from olaf.cli import main
    from olaf.experiments.report import compare

    out, _ = tiny_run
    a, b = tmp_path / "a", tmp_path / "b"
    _as_seed(out, a, 1)
    _as_seed(out, b, 1)
    config = json.loads((b / "config.json").read_text())
    (b / "config.json").write_text(json.dumps(config | {"user": {"intervener": "keyboard"}}))
    tested = {(a, "bc-self-imitation"): [1, 1, 0, 0], (b, "bc-self-imitation"): [0, 0, 0, 0],
              (a, "olaf-long-feedback"): [1, 0, 1, 0], (b, "olaf-long-feedback"): [1, 0, 1, 0]}
    for (folder, cell), outcomes in tested.items():
        marker = folder / "can" / "seed1" / f"{cell}.done.json"
        done = json.loads(marker.read_text())
        marker.write_text(json.dumps(done | {"test_outcomes": outcomes, "test_seed": 7,
                                             "test_success_rate": sum(outcomes) / 4}))
    table = compare(a, b)
    assert "Settings that differ: `user` {} vs {'intervener': 'keyboard'}" in table
    rows = {line.split(" | ")[1]: line for line in table.splitlines() if line.startswith("| can |")}
    assert "| 50.0 ± 0.0 | 0.0 ± 0.0 | +50.0 [" in rows["BC (self-imitation)"]
    assert "1 seeds x 4 rollouts" in rows["BC (self-imitation)"]
    assert "| +0.0 [+0.0, +0.0]" in rows["OLAF (long feedback)"]
    # without shared test rollouts the seeds alone pair them, and the table says so
    marker = b / "can" / "seed1" / "olaf-long-feedback.done.json"
    marker.write_text(json.dumps(json.loads(marker.read_text()) | {"test_seed": 8}))
    assert "no shared test rollouts" in compare(a, b).split("OLAF (long feedback)")[1]
    assert main(["compare", str(a), str(b), "--out", str(tmp_path / "ab.md")]) == 0
    assert (tmp_path / "ab.md").read_text() in capsys.readouterr().out
    # nothing in common is named, not an empty table
    (b / "config.json").write_text(json.dumps(config | {"methods": [{"name": "Other", "scheme": "uniform"}]}))
    with pytest.raises(OlafError, match="no \\(task, method\\) in common"):
        compare(a, b)
    assert main(["compare", str(a), str(tmp_path / "nowhere")]) == 2
    assert "not an experiment folder" in capsys.readouterr().err


def test_paper_rows_hold_the_papers_numbers() -> None:
    from olaf.experiments.paper import PAPER_ROWS, PAPER_TASKS

    for row, values in PAPER_ROWS.items():
        assert set(values) <= set(PAPER_TASKS), row
        assert all(0 <= mean <= 100 and 0 <= std < 20 for mean, std in values.values()), row
    # the paper prints some cells in two tables: they must agree
    for setting, table in (("verbal only", "I"), ("verbal and intervention", "II")):
        base = "I: BC (self-imitation)" if table == "I" else "II: BC (self-imitation)"
        olaf = "I: OLAF (long feedback)" if table == "I" else "II: OLAF"
        assert PAPER_ROWS[f"IV: BC ({setting})"]["square"] == PAPER_ROWS[base]["square"]
        assert PAPER_ROWS[f"IV: Onedim + original ({setting})"]["square"] == PAPER_ROWS[olaf]["square"]
        assert PAPER_ROWS[f"V: Basic ({setting})"]["square"] == PAPER_ROWS[olaf]["square"]
    # against the paper's source, where this checkout sits beside it
    tex = next((p / "shared" / "paper" / "olaf-paper.tex" for p in Path(__file__).resolve().parents
                if (p / "shared" / "paper" / "olaf-paper.tex").exists()), None)
    if tex is None:
        pytest.skip("the paper's source is not beside this checkout")
    text = tex.read_text()
    tables = {"I": text.split("label{tab:verbal-only}")[0].rsplit("begin{tabular}", 1)[1],
              "II": text.split("label{tab:with-intervention}")[0].rsplit("begin{tabular}", 1)[1]}
    names = {"BC (self-imitation)": "BC (self-imitation)", "OLAF (no feedback)": r"\methodname{} (no feedback)",
             "OLAF (short feedback)": r"\methodname{} (short feedback)",
             "OLAF (long feedback)": r"\methodname{} (long feedback)", "OLAF": r"\methodname{}  &",
             "HG-DAgger": "HG-DAgger", "IWR": "IWR", "Sirius": "Sirius~", "OLAF + Sirius": r"\methodname{} + Sirius"}
    for row, values in PAPER_ROWS.items():
        table, name = row.split(": ", 1)
        if table not in tables:
            continue
        line = next(li for li in tables[table].splitlines() if li.strip().startswith(names[name].rstrip("&").strip())
                    and (name != "OLAF" or names[name] in li))
        numbers = [float(x) for x in re.findall(r"(\d+\.\d)", line)]
        assert numbers == [v for task in PAPER_TASKS for v in values[task]], row


def test_a_method_beside_its_paper_row(tiny_run: tuple[Path, dict], tmp_path: Path,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    from olaf.cli import main

    out, _ = tiny_run
    _as_seed(out, tmp_path / "labelled", 3)
    config = json.loads((tmp_path / "labelled" / "config.json").read_text())
    rows = {"BC (self-imitation)": "I: BC (self-imitation)", "OLAF (long feedback)": "I: OLAF (long feedback)"}
    labelled = config | {"methods": [m | {"paper": rows[m["name"]]} for m in config["methods"]]}
    # a label, not a setting: the folder run without labels resumes under the labelled config
    run_experiment(ExperimentConfig.from_dict(labelled), tmp_path / "labelled", workers=1, progress=False)
    assert main(["report", str(tmp_path / "labelled")]) == 0
    text = (tmp_path / "labelled" / "results.md").read_text()
    table = text.split("Beside the paper's numbers")[1].split("Per seed")[0]
    assert "| BC (self-imitation) | I: BC (self-imitation) |" in table and "| 73.6 ± 4.5 |" in table
    # the paper's difference for long feedback on Can: 84.6 - 73.6
    assert "| OLAF (long feedback) | I: OLAF (long feedback) |" in table and "| +11.0 |" in table
    capsys.readouterr()
    # a row the paper does not have is named, with the rows its table has
    bad = config | {"methods": [m | {"paper": "I: OLAF (loud feedback)"} for m in config["methods"]]}
    with pytest.raises(ValueError, match=r"'I: OLAF \(loud feedback\)' is not one of the paper's rows.*I: OLAF \(long"):
        ExperimentConfig.from_dict(bad)
    # the presets name rows that exist on their tasks
    for name in ("table1", "table2", "table4", "table5", "demo"):
        preset = load_config(name)
        assert any(m.paper for m in preset.methods), name


def test_compute_leaves_out_stages_copied_in_from_another_folder(tiny_run: tuple[Path, dict], tmp_path: Path) -> None:
    from olaf.experiments.layout import Layout
    from olaf.experiments.report import write_report

    out, results = tiny_run
    assert "pretrain" in results["compute_seconds"] and not results["copied_seconds"]  # all ran there
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    marker = copy / "can" / "seed0" / "pretrain.done.json"
    done = json.loads(marker.read_text())
    assert "finished_at" in done
    marker.write_text(json.dumps(done | {"finished_at": done["finished_at"] - 86400}))  # finished a day earlier
    again = write_report(load_config("tiny"), Layout(copy))
    assert "pretrain" not in again["compute_seconds"]
    assert again["copied_seconds"]["pretrain"] == pytest.approx(done["seconds"])
    assert again["compute_seconds"]["cell"] == pytest.approx(results["compute_seconds"]["cell"])
    assert "Copied in from other folders, not run here: pretrain" in (copy / "results.md").read_text()
    # a run killed before it recorded its length still owns what it finished, up to the next run
    runs = json.loads((copy / "runs.json").read_text())
    killed = {"started": "", "started_at": done["finished_at"] - 86400 - 60, "executor": "local", "workers": 1}
    (copy / "runs.json").write_text(json.dumps([killed, *runs]))
    again = write_report(load_config("tiny"), Layout(copy))
    assert again["compute_seconds"]["pretrain"] == pytest.approx(done["seconds"]) and not again["copied_seconds"]
    assert again["killed_runs"] == 1 and "1 run(s) killed or still running" in (copy / "results.md").read_text()


def test_rounds_table_pairs_each_round_with_round_one_and_with_bc() -> None:
    from olaf.experiments.report import round_lines

    config = load_config("tiny", {"rounds": 2, "seeds": [0, 1],
                                  "methods": [{"name": "BC", "scheme": "uniform"},
                                              {"name": "OLAF", "scheme": "olaf", "relabel": {}}]})

    def cell(method: str, seed: int, *outcomes: list[int]) -> dict:
        rounds = [{"round": r, "test_outcomes": o, "test_seed": 7, "test_success_rate": sum(o) / len(o),
                   "best_success_rate": 0.5} for r, o in enumerate(outcomes, start=1)]
        return {"task": "can", "method": method, "seed": seed, "rounds": rounds}

    cells = [cell("BC", 0, [1, 1, 0, 0], [1, 0, 0, 0]), cell("BC", 1, [1, 0, 0, 0], [0, 0, 0, 0]),
             cell("OLAF", 0, [1, 1, 1, 0], [1, 1, 0, 0]), cell("OLAF", 1, [1, 1, 0, 0], [1, 0, 0, 0])]
    lines = round_lines(config, {"cells": cells})
    rows = [line for line in lines if line.startswith("| can |")]
    assert rows[0].startswith("| can | BC | 37.5 ± 12.5 | 12.5 ± 12.5 | -25.0 [")
    assert rows[1].startswith("| can | OLAF | 62.5 ± 12.5 | 37.5 ± 12.5 | -25.0 [")
    assert "Minus BC in the same round" in "\n".join(lines)
    assert rows[2].startswith("| can | OLAF | +25.0 [") and "| +25.0 [" in rows[2].split("rollouts)")[1]
    # a seed without shared test rollouts: the per-seed differences, mean ± std
    cells[3]["rounds"][0]["test_seed"] = 8
    rows = [line for line in round_lines(config, {"cells": cells}) if line.startswith("| can |")]
    assert rows[2].startswith("| can | OLAF | +25.0 ± 0.0 |")


def test_a_cell_of_several_training_runs_scores_their_mean_on_the_shared_test_rollouts(
        tiny_run: tuple[Path, dict], tmp_path: Path) -> None:
    from olaf.seeds import VALIDATION_SEED_BASE

    retrain = {"epochs": 2, "steps_per_epoch": 5, "eval_every": 1, "eval_n": 2, "select": "validation", "test_n": 3,
               "train_runs": 2}
    config = load_config("tiny", {"retrain": retrain})
    out = tmp_path / "r"
    shutil.copytree(tiny_run[0] / "can", out / "can")  # its pretraining and data; only the cells run again
    for cell in config.methods:
        shutil.rmtree(out / "can" / "seed0" / cell.slug)
        (out / "can" / "seed0" / f"{cell.slug}.done.json").unlink()
    results = run_experiment(config, out, workers=2, progress=False)
    assert not results["missing"]
    for cell in results["cells"]:
        folder = out / "can" / "seed0" / slug(cell["method"])
        runs = cell["train_runs"]
        assert [r["train_seed"] for r in runs] == [0, 1000]  # run 0 is what a one-run cell trains
        for run, where in zip(runs, (folder, folder / "run1"), strict=True):
            assert json.loads((where / "config.json").read_text())["seed"] == run["train_seed"]
            metrics = json.loads((where / "metrics.json").read_text())
            assert {e["seed"] for e in metrics["evals"]} == {VALIDATION_SEED_BASE}
            assert run["selected_epoch"] == metrics["best_epoch"] and len(run["test_outcomes"]) == 3
        assert cell["test_success_rate"] == pytest.approx(sum(r["test_success_rate"] for r in runs) / 2)
        assert cell["test_outcomes"] == pytest.approx([(a + b) / 2 for a, b in
                                                       zip(runs[0]["test_outcomes"], runs[1]["test_outcomes"],
                                                           strict=True)])
    paired = results["paired"]["can"]["OLAF (long feedback)"]
    assert paired["rollouts"] == 3 and 0 <= paired["p_value"] <= 1  # McNemar over the runs' own episodes
    table = (out / "results.md").read_text()
    assert "averaged over 2 training runs per cell" in table and "(runs " in table
    # a cell redone after a crash keeps its runs' test rollouts: none is rolled out again
    tests = sorted(out.glob("can/seed0/*/**/test.done.json"))
    assert len(tests) == 4
    stamps = [p.stat().st_mtime_ns for p in tests]
    (out / "can" / "seed0" / "olaf-long-feedback.done.json").unlink()
    again = run_experiment(config, out, workers=1, progress=False)
    assert [p.stat().st_mtime_ns for p in tests] == stamps
    assert again["paired"] == results["paired"]
    with pytest.raises(OlafError, match="needs retrain.select 'validation'"):
        load_config("tiny", {"retrain": {"train_runs": 2}})
    with pytest.raises(OlafError, match="one round only"):
        load_config("tiny", {"retrain": retrain, "rounds": 2})


def test_an_archive_keeps_the_results_without_the_data(tiny_run: tuple[Path, dict], tmp_path: Path,
                                                       capsys: pytest.CaptureFixture[str]) -> None:
    from olaf.cli import main
    from olaf.experiments.archive import archive
    from olaf.experiments.report import open_report, write_report

    out, _ = tiny_run
    before = write_report(*open_report(out))
    assert main(["archive", str(out), str(tmp_path / "kept")]) == 0
    assert "finished stage(s)" in capsys.readouterr().out
    kept = tmp_path / "kept"
    assert not list(kept.rglob("*.hdf5")) and not list(kept.rglob("*.pt"))  # no data, no policies
    assert sum(p.stat().st_size for p in kept.rglob("*") if p.is_file()) < 100_000
    again = write_report(*open_report(kept))
    for key in ("summary", "cells", "paired", "pretrained", "data", "missing", "compute_seconds"):
        assert again[key] == before[key], key
    # the archive pairs with another folder seed by seed, as the original does: no difference
    assert main(["compare", str(out), str(kept)]) == 0
    rows = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| can |")]
    assert len(rows) == 2 and all("| +0.0 ± 0.0" in row for row in rows)
    # nothing runs into an archive (its stages are marked finished, their files are gone), not even over it
    for overwrite in (False, True):
        with pytest.raises(OlafError, match="is an archive of results"):
            run_experiment(load_config("tiny"), kept, workers=1, overwrite=overwrite, progress=False)
    assert kept.exists()
    with pytest.raises(OlafError, match="exists"):
        archive(out, kept)
    with pytest.raises(OlafError, match="already an archive"):
        archive(kept, tmp_path / "kept2")
    with pytest.raises(OlafError, match="inside"):
        archive(out, out / "kept")
    with pytest.raises(OlafError, match="not an experiment folder"):
        archive(tmp_path / "nowhere", tmp_path / "kept3")
    assert not (tmp_path / "kept3").exists() and not list(tmp_path.glob(".kept*"))  # nothing half written
    # archives of folders on other seeds pool like the folders
    _as_seed(out, tmp_path / "s1", 1)
    _as_seed(out, tmp_path / "s2", 2)
    archive(tmp_path / "s1", tmp_path / "a1")
    archive(tmp_path / "s2", tmp_path / "a2")
    assert main(["report", str(tmp_path / "a1"), str(tmp_path / "a2"), "--out", str(tmp_path / "pooled")]) == 0
    pooled = json.loads((tmp_path / "pooled" / "results.json").read_text())
    assert sorted({c["seed"] for c in pooled["cells"]}) == [1, 2] and not pooled["missing"]
    with pytest.raises(OlafError, match="is a pooled report"):
        archive(tmp_path / "pooled", tmp_path / "a3")


def test_a_key_in_the_critic_options_never_reaches_the_results_folder(tmp_path: Path,
                                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("OLAF_TEST_KEY", "sk-live-0123456789abcdef")
    for options in ({"api_key": "sk-live-0123456789abcdef"},
                    {"api_key_env": "OLAF_TEST_KEY", "extra_body": {"note": "sk-live-0123456789abcdef"}}):
        config = load_config("tiny", {"critic_options": options})
        with pytest.raises(OlafError, match="environment variable"):
            run_experiment(config, tmp_path / "run", progress=False)
        assert not (tmp_path / "run" / "config.json").exists()


def test_a_config_extends_its_bases_dicts_key_by_key(tmp_path: Path) -> None:
    (tmp_path / "q").mkdir()
    (tmp_path / "frozen.json").write_text(json.dumps({"k": 15, "reasons": {"k": "the paper's"}}))
    (tmp_path / "q" / "_base.json").write_text(json.dumps({"interactions": 7, "retrain": {"eval_n": 3}}))
    (tmp_path / "q" / "c.json").write_text(json.dumps({
        "extends": ["_base.json", "../frozen.json"], "name": "c", "tasks": ["can"],
        "methods": [{"name": "BC"}], "reasons": {"seeds": "fresh"}, "retrain": {"eval_every": 2}}))
    config = load_config(str(tmp_path / "q" / "c.json"))
    assert config.reasons == {"k": "the paper's", "seeds": "fresh"}  # written once in the base, kept
    assert (config.interactions, config.k, config.retrain.eval_n, config.retrain.eval_every) == (7, 15, 3, 2)


def test_a_method_scored_at_its_last_checkpoint_rolls_out_no_validation(tiny_run: tuple[Path, dict],
                                                                        tmp_path: Path) -> None:
    retrain = {"epochs": 2, "steps_per_epoch": 5, "eval_every": 1, "eval_n": 2, "select": "validation", "test_n": 3}
    config = load_config("tiny", {"retrain": retrain})
    config.methods[1].select = "last"
    out = tmp_path / "r"
    shutil.copytree(tiny_run[0] / "can", out / "can")
    for cell in config.methods:
        shutil.rmtree(out / "can" / "seed0" / cell.slug)
        (out / "can" / "seed0" / f"{cell.slug}.done.json").unlink()
    results = run_experiment(config, out, workers=1, progress=False)
    assert not results["missing"]
    cells = {c["method"]: c for c in results["cells"]}
    chosen, last = cells[config.methods[0].name], cells[config.methods[1].name]
    assert "validation_success_rate" in chosen and "validation_success_rate" not in last
    folder = out / "can" / "seed0" / config.methods[1].slug
    assert json.loads((folder / "metrics.json").read_text())["evals"] == []  # no validation rollouts
    assert last["selected_epoch"] == 2 and len(last["test_outcomes"]) == 3
    assert last["test_seed"] == chosen["test_seed"]  # the same test rollouts: the pair is scored
    assert results["paired"]["can"][config.methods[1].name]["rollouts"] == 3
    assert f"{config.methods[1].name}: the last checkpoint" in (out / "results.md").read_text()
    with pytest.raises(OlafError, match="select must be one of"):
        load_config("tiny", {"retrain": retrain, "methods": [{"name": "BC", "select": "best"}]})
    with pytest.raises(OlafError, match="needs retrain.select 'validation' or 'last'"):
        load_config("tiny", {"methods": [{"name": "BC", "select": "last"}]})
    with pytest.raises(OlafError, match="built for one round"):
        load_config("tiny", {"retrain": retrain, "rounds": 2, "methods": [{"name": "BC", "select": "last"}]})
