"""Scoring and execution of one sample: a generated plan against its ground truth, and in simulation."""
from __future__ import annotations

from dataclasses import asdict, dataclass

from roblm.alfred.trajectories import Trajectory
from roblm.sim.grounding import DEFAULT_CANDIDATE_CAP, Executor, subtask_success
from roblm.dataset.plan import parse_plan, plan_accuracy
from roblm.dataset.samples import scene_words
from roblm.alfred.scene import Scene
from roblm.sim.symbolic import SymbolicSimulator


def score_sample(row: dict, text: str) -> dict:
    """Parse a generation and score it against the row's ground-truth plan (never raises)."""
    truth = parse_plan(row["plan"]).plan
    parsed = parse_plan(text)
    acc = plan_accuracy(parsed.plan, truth)
    words = scene_words(row) if row.get("context_scene_knowledge_words") else None
    in_scene = all(a in words for s in parsed.plan.steps for a in s.args) if words is not None else None
    return {"generated": text, "parsed_plan": parsed.plan.text(), "parsed": parsed.ok, "args_in_scene": in_scene,
            "parse_errors": list(parsed.errors), "n_steps_pred": len(parsed.plan.steps), "n_steps_true": len(truth.steps),
            "action_acc": acc.action, "argument_acc": acc.argument, "full_acc": acc.full,
            "step_acc": [{"action": a, "ok": ok} for a, ok in acc.step_action]}


@dataclass(frozen=True)
class SymbolicBackend:
    """The embedded backend: a fresh symbolic simulator at the trajectory's initial state."""

    reach: str = "visible"

    def __call__(self, scene: Scene, traj: Trajectory) -> SymbolicSimulator:
        return SymbolicSimulator(scene, self.reach)


def simulate_sample(scene: Scene, traj: Trajectory, text: str, truth_text: str,
                    candidate_cap: int = DEFAULT_CANDIDATE_CAP, backend=None, ids=None) -> dict:
    """Execute a generated plan (words only, multi-candidate grounding) from the trajectory's initial scene.

    `backend(scene, traj)` returns a Simulator reset to that state (SymbolicBackend(reach) by default, or
    roblm.sim.thor.ThorBackend); `ids` (StepIds per step) execute a planner's own instance choices, as for Fast
    Downward's plans.
    """
    backend = backend or SymbolicBackend()
    plan, truth = parse_plan(text).plan, parse_plan(truth_text).plan
    ex = Executor(backend(scene, traj), candidate_cap).run(plan, ids, traj.task_type, traj.pddl_params)
    sub = subtask_success(backend(scene, traj), ex, plan, truth, ids)
    return {"simulated": True, "success": ex.success, "goal_satisfied": ex.goal.satisfied if ex.goal else None,
            "goal_total": ex.goal.total if ex.goal else None, "goal_fraction": ex.goal.fraction if ex.goal else 0.0,
            "sim_steps": [asdict(s) | {"args": list(s.args)} for s in ex.steps], "steps_ok": sum(s.ok for s in ex.steps),
            "path_m": round(ex.path_m, 3), "expert_low_actions": traj.low_action_count,
            "subtask": [{"action": gt.action, "ok": ok} for gt, ok in zip(truth.steps, sub)],
            "failure_reason": ex.failure_reason, "low_actions": ex.low_actions, "candidates_tried": ex.candidates_tried,
            "sim_seconds": ex.seconds}


def select_feasible(scene: Scene, traj: Trajectory, texts: list[str], candidate_cap: int = DEFAULT_CANDIDATE_CAP,
                    backend=None) -> tuple[int, list[int]]:
    """Feasibility-checked decoding: the first candidate (in the planner's order) that parses and whose every step
    the simulator can execute, else the one with the most executable steps (ties: the higher ranked); and each
    candidate's executable-step count. It checks only what a robot can check, that its actions are possible:
    no task type is given, so the goal conditions are never evaluated."""
    backend = backend or SymbolicBackend()
    oks, best = [], None
    for rank, text in enumerate(texts):
        parsed = parse_plan(text)
        ex = Executor(backend(scene, traj), candidate_cap).run(parsed.plan)
        ok = sum(s.ok for s in ex.steps)
        oks.append(ok)
        if best is None and parsed.ok and parsed.plan.steps and ok == len(parsed.plan.steps):
            best = rank
    if best is None:
        best = max(range(len(texts)), key=lambda r: (oks[r], -r))
    return best, oks
