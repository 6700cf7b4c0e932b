"""Fast Downward, the paper's baseline: solve a trajectory's PDDL problem under a time budget and turn the plan
into the high-level format that every planner is scored and simulated in."""
from __future__ import annotations

import os
import re
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from roblm.alfred.trajectories import Trajectory
from roblm.sim.grounding import StepIds
from roblm.alfred.objects import ObjectTypes
from roblm.planners.fd.pddl import Problem, fd_domain, problem
from roblm.dataset.plan import Plan, PlanStep
from roblm.alfred.scene import Scene

DEFAULT_SEARCH = "lazy_greedy([ff()], preferred=[ff()])"
# Fast Downward driver exit codes (driver/returncodes.py).
EXIT = {0: "solved", 1: "solved", 2: "solved", 3: "solved", 10: "unsolvable", 11: "unsolvable",
        12: "unsolvable", 20: "memory", 21: "timeout", 22: "memory", 23: "timeout", 24: "timeout",
        30: "translator_error", 31: "translator_error", 32: "crash", 33: "crash", 34: "crash", 35: "crash",
        36: "crash", 37: "crash",
        # a component killed by a signal: the driver exits 256 - signal; SIGXCPU is its CPU-time limit (a time-out
        # in the translator, say), SIGKILL the kernel's answer to its memory limit
        256 - 24: "timeout", 256 - 9: "memory"}


def driver() -> Path:
    """`fast-downward.py` of the up-fast-downward wheel (prebuilt search binary; nothing built from source)."""
    import up_fast_downward
    path = Path(up_fast_downward.__file__).parent / "downward" / "fast-downward.py"
    if not path.is_file():
        raise FileNotFoundError(f"{path} missing: install the up-fast-downward wheel")
    return path


@dataclass
class PlanResult:
    """One solve: status solved | unsolvable | timeout | memory | translator_error | crash, never an exception."""

    status: str
    seconds: float
    fd_plan: list[str] = field(default_factory=list)
    plan_text: str = ""
    message: str = ""
    problem: str = ""
    step_ids: list = field(default_factory=list)   # StepIds per high-level step: the instances FD chose

    @property
    def solved(self) -> bool:
        return self.status == "solved"


def solve(domain_text: str, problem_text: str, time_limit: float = 30.0, memory_mb: int = 4096,
          search: str = DEFAULT_SEARCH) -> PlanResult:
    """Run FD (translate + search) on PDDL texts within `time_limit` seconds and `memory_mb`."""
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="roblm-fd-") as tmp:
        d, p, plan = Path(tmp) / "domain.pddl", Path(tmp) / "problem.pddl", Path(tmp) / "plan"
        d.write_text(domain_text)
        p.write_text(problem_text)
        cmd = [sys.executable, str(driver()), "--plan-file", str(plan), "--overall-time-limit", f"{max(1, int(time_limit))}s",
               "--overall-memory-limit", f"{memory_mb}M", str(d), str(p), "--search", search]
        try:
            r = subprocess.run(cmd, cwd=tmp, capture_output=True, text=True, timeout=time_limit + 15,
                               env={**os.environ, "PYTHONHASHSEED": "0"})
        except subprocess.TimeoutExpired:
            return PlanResult("timeout", time.perf_counter() - t0, message=f"killed after {time_limit + 15:.0f}s")
        seconds = time.perf_counter() - t0
        status = EXIT.get(r.returncode, "crash")
        tail = "\n".join((r.stdout + r.stderr).strip().splitlines()[-6:])
        if status != "solved":
            return PlanResult(status, seconds, message=f"exit {r.returncode}: {tail}")
        if not plan.is_file():
            return PlanResult("crash", seconds, message=f"exit {r.returncode} but no plan file: {tail}")
        lines = [l.strip() for l in plan.read_text().splitlines() if l.strip().startswith("(")]
        return PlanResult("solved", seconds, lines, message="")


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
