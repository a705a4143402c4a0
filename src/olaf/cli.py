"""The ``olaf`` command: one subcommand per verb of the pipeline."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from olaf.errors import OlafError


def _int_at_least(minimum: int):
    """An argparse type: a whole number >= ``minimum``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be >= {minimum}, got {value}")
        return value

    return parse


_positive_int, _non_negative_int = _int_at_least(1), _int_at_least(0)


def _writable_file(text: str) -> str:
    """An output file whose folder exists and whose name the system takes: checked before the run,
    not after it."""
    import os
    from pathlib import Path

    try:
        path = Path(text).expanduser().resolve()
        folder = path.parent
        if not folder.is_dir():
            raise argparse.ArgumentTypeError(f"{text}: folder {folder} does not exist")
        name_max, path_max = os.pathconf(folder, "PC_NAME_MAX"), os.pathconf(folder, "PC_PATH_MAX")
    except OSError as exc:
        raise argparse.ArgumentTypeError(f"{text[:80]}...: {exc.strerror or exc}") from None
    if len(os.fsencode(path.name)) > name_max or len(os.fsencode(str(path))) >= path_max:
        raise argparse.ArgumentTypeError(f"{text[:80]}...: the name is longer than this system allows "
                                         f"({name_max} bytes a name, {path_max} a path)")
    return text


def _number_at_least(minimum: float, above: bool = False):
    """An argparse type: a finite number >= ``minimum`` (> with ``above``)."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        if not (value > minimum if above else value >= minimum) or value == float("inf"):
            raise argparse.ArgumentTypeError(f"must be {'>' if above else '>='} {minimum:g}, got {text}")
        return value

    return parse


def _int_between(low: int, high: int, zero: bool = False):
    """An argparse type: a whole number from ``low`` to ``high`` (or 0, with ``zero``)."""
    at_least = _int_at_least(0 if zero else low)

    def parse(text: str) -> int:
        value = at_least(text)
        if not (zero and value == 0) and not low <= value <= high:
            raise argparse.ArgumentTypeError(f"must be {'0 or ' if zero else ''}{low}-{high}, got {value}")
        return value

    return parse


def _task(text: str) -> str:
    """An argparse type: a registered task name (a typo fails here, before anything is built)."""
    from olaf.envs import TASKS

    try:
        return TASKS.check(text)
    except OlafError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _cmd_collect_demos(args: argparse.Namespace) -> int:
    from olaf.collect import CollectConfig, collect_demos

    config = CollectConfig(task=args.task, n=args.n, seed=args.seed, noise=args.noise,
                           jitter=args.jitter, cameras=args.cameras,
                           keep_failures=args.keep_failures)
    summary = collect_demos(config, args.out, overwrite=args.overwrite)
    print(summary.text())
    return 130 if summary.interrupted else 0


def _cmd_validate(args: argparse.Namespace) -> int:
    from olaf.data.validate import validate_dataset

    failed = incomplete = 0
    for path in args.files:
        try:
            report = validate_dataset(path)
        except OlafError as exc:  # a missing or unreadable file: say so, check the others
            failed += 1
            print(f"{path}: INVALID: {exc}", file=sys.stderr)
            continue
        if report.ok:
            print(report.summary())
            incomplete += bool(report.incomplete)
        else:
            failed += 1
            print(f"{path}: INVALID", file=sys.stderr)
            for problem in report.problems:
                print(f"  - {problem}", file=sys.stderr)
    return 1 if failed else (3 if incomplete else 0)  # 3: valid, but a run that stopped early


def _cmd_fold(args: argparse.Namespace) -> int:
    from olaf.data.hdf5 import fold_index

    for path in args.files:
        print(f"{path}: folded {fold_index(path)} episodes into one file (still marked incomplete)")
    return 0


def _task_text(path: str) -> str:
    """The task sentence a LeRobot dataset's episodes are labeled with: the olaf task's description."""
    import json

    from olaf.data.hdf5 import env_args_of, open_dataset
    from olaf.envs import TASKS

    with open_dataset(path) as f:
        task = ((env_args_of(f).get("olaf") or {}).get("task")) or ""
    if task not in TASKS.names():
        return json.dumps(task) if task else "an olaf task"
    return " ".join(TASKS.load(task).description.split())


def _cmd_export(args: argparse.Namespace) -> int:
    from olaf.data.lerobot import export_lerobot

    bar = _bar("export", "episodes")
    report = export_lerobot(args.dataset, args.out, _task_text(args.dataset), fps=args.fps, videos=args.videos,
                            overwrite=args.overwrite, progress=bar)
    bar.close()
    cams = f", cameras {', '.join(report.cameras)} as {'AV1 video' if report.videos else 'PNG images'}" if (
        report.cameras) else ""
    print(f"{report.out}: LeRobotDataset v3.0, {report.episodes} episodes, {report.frames} frames{cams} "
          f"({report.seconds:.1f} s)")
    return 0


def _cmd_import_lerobot(args: argparse.Namespace) -> int:
    from olaf.data.lerobot import import_lerobot

    bar = _bar("import", "episodes")
    report = import_lerobot(args.folder, args.out, overwrite=args.overwrite, progress=bar)
    bar.close()
    skipped = f"; not imported (cameras): {', '.join(report.skipped)}" if report.skipped else ""
    print(f"{report.out}: {report.episodes} episodes, {report.frames} samples ({report.seconds:.1f} s){skipped}")
    return 0


def _bar(what: str, unit: str):
    """A progress bar fed (done, total) calls, shown from the first one (an early error prints alone)."""
    from tqdm import tqdm

    bars = []

    def update(done: int, total: int) -> None:
        if not bars:
            bars.append(tqdm(desc=what, unit=f" {unit}", total=total, file=sys.stderr, leave=False))
        bars[0].n = done
        bars[0].refresh()

    update.close = lambda: bars and bars[0].close()  # type: ignore[attr-defined]
    return update


def _critic_options(pairs: list[str]) -> dict:
    options = _parse_overrides(pairs)
    for key in options:
        if "key" in key.lower() and key != "api_key_env":
            raise OlafError("pass API keys through the environment (--option api_key_env=NAME), "
                            "not on the command line")
    return options


def _cmd_relabel(args: argparse.Namespace) -> int:
    from pathlib import Path

    from olaf.relabel import CHOSEN_GROUNDED, RelabelConfig, audit_path, relabel

    # a grounded setting left out takes the chosen rule's (CHOSEN_GROUNDED); another rule takes none
    names = [name for name in CHOSEN_GROUNDED if name != "rule"]
    given = [name for name in names if getattr(args, name) is not None]
    if args.rule != "grounded" and given:
        raise OlafError(f"--{', --'.join(given)}: settings of the grounded rule (--rule grounded); rule "
                        f"{args.rule!r} takes none")
    grounded = {name: CHOSEN_GROUNDED[name] if getattr(args, name) is None else getattr(args, name)
                for name in names} if args.rule == "grounded" else {}
    config = RelabelConfig(critic=args.critic, proposal=args.proposal, scale=args.scale, mode=args.mode,
                           protocol=args.protocol, feedback=not args.no_feedback, k=args.k,
                           temperature=args.temperature, window=args.window, rule=args.rule, **grounded)
    summary = relabel(args.interactions, args.out, config, overwrite=args.overwrite,
                      cache_dir=None if args.no_cache else args.cache, options=_critic_options(args.option))
    print(summary.text())
    print(f"audit log: {audit_path(Path(args.out))}")
    if summary.interrupted:
        return 130
    if summary.stops and summary.failed_stops == summary.stops:
        print(f"olaf relabel: every one of the {summary.stops} relabels failed (the critic gave no usable answer; "
              f"see the audit log): nothing was relabeled", file=sys.stderr)
        return 1
    return 0


def _cmd_critic_eval(args: argparse.Namespace) -> int:
    import json
    from pathlib import Path

    from olaf.critic import DEFAULT_CRITIC, critic_traits
    from olaf.critic.accuracy import evaluate_critic, load_queries, markdown
    from olaf.critic.proposals import Proposal

    queries = load_queries(args.interactions, args.limit)
    reports = [evaluate_critic(name, queries, Proposal(), cache_dir=None if args.no_cache else args.cache,
                               options=_critic_options(args.option) if critic_traits(name).takes_options else None,
                               no_feedback=args.no_feedback, protocol=args.protocol)
               for name in args.critic or [DEFAULT_CRITIC]]
    print(markdown(reports))
    if args.json:
        Path(args.json).write_text(json.dumps([r.to_dict() for r in reports], indent=1))
    return 0


def _cmd_read(args: argparse.Namespace) -> int:
    """Each line of a text file read by a reader at the task's reset scene, one line out per correction."""
    import time
    from pathlib import Path

    from olaf.critic.readback import GRIP_WORDS, MOTION_WORDS
    from olaf.critic.readers import make_reader
    from olaf.critic.sets import reset_scene

    if args.file == "-":
        lines = sys.stdin.read().splitlines()
    else:
        try:
            lines = Path(args.file).read_text(encoding="utf-8").splitlines()
        except (OSError, UnicodeDecodeError) as exc:
            raise OlafError(f"cannot read corrections from {args.file}: {exc}") from None
    texts = [line.strip() for line in lines if line.strip() and not line.lstrip().startswith("#")]
    if not texts:
        raise OlafError(f"{args.file} holds no corrections (one per line; blank lines and # comments are skipped)")
    scene = reset_scene(args.task)
    reader = make_reader(args.reader)
    seconds = 0.0
    print("| correction | motion | gripper | read by | s |\n|---|---|---|---|---|")
    for text in texts:
        start = time.perf_counter()
        intent, detail = reader.read(text, scene)
        spent = time.perf_counter() - start
        seconds += spent
        motion = MOTION_WORDS.get(intent.motion, intent.motion)
        if intent.motion == "toward":
            motion = f"toward the {intent.target or scene.stage_target or '?'}"
        source = detail.get("source", args.reader)
        cell = text.replace("|", "\\|")
        print(f"| {cell} | {motion} | {GRIP_WORDS[intent.gripper]} | {source} | {spent:.3f} |")
    print(f"\n{len(texts)} corrections read by the {args.reader} reader at a reset scene of {args.task}: "
          f"{seconds / len(texts):.3f} s each on average (a model's first load included)")
    return 0


def _parse_overrides(pairs: list[str]) -> dict:
    """``key=value`` pairs, values parsed as JSON where they can be (numbers, lists, booleans)."""
    import json

    overrides = {}
    for pair in pairs:
        if "=" not in pair:
            raise OlafError(f"--set expects key=value, got {pair!r}")
        key, value = pair.split("=", 1)
        try:
            overrides[key] = json.loads(value)
        except json.JSONDecodeError:
            overrides[key] = value
    return overrides


def _cmd_train(args: argparse.Namespace) -> int:
    from pathlib import Path

    from olaf.train import TrainConfig, train

    config = TrainConfig(
        data=args.data, data_weights=args.data_weight, policy=args.policy, preset=args.preset,
        policy_overrides=_parse_overrides(args.set), epochs=args.epochs, steps_per_epoch=args.steps_per_epoch,
        seed=args.seed, weighting=args.weighting, eval_every=args.eval_every, eval_n=args.eval_n,
        eval_workers=args.workers, threads=args.threads, scheme=args.scheme,
        scheme_options=_parse_overrides(args.scheme_option), init=args.init, allow_incomplete=args.allow_incomplete,
        device=args.device, precision=args.precision,
    )
    if args.resume and not (Path(args.out) / "last.pt").exists():
        raise OlafError(f"--resume: {args.out} holds no run to resume (no last.pt); leave --resume out to start one")
    metrics = train(config, args.out, resume=args.resume, overwrite=args.overwrite)
    summary = {k: v for k, v in metrics.items() if k not in ("epochs", "evals")}
    print(f"done: {args.out} (last loss {metrics['epochs'][-1]['loss']:.4f}) {summary}")
    return 0


def _cmd_eval(args: argparse.Namespace) -> int:
    import torch

    from olaf.evaluate import evaluate

    torch.set_num_threads(args.threads)
    result = evaluate(args.policy, args.task, n=args.n, seed=args.seed, workers=args.workers,
                      video_dir=args.video, videos=args.videos, fast=not args.stock, batch=args.batch)
    print(result.text())
    for path in result.videos:
        print(f"video: {path}")
    if args.json:
        from olaf.files import write_json

        write_json(args.json, result.to_dict())  # atomic, never through a planted symlink
    return 0


def _cmd_pretrain(args: argparse.Namespace) -> int:
    from olaf.pretrain import pretrain

    overrides = {k: v for k, v in (("demos", args.demos), ("noise", args.noise), ("jitter", args.jitter),
                                   ("epochs", args.epochs)) if v is not None}
    metrics = pretrain(args.task, args.out, seed=args.seed, eval_n=args.eval_n, workers=args.workers,
                       overwrite=args.overwrite, **overrides)
    if metrics.get("evals"):
        print(f"pretrained {args.task} policy in {args.out}/policy: success {metrics['last_success_rate']:.0%}")
    return 0


def _cmd_interact(args: argparse.Namespace) -> int:
    from olaf.interact import InteractConfig, interact

    simulated = {"reference": args.reference, "vague_rate": args.vague_rate, "wrong_rate": args.wrong_rate}
    if args.user != "simulated" and (args.vague_rate or args.wrong_rate):
        raise OlafError("--vague-rate and --wrong-rate set the simulated user; a person is as vague as they are")
    config = InteractConfig(task=args.task, policy=args.policy, user=args.user, feedback=args.feedback, n=args.n,
                            intervene=args.intervene, k=args.k, seed=args.seed, max_stops=args.max_stops,
                            readback=args.readback if args.user == "keyboard" else "none",
                            user_options=simulated if args.user == "simulated" else {})
    summary = interact(config, args.out, overwrite=args.overwrite, progress=args.user == "simulated")
    print(summary.text())
    return 130 if summary.interrupted else 0


def _cmd_serve(args: argparse.Namespace) -> int:
    from olaf.serve import ServeConfig, serve

    serve(ServeConfig(task=args.task, policy=args.policy, out=args.out, demos=args.demos, host=args.host,
                      port=args.port, token=args.token, k=args.k, max_stops=args.max_stops, hz=args.hz,
                      overwrite=args.overwrite, readback=args.readback, display=args.display))
    return 0


def _cmd_tasks(args: argparse.Namespace) -> int:
    from olaf.envs import TASKS

    for name in TASKS.names():
        cls = TASKS.load(name)
        print(f"{name:10s} horizon {cls.default_horizon:4d}  stages: {', '.join(cls.stages)}")
    return 0


def _cmd_experiment(args: argparse.Namespace) -> int:
    from pathlib import Path

    from olaf.experiments.config import load_config, slug
    from olaf.experiments.layout import Layout
    from olaf.experiments.runner import run_experiment

    overrides = _parse_overrides(args.set)
    if args.critic:
        overrides["critic"] = args.critic
    if args.tasks:
        overrides["tasks"] = args.tasks.split(",")
    if args.seeds:
        overrides["seeds"] = [int(s) for s in args.seeds.split(",")]
    if args.option:
        overrides["critic_options"] = _critic_options(args.option)
    config = load_config(args.config, overrides)
    out = Path(args.out or Path("runs") / slug(Path(args.config).stem))
    try:
        results = run_experiment(config, out, executor=args.executor, workers=args.workers, address=args.address,
                                 overwrite=args.overwrite)
    except KeyboardInterrupt:
        print(f"\ninterrupted: finished stages are kept in {out}; run the same command to continue", file=sys.stderr)
        return 130
    print()
    print(Layout(out).results_md.read_text())
    print(f"results in {out}/: results.md, results.json, " + ", ".join(Path(p).name for p in results["plots"]))
    return 1 if results["missing"] else 0


def _cmd_report(args: argparse.Namespace) -> int:
    from pathlib import Path

    from olaf.experiments.report import open_report, pool, write_report

    if len(args.results) > 1:
        if args.out is None:
            raise OlafError("several results folders are pooled into one report: name its folder with --out")
        config, layout = pool(args.results, args.out)
    else:
        if args.out is not None:
            raise OlafError("--out pools several results folders; one folder's report is written in it")
        config, layout = open_report(args.results[0])
    write_report(config, layout)
    print(layout.results_md.read_text())
    print(f"report in {Path(layout.root)}/: results.md, results.json")
    return 0


def _cmd_archive(args: argparse.Namespace) -> int:
    from olaf.experiments.archive import archive

    print(archive(args.results, args.out).text())
    return 0


def _cmd_compare(args: argparse.Namespace) -> int:
    from olaf.experiments.report import compare
    from olaf.files import atomic_write

    text = compare(args.a, args.b)
    print(text)
    if args.out:
        with atomic_write(args.out) as tmp:
            tmp.write_text(text)
        print(f"written to {args.out}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    from olaf.critic import DEFAULT_CRITIC
    from olaf.data.interactions import DEFAULT_K
    from olaf.policies.weighting import SCHEMES
    from olaf.seeds import EVAL_SEED_BASE

    parser = argparse.ArgumentParser(prog="olaf", description="Teach a robot by talking to it.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("collect-demos", help="record scripted-expert demonstrations")
    p.add_argument("--task", type=_task, required=True, help="task name (see 'olaf tasks')")
    p.add_argument("--n", type=_positive_int, default=50, help="number of demos to keep (default 50)")
    p.add_argument("--out", required=True, help="output HDF5 file")
    p.add_argument("--seed", type=int, default=0, help="first episode seed (default 0)")
    p.add_argument("--noise", type=float, default=0.0, help="expert action noise std, 0-1 (default 0)")
    p.add_argument("--jitter", type=float, default=0.0, help="expert waypoint jitter std in metres")
    p.add_argument("--cameras", action="store_true", help="also record 84x84 agentview + wrist images")
    p.add_argument("--keep-failures", action="store_true", help="keep episodes where the expert failed")
    p.add_argument("--overwrite", action="store_true", help="replace an existing output file")
    p.set_defaults(func=_cmd_collect_demos)

    p = sub.add_parser("validate", help="check dataset files and name what is wrong (exit 1 invalid, 3 incomplete)")
    p.add_argument("files", nargs="+", help="HDF5 dataset files")
    p.set_defaults(func=_cmd_validate)

    p = sub.add_parser("fold", help="make a killed run's dataset (an index of shards) one self-contained file")
    p.add_argument("files", nargs="+", help="HDF5 dataset files left by a killed run")
    p.set_defaults(func=_cmd_fold)

    p = sub.add_parser("train", help="behaviour cloning on one or more datasets")
    p.add_argument("--data", action="append", required=True, help="HDF5 dataset (repeat for several)")
    p.add_argument("--data-weight", action="append", type=float, help="weight of each --data, in order")
    p.add_argument("--policy", default="transformer-gmm", help="mlp-gmm or transformer-gmm (default)")
    p.add_argument("--preset", default="cpu", help="cpu (default; small, for this machine) or gpu (the paper's)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a policy setting")
    p.add_argument("--out", required=True, help="run folder")
    p.add_argument("--epochs", type=_positive_int, default=50)
    p.add_argument("--steps-per-epoch", type=_positive_int, default=500)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--weighting", default="sampling", choices=["sampling", "loss"],
                   help="apply sample weights by sampling (default) or by scaling the loss")
    p.add_argument("--eval-every", type=int, default=0, help="evaluate every k epochs (0: never)")
    p.add_argument("--eval-n", type=_positive_int, default=50, help="rollouts per evaluation")
    p.add_argument("--workers", type=_positive_int, default=1, help="rollout processes")
    p.add_argument("--threads", type=_positive_int, default=1, help="torch threads for training")
    p.add_argument("--scheme", default="uniform", choices=SCHEMES,
                   help="sample weighting by label: uniform (BC), hg-dagger, iwr, sirius, olaf, olaf-sirius")
    p.add_argument("--scheme-option", action="append", default=[], metavar="KEY=VALUE",
                   help="weighting option (olaf-sirius: preintv_ratio)")
    p.add_argument("--init", help="start from this checkpoint (fine-tune) instead of from scratch")
    p.add_argument("--device", default="auto", help="auto (default: a GPU if torch sees one), cpu, cuda, cuda:N, mps")
    p.add_argument("--precision", default="fp32", choices=["fp32", "bf16"], help="bf16: autocast the forward pass")
    p.add_argument("--allow-incomplete", action="store_true",
                   help="train on datasets whose run stopped early (interrupted, failed, killed)")
    p.add_argument("--resume", action="store_true", help="continue the run in --out from last.pt")
    p.add_argument("--overwrite", action="store_true", help="replace the run in --out")
    p.set_defaults(func=_cmd_train)

    p = sub.add_parser("eval", help="success rate of a policy over seeded rollouts")
    p.add_argument("--policy", required=True, help="checkpoint file or run folder")
    p.add_argument("--task", type=_task, help="task (default: the one the policy was trained for)")
    p.add_argument("--n", type=_positive_int, default=50, help="rollouts (default 50)")
    p.add_argument("--seed", type=int, default=EVAL_SEED_BASE, help="first rollout seed (default %(default)s)")
    p.add_argument("--workers", type=_positive_int, default=1, help="rollout processes")
    p.add_argument("--video", metavar="DIR", help="write MP4s of the first rollouts to DIR")
    p.add_argument("--videos", type=_non_negative_int, default=3, help="how many rollouts to record (default 3)")
    p.add_argument("--json", metavar="FILE", type=_writable_file, help="also write the result as JSON")
    p.add_argument("--threads", type=_positive_int, default=1, help="torch threads (default 1)")
    p.add_argument("--stock", action="store_true",
                   help="step stock robosuite, not olaf's fast path (the same results, slower)")
    p.add_argument("--batch", type=_positive_int, default=1,
                   help="environments per worker, their actions in shared forward passes (faster for the "
                        "transformer; every --batch >= 2 gives the same results, which differ at round-off "
                        "from --batch 1's)")
    p.set_defaults(func=_cmd_eval)

    p = sub.add_parser("pretrain", help="demos + BC with the task's calibrated defaults (30-75%% success)")
    p.add_argument("--task", type=_task, required=True)
    p.add_argument("--out", required=True, help="folder for demos.hdf5 and policy/")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--demos", type=_positive_int, help="override the task's demo count")
    p.add_argument("--noise", type=float, help="override the task's demo noise")
    p.add_argument("--jitter", type=float, help="override the task's demo jitter")
    p.add_argument("--epochs", type=_positive_int, help="override the training epochs")
    p.add_argument("--eval-n", type=_non_negative_int, default=50, help="rollouts to evaluate the result (0: none)")
    p.add_argument("--workers", type=_positive_int, default=1)
    p.add_argument("--overwrite", action="store_true")
    p.set_defaults(func=_cmd_pretrain)

    p = sub.add_parser("interact", help="run a policy with a user who stops and corrects it")
    p.add_argument("--task", type=_task, required=True)
    p.add_argument("--policy", required=True, help="checkpoint file or run folder")
    p.add_argument("--user", default="simulated", help="who corrects the robot (default simulated)")
    p.add_argument("--feedback", default="long", help="long (directional), short (object-centric) or none")
    p.add_argument("--n", type=_positive_int, default=100, help="episodes (default 100)")
    p.add_argument("--intervene", action="store_true", help="after a stop, take over, then hand back")
    p.add_argument("--k", type=_positive_int, default=DEFAULT_K,
                   help="pre-intervention steps before a stop (default %(default)s)")
    p.add_argument("--max-stops", type=_positive_int, default=3, help="stops per episode with --intervene")
    p.add_argument("--vague-rate", type=float, default=0.0, help="share of vague corrections")
    p.add_argument("--wrong-rate", type=float, default=0.0, help="share of corrections in the wrong direction")
    p.add_argument("--reference", default="plan", choices=("plan", "teacher", "auto"),
                   help="with the simulated user: whose action it corrects toward, the task's plan expert kept in "
                        "step (default), its Markov teacher, or auto (the teacher where the task has one that "
                        "passed its check)")
    p.add_argument("--readback", default=DEFAULT_CRITIC,
                   help="with --user keyboard: the critic that says back what it made of each correction "
                        "before it is used (none: off)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True, help="output HDF5 file")
    p.add_argument("--overwrite", action="store_true")
    p.set_defaults(func=_cmd_interact)

    from olaf.critic import CRITICS, DEFAULT_CRITIC
    from olaf.critic.base import PROTOCOLS
    from olaf.critic.cache import DEFAULT_CACHE
    from olaf.critic.ground import GRIPPER_RULES, OTHER_AXES, YAW_RULES
    from olaf.critic.proposals import PROPOSALS
    from olaf.critic.scene import HOLD_RULES
    from olaf.relabel import CHOSEN_GROUNDED, MODES, RULES, WINDOWS, RelabelConfig

    relabel_defaults = RelabelConfig()

    def critic_args(p: argparse.ArgumentParser) -> None:
        p.add_argument("--cache", default=str(DEFAULT_CACHE), help="answer cache folder (default %(default)s)")
        p.add_argument("--no-cache", action="store_true", help="do not read or write the answer cache")
        p.add_argument("--option", action="append", default=[], metavar="KEY=VALUE",
                       help="openai backend option: base_url, model, api_key_env, timeout, max_retries, ...")
        p.add_argument("--no-feedback", action="store_true", help="leave the correction out (the ablation)")

    p = sub.add_parser("relabel", help="relabel the steps before each stop with the critic's choice")
    p.add_argument("interactions", help="interaction dataset (from olaf interact)")
    p.add_argument("--out", required=True, help="output HDF5 file")
    p.add_argument("--critic", default=DEFAULT_CRITIC, choices=CRITICS, help="default %(default)s")
    p.add_argument("--proposal", default=relabel_defaults.proposal, choices=PROPOSALS, help="default %(default)s")
    p.add_argument("--scale", type=float, default=relabel_defaults.scale,
                   help="unit move size in action units (default %(default)s)")
    p.add_argument("--mode", default=relabel_defaults.mode, choices=MODES,
                   help="basic: one query per stop (default); full: one per step")
    p.add_argument("--protocol", default=relabel_defaults.protocol, choices=PROTOCOLS,
                   help="LLM answer protocol (openai; default %(default)s)")
    p.add_argument("--k", type=_positive_int, help="steps before each stop (default: the dataset's K)")
    p.add_argument("--temperature", type=float, default=relabel_defaults.temperature)
    p.add_argument("--window", default=relabel_defaults.window, choices=WINDOWS,
                   help="each: the chosen move on each step's own action (default); stop: the paper's text, "
                        "the stop's action plus the move on every step")
    p.add_argument("--rule", default=relabel_defaults.rule, choices=RULES,
                   help="paper: the chosen candidate (default); grounded: the reader's intent grounded in each "
                        "window step's state text, a full action per step (embedded, keyword or oracle critic); "
                        "teacher: the reference expert's action (a ceiling, simulated-user data)")
    chosen = "default with --rule grounded, as chosen on development seeds: "
    p.add_argument("--other", choices=OTHER_AXES,
                   help="the grounded rule's axes the correction does not name "
                        f"({chosen}{CHOSEN_GROUNDED['other']})")
    p.add_argument("--gripper", choices=GRIPPER_RULES,
                   help="the grounded rule's gripper where the words name none: keep (the policy's), scene "
                        "(closed where the state text shows the robot holding the object or at it) or aligned "
                        "(at it only once turned onto its angle in the text) "
                        f"({chosen}{CHOSEN_GROUNDED['gripper']})")
    p.add_argument("--yaw", choices=YAW_RULES,
                   help="the grounded rule's yaw where the words name no turn: keep (the policy's) or object "
                        "(toward the stage object's angle in the state text, before holding it; a turn the words "
                        f"ask toward an object follows the same profile) ({chosen}{CHOSEN_GROUNDED['yaw']})")
    p.add_argument("--hold", choices=HOLD_RULES,
                   help="which gripper openings in the state text the grounded rule reads as holding the object: "
                        "any (between shut and half open) or task (the task's band, where its demos grasp it) "
                        f"({chosen}{CHOSEN_GROUNDED['hold']})")
    p.add_argument("--overwrite", action="store_true")
    critic_args(p)
    p.set_defaults(func=_cmd_relabel)

    p = sub.add_parser("critic-eval", help="critics' choices at each stop scored against the oracle's")
    p.add_argument("interactions", nargs="+", help="interaction datasets from the simulated user")
    p.add_argument("--critic", action="append", choices=CRITICS,
                   help=f"critic to score (repeat; default {DEFAULT_CRITIC})")
    p.add_argument("--json", type=_writable_file, help="write the full report here")
    p.add_argument("--limit", type=_positive_int, help="score at most this many stops of each dataset")
    p.add_argument("--protocol", default=relabel_defaults.protocol, choices=PROTOCOLS,
                   help="LLM answer protocol (openai; default %(default)s)")
    critic_args(p)
    p.set_defaults(func=_cmd_critic_eval)

    from olaf.critic.readers import READERS

    p = sub.add_parser("read", help="read a text file of corrections (one per line) and print what each means")
    p.add_argument("file", help="a text file, one correction per line ('-': standard input)")
    p.add_argument("--task", type=_task, required=True, help="the task whose scene names the objects")
    p.add_argument("--reader", default="embedded", choices=READERS.names(),
                   help="embedded (default: the parser, the model's heads where it finds nothing), rules, heads, "
                        "keyword")
    p.set_defaults(func=_cmd_read)

    from olaf.envs.display import MAX_SIZE as DISPLAY_MAX
    from olaf.envs.display import MIN_SIZE as DISPLAY_MIN

    p = sub.add_parser("serve", help="teach the robot from a web page (camera view, stop, correct, teleoperate)")
    p.add_argument("--task", type=_task, required=True)
    p.add_argument("--policy", required=True, help="checkpoint file or run folder")
    p.add_argument("--out", default="interactions.hdf5", help="interaction dataset to write")
    p.add_argument("--demos", help="demos for retraining from the page (default: beside the policy)")
    p.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1)")
    p.add_argument("--port", type=_int_between(0, 65535), default=8000, help="TCP port (0: any free one)")
    p.add_argument("--token", help="required on every request when not bound to loopback (or OLAF_SERVE_TOKEN)")
    p.add_argument("--k", type=_positive_int, default=DEFAULT_K, help="pre-intervention steps (default %(default)s)")
    p.add_argument("--max-stops", type=_positive_int, default=3)
    p.add_argument("--hz", type=_number_at_least(0, above=True), default=20.0,
                   help="robot speed in steps per second (default 20)")
    p.add_argument("--readback", default=DEFAULT_CRITIC,
                   help="critic that says back what it made of each correction before it is used "
                        "(embedded, keyword, openai, ...; none: off)")
    p.add_argument("--display", type=_int_between(DISPLAY_MIN, DISPLAY_MAX, zero=True), default=480,
                   help="size of the people's view (front and wrist cameras, apart from the policy's 84x84; "
                        "0: off)")
    p.add_argument("--overwrite", action="store_true")
    p.set_defaults(func=_cmd_serve)

    from olaf.experiments.config import PRESETS
    from olaf.experiments.executors import EXECUTORS

    p = sub.add_parser("experiment", help="run a grid of task x method x seed and write the paper's tables")
    p.add_argument("config", help=f"a preset ({', '.join(PRESETS)}) or a JSON config file")
    p.add_argument("--out", help="results folder (default runs/<config name>); a rerun resumes it")
    p.add_argument("--executor", default="local", choices=EXECUTORS, help="local processes or a Ray cluster")
    p.add_argument("--workers", type=_positive_int, default=2, help="parallel jobs (local) or CPUs (local Ray)")
    p.add_argument("--address", help="Ray cluster address (with --executor ray; default: start a local one)")
    p.add_argument("--critic", choices=CRITICS, help="override the config's critic")
    p.add_argument("--tasks", help="override the tasks, comma-separated")
    p.add_argument("--seeds", help="override the seeds, comma-separated")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a config key")
    p.add_argument("--option", action="append", default=[], metavar="KEY=VALUE",
                   help="openai critic option: base_url, model, api_key_env, ...")
    p.add_argument("--overwrite", action="store_true", help="delete the results folder and start over")
    p.set_defaults(func=_cmd_experiment)

    p = sub.add_parser("report", help="rewrite an experiment folder's tables and plots from what has finished, "
                                      "or pool folders that ran one config on different seeds")
    p.add_argument("results", nargs="+", help="experiment results folder(s); several are pooled into --out")
    p.add_argument("--out", help="folder of a pooled report (config.json, sources.json, tables, plots)")
    p.set_defaults(func=_cmd_report)

    p = sub.add_parser("archive", help="copy an experiment folder's results without its data (config, run log, "
                                       "finished stages): olaf report and compare read it")
    p.add_argument("results", help="experiment results folder")
    p.add_argument("out", help="the archive's folder (new; written beside, then renamed)")
    p.set_defaults(func=_cmd_archive)

    p = sub.add_parser("compare", help="two experiment folders on the same seeds, method by method: "
                                       "A - B paired by seed and test rollout, with 95%% intervals")
    p.add_argument("a", help="experiment results folder A")
    p.add_argument("b", help="experiment results folder B (the same seeds, another setting)")
    p.add_argument("--out", type=_writable_file, help="also write the table (markdown) here")
    p.set_defaults(func=_cmd_compare)

    p = sub.add_parser("export", help="write an olaf dataset in another format (LeRobotDataset v3.0)")
    p.add_argument("dataset", help="olaf dataset (demos, interactions or relabeled interactions)")
    p.add_argument("out", help="output folder (written beside, then renamed: never half written)")
    p.add_argument("--format", choices=["lerobot"], default="lerobot")
    p.add_argument("--videos", action=argparse.BooleanOptionalAction, default=True,
                   help="cameras as AV1 MP4 (default) or, with --no-videos, PNG images inside the Parquet files")
    p.add_argument("--fps", type=_positive_int, default=20, help="frames per second (our tasks' control rate: 20)")
    p.add_argument("--overwrite", action="store_true")
    p.set_defaults(func=_cmd_export)

    p = sub.add_parser("import-lerobot", help="read a LeRobotDataset v3.0 folder (low-dim state) as an olaf dataset")
    p.add_argument("folder", help="LeRobotDataset folder (with meta/info.json)")
    p.add_argument("out", type=_writable_file, help="output olaf dataset (.hdf5)")
    p.add_argument("--overwrite", action="store_true")
    p.set_defaults(func=_cmd_import_lerobot)

    p = sub.add_parser("tasks", help="list the tasks")
    p.set_defaults(func=_cmd_tasks)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except (OlafError, ValueError) as exc:
        print(f"olaf {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # the filesystem said no (read-only folder, full disk, missing path)
        print(f"olaf {args.command}: error: {exc.strerror or exc}: {exc.filename or ''}".rstrip(": "),
              file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"olaf {args.command}: interrupted; what finished is kept (training resumes with --resume, "
              "experiments by rerunning the same command)", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
