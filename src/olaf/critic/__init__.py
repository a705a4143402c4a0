"""The critic: turns a verbal correction into relabeled actions (the paper's LLM-as-critic).

Critics (``CRITICS``): ``embedded`` (offline, grounded: a parser of people's words reads the
intent, a small language model's heads where it finds nothing, the scene picks the move),
``heads`` (the language model's heads alone, the reader before 2026-12-19), ``keyword`` (the
first direction word, a baseline), ``oracle`` (the simulated
user's privileged intent, an upper bound) and ``openai`` (any OpenAI-compatible chat endpoint,
with the paper's prompts). Each entry is a factory ``(proposal, protocol, cache, temperature,
options) -> Critic``, imported only when used.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from olaf.critic.base import DEFAULT_PROTOCOL, DEFAULT_TEMPERATURE
from olaf.critic.cache import DEFAULT_CACHE, Cache
from olaf.critic.proposals import Proposal
from olaf.registry import Registry

CRITICS = Registry("critic", {
    "embedded": "olaf.critic.embedded:embedded_critic",
    "heads": "olaf.critic.embedded:heads_critic",
    "keyword": "olaf.critic.grounded:keyword_critic",
    "oracle": "olaf.critic.grounded:oracle_critic",
    "openai": "olaf.critic.llm:openai_critic",
})
DEFAULT_CRITIC = "embedded"  # offline, no key


@dataclass(frozen=True)
class CriticTraits:
    """What a critic can do, so that callers ask it instead of comparing its name."""

    takes_options: bool  # backend options (endpoint, model, key variable, ...): only an LLM behind HTTP
    writes_actions: bool  # can answer proposals that ask for a written action, not only a choice
    loads_model: bool  # a one-off model load (seconds) worth doing ahead of time and reporting apart
    reads_words: bool = True  # reads the correction's words (the oracle reads the simulated user's intent)


TRAITS = {
    "embedded": CriticTraits(takes_options=False, writes_actions=False, loads_model=True),
    "heads": CriticTraits(takes_options=False, writes_actions=False, loads_model=True),
    "keyword": CriticTraits(takes_options=False, writes_actions=False, loads_model=False),
    "oracle": CriticTraits(takes_options=False, writes_actions=False, loads_model=False, reads_words=False),
    "openai": CriticTraits(takes_options=True, writes_actions=True, loads_model=False),
}


def critic_traits(name: str) -> CriticTraits:
    """The traits of the critic ``name`` (an unknown name fails with the known ones)."""
    return TRAITS[CRITICS.check(name)]


def warm_critic(name: str) -> None:
    """Load what the critic ``name`` needs ahead of its first answer (the embedded model: seconds)."""
    if critic_traits(name).loads_model:
        from olaf.critic.embedded import LanguageModel

        LanguageModel.get()


def make_critic(name: str, proposal: Proposal | None = None, protocol: str = DEFAULT_PROTOCOL,
                cache_dir: str | Path | None = DEFAULT_CACHE, temperature: float = DEFAULT_TEMPERATURE,
                options: dict[str, Any] | None = None):
    """A critic by name. ``options`` go to the backend (openai: base_url, model, api_key_env,
    timeout, max_retries, backoff, max_tokens, extra_body); the other critics take none."""
    factory = CRITICS.load(name)
    return factory(proposal or Proposal(), protocol=protocol, cache=Cache(cache_dir), temperature=temperature,
                   options=dict(options or {}))
