"""`roblm simulate`: execute each trajectory's ground-truth plan in the symbolic simulator, one row each."""
from __future__ import annotations

import json
import time
from collections import Counter, defaultdict
from dataclasses import asdict, dataclass
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
from tqdm import tqdm

from roblm.data import DataError, SkipReport, Trajectory
from roblm.grounding import DEFAULT_CANDIDATE_CAP, Execution, Executor, StepIds
from roblm.plan import Plan
from roblm.reach import REACH_MODES, check_mode
from roblm.scene import SceneBuilder
from roblm.sim import SymbolicSimulator

STEP_TYPE = pa.struct([("index", pa.int32()), ("action", pa.string()), ("args", pa.list_(pa.string())),
                       ("ok", pa.bool_()), ("reason", pa.string()), ("instance", pa.string()),
                       ("candidates", pa.int32()), ("low_actions", pa.int32())])
SCHEMA = pa.schema([
    ("split", pa.string()), ("trial_id", pa.string()), ("task", pa.string()), ("task_type", pa.string()),
    ("floor_plan", pa.string()), ("planner", pa.string()), ("use_ids", pa.bool_()), ("reach", pa.string()),
    ("plan", pa.string()),
    ("success", pa.bool_()), ("goal_satisfied", pa.int32()), ("goal_total", pa.int32()), ("goal_fraction", pa.float64()),
    ("steps", pa.list_(STEP_TYPE)), ("steps_ok", pa.int32()), ("failure_reason", pa.string()),
    ("low_actions", pa.int32()), ("expert_low_actions", pa.int32()), ("path_m", pa.float64()),
    ("candidates_tried", pa.int32()), ("seconds", pa.float64()), ("error", pa.string()), ("source", pa.string()),
])


def execute_plan(builder: SceneBuilder, traj: Trajectory, plan: Plan, use_ids: bool = False,
                 candidate_cap: int = DEFAULT_CANDIDATE_CAP, reach: str = "visible") -> Execution:
    """Run a high-level plan from the trajectory's initial scene (ids only for its own ground-truth plan)."""
    sim = SymbolicSimulator(builder.build(traj), reach)
    ids = StepIds.of(traj) if use_ids else None
    return Executor(sim, candidate_cap).run(plan, ids, traj.task_type, traj.pddl_params)


def execution_row(traj: Trajectory, plan: Plan, ex: Execution, planner: str, use_ids: bool,
                  reach: str = "visible") -> dict:
    return {
        "split": traj.split, "trial_id": traj.trial_id, "task": traj.task, "task_type": traj.task_type,
        "floor_plan": traj.floor_plan, "planner": planner, "use_ids": use_ids, "reach": reach, "plan": plan.text(),
        "success": ex.success, "goal_satisfied": ex.goal.satisfied if ex.goal else None,
        "goal_total": ex.goal.total if ex.goal else None, "goal_fraction": ex.goal.fraction if ex.goal else None,
        "steps": [asdict(s) | {"args": list(s.args)} for s in ex.steps], "steps_ok": sum(s.ok for s in ex.steps),
        "failure_reason": ex.failure_reason, "low_actions": ex.low_actions,
        "expert_low_actions": traj.low_action_count, "path_m": round(ex.path_m, 3),
        "candidates_tried": ex.candidates_tried, "seconds": ex.seconds, "error": None, "source": traj.source,
    }


def error_row(err: DataError, split: str, planner: str, use_ids: bool, reach: str = "visible") -> dict:
    parts = err.source.split("!")[-1].split("/")
    return {"split": split, "trial_id": parts[-2] if len(parts) >= 2 else "", "task": parts[-3] if len(parts) >= 3 else "",
            "planner": planner, "use_ids": use_ids, "reach": reach, "success": False, "steps": [], "error": str(err),
            "source": err.source}


@dataclass
class SimulateOptions:
    alfred: str
    layouts: str
    out: str
    object_types: str = ""
    splits: tuple[str, ...] = ("train", "valid_seen", "valid_unseen")
    use_ids: bool = False
    candidate_cap: int = DEFAULT_CANDIDATE_CAP
    summary_json: str | None = None
    progress: bool = True
    reach: str = "visible"
    data: str | None = None

    def __post_init__(self):
        check_mode(self.reach)


def simulate(opts: SimulateOptions) -> dict:
    """Execute every ground-truth plan; write `<out>/<split>.parquet` and return the summary."""
    from roblm.prepare import evaluation_builder, evaluation_trajectories
    t0 = time.perf_counter()
    report = SkipReport()
    trajs = evaluation_trajectories(opts.alfred, opts.data, opts.splits, report)
    builder = evaluation_builder(opts.layouts, opts.object_types, trajs, opts.data)
    rows: dict[str, list[dict]] = defaultdict(list)
    for err in report.errors:
        split = next((s for s in opts.splits if f"/{s}/" in err.source), "")
        rows[split].append(error_row(err, split, "expert", opts.use_ids, opts.reach))
    for traj in tqdm(trajs, desc="simulate", disable=not opts.progress):
        plan = Plan.of(traj)
        ex = execute_plan(builder, traj, plan, opts.use_ids, opts.candidate_cap, opts.reach)
        rows[traj.split].append(execution_row(traj, plan, ex, "expert", opts.use_ids, opts.reach))
    out = Path(opts.out)
    out.mkdir(parents=True, exist_ok=True)
    for split in opts.splits:
        tmp = out / f".{split}.parquet.tmp"
        pq.write_table(pa.Table.from_pylist(rows.get(split, []), schema=SCHEMA), tmp)
        tmp.replace(out / f"{split}.parquet")
    summary = summarize([r for rs in rows.values() for r in rs])
    summary["seconds"] = round(time.perf_counter() - t0, 2)
    summary["use_ids"] = opts.use_ids
    summary["reach"] = opts.reach
    if opts.summary_json:
        Path(opts.summary_json).parent.mkdir(parents=True, exist_ok=True)
        Path(opts.summary_json).write_text(json.dumps(summary, indent=2))
    return summary


def summarize(rows: list[dict]) -> dict:
    by_split, by_type = defaultdict(lambda: [0, 0]), defaultdict(lambda: [0, 0])
    reasons = Counter()
    for r in rows:
        for d, k in ((by_split, r["split"]), (by_type, r.get("task_type") or "error")):
            d[k][0] += bool(r["success"])
            d[k][1] += 1
        if not r["success"]:
            reasons[(r.get("error") and "data_error") or r.get("failure_reason", "").split(": ")[-1]] += 1
    rate = lambda v: {"success": v[0], "total": v[1], "rate": round(v[0] / v[1], 4) if v[1] else None}
    n_ok = sum(bool(r["success"]) for r in rows)
    return {"trajectories": len(rows), "success": n_ok, "success_rate": round(n_ok / len(rows), 4) if rows else None,
            "by_split": {k: rate(v) for k, v in sorted(by_split.items())},
            "by_task_type": {k: rate(v) for k, v in sorted(by_type.items())},
            "failure_reasons": dict(reasons.most_common()),
            "failures": [{"split": r["split"], "trial_id": r["trial_id"], "task": r.get("task"),
                          "reason": r.get("error") or r.get("failure_reason")} for r in rows if not r["success"]]}


def register_cli(sub, common, locations) -> None:
    p = sub.add_parser("simulate", help="execute plans in the symbolic simulator: <out>/<split>.parquet")
    common(p)
    p.add_argument("--planner", default="expert", choices=["expert"], help="whose plans to execute")
    p.add_argument("--use-ids", action="store_true", help="ground with ALFRED's planner_action instance ids")
    p.add_argument("--candidate-cap", type=int, default=DEFAULT_CANDIDATE_CAP, help="most candidates tried per step")
    p.add_argument("--reach", default="visible", choices=REACH_MODES,
                   help="visible: in the camera's view within 1.5 m (AI2-THOR); location: ALFRED's PDDL locations")
    p.add_argument("--data", default=None, help="prepared data folder: its trajectories and scene evidence "
                                                "(default: read --alfred, scenes from these splits)")
    p.add_argument("--out", required=True, help="output folder")

    def run(args) -> int:
        alfred, layouts = locations(args)
        s = simulate(SimulateOptions(alfred, layouts, args.out, args.object_types, tuple(args.splits.split(",")),
                                     args.use_ids, args.candidate_cap, args.summary_json, not args.no_progress,
                                     args.reach, args.data))
        brief = {k: s[k] for k in ("trajectories", "success", "success_rate", "by_split", "failure_reasons", "seconds")}
        print(json.dumps(brief, indent=2))
        return 0
    p.set_defaults(func=run)
