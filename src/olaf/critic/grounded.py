"""Grounded critics: a reader maps the correction to an :class:`Intent`; code picks the move.

Readers: ``embedded`` (an offline language model, :mod:`olaf.critic.embedded`), ``keyword`` (a rule
parser of direction and gripper words, a baseline) and ``oracle`` (the simulated user's
privileged intent: an upper bound for experiments). The scene turns the intent into a candidate:
an explicit direction maps to its move; "toward the can" to the move along which the can is
farthest (sideways first while it is far below); a correction that names no motion to the move
toward the stage's object. The reader's answer is cached (keyed by reader, model and text), so a
rerun needs no model at all; within one critic it is also kept in memory, so Full mode's K queries
about one correction (the same words, each step's own state) read the words once even where the
disk cache is off (``--no-cache``).
"""

from __future__ import annotations

import re
import time
from typing import Any, Protocol

from olaf.critic.base import Decision, Query
from olaf.critic.cache import Cache, Ledger, cache_key
from olaf.critic.intent import Intent, intent_from_simulated, mentioned, move_index, resolve_motion
from olaf.critic.proposals import Proposal, gripper_value
from olaf.critic.scene import Scene, text_only_scene
from olaf.errors import OlafError


class Reader(Protocol):
    name: str
    model_id: str

    def read(self, text: str, scene: Scene) -> tuple[Intent, dict]:
        ...


KEYWORDS = {
    "forward": ("forward", "forwards", "ahead"),
    "backward": ("backward", "backwards", "back"),
    "left": ("left",),
    "right": ("right",),
    "up": ("up", "upward", "upwards", "higher", "raise", "lift"),
    "down": ("down", "downward", "downwards", "lower"),
    "rotate_cw": ("clockwise",),
    "rotate_ccw": ("counterclockwise", "anticlockwise", "counter-clockwise"),
}
OPEN_WORDS = ("open", "opens", "opened", "opening", "release", "releasing", "let go", "drop", "dropping")
CLOSE_WORDS = ("close", "closes", "closed", "closing", "grab", "grabbing", "grasp", "grasping", "grip",
               "hold", "holding", "squeeze")
NEGATIONS = ("don't", "do not", "not", "never", "stop", "no")


class KeywordReader:
    """The first direction word in the text; gripper verbs, flipped by a negation just before them;
    an object named in the scene makes it "toward" that object. No model, no context."""

    name = "keyword"
    model_id = "keyword-v1"

    def read(self, text: str, scene: Scene) -> tuple[Intent, dict]:
        lowered = text.lower()
        words = re.findall(r"[a-z'-]+", lowered)
        motion, target = "none", None
        for word in words:
            hit = next((m for m, keys in KEYWORDS.items() if word in keys), None)
            if hit:
                motion = hit
                break
        if motion == "none" and re.search(r"\b(rotate|turn|twist|align|angle)\b", lowered):
            motion = "rotate"
        if motion in ("none", "rotate"):
            target = mentioned(text, scene)
            if target and motion == "none":
                motion = "toward"
        gripper = "keep"
        for match in re.finditer(r"\b(" + "|".join(OPEN_WORDS + CLOSE_WORDS) + r")\b", lowered):
            before = lowered[max(0, match.start() - 12):match.start()]
            opening = match.group(1) in OPEN_WORDS
            if any(re.search(rf"\b{re.escape(n)}\b", before) for n in NEGATIONS):
                opening = not opening
            gripper = "open" if opening else "close"
            break
        return Intent(gripper=gripper, motion=motion, target=target), {}


class OracleReader:
    """The simulated user's privileged intent (what it meant, whatever it said). As a critic it
    knows the intent only when the correction is given (the no-feedback ablation gets no intent);
    as the ``reference`` that critics are scored against, always."""

    name = "oracle"
    model_id = "oracle"

    def __init__(self, reference: bool = False) -> None:
        self.reference = reference

    def read(self, text: str, scene: Scene) -> tuple[Intent, dict]:  # pragma: no cover - needs the query
        raise OlafError("the oracle critic needs the simulated user's intent")


class GroundedCritic:
    def __init__(self, reader: Reader, proposal: Proposal, cache: Cache | None = None) -> None:
        if not proposal.chooses:
            raise OlafError(f"the {reader.name} critic chooses among one-dimensional moves; proposal "
                            f"{proposal.method!r} needs an LLM that writes actions (--critic openai)")
        self.reader = reader
        self.name = reader.name
        self.proposal = proposal
        self.cache = cache or Cache(None)
        self.ledger = Ledger()
        self._read: dict[str, dict[str, Any]] = {}  # text -> the reader's answer, this critic's lifetime

    def _intent(self, query: Query) -> tuple[Intent, dict[str, Any]]:
        reference = isinstance(self.reader, OracleReader) and self.reader.reference
        if not query.correction.strip() and not reference:
            return Intent(), {"source": "no feedback"}
        if isinstance(self.reader, OracleReader):
            if not query.privileged:
                raise OlafError("the oracle critic needs the simulated user's intent; this stop has none "
                                "(a person's correction?)")
            return intent_from_simulated(query.privileged), {"source": "simulated user's intent"}
        key = cache_key({"reader": self.reader.model_id, "text": query.correction})
        hit = self._read.get(key) or self.cache.get(key)
        if hit is not None:
            self._read[key] = hit
            self.ledger.cache_hits += 1
            intent = Intent(hit["gripper"], hit["motion"], hit["target"])
            if intent.motion in ("toward", "rotate", "none"):  # the object is the scene's business
                intent = Intent(intent.gripper, intent.motion, mentioned(query.correction, query.scene))
            return intent, {"cached": True, **hit.get("detail", {})}
        start = time.perf_counter()
        intent, detail = self.reader.read(query.correction, query.scene)
        self.ledger.calls += 1
        self.ledger.seconds += time.perf_counter() - start
        self._read[key] = {**intent.to_dict(), "detail": detail}
        self.cache.put(key, self._read[key])
        return intent, detail

    def decide(self, query: Query) -> Decision:
        self.ledger.queries += 1
        intent, detail = self._intent(query)
        scene = query.scene
        if detail.get("source") == "no feedback":  # no words: only what the textualized state says
            scene = text_only_scene(query.task, query.state_text)
            detail = {**detail, "scene": "text only", "guessed_stage": scene.stage, "guessed_holding": scene.holding}
        move = resolve_motion(intent, scene)
        audit = {"critic": self.name, "correction": query.correction, "intent": intent.to_dict(),
                 "reader": detail, "move": list(move) if move else None}
        if move is None:
            self.ledger.failures += 1
            what = "no angle to turn toward" if intent.motion == "rotate" else "no object to move toward"
            return Decision(False, error=f"the scene gives {what}", audit=audit)
        grip = gripper_value(intent.gripper, query.original)
        return Decision(True, index=move_index(move), grip=grip, audit=audit)


NO_REFERENCE = "no reference: the user's intent names no motion"


def oracle_decision(query: Query) -> Decision:
    """What the oracle chooses for a query (the reference critic-eval scores against). Where the
    simulated user's intent names no motion ("don't close yet"), the oracle has no move of its
    own; it does not borrow the critics' prior (that would score a critic against itself), it
    answers :data:`NO_REFERENCE` and the stop is left out of the scores, counted."""
    if query.privileged is not None and intent_from_simulated(query.privileged).motion == "none":
        return Decision(False, error=NO_REFERENCE, audit={"critic": "oracle", "intent": dict(query.privileged)})
    return GroundedCritic(OracleReader(reference=True), Proposal()).decide(query)


def grounded_critic(reader: Reader, proposal: Proposal, cache: Cache, options: dict[str, Any]) -> GroundedCritic:
    if options:
        raise OlafError(f"the {reader.name} critic takes no options, got {sorted(options)}")
    return GroundedCritic(reader, proposal, cache=cache)


def keyword_critic(proposal: Proposal, protocol: str, cache: Cache, temperature: float,
                   options: dict[str, Any]) -> GroundedCritic:
    """The critic registry's ``keyword`` entry (a rule parser, a baseline)."""
    return grounded_critic(KeywordReader(), proposal, cache, options)


def oracle_critic(proposal: Proposal, protocol: str, cache: Cache, temperature: float,
                  options: dict[str, Any]) -> GroundedCritic:
    """The critic registry's ``oracle`` entry (the simulated user's privileged intent, a ceiling)."""
    return grounded_critic(OracleReader(), proposal, cache, options)
