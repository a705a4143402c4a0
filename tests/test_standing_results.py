"""The README's standing results recompute from their archives, and the README stays a short guide.

Each row of the table between ``<!-- standing-results:start -->`` and ``<!-- standing-results:end -->``
names an archive under ``benchmarks/results/``, a task, a method and the method it is taken from.
The row is recomputed with the project's own report code (``open_report``, ``collect_results``,
``paired_cells``: what ``benchmarks/tools/seed_intervals.py`` prints) and every printed number must
match: seeds, mean, Student's t interval over seeds, the bootstrap interval, and the paper's
difference (``olaf.experiments.paper``, from the methods' ``paper`` labels). Every archive's every
method must have its row against the archive's first method (BC), negative ones included.
"""

from __future__ import annotations

import functools
import json
import re
from dataclasses import asdict
from pathlib import Path

import pytest

from olaf.experiments.config import ADDED_LATER as CONFIG_ADDED_LATER
from olaf.experiments.config import ExperimentConfig
from olaf.experiments.paper import paper_value
from olaf.experiments.report import collect_results, open_report, paired_cells

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
RESULTS = ROOT / "benchmarks" / "results"
START, END = "<!-- standing-results:start -->", "<!-- standing-results:end -->"
COLUMNS = ("archive", "task", "method", "minus", "seeds", "mean", "t", "bootstrap", "paper")
CHECKED = ("seeds", "mean", "t", "bootstrap", "paper")  # the cells that must equal the recomputed ones
MAX_LINES = 250


def _unquote(cell: str) -> str:
    return cell.strip().strip("`").strip().replace("\u2212", "-")


def standing_rows(text: str) -> list[dict[str, str]]:
    """The table's rows as {column: cell}, header and separator left out."""
    if START not in text or END not in text:
        raise AssertionError(f"README.md has no {START} ... {END} block")
    block = text.split(START, 1)[1].split(END, 1)[0]
    lines = [line for line in block.splitlines() if line.strip().startswith("|")]
    rows = []
    for line in lines[2:]:  # the header and its |---| line
        cells = [_unquote(c) for c in line.strip().strip("|").split("|")]
        if len(cells) != len(COLUMNS):
            raise AssertionError(f"a standing row has {len(cells)} cells, not {len(COLUMNS)}: {line}")
        rows.append(dict(zip(COLUMNS, cells)))
    return rows


def _span(seeds: list[int]) -> str:
    seeds = sorted(seeds)
    if seeds == list(range(seeds[0], seeds[-1] + 1)):
        return f"{seeds[0]}-{seeds[-1]}" if len(seeds) > 1 else str(seeds[0])
    return ", ".join(map(str, seeds))


@functools.cache
def _archive(path: str):
    config, layout = open_report(ROOT / path)
    return config, collect_results(config, layout)


def recompute(archive: str, task: str, method: str, base: str) -> dict[str, str]:
    """The row's checked cells, as the README prints them, from the archive alone."""
    if not archive.startswith("benchmarks/results/") or not (ROOT / archive / "config.json").is_file():
        raise AssertionError(f"{archive!r} is not an archive under benchmarks/results/")
    config, results = _archive(archive)
    methods = {m.name: m for m in config.methods}
    for name in (method, base):
        if name not in methods:
            raise AssertionError(f"{archive} has no method {name!r}; it has {list(methods)}")
    if task not in config.tasks:
        raise AssertionError(f"{archive} did not run {task!r}; it ran {config.tasks}")
    by_seed = {name: {c["seed"]: c for c in results["cells"] if c["task"] == task and c["method"] == name}
               for name in (method, base)}
    d = paired_cells(by_seed[method], by_seed[base])
    if d is None:
        raise AssertionError(f"{archive}: {method} and {base} share no test rollouts")
    assert d.seeds == len(config.seeds), f"{archive}: {d.seeds} of {len(config.seeds)} seeds finished"
    ours, theirs = paper_value(methods[method].paper, task), paper_value(methods[base].paper, task)
    development = ", development" if archive.startswith("benchmarks/results/development/") else ""
    return {"seeds": f"{d.seeds} ({_span(config.seeds)}{development})",
            "mean": f"{d.mean:+.1f}",
            "t": f"[{d.t_low:+.1f}, {d.t_high:+.1f}]" if d.seeds > 1 else "- (one seed)",
            "bootstrap": f"[{d.low:+.1f}, {d.high:+.1f}]",
            "paper": f"{ours[0] - theirs[0]:+.1f}" if ours and theirs else "-"}


def differences(row: dict[str, str]) -> list[str]:
    """What the row prints that its archive does not give (empty: the row stands)."""
    again = recompute(row["archive"], row["task"], row["method"], row["minus"])
    return [f"{key}: README {row[key]!r}, archive {again[key]!r}" for key in CHECKED if row[key] != again[key]]


ROWS = standing_rows(README.read_text())


def test_readme_is_a_short_guide_that_opens_with_the_two_commands() -> None:
    lines = README.read_text().splitlines()
    assert len(lines) <= MAX_LINES, f"README.md has {len(lines)} lines, more than {MAX_LINES}"
    head = "\n".join(lines[:6])
    assert re.search(r"^\s+make demo\b", head, re.M) and re.search(r"^\s+make test\b", head, re.M), head


def test_the_table_has_rows_and_each_names_an_archive() -> None:
    assert ROWS, "the standing-results table is empty"
    for row in ROWS:
        assert row["archive"].startswith("benchmarks/results/"), f"a row names no archive: {row}"
        assert (ROOT / row["archive"] / "config.json").is_file(), f"no archive at {row['archive']}"


ROW_IDS = [f"{r['archive'].split('/', 2)[-1]}:{r['method']}-{r['minus']}" for r in ROWS]


@pytest.mark.parametrize("row", ROWS, ids=ROW_IDS)
def test_each_standing_row_recomputes_from_its_archive(row: dict[str, str]) -> None:
    assert differences(row) == []


def test_every_archived_method_is_shown_against_bc() -> None:
    """The negative rows stand beside the positive ones: no method of an archive is left out."""
    shown = {(r["archive"], r["task"], r["method"], r["minus"]) for r in ROWS}
    archives = sorted(p.parent for p in RESULTS.glob("*/*/config.json"))
    assert archives, "no archives under benchmarks/results/"
    for folder in archives:
        if (folder / "spread.json").exists():
            continue  # a training-seed spread, not a comparison of methods: checked below
        archive = folder.relative_to(ROOT).as_posix()
        config, _ = _archive(archive)
        base = config.methods[0].name
        for task in config.tasks:
            for m in config.methods[1:]:
                assert (archive, task, m.name, base) in shown, f"README leaves out {archive}: {m.name} - {base}"


def test_a_changed_number_is_caught() -> None:
    row = dict(ROWS[0])
    row["mean"] = f"{float(row['mean']) + 0.1:+.1f}"
    assert any(d.startswith("mean:") for d in differences(row))
    with pytest.raises(AssertionError, match="no method"):
        recompute(row["archive"], row["task"], "no such method", row["minus"])


def test_every_spread_recomputes_from_its_archive() -> None:
    """An archive's spread.json (test success per training run, per cell) is what
    benchmarks/development/recipe_spread.py computes from the archive's own results."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("recipe_spread", ROOT / "benchmarks/development/recipe_spread.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    folders = sorted(p.parent for p in RESULTS.glob("*/*/spread.json"))
    assert folders, "no spread measurement under benchmarks/results/"
    for folder in folders:
        stored = json.loads((folder / "spread.json").read_text())
        assert stored and module.spread_rows(folder) == stored, folder


def test_every_archived_cell_trained_for_the_epochs_its_config_gives_today() -> None:
    """Each archived cell's last evaluated epoch is the schedule today's code gives its config (the
    recipe's scaling included), so a changed default schedule cannot pass as the archived one."""
    checked = 0
    for archived in sorted(RESULTS.glob("*/*/config.json")):
        config, results = _archive(archived.parent.relative_to(ROOT).as_posix())
        methods = {m.name: m for m in config.methods}
        for cell in results["cells"]:
            if not cell.get("curve") or cell["method"] not in methods:
                continue
            epochs = config.train_config(cell["task"], ["demos"], 0, method=methods[cell["method"]]).epochs
            assert max(e for e, _ in cell["curve"]) == epochs, (archived.parent.name, cell["method"])
            checked += 1
    assert checked > 100, checked


def test_every_checkpoint_score_pairs_with_its_archive() -> None:
    """An archive's checkpoints.json (benchmarks/development/score_checkpoints.py: each training
    run's other checkpoints scored on the cell's test rollouts) holds, for every run, the chosen
    checkpoint exactly as the archive scored it, so the other scores pair with the archive's."""
    files = sorted(RESULTS.glob("*/*/checkpoints.json"))
    assert files, "no checkpoint scores under benchmarks/results/"
    for path in files:
        checked = 0
        archive = path.parent.relative_to(ROOT).as_posix()
        _, results = _archive(archive)
        rows = json.loads(path.read_text())
        for cell in results["cells"]:
            mine = [r for r in rows if r["method"] == cell["method"]]
            if not mine:
                continue
            runs = cell["train_runs"]
            assert len({r["run"] for r in mine}) == len(runs), f"{path}: {cell['method']} misses runs"
            for run in runs:
                chosen = [r for r in mine if r["run"] == run["run"] and r["chosen"]]
                assert len(chosen) == 1, f"{path}: {cell['method']} run {run['run']} has no chosen checkpoint"
                assert chosen[0]["epoch"] == run["selected_epoch"], f"{path}: {cell['method']} run {run['run']}"
                assert chosen[0]["test_outcomes"] == run["test_outcomes"], f"{path}: {cell['method']} run {run['run']}"
                for row in mine:
                    assert len(row["test_outcomes"]) == len(run["test_outcomes"]), f"{path}: {row['epoch']}"
                checked += 1
        assert checked, f"{path}: no method of the archive has checkpoint scores"


# settings added to the configs after some archives were made, with the value every run before them had
# (olaf.experiments.config.ADDED_LATER, by name wherever it sits): an archive that does not name one ran
# with this value, so its source config must still resolve to it
ADDED_LATER = {key: value for group in CONFIG_ADDED_LATER.values() for key, value in group.items()}
# the critic called `embedded` before this time was the language model's heads alone, today's `heads`
# (the parser-first reader took the name at commit 5b6e525): an archive started before it that says
# `embedded` must be rerun with `heads`, one started after it with `embedded`
READER_RENAMED_AT = "2026-12-19T19:46:29"
WORDS = ("name", "description", "reasons")  # a config's words about its run, not settings of it


def _same_settings(archived: object, current: object, where: str, before_rename: bool) -> list[str]:
    """Where ``current`` (a config as it loads today) differs from ``archived`` (its archive's
    config.json): every archived key must hold the same value (the old `embedded` critic: `heads`),
    and a key the archive does not name must hold the value it had before it existed
    (``ADDED_LATER``) or be unset (None: inherited)."""
    if isinstance(archived, dict) and isinstance(current, dict):
        out = []
        for key in archived.keys() | current.keys():
            if key not in archived:
                # a retrain.recipe of None is not inherited: it is the retrained policy's default, not plain
                unset = current[key] is None and not (key == "recipe" and where.endswith(".retrain"))
                if not unset and not (key in ADDED_LATER and current[key] == ADDED_LATER[key]):
                    out.append(f"{where}.{key}: not in the archive, {current[key]!r} now")
            elif key not in current:
                out.append(f"{where}.{key}: {archived[key]!r} in the archive, gone now")
            elif key == "critic" and archived[key] == "embedded" and before_rename:
                if current[key] != "heads":
                    out.append(f"{where}.critic: the embedded critic of then is `heads`, {current[key]!r} now")
            else:
                out += _same_settings(archived[key], current[key], f"{where}.{key}", before_rename)
        return out
    if isinstance(archived, list) and isinstance(current, list) and len(archived) == len(current):
        return [d for i, (a, c) in enumerate(zip(archived, current))
                for d in _same_settings(a, c, f"{where}[{i}]", before_rename)]
    return [] if archived == current else [f"{where}: {archived!r} in the archive, {current!r} now"]


def _rerun_differences(archived: Path, source: Path) -> list[str]:
    from dataclasses import asdict

    from olaf.experiments.config import load_config

    started = json.loads((archived.parent / "runs.json").read_text())[0]["started"]
    then, now = json.loads(archived.read_text()), asdict(load_config(str(source)))
    then, now = ({k: v for k, v in c.items() if k not in WORDS} for c in (then, now))
    return _same_settings(then, now, source.stem, started < READER_RENAMED_AT)


def test_every_archive_reruns_from_its_config_with_the_same_settings() -> None:
    """The config benchmarks/<question>/<name>.json of each archive benchmarks/results/<question>/<name>/
    still loads to the settings the archive ran with, so changing a default (the training recipe, a
    relabel rule, a reader's name) cannot silently change what rerunning a reported result does."""
    archives = sorted(RESULTS.glob("*/*/config.json"))
    assert archives, "no archives under benchmarks/results/"
    for archived in archives:
        source = ROOT / "benchmarks" / archived.parts[-3] / f"{archived.parts[-2]}.json"
        assert source.is_file(), f"{archived.parent.relative_to(ROOT)} has no config at {source.relative_to(ROOT)}"
        differ = _rerun_differences(archived, source)
        assert not differ, f"{source.relative_to(ROOT)} no longer reruns {archived.parent.name}: {differ[:4]}"


def test_every_benchmark_config_names_the_recipe_each_cell_retrains_with() -> None:
    """A config left to the policy's default recipe (retrain.recipe and the method's both unset) would
    rerun differently once that default changes, and its archive would not show it."""
    from olaf.experiments.config import load_config

    unnamed, checked = [], 0
    for source in sorted((ROOT / "benchmarks").glob("*/*.json")):
        if source.name.startswith("_") or "methods" not in json.loads(source.read_text()):
            continue  # a base, or not an experiment config (a phrasebook, a seed list)
        config = load_config(str(source))
        unnamed += [f"{source.relative_to(ROOT)}: {m.name}" for m in config.methods
                    if (m.recipe or config.retrain.recipe) is None]
        checked += 1
    assert checked > 50 and not unnamed, (checked, unnamed)


def test_a_changed_setting_or_an_unrenamed_reader_is_caught(tmp_path: Path) -> None:
    archived = RESULTS / "table1" / "can_m50_long_30-33" / "config.json"
    source = ROOT / "benchmarks" / "table1" / "can_m50_long_30-33.json"
    changed = json.loads(archived.read_text())
    changed["retrain"]["recipe"] = "stable"
    changed["methods"][0]["name"] = "renamed"  # a method's name is a setting: cells are keyed by it
    (tmp_path / "config.json").write_text(json.dumps(changed))
    (tmp_path / "runs.json").write_text((archived.parent / "runs.json").read_text())
    differ = _rerun_differences(tmp_path / "config.json", source)
    assert any("recipe" in d for d in differ) and any("name" in d for d in differ)
    current = json.loads(archived.read_text())
    assert _same_settings(current, dict(current, critic="embedded"), "x", before_rename=True)
    assert not _same_settings(current, dict(current, critic="heads"), "x", before_rename=True)
    assert _same_settings(dict(current, critic="embedded"), dict(current, critic="heads"), "x", before_rename=False)
    # this archive names no recipe (it ran plain): a source that dropped its "plain" would now get the
    # policy's default
    from olaf.experiments.config import load_config

    assert "recipe" not in current["retrain"]
    now = {k: v for k, v in asdict(load_config(str(source))).items() if k not in WORDS}
    then = {k: v for k, v in current.items() if k not in WORDS}
    assert not _same_settings(then, now, "x", before_rename=True)  # it ran before the reader's rename
    now["retrain"]["recipe"] = None
    assert _same_settings(then, now, "x", before_rename=True) == ["x.retrain.recipe: not in the archive, None now"]


def test_an_archive_from_before_a_setting_reads_as_it_ran(tmp_path: Path) -> None:
    """An archive whose config.json names no recipe ran the plain recipe (the only one then): it is
    reported as plain, not as today's default."""
    folder = RESULTS / "table1" / "can_m50_long_30-33"
    assert "recipe" not in json.loads((folder / "config.json").read_text())["retrain"]
    config, _ = open_report(folder)
    assert config.retrain.recipe == "plain"
    assert {config.recipe_of("can", method) for method in config.methods} == {"plain"}
    # resumed with a config left to today's default, it would train its other cells another way: refused
    from olaf.errors import OlafError
    from olaf.experiments.layout import Layout
    from olaf.experiments.runner import save_config

    copy = tmp_path / "old"
    copy.mkdir()
    (copy / "config.json").write_text((folder / "config.json").read_text())
    today = ExperimentConfig.from_dict(json.loads((folder / "config.json").read_text()))
    assert today.retrain.recipe is None
    with pytest.raises(OlafError, match=r"different experiment \(keys \['retrain'\] differ\)"):
        save_config(today, Layout(copy))
    save_config(config, Layout(copy))  # as it ran: the same experiment


def test_the_learning_rate_probe_pairs_with_its_archive() -> None:
    """benchmarks/development/transformer_lr_probe.py retrains an archived cell's training run 0 at
    each learning rate; at the run's own rate its last loss is the archive's (the same training,
    deterministic), so the other rates' losses compare with the archived run."""
    path = RESULTS / "development" / "can_recipe_transformer_93" / "lr_probe.json"
    probe = json.loads(path.read_text())
    _, results = _archive("benchmarks/results/development/can_recipe_transformer_93")
    cell = next(c for c in results["cells"] if c["method"].startswith("BC"))
    run0 = next(r for r in cell["train_runs"] if r["run"] == 0)
    assert run0["train_seed"] == probe["train_seed"]
    own = [r for r in probe["runs"] if r["lr"] == probe["run_lr"]]
    assert own, f"{path}: no run at the archived run's learning rate {probe['run_lr']}"
    assert own[0]["loss"][-1] == pytest.approx(run0["final_loss"], abs=1e-3)
    assert all(len(r["loss"]) == probe["epochs"] for r in probe["runs"])


def test_the_report_says_which_policy_and_settings_cells_retrain_with() -> None:
    from dataclasses import replace

    from olaf.experiments.report import markdown

    config, results = _archive("benchmarks/results/development/can_recipe_transformer_93")
    assert "Cells retrain as transformer-gmm, on the same pretraining" in markdown(config, results)
    faster = replace(config, retrain=replace(config.retrain, settings={"lr": 0.0003}))
    assert "Cells retrain as transformer-gmm, lr = 0.0003, on the same pretraining" in markdown(faster, results)
