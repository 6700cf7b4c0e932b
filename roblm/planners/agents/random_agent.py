"""A random agent: one of the admissible commands, drawn from the episode and step (the same on every run)."""
from __future__ import annotations

import random

from roblm.planners.agents.base import Action, Agent, History


class RandomAgent(Agent):
    name = "random"
    inline = True

    def act(self, histories: list[History]) -> list[Action]:
        out = []
        for h in histories:
            rng = random.Random(f"{getattr(self.cfg, 'seed', 0)}|{'|'.join(map(str, h.key))}|{h.step}")
            choices = [c for c in h.admissible if c != "done"] or ["done"]
            out.append(Action(rng.choice(choices)))
        return out
