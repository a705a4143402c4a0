"""The labelled correction sets of 2026-12-19 (benchmarks/reader/sets): well formed, apart from the
corpus and the phrase book, apart from each other and from the parser's tests."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from olaf.critic import corpus
from olaf.critic.intent import GRIPPERS, MOTIONS
from olaf.envs import TASKS
from olaf.users import separation

SETS = Path(__file__).resolve().parents[2] / "benchmarks" / "reader" / "sets"
NAMES = ("dev_2026-12-19", "heldout_2026-12-19")
ROWS = {name: json.loads((SETS / f"{name}.json").read_text()) for name in NAMES}
CLASSES = {"explicit", "relative", "contrast", "negation", "self_correction", "verb", "goal_object", "bare_command",
           "typo", "speech", "gripper_only", "combined"}


@pytest.mark.parametrize("name", NAMES)
def test_a_set_is_well_formed(name: str) -> None:
    rows = ROWS[name]
    assert len(rows) >= 150 and len({r["text"] for r in rows}) == len(rows)
    for row in rows:
        assert row["motion"] in MOTIONS and row["gripper"] in GRIPPERS and row["task"] in TASKS
        assert (row["target"] is not None) == (row["motion"] == "toward")
        assert row["style"] in {"terse", "chatty", "spoken", "typo"} and set(row["classes"]) <= CLASSES
    assert {r["task"] for r in rows} == {"can", "square", "threading", "coffee"}


@pytest.mark.parametrize("name", NAMES)
def test_a_set_is_apart_from_the_corpus_and_the_phrase_book(name: str) -> None:
    """Written by people who saw neither: only a few short commands ("grab it", "go to the can")
    coincide with a corpus sentence or a phrase-book sentence or template (measured: 6 of 170 and
    8 of 180). Counts only: a failure prints no held-out sentence."""
    pattern = corpus.recognizer()
    nouns = separation.Nouns(separation.task_vocabulary()[0] | set(corpus.OBJECTS))
    book = separation.phrasebook_sentences(nouns)
    templates = [separation.template_pattern(t) for t in separation.templates()]
    rows = ROWS[name]
    shared = sum(corpus.producible(r["text"], pattern) or nouns(r["text"]) in book
                 or any(t.fullmatch(separation.normalize(r["text"])) for t in templates) for r in rows)
    assert shared <= 0.05 * len(rows), f"{shared} of {len(rows)} sentences coincide with the corpus or phrase book"


def test_the_sets_and_the_parser_tests_share_no_sentence() -> None:
    from tests.critic.test_parse import CASES

    dev = {separation.normalize(r["text"]) for r in ROWS["dev_2026-12-19"]}
    held = {separation.normalize(r["text"]) for r in ROWS["heldout_2026-12-19"]}
    tests = {separation.normalize(text) for cases in CASES.values() for text, _ in cases}
    in_tests = len(tests & (dev | held))
    assert in_tests == 0, f"{in_tests} parser-test sentences are in the sets"
    both = len(dev & held)  # counts only: an assertion that shows the sets would show held-out sentences
    assert both <= 4, f"{both} sentences in both sets"  # two writers apart: four terse commands in common


# What benchmarks/results/reader/heldout_2026-12-19/table.md reports, read once with the readers frozen
# at the commit before it (`.venv/bin/python benchmarks/reader/read_sets.py
# benchmarks/reader/sets/heldout_2026-12-19.json --readers keyword heads rules embedded`).
HELDOUT_COUNTS = {
    "keyword": {"n": 180, "motion": 123, "commands": 63, "gripper_commands": 46, "gripper": 160, "both": 109},
    "rules": {"n": 180, "motion": 177, "commands": 63, "gripper_commands": 62, "gripper": 178, "both": 175},
    "embedded": {"n": 180, "motion": 175, "commands": 63, "gripper_commands": 62, "gripper": 177, "both": 173},
}


@pytest.fixture(scope="module")
def scenes() -> dict:
    from olaf.critic.sets import reset_scene

    return {task: reset_scene(task) for task in ("can", "square", "threading", "coffee")}


@pytest.mark.parametrize("name", sorted(HELDOUT_COUNTS))
def test_the_heldout_figures_recompute(name: str, scenes: dict) -> None:
    """Counts only (a failure prints no held-out sentence and no misreading)."""
    from olaf.critic.readers import make_reader
    from olaf.critic.sets import counts, read_set

    scored, _ = read_set(make_reader(name), ROWS["heldout_2026-12-19"], scenes)
    got = counts(scored)
    assert got == HELDOUT_COUNTS[name], f"{name}: {got}"
