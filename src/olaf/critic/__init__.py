"""The critic: turns a verbal correction into relabeled actions (the paper's LLM-as-critic).

Critics (``CRITICS``): ``embedded`` (offline, grounded: a small language model reads the intent,
the scene picks the move), ``keyword`` (a rule parser, a baseline), ``oracle`` (the simulated
user's privileged intent, an upper bound) and ``openai`` (any OpenAI-compatible chat endpoint,
with the paper's prompts). Each entry is a factory ``(proposal, protocol, cache, temperature,
options) -> Critic``, imported only when used.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from olaf.critic.base import DEFAULT_PROTOCOL, DEFAULT_TEMPERATURE
from olaf.critic.cache import DEFAULT_CACHE, Cache
from olaf.critic.proposals import Proposal
from olaf.registry import Registry

CRITICS = Registry("critic", {
    "embedded": "olaf.critic.embedded:embedded_critic",
    "keyword": "olaf.critic.grounded:keyword_critic",
    "oracle": "olaf.critic.grounded:oracle_critic",
    "openai": "olaf.critic.llm:openai_critic",
})
DEFAULT_CRITIC = "embedded"  # offline, no key


def make_critic(name: str, proposal: Proposal | None = None, protocol: str = DEFAULT_PROTOCOL,
                cache_dir: str | Path | None = DEFAULT_CACHE, temperature: float = DEFAULT_TEMPERATURE,
                options: dict[str, Any] | None = None):
    """A critic by name. ``options`` go to the backend (openai: base_url, model, api_key_env,
    timeout, max_retries, backoff, max_tokens, extra_body); the other critics take none."""
    factory = CRITICS.load(name)
    return factory(proposal or Proposal(), protocol=protocol, cache=Cache(cache_dir), temperature=temperature,
                   options=dict(options or {}))
