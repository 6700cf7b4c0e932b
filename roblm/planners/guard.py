"""A planner called under a per-batch time limit with its answers checked: whatever it does (raises, hangs,
answers too few or the wrong kind), one Planned per row comes back, an error one where it failed."""
from __future__ import annotations

import threading
import time
import traceback

from roblm.planners.base import Planned


class PlannerTimeout(TimeoutError):
    """A planner call ran past --planner-timeout."""


def error_planned(planner: str, kind: str, message: str, tb: str | None = None) -> Planned:
    """A sample the planner failed on: an error row naming the planner and what it did."""
    return Planned([], fields={"error": f"planner {planner}: {message}", "error_kind": kind, "success": False,
                               "traceback": tb})


def answer(planner: str, a) -> Planned:
    """One answer as a Planned: a Planned, a plan text, or a list of plan texts; anything else is an error."""
    if isinstance(a, Planned):
        if isinstance(a.texts, (list, tuple)) and all(isinstance(t, str) for t in a.texts):
            return a
        return error_planned(planner, "PlannerAnswer", f"answered Planned.texts={a.texts!r:.200}, not a list of texts")
    if isinstance(a, str):
        return Planned([a])
    if isinstance(a, (list, tuple)) and a and all(isinstance(t, str) for t in a):
        return Planned(list(a))
    return error_planned(planner, "PlannerAnswer", f"answered {type(a).__name__} {a!r:.200}, not a Planned, a plan "
                                                   f"text or a list of plan texts")


def call_with_timeout(fn, args: tuple, timeout: float | None):
    """fn(*args), or PlannerTimeout after `timeout` seconds (None or 0: no limit). A call past its limit is abandoned
    on its own thread (Python cannot stop a thread): the run goes on, the late answer is dropped."""
    if not timeout:
        return fn(*args)
    box: dict = {}

    def target():
        try:
            box["value"] = fn(*args)
        except BaseException as e:   # handed to the caller's thread
            box["error"], box["tb"] = e, traceback.format_exc(limit=5)

    t = threading.Thread(target=target, daemon=True, name="planner-call")
    t.start()
    t.join(timeout)
    if t.is_alive():
        raise PlannerTimeout(f"no answer within --planner-timeout {timeout:g} s")
    if "error" in box:
        box["error"].roblm_traceback = box["tb"]
        raise box["error"]
    return box["value"]


class GuardedPlanner:
    """`plan` and `more_candidates` of `planner` checked per batch; `continue_plans` under the same time limit. With
    `vocabulary` (planners from outside), answers of any form are mapped onto the plan grammar."""

    def __init__(self, planner, name: str, timeout: float | None, vocabulary=None):
        self.planner, self.name, self.timeout = planner, name, timeout
        self.vocabulary = vocabulary   # () -> the domain's object words, read once (prepare, else when first needed)
        self._domain = None

    def prepare(self) -> None:
        """Read the domain's words and import the answer mapping now (a planner actor's start-up), not in the first
        batch, whose samples would be charged the time."""
        if self.vocabulary is not None and self._domain is None:
            import roblm.planners.answers  # noqa: F401
            self._domain = self.vocabulary()

    def __getattr__(self, attr):   # ready(), summarize(), a planner's own attributes
        return getattr(self.planner, attr)

    def plan(self, rows: list[dict]) -> list[Planned]:
        return self._batch("plan", rows)

    def more_candidates(self, rows: list[dict]) -> list[Planned]:
        return self._batch("more_candidates", rows)

    def continue_plans(self, rows: list[dict], prefixes: list[str], bans: list) -> tuple[list[str], float]:
        out = call_with_timeout(self.planner.continue_plans, (rows, prefixes, bans), self.timeout)
        texts, seconds = out
        if len(texts) != len(rows) or not all(isinstance(t, str) for t in texts):
            raise ValueError(f"planner {self.name}: continue_plans answered {len(texts)} texts for {len(rows)} samples")
        return list(texts), float(seconds)

    def _batch(self, method: str, rows: list[dict]) -> list[Planned]:
        """One Planned per row. A batch that raises or answers the wrong number of times is asked again one row at
        a time, so that only the rows it fails on become error rows (one bad case costs one row); a batch past the
        time limit is not (each row could take as long again)."""
        t0 = time.perf_counter()
        try:
            out = call_with_timeout(getattr(self.planner, method), (rows,), self.timeout)
        except PlannerTimeout as e:
            return [error_planned(self.name, "PlannerTimeout", f"{method}() on {len(rows)} samples: {e}")
                    for _ in rows]
        except Exception as e:   # the planner's own failure (an outside error): its sample's row, the run goes on
            if len(rows) > 1:
                return [p for r in rows for p in self._batch(method, [r])]
            tb = getattr(e, "roblm_traceback", None) or traceback.format_exc(limit=5)
            return [error_planned(self.name, type(e).__name__, f"{method}() raised {type(e).__name__}: {e}", tb)]
        if not isinstance(out, (list, tuple)) or len(out) != len(rows):
            if len(rows) > 1:   # which answer is whose is unknown: each row asked alone
                return [p for r in rows for p in self._batch(method, [r])]
            got = f"{len(out)} times" if isinstance(out, (list, tuple)) else f"{type(out).__name__}, not a list"
            return [error_planned(self.name, "PlannerAnswer", f"{method}() answered {got} for 1 sample")]
        planned = [answer(self.name, a) for a in out]
        if self.vocabulary is not None:
            planned = [self._mapped(r, p) for r, p in zip(rows, planned)]
        per = (time.perf_counter() - t0) / max(1, len(rows))
        # a planner that reports no time is charged its batch's wall time, shared
        return [p if p.seconds or p.fields.get("error") else _with_seconds(p, per) for p in planned]

    def _mapped(self, row: dict, p: Planned) -> Planned:
        from roblm.planners.answers import Vocabulary, mapped_plans
        if p.fields.get("error") or "per_text" in p.fields or not p.texts:
            return p
        if self._domain is None:
            self._domain = self.vocabulary()
        p.texts, per_text = mapped_plans(p.texts, Vocabulary.for_row(self._domain, row))
        p.fields = p.fields | {"per_text": per_text}
        return p


def _with_seconds(p: Planned, seconds: float) -> Planned:
    p.seconds = seconds
    return p
