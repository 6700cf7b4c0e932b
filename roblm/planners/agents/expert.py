"""The expert agent: the expert's plan one step at a time (in the alfworld dialect, as ALFWorld commands)."""
from __future__ import annotations

from roblm.planners.agents.base import Action, Agent, History


class ExpertAgent(Agent):
    name = "expert"
    inline = True

    @classmethod
    def needs_world(cls, cfg) -> bool:
        # ALFWorld's commands name the trajectory's instances; an ALFWorld game file names its own
        return getattr(cfg, "dialect", "roblm") == "alfworld" and not getattr(cfg, "alfworld_data", None)

    def __init__(self, cfg, world=None):
        super().__init__(cfg, world)
        self.commands: dict[tuple, list[str]] = {}

    def _commands(self, h: History) -> list[str]:
        # ALFWorld commands are a trial's, its annotations' alike (no goal word is in them): made once a trial
        key = h.key[:2] if h.dialect == "alfworld" else h.key
        if key not in self.commands:
            if getattr(self.cfg, "alfworld_data", None):
                from roblm.planners.agents.game_expert import planned_commands
                self.commands[key] = planned_commands(self.cfg, h.key)
            elif h.dialect == "alfworld":
                from roblm.env.alfworld_dialect import expert_game_commands
                self.commands[key] = expert_game_commands(self.world, h.key)
            else:
                self.commands[key] = [s.split(".", 1)[1] for s in h.plan.split()]
            while len(self.commands) > 4096:
                self.commands.pop(next(iter(self.commands)))
        return self.commands[key]

    def act(self, histories: list[History]) -> list[Action]:
        out = []
        for h in histories:
            steps = self._commands(h)
            out.append(Action(steps[h.step] if h.step < len(steps) else "done"))
        return out
