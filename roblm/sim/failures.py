"""Why a plan failed: one failure class per row, from the parse, the simulator's first failing step and the goal."""
from __future__ import annotations

from difflib import SequenceMatcher
from typing import Iterable

from roblm.alfred.scene import Scene
from roblm.dataset.plan import Plan, PlanStep
from roblm.sim.grounding import APPLIANCE

# In the order a reader meets them: the plan reached its goal, then what went wrong, earliest cause first.
FAILURE_CLASSES = ("none", "parse", "hallucination", "affordance", "precondition", "unreachable", "goal_unmet",
                   "no_plan", "error")
DESCRIPTIONS = {
    "none": "the goal was reached",
    "parse": "the text does not parse into the plan grammar",
    "hallucination": "a step names an object or receptacle type absent from the scene",
    "affordance": "the action cannot apply to that type at all (pick up a counter top, put into a non-receptacle)",
    "precondition": "possible in the domain but not in this state (hand empty or full, closed, no knife, order)",
    "unreachable": "the agent cannot see or get to the object from where the plan put it",
    "goal_unmet": "every step executed but the goal does not hold (a missing step)",
    "no_plan": "the planner gave no plan (time-out, unsolvable, no plan in the plans file)",
    "error": "the planner, the simulator or a server failed (the row's error says how)",
}
# Simulator reasons (roblm.sim.base.fail) that say the type cannot take the action, or that the agent is not there
AFFORDANCE_REASONS = frozenset({"not_pickupable", "not_a_receptacle", "not_toggleable", "not_openable",
                                "not_sliceable"})
UNREACHABLE_REASONS = frozenset({"not_reachable", "no_path", "bad_horizon"})
# Error kinds of rows whose planner gave no plan at all (roblm.planners.guard, roblm.planners.file)
NO_PLAN_ERRORS = frozenset({"PlannerTimeout", "MissingPlan"})


def scene_types(scene: Scene) -> dict[str, list]:
    """Every type word a plan may name in this scene (slices of sliceable objects included): its objects."""
    out: dict[str, list] = {}
    for o in scene.objects.values():
        out.setdefault(o.word, []).append(o)
        if o.sliceable and o.movable:
            out.setdefault(o.word + "sliced", []).append(o)
    return out


def _affords(step: PlanStep, types: dict[str, list]) -> bool:
    """Whether the action can apply to the type its argument names, in any state (ALFRED's domain)."""
    a, objs = step.action, types.get(step.args[0], []) if step.args else []
    if a in ("PickupObject", *APPLIANCE):
        return any(o.movable for o in objs)
    if a == "PutObject":
        return any(o.movable for o in objs) and any(o.receptacle for o in types.get(step.args[1], []))
    if a == "ToggleObject":
        return any(o.toggleable or o.type == "SinkBasin" for o in objs)
    if a == "SliceObject":
        return any(o.sliceable for o in objs)
    return True


def step_class(step: PlanStep, reason: str, scene: Scene, types: dict[str, list] | None = None) -> str:
    """The class of a failed step: a type absent from the scene, an action the type cannot take, the agent out of
    reach, or (anything else) a precondition the state does not meet."""
    types = scene_types(scene) if types is None else types
    if any(a not in types for a in step.args):
        return "hallucination"
    if step.action in APPLIANCE and APPLIANCE[step.action].lower() not in types:
        return "hallucination"   # heat with no microwave in the scene
    if reason in AFFORDANCE_REASONS or not _affords(step, types):
        return "affordance"
    if reason in UNREACHABLE_REASONS or step.action == "GotoLocation":
        # a GotoLocation fails when nothing of its type can be reached from anywhere the agent may stand
        return "unreachable"
    return "precondition"


def failure_class(parsed: bool, plan: Plan, outcomes: Iterable, success: bool, scene: Scene) -> str:
    """A simulated plan's class: parse, then its first failing step's class, then goal_unmet; `outcomes` are the
    executed steps (StepOutcome, or rows' sim_steps dicts)."""
    if not parsed:
        return "parse"
    if success:
        return "none"
    for o in outcomes:
        ok, reason, index = (o["ok"], o["reason"], o["index"]) if isinstance(o, dict) else (o.ok, o.reason, o.index)
        if not ok:
            return step_class(plan.steps[index], reason or "", scene)
    return "goal_unmet"


def row_class(row: dict) -> str | None:
    """A result row's class: an error row's (error, or no_plan for a planner that gave none), a planner's failure
    to plan (no_plan), the simulated class, else a parse failure (None: not simulated, nothing known)."""
    if row.get("error_kind"):
        return "no_plan" if row["error_kind"] in NO_PLAN_ERRORS else "error"
    if not row.get("simulated") and row.get("failure_reason"):
        return "no_plan"   # a planner's own failure (Fast Downward: unsolvable, time-out): no plan was executed
    if row.get("failure_class"):
        return row["failure_class"]
    return "parse" if row.get("parsed") is False else None


def step_diff(pred: Plan, truth: Plan) -> tuple[int, int]:
    """Steps the plan has beyond the expert plan's, and expert steps it lacks, by their longest common sequence."""
    matched = sum(b.size for b in SequenceMatcher(None, pred.steps, truth.steps, autojunk=False).get_matching_blocks())
    return len(pred.steps) - matched, len(truth.steps) - matched


def alignment(pred: Plan, truth: Plan) -> list[tuple[int | None, int | None]]:
    """The predicted and expert steps side by side: (pred index, expert index), None where one has no match."""
    out = []
    for tag, i1, i2, j1, j2 in SequenceMatcher(None, pred.steps, truth.steps, autojunk=False).get_opcodes():
        if tag == "equal":
            out += [(i1 + k, j1 + k) for k in range(i2 - i1)]
            continue
        n = max(i2 - i1, j2 - j1)   # a replaced run is shown pairwise, the longer side's tail unpaired
        out += [(i1 + k if i1 + k < i2 else None, j1 + k if j1 + k < j2 else None) for k in range(n)]
    return out
