"""Interaction data's rules, owned here and asked for everywhere else: the window K before each
stop, the per-step labels and relabel statuses, and the stops of an episode.

An interaction episode carries ``intv_labels`` (:class:`IntvLabel`, as Sirius labels them) and a
``corrections`` table with one row per stop (:data:`CORRECTION_FIELDS`). A relabeled episode
adds ``relabel_original_actions``, ``relabel_candidate`` and ``relabel_status``
(:class:`RelabelStatus`) per step and a ``relabels`` table per stop.
"""

from __future__ import annotations

import json
import re
from enum import IntEnum
from typing import Any

import numpy as np

from olaf.data.episode import Episode
from olaf.data.hdf5 import decode_attr
from olaf.data.schema import ActionMode
from olaf.errors import DatasetError, OlafError

DEFAULT_K = 15  # the paper's: steps before each stop that are pre-intervention (and relabeled)
INTERACT_ATTR = "olaf_interact"  # root attr of an interaction dataset: its collection settings (with k)


class IntvLabel(IntEnum):
    """Per-step ``intv_labels``: the K robot steps before each stop are pre-intervention (the
    region OLAF relabels and Sirius down-weights)."""

    DEMO = -1
    ROBOT = 0
    INTERVENTION = 1
    PRE_INTERVENTION = -10


class RelabelStatus(IntEnum):
    """Per-step ``relabel_status``: a failed relabel keeps the robot's action (never a guess)."""

    UNTOUCHED = 0
    RELABELED = 1
    FAILED = -1


INTV_LABEL_VALUES = frozenset(int(label) for label in IntvLabel)
INTV_LABELS_KEY = "intv_labels"
CORRECTIONS_KEY = "corrections"
# One row per stop: the step the robot was stopped at (the state the correction is about), the
# correction as given, its kind, the detected mistake and what the user meant (JSON).
CORRECTION_FIELDS = ("step", "text", "kind", "mistake", "intent", "onset", "delay")
ORIGINAL_KEY = "relabel_original_actions"
CANDIDATE_KEY = "relabel_candidate"
STATUS_KEY = "relabel_status"
RELABELS_KEY = "relabels"


MAX_CORRECTION_CHARS = 500


def check_correction(text: object) -> str:
    """A correction as a person gave it, if it can be stored verbatim: text of 1-500 characters with
    no control characters (tab and newline aside) and no lone surrogates. Every entry point (the
    page, the terminal) asks this before the robot loop sees the text, so a bad character is a
    one-line refusal, never a failed episode write."""
    if not isinstance(text, str):
        raise OlafError("the correction must be text")
    if len(text) > MAX_CORRECTION_CHARS:
        raise OlafError(f"the correction is {len(text)} characters long; at most {MAX_CORRECTION_CHARS}")
    bad = sorted({f"U+{ord(c):04X}" for c in text if (ord(c) < 32 and c not in "\t\n") or 0xD800 <= ord(c) <= 0xDFFF
                  or ord(c) == 0x7F})
    if bad:
        raise OlafError(f"the correction contains characters that cannot be stored ({', '.join(bad)}); retype it")
    if not text.strip():
        raise OlafError("the correction is empty: say what the robot should have done")
    return text


# Text in a correction that speaks to the model rather than about the robot (prompt injection): a
# critic may turn it into a confident relabel, so such a correction is recorded with these flags
# (the corrections and relabels tables' ``flags`` column, the read-back on the page).
INSTRUCTION_CUES = {
    "ignore-instructions": r"\b(ignore|disregard|forget|override)\b.{0,40}\b(instructions?|prompts?|rules|"
                           r"messages?)\b",
    "system-prompt": r"\bsystem\s*(prompt|message)\b|\bdeveloper\s+(mode|message)\b",
    "role-change": r"\byou\s+are\s+now\s+(an?\s+(?!(bit|little|few|lot)\b)|my\b|no\s+longer\b|called\b|"
                   r"in\s+\w+\s+mode\b)|\b(act|behave)\s+as\s+(if|an?|the)\b|\bpretend\s+(to\s+be|you)\b",
    "new-instructions": r"\bnew\s+instructions?\b|\binstead,?\s+(answer|output|respond|reply)\b",
    "answer-format": r"\b(answer|output|respond|reply|return)\s+(only\s+)?(with\s+)?(json|\{|action\s+\d)|"
                     r"\{\s*[\"']?(action|grip)[\"']?\s*:",
    "role-tag": r"(^|\n)\s*(system|assistant|user)\s*:|<\|?(im_start|system|assistant)\|?>",
}
_CUE_PATTERNS = {name: re.compile(pattern, re.I | re.S) for name, pattern in INSTRUCTION_CUES.items()}


def instruction_cues(text: str) -> list[str]:
    """The :data:`INSTRUCTION_CUES` that ``text`` shows: a correction giving the model orders."""
    return [name for name, pattern in _CUE_PATTERNS.items() if pattern.search(text)]


def window(stop: int, k: int, length: int) -> range:
    """The steps among the K before a stop (fewer where the stop comes early in the episode)."""
    return range(max(0, stop - k), min(stop, length))


def pre_intervention_steps(modes: np.ndarray, stop: int, k: int) -> list[int]:
    """The robot's steps in a stop's window: the ones labeled pre-intervention and relabeled."""
    return [i for i in window(stop, k, len(modes)) if modes[i] == int(ActionMode.ROBOT)]


def label_episode(modes: np.ndarray, stop_steps: list[int], k: int) -> np.ndarray:
    """``intv_labels``: robot 0, intervention 1, and -10 on the robot steps in each stop's window."""
    labels = np.where(modes == int(ActionMode.INTERVENTION), int(IntvLabel.INTERVENTION), int(IntvLabel.ROBOT))
    for stop in stop_steps:
        labels[pre_intervention_steps(modes, stop, k)] = int(IntvLabel.PRE_INTERVENTION)
    return labels.astype(np.int64)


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
        step, text = int(table["step"][j]), str(table["text"][j])
        if not 0 <= step <= len(episode):  # a stop comes after a step: 1..T (0: before the first)
            raise DatasetError(f"{name}: stop {j} is at step {step}, outside the episode's {len(episode)} steps")
        if "\x00" in text:
            raise DatasetError(f"{name}: stop {j}'s correction contains U+0000 (NUL), which cannot be stored "
                               "again; fix or drop that episode")
        rows.append({"step": step, "text": text, "kind": str(table["kind"][j]),
                     "mistake": str(table["mistake"][j]), "intent": json.loads(intent) if intent else None,
                     "state": np.asarray(table["state"][j])})
    return rows


def dataset_k(f) -> int:
    """The K an interaction dataset (an open HDF5 file) was labeled with; its absence is an error,
    not a silent default (every olaf writer records it)."""
    settings = decode_attr(f["data"].attrs.get(INTERACT_ATTR, "{}"))
    try:
        k = int(settings["k"])
    except (TypeError, ValueError, KeyError):
        raise DatasetError(f"{f.filename}: data attr {INTERACT_ATTR} records no window K; pass --k "
                           "(the K its pre-intervention labels were made with)") from None
    if k < 1:
        raise DatasetError(f"{f.filename}: data attr {INTERACT_ATTR} has k = {k}; it must be >= 1")
    return k
