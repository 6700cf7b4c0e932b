"""`roblm baseline`: Fast Downward on every trajectory's PDDL problem, scored and simulated like any planner,
each plan checked by an independent validator (unified-planning) against the simulator's verdict."""
from __future__ import annotations

import json
import signal
import os
import tempfile
import threading
import time
from collections import Counter, defaultdict
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
from tqdm import tqdm

from roblm.data import SkipReport, Trajectory
from roblm.fast_downward import DEFAULT_SEARCH, find_domain, solve_trajectory
from roblm.grounding import Executor, for_reach
from roblm.metrics import plan_accuracy
from roblm.objects import ObjectTypes
from roblm.pddl import fd_domain
from roblm.plan import Plan, parse_plan
from roblm.scene import Scene
from roblm.reach import REACH_MODES, check_mode
from roblm.sim import SymbolicSimulator


VALIDATOR_SECONDS = 30.0


def validate_plan(domain_text: str, problem_text: str, fd_plan: list[str],
                  time_limit: float = VALIDATOR_SECONDS) -> tuple[bool | None, str]:
    """unified-planning's sequential plan validator on the same PDDL: (valid, message); None if it could not run."""
    def expired(signum, frame):
        raise TimeoutError(f"validator_timeout: still running after {time_limit:.0f}s")
    alarm = time_limit and threading.current_thread() is threading.main_thread()
    if alarm:   # unified-planning grounds existential goals in Python: some problems take minutes
        old = signal.signal(signal.SIGALRM, expired)
        signal.setitimer(signal.ITIMER_REAL, time_limit)
    try:
        from unified_planning.io import PDDLReader
        from unified_planning.shortcuts import PlanValidator, get_environment
        get_environment().credits_stream = None
        with tempfile.TemporaryDirectory(prefix="roblm-val-") as tmp:
            d, p, f = Path(tmp) / "d.pddl", Path(tmp) / "p.pddl", Path(tmp) / "plan"
            d.write_text(domain_text)
            p.write_text(problem_text)
            f.write_text("\n".join(fd_plan) + "\n")
            reader = PDDLReader()
            prob = reader.parse_problem(str(d), str(p))
            plan = reader.parse_plan(prob, str(f))
            with PlanValidator(problem_kind=prob.kind, plan_kind=plan.kind) as v:
                res = v.validate(prob, plan)
            return res.status.name == "VALID", res.status.name
    except Exception as e:  # the validator's own failure (or time-out) is reported, not raised
        return None, f"{type(e).__name__}: {e}"
    finally:
        if alarm:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, old)


def baseline_row(scene: Scene, traj: Trajectory, types: ObjectTypes, domain: str, time_limit: float,
                 search: str = DEFAULT_SEARCH, validate: bool = True, reach: str = "visible") -> dict:
    """Solve, convert, score, simulate and validate one trajectory; every outcome is a row."""
    res = solve_trajectory(scene, traj, types, domain, time_limit, search=search)
    truth = Plan.of(traj)
    row = {"split": traj.split, "trial_id": traj.trial_id, "task": traj.task, "task_type": traj.task_type,
           "floor_plan": traj.floor_plan, "planner": "fd", "reach": reach, "status": res.status, "seconds": res.seconds,
           "fd_plan": res.fd_plan, "plan": res.plan_text, "target_plan": truth.text(), "message": res.message,
           "action_acc": False, "argument_acc": False, "full_acc": False, "success": False, "goal_fraction": 0.0,
           "failure_reason": res.status, "validator_valid": None, "validator_message": "", "agree": None}
    if not res.solved:
        return row
    plan = parse_plan(res.plan_text).plan
    acc = plan_accuracy(plan, truth)
    # with the instances FD chose (its words alone are ambiguous where a scene has several of a type)
    ex = Executor(SymbolicSimulator(scene, reach)).run(plan, for_reach(res.step_ids, reach), traj.task_type,
                                                       traj.pddl_params)
    row |= {"action_acc": acc.action, "argument_acc": acc.argument, "full_acc": acc.full, "success": ex.success,
            "goal_fraction": ex.goal.fraction if ex.goal else 0.0, "failure_reason": ex.failure_reason}
    if validate:
        ok, msg = validate_plan(fd_domain(domain), res.problem, res.fd_plan)
        row |= {"validator_valid": ok, "validator_message": msg, "agree": None if ok is None else ok == ex.success}
    return row


_WORKER: dict = {}


def _init(types, domain, time_limit, search, validate, reach):
    _WORKER.update(types=types, domain=domain, time_limit=time_limit, search=search, validate=validate, reach=reach)


def _work(item):
    scene, traj, validate = item
    w = _WORKER
    return baseline_row(scene, traj, w["types"], w["domain"], w["time_limit"], w["search"], w["validate"] and validate,
                        w["reach"])


def validation_subset(trajs: list[Trajectory], per_type: int | None) -> list[bool]:
    """Which trajectories the (slow) independent validator checks: all, or the first `per_type` of each task
    type in load order (deterministic, every type covered)."""
    if per_type is None:
        return [True] * len(trajs)
    seen: Counter = Counter()
    out = []
    for t in trajs:
        seen[t.task_type] += 1
        out.append(seen[t.task_type] <= per_type)
    return out


@dataclass
class BaselineOptions:
    alfred: str
    layouts: str
    out: str
    object_types: str = ""
    splits: tuple[str, ...] = ("valid_seen", "valid_unseen")
    time_limit: float = 30.0
    search: str = DEFAULT_SEARCH
    domain: str | None = None
    workers: int = 2
    validate: bool = True
    validate_per_type: int | None = None   # validate only this many problems per task type (None: all)
    max_trajectories: int | None = None
    summary_json: str | None = None
    progress: bool = True
    reach: str = "visible"
    data: str | None = None     # prepared data: its trajectories and scene evidence (the scenes evaluation uses)

    def __post_init__(self):
        check_mode(self.reach)


def baseline(opts: BaselineOptions) -> dict:
    from roblm.prepare import evaluation_builder, evaluation_trajectories
    t0 = time.perf_counter()
    report = SkipReport()
    trajs = evaluation_trajectories(opts.alfred, opts.data, opts.splits, report)[: opts.max_trajectories]
    builder = evaluation_builder(opts.layouts, opts.object_types, trajs, opts.data)
    domain = opts.domain or find_domain(opts.alfred)
    # unified-planning evaluates ALFRED's existential goals object by object: seconds per problem, so large
    # runs may validate a per-task-type subset
    items = [(builder.build(t), t, v) for t, v in zip(trajs, validation_subset(trajs, opts.validate_per_type))]
    args = (builder.types, domain, opts.time_limit, opts.search, opts.validate, opts.reach)
    t_solve = time.perf_counter()
    if opts.workers > 1:
        with ProcessPoolExecutor(opts.workers, initializer=_init, initargs=args) as pool:
            rows = list(tqdm(pool.map(_work, items, chunksize=1), total=len(items), desc="fd", disable=not opts.progress))
    else:
        _init(*args)
        rows = [_work(i) for i in tqdm(items, desc="fd", disable=not opts.progress)]
    solve_wall = time.perf_counter() - t_solve   # solving, validating and simulating; not loading the archive
    for e in report.errors:
        rows.append({"split": next((s for s in opts.splits if f"/{s}/" in e.source), ""), "planner": "fd",
                     "status": "data_error", "message": str(e), "success": False})
    wall = time.perf_counter() - t0
    out = Path(opts.out)
    out.mkdir(parents=True, exist_ok=True)
    by_split = defaultdict(list)
    for r in rows:
        by_split[r["split"]].append(r)
    for split, rs in by_split.items():
        tmp = out / f".{split}.parquet.tmp"
        pq.write_table(pa.Table.from_pylist(rs), tmp)
        tmp.replace(out / f"{split}.parquet")
    summary = summarize(rows) | {"wall_seconds": round(wall, 1), "workers": opts.workers,
                                 "solve_seconds": round(solve_wall, 1),
                                 "problems_per_s": round(len(items) / solve_wall, 3) if items else None,
                                 "time_limit": opts.time_limit, "reach": opts.reach,
                                 "search": opts.search}
    if opts.summary_json:
        Path(opts.summary_json).write_text(json.dumps(summary, indent=2))
    return summary


def summarize(rows: list[dict]) -> dict:
    import numpy as np
    solved = [r for r in rows if r.get("status") == "solved"]
    secs = np.array([r["seconds"] for r in rows if r.get("seconds") is not None] or [0.0])
    checked = [r for r in solved if r.get("agree") is not None]
    per_type = defaultdict(list)
    for r in rows:
        per_type[r.get("task_type") or "error"].append(r)
    mean = lambda rs, k: round(sum(bool(x.get(k)) for x in rs) / len(rs), 4) if rs else None
    return {
        "problems": len(rows), "status": dict(Counter(r.get("status") for r in rows)),
        "solved_rate": round(len(solved) / len(rows), 4) if rows else None,
        "solved_reach_goal": round(sum(bool(r["success"]) for r in solved) / len(solved), 4) if solved else None,
        "validator_checked": len(checked), "validator_valid": sum(bool(r["validator_valid"]) for r in checked),
        "validator_no_verdict": [{"trial_id": r["trial_id"], "task_type": r["task_type"], "message": r["validator_message"]}
                                 for r in solved if r.get("validator_message") and r.get("agree") is None],
        "validator_simulator_agreement": round(sum(bool(r["agree"]) for r in checked) / len(checked), 4) if checked else None,
        "seconds_mean": round(float(secs.mean()), 3), "seconds_p95": round(float(np.percentile(secs, 95)), 3),
        "by_task_type": {t: {"n": len(rs), "action_acc": mean(rs, "action_acc"), "argument_acc": mean(rs, "argument_acc"),
                             "full_acc": mean(rs, "full_acc"), "success": mean(rs, "success")}
                         for t, rs in sorted(per_type.items())},
        "not_solved": [{"trial_id": r.get("trial_id"), "task": r.get("task"), "status": r.get("status"),
                        "message": (r.get("message") or "")[-300:]} for r in rows if r.get("status") != "solved"],
        "sim_failures": [{"trial_id": r["trial_id"], "task": r["task"], "reason": r["failure_reason"], "plan": r["plan"]}
                         for r in solved if not r["success"]],
        "disagreements": [{"trial_id": r["trial_id"], "task": r["task"], "validator": r["validator_message"],
                           "simulator": r["failure_reason"] or "success"} for r in checked if not r["agree"]],
    }


def register_cli(sub, common, locations) -> None:
    p = sub.add_parser("baseline", help="Fast Downward baseline: solve, score, simulate, validate")
    common(p)
    p.set_defaults(splits=None)
    p.add_argument("--time-limit", type=float, default=30.0, help="seconds per problem (translate + search)")
    p.add_argument("--search", default=DEFAULT_SEARCH, help="FD search configuration")
    p.add_argument("--domain", default=None, help="ALFRED PDDL domain (default: <alfred>/pddl or beside it)")
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="processes")
    p.add_argument("--no-validate", action="store_true", help="skip the unified-planning validator")
    p.add_argument("--validate-per-type", type=int, default=None,
                   help="validate only the first N problems of each task type (the validator takes seconds each)")
    p.add_argument("--max-trajectories", type=int, default=None)
    p.add_argument("--reach", default="visible", choices=REACH_MODES,
                   help="simulating FD's plans: visible (THOR's camera view within 1.5 m) or location (ALFRED's PDDL)")
    p.add_argument("--data", default=None, help="prepared data folder: its trajectories and scene evidence "
                                                "(default: read --alfred, scenes from these splits)")
    p.add_argument("--out", required=True)

    def run(args) -> int:
        alfred, layouts = locations(args)
        splits = tuple((args.splits or "valid_seen,valid_unseen").split(","))
        s = baseline(BaselineOptions(alfred, layouts, args.out, args.object_types, splits, args.time_limit,
                                     args.search, args.domain, args.workers, not args.no_validate,
                                     args.validate_per_type, args.max_trajectories, args.summary_json, not args.no_progress,
                                     args.reach, args.data))
        print(json.dumps({k: s[k] for k in ("problems", "status", "solved_rate", "solved_reach_goal",
                                            "validator_simulator_agreement", "seconds_mean", "seconds_p95",
                                            "problems_per_s")}, indent=2))
        return 0
    p.set_defaults(func=run)
