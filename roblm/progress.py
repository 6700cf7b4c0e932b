"""Progress of long work: a live bar on a terminal; elsewhere (a log file, a Ray job's output) a line per tenth of
the work, or per minute where the total is unknown, through logging; nothing with --no-progress."""
from __future__ import annotations

import logging
import os
import sys
import time

log = logging.getLogger("roblm")
STEP = 0.10            # a line per tenth of the work
EVERY_S = 60.0         # and at most one a minute where the total is unknown


class LogProgress:
    """tqdm's methods that roblm uses (iteration, update, close, a context manager), as a few log lines."""

    def __init__(self, iterable=None, total=None, desc: str = "", initial: int = 0, **_):
        self.iterable, self.desc = iterable, desc
        if total is None and iterable is not None and hasattr(iterable, "__len__"):
            total = len(iterable)
        self.total, self.n = total, initial
        self.t0 = self.last_t = time.monotonic()
        self.next = STEP * (1 + int(initial / total / STEP)) if total else STEP
        self.closed = False

    def __iter__(self):
        for x in self.iterable:
            yield x
            self.update(1)
        self.close()

    def update(self, n: int = 1) -> None:
        self.n += n
        now = time.monotonic()
        if self.total:
            if self.n / self.total >= self.next and self.n < self.total:
                log.info("%s: %d/%d (%d%%), %.0f s", self.desc, self.n, self.total, 100 * self.n / self.total,
                         now - self.t0)
                while self.next <= self.n / self.total:
                    self.next += STEP
        elif now - self.last_t >= EVERY_S:
            log.info("%s: %d, %.0f s", self.desc, self.n, now - self.t0)
            self.last_t = now

    def set_postfix(self, *a, **kw) -> None:   # the bar's extra figures: not for a log
        pass

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            total = f"/{self.total}" if self.total else ""
            log.info("%s: %d%s done in %.1f s", self.desc, self.n, total, time.monotonic() - self.t0)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def progress(iterable=None, *, total=None, desc: str = "", enabled: bool = True, **kw):
    """A live tqdm bar where stderr is a terminal, LogProgress elsewhere, a silent pass-through when disabled."""
    from tqdm import tqdm
    if not enabled:
        return tqdm(iterable, total=total, disable=True)
    if sys.stderr.isatty():
        return tqdm(iterable, total=total, desc=desc, **kw)
    return LogProgress(iterable, total, desc, kw.get("initial", 0))


def setup_logging(verbosity: int = 0) -> None:
    """roblm's messages on stderr: warnings only with -q (verbosity -1), info by default, debug with -v."""
    level = logging.WARNING if verbosity < 0 else logging.DEBUG if verbosity > 0 else logging.INFO
    if not sys.stderr.isatty():   # transformers' own bars (loading weights) follow huggingface_hub's switch
        os.environ.setdefault("HF_HUB_DISABLE_PROGRESS_BARS", "1")
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(name)s: %(message)s"))
    root = logging.getLogger("roblm")
    root.handlers[:] = [handler]
    root.setLevel(level)
    root.propagate = False
