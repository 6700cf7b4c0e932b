"""Plan-grammar steps carried out one at a time, a walk's instance chosen by the steps that follow it."""
from __future__ import annotations

from dataclasses import dataclass, field

from roblm.dataset.plan import PlanStep
from roblm.sim.base import Simulator
from roblm.sim.grounding import DEFAULT_CANDIDATE_CAP, Executor, candidates


@dataclass(frozen=True)
class Turn:
    """What one step did: whether it succeeded, why not, the instance it was grounded to."""

    ok: bool
    reason: str = ""
    instance: str = ""


@dataclass
class _Walk:
    before: object                 # the simulator's snapshot before the walk
    step: PlanStep
    done: list[PlanStep] = field(default_factory=list)   # the steps carried out since, in order


class Stepwise:
    """Plan mode's grounding (roblm.sim.grounding.Executor), one step at a time.

    A plan names no instances, so plan mode chooses where a `GotoLocation` stands by the steps up to the next
    one. Step by step those steps are not known yet: the walk goes to its first candidate, and each step after it
    chooses the walk's instance again with the steps so far (the first candidate from which all of them succeed,
    in plan mode's order), so that a segment's steps end where plan mode's would. Steps already carried out keep
    succeeding: a new step that no instance lets succeed with them is tried where the agent stands, and fails
    there without effect."""

    def __init__(self, sim: Simulator, candidate_cap: int = DEFAULT_CANDIDATE_CAP, goal_rules: str = "alfred"):
        self.sim = sim
        self.ex = Executor(sim, candidate_cap, goal_rules=goal_rules)
        self.walk: _Walk | None = None

    def state(self) -> _Walk | None:
        w = self.walk
        return None if w is None else _Walk(w.before, w.step, list(w.done))

    def set_state(self, walk: _Walk | None) -> None:
        self.walk = None if walk is None else _Walk(walk.before, walk.step, list(walk.done))

    def act(self, step: PlanStep) -> Turn:
        if step.action == "GotoLocation":
            snap = self.sim.save()
            first = self.ex._goto(0, step, None, [])[0]
            if first.ok:
                self.walk = _Walk(snap, step)
            return Turn(first.ok, first.reason, first.instance)
        if self.walk is not None and (turn := self._reground(step)) is not None:
            return turn
        a = self.ex.attempt(step)
        if a.ok and self.walk is not None:
            self.walk.done.append(step)
        return Turn(a.ok, a.reason, a.instance)

    def _reground(self, step: PlanStep) -> Turn | None:
        """The walk's instance again, with `step` among what follows it; None when no instance lets every step
        since the walk, and this one, succeed (the state is then as before)."""
        sim, ex, w = self.sim, self.ex, self.walk
        now = sim.save()
        following = [*w.done, step]
        seg = [(k + 1, st, None) for k, st in enumerate(following)]
        try:
            for fresh in (True, False):
                ex.fresh = fresh
                sim.restore(w.before)
                for inst in candidates(sim, w.step, None, fresh, following=following)[: ex.candidate_cap]:
                    sim.restore(w.before)
                    if not ex._apply(w.step, inst, None).ok:
                        continue
                    out = ex._segment(seg, stop_on_fail=True)
                    if len(out) == len(seg) and all(o.ok for o in out):
                        w.done.append(step)
                        return Turn(True, "", out[-1].instance)
        finally:
            ex.fresh = False
        sim.restore(now)
        return None
