"""The simulation's options, declared once for every command that simulates or judges: what the agent can act on,
which objects a goal's type names, and how many grounding candidates a step tries."""
from __future__ import annotations

from dataclasses import dataclass

from roblm.options import opt
from roblm.sim.goals import GOAL_RULES
from roblm.sim.grounding import DEFAULT_CANDIDATE_CAP
from roblm.sim.reach import REACH_MODES


@dataclass
class SimOptions:
    """How the embedded simulator executes a plan and the judge scores it."""

    reach: str = opt("visible", "what the simulated agent can act on: visible (in the camera's view within 1.5 m, as "
                     "in AI2-THOR) or location (ALFRED's PDDL: what it went to and what lies there)", choices=REACH_MODES)
    goal_rules: str = opt("alfred", "which objects a goal's type names: alfred (the leaderboard's judge: the type is "
                          "a substring of the objectId, a Pencil counts for Pen) or exact (the type itself); rows keep "
                          "the other rules' verdict in success_other_rules", choices=GOAL_RULES)
    candidate_cap: int = opt(DEFAULT_CANDIDATE_CAP, "most grounding candidates tried per step")
