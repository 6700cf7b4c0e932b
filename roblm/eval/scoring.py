"""Scoring and execution of one sample: a generated plan against its ground truth, and in simulation."""
from __future__ import annotations

from dataclasses import asdict, dataclass

from roblm.alfred.trajectories import Pose, Trajectory
from roblm.sim.failures import failure_class, step_diff
from roblm.sim.goals import GOAL_RULES, goal_conditions
from roblm.sim.grounding import DEFAULT_CANDIDATE_CAP, Executor, subtask_success, where
from roblm.dataset.plan import Plan, parse_plan, plan_accuracy
from roblm.dataset.samples import scene_words
from roblm.alfred.scene import Scene
from roblm.sim.symbolic import SymbolicSimulator


class PlanTooLong(ValueError):
    """A plan of more steps than --max-plan-steps: its sample is an error row, never simulated."""


def check_plan_length(text: str, cap: int) -> None:
    """PlanTooLong where `text` parses to more than `cap` steps (a step is `N. Action(...)`: a text with no more
    opening parentheses than the cap is not parsed here)."""
    if isinstance(text, str) and text.count("(") > cap:
        n = len(parse_plan(text).plan.steps)
        if n > cap:
            raise PlanTooLong(f"a plan of {n} steps, more than --max-plan-steps {cap}: not scored or simulated")


def score_sample(row: dict, text: str) -> dict:
    """Parse a generation and score it against the row's ground-truth plan (never raises)."""
    truth = parse_plan(row["plan"]).plan
    parsed = parse_plan(text)
    acc = plan_accuracy(parsed.plan, truth)
    words = scene_words(row) if row.get("context_scene_knowledge_words") else None
    in_scene = all(a in words for s in parsed.plan.steps for a in s.args) if words is not None else None
    extra, missing = step_diff(parsed.plan, truth)
    return {"generated": text, "parsed_plan": parsed.plan.text(), "parsed": parsed.ok, "args_in_scene": in_scene,
            "parse_errors": list(parsed.errors), "n_steps_pred": len(parsed.plan.steps), "n_steps_true": len(truth.steps),
            "action_acc": acc.action, "argument_acc": acc.argument, "full_acc": acc.full,
            "step_acc": [{"action": a, "ok": ok} for a, ok in acc.step_action],
            "extra_steps": extra, "missing_steps": missing}


@dataclass(frozen=True)
class SymbolicBackend:
    """The embedded backend: a fresh symbolic simulator at the trajectory's initial state."""

    reach: str = "visible"

    def __call__(self, scene: Scene, traj: Trajectory) -> SymbolicSimulator:
        return SymbolicSimulator(scene, self.reach)


def simulate_sample(scene: Scene, traj: Trajectory, text: str, truth_text: str,
                    candidate_cap: int = DEFAULT_CANDIDATE_CAP, backend=None, ids=None,
                    executed: list[dict] | None = None, goal_rules: str = "alfred") -> dict:
    """Execute a generated plan (words only, multi-candidate grounding) from the trajectory's initial scene.

    `backend(scene, traj)` returns a Simulator reset to that state (SymbolicBackend(reach) by default, or
    roblm.sim.thor.ThorBackend); `ids` (StepIds per step) execute a planner's own instance choices, as for Fast
    Downward's plans; `executed`: the steps carried out before the last replan (Executor.continue_from);
    `goal_rules`: which objects a goal's type names (roblm.sim.goals), the other rules' verdict kept beside it.
    """
    backend = backend or SymbolicBackend()
    parsed, truth = parse_plan(text), parse_plan(truth_text).plan
    plan, sim = parsed.plan, backend(scene, traj)
    # ALFRED never starts with its goal met: where the reconstructed scene meets it, the scene is wrong
    pddl = traj.pddl_params
    at_start = goal_conditions(sim, traj.task_type, pddl, goal_rules).success if pddl else None
    start = list(where(sim))
    ex = Executor(sim, candidate_cap, goal_rules=goal_rules)
    ex = ex.continue_from(plan, executed, traj.task_type, pddl) if executed else ex.run(plan, ids, traj.task_type, pddl)
    other = next(r for r in GOAL_RULES if r != goal_rules)
    other_success = goal_conditions(sim, traj.task_type, pddl, other).success if pddl else None
    sub = subtask_success(backend(scene, traj), ex, plan, truth, ids)
    return {"simulated": True, "success": ex.success, "goal_rules": goal_rules, "success_other_rules": other_success,
            "goal_satisfied": ex.goal.satisfied if ex.goal else None,
            "goal_total": ex.goal.total if ex.goal else None, "goal_fraction": ex.goal.fraction if ex.goal else 0.0,
            "sim_steps": [asdict(s) | {"args": list(s.args), "pose": list(s.pose), "path": p}
                          for s, p in zip(ex.steps, walked(sim, start, ex.steps))],
            "steps_ok": sum(s.ok for s in ex.steps),
            "path_m": round(ex.path_m, 3), "expert_low_actions": traj.low_action_count,
            "subtask": [{"action": gt.action, "ok": ok} for gt, ok in zip(truth.steps, sub)],
            "failure_reason": ex.failure_reason, "low_actions": ex.low_actions, "candidates_tried": ex.candidates_tried,
            "sim_seconds": ex.seconds, "goal_at_start": at_start, "start_pose": start,
            "failure_class": failure_class(parsed.ok, plan, ex.steps, ex.success, scene)}


def walked(sim, start: list, steps) -> list[list[float]]:
    """Per step, the cells the navigation walked to reach its pose (flat x, z metres; empty where it did not move
    or the simulator has no grid navigator): the HTML report's map draws them."""
    nav, prev, out = getattr(sim, "nav", None), start, []
    for s in steps:
        pose = list(s.pose) if s.pose else None
        if nav is None or not pose or not prev or pose[:2] == prev[:2]:
            out.append([])
        else:
            out.append(list(nav.waypoints(Pose(prev[0], prev[1], int(prev[2]), 30), Pose(pose[0], pose[1],
                                                                                          int(pose[2]), 30))))
        prev = pose or prev
    return out


def first_failure(scene: Scene, traj: Trajectory, text: str, executed: list[dict],
                  candidate_cap: int = DEFAULT_CANDIDATE_CAP, backend=None) -> dict | None:
    """What replanning sees of a plan, after the steps `executed` (see Executor.continue_from): the first step
    that fails and why, where to decode again from (`prefix`, the plan's steps kept) and what to ban there, and
    the steps carried out by then; None when every step succeeds. Only what a robot observes, that an action
    failed: the goal conditions are never evaluated.

    An object out of reach right after a GotoLocation means the walk went to the wrong place: the robot may walk
    elsewhere, so that GotoLocation is what gets banned and decoded again (the walk stays carried out, as an
    abandoned one). A PutObject of an object not in hand bans putting that object anywhere there; any other
    failure bans the failed step itself."""
    backend = backend or SymbolicBackend()
    plan = parse_plan(text).plan
    ex = Executor(backend(scene, traj), candidate_cap).continue_from(plan, executed)
    bad = next((s for s in ex.steps if not s.ok), None)
    if bad is None:
        return None
    k = bad.index
    carried = list(executed) + [{"step": o.index, "action": o.action, "args": list(o.args), "instance": o.instance}
                                for o in ex.steps[sum(d["step"] is not None for d in executed):k]]
    ban = {"step": k, "action": bad.action, "args": list(bad.args)}
    if bad.reason == "holding_other_object":   # the robot knows what it holds: no PutObject of that object
        ban["args"] = ban["args"][:1]
    if bad.reason == "not_reachable" and k > 0 and plan.steps[k - 1].action == "GotoLocation":
        j = max(j for j, d in enumerate(carried) if d["step"] == k - 1)
        carried[j] = carried[j] | {"step": None}
        k -= 1
        ban = {"step": k, "action": "GotoLocation", "args": list(plan.steps[k].args)}
    return {"step": bad.index, "action": bad.action, "args": list(bad.args), "reason": bad.reason, "ban": ban,
            "prefix": Plan(plan.steps[:k]).text(), "executed": carried}


def select_feasible(scene: Scene, traj: Trajectory, texts: list[str], candidate_cap: int = DEFAULT_CANDIDATE_CAP,
                    backend=None, known: dict[str, int] | None = None) -> tuple[int, list[int], bool]:
    """Feasibility-checked decoding: the first candidate (in the planner's order) that parses and whose every step
    the simulator can execute, else the one with the most executable steps (ties: the higher ranked); each
    candidate's executable-step count; and whether the chosen one executes every step. It checks only what a
    robot can check, that its actions are possible: no task type is given, so the goal conditions are never
    evaluated. `known`: executable-step counts of plans already executed (not executed again)."""
    backend = backend or SymbolicBackend()
    oks, best, known = [], None, dict(known or {})
    for rank, text in enumerate(texts):
        parsed = parse_plan(text)
        if text not in known:   # sampled candidates repeat: each distinct plan is executed once
            known[text] = sum(s.ok for s in Executor(backend(scene, traj), candidate_cap).run(parsed.plan).steps)
        ok = known[text]
        oks.append(ok)
        if best is None and parsed.ok and parsed.plan.steps and ok == len(parsed.plan.steps):
            best = rank
    if best is not None:
        return best, oks, True
    return max(range(len(texts)), key=lambda r: (oks[r], -r)), oks, False
