"""`roblm prepare`: one Parquet row per annotation with goal, context texts and the target plan."""
from __future__ import annotations

import json
import time
from collections import Counter, defaultdict
from dataclasses import dataclass
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
from roblm.progress import progress

from roblm.alfred.trajectories import SPLITS, SkipReport, Trajectory, iter_trajectories, save_trajectories
from roblm.dataset.graph2nl import CONTEXT_MODES, graph2nl
from roblm.dataset.plan import Plan
from roblm.alfred.initial_state import iter_initial_states
from roblm.alfred.scene import ContainmentCheck, SceneBuilder
from roblm.dataset.samples import (EVIDENCE, FIRST_COLUMN, STEPS_COLUMN, TRAJECTORIES, context_column,
                                   default_object_types, steps_text)

CONTEXT_COLUMNS = tuple(f"context_{m}_{f}" for m in CONTEXT_MODES if m != "none" for f in ("words", "symbols"))
SCHEMA = pa.schema([
    ("split", pa.string()), ("trial_id", pa.string()), ("task", pa.string()), ("annotation", pa.int32()),
    ("task_type", pa.string()), ("floor_plan", pa.string()), ("goal", pa.string()), (STEPS_COLUMN, pa.string()),
    (FIRST_COLUMN, pa.string()),
    *[(c, pa.string()) for c in CONTEXT_COLUMNS],
    ("plan", pa.string()), ("n_steps", pa.int32()), ("pddl_params", pa.string()),
])


@dataclass
class PrepareOptions:
    alfred: str
    layouts: str
    out: str
    object_types: str = ""
    splits: tuple[str, ...] = ("train", "valid_seen", "valid_unseen")
    summary_json: str | None = None
    progress: bool = True
    alfworld_data: str = ""   # ALFWorld's json_2.1.1 tree: its initial_state.pddl files as scene evidence


    def __post_init__(self):
        """The splits ALFRED has, and an output folder that can be one, checked before any work."""
        from roblm.errors import UserError
        self.splits = tuple(self.splits)
        bad = [s for s in self.splits if s not in SPLITS]
        if bad or not self.splits:
            raise UserError(f"--splits {','.join(self.splits)!r}: {', '.join(bad) or 'none given'}: ALFRED's splits "
                            f"are {', '.join(SPLITS)}")
        for path, what in ((self.out, "--out"), (self.summary_json and Path(self.summary_json).parent, "--summary-json")):
            p = Path(path) if path else None
            while p is not None and not p.exists() and p != p.parent:
                p = p.parent
            if p is not None and p.exists() and not p.is_dir():
                raise UserError(f"{what} {path}: {p} is a file, not a folder")
        if self.alfworld_data and not Path(self.alfworld_data).is_dir():
            raise UserError(f"--alfworld-data {self.alfworld_data}: no such folder (it should hold json_2.1.1/)")


def context_texts(builder: SceneBuilder, traj: Trajectory) -> dict[str, str]:
    scene = builder.build(traj)
    # where objects lie for scene_graph_in: inferred as if this trajectory's plan were unknown (the floor plan's
    # other trajectories, else geometry), so the context cannot tell which instance its expert took
    lies_in, _ = builder.infer_containment(traj, scene.objects, own=False)
    out = {}
    for m in CONTEXT_MODES:
        if m == "none":
            continue
        for sym in (False, True):
            out[context_column(m, sym)] = graph2nl(scene, m, traj.pddl_params, symbols=sym, types=builder.types,
                                                   lies_in=lies_in)
    return out


def rows_of(traj: Trajectory, contexts: dict[str, str]) -> list[dict]:
    plan = Plan.of(traj)
    return [{"split": traj.split, "trial_id": traj.trial_id, "task": traj.task, "annotation": a.index,
             "task_type": traj.task_type, "floor_plan": traj.floor_plan, "goal": " ".join(a.goal.split()),
             STEPS_COLUMN: steps_text(a.step_descriptions), FIRST_COLUMN: steps_text(a.step_descriptions[:1]),
             **contexts, "plan": plan.text(), "n_steps": len(plan.steps),
             "pddl_params": json.dumps(traj.pddl_params, sort_keys=True)} for a in traj.annotations]


def prepare(opts: PrepareOptions) -> dict:
    """Write `<out>/<split>.parquet` and return the summary (rows per split, skips, containment agreement)."""
    t0 = time.perf_counter()
    report = SkipReport()
    trajs = list(progress(iter_trajectories(opts.alfred, opts.splits, report), desc="load", enabled=opts.progress))
    found = {t.split for t in trajs} | {e.source.split("/")[-4] for e in report.errors if e.source.count("/") >= 4}
    empty = [s for s in opts.splits if s not in found]
    if empty:   # a split the input does not hold: nothing is written
        from roblm.errors import UserError
        raise UserError(f"--splits {','.join(empty)}: no trajectories of {', '.join(empty)} in {opts.alfred}")
    builder = SceneBuilder(opts.layouts, opts.object_types or default_object_types(opts.layouts), trajs)
    state_errors: list = []
    states = 0
    if opts.alfworld_data:   # THOR's own inventory of each floor plan: a trial's scene never uses its own file
        for state in progress(iter_initial_states(opts.alfworld_data, state_errors), desc="alfworld states",
                              enabled=opts.progress):
            builder.add_state(state)
            states += 1
    rows: dict[str, list[dict]] = defaultdict(list)
    checks: dict[str, ContainmentCheck] = defaultdict(ContainmentCheck)
    no_annotation = Counter()
    for traj in progress(trajs, desc="scenes", enabled=opts.progress):
        checks[traj.split].add(builder, traj)
        if not traj.annotations:
            no_annotation[traj.split] += 1
        rows[traj.split] += rows_of(traj, context_texts(builder, traj))
    out = Path(opts.out)
    out.mkdir(parents=True, exist_ok=True)
    for split in opts.splits:
        table = pa.Table.from_pylist(rows.get(split, []), schema=SCHEMA)
        tmp = out / f".{split}.parquet.tmp"
        pq.write_table(table, tmp)
        tmp.replace(out / f"{split}.parquet")
    # The scenes' evidence, so that evaluation builds exactly the scenes whose contexts are in these rows.
    builder.save_evidence(out / EVIDENCE)
    for split in opts.splits:
        save_trajectories(out / TRAJECTORIES / f"{split}.jsonl.gz", (t for t in trajs if t.split == split))
    summary = {
        "rows": {s: len(rows.get(s, [])) for s in opts.splits},
        "trajectories": dict(report.loaded),
        "trajectories_without_annotations": dict(no_annotation),
        "skipped": len(report.errors), "skipped_by_reason": report.by_reason,
        "skipped_files": [str(e) for e in report.errors],
        "containment_leave_one_out": {s: c.as_dict() for s, c in checks.items()},
        **({"alfworld_states": states, "alfworld_states_skipped": [str(e) for e in state_errors]}
           if opts.alfworld_data else {}),
        "seconds": round(time.perf_counter() - t0, 2),
    }
    if opts.summary_json:
        Path(opts.summary_json).parent.mkdir(parents=True, exist_ok=True)
        Path(opts.summary_json).write_text(json.dumps(summary, indent=2))
    return summary
