"""Critic accuracy: each critic's choice at every stop, scored against the oracle's.

The oracle is the simulated user's privileged intent resolved in the same scene, so a critic is
right when it picks the same one-dimensional move and the same gripper value. Scores are split by
feedback kind (long / short / none) and by the simulated user's mistake type, with seconds and
model calls per correction.
"""

from __future__ import annotations

import collections
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tqdm import tqdm

from olaf.critic import critic_traits, make_critic, warm_critic
from olaf.critic.base import DEFAULT_PROTOCOL, Query, stop_query
from olaf.critic.grounded import NO_REFERENCE, oracle_decision
from olaf.critic.proposals import Proposal
from olaf.data.hdf5 import env_args_of, episode_names, open_dataset, read_episode
from olaf.data.interactions import dataset_k, stops_of
from olaf.envs import env_from_args
from olaf.errors import OlafError


@dataclass
class Score:
    stops: int = 0
    correct: int = 0
    move: int = 0
    grip: int = 0
    failures: int = 0

    def add(self, ok: bool, move: bool, grip: bool) -> None:
        self.stops += 1
        self.correct += int(ok and move and grip)
        self.move += int(ok and move)
        self.grip += int(ok and grip)
        self.failures += int(not ok)


@dataclass
class CriticReport:
    critic: str
    by_kind: dict[str, Score] = field(default_factory=lambda: collections.defaultdict(Score))
    by_mistake: dict[tuple[str, str], Score] = field(default_factory=lambda: collections.defaultdict(Score))
    seconds: float = 0.0
    load_seconds: float = 0.0
    calls: int = 0
    cache_hits: int = 0
    examples: list[dict[str, Any]] = field(default_factory=list)  # wrong choices, for reading
    no_reference: collections.Counter = field(default_factory=collections.Counter)  # stops left out, per kind

    def to_dict(self) -> dict[str, Any]:
        def score(s: Score) -> dict[str, Any]:
            n = max(s.stops, 1)
            return {"stops": s.stops, "accuracy": s.correct / n, "move_accuracy": s.move / n,
                    "grip_accuracy": s.grip / n, "failures": s.failures}
        stops = sum(s.stops for s in self.by_kind.values())
        return {"critic": self.critic, "by_kind": {k: score(s) for k, s in self.by_kind.items()},
                "by_mistake": {f"{k}/{m}": score(s) for (k, m), s in self.by_mistake.items()},
                "seconds_per_correction": self.seconds / max(stops, 1), "load_seconds": self.load_seconds,
                "calls_per_correction": self.calls / max(stops, 1), "cache_hits": self.cache_hits,
                "no_reference": dict(self.no_reference), "examples": self.examples[:20]}


def load_queries(paths: list[str | Path], limit: int | None = None) -> list[tuple[Query, str]]:
    """(query at the stop, mistake) for every stop of the interaction datasets (at most ``limit``
    from each)."""
    out = []
    for path in paths:
        taken = 0
        with open_dataset(path) as f:
            env, k = env_from_args(env_args_of(f), str(path)), dataset_k(f)
            try:
                for name in episode_names(f):
                    if limit is not None and taken >= limit:
                        break
                    episode = read_episode(f["data"][name])
                    for stop in stops_of(episode, name):
                        taken += 1
                        if not stop["intent"]:
                            raise OlafError(f"{path}:{name}: a stop without the simulated user's intent; critic-eval "
                                            "needs simulated-user data")
                        query = stop_query(env, episode, stop, k, stop["text"])
                        out.append((query, stop["mistake"]))
            finally:
                env.close()
    return out


def evaluate_critic(name: str, queries: list[tuple[Query, str]], proposal: Proposal | None = None,
                    cache_dir: str | Path | None = None, options: dict | None = None, progress: bool = True,
                    no_feedback: bool = False, protocol: str = DEFAULT_PROTOCOL) -> CriticReport:
    proposal = proposal or Proposal()
    critic = make_critic(name, proposal, protocol=protocol, cache_dir=cache_dir, options=options)
    report = CriticReport(critic=name + (" (no feedback)" if no_feedback else ""))
    if critic_traits(name).loads_model and queries:  # the model's load is a one-off, reported apart
        start = time.perf_counter()
        warm_critic(name)
        report.load_seconds = time.perf_counter() - start
    start = time.perf_counter()
    for query, mistake in tqdm(queries, desc=f"critic-eval {name}", unit="stop", disable=not progress):
        truth = oracle_decision(query)
        if truth.error == NO_REFERENCE:  # nothing to score against: left out, counted
            report.no_reference[query.kind] += 1
            continue
        if no_feedback:
            query = Query(**{**query.__dict__, "correction": ""})
        decision = critic.decide(query)
        move, grip = decision.index == truth.index, decision.grip == truth.grip
        report.by_kind[query.kind].add(decision.ok, move, grip)
        report.by_mistake[(query.kind, mistake)].add(decision.ok, move, grip)
        if not (decision.ok and move and grip):
            report.examples.append({"correction": query.correction, "kind": query.kind, "mistake": mistake,
                                    "chosen": [decision.index, decision.grip_name()],
                                    "oracle": [truth.index, truth.grip_name()], "error": decision.error,
                                    "intent": decision.audit.get("intent")})
    report.seconds = time.perf_counter() - start
    report.calls, report.cache_hits = critic.ledger.calls, critic.ledger.cache_hits
    return report


def markdown(reports: list[CriticReport]) -> str:
    lines = ["| critic | feedback | stops scored | no reference (left out) | accuracy | move | gripper | failures "
             "| s / correction | calls / correction |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for report in reports:
        data = report.to_dict()
        for kind, s in sorted(data["by_kind"].items()):
            lines.append(f"| {report.critic} | {kind} | {s['stops']} | {data['no_reference'].get(kind, 0)} "
                         f"| {s['accuracy']:.0%} | {s['move_accuracy']:.0%} "
                         f"| {s['grip_accuracy']:.0%} | {s['failures']} | {data['seconds_per_correction']:.3f} "
                         f"| {data['calls_per_correction']:.2f} |")
    lines += ["", "| critic | feedback / mistake | stops | accuracy |", "|---|---|---|---|"]
    for report in reports:
        for key, s in sorted(report.to_dict()["by_mistake"].items()):
            lines.append(f"| {report.critic} | {key} | {s['stops']} | {s['accuracy']:.0%} |")
    return "\n".join(lines)
