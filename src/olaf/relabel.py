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
import os
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from olaf.critic import CRITICS, DEFAULT_CRITIC, critic_traits, make_critic
from olaf.critic.backends import check_options
from olaf.critic.base import DEFAULT_PROTOCOL, DEFAULT_TEMPERATURE, Decision, query_at, stop_query
from olaf.critic.cache import DEFAULT_CACHE, Ledger
from olaf.critic.proposals import DEFAULT_PROPOSAL, DEFAULT_SCALE, Proposal, check_proposal, to_ints
from olaf.critic.scene import DEFAULT_HOLD
from olaf.data.episode import Episode
from olaf.data.hdf5 import check_output_path, decode_attr, env_args_of, episode_names, open_dataset, read_episode
from olaf.data.interactions import (
    CANDIDATE_KEY,
    CORRECTIONS_KEY,
    INTV_LABELS_KEY,
    ORIGINAL_KEY,
    RELABELS_KEY,
    STATUS_KEY,
    RelabelStatus,
    check_correction,
    dataset_k,
    instruction_cues,
    label_episode,
    not_interaction,
    pre_intervention_steps,
    stops_of,
)
from olaf.data.recording import recording
from olaf.envs import env_from_args
from olaf.envs.base import TaskEnv
from olaf.errors import DatasetError, OlafError
from olaf.files import exclusive_temp

MODES = ("basic", "full")
WINDOWS = ("each", "stop")
RULES = ("paper", "grounded", "teacher")
# The grounded rule's settings chosen on development seeds (benchmarks/RESULTS.md, "Grounded
# relabeling"): other "object" and gripper "scene" on Can seed 93 (0.62 of the teacher-window ceiling
# with the embedded reader, 0.68 with the oracle), yaw "object" on Square seed 94 (0.68 against 0.22
# without; on Can it changes nothing), hold "any" (the reading every other setting was measured with;
# "task", tried on Threading seed 97, was not chosen). RelabelConfig's own defaults stay as they were,
# so frozen configs keep their meaning; `olaf relabel --rule grounded`, the page's pipeline and
# `make demo` take these.
CHOSEN_GROUNDED = MappingProxyType({"rule": "grounded", "other": "object", "gripper": "scene", "yaw": "object",
                                    "hold": "any"})
# The order a results key names the settings in (olaf.experiments); every field is listed.
_KEY_ORDER = ("critic", "proposal", "mode", "scale", "feedback", "k", "window", "protocol", "temperature", "rule",
              "other", "gripper", "yaw", "hold", "reference")
_KEY_ALWAYS = ("critic", "proposal", "mode", "scale")
_KEY_TOKENS = {"critic": str, "proposal": lambda v: v.replace("+", "_"), "mode": str, "scale": lambda v: f"s{v:g}",
               "feedback": lambda v: "nofb", "k": lambda v: f"k{v}", "window": lambda v: f"win{v}", "protocol": str,
               "temperature": lambda v: f"t{v:g}", "rule": str, "other": lambda v: f"other{v}",
               "gripper": lambda v: f"grip{v}", "yaw": lambda v: f"yaw{v}", "hold": lambda v: f"hold{v}",
               "reference": lambda v: f"ref{v}"}


@dataclass
class RelabelConfig:
    """How the steps before each stop are relabeled: the one settings object of ``olaf relabel``,
    an experiment method's ``relabel`` and the page's pipeline. The defaults are the paper's, but
    ``window``: the paper gives all K steps the one action the critic chose at the stop
    (``"stop"``: the stop's last policy action plus the move, constant over the window); olaf's
    default has been to add the chosen move to each step's own action (``"each"``), and stays so
    that earlier results and frozen configs keep their meaning. Basic mode only."""

    critic: str | None = None  # None: the default critic (embedded), or an experiment's "critic"
    proposal: str = DEFAULT_PROPOSAL
    scale: float = DEFAULT_SCALE
    mode: str = "basic"  # basic: one query per stop; full: one per step
    protocol: str = DEFAULT_PROTOCOL  # how an LLM critic answers
    feedback: bool = True  # False: the no-feedback variant (the correction is left out)
    k: int | None = None  # steps before each stop to relabel; None: the dataset's K
    temperature: float = DEFAULT_TEMPERATURE
    window: str = "each"  # "each": the move on each step's own action; "stop": the paper's one action for all K
    # "paper": the chosen candidate's action; "grounded": the reader's intent grounded in each window
    # step's own textualized state (olaf.critic.ground), a full action per step; "teacher": the
    # simulated user's reference expert's own action on each window step (a ceiling for experiments:
    # it reads the simulator, no critic is asked)
    rule: str = "paper"
    reference: str = "teacher"  # the "teacher" rule's expert: "teacher" (Markov) or "plan"
    other: str = "hold"  # the grounded rule's axes the correction does not name (olaf.critic.ground.OTHER_AXES)
    # the grounded rule's gripper where the words name none: "keep" (the policy's), "scene" (closed where
    # the text shows the robot holding the object or at it) or "aligned" (at it and turned onto its angle in
    # the text; olaf.critic.ground.GRIPPER_RULES)
    gripper: str = "keep"
    # the grounded rule's yaw where the words name no turn: "keep" (the policy's) or "object" (toward the
    # stage object's angle in the text before the robot holds it, at the demos' yaw profile, which a turn
    # the words ask toward an object then follows too; olaf.critic.ground.YAW_RULES)
    yaw: str = "keep"
    # which gripper openings in the text the grounded rule reads as holding the object: "any" (between
    # shut on nothing and half open) or "task" (the task's own band, where its demos hold it;
    # olaf.critic.scene.HOLD_RULES)
    hold: str = DEFAULT_HOLD

    def __post_init__(self) -> None:
        if self.critic is not None:
            CRITICS.check(self.critic)
        check_proposal(self.proposal)
        Proposal(self.proposal, self.scale)
        if self.mode not in MODES:
            raise OlafError(f"unknown mode {self.mode!r}; known: {', '.join(MODES)}")
        if self.k is not None and self.k < 1:
            raise OlafError(f"k must be >= 1, got {self.k}")
        if not 0.0 <= self.temperature <= 2.0:
            raise OlafError(f"temperature must be in [0, 2], got {self.temperature}")
        if self.window not in WINDOWS:
            raise OlafError(f"unknown window {self.window!r}; known: {', '.join(WINDOWS)}")
        if self.rule not in RULES:
            raise OlafError(f"unknown relabel rule {self.rule!r}; known: {', '.join(RULES)}")
        from olaf.critic.ground import GRIPPER_RULES, OTHER_AXES, YAW_RULES
        from olaf.critic.scene import HOLD_RULES

        if self.other not in OTHER_AXES:
            raise OlafError(f"unknown setting other {self.other!r} for the grounded rule; "
                            f"known: {', '.join(OTHER_AXES)}")
        if self.gripper not in GRIPPER_RULES:
            raise OlafError(f"unknown setting gripper {self.gripper!r} for the grounded rule; "
                            f"known: {', '.join(GRIPPER_RULES)}")
        if self.yaw not in YAW_RULES:
            raise OlafError(f"unknown setting yaw {self.yaw!r} for the grounded rule; known: {', '.join(YAW_RULES)}")
        if self.hold not in HOLD_RULES:
            raise OlafError(f"unknown setting hold {self.hold!r} for the grounded rule; known: {', '.join(HOLD_RULES)}")
        if self.hold != DEFAULT_HOLD and self.rule != "grounded":
            raise OlafError(f"hold {self.hold!r} is a setting of the grounded rule; rule {self.rule!r} does not "
                            "ground actions in each step's state text")
        if self.gripper != "keep" and self.rule != "grounded":
            raise OlafError(f"gripper {self.gripper!r} is a setting of the grounded rule; rule {self.rule!r} keeps "
                            "the policy's gripper or writes its own")
        if self.yaw != "keep" and self.rule != "grounded":
            raise OlafError(f"yaw {self.yaw!r} is a setting of the grounded rule; rule {self.rule!r} keeps the "
                            "policy's yaw or writes its own")
        if self.rule == "grounded" and self.critic is not None and critic_traits(self.critic).writes_actions:
            raise OlafError(f"the grounded rule grounds a reader's intent; the {self.critic} critic writes actions "
                            "(use embedded, heads, keyword or oracle)")
        if self.window == "stop" and self.mode != "basic":
            raise OlafError("window 'stop' (one action for all K steps) needs mode 'basic' (one query per stop)")

    def resolved(self, default_critic: str = DEFAULT_CRITIC) -> RelabelConfig:
        """These settings with the critic named (``default_critic`` where it was left out)."""
        return replace(self, critic=self.critic or default_critic)

    def key(self) -> str:
        """A name for a relabeling with these settings: the critic, proposal, mode and scale, then
        every other setting that differs from its default (``nofb``, ``k30``, ``structured``...)."""
        defaults = RelabelConfig()
        parts = [_KEY_TOKENS[name](getattr(self, name)) for name in _KEY_ORDER
                 if name in _KEY_ALWAYS or getattr(self, name) != getattr(defaults, name)]
        return "_".join(parts)


@dataclass
class RelabelSummary:
    path: str
    episodes: int = 0
    stops: int = 0
    relabeled_steps: int = 0
    failed_stops: int = 0
    failed_steps: int = 0
    flagged_stops: int = 0  # corrections that read as instructions to the model (relabels/flags)
    ledger: Ledger = field(default_factory=Ledger)
    seconds: float = 0.0
    interrupted: bool = False

    def text(self) -> str:
        head = "interrupted; kept" if self.interrupted else "wrote"
        return (f"{head} {self.episodes} episodes to {self.path} in {self.seconds:.0f} s: {self.stops} stops, "
                f"{self.relabeled_steps} steps relabeled, {self.failed_stops} failed relabels "
                f"({self.failed_steps} steps kept their actions)\ncritic: {self.ledger.text()}"
                + (f"\nflagged: {self.flagged_stops} corrections read as instructions to the model, not about the "
                   "robot (relabels/flags; check those relabels)" if self.flagged_stops else ""))


def _refusal(correction: str) -> str:
    """Why the critic is not asked about this correction ("" : it is), by the same rule every
    entry point applies (olaf.data.interactions.check_correction); no feedback is never refused."""
    if not correction:
        return ""
    try:
        check_correction(correction)
    except OlafError as exc:
        return f"correction refused: {exc}"
    return ""


def _decision_record(decision: Decision) -> dict[str, Any]:
    return {"ok": decision.ok, "index": decision.index, "grip": decision.grip, "action_ints": decision.action_ints,
            "error": decision.error}


def relabel_episode(episode: Episode, name: str, env: TaskEnv, critic, proposal: Proposal, config: RelabelConfig,
                    k: int, audit: Any) -> tuple[Episode, dict[str, int]]:
    """The episode with its pre-intervention actions relabeled (a copy; the input is not changed)."""
    stops = stops_of(episode, name)
    actions = episode.actions.copy()
    status = np.full(len(episode), int(RelabelStatus.UNTOUCHED), dtype=np.int8)
    candidate = np.full(len(episode), -1, dtype=np.int64)
    # Pre-intervention is what this relabeling's window covers (its K may differ from the interaction's).
    labels = label_episode(episode.action_modes, [stop["step"] for stop in stops], k)
    rows = {"step": [], "status": [], "candidate": [], "grip": [], "steps": [], "error": [], "intent": [],
            "critic": [], "flags": []}
    counts = {"stops": 0, "relabeled": 0, "failed_stops": 0, "failed_steps": 0, "flagged": 0}
    windows = [pre_intervention_steps(episode.action_modes, stop["step"], k) for stop in stops]
    # the teacher rule: the reference's actions on every window, from one replay of the episode
    teacher = (reference_actions(env, episode, {i for w in windows for i in w}, config.reference)
               if config.rule == "teacher" else {})
    for j, (stop, steps) in enumerate(zip(stops, windows, strict=True)):
        correction = stop["text"] if config.feedback else ""
        flags = instruction_cues(correction)
        decisions: dict[int, Decision] = {}
        refused = _refusal(correction)
        if refused:  # a correction no entry point would have taken (a dataset from elsewhere): a failed relabel
            decisions = {i: Decision(False, error=refused) for i in steps}
        elif config.rule == "teacher":  # the reference's own action: no critic is asked
            decisions = {i: Decision(True, audit={"intent": None, "rule": "teacher"}) for i in steps}
        elif config.mode == "basic" or not steps:
            query = stop_query(env, episode, stop, k, correction)
            decision = critic.decide(query)
            decisions = {i: decision for i in steps}
            _log(audit, name, j, stop["step"], query, decision, flags)
        else:
            for i in steps:
                query = query_at(env, episode.states[i], correction, episode.actions[i], stop["kind"], stop["intent"])
                decisions[i] = critic.decide(query)
                _log(audit, name, j, i, query, decisions[i], flags)
        ruled = teacher  # a full action per step, where the rule gives one
        if config.rule == "grounded" and steps:
            decisions, ruled = _grounded(env, episode, steps, decisions, config.other, config.gripper, config.yaw,
                                         config.hold)
        failed = [i for i in steps if not decisions[i].ok]
        for i in steps:
            d = decisions[i]
            if not d.ok:
                status[i] = int(RelabelStatus.FAILED)
                continue
            base = episode.actions[steps[-1] if config.window == "stop" else i]  # "stop": the query's original
            status[i] = int(RelabelStatus.RELABELED)
            if config.rule != "paper":
                actions[i] = ruled[i]
                continue
            actions[i] = proposal.apply(base, d.index, d.grip, d.action_ints)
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
        rows["flags"].append(json.dumps(flags))
        counts["flagged"] += int(bool(flags))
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
                      "critic": np.array(rows["critic"], dtype=object),
                      "flags": np.array(rows["flags"], dtype=object)}})
    return out, counts


def _grounded(env: TaskEnv, episode: Episode, steps: list[int], decisions: dict[int, Decision],
              other: str, gripper: str, yaw: str, hold: str) -> tuple[dict[int, Decision], dict[int, np.ndarray]]:
    """The window's decisions (a step the rule cannot ground becomes a failed one) and each grounded
    step's action: the reader's intent grounded in the step's scene rebuilt from its state text alone."""
    from olaf.critic.ground import grounded_action
    from olaf.critic.intent import Intent
    from olaf.critic.scene import text_only_scene

    scenes = {}
    for i in steps:
        env.set_state(episode.states[i])
        scenes[i] = text_only_scene(env.name, env.state_text(), hold)
    anchor, end = scenes[steps[0]], scenes[steps[-1]]
    out, actions = dict(decisions), {}
    for i in steps:
        d = decisions[i]
        if not d.ok:
            continue
        intent = (d.audit or {}).get("intent")
        if not isinstance(intent, dict):
            out[i] = Decision(False, error="the grounded rule needs the reader's intent", audit=d.audit)
            continue
        action = grounded_action(Intent(**intent), scenes[i], anchor, episode.actions[i], other, end, gripper, yaw)
        if action is None:
            out[i] = Decision(False, error="the state text gives nothing to ground the intent in", audit=d.audit)
        else:
            actions[i] = action
    return out, actions


def reference_actions(env: TaskEnv, episode: Episode, steps: set[int], reference: str) -> dict[int, np.ndarray]:
    """The reference expert's action at each of ``steps``, the expert kept in step along the
    episode's trajectory from its start, as the simulated user keeps its reference (one replay)."""
    from olaf.envs import make_expert

    if not steps:
        return {}
    expert = make_expert(env, seed=0, reference=reference)
    env.set_state(episode.states[0])
    env.t = 0
    env._track_rest_height()  # the object's resting height, from the episode's first state
    wanted = {}
    for i in range(max(steps) + 1):
        env.set_state(episode.states[i])
        env.t = i
        env._track_rest_height()
        expert.sync()
        action = expert.act()
        if i in steps:
            wanted[i] = np.asarray(action, dtype=np.float64)
    return wanted


def _log(audit: Any, name: str, stop: int, step: int, query, decision: Decision, flags: list[str]) -> None:
    if audit is None:
        return
    record = {"episode": name, "stop": stop, "step": step, "correction": query.correction, "flags": flags,
              "kind": query.kind,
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
            progress: bool = True, critic=None, cache_dir: str | Path | None = DEFAULT_CACHE,
            options: dict[str, Any] | None = None) -> RelabelSummary:
    """Relabel ``interactions`` into ``out``, episode by episode (each written as soon as it is done).
    ``cache_dir`` holds the critic's answers (None: no cache); ``options`` go to its backend."""
    out = check_output_path(out, overwrite)
    if Path(interactions).resolve() == out.resolve():
        raise OlafError("the output must be a new file, not the interaction dataset itself")
    config = config.resolved()
    options = dict(options or {})
    check_options(options)  # they are saved in the output's attributes
    proposal = Proposal(config.proposal, config.scale)
    summary = RelabelSummary(path=str(out))
    start = time.time()
    with open_dataset(interactions) as f:
        names = episode_names(f)
        for name in names:
            if CORRECTIONS_KEY not in f["data"][name] or INTV_LABELS_KEY not in f["data"][name]:
                raise not_interaction(f"{interactions}: {name}")
        k = config.k or dataset_k(f)
        critic = critic or make_critic(config.critic, proposal, protocol=config.protocol, cache_dir=cache_dir,
                                       temperature=config.temperature, options=options)
        env = env_from_args(env_args_of(f), str(interactions))
        if config.rule == "grounded":  # a task with no measured band: said before any critic is asked
            from olaf.critic.scene import hold_band

            try:
                hold_band(type(env), config.hold)
            except OlafError:
                env.close()
                raise
        attrs = {key: decode_attr(v) for key, v in f["data"].attrs.items() if key.startswith("olaf_")}
        attrs["olaf_relabel"] = {**asdict(config), "k": k, "cache_dir": None if cache_dir is None else str(cache_dir),
                                 "options": {key: v for key, v in options.items() if "key" not in key.lower()},
                                 "source": str(interactions)}
        total = sum(len(f["data"][n][CORRECTIONS_KEY]["step"]) for n in names)
        audit_tmp = exclusive_temp(audit_path(out))  # renamed into place at the end, even an early one
        try:
            with recording(out, env_args_of(f), attrs, overwrite=overwrite, total=total, unit="stop",
                           desc=f"relabel ({config.critic}, {config.mode})", progress=progress) as rec, \
                    open(audit_tmp, "w") as audit:
                for name in names:
                    episode = read_episode(f["data"][name])
                    try:
                        relabeled, counts = relabel_episode(episode, name, env, critic, proposal, config, k, audit)
                    except DatasetError as exc:
                        raise DatasetError(f"{interactions}: {exc}") from None
                    rec.add(relabeled)
                    summary.episodes += 1
                    summary.stops += counts["stops"]
                    summary.relabeled_steps += counts["relabeled"]
                    summary.failed_stops += counts["failed_stops"]
                    summary.failed_steps += counts["failed_steps"]
                    summary.flagged_stops += counts["flagged"]
                    rec.bar.update(counts["stops"])
                    rec.bar.set_postfix(failed=summary.failed_stops, calls=critic.ledger.calls)
        finally:
            env.close()
            if audit_tmp.exists():
                os.replace(audit_tmp, audit_path(out))
    summary.interrupted = rec.interrupted
    summary.ledger = critic.ledger
    summary.seconds = time.time() - start
    return summary
