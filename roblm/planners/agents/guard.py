"""An agent called under a per-round time limit with its answers checked: whatever it does (raises, hangs,
answers too few or the wrong kind), one list of actions per episode comes back, an error one where it failed."""
from __future__ import annotations

import time
import traceback

from roblm.planners.agents.base import Action, Agent, History
from roblm.planners.guard import PlannerTimeout, call_with_timeout


def error_action(agent: str, kind: str, message: str, tb: str | None = None) -> Action:
    return Action("", fields={"error": f"agent {agent}: {message}", "error_kind": kind, "traceback": tb})


def as_action(agent: str, a) -> Action:
    """One answer as an Action: an Action or a text; anything else is an error."""
    if isinstance(a, Action) and isinstance(a.text, str):
        return a
    if isinstance(a, str):
        return Action(a)
    return error_action(agent, "AgentAnswer", f"answered {type(a).__name__} {a!r:.200}, not an Action or a text")


class GuardedAgent:
    """`propose` of `agent` per round, under `timeout` seconds (0: none)."""

    def __init__(self, agent: Agent, name: str, timeout: float | None, k: int = 1):
        self.agent, self.name, self.timeout, self.k = agent, name, timeout, k

    def __getattr__(self, attr):
        return getattr(self.agent, attr)

    def propose(self, histories: list[History]) -> list[list[Action]]:
        """Per episode, the agent's actions. A round that raises or answers the wrong number of times is asked
        again one episode at a time, so that only the episodes it fails on end as error rows; a round past the time
        limit is not (each episode could take as long again)."""
        t0 = time.perf_counter()
        n = len(histories)
        try:
            if self.k > 1:
                out = call_with_timeout(self.agent.propose, (histories, self.k), self.timeout)
            else:
                out = call_with_timeout(self.agent.act, (histories,), self.timeout)
        except PlannerTimeout as e:
            return [[error_action(self.name, "AgentTimeout", f"no actions for {n} episodes: {e}")]
                    for _ in histories]
        except Exception as e:   # the agent's own failure (an outside error): its episode's row, the run goes on
            if n > 1:
                return [a for h in histories for a in self.propose([h])]
            tb = getattr(e, "roblm_traceback", None) or traceback.format_exc(limit=5)
            return [[error_action(self.name, type(e).__name__, f"raised {type(e).__name__}: {e}", tb)]]
        if not isinstance(out, (list, tuple)) or len(out) != n:
            if n > 1:
                return [a for h in histories for a in self.propose([h])]
            got = f"{len(out)} answers" if isinstance(out, (list, tuple)) else type(out).__name__
            return [[error_action(self.name, "AgentAnswer", f"answered {got} for 1 episode")]]
        per = (time.perf_counter() - t0) / max(1, n)
        rows = []
        for a in out:
            acts = [as_action(self.name, x) for x in (a if self.k > 1 and isinstance(a, (list, tuple)) else [a])]
            acts = acts[: self.k] or [error_action(self.name, "AgentAnswer", "answered no action")]
            for x in acts:
                x.seconds = x.seconds or per
            rows.append(acts)
        return rows
