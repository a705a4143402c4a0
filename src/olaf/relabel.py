"""Data synthesis: relabel the K robot steps before each stop with the critic's choice.

For each stop in an interaction dataset the critic sees the state at the stop (``basic``: one
query per correction, its answer applied to all K steps) or at each step (``full``: one query per
step), the correction (or none, for the no-feedback variant) and the candidate actions, and
picks one; the steps' actions are replaced by it (for ``onedim+original``: the policy's action
plus the chosen unit move). The output is the same dataset with, per step,
``relabel_original_actions``, ``relabel_candidate`` (-1 where none) and ``relabel_status``
(0 untouched, 1 relabeled, -1 failed relabel: the action is kept), a ``relabels`` table per
stop, and a JSONL audit log (``<out>.critic.jsonl``) with every prompt and answer.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from olaf.config import Terminated, stop_on_sigterm
from olaf.critic import CRITICS, make_critic
from olaf.critic.base import Decision
from olaf.critic.cache import DEFAULT_CACHE, Ledger
from olaf.critic.proposals import Proposal, check_proposal, to_ints
from olaf.critic.scene import query_at
from olaf.data.episode import Episode
from olaf.data.hdf5 import (
    DatasetWriter,
    check_output_path,
    decode_attr,
    env_args_of,
    episode_names,
    open_dataset,
    read_episode,
)
from olaf.data.schema import CORRECTIONS_KEY, INTV_LABELS_KEY, ActionMode, IntvLabel
from olaf.envs import make_env
from olaf.envs.base import EnvConfig, TaskEnv
from olaf.errors import DatasetError, OlafError

MODES = ("basic", "full")
ORIGINAL_KEY = "relabel_original_actions"
CANDIDATE_KEY = "relabel_candidate"
STATUS_KEY = "relabel_status"
RELABELS_KEY = "relabels"
RELABELED, UNTOUCHED, FAILED = 1, 0, -1


@dataclass
class RelabelConfig:
    critic: str = "embedded"
    proposal: str = "onedim+original"
    scale: float = 0.2
    mode: str = "basic"
    protocol: str = "cot+summary"
    feedback: bool = True  # False: the no-feedback variant (the correction is left out)
    k: int | None = None  # steps before each stop to relabel; None: the dataset's K
    temperature: float = 0.5
    cache_dir: str | None = str(DEFAULT_CACHE)
    options: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.critic not in CRITICS:
            raise OlafError(f"unknown critic {self.critic!r}; known: {', '.join(CRITICS)}")
        check_proposal(self.proposal)
        if self.mode not in MODES:
            raise OlafError(f"unknown mode {self.mode!r}; known: {', '.join(MODES)}")
        if self.k is not None and self.k < 1:
            raise OlafError(f"k must be >= 1, got {self.k}")
        if not 0.0 <= self.temperature <= 2.0:
            raise OlafError(f"temperature must be in [0, 2], got {self.temperature}")


@dataclass
class RelabelSummary:
    path: str
    episodes: int = 0
    stops: int = 0
    relabeled_steps: int = 0
    failed_stops: int = 0
    failed_steps: int = 0
    ledger: Ledger = field(default_factory=Ledger)
    seconds: float = 0.0
    interrupted: bool = False

    def text(self) -> str:
        head = "interrupted; kept" if self.interrupted else "wrote"
        return (f"{head} {self.episodes} episodes to {self.path} in {self.seconds:.0f} s: {self.stops} stops, "
                f"{self.relabeled_steps} steps relabeled, {self.failed_stops} failed relabels "
                f"({self.failed_steps} steps kept their actions)\ncritic: {self.ledger.text()}")


def env_for(f) -> TaskEnv:
    """A low-dimensional copy of the dataset's task environment (for states and scenes)."""
    args = env_args_of(f)
    olaf = args.get("olaf") or {}
    if "config" not in olaf:
        raise DatasetError(f"{f.filename}: env_args has no olaf task config (not written by olaf?)")
    config = dict(olaf["config"])
    config["cameras"] = False
    return make_env(EnvConfig(**config))


def dataset_k(f) -> int:
    """The K the interaction dataset was labeled with (15, the paper's, if it does not say)."""
    interact = decode_attr(f["data"].attrs.get("olaf_interact", "{}"))
    try:
        return int(interact["k"])
    except (TypeError, ValueError, KeyError):
        return 15


def not_interaction(where: str) -> DatasetError:
    return DatasetError(f"{where}: no corrections table or intv_labels: not an interaction dataset "
                        "(write one with `olaf interact`)")


def stops_of(episode: Episode, name: str) -> list[dict[str, Any]]:
    """The stops of an interaction episode, one dict per corrections row."""
    if CORRECTIONS_KEY not in episode.tables or INTV_LABELS_KEY not in episode.extras:
        raise not_interaction(name)
    table = episode.tables[CORRECTIONS_KEY]
    rows = []
    for j in range(len(table["step"])):
        intent = table["intent"][j]
        rows.append({"step": int(table["step"][j]), "text": str(table["text"][j]), "kind": str(table["kind"][j]),
                     "mistake": str(table["mistake"][j]), "intent": json.loads(intent) if intent else None,
                     "state": np.asarray(table["state"][j])})
    return rows


def region(episode: Episode, stop: int, k: int) -> list[int]:
    """The robot steps among the K before a stop."""
    return [i for i in range(max(0, stop - k), min(stop, len(episode)))
            if episode.action_modes[i] == int(ActionMode.ROBOT)]


def _decision_record(decision: Decision) -> dict[str, Any]:
    return {"ok": decision.ok, "index": decision.index, "grip": decision.grip, "action_ints": decision.action_ints,
            "error": decision.error}


def relabel_episode(episode: Episode, name: str, env: TaskEnv, critic, proposal: Proposal, config: RelabelConfig,
                    k: int, audit: Any) -> tuple[Episode, dict[str, int]]:
    """The episode with its pre-intervention actions relabeled (a copy; the input is not changed)."""
    stops = stops_of(episode, name)
    actions = episode.actions.copy()
    status = np.zeros(len(episode), dtype=np.int8)
    candidate = np.full(len(episode), -1, dtype=np.int64)
    labels = episode.extras[INTV_LABELS_KEY].copy()
    rows = {"step": [], "status": [], "candidate": [], "grip": [], "steps": [], "error": [], "intent": [],
            "critic": []}
    counts = {"stops": 0, "relabeled": 0, "failed_stops": 0, "failed_steps": 0}
    for j, stop in enumerate(stops):
        steps = region(episode, stop["step"], k)
        correction = stop["text"] if config.feedback else ""
        decisions: dict[int, Decision] = {}
        if config.mode == "basic" or not steps:
            last = steps[-1] if steps else max(stop["step"] - 1, 0)
            query = query_at(env, stop["state"], correction, episode.actions[last], stop["kind"], stop["intent"])
            decision = critic.decide(query)
            decisions = {i: decision for i in steps}
            _log(audit, name, j, stop["step"], query, decision)
        else:
            for i in steps:
                query = query_at(env, episode.states[i], correction, episode.actions[i], stop["kind"], stop["intent"])
                decisions[i] = critic.decide(query)
                _log(audit, name, j, i, query, decisions[i])
        failed = [i for i in steps if not decisions[i].ok]
        for i in steps:
            labels[i] = int(IntvLabel.PRE_INTERVENTION)
            d = decisions[i]
            if not d.ok:
                status[i] = FAILED
                continue
            actions[i] = proposal.apply(episode.actions[i], d.index, d.grip, d.action_ints)
            status[i] = RELABELED
            candidate[i] = -1 if d.index is None else d.index
        first = decisions[steps[0]] if steps else None
        rows["step"].append(stop["step"])
        rows["status"].append("failed" if failed else ("ok" if steps else "empty"))
        rows["candidate"].append(-1 if first is None or first.index is None else first.index)
        rows["grip"].append(np.nan if first is None or first.grip is None else first.grip)
        rows["steps"].append(len(steps))
        rows["error"].append(next((decisions[i].error for i in failed), ""))
        rows["intent"].append(json.dumps(first.audit.get("intent")) if first else "null")
        rows["critic"].append(config.critic)
        counts["stops"] += 1
        counts["relabeled"] += len(steps) - len(failed)
        counts["failed_steps"] += len(failed)
        counts["failed_stops"] += int(bool(failed))
    out = Episode(obs=episode.obs, next_obs=episode.next_obs, actions=actions, rewards=episode.rewards,
                  dones=episode.dones, states=episode.states, action_modes=episode.action_modes,
                  attrs={**episode.attrs, "relabel_critic": config.critic},
                  extras={**episode.extras, INTV_LABELS_KEY: labels, ORIGINAL_KEY: episode.actions.copy(),
                          CANDIDATE_KEY: candidate, STATUS_KEY: status},
                  tables={**episode.tables, RELABELS_KEY: {
                      "step": np.array(rows["step"], dtype=np.int64),
                      "status": np.array(rows["status"], dtype=object),
                      "candidate": np.array(rows["candidate"], dtype=np.int64),
                      "grip": np.array(rows["grip"], dtype=np.float64),
                      "steps": np.array(rows["steps"], dtype=np.int64),
                      "error": np.array(rows["error"], dtype=object),
                      "intent": np.array(rows["intent"], dtype=object),
                      "critic": np.array(rows["critic"], dtype=object)}})
    return out, counts


def _log(audit: Any, name: str, stop: int, step: int, query, decision: Decision) -> None:
    if audit is None:
        return
    record = {"episode": name, "stop": stop, "step": step, "correction": query.correction, "kind": query.kind,
              "state": query.state_text, "stage": query.scene.stage, "original": to_ints(query.original),
              "decision": _decision_record(decision), "audit": decision.audit}
    audit.write(json.dumps(record, default=_jsonable) + "\n")
    audit.flush()


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return str(value)


def audit_path(out: Path) -> Path:
    return out.with_name(out.name + ".critic.jsonl")


def relabel(interactions: str | Path, out: str | Path, config: RelabelConfig, overwrite: bool = False,
            progress: bool = True, critic=None) -> RelabelSummary:
    """Relabel ``interactions`` into ``out``, episode by episode (each written as soon as it is done)."""
    out = check_output_path(out, overwrite)
    if Path(interactions).resolve() == out.resolve():
        raise OlafError("the output must be a new file, not the interaction dataset itself")
    proposal = Proposal(config.proposal, config.scale)
    summary = RelabelSummary(path=str(out))
    start = time.time()
    with open_dataset(interactions) as f:
        names = episode_names(f)
        for name in names:
            if CORRECTIONS_KEY not in f["data"][name] or INTV_LABELS_KEY not in f["data"][name]:
                raise not_interaction(f"{interactions}: {name}")
        k = config.k or dataset_k(f)
        critic = critic or make_critic(config.critic, proposal, protocol=config.protocol,
                                       cache_dir=config.cache_dir, temperature=config.temperature,
                                       options=config.options)
        env = env_for(f)
        attrs = {key: decode_attr(v) for key, v in f["data"].attrs.items() if key.startswith("olaf_")}
        attrs["olaf_relabel"] = {**asdict(config), "k": k, "source": str(interactions),
                                 "options": {key: v for key, v in config.options.items() if "key" not in key.lower()}}
        total = sum(len(f["data"][n][CORRECTIONS_KEY]["step"]) for n in names)
        writer = DatasetWriter(out, env_args_of(f), overwrite=overwrite, attrs=attrs)
        bar = tqdm(total=total, desc=f"relabel ({config.critic}, {config.mode})", unit="stop", disable=not progress)
        try:
            with stop_on_sigterm(), open(audit_path(out), "w") as audit:
                for name in names:
                    episode = read_episode(f["data"][name])
                    relabeled, counts = relabel_episode(episode, name, env, critic, proposal, config, k, audit)
                    writer.add(relabeled)
                    summary.episodes += 1
                    summary.stops += counts["stops"]
                    summary.relabeled_steps += counts["relabeled"]
                    summary.failed_stops += counts["failed_stops"]
                    summary.failed_steps += counts["failed_steps"]
                    bar.update(counts["stops"])
                    bar.set_postfix(failed=summary.failed_stops, calls=critic.ledger.calls)
        except (KeyboardInterrupt, Terminated):
            summary.interrupted = True
        finally:
            bar.close()
            writer.close()
            env.close()
    summary.ledger = critic.ledger
    summary.seconds = time.time() - start
    return summary
