"""How far the embedded critic's training corpus is from the simulated user's phrase book.

Three overlaps, each counted over corpus sentences (``olaf.critic.corpus``) against the phrase book
(``olaf.users.phrases``) filled in for every task:

- *sentences*: a corpus sentence equal to a phrase-book sentence up to the noun (every object noun,
  ours and the corpus's, read as one placeholder; case and punctuation ignored);
- *templates*: a corpus sentence that a phrase-book template matches with any text in its fields
  (``Move {dir} to {purpose}.`` matches "move a touch left to pinch the cup");
- *openers*: a corpus clause that begins with a phrase-book template's opening words (two or more
  words before its first field or punctuation: "keep going", "you're stuck", "don't grab yet").

``tests/critic/test_corpus.py`` requires all three to be zero; ``benchmarks/reader/corpus_overlap.py``
prints them with a looser measure beside them (shared word 4-grams), which is not zero.
"""

from __future__ import annotations

import itertools
import re
from dataclasses import dataclass, field

_PUNCT = re.compile(r"[^a-z0-9' ]+")
_BOUNDARY = re.compile(r"[,;.!?:]| - | and | then | but | so that ")


def normalize(text: str) -> str:
    text = text.lower().replace("\u2019", "'")
    return " ".join(_PUNCT.sub(" ", text).split())


def task_vocabulary() -> tuple[set[str], list[str], list[str]]:
    """(every noun our tasks use for their objects, every stage-goal purpose, every manipulated item)."""
    from olaf.envs import TASKS

    nouns, purposes, items = set(), [], []
    for name in TASKS.names():
        cls = TASKS.load(name)
        nouns.add(cls.object_noun)
        items.append(cls.object_noun)
        nouns.update(cls.landmark_aliases)
        nouns.update(cls.landmark_aliases.values())
        for obj, purpose in cls.stage_goals.values():
            nouns.add(obj)
            purposes.append(purpose)
    return nouns, purposes, items


def templates() -> list[str]:
    from olaf.users import phrases

    out = [t for book in (phrases.LONG, phrases.SHORT) for family in book.values() for t in family]
    return list(dict.fromkeys(out + list(phrases.VAGUE)))


class Nouns:
    """Replaces any of the given nouns (longest first, whole words) with ``<obj>``."""

    def __init__(self, nouns: set[str]) -> None:
        words = sorted({normalize(n) for n in nouns if n}, key=len, reverse=True)
        self.pattern = re.compile(r"\b(?:" + "|".join(re.escape(w) for w in words) + r")s?\b")

    def __call__(self, text: str) -> str:
        return self.pattern.sub("<obj>", normalize(text))


def phrasebook_sentences(nouns: Nouns) -> set[str]:
    """Every sentence the simulated user can say on any task, nouns as placeholders."""
    from olaf.users import phrases

    task_nouns, purposes, items = task_vocabulary()
    fills = {"dir": list(phrases.DIRECTIONS.values()), "rot": list(phrases.ROTATIONS.values()),
             "purpose": purposes, "obj": sorted(task_nouns), "item": items}
    out = set()
    for template in templates():
        names = sorted(set(re.findall(r"\{(\w+)\}", template)))
        for values in itertools.product(*(fills[n] for n in names)):
            out.add(nouns(template.format(**dict(zip(names, values)))))
    return out


def template_pattern(template: str) -> re.Pattern:
    """The phrase-book template as a pattern over normalised text, each field any text."""
    body = ""
    for i, part in enumerate(re.split(r"\{\w+\}", template.lower())):
        if i:  # a field: its own word unless the text around it is glued to it ("{obj}'s")
            body += ("" if not body or body.endswith(" ") else " ") + "(.+)"
            if normalize(part) and not (part[:1].isalnum() or part[:1] == "'"):
                body += " "
        words = normalize(part)
        body += re.escape(words).replace("\\ ", " ") if words else ""
    return re.compile(body.strip())


def opener(template: str) -> str | None:
    """The template's opening words before its first field or punctuation, when two or more."""
    head = re.split(r"\{\w+\}|[,;.!?]", template, maxsplit=1)[0]
    words = normalize(head).split()
    return " ".join(words) if len(words) >= 2 else None


def clauses(text: str) -> list[str]:
    pieces = _BOUNDARY.split(f" {text.lower()} ")
    return [c for c in (normalize(p) for p in pieces) if c]


@dataclass
class Overlap:
    sentences: dict[str, str] = field(default_factory=dict)  # shared normalised sentence -> corpus text
    templates: dict[str, str] = field(default_factory=dict)  # phrase-book template -> a corpus text it matches
    openers: dict[str, str] = field(default_factory=dict)  # phrase-book opener -> a corpus text using it
    ngram4: float = 0.0  # share of the phrase book's word 4-grams (nouns as placeholders) the corpus has
    checked: int = 0

    @property
    def clean(self) -> bool:
        return not (self.sentences or self.templates or self.openers)


def overlap(texts: list[str], corpus_nouns: list[str]) -> Overlap:
    task_nouns, _, _ = task_vocabulary()
    nouns = Nouns(task_nouns | set(corpus_nouns))
    book = phrasebook_sentences(nouns)
    patterns = [(t, template_pattern(t)) for t in templates()]
    openers = {o: t for t in templates() if (o := opener(t))}
    result = Overlap(checked=len(texts))
    corpus_grams: set[tuple[str, ...]] = set()
    for text in dict.fromkeys(texts):
        normal = normalize(text)
        if (n := nouns(text)) in book:
            result.sentences.setdefault(n, text)
        for template, pattern in patterns:
            if template not in result.templates and pattern.fullmatch(normal):
                result.templates[template] = text
        for clause in clauses(text):
            for words in openers:
                if words not in result.openers and (clause == words or clause.startswith(words + " ")):
                    result.openers[words] = text
        words = nouns(text).split()
        corpus_grams.update(zip(words, words[1:], words[2:], words[3:]))
    book_grams = {g for s in book for g in zip(*(s.split()[i:] for i in range(4)))}
    result.ngram4 = len(book_grams & corpus_grams) / max(len(book_grams), 1)
    return result
