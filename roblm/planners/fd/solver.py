"""Fast Downward, the paper's baseline: solve a trajectory's PDDL problem under a time budget and turn the plan
into the high-level format that every planner is scored and simulated in."""
from __future__ import annotations

import os
import re
import time
from pathlib import Path

from roblm.alfred.trajectories import Trajectory
from roblm.sim.grounding import StepIds
from roblm.alfred.objects import ObjectTypes
from roblm.planners.fd.pddl import Problem, fd_domain, problem
from roblm.dataset.plan import Plan, PlanStep
from roblm.alfred.scene import Scene
from roblm.fast_downward import DEFAULT_SEARCH, EXIT, PlanResult, driver, solve  # noqa: F401  (the solver's own names)


def to_high_level(fd_plan: list[str], prob: Problem) -> Plan:
    """FD's primitive plan as ALFRED's discrete steps: open/close dropped (folded into the steps around them),
    each GotoLocation named after what the next action uses there."""
    return Plan(tuple(step for step, _ in _convert(fd_plan, prob)))


def _convert(fd_plan: list[str], prob: Problem) -> list[tuple[PlanStep, StepIds]]:
    """Each high-level step with the instances and locations FD chose for it: FD's plan executes with them, as
    the expert's does with ALFRED's ids (its words alone are ambiguous where a scene has several of a type)."""
    acts = [l.strip("()").split() for l in fd_plan]
    w = lambda n: prob.words.get(n, n)
    oid = lambda n: prob.names.get(n) if isinstance(prob.names.get(n), str) else None
    steps: list[tuple[PlanStep, StepIds]] = []
    goto: str | None = None
    for a in acts:
        name, args = a[0], a[1:]
        if name == "gotolocation":
            goto = args[2]
            continue
        if name in ("openobject", "closeobject"):
            target, step = args[2], None
        elif name == "pickupobjectinreceptacle1":
            target, step, ids = args[3], PlanStep("PickupObject", (w(args[2]),)), StepIds(oid(args[2]), oid(args[3]))
        elif name == "pickupobjectnoreceptacle":
            target, step, ids = args[2], PlanStep("PickupObject", (w(args[2]),)), StepIds(oid(args[2]))
        elif name in ("putobjectinreceptacle1", "putobjectinreceptacleobject1", "putreceptacleobjectinreceptacle1"):
            target, step, ids = args[4], PlanStep("PutObject", (w(args[3]), w(args[4]))), StepIds(oid(args[3]), oid(args[4]))
        elif name in ("cleanobject", "heatobject", "coolobject"):
            action = {"cleanobject": "CleanObject", "heatobject": "HeatObject", "coolobject": "CoolObject"}[name]
            # the appliance is the step's instance, as in ALFRED's planner_action
            target, step, ids = args[2], PlanStep(action, (w(args[3]),)), StepIds(oid(args[2]))
        elif name == "toggleobject":
            target, step, ids = args[2], PlanStep("ToggleObject", (w(args[2]),)), StepIds(oid(args[2]))
        elif name == "sliceobject":
            target, step, ids = args[2], PlanStep("SliceObject", (w(args[2]),)), StepIds(oid(args[2]))
        else:
            raise ValueError(f"unknown FD action {name!r}")
        if goto is not None:
            steps.append((PlanStep("GotoLocation", (w(target),)), StepIds(location=prob.locations.get(goto))))
            goto = None
        if step is not None:
            steps.append((step, ids))
    if goto is not None:   # a walk at the end: ALFRED's look-at goal wants the agent at the lit lamp's location
        there = re.findall(rf"\((?:objectAtLocation|receptacleAtLocation) (\S+) {re.escape(goto)}\)", prob.text)
        lamp = next((n for n in there if f"(toggleable {n})" in prob.text), there[0] if there else None)
        if lamp is not None:
            steps.append((PlanStep("GotoLocation", (w(lamp),)), StepIds(location=prob.locations.get(goto))))
    return steps


def find_domain(alfred: str | os.PathLike) -> str:
    """ALFRED's PDDL domain beside the data: `<alfred>/pddl/` or one folder up (for a sample folder)."""
    for base in (Path(alfred), Path(alfred).parent):
        cand = base / "pddl" / "PutTaskExtended_domain.pddl"
        if cand.is_file():
            return str(cand)
    raise FileNotFoundError(f"no pddl/PutTaskExtended_domain.pddl in or beside {alfred} (pass --domain)")


def solve_trajectory(scene: Scene, traj: Trajectory, types: ObjectTypes, domain_path: str, time_limit: float = 30.0,
                     memory_mb: int = 4096, search: str = DEFAULT_SEARCH) -> PlanResult:
    """Generate the trajectory's problem, solve it, convert the plan; every failure is a PlanResult."""
    t0 = time.perf_counter()
    try:
        prob = problem(scene, traj, types)
        dom = fd_domain(domain_path)
    except (ValueError, KeyError, OSError) as e:
        return PlanResult("problem_error", time.perf_counter() - t0, message=f"{type(e).__name__}: {e}")
    res = solve(dom, prob.text, time_limit, memory_mb, search)
    if res.status == "unsolvable":   # the pruned problem left out a receptacle the plan needs: solve the full one
        left = max(1.0, time_limit - res.seconds)
        prob = problem(scene, traj, types, prune=False)
        full = solve(dom, prob.text, left, memory_mb, search)
        full.seconds += res.seconds
        full.message = ("pruned problem unsolvable; solved the full problem. " + full.message).strip()
        res = full
    res.problem = prob.text
    if res.solved:
        try:
            steps = _convert(res.fd_plan, prob)
            res.plan_text = Plan(tuple(step for step, _ in steps)).text()
            res.step_ids = [ids for _, ids in steps]
        except ValueError as e:
            res.status, res.message = "conversion_error", str(e)
    return res
