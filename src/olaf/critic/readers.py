"""The readers a grounded critic can use, by name: each maps a correction to an :class:`Intent`.

``keyword`` (the first direction word, a baseline), ``heads`` (the SmolLM2 hidden-state heads
alone), ``rules`` (:mod:`olaf.critic.parse`, a clause-level parser of the words people use) and
``embedded`` (the shipped reader: the parser where the words are explicit, the heads where it
finds nothing). Each entry is a class with a no-argument constructor.
"""

from __future__ import annotations

from olaf.registry import Registry

READERS = Registry("reader", {
    "keyword": "olaf.critic.grounded:KeywordReader",
    "heads": "olaf.critic.embedded:HeadsReader",
    "rules": "olaf.critic.parse:RuleReader",
    "embedded": "olaf.critic.embedded:EmbeddedReader",
})


def make_reader(name: str):
    """A new reader ``name`` (an unknown name fails with the known ones)."""
    return READERS.load(name)()
