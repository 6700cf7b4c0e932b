"""Answers from a model: any server with the OpenAI completions or chat-completions API, with retries (exponential
backoff, jitter, Retry-After) on 408, 409, 429, 5xx, time-outs and refused connections, and a response cache on
disk."""
from __future__ import annotations

import hashlib
import json
import os
import random
import threading
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from roblm.planners.llm.prompts import Prompt
from roblm.planners.llm.options import redact_url

BACKOFF_S, BACKOFF_CAP_S = 0.5, 30.0
RETRY_AFTER_LIMIT_S = 600.0      # a server asking to wait longer than this fails the request instead
CONNECT_TIMEOUT_S = 10.0         # connecting; --request-timeout is for the answer
RETRIED = frozenset({408, 409, 429})   # and every 5xx: the same request may succeed later


@dataclass
class Answer:
    """A model's answer to one prompt, and what fetching it cost."""

    text: str
    prompt_tokens: int | None = None
    completion_tokens: int | None = None
    seconds: float = 0.0
    retries: int = 0
    cached: bool = False
    finish_reason: str | None = None


class LLMRequestError(RuntimeError):
    """A request that failed for good (retries spent, or an error no retry mends); `retries` were made."""

    def __init__(self, message: str, retries: int = 0, seconds: float = 0.0):
        super().__init__(message)
        self.retries, self.seconds = retries, seconds


def cache_key(model: str, prompt: Prompt, sampling: dict) -> str:
    """What decides an answer: the model, the prompt and the sampling settings (not the server's address)."""
    return hashlib.sha256(json.dumps({"model": model, "api": prompt.api, **prompt.body(), "sampling": sampling},
                                     sort_keys=True).encode()).hexdigest()


class ResponseCache:
    """Answers on disk, one JSON file per key (written whole: a temporary file then rename); None: no cache."""

    def __init__(self, folder: str | None):
        self.folder = Path(folder) if folder else None

    def _path(self, key: str) -> Path:
        return self.folder / key[:2] / f"{key}.json"

    def get(self, key: str) -> Answer | None:
        if self.folder is None:
            return None
        p = self._path(key)
        try:
            d = json.loads(p.read_text())
            return Answer(d["text"], d.get("prompt_tokens"), d.get("completion_tokens"), 0.0, 0, True,
                          d.get("finish_reason"))
        except FileNotFoundError:
            return None
        except (ValueError, KeyError):   # a broken entry is fetched again, not trusted
            return None

    def put(self, key: str, a: Answer) -> None:
        if self.folder is None:
            return
        p = self._path(key)
        p.parent.mkdir(parents=True, exist_ok=True)
        tmp = p.with_suffix(f".{os.getpid()}.{threading.get_ident()}.tmp")
        tmp.write_text(json.dumps({k: v for k, v in asdict(a).items() if k not in ("seconds", "retries", "cached")}))
        os.replace(tmp, p)


def backoff(attempt: int, retry_after: float | None) -> float:
    """Seconds before retry `attempt` (0-based): exponential with jitter (at most BACKOFF_CAP_S), and never less
    than what Retry-After asks."""
    wait = min(BACKOFF_CAP_S, BACKOFF_S * 2 ** attempt) * random.uniform(0.5, 1.0)
    return max(wait, retry_after or 0.0)


def retry_after(value: str | None) -> float | None:
    """Retry-After's seconds: a number, or an HTTP date (RFC 9110); None when absent or unreadable."""
    if not value:
        return None
    try:
        return max(0.0, float(value))
    except ValueError:
        pass
    try:
        from email.utils import parsedate_to_datetime
        import datetime as dt
        return max(0.0, (parsedate_to_datetime(value) - dt.datetime.now(dt.timezone.utc)).total_seconds())
    except (TypeError, ValueError):
        return None


class OpenAIClient:
    """Requests to `<endpoint>/completions` or `<endpoint>/chat/completions`, one session per thread."""

    def __init__(self, endpoint: str, model: str, api_key: str | None, timeout: float, max_retries: int):
        self.endpoint, self.model = endpoint.rstrip("/"), model
        self.shown = redact_url(self.endpoint)   # what messages name: the URL without its credential
        self.headers = {"Authorization": f"Bearer {api_key}"} if api_key else {}
        self.timeout, self.max_retries = timeout, max_retries
        self.local = threading.local()

    def _session(self):
        import requests
        if not hasattr(self.local, "session"):
            self.local.session = requests.Session()
        return self.local.session

    def complete(self, prompt: Prompt, sampling: dict) -> Answer:
        import requests
        url = f"{self.endpoint}/{'chat/completions' if prompt.api == 'chat' else 'completions'}"
        body = {"model": self.model, **prompt.body(), **sampling}
        t0 = time.perf_counter()
        for attempt in range(self.max_retries + 1):
            wait_for = None
            try:
                r = self._session().post(url, json=body, headers=self.headers,
                                         timeout=(min(CONNECT_TIMEOUT_S, self.timeout), self.timeout))
            except requests.Timeout:
                why = f"no answer within --request-timeout {self.timeout:g} s"
            except requests.ConnectionError as e:
                why = f"cannot connect to {self.shown} ({type(e).__name__})"
            else:
                if r.status_code == 200:
                    return self._answer(r, prompt.api, attempt, time.perf_counter() - t0)
                why = f"HTTP {r.status_code} from {redact_url(url)}: {r.text[:300]!r}"
                if r.status_code not in RETRIED and r.status_code < 500:   # the request is wrong: no retry mends it
                    raise LLMRequestError(why, attempt, time.perf_counter() - t0)
                wait_for = retry_after(r.headers.get("Retry-After"))
                if wait_for is not None and wait_for > RETRY_AFTER_LIMIT_S:
                    raise LLMRequestError(f"{why}: the server asks to retry after {wait_for:.0f} s (more than "
                                          f"{RETRY_AFTER_LIMIT_S:.0f} s)", attempt, time.perf_counter() - t0)
            if attempt == self.max_retries:
                raise LLMRequestError(f"{why} (after {attempt} retries)", attempt, time.perf_counter() - t0)
            time.sleep(backoff(attempt, wait_for))
        raise AssertionError("unreachable")

    def _answer(self, r, api: str, retries: int, seconds: float) -> Answer:
        try:
            d = r.json()
            choice = d["choices"][0]
            text = choice["message"]["content"] if api == "chat" else choice["text"]
            if not isinstance(text, str):
                raise TypeError(f"answer text is {type(text).__name__}")
        except (ValueError, KeyError, IndexError, TypeError) as e:
            raise LLMRequestError(f"an answer without choices[0].{'message.content' if api == 'chat' else 'text'} "
                                  f"({type(e).__name__}: {e}): {r.text[:300]!r}", retries, seconds) from e
        usage = d.get("usage") or {}
        return Answer(text, usage.get("prompt_tokens"), usage.get("completion_tokens"), seconds, retries,
                      finish_reason=choice.get("finish_reason"))
