"""The LLM critic: the paper's prompts, asked of a chat model, with answers checked.

Protocols:

- ``cot+summary`` (the paper): a gripper query (free reasoning, then a JSON summary), then the
  6-D query with the chosen grip in every candidate (free reasoning, then a JSON summary). A
  summary that is not valid JSON, has the wrong type or an index outside the candidates gets a
  corrective message, up to ``format_retries`` times.
- ``structured``: one call whose answer must be the JSON object (``response_format`` with a JSON
  schema where the backend supports it), checked the same way, with corrective retries.

After the retries the query is a *failed relabel* (the steps keep their actions and are flagged);
never a random candidate. Every rendered message and answer goes into the decision's audit.
"""

from __future__ import annotations

import json
import re
import time
from typing import Any

from olaf.critic.backends import Completion, OpenAIBackend, TransportError
from olaf.critic.base import DEFAULT_PROTOCOL, DEFAULT_TEMPERATURE, PROTOCOLS, Decision, Query
from olaf.critic.cache import Cache, Ledger, cache_key
from olaf.critic.intent import ONEDIM_MOVES
from olaf.critic.prompts import Prompts
from olaf.critic.proposals import Proposal
from olaf.errors import OlafError

# Of an answer, at most this many characters are sent back to the model (a summary or corrective
# turn) or kept in the audit: an answer just under the backend's size cap must not be re-sent on
# every turn nor logged again with each call.
MAX_ANSWER_CHARS = 8000


class InvalidAnswer(ValueError):
    pass


def clip(text: str, limit: int = MAX_ANSWER_CHARS) -> str:
    """``text``, cut to ``limit`` characters with a note of how much was cut."""
    return text if len(text) <= limit else f"{text[:limit]} [... {len(text) - limit} more characters cut]"


def _logged(messages: list[dict[str, str]]) -> list[dict[str, str]]:
    return [{**m, "content": clip(m.get("content", ""))} for m in messages]


def _json_object(text: str) -> dict[str, Any]:
    """The JSON object in an answer (tolerating code fences and single quotes, as models write)."""
    match = re.search(r"\{.*\}", text, re.S)
    if not match:
        raise InvalidAnswer("no JSON object in the answer")
    raw = match.group(0)
    for candidate in (raw, raw.replace("'", '"')):
        try:
            value = json.loads(candidate)
        except json.JSONDecodeError:
            continue
        if isinstance(value, dict):
            return value
    raise InvalidAnswer("the answer's JSON does not parse")


def _integer(value: Any, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or float(value) != int(value):
        raise InvalidAnswer(f"{what} must be a whole number, got {value!r}")
    return int(value)


def parse_grip(text: str) -> float | None:
    data = _json_object(text)
    if "grip" not in data:
        raise InvalidAnswer("no 'grip' key")
    if data["grip"] is None:
        return None
    grip = _integer(data["grip"], "grip")
    if grip not in (-100, 100):
        raise InvalidAnswer(f"grip must be null, -100 or 100, got {grip}")
    return grip / 100.0


def parse_index(text: str, count: int) -> int:
    data = _json_object(text)
    if "action" not in data:
        raise InvalidAnswer("no 'action' key")
    index = _integer(data["action"], "action")
    if not 0 <= index < count:
        raise InvalidAnswer(f"action {index} is not one of the {count} choices")
    return index


def parse_action(text: str) -> list[int]:
    data = _json_object(text)
    value = data.get("action")
    if not isinstance(value, list) or len(value) != 7:
        raise InvalidAnswer("action must be a list of 7 numbers")
    ints = [_integer(v, "each action value") for v in value]
    if any(abs(v) > 100 for v in ints):
        raise InvalidAnswer("action values must lie between -100 and 100")
    return ints


class LLMCritic:
    name = "openai"

    def __init__(self, backend: OpenAIBackend, proposal: Proposal, protocol: str = DEFAULT_PROTOCOL,
                 temperature: float = DEFAULT_TEMPERATURE, format_retries: int = 3, cache: Cache | None = None,
                 prompts: Prompts | None = None) -> None:
        if protocol not in PROTOCOLS:
            raise OlafError(f"unknown answer protocol {protocol!r}; known: {', '.join(PROTOCOLS)}")
        self.backend = backend
        self.proposal = proposal
        self.protocol = protocol
        self.temperature = temperature
        self.format_retries = format_retries
        self.cache = cache or Cache(None)
        self.prompts = prompts or Prompts()
        self.ledger = Ledger()

    # ----- calls -----
    def _call(self, messages: list[dict[str, str]], response_format: dict | None, log: list) -> str:
        key = cache_key({"model": self.backend.model_id, "messages": messages, "temperature": self.temperature,
                         "response_format": response_format, "max_tokens": self.backend.max_tokens})
        hit = self.cache.get(key)
        if hit is not None:
            self.ledger.cache_hits += 1
            log.append({"messages": _logged(messages), "answer": clip(hit["text"]), "cached": True})
            return hit["text"]
        start = time.perf_counter()
        try:
            completion: Completion = self.backend.complete(messages, self.temperature, response_format)
        except TransportError as exc:
            self.ledger.transport_retries += exc.retries  # retries that ended in failure count too
            raise
        finally:
            self.ledger.seconds += time.perf_counter() - start
        self.ledger.calls += 1
        self.ledger.transport_retries += completion.retries
        self.ledger.prompt_tokens += completion.prompt_tokens
        self.ledger.completion_tokens += completion.completion_tokens
        self.cache.put(key, {"text": completion.text})
        log.append({"messages": _logged(messages), "answer": clip(completion.text), "cached": False})
        return completion.text

    def _ask(self, messages: list[dict[str, str]], parse, corrective: str, log: list,
             response_format: dict | None = None, summary: str | None = None):
        """One question: (reasoning, then a summary request) or a direct JSON answer, with
        corrective retries. Returns the parsed value or raises InvalidAnswer."""
        messages = list(messages)
        answer = self._call(messages, response_format, log)
        if summary is not None:
            messages += [{"role": "assistant", "content": clip(answer)}, {"role": "user", "content": summary}]
            answer = self._call(messages, None, log)
        for attempt in range(self.format_retries + 1):
            try:
                return parse(answer)
            except InvalidAnswer as exc:
                log.append({"invalid": str(exc)})
                if attempt == self.format_retries:
                    raise
                self.ledger.format_retries += 1
                messages += [{"role": "assistant", "content": clip(answer)}, {"role": "user", "content": corrective}]
                answer = self._call(messages, response_format, log)
        raise AssertionError("unreachable")

    # ----- prompts -----
    def _action_messages(self, query: Query, grip: float | None, structured: bool) -> list[dict[str, str]]:
        shared = self.prompts.shared()
        output = ("output_onedim" if self.proposal.chooses else
                  {"llm-gives": "output_llm_gives", "llm-edits": "output_llm_edits"}[self.proposal.method])
        with_feedback = bool(query.correction.strip())
        feedback = self.prompts.render("feedback_instructions", **shared) if with_feedback else ""
        context = self.prompts.render("action_context", **shared, output_instructions=self.prompts.raw(output),
                                      feedback_instructions=feedback)
        section = self.prompts.render("correction_section", correction=query.correction) if with_feedback else ""
        user = self.prompts.render("action_query", task=query.task_text, state=query.state_text,
                                   choices=self.proposal.choices_text(grip, query.original),
                                   correction_section=section)
        if structured:
            count = len(ONEDIM_MOVES)
            name = "structured_onedim" if self.proposal.chooses else "structured_action"
            user += "\n\n" + self.prompts.render(name, first=0, last=count - 1)
        return [{"role": "system", "content": self.prompts.raw("system_action")},
                {"role": "user", "content": f"{context}\n\n{user}"}]

    def _gripper_messages(self, query: Query) -> list[dict[str, str]]:
        user = self.prompts.render("gripper_query", **self.prompts.shared(), correction=query.correction)
        return [{"role": "system", "content": self.prompts.raw("system_gripper")},
                {"role": "user", "content": user}]

    # ----- the decision -----
    def decide(self, query: Query) -> Decision:
        self.ledger.queries += 1
        log: list[dict[str, Any]] = []
        audit = {"critic": self.name, "model": self.backend.model_id, "protocol": self.protocol,
                 "proposal": self.proposal.method, "calls": log}
        try:
            if self.protocol == "structured":
                return self._decide_structured(query, log, audit)
            return self._decide_cot(query, log, audit)
        except (InvalidAnswer, TransportError) as exc:
            self.ledger.failures += 1
            return Decision(False, error=f"{type(exc).__name__}: {exc}", audit=audit)

    def _decide_cot(self, query: Query, log: list, audit: dict) -> Decision:
        grip = None
        if query.correction.strip():  # the gripper query is about the correction
            grip = self._ask(self._gripper_messages(query), parse_grip, self.prompts.raw("gripper_corrective"), log,
                             summary=self.prompts.raw("gripper_summary"))
        shown = grip if grip is not None else (1.0 if float(query.original[6]) > 0 else -1.0)
        messages = self._action_messages(query, shown, structured=False)
        count = len(ONEDIM_MOVES)
        if self.proposal.chooses:
            corrective = self.prompts.render("corrective_onedim", first=0, last=count - 1)
            index = self._ask(messages, lambda t: parse_index(t, count), corrective, log,
                              summary=self.prompts.raw("summary_onedim"))
            return Decision(True, index=index, grip=shown, audit=audit)
        ints = self._ask(messages, parse_action, self.prompts.raw("corrective_action"), log,
                         summary=self.prompts.raw("summary_action"))
        return Decision(True, action_ints=ints, grip=grip, audit=audit)

    def _decide_structured(self, query: Query, log: list, audit: dict) -> Decision:
        count = len(ONEDIM_MOVES)
        messages = self._action_messages(query, None, structured=True)
        if self.proposal.chooses:
            schema = {"type": "object", "additionalProperties": False, "required": ["grip", "action"],
                      "properties": {"grip": {"enum": [None, -100, 100]},
                                     "action": {"type": "integer", "enum": list(range(count))}}}

            def parse(text: str) -> tuple[float | None, int]:
                return parse_grip(text), parse_index(text, count)

            corrective = self.prompts.render("corrective_onedim", first=0, last=count - 1)
            grip, index = self._ask(messages, parse, corrective, log, response_format=_schema_format(schema))
            if grip is None:
                grip = 1.0 if float(query.original[6]) > 0 else -1.0
            return Decision(True, index=index, grip=grip, audit=audit)
        schema = {"type": "object", "additionalProperties": False, "required": ["action"],
                  "properties": {"action": {"type": "array", "minItems": 7, "maxItems": 7,
                                            "items": {"type": "integer", "minimum": -100, "maximum": 100}}}}
        ints = self._ask(messages, parse_action, self.prompts.raw("corrective_action"), log,
                         response_format=_schema_format(schema))
        return Decision(True, action_ints=ints, grip=None, audit=audit)


def _schema_format(schema: dict) -> dict:
    return {"type": "json_schema", "json_schema": {"name": "relabel", "strict": True, "schema": schema}}


def openai_critic(proposal: Proposal, protocol: str, cache: Cache, temperature: float,
                  options: dict[str, Any]) -> LLMCritic:
    """The critic registry's ``openai`` entry: the paper's prompts over an OpenAI-compatible endpoint.
    ``options`` go to the backend (base_url, model, api_key_env, timeout, max_retries, backoff,
    max_tokens, extra_body)."""
    from olaf.critic.backends import OpenAIBackend

    try:
        backend = OpenAIBackend(**options)
    except TypeError as exc:
        raise OlafError(f"bad option for the openai critic: {exc}") from None
    return LLMCritic(backend, proposal, protocol=protocol, temperature=temperature, cache=cache)
