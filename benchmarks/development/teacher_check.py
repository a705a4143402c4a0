"""Is the teacher behind the simulated user sound? Drive, take over, and label robot states.

The simulated user's corrections and the oracle come from a reference expert's action at the
robot's state. Three checks of that reference, for the plan expert (``plan``: the scripted
state machine, kept in step along the robot's trajectory as the simulated user keeps it) and
the Markov teacher (``teacher``: the same waypoints chosen from the state alone):

* ``drive``: success driving from reset, and taking over from the robot's own states at its
  stops in an interaction dataset (the state the user stopped it in), within ``--budget`` steps.
* ``label``: for each seed of a finished experiment, the interaction dataset with the robot's
  actions replaced by the reference's, on every robot step (``all``: DAgger), on the K steps
  before each stop (``window``), or from each mistake's onset to its stop (``onset``) (with
  ``--label nearest``: the paper's one-dimensional relabel nearest to it, what a perfect critic
  choosing per step among the paper's candidates could give); then
  retraining on demos + that data exactly as an experiment cell does (checkpoint chosen on
  validation rollouts, scored on the shared test rollouts), side by side with the experiment's
  BC cell on the same test rollouts (paired difference with a 95% bootstrap interval).

    .venv/bin/python benchmarks/development/teacher_check.py drive runs/exp/dev_can --seeds 90 91 92
    .venv/bin/python benchmarks/development/teacher_check.py label runs/exp/dev_can --seeds 90 91 92 \
        --reference plan teacher --scope all window onset --workers 2
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from olaf.data.hdf5 import env_args_of, episode_names, open_dataset, read_episode
from olaf.data.interactions import CORRECTIONS_KEY, pre_intervention_steps
from olaf.data.recording import recording
from olaf.data.schema import ActionMode
from olaf.envs import env_from_args, make_expert
from olaf.envs.base import TaskEnv
from olaf.envs.expert import ScriptedExpert

REFERENCES = ("plan", "teacher")
SCOPES = ("all", "window", "onset")
LABELS = ("action", "nearest")  # the reference's action, or the paper's candidate nearest to it


def reference_expert(env: TaskEnv, reference: str, seed: int = 0) -> ScriptedExpert:
    from olaf.errors import OlafError

    try:
        return make_expert(env, seed=seed, reference=reference)
    except OlafError as error:
        sys.exit(str(error))


def restore(env: TaskEnv, first: np.ndarray, state: np.ndarray, t: int) -> None:
    """The env in ``state`` at step ``t``, with the object's resting height from the episode's first state."""
    env.replay_state(first, 0)
    env.set_state(state)
    env.t = t


def run_from(env: TaskEnv, expert: ScriptedExpert, budget: int) -> bool:
    for _ in range(budget):
        expert.sync()
        result = env.step(expert.act())
        if result.success:
            return True
    return False


def drive(args: argparse.Namespace) -> None:
    rows = []
    for seed in args.seeds:
        path = Path(args.experiment) / args.task / f"seed{seed}" / f"{args.interactions}.hdf5"
        with open_dataset(path) as f:
            env = env_from_args(env_args_of(f), str(path))
            episodes = [read_episode(f["data"][n]) for n in episode_names(f)]
        for reference in args.reference:
            wins, t0 = 0, time.time()
            for s in range(args.n):
                env.reset(seed=10_000 + s)
                wins += run_from(env, reference_expert(env, reference, s), env.horizon)
            takeovers, takeover_wins = 0, 0
            for episode in episodes:
                table = episode.tables[CORRECTIONS_KEY]
                for stop, state in zip(table["step"], table["state"]):
                    restore(env, episode.states[0], state, int(stop))
                    expert = reference_expert(env, reference, int(stop))
                    if reference == "plan":  # the simulated user's shadow: synced at the stop
                        expert.goto(expert.phases_by_stage.get(env.stage(), (expert.phase,))[0])
                    takeovers += 1
                    takeover_wins += run_from(env, expert, args.budget)
            rows.append((seed, reference, wins, args.n, takeover_wins, takeovers, time.time() - t0))
            print(f"seed {seed} {reference}: from reset {wins}/{args.n}, from the robot's stops "
                  f"{takeover_wins}/{takeovers} within {args.budget} steps ({time.time() - t0:.0f} s)", flush=True)
        env.close()
    print("\n| seed | reference | from reset | from the robot's stops |\n|---|---|---|---|")
    for seed, ref, w, n, tw, tn, _ in rows:
        print(f"| {seed} | {ref} | {w}/{n} ({100 * w / n:.0f}%) | {tw}/{tn} ({100 * tw / max(tn, 1):.0f}%) |")


def nearest_candidate(original: np.ndarray, wanted: np.ndarray) -> np.ndarray:
    """Of the paper's relabels (onedim+original, move 0.2, the gripper open or closed), the one
    nearest ``wanted``: what a perfect critic choosing per step among the paper's candidates gives."""
    from olaf.critic.intent import ONEDIM_MOVES
    from olaf.critic.proposals import Proposal

    proposal = Proposal()
    grip = 1.0 if wanted[6] > 0 else -1.0
    options = [proposal.apply(original, i, grip) for i in range(len(ONEDIM_MOVES))]
    return min(options, key=lambda a: float(np.linalg.norm((a - wanted)[:6])))


def label_episode(env: TaskEnv, episode, reference: str, scope: str, k: int,
                  how: str = "action") -> tuple[np.ndarray, int]:
    """The episode's actions with the reference's on the scope's robot steps, and how many changed."""
    table = episode.tables[CORRECTIONS_KEY]
    modes = episode.action_modes
    chosen: set[int] = set()
    if scope == "all":
        chosen = {i for i in range(len(episode)) if modes[i] == int(ActionMode.ROBOT)}
    for stop, onset in zip(table["step"], table["onset"]):
        if scope == "window":
            chosen.update(pre_intervention_steps(modes, int(stop), k))
        elif scope == "onset":
            start = int(onset) if onset >= 0 else int(stop) - k
            chosen.update(i for i in range(max(start, 0), int(stop)) if modes[i] == int(ActionMode.ROBOT))
    from olaf.relabel import reference_actions

    actions = episode.actions.copy()
    reference_expert(env, reference)  # a reference the task lacks ends the script in one line
    # the expert in step along the trajectory, as the simulated user's shadow (the relabel rule "teacher")
    for i, action in reference_actions(env, episode, chosen, reference).items():
        actions[i] = action if how == "action" else nearest_candidate(episode.actions[i], action)
    return actions, len(chosen)


def write_labeled(source: Path, out: Path, reference: str, scope: str, k: int, how: str) -> dict:
    from olaf.data.episode import Episode

    changed, steps = 0, 0
    with open_dataset(source) as f:
        env = env_from_args(env_args_of(f), str(source))
        attrs = {"olaf_teacher_label": {"reference": reference, "scope": scope, "k": k, "label": how,
                                        "source": str(source)}}
        with recording(out, env_args_of(f), attrs, overwrite=True, progress=False) as rec:
            for name in episode_names(f):
                episode = read_episode(f["data"][name])
                actions, n = label_episode(env, episode, reference, scope, k, how)
                changed += n
                steps += len(episode)
                rec.add(Episode(obs=episode.obs, next_obs=episode.next_obs, actions=actions, rewards=episode.rewards,
                                dones=episode.dones, states=episode.states, action_modes=episode.action_modes,
                                attrs=episode.attrs, extras=episode.extras, tables=episode.tables))
        env.close()
    return {"labeled_steps": changed, "steps": steps}


def cell(job: tuple[str, str, int, str, str, str, int, str]) -> dict:
    """Label, retrain and test one (seed, reference, scope), resumable through its marker."""
    from olaf.evaluate import evaluate
    from olaf.experiments.report import load_saved_config
    from olaf.seeds import EVAL_SEED_BASE
    from olaf.train import train

    experiment, task, seed, interactions, reference, scope, k, how = job
    folder = Path(experiment) / task / f"seed{seed}" / "teacher_check"
    folder.mkdir(parents=True, exist_ok=True)
    key = f"{reference}-{scope}" + (f"-k{k}" if scope == "window" else "") + ("" if how == "action" else f"-{how}")
    marker = folder / f"{key}.done.json"
    if marker.exists():
        return json.loads(marker.read_text())
    t0 = time.time()
    data = folder / f"{key}.hdf5"
    counts = write_labeled(Path(experiment) / task / f"seed{seed}" / f"{interactions}.hdf5", data, reference, scope, k,
                           how)
    config = load_saved_config(experiment)
    demos = Path(experiment) / task / f"seed{seed}" / "pretrain" / "demos.hdf5"
    # the experiment's own BC cell's training (architecture, schedule, recipe), its checkpoint chosen on validation
    train_config = config.train_config(task, [str(demos), str(data)], seed, select="validation")
    metrics = train(train_config, folder / key, resume=True, progress=False)
    chosen = folder / key / f"epoch_{metrics['best_epoch']}.pt"
    result = evaluate(chosen, task, n=config.retrain.test_n, seed=EVAL_SEED_BASE, progress=False)
    out = {"seed": seed, "reference": reference, "scope": scope, "k": k, "label": how, **counts,
           "selected_epoch": metrics["best_epoch"], "validation_success_rate": metrics["best_success_rate"],
           "test_success_rate": result.success_rate, "test_outcomes": [int(e["success"]) for e in result.episodes],
           "seconds": time.time() - t0}
    marker.write_text(json.dumps(out))
    return out


def label(args: argparse.Namespace) -> None:
    from olaf.stats import paired_bootstrap

    jobs = [(args.experiment, args.task, seed, args.interactions, ref, scope, args.k, args.label)
            for ref in args.reference for scope in args.scope for seed in args.seeds]
    t0 = time.time()
    results = []
    with ProcessPoolExecutor(args.workers) as pool:
        for r in pool.map(cell, jobs):
            results.append(r)
            print(f"seed {r['seed']} {r['reference']}/{r['scope']}: {r['labeled_steps']}/{r['steps']} steps labeled, "
                  f"validation {100 * r['validation_success_rate']:.0f}% (epoch {r['selected_epoch']}), "
                  f"test {100 * r['test_success_rate']:.1f}%  [{time.time() - t0:.0f} s]", flush=True)
    bc = {}
    for seed in args.seeds:
        done = Path(args.experiment) / args.task / f"seed{seed}" / f"{args.baseline}.done.json"
        bc[seed] = json.loads(done.read_text())
    print(f"\n| labels | labeled share | per seed test % | mean test % | minus {args.baseline} (95% CI) |")
    print("|---|---|---|---|---|")
    base = [np.array(bc[s]["test_outcomes"]) for s in args.seeds]
    print(f"| {args.baseline} | - | {' / '.join(f'{100 * b.mean():.0f}' for b in base)} | "
          f"{100 * np.mean([b.mean() for b in base]):.1f} | - |")
    for ref in args.reference:
        for scope in args.scope:
            rows = {r["seed"]: r for r in results if r["reference"] == ref and r["scope"] == scope}
            name = f"{ref}, {scope}" + ("" if args.label == "action" else f", {args.label} candidate")
            outs = [np.array(rows[s]["test_outcomes"]) for s in args.seeds]
            diff = paired_bootstrap(np.stack(outs), np.stack(base)).text()
            labeled = np.sum([rows[s]["labeled_steps"] for s in args.seeds])
            share = labeled / np.sum([rows[s]["steps"] for s in args.seeds])
            per_seed = " / ".join(f"{100 * o.mean():.0f}" for o in outs)
            print(f"| {name} | {100 * share:.0f}% of interaction steps | {per_seed} | "
                  f"{100 * np.mean([o.mean() for o in outs]):.1f} | {diff} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("command", choices=("drive", "label"))
    parser.add_argument("experiment", help="a finished experiment folder (runs/exp/...)")
    parser.add_argument("--task", default="can")
    parser.add_argument("--seeds", type=int, nargs="+", required=True)
    parser.add_argument("--interactions", default="interact_long", help="the interaction dataset's stage key")
    parser.add_argument("--reference", nargs="+", default=list(REFERENCES), choices=REFERENCES)
    parser.add_argument("--scope", nargs="+", default=list(SCOPES), choices=SCOPES)
    parser.add_argument("--k", type=int, default=15)
    parser.add_argument("--label", default="action", choices=LABELS,
                        help="label: the reference's action, or the paper's candidate nearest to it")
    parser.add_argument("--n", type=int, default=30, help="drive: episodes from reset")
    parser.add_argument("--budget", type=int, default=200, help="drive: steps a takeover may take")
    parser.add_argument("--baseline", default="bc-self-imitation", help="label: the cell compared against")
    parser.add_argument("--workers", type=int, default=1)
    args = parser.parse_args()
    drive(args) if args.command == "drive" else label(args)


if __name__ == "__main__":
    main()
