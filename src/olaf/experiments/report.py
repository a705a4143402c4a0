"""An experiment's results as the paper prints them: markdown tables and success-rate curves."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from olaf.errors import OlafError
from olaf.evaluate import mean_std
from olaf.experiments.config import ExperimentConfig, as_it_ran
from olaf.experiments.layout import Layout, PooledLayout
from olaf.experiments.paper import PAPER_PROTOCOL, paper_value
from olaf.experiments.plan import plan
from olaf.files import atomic_write, write_json
from olaf.stats import PairedDifference, paired_bootstrap

PRETRAINED_ROW = "Pretrained policy"
POOL_FREE_KEYS = ("name", "description", "reasons", "seeds", "methods")  # what pooled folders may differ in


def load_saved_config(out: str | Path) -> ExperimentConfig:
    """The config an experiment folder was run with (a setting added since, at the value it ran with)."""
    layout = Layout(Path(out))
    if not layout.config.exists():
        raise OlafError(f"{out} is not an experiment folder (no config.json)")
    return ExperimentConfig.from_dict(as_it_ran(json.loads(layout.config.read_text())))


def pool(folders: list[str | Path], out: str | Path) -> tuple[ExperimentConfig, PooledLayout]:
    """A report over ``folders``, written to ``out``: experiment folders that ran the same config
    (all but its name, description, reasons, seeds and methods) on disjoint seeds; the report has
    the methods every folder ran with the same settings, the first folder's first one its baseline.
    ``out`` keeps the pooled config and ``sources.json``, so ``olaf report out`` rewrites it later."""
    roots = [Path(f).resolve() for f in folders]
    if len(roots) < 2:
        raise OlafError("pooling needs two or more experiment folders")
    out = Path(out).resolve()
    if out in roots:
        raise OlafError(f"{out}: a pooled report needs a folder of its own, not one of the folders it pools")
    for root in roots:
        if Layout(root).sources.exists():
            raise OlafError(f"{root} is a pooled report: pool the folders it lists in {Layout(root).sources.name}")
    configs = [load_saved_config(root) for root in roots]
    first = configs[0].to_dict()
    for root, config in zip(roots[1:], configs[1:], strict=True):
        other = config.to_dict()
        differ = sorted(k for k in first if k not in POOL_FREE_KEYS and first[k] != other[k])
        if differ:
            raise OlafError(f"{root} ran another config than {roots[0]} (differs in: {', '.join(differ)}); "
                            f"only {', '.join(POOL_FREE_KEYS)} may differ between pooled folders")
    methods = [m for m in configs[0].methods if all(m.name in {o.name for o in c.methods} for c in configs[1:])]
    for root, config in zip(roots[1:], configs[1:], strict=True):
        for method in config.methods:
            same = next((m for m in methods if m.name == method.name), None)
            if same is not None and same != method:
                raise OlafError(f"method {method.name!r} has other settings in {root} than in {roots[0]}: "
                                f"pooled folders must run a method of one name the same way")
    if len(methods) < 2 or methods[0] != configs[0].methods[0]:
        raise OlafError(f"pooled folders need their baseline ({configs[0].methods[0].name!r}) and one more method in "
                        f"common; in common: {', '.join(repr(m.name) for m in methods) or 'none'}")
    owner: dict[int, Path] = {}
    for root, config in zip(roots, configs, strict=True):
        for seed in config.seeds:
            if seed in owner:
                raise OlafError(f"seed {seed} is in both {owner[seed]} and {root}: pooled folders need disjoint seeds")
            owner[seed] = root
    seeds = sorted(owner)
    pooled = replace(configs[0], name=f"Pooled: {'; '.join(dict.fromkeys(c.name for c in configs))}",
                     description="Seeds " + "; ".join(f"{', '.join(map(str, c.seeds))} from {root}"
                                                      for root, c in zip(roots, configs, strict=True)),
                     seeds=seeds, methods=methods)
    layout = PooledLayout(out, tuple((seed, Layout(owner[seed])) for seed in seeds))
    out.mkdir(parents=True, exist_ok=True)
    write_json(layout.config, pooled.to_dict())
    write_json(layout.sources, {"folders": [str(r) for r in roots]})
    return pooled, layout


def open_report(folder: str | Path) -> tuple[ExperimentConfig, Layout]:
    """An experiment folder's config and layout; a pooled report's re-pools its sources."""
    layout = Layout(Path(folder))
    if layout.sources.exists():
        try:
            folders = json.loads(layout.sources.read_text())["folders"]
        except (json.JSONDecodeError, KeyError, TypeError):
            raise OlafError(f"{layout.sources}: not a pooled report's list of folders") from None
        return pool(folders, layout.root)
    return load_saved_config(layout.root), layout


def collect_results(config: ExperimentConfig, layout: Layout) -> dict[str, Any]:
    """Every finished stage's numbers, and per (task, method) the mean and std over seeds."""
    stages = plan(config)
    done = {s.label: layout.read_done(s) for s in stages}
    missing = [label for label, d in done.items() if d is None]
    finished = [s for s in stages if done[s.label] is not None]
    cells = [done[s.label] for s in finished if s.kind == "cell"]
    pretrained = {(s.task, s.seed): done[s.label]["success_rate"] for s in finished if s.kind == "pretrain"}
    summary: dict[str, dict[str, Any]] = {}
    for task in config.tasks:
        rows = {PRETRAINED_ROW: [pretrained[(task, seed)] for seed in config.seeds if (task, seed) in pretrained]}
        for method in config.methods:
            rows[method.name] = [cell_score(c) for c in cells if c["task"] == task and c["method"] == method.name]
        summary[task] = {name: {"rates": rates, "mean": float(np.mean(rates)) if rates else None,
                                "std": float(np.std(rates)) if rates else None} for name, rates in rows.items()}
    seconds: dict[str, float] = {}
    copied: dict[str, float] = {}
    spans = run_spans(layout.read_runs())
    for s in stages:
        if done[s.label] is not None:
            where = copied if ran_elsewhere(done[s.label], spans) else seconds
            where[s.kind] = where.get(s.kind, 0.0) + float(done[s.label].get("seconds", 0.0))
    stats = [done[s.label] | {"key": s.key, "task": s.task, "seed": s.seed}
             for s in finished if s.kind in ("interact", "relabel")]
    paired = {task: {m.name: d.to_json() for m in config.methods[1:]
                     if (d := paired_test(cells, task, m.name, config.methods[0].name)) is not None}
              for task in config.tasks}
    by_seed = {task: {str(seed): rate for (t, seed), rate in pretrained.items() if t == task} for task in config.tasks}
    return {"name": config.name, "description": config.description, "summary": summary, "cells": cells,
            "paired": paired, "pretrained": by_seed, "data": stats, "missing": missing, "compute_seconds": seconds,
            "copied_seconds": copied}


def run_spans(runs: list[dict[str, Any]]) -> list[tuple[float, float]]:
    """When each run of a folder ran, as (start, end) in seconds since the epoch. A run killed
    before it recorded its length reaches to the next run's start (or has no end). Runs recorded
    before their start time was kept (``started_at``) give none."""
    starts = sorted(float(r["started_at"]) for r in runs if "started_at" in r)
    spans = []
    for r in runs:
        if "started_at" not in r:
            continue
        start = float(r["started_at"])
        if "seconds" in r:
            spans.append((start, start + float(r["seconds"])))
        else:
            spans.append((start, min((s for s in starts if s > start), default=float("inf"))))
    return spans


def ran_elsewhere(marker: dict[str, Any], spans: list[tuple[float, float]], slack: float = 5.0) -> bool:
    """Whether a stage's marker was finished outside every run of this folder: copied in from
    another folder (its seconds were spent there). A marker without a finish time, or a folder
    without run times, counts as run here (as every marker did before both were kept)."""
    finished = marker.get("finished_at")
    if finished is None or not spans:
        return False
    return not any(start - slack <= float(finished) <= end + slack for start, end in spans)


def cell_score(cell: dict[str, Any]) -> float:
    """A cell's success rate as the table reports it: its test score where its checkpoint was
    chosen on validation rollouts, else its best over checkpoints (the paper's protocol)."""
    return cell["test_success_rate"] if "test_success_rate" in cell else cell["best_success_rate"]


def paired_test(cells: list[dict[str, Any]], task: str, method: str, base: str) -> PairedDifference | None:
    """``method`` - ``base`` on the test rollouts both scored (same pipeline seeds, same rollout
    seeds), with a bootstrap interval over seeds and rollouts; None without test outcomes."""
    def by_seed(name: str) -> dict[int, dict[str, Any]]:
        return {c["seed"]: c for c in cells if c["task"] == task and c["method"] == name}

    return paired_cells(by_seed(method), by_seed(base))


def paired_cells(a: dict[int, dict[str, Any]], b: dict[int, dict[str, Any]]) -> PairedDifference | None:
    """``a`` - ``b`` (cells or rounds by pipeline seed) on the test rollouts both scored: the seeds
    where both have outcomes from the same rollout seeds; None where there are none, or their
    numbers of rollouts differ."""
    seeds = sorted(s for s in a if s in b and "test_outcomes" in a[s] and "test_outcomes" in b[s]
                   and a[s].get("test_seed") == b[s].get("test_seed"))
    if not seeds or len({len(a[s]["test_outcomes"]) for s in seeds} | {len(b[s]["test_outcomes"]) for s in seeds}) != 1:
        return None
    runs = {len(c.get("train_runs", [])) for c in [*(a[s] for s in seeds), *(b[s] for s in seeds)]}
    if len(runs) == 1 and runs != {0}:  # cells of several training runs, as many each: (seeds, runs, rollouts)
        return paired_bootstrap(np.array([[r["test_outcomes"] for r in a[s]["train_runs"]] for s in seeds]),
                                np.array([[r["test_outcomes"] for r in b[s]["train_runs"]] for s in seeds]))
    return paired_bootstrap(np.array([a[s]["test_outcomes"] for s in seeds]),
                            np.array([b[s]["test_outcomes"] for s in seeds]))


def paired_differences(results: dict[str, Any], task: str, method: str, base: str) -> np.ndarray:
    """``method``'s score minus ``base``'s, in points, for each seed both have finished."""
    rates = {(c["method"], c["seed"]): cell_score(c) for c in results["cells"] if c["task"] == task}
    return 100 * np.array([rate - rates[(base, seed)] for (name, seed), rate in rates.items()
                           if name == method and (base, seed) in rates])


def markdown(config: ExperimentConfig, results: dict[str, Any]) -> str:
    tasks = config.tasks
    lines = [f"# {config.name}", ""]
    if config.description:
        lines += [config.description, ""]
    if config.reasons:
        lines += ["Frozen settings and why:", ""] + [f"- `{key}`: {why}" for key, why in config.reasons.items()] + [""]
    retrain = config.retrain
    last = [m.name for m in config.methods if config.selection(m) == "last"]
    if retrain.select == "last" and len(last) == len(config.methods):
        protocol = (f"Success rate on {retrain.test_n} test rollouts (seeds shared by every method) of each run's "
                    "last checkpoint (no validation rollouts)")
        if retrain.train_runs > 1:
            protocol += f", averaged over {retrain.train_runs} training runs per cell (one training seed each)"
    elif retrain.select in ("validation", "last"):
        protocol = (f"Success rate on {retrain.test_n} test rollouts (seeds shared by every method) of the checkpoint "
                    f"chosen on validation rollouts (every {retrain.eval_every} epochs, {retrain.eval_n} rollouts "
                    f"each, their own seeds)")
        if last:
            protocol += " (" + ", ".join(last) + ": the last checkpoint, no validation rollouts)"
        if retrain.train_runs > 1:
            protocol += (f", averaged over {retrain.train_runs} training runs per cell (one training seed each, "
                         "each choosing its own checkpoint)")
    else:
        protocol = (f"Best success rate over checkpoints (every {retrain.eval_every} epochs, {retrain.eval_n} "
                    "rollouts each; optimistic: the same rollouts choose and score)")
    lines += [f"{protocol}, mean ± std over seeds {config.seeds}; critic "
              f"`{config.critic}`; M = {config.demos or 'task default'} demos"
              + "".join(f", pretraining {k} = {v}" for k, v in config.pretrain.items())
              + f", N = {config.interactions} "
              f"interaction episodes, K = {config.k}. The pretrained policy is evaluated once "
              f"({config.pretrain_eval_n} rollouts)."
              + (f" Cells retrain as {retrain.policy or 'the pretrained policy'}"
                 + (f" (preset {retrain.preset})" if retrain.preset else "")
                 + "".join(f", {k} = {v}" for k, v in retrain.settings.items())
                 + ", on the same pretraining and interactions."
                 if retrain.policy or retrain.preset or retrain.settings else "")
              + (" Simulated user: " + ", ".join(f"{k} = {v}" for k, v in config.user.items()) + "."
                 if config.user else ""), ""]
    lines += ["| Method | " + " | ".join(t.capitalize() for t in tasks) + " |",
              "|---|" + "---|" * len(tasks)]
    names = [PRETRAINED_ROW] + [m.name for m in config.methods]
    for name in names:
        row = []
        for task in tasks:
            entry = results["summary"][task][name]
            n = len(entry["rates"])
            text = mean_std(entry["rates"]) if n else "-"
            row.append(text + (f" ({n}/{len(config.seeds)} seeds)" if 0 < n < len(config.seeds) else ""))
        lines.append(f"| {name} | " + " | ".join(row) + " |")
    base = config.methods[0].name
    lines += ["", f"Paired by seed (each seed's methods share its pretrained policy and interactions): "
              f"difference from {base}, in points, mean ± std over seeds.", "",
              "| Method | " + " | ".join(t.capitalize() for t in tasks) + " |", "|---|" + "---|" * len(tasks)]
    for method in config.methods[1:]:
        row = []
        for task in tasks:
            diffs = paired_differences(results, task, method.name, base)
            row.append(f"{diffs.mean():+.1f} ± {diffs.std():.1f} ({len(diffs)} seeds)" if len(diffs) else "-")
        lines.append(f"| {method.name} | " + " | ".join(row) + " |")
    if any(results.get("paired", {}).get(task) for task in tasks):
        lines += ["", f"Difference from {base} on the shared test rollouts, in points: mean [95% bootstrap interval, "
                  "seeds and rollouts resampled]; Student's t 95% interval over the seeds' differences (each seed one "
                  "observation; with few seeds the bootstrap is too narrow) and its t test's p; McNemar's exact p "
                  "over the paired episodes, which counts a seed's episodes as independent (they share one "
                  "trained policy), so it is too small wherever seeds differ: the t interval is the result.", "",
                  "| Method | " + " | ".join(t.capitalize() for t in tasks) + " |", "|---|" + "---|" * len(tasks)]
        for method in config.methods[1:]:
            cells = [results["paired"].get(task, {}).get(method.name) for task in tasks]
            lines.append(f"| {method.name} | " + " | ".join(PairedDifference.from_json(c).text() if c else "-"
                                                          for c in cells) + " |")
    lines += paper_lines(config, results)
    lines += round_lines(config, results)
    lines += ["", "Per seed (best success over checkpoints and its epoch, last, test success of that checkpoint "
              "where it was chosen on validation rollouts, with each training run's where a cell has several; "
              "training data: samples and share of batches per class):",
              "", "| Task | Method | Seed | Best | Epoch | Last | Test | Data |", "|---|---|---|---|---|---|---|---|"]
    for cell in sorted(results["cells"], key=lambda c: (tasks.index(c["task"]), names.index(c["method"]), c["seed"])):
        mix = ", ".join(f"{k} {v['samples']} ({v['share']:.0%})" for k, v in cell["data"].items())
        test = f"{cell['test_success_rate']:.0%}" if "test_success_rate" in cell else "-"
        epoch = str(cell["best_epoch"])
        if cell.get("train_runs"):  # a cell of several training runs: the mean, then each run's
            runs = cell["train_runs"]
            test += " (runs " + " / ".join(f"{100 * r['test_success_rate']:.0f}" for r in runs) + ")"
            epoch = " / ".join(str(r["selected_epoch"]) for r in runs)
        lines.append(f"| {cell['task']} | {cell['method']} | {cell['seed']} | {cell['best_success_rate']:.0%} | "
                     f"{epoch} | {cell['last_success_rate']:.0%} | {test} | {mix} |")
    if results["data"]:
        lines += ["", "Interaction and relabeled data (a relabeling's critic calls leave out answers its cache held; "
                  "its seconds are the stage's wall time):", "",
                  "| Task | Seed | Dataset | Numbers |", "|---|---|---|---|"]
        for d in results["data"]:
            keep = {k: v for k, v in d.items() if k in ("episodes", "stops", "successes", "interventions",
                                                         "relabeled_steps", "failed_stops", "critic_calls")}
            if d.get("stops") and "critic_calls" in d and "seconds" in d:  # a relabeling: what the critic cost
                keep |= {"calls per stop": f"{d['critic_calls'] / d['stops']:.2f}",
                         "seconds per stop": f"{float(d['seconds']) / d['stops']:.2f}"}
            lines.append(f"| {d['task']} | {d['seed']} | {d['key']} | "
                         + ", ".join(f"{k} {v}" for k, v in keep.items()) + " |")
    secs = results["compute_seconds"]
    lines += ["", "Compute (summed over jobs): " + ", ".join(f"{k} {v / 60:.1f} min" for k, v in secs.items())
              + f"; wall time {results.get('wall_seconds', 0) / 60:.1f} min over {results.get('runs', 0)} run(s) "
              "(resumed runs added up" + (f"; {results['killed_runs']} run(s) killed or still running "
                                          "did not record theirs" if results.get("killed_runs") else "") + ")."]
    if results.get("copied_seconds"):
        lines[-1] += (" Copied in from other folders, not run here: "
                      + ", ".join(f"{k} {v / 60:.1f} min" for k, v in results["copied_seconds"].items()) + ".")
    if results.get("machines"):
        lines += ["", "Ran on: " + "; ".join(results["machines"]) + " (where each run started; another kind of "
                  "machine may give other data)."]
    if results["missing"]:
        lines += ["", f"Unfinished: {len(results['missing'])} job(s) (rerun the same command to finish them)."]
    return "\n".join(lines) + "\n"


def machines(runs: list[dict[str, Any]]) -> list[str]:
    """Each distinct machine and olaf commit the runs of a folder recorded (runs from before the
    record was kept give none), in words."""
    out = []
    for run in runs:
        m = run.get("machine")
        if not m:
            continue
        source = m.get("olaf") or {}
        commit = (source.get("commit", "")[:7] + (" with modified src" if source.get("src_modified") else "")
                  if source else "no git checkout")
        gpus = f", {', '.join(m['gpus'])} (CUDA {m['cuda']})" if m.get("gpus") else ""
        recorded = m.get("numerics") or {}
        numerics = "".join(f", {k}={v}" for k, v in recorded.get("env", {}).items())
        cpu = m["cpu"] + (f" {recorded['cpu_id']}" if recorded.get("cpu_id") else "")  # family-model-stepping
        text = (f"{cpu} ({m['torch_cpu_capability']}, {m['cores']} cores){gpus}, torch "
                f"{m['packages'].get('torch')}, numpy {m['packages'].get('numpy')}, mujoco "
                f"{m['packages'].get('mujoco')}{numerics}, olaf {commit}")
        if text not in out:
            out.append(text)
    return out


def paper_lines(config: ExperimentConfig, results: dict[str, Any]) -> list[str]:
    """The methods that name a paper row, beside it: success, and difference from the baseline
    (ours paired by seed, with its interval where test rollouts are shared; the paper's a
    difference of its means). Nothing where no method names a row on these tasks."""
    rows = [m for m in config.methods if any(paper_value(m.paper, t) for t in config.tasks)]
    if not rows:
        return []
    tasks = [t for t in config.tasks if any(paper_value(m.paper, t) for m in rows)]
    head = "| Method | Paper's row | " + " | ".join(f"{t.capitalize()}: ours | {t.capitalize()}: paper" for t in tasks)
    rule = "|---|---|" + "---|---|" * len(tasks)
    lines = ["", f"Beside the paper's numbers ({PAPER_PROTOCOL}); ours as in the first table:", "", head + " |", rule]
    for method in rows:
        cells = []
        for task in tasks:
            entry = results["summary"][task][method.name]
            paper = paper_value(method.paper, task)
            cells += [mean_std(entry["rates"]) if entry["rates"] else "-",
                      f"{paper[0]:.1f} ± {paper[1]:.1f}" if paper else "-"]
        lines.append(f"| {method.name} | {method.paper} | " + " | ".join(cells) + " |")
    base = config.methods[0]
    lines += ["", f"Minus {base.name}, in points: ours paired by seed (mean [95% interval] where the test rollouts "
              "are shared, else mean ± std over seeds), the paper's the difference of its means.", "",
              head + " |", rule]
    for method in rows:
        if method is base:
            continue
        cells = []
        for task in tasks:
            paired = results.get("paired", {}).get(task, {}).get(method.name)
            diffs = paired_differences(results, task, method.name, base.name)
            ours = (PairedDifference.from_json(paired).text() if paired
                    else f"{diffs.mean():+.1f} ± {diffs.std():.1f}" if len(diffs) else "-")
            mine, theirs = paper_value(method.paper, task), paper_value(base.paper, task)
            cells += [ours, f"{mine[0] - theirs[0]:+.1f}" if mine and theirs else "-"]
        lines.append(f"| {method.name} | {method.paper} | " + " | ".join(cells) + " |")
    return lines


def _paired_rounds(a: dict[int, dict[str, Any]], b: dict[int, dict[str, Any]]) -> str:
    """``a`` - ``b`` (rounds by seed) in points: with an interval where every seed shares test
    rollouts, else mean ± std of the per-seed differences."""
    paired = paired_cells(a, b)
    if paired is not None and paired.seeds == len(a):
        return paired.text()
    diffs = 100 * np.array([cell_score(a[s]) - cell_score(b[s]) for s in sorted(a)])
    return f"{diffs.mean():+.1f} ± {diffs.std():.1f}"


def round_lines(config: ExperimentConfig, results: dict[str, Any]) -> list[str]:
    """Multi-round OLAF, round by round: each round's score (its test score where validation chose
    its checkpoint) and each later round minus round 1, paired by seed (and by test rollout, with
    an interval, where every round was scored on the shared test rollouts); then each method minus
    the first method (BC) round by round, on the seeds both finished. Nothing for one round."""
    if config.rounds == 1:
        return []
    rounds, later = range(1, config.rounds + 1), range(2, config.rounds + 1)
    head = ("| Task | Method | " + " | ".join(f"Round {r}" for r in rounds) + " | "
            + " | ".join(f"Round {r} − round 1" for r in later) + " |")
    lines = ["", "Round by round (each round collects with the previous round's chosen checkpoint and trains on the "
             "demos and every round's data so far); mean ± std over seeds, and the difference from round 1 in points "
             "(mean [95% interval] where the rounds share test rollouts, else mean ± std over seeds):", "", head,
             "|---|---|" + "---|" * (2 * config.rounds - 1)]
    base = config.methods[0].name
    against: list[str] = []
    for task in config.tasks:
        by_method = {}
        for method in config.methods:
            cells = [c for c in results["cells"] if c["task"] == task and c["method"] == method.name
                     and len(c.get("rounds", [])) == config.rounds]
            if not cells:
                continue
            by_method[method.name] = by_seed = {c["seed"]: c for c in cells}
            seeds = sorted(by_seed)
            row = [mean_std([cell_score(by_seed[s]["rounds"][r - 1]) for s in seeds]) for r in rounds]
            row += [_paired_rounds({s: by_seed[s]["rounds"][r - 1] for s in seeds},
                                   {s: by_seed[s]["rounds"][0] for s in seeds}) for r in later]
            short = len(cells) < len(config.seeds)
            name = method.name + (f" ({len(cells)}/{len(config.seeds)} seeds)" if short else "")
            lines.append(f"| {task} | {name} | " + " | ".join(row) + " |")
        for name, by_seed in by_method.items():
            seeds = sorted(s for s in by_seed if s in by_method.get(base, {})) if name != base else []
            if seeds:
                against.append(f"| {task} | {name} | " + " | ".join(
                    _paired_rounds({s: by_seed[s]["rounds"][r - 1] for s in seeds},
                                   {s: by_method[base][s]["rounds"][r - 1] for s in seeds}) for r in rounds) + " |")
    if against:
        lines += ["", f"Minus {base} in the same round, in points (paired as above):", "",
                  "| Task | Method | " + " | ".join(f"Round {r}" for r in rounds) + " |",
                  "|---|---|" + "---|" * config.rounds, *against]
    return lines


def plot_curves(config: ExperimentConfig, results: dict[str, Any], layout: Layout) -> list[Path]:
    """One PNG per task: success rate against epoch, mean over seeds with a band of one std."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise OlafError("plots need matplotlib (a core dependency of olaf); reinstall olaf") from None
    paths = []
    for task in config.tasks:
        fig, (ax, bars) = plt.subplots(1, 2, figsize=(11, 4.2), dpi=120, gridspec_kw={"width_ratios": [3, 2]})
        summary = results["summary"][task]
        pretrained = summary[PRETRAINED_ROW]
        if pretrained["rates"]:
            ax.axhline(100 * pretrained["mean"], color="gray", linestyle="--", label=PRETRAINED_ROW)
        names = [PRETRAINED_ROW]
        for method in config.methods:
            curves = [c["curve"] for c in results["cells"] if c["task"] == task and c["method"] == method.name]
            if not curves:
                continue
            names.append(method.name)
            length = min(len(c) for c in curves)
            epochs = np.array([p[0] for p in curves[0][:length]])
            rates = 100 * np.array([[p[1] for p in c[:length]] for c in curves])
            mean, std = rates.mean(0), rates.std(0)
            (line,) = ax.plot(epochs, mean, marker="o", label=f"{method.name} (n={len(curves)})")
            ax.fill_between(epochs, mean - std, mean + std, color=line.get_color(), alpha=0.15)
        ax.set_xlabel("epoch")
        ax.set_ylabel("success rate (%)")
        ax.set_ylim(0, 100)
        ax.set_title(f"{task}: success during retraining (mean ± std over seeds)", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
        for i, name in enumerate(names):  # the table: best over checkpoints, one dot per seed
            rates = 100 * np.array(summary[name]["rates"])
            if len(rates):
                bars.bar(i, rates.mean(), yerr=rates.std(), color="lightgray" if i == 0 else f"C{i - 1}",
                         capsize=3, alpha=0.8)
                bars.scatter(np.full(len(rates), i), rates, color="black", s=8, zorder=3)
        bars.set_xticks(range(len(names)), [n.replace(" (", "\n(") for n in names], fontsize=6, rotation=45,
                        ha="right")
        bars.set_ylim(0, 100)
        bars.set_title("best success over checkpoints", fontsize=9)
        bars.grid(alpha=0.3, axis="y")
        fig.suptitle(config.name, fontsize=10)
        fig.tight_layout()
        path = layout.curves(task)
        fig.savefig(path)
        plt.close(fig)
        paths.append(path)
    return paths


def write_report(config: ExperimentConfig, layout: Layout) -> dict[str, Any]:
    """``results.json``, ``results.md`` and the curves, from whatever has finished."""
    results = collect_results(config, layout)
    runs = layout.read_runs()
    results["wall_seconds"] = sum(float(r.get("seconds", 0.0)) for r in runs)  # over every (resumed) run
    results["killed_runs"] = sum("started_at" in r and "seconds" not in r for r in runs)
    results["runs"] = len(runs)
    results["machines"] = machines(runs)
    results["plots"] = [str(p) for p in plot_curves(config, results, layout)]
    write_json(layout.results_json, results)
    with atomic_write(layout.results_md) as tmp:
        tmp.write_text(markdown(config, results))
    return results


def compare(folder_a: str | Path, folder_b: str | Path) -> str:
    """Two experiment folders run on the same seeds, method by method: A's score minus B's for each
    method both ran (by name), paired by seed and, where both scored the same test rollouts, by
    rollout, with a 95% bootstrap interval. What sets the folders apart is named from their configs;
    a seed's pairing is flagged where its pretrained policies differ. Markdown."""
    (config_a, layout_a), (config_b, layout_b) = open_report(folder_a), open_report(folder_b)
    a, b = collect_results(config_a, layout_a), collect_results(config_b, layout_b)
    da, db = config_a.to_dict(), config_b.to_dict()
    differ = sorted(k for k in da if k not in ("name", "description", "reasons", "methods") and da[k] != db[k])
    tasks = [t for t in config_a.tasks if t in config_b.tasks]
    methods_a, methods_b = {m.name: m for m in config_a.methods}, {m.name: m for m in config_b.methods}
    names = [name for name in methods_a if name in methods_b]
    if not tasks or not names:
        raise OlafError(f"{folder_a} and {folder_b} have no (task, method) in common: tasks {config_a.tasks} vs "
                        f"{config_b.tasks}, methods {[m.name for m in config_a.methods]} vs "
                        f"{[m.name for m in config_b.methods]}")
    lines = [f"# A: {config_a.name}", f"# B: {config_b.name}", "",
             f"A = {Path(folder_a)}, B = {Path(folder_b)}. Settings that differ: "
             + ("; ".join(f"`{k}` {da[k]!r} vs {db[k]!r}" for k in differ) or "none but the methods") + ".", ""]
    unlike = [name for name in names if methods_a[name] != methods_b[name]]
    if unlike:
        lines += ["Methods of one name run with other settings: " + ", ".join(unlike) + ".", ""]
    lines += ["| Task | Method | Seeds | A | B | A − B, points |", "|---|---|---|---|---|---|"]
    for task in tasks:
        pretrained_a, pretrained_b = a["pretrained"].get(task, {}), b["pretrained"].get(task, {})
        for name in names:
            cells_a = {c["seed"]: c for c in a["cells"] if c["task"] == task and c["method"] == name}
            cells_b = {c["seed"]: c for c in b["cells"] if c["task"] == task and c["method"] == name}
            seeds = sorted(set(cells_a) & set(cells_b))
            if not seeds:
                lines.append(f"| {task} | {name} | none in common | - | - | - |")
                continue
            ra, rb = [cell_score(cells_a[s]) for s in seeds], [cell_score(cells_b[s]) for s in seeds]
            paired = paired_cells(cells_a, cells_b)
            if paired is not None and paired.seeds == len(seeds):
                diff = paired.text()
            else:
                d = 100 * (np.array(ra) - np.array(rb))
                diff = f"{d.mean():+.1f} ± {d.std():.1f} (over seeds; no shared test rollouts)"
            flag = [s for s in seeds if pretrained_a.get(str(s)) != pretrained_b.get(str(s))]
            note = f" (pretrained policy differs on seed {', '.join(map(str, flag))})" if flag else ""
            lines.append(f"| {task} | {name} | {', '.join(map(str, seeds))}{note} | {mean_std(ra)} | {mean_std(rb)} | "
                         f"{diff} |")
    return "\n".join(lines) + "\n"
