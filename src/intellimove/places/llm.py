"""Discovery ranker that asks a chat model through any OpenAI-compatible endpoint.

Configuration comes from the environment (or the constructor):

* ``INTELLIMOVE_LLM_BASE_URL`` -- e.g. ``http://127.0.0.1:11434/v1`` (Ollama),
  ``http://127.0.0.1:8000/v1`` (vLLM), ``http://127.0.0.1:8080/v1`` (llama.cpp) or a hosted
  service; the ranker POSTs to ``{base}/chat/completions``;
* ``INTELLIMOVE_LLM_MODEL`` -- the model name the server knows;
* ``INTELLIMOVE_LLM_API_KEY`` -- sent as ``Authorization: Bearer ...`` when set;
* ``INTELLIMOVE_LLM_TIMEOUT`` -- seconds per request (default 10).

The model is asked for a JSON object ``{"scores": {"room:3": 0.7, ...}}`` over the map's
room ids. The answer is validated: it must parse, every key must be one of the ids it was
given and every value a number in [0, 1] with a positive sum. Valid answers are cached per
(label, rooms); on any failure -- no connection, timeout, HTTP error, invalid JSON, unknown
room id -- the ranker falls back to the offline ``fallback`` ranker (default
:class:`~.rankers.PriorsRanker`) and records why in :attr:`LLMRanker.last_error`.
Only the standard library is used (``urllib``); the ``[llm]`` extra installs nothing more.
"""

from __future__ import annotations

import json
import math
import os
import threading
import urllib.error
import urllib.request
from collections.abc import Sequence
from typing import TYPE_CHECKING

from ..core.errors import IntelliMoveError
from ..core.semantic_map import Room
from ..core.vocabulary import function_words_only

if TYPE_CHECKING:
    from .rankers import RoomRanker

SYSTEM_PROMPT = (
    "You help a mobile robot find objects in a building. Given an object and the rooms of a map "
    "(id, name, category), estimate for each room the probability that the object is there. "
    'Answer with JSON only: {"scores": {"<room id>": <probability>, ...}} using exactly the given room ids.'
)


class LLMError(IntelliMoveError):
    """The chat endpoint failed or gave an answer that does not fit the map."""


class LLMRanker:
    """Room ranker backed by an OpenAI-compatible chat endpoint (see module docstring)."""

    name = "llm"

    def __init__(self, *, base_url: str | None = None, model: str | None = None, api_key: str | None = None,
                 timeout: float | None = None, fallback: RoomRanker | None = None) -> None:
        env = os.environ
        self.base_url = (base_url or env.get("INTELLIMOVE_LLM_BASE_URL", "")).rstrip("/")
        self.model = model or env.get("INTELLIMOVE_LLM_MODEL", "")
        self.api_key = api_key if api_key is not None else env.get("INTELLIMOVE_LLM_API_KEY", "")
        try:
            self.timeout = float(timeout if timeout is not None else env.get("INTELLIMOVE_LLM_TIMEOUT", "10"))
        except ValueError:
            raise IntelliMoveError(f"INTELLIMOVE_LLM_TIMEOUT must be seconds, got "
                                   f"{env.get('INTELLIMOVE_LLM_TIMEOUT')!r}") from None
        if not self.base_url or not self.model:
            raise IntelliMoveError("the llm ranker needs INTELLIMOVE_LLM_BASE_URL and INTELLIMOVE_LLM_MODEL "
                                   "(an OpenAI-compatible endpoint such as http://127.0.0.1:11434/v1)")
        if not self.base_url.startswith(("http://", "https://")):
            raise IntelliMoveError(f"INTELLIMOVE_LLM_BASE_URL must start with http:// or https://, "
                                   f"got {self.base_url!r}")
        if not (self.timeout > 0 and math.isfinite(self.timeout)):
            raise IntelliMoveError(f"llm timeout must be > 0 seconds, got {self.timeout}")
        if fallback is None:
            from .rankers import PriorsRanker

            fallback = PriorsRanker()
        self.fallback: RoomRanker = fallback
        self.cache: dict[tuple, list[tuple[int, float]]] = {}
        self.last_error: str | None = None
        self.requests = 0
        self.fallbacks = 0
        self._lock = threading.Lock()

    def knows(self, label: str) -> bool:
        """Whether ``label`` has a word that is no function word (the model is asked anything else)."""
        return not function_words_only(label)

    def rank(self, label: str, rooms: Sequence[Room]) -> list[tuple[int, float]]:
        if not rooms:
            return []
        key = (label.strip().lower(), tuple((r.id, r.name, r.category) for r in rooms))
        with self._lock:
            hit = self.cache.get(key)
        if hit is not None:
            return list(hit)
        try:
            result = self._ask(label, rooms)
        except LLMError as err:
            self.last_error = str(err)
            self.fallbacks += 1
            return self.fallback.rank(label, rooms)
        self.last_error = None
        with self._lock:
            self.cache[key] = result
        return list(result)

    # --- the request ----------------------------------------------------------------------
    def _ask(self, label: str, rooms: Sequence[Room]) -> list[tuple[int, float]]:
        listing = [{"id": r.node_id, "name": r.name, "category": r.category} for r in rooms]
        body = {
            "model": self.model,
            "temperature": 0,
            "response_format": {"type": "json_object"},
            "messages": [
                {"role": "system", "content": SYSTEM_PROMPT},
                {"role": "user", "content": json.dumps({"object": label, "rooms": listing})},
            ],
        }
        headers = {"Content-Type": "application/json"}
        if self.api_key:
            headers["Authorization"] = f"Bearer {self.api_key}"
        req = urllib.request.Request(f"{self.base_url}/chat/completions", data=json.dumps(body).encode(),
                                     headers=headers, method="POST")
        self.requests += 1
        try:
            with urllib.request.urlopen(req, timeout=self.timeout) as resp:
                raw = resp.read()
        except urllib.error.HTTPError as err:
            raise LLMError(f"{self.base_url}: HTTP {err.code} {err.reason}") from None
        except (urllib.error.URLError, TimeoutError, OSError) as err:
            reason = getattr(err, "reason", err)
            raise LLMError(f"{self.base_url}: {reason}") from None
        return parse_answer(raw, rooms)


def parse_answer(raw: bytes | str, rooms: Sequence[Room]) -> list[tuple[int, float]]:
    """Room scores from a chat-completions response body, validated against ``rooms``."""
    try:
        doc = json.loads(raw)
        content = doc["choices"][0]["message"]["content"]
    except (ValueError, KeyError, IndexError, TypeError) as err:
        raise LLMError(f"not a chat-completions response ({err})") from None
    if not isinstance(content, str):
        raise LLMError("the message content is not text")
    text = content.strip()
    if text.startswith("```"):  # some models wrap JSON in a code fence
        text = text.strip("`").removeprefix("json").strip()
    try:
        answer = json.loads(text)
    except ValueError:
        raise LLMError(f"the answer is not JSON: {content[:80]!r}") from None
    scores = answer.get("scores") if isinstance(answer, dict) else None
    if not isinstance(scores, dict) or not scores:
        raise LLMError('the answer has no "scores" object')
    ids = {r.node_id: r.id for r in rooms}
    got: dict[int, float] = {}
    for k, v in scores.items():
        key = str(k)
        if key not in ids and f"room:{key}" in ids:
            key = f"room:{key}"
        if key not in ids:
            raise LLMError(f"the answer names room {k!r}, which is not in the map")
        if isinstance(v, bool) or not isinstance(v, int | float) or not (0.0 <= float(v) <= 1.0):
            raise LLMError(f"the score of {k!r} must be a number in [0, 1], got {v!r}")
        got[ids[key]] = float(v)
    total = sum(got.values())
    if total <= 0:
        raise LLMError("every score is 0")
    pairs = [(r.id, got.get(r.id, 0.0) / total) for r in rooms]
    return sorted(pairs, key=lambda p: (-p[1], p[0]))
