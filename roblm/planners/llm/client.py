"""Answers from a model: any server with the OpenAI completions or chat-completions API, with retries (exponential
backoff, jitter, Retry-After) on 408, 409, 429, 5xx, time-outs and refused connections, and a response cache on
disk. Each attempt has one deadline (connect, headers and the whole body, however slowly a server sends them) and
a cap on the answer's bytes; redirects are refused unless asked for (then to the same host only)."""
from __future__ import annotations

import json
import os
import random
import threading
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from roblm.digest import text_digest
from roblm.errors import on_interrupt
from roblm.planners.llm.prompts import Prompt
from roblm.planners.llm.options import redact_url

BACKOFF_S, BACKOFF_CAP_S = 0.5, 30.0
RETRY_AFTER_LIMIT_S = 600.0      # a server asking to wait longer than this fails the request instead
CONNECT_TIMEOUT_S = 10.0         # connecting; --request-timeout is for the answer
RETRIED = frozenset({408, 409, 429})   # and every 5xx: the same request may succeed later
REDIRECTS = frozenset({301, 302, 303, 307, 308})
CHUNK = 65536


class Deadline:
    """One attempt's time limit: at `seconds` the connection's socket is shut down, which ends a read blocked in any
    thread (a server trickling its headers or body one byte at a time included); `abort_all` ends every attempt in
    flight (an interrupted run)."""

    live: set = set()
    lock = threading.Lock()
    local = threading.local()   # the attempt the requesting thread makes (its connection registers its socket)
    aborted = threading.Event()

    def __init__(self, seconds: float):
        self.sock = None
        self.expired = False
        self.timer = threading.Timer(seconds, self.expire)
        self.timer.daemon = True

    def __enter__(self):
        with Deadline.lock:
            Deadline.live.add(self)
        # checked once live: abort_all sets the flag before it reads who is live, so either it ends this attempt or
        # this attempt sees the flag (checked before joining, one could start after abort_all had looked)
        if Deadline.aborted.is_set():
            with Deadline.lock:
                Deadline.live.discard(self)
            raise KeyboardInterrupt
        Deadline.local.current = self
        self.timer.start()
        return self

    def __exit__(self, *exc):
        self.timer.cancel()
        Deadline.local.current = None
        with Deadline.lock:
            Deadline.live.discard(self)

    def watch(self, sock) -> None:
        self.sock = sock
        if self.expired:
            self._shut()

    def expire(self) -> None:
        self.expired = True
        self._shut()

    def _shut(self) -> None:
        import socket
        try:   # the plain socket's shutdown (an SSL socket's own would change its state under the reading thread)
            socket.socket.shutdown(self.sock, socket.SHUT_RDWR)
        except (OSError, TypeError, AttributeError):
            pass

    @classmethod
    def abort_all(cls) -> None:
        """Every attempt in flight ended now, and no new one started (SIGINT: the run stops within seconds)."""
        cls.aborted.set()
        with cls.lock:
            live = list(cls.live)
        for d in live:
            d.expire()


on_interrupt(Deadline.abort_all)


def _watched_session():
    """A requests session whose connections hand their socket to the requesting thread's Deadline before the
    headers are read."""
    import requests
    from requests.adapters import HTTPAdapter
    from urllib3.connection import HTTPConnection, HTTPSConnection
    from urllib3.connectionpool import HTTPConnectionPool, HTTPSConnectionPool

    def getresponse(base):
        def fn(self, *a, **kw):
            d = getattr(Deadline.local, "current", None)
            if d is not None:
                d.watch(self.sock)
            return base.getresponse(self, *a, **kw)
        return fn

    http = type("WatchedHTTPConnection", (HTTPConnection,), {"getresponse": getresponse(HTTPConnection)})
    https = type("WatchedHTTPSConnection", (HTTPSConnection,), {"getresponse": getresponse(HTTPSConnection)})
    pools = {"http": type("WatchedPool", (HTTPConnectionPool,), {"ConnectionCls": http}),
             "https": type("WatchedHTTPSPool", (HTTPSConnectionPool,), {"ConnectionCls": https})}
    adapter = HTTPAdapter()
    adapter.poolmanager.pool_classes_by_scheme = pools
    s = requests.Session()
    s.mount("http://", adapter)
    s.mount("https://", adapter)
    return s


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
    return text_digest(json.dumps({"model": model, "api": prompt.api, **prompt.body(), "sampling": sampling},
                                  sort_keys=True))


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

    def __init__(self, endpoint: str, model: str, api_key: str | None, timeout: float, max_retries: int,
                 max_bytes: int = 65536, follow_redirects: bool = False):
        self.endpoint, self.model = endpoint.rstrip("/"), model
        self.shown = redact_url(self.endpoint)   # what messages name: the URL without its credential
        self.headers = {"Authorization": f"Bearer {api_key}"} if api_key else {}
        self.timeout, self.max_retries = timeout, max_retries
        self.max_bytes, self.follow_redirects = max_bytes, follow_redirects
        self.local = threading.local()

    def _session(self):
        if not hasattr(self.local, "session"):
            self.local.session = _watched_session()
        return self.local.session

    def _post(self, url: str, body: dict):
        """One attempt: the status, the headers and the body (at most max_bytes + 1 of it), all within the deadline;
        a redirect followed (same host, --follow-redirects) or answered as it came."""
        from urllib.parse import urljoin, urlsplit
        import requests
        with Deadline(self.timeout) as d:
            for _ in range(4):   # redirects followed at most 3 times
                try:
                    # (the sockets' own limits lie past the deadline: what ends an attempt is the deadline)
                    r = self._session().post(url, json=body, headers=self.headers, stream=True, allow_redirects=False,
                                             timeout=(min(CONNECT_TIMEOUT_S, self.timeout), self.timeout + 1.0))
                    data = bytearray()
                    with r:
                        for chunk in r.iter_content(CHUNK):
                            data += chunk
                            if len(data) > self.max_bytes:
                                break
                except (requests.RequestException, OSError) as e:
                    if d.expired:
                        raise requests.Timeout("deadline") from e
                    raise
                if d.expired:
                    raise requests.Timeout("deadline")
                if r.status_code not in REDIRECTS:
                    return r, bytes(data)
                target = urljoin(url, r.headers.get("Location", ""))
                same = urlsplit(target)[:2] == urlsplit(url)[:2]
                if not (self.follow_redirects and same):
                    raise LLMRequestError(f"HTTP {r.status_code} from {redact_url(url)}: redirected to "
                                          f"{redact_url(target)}, not followed ("
                                          + ("another host" if self.follow_redirects else
                                             "--follow-redirects follows one to the same host") + ")")
                url = target
            raise LLMRequestError(f"{redact_url(url)}: more than 3 redirects")

    def complete(self, prompt: Prompt, sampling: dict) -> Answer:
        import requests
        url = f"{self.endpoint}/{'chat/completions' if prompt.api == 'chat' else 'completions'}"
        body = {"model": self.model, **prompt.body(), **sampling}
        t0 = time.perf_counter()
        for attempt in range(self.max_retries + 1):
            wait_for = None
            try:
                r, data = self._post(url, body)
            except LLMRequestError as e:
                raise LLMRequestError(str(e), attempt, time.perf_counter() - t0) from None
            except requests.Timeout:
                why = f"no whole answer within --request-timeout {self.timeout:g} s"
            except (requests.RequestException, OSError) as e:
                why = f"cannot connect to {self.shown} ({type(e).__name__})"
            else:
                if len(data) > self.max_bytes:   # past the cap: an answer no plan needs (no retry mends it)
                    raise LLMRequestError(f"an answer of more than --max-answer-bytes {self.max_bytes} bytes from "
                                          f"{redact_url(url)} (HTTP {r.status_code}): read no further", attempt,
                                          time.perf_counter() - t0)
                if r.status_code == 200:
                    return self._answer(data, prompt.api, attempt, time.perf_counter() - t0)
                why = f"HTTP {r.status_code} from {redact_url(url)}: {data[:300].decode('utf-8', 'replace')!r}"
                if r.status_code not in RETRIED and r.status_code < 500:   # the request is wrong: no retry mends it
                    raise LLMRequestError(why, attempt, time.perf_counter() - t0)
                wait_for = retry_after(r.headers.get("Retry-After"))
                if wait_for is not None and wait_for > RETRY_AFTER_LIMIT_S:
                    raise LLMRequestError(f"{why}: the server asks to retry after {wait_for:.0f} s (more than "
                                          f"{RETRY_AFTER_LIMIT_S:.0f} s)", attempt, time.perf_counter() - t0)
            if attempt == self.max_retries:
                raise LLMRequestError(f"{why} (after {attempt} retries)", attempt, time.perf_counter() - t0)
            if Deadline.aborted.wait(backoff(attempt, wait_for)):
                raise KeyboardInterrupt
        raise AssertionError("unreachable")

    def _answer(self, data: bytes, api: str, retries: int, seconds: float) -> Answer:
        try:
            d = json.loads(data)
            choice = d["choices"][0]
            text = choice["message"]["content"] if api == "chat" else choice["text"]
            if not isinstance(text, str):
                raise TypeError(f"answer text is {type(text).__name__}")
        except (ValueError, KeyError, IndexError, TypeError) as e:
            raise LLMRequestError(f"an answer without choices[0].{'message.content' if api == 'chat' else 'text'} "
                                  f"({type(e).__name__}: {e}): {data[:300].decode('utf-8', 'replace')!r}", retries,
                                  seconds) from e
        usage = d.get("usage") if isinstance(d.get("usage"), dict) else {}
        return Answer(text, usage.get("prompt_tokens"), usage.get("completion_tokens"), seconds, retries,
                      finish_reason=choice.get("finish_reason"))
