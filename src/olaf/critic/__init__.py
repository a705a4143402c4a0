"""The critic: turns a verbal correction into relabeled actions (the paper's LLM-as-critic).

Critics (``CRITICS``): ``embedded`` (offline, grounded: a small language model reads the intent,
the scene picks the move), ``keyword`` (a rule parser, a baseline), ``oracle`` (the simulated
user's privileged intent, an upper bound) and ``openai`` (any OpenAI-compatible chat endpoint,
with the paper's prompts).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from olaf.critic.cache import DEFAULT_CACHE, Cache
from olaf.critic.proposals import DEFAULT_PROPOSAL, Proposal
from olaf.errors import OlafError

CRITICS = ("embedded", "keyword", "oracle", "openai")


def make_critic(name: str, proposal: Proposal | None = None, protocol: str = "cot+summary",
                cache_dir: str | Path | None = DEFAULT_CACHE, temperature: float = 0.5,
                options: dict[str, Any] | None = None):
    """A critic by name. ``options`` go to the backend (openai: base_url, model, api_key_env,
    timeout, max_retries, backoff, max_tokens, extra_body)."""
    if name not in CRITICS:
        raise OlafError(f"unknown critic {name!r}; known: {', '.join(CRITICS)}")
    proposal = proposal or Proposal(DEFAULT_PROPOSAL)
    cache = Cache(cache_dir)
    options = dict(options or {})
    if name == "openai":
        from olaf.critic.backends import OpenAIBackend
        from olaf.critic.llm import LLMCritic

        try:
            backend = OpenAIBackend(**options)
        except TypeError as exc:
            raise OlafError(f"bad option for the openai critic: {exc}") from None
        return LLMCritic(backend, proposal, protocol=protocol, temperature=temperature, cache=cache)
    if options:
        raise OlafError(f"the {name} critic takes no options, got {sorted(options)}")
    from olaf.critic.grounded import GroundedCritic, KeywordReader, OracleReader

    if name == "embedded":
        from olaf.critic.embedded import EmbeddedReader

        reader = EmbeddedReader()
    elif name == "keyword":
        reader = KeywordReader()
    else:
        reader = OracleReader()
    return GroundedCritic(reader, proposal, cache=cache)
