"""How far the embedded critic's training corpus is from the simulated user's phrase book.

    .venv/bin/python benchmarks/reader/corpus_overlap.py [--n 6000 --seed 0 --extra 20000]

Counts, over the training corpus (``generate(n, seed)``, what the heads are fit on) plus ``extra``
more sentences of the grammar: corpus sentences equal to a phrase-book sentence up to the noun,
phrase-book templates that match a corpus sentence, phrase-book openers that open a corpus clause
(all three must be zero: tests/critic/test_corpus.py), and the share of the phrase book's word
4-grams that the corpus also has (a looser measure that is not zero). Also: how many of the
held-out corrections (v1, v2) the corpus grammar can produce, and how many are phrase-book sentences.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from olaf.critic import corpus
from olaf.users import separation

TESTS = Path(__file__).resolve().parents[2] / "tests" / "critic"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--n", type=int, default=6000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--extra", type=int, default=20000)
    args = parser.parse_args()
    texts = [t for t, _ in corpus.generate(args.n, args.seed)] + [t for t, _ in corpus.generate(args.extra, 1)]
    found = separation.overlap(texts, corpus.OBJECTS)
    nouns = separation.Nouns(separation.task_vocabulary()[0] | set(corpus.OBJECTS))
    book = separation.phrasebook_sentences(nouns)
    print(f"corpus sentences checked: {found.checked} ({len(set(texts))} distinct); phrase book: "
          f"{len(separation.templates())} templates, {len(book)} distinct sentences up to the noun\n")
    print("| overlap | count | example |\n|---|---|---|")
    for name, table in (("shared sentences", found.sentences), ("matched templates", found.templates),
                        ("shared openers", found.openers)):
        example = next(iter(table.items()), ("", ""))
        print(f"| {name} | {len(table)} | {' -> '.join(example) if table else ''} |")
    print(f"| phrase-book word 4-grams also in the corpus | {found.ngram4:.1%} | (nouns as one placeholder) |")
    pattern = corpus.recognizer()
    print("\n| held-out set | corrections | producible by the corpus grammar | phrase-book sentences |")
    print("|---|---|---|---|")
    for name in ("heldout_v1", "heldout_v2", "heldout_v3"):
        rows = json.loads((TESTS / f"{name}.json").read_text())
        producible = sum(corpus.producible(t, pattern) for t, _, _ in rows)
        in_book = sum(nouns(t) in book for t, _, _ in rows)
        print(f"| {name} | {len(rows)} | {producible} | {in_book} |")


if __name__ == "__main__":
    main()
