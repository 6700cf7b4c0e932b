"""The expert planner: each sample's ground-truth plan; with `use_ids` also ALFRED's instances of each step."""
from __future__ import annotations

from roblm.planners.base import Planned, Planner
from roblm.sim.grounding import StepIds


class ExpertPlanner(Planner):
    name = "expert"
    inline = True

    @classmethod
    def needs_world(cls, cfg) -> bool:
        return bool(cfg.use_ids)

    def plan(self, rows: list[dict]) -> list[Planned]:
        out = []
        for r in rows:
            ids = None
            if self.cfg.use_ids:
                ids = StepIds.of(self.world.trajectory(r["split"], r["trial_id"]))
            out.append(Planned([r["plan"]], 0.0, ids))
        return out
