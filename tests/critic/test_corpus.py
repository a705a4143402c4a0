"""The embedded critic's training corpus is apart from the simulated user's phrase book, and the
held-out corrections are apart from both: each claim is counted, and must be zero."""

from __future__ import annotations

import ast
import json
import re
from pathlib import Path

import pytest

from olaf.critic import corpus
from olaf.critic.intent import GRIPPERS, MOTIONS
from olaf.users import separation

HERE = Path(__file__).parent
HELDOUT = json.loads((HERE / "heldout_v2.json").read_text())
HELDOUT_V3 = json.loads((HERE / "heldout_v3.json").read_text())  # weighted to the gripper
HELDOUT_V1 = json.loads((HERE / "heldout_v1.json").read_text())
TRAIN_N, TRAIN_SEED = 6000, 0  # what `python -m olaf.critic.embedded train` fits the heads on


def _words(phrases) -> set[str]:
    return {w for p in phrases for w in separation.normalize(p).split()}


def test_corpus_module_reads_nothing_of_the_phrase_book() -> None:
    tree = ast.parse(Path(corpus.__file__).read_text())
    imported = [n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
    imported += [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
    assert not [m for m in imported if m.startswith("olaf")], imported


def test_corpus_names_none_of_our_tasks_objects_or_stage_goals() -> None:
    nouns, purposes, _ = separation.task_vocabulary()
    assert not _words(nouns) & _words(corpus.OBJECTS)
    goal_verbs = {separation.normalize(p).split()[0] for p in purposes}  # get, grab, lift, bring, put, ...
    assert not goal_verbs & {separation.normalize(v).split()[0] for v in corpus.PURPOSE_VERBS}


@pytest.fixture(scope="module")
def training_overlap() -> separation.Overlap:
    texts = [t for t, _ in corpus.generate(TRAIN_N, TRAIN_SEED)] + [t for t, _ in corpus.generate(20000, 1)]
    return separation.overlap(texts, corpus.OBJECTS)


def test_no_sentence_template_or_opener_is_shared(training_overlap: separation.Overlap) -> None:
    assert training_overlap.checked == TRAIN_N + 20000
    assert training_overlap.sentences == {}
    assert training_overlap.templates == {}
    assert training_overlap.openers == {}
    assert training_overlap.ngram4 < 0.05  # the looser measure, reported in RESULTS: not zero


def test_overlap_counts_each_kind_it_claims_to() -> None:
    # Phrase-book wordings with a corpus noun: each kind of overlap must be caught.
    texts = ["Get closer to the mug.", "Nudge left to pinch the cup.", "Slide left; keep going", "Try again"]
    found = separation.overlap(texts, corpus.OBJECTS)
    assert "get closer to the <obj>" in found.sentences and "try again" in found.sentences
    assert "Get closer to the {obj}." in found.templates
    assert "Move {dir} to {purpose}." not in found.templates  # "nudge" is not "move"...
    assert "keep going" in found.openers  # ...but a clause opening "keep going" is shared
    assert separation.overlap(["Move up to grab the cup."], corpus.OBJECTS).templates


def test_the_first_corpus_was_not_apart() -> None:
    """The measure on the corpus this one replaced (its words, kept here): it fails, as its review said."""
    old = ["Get closer to the bolt.", "Approach the cube.", "Retrieve the apple.", "Not quite.",
           "Keep going, move left to reach the can", "You're stuck, go up"]
    found = separation.overlap(old, corpus.OBJECTS)
    assert len(found.sentences) >= 4 and found.openers


def test_recognizer_accepts_everything_the_grammar_produces() -> None:
    pattern = corpus.recognizer()
    texts = [t for t, _ in corpus.generate(TRAIN_N, TRAIN_SEED)] + [t for t, _ in corpus.generate(4000, 7)]
    assert all(corpus.producible(t, pattern) for t in texts)
    assert corpus.producible("Nudge left so you can pinch the peg.", pattern)  # any noun in a slot
    assert not corpus.producible("Move left so you can pinch the cup.", pattern)


@pytest.mark.parametrize("rows", [HELDOUT, HELDOUT_V3], ids=["v2", "v3"])
def test_heldout_set_is_apart_from_both_grammars(rows) -> None:
    assert len(rows) >= 90 and len({t for t, _, _ in rows}) == len(rows)
    assert all(g in GRIPPERS and m in MOTIONS for _, g, m in rows)
    pattern = corpus.recognizer()
    nouns = separation.Nouns(separation.task_vocabulary()[0] | set(corpus.OBJECTS))
    book = separation.phrasebook_sentences(nouns)
    templates = [separation.template_pattern(t) for t in separation.templates()]
    for text, _, _ in rows:
        assert not corpus.producible(text, pattern), text
        assert nouns(text) not in book, text
        assert not any(t.fullmatch(separation.normalize(text)) for t in templates), text


def test_the_first_heldout_set_was_not_apart() -> None:
    """A phrase-book sentence and corpus sentences are in it: it is kept for comparison only."""
    nouns = separation.Nouns(separation.task_vocabulary()[0] | set(corpus.OBJECTS))
    assert any(nouns(t) in separation.phrasebook_sentences(nouns) for t, _, _ in HELDOUT_V1)
    assert any(corpus.producible(t) for t, _, _ in HELDOUT_V1)


def test_heldout_sets_share_no_sentence() -> None:
    texts = [separation.normalize(t) for rows in (HELDOUT_V1, HELDOUT, HELDOUT_V3) for t, _, _ in rows]
    assert len(set(texts)) == len(texts)


@pytest.mark.parametrize("verb", ["open", "close", "release", "let go", "drop", "grab", "grasp", "hold", "shut",
                                  "squeeze", "clamp", "loosen"])
def test_no_gripper_verb_says_by_itself_which_way(verb: str) -> None:
    """Each everyday gripper verb is in commands for both states (negated for one of them): the
    first corpus had "close" only in "don't close" (open) and never "open" as a verb, so the word
    alone decided the head's answer."""
    pattern = re.compile(rf"\b{verb}\b")
    labels = [i["gripper"] for t, i in corpus.generate(TRAIN_N, TRAIN_SEED) if pattern.search(t.lower())]
    opened, closed = labels.count("open"), labels.count("close")
    assert opened + closed >= 50, (verb, opened, closed)
    assert min(opened, closed) >= 0.2 * (opened + closed), (verb, opened, closed)
