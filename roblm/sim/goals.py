"""ALFRED goal conditions per task type, counted on a simulator's state."""
from __future__ import annotations

from dataclasses import dataclass

from roblm.sim.base import Simulator


@dataclass(frozen=True)
class GoalResult:
    satisfied: int
    total: int

    @property
    def success(self) -> bool:
        return self.satisfied == self.total

    @property
    def fraction(self) -> float:
        return self.satisfied / self.total if self.total else 0.0


def _types(parent: str) -> set[str]:
    # THOR's Sink holds its SinkBasin; goals name either.
    return {parent, parent + "Basin"} if parent in ("Sink", "Bathtub") else {parent}


def goal_conditions(sim: Simulator, task_type: str, pddl: dict) -> GoalResult:
    """Goal-condition counts as ALFRED's tasks define them (alfred/env/tasks.py), on the simulator's state."""
    target = pddl["object_target"]
    sliced = bool(pddl.get("object_sliced"))
    parent = _types(pddl.get("parent_target") or "")
    mrecep = pddl.get("mrecep_target") or ""
    ids = sim.object_ids()
    typ = {o: sim.object(o).type for o in ids}
    want = target + "Sliced" if sliced and not target.endswith("Sliced") else target
    objs = [o for o in ids if typ[o] == want]
    in_parent = [o for o in objs if typ.get(sim.container(o) or "", "") in parent]
    s, ts = 0, 0
    if sliced:
        ts += 1
        s += bool(objs)  # slices of the target exist only once it was sliced
    if task_type == "pick_and_place_simple":
        ts += 1
        s += bool(in_parent)
    elif task_type == "pick_two_obj_and_place":
        ts += 2
        s += min(len(in_parent), 2)
    elif task_type == "look_at_obj_in_light":
        ts += 2
        lamps = [o for o in ids if typ[o] == pddl.get("toggle_target")]
        s += any(sim.is_("on", o) for o in lamps)
        held = sim.holding()
        s += held is not None and typ.get(held) == want
    elif task_type in ("pick_clean_then_place_in_recep", "pick_heat_then_place_in_recep",
                       "pick_cool_then_place_in_recep"):
        prop = {"pick_clean_then_place_in_recep": "clean", "pick_heat_then_place_in_recep": "hot",
                "pick_cool_then_place_in_recep": "cool"}[task_type]
        ts += 3
        done = [o for o in objs if sim.is_(prop, o)]
        s += bool(in_parent) + bool(done) + any(o in done for o in in_parent)
    elif task_type == "pick_and_place_with_movable_recep":
        ts += 3
        mreceps = [o for o in ids if typ[o] == mrecep]
        in_m = [o for o in objs if sim.container(o) in mreceps]
        m_in_p = [m for m in mreceps if typ.get(sim.container(m) or "", "") in parent]
        s += bool(in_m) + bool(m_in_p) + any(sim.container(o) in m_in_p for o in in_m)
    else:
        raise ValueError(f"unknown task type {task_type!r}")
    return GoalResult(int(s), ts)
