"""The `roblm` dialect: actions in the plan grammar (`GotoLocation(fridge)`), observations in plain sentences."""
from __future__ import annotations

import re

from roblm.dataset.plan import ARITY, PlanStep
from roblm.env.game import Game, Outcome, join_words, said_done, visible_here
from roblm.env.stepwise import Stepwise
from roblm.sim.base import KNIVES
from roblm.sim.grounding import APPLIANCE, interaction_pose

_ACTION = re.compile(r"^\s*(?:\d+\s*\.\s*)?([A-Za-z]+)\s*\(([^()]*)\)\s*[.;]?\s*$")
_NAMES = {a.lower(): a for a in ARITY}
REASONS = {   # why a step failed, as the agent is told
    "not_holding": "you are not holding anything", "holding_other_object": "you are holding something else",
    "no_such_object": "there is no such object here", "not_reachable": "it is out of reach from here",
    "receptacle_closed": "it is closed", "no_path": "there is no way there", "no_knife": "you need a knife",
    "post_condition_unmet": "it did not have the effect the step is for", "hands_full": "your hands are full",
}


def read_step(text: str) -> PlanStep | None:
    """One step of the plan grammar (`GotoLocation(fridge)`, `3.PutObject(apple, fridge)`), or None."""
    m = _ACTION.match(text)
    if not m or m.group(1).lower() not in _NAMES:
        return None
    action = _NAMES[m.group(1).lower()]
    args = tuple(a.strip().lower() for a in m.group(2).split(",")) if m.group(2).strip() else ()
    if len(args) != ARITY[action] or not all(args):
        return None
    return PlanStep(action, args)


class RoblmGame(Game):
    """The plan grammar, one step at a time, grounded as plan mode grounds a plan (roblm.env.stepwise)."""

    dialect = "roblm"

    def __init__(self, *a, **k):
        super().__init__(*a, **k)
        self.stepwise = Stepwise(self.sim, self.candidate_cap, self.goal_rules)
        sim = self.sim
        self.places = sorted({sim.object(o).word for o in sim.object_ids()
                              if not sim.object(o).movable and interaction_pose(sim, o) is not None})

    def intro(self) -> str:
        e = self.episode
        parts = [f"Your task is to: {e.goal.rstrip('.')}."]
        if e.context:
            parts.append(f"What you know of the room: {e.context}")
        parts.append(self.view())
        return "\n".join(parts)

    def view(self) -> str:
        sim = self.sim
        at = sorted({sim.object(o).word for o in sim.located_at() if not sim.object(o).movable})
        seen = sorted({sim.object(o).word for o in visible_here(sim)})
        held = sim.holding()
        out = [f"You are at the {join_words(at)}." if at else "You are in the middle of the room."]
        out.append(f"You see {join_words(seen)}." if seen else "You see nothing to pick up here.")
        out.append(f"You are holding the {sim.object(held).word}." if held else "Your hands are empty.")
        return " ".join(out)

    def step(self, action: str) -> Outcome:
        if said_done(action):
            return Outcome("done", True, "", "You stop.", done=True)
        step = read_step(action)
        if step is None:
            return Outcome("", False, "unreadable", f"Nothing happens: {action.strip()[:80]!r} is not a step of the "
                           "plan grammar (Action(argument), PutObject(object, receptacle), or done).")
        turn = self.stepwise.act(step)
        said = f"{step}: done." if turn.ok else f"{step}: failed, {REASONS.get(turn.reason, turn.reason)}."
        return Outcome(str(step), turn.ok, turn.reason, f"{said} {self.view()}",
                       moved_only=step.action == "GotoLocation")

    def _state(self):
        return self.stepwise.state()

    def _set_state(self, state) -> None:
        self.stepwise.set_state(state)

    def admissible(self) -> list[str]:
        sim = self.sim
        held = sim.holding()
        here = visible_here(sim)
        at = sim.located_at()
        out = [f"GotoLocation({p})" for p in self.places]
        words = sorted({sim.object(o).word for o in here})
        if held is None:
            out += [f"PickupObject({w})" for w in words]
        else:
            hw = sim.object(held).word
            recs = sorted({sim.object(o).word for o in (*at, *here) if sim.object(o).receptacle})
            out += [f"PutObject({hw},{r})" for r in recs]
            types = {sim.object(o).type for o in at}
            out += [f"{a}({hw})" for a, t in APPLIANCE.items() if t in types]
            if sim.object(held).type in KNIVES:
                out += [f"SliceObject({sim.object(o).word})" for o in here if sim.object(o).sliceable]
        out += sorted({f"ToggleObject({sim.object(o).word})" for o in (*at, *here) if sim.object(o).toggleable})
        return list(dict.fromkeys(out)) + ["done"]
