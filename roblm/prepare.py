"""`roblm prepare`: one Parquet row per annotation with goal, context texts and the target plan."""
from __future__ import annotations

import json
import os
import time
from collections import Counter, defaultdict
from dataclasses import dataclass
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
from tqdm import tqdm

from roblm.data import SkipReport, Trajectory, iter_trajectories, load_trajectories, save_trajectories
from roblm.graph2nl import CONTEXT_MODES, graph2nl
from roblm.plan import Plan
from roblm.scene import ContainmentCheck, SceneBuilder

EVIDENCE = "evidence.json"
TRAJECTORIES = "trajectories"    # <out>/trajectories/<split>.jsonl.gz: the parsed trajectories
CONTEXT_COLUMNS = tuple(f"context_{m}_{f}" for m in CONTEXT_MODES if m != "none" for f in ("words", "symbols"))
SCHEMA = pa.schema([
    ("split", pa.string()), ("trial_id", pa.string()), ("task", pa.string()), ("annotation", pa.int32()),
    ("task_type", pa.string()), ("floor_plan", pa.string()), ("goal", pa.string()),
    *[(c, pa.string()) for c in CONTEXT_COLUMNS],
    ("plan", pa.string()), ("n_steps", pa.int32()), ("pddl_params", pa.string()),
])


def context_column(mode: str, symbols: bool = False) -> str | None:
    """Column of the prepared dataset holding a context mode's text (None for `none`)."""
    return None if mode == "none" else f"context_{mode}_{'symbols' if symbols else 'words'}"


@dataclass
class PrepareOptions:
    alfred: str
    layouts: str
    out: str
    object_types: str = ""
    splits: tuple[str, ...] = ("train", "valid_seen", "valid_unseen")
    summary_json: str | None = None
    progress: bool = True


def default_object_types(layouts: str) -> str:
    """`ai2thor_object_types.csv` beside the layouts folder, unless ROBLM_OBJECT_TYPES says otherwise."""
    return os.environ.get("ROBLM_OBJECT_TYPES") or str(Path(layouts).parent / "ai2thor_object_types.csv")


def evaluation_builder(layouts: str, object_types: str, trajectories, data: str | os.PathLike | None = None
                       ) -> SceneBuilder:
    """Scenes for evaluation: with the evidence `roblm prepare` saved in `data` (the scenes its contexts describe),
    else with the evidence of the given trajectories."""
    types = object_types or default_object_types(layouts)
    evidence = Path(data) / EVIDENCE if data else None
    if evidence is not None and evidence.is_file():
        builder = SceneBuilder(layouts, types)
        builder.load_evidence(evidence)
        return builder
    return SceneBuilder(layouts, types, trajectories)


def evaluation_trajectories(alfred: str | os.PathLike | None, data: str | os.PathLike | None, splits,
                            report: SkipReport | None = None) -> list[Trajectory]:
    """The splits' trajectories: from `roblm prepare`'s copy in `data` where it has every split (a fraction of a
    second, where streaming the archive takes seconds in every simulator actor), else read from `alfred`."""
    files = [Path(data) / TRAJECTORIES / f"{s}.jsonl.gz" for s in splits] if data else []
    if files and all(f.is_file() for f in files):
        found = [t for f in files for t in load_trajectories(f)]
        if report is not None:
            report.loaded.update(t.split for t in found)
        return found
    if alfred is None:
        raise FileNotFoundError(f"no prepared trajectories for {','.join(splits)} under {data} and no ALFRED folder")
    return list(iter_trajectories(alfred, splits, report))


def context_texts(builder: SceneBuilder, traj: Trajectory) -> dict[str, str]:
    scene = builder.build(traj)
    out = {}
    for m in CONTEXT_MODES:
        if m == "none":
            continue
        for sym in (False, True):
            out[context_column(m, sym)] = graph2nl(scene, m, traj.pddl_params, symbols=sym, types=builder.types)
    return out


def rows_of(traj: Trajectory, contexts: dict[str, str]) -> list[dict]:
    plan = Plan.of(traj)
    return [{"split": traj.split, "trial_id": traj.trial_id, "task": traj.task, "annotation": a.index,
             "task_type": traj.task_type, "floor_plan": traj.floor_plan, "goal": " ".join(a.goal.split()),
             **contexts, "plan": plan.text(), "n_steps": len(plan.steps),
             "pddl_params": json.dumps(traj.pddl_params, sort_keys=True)} for a in traj.annotations]


def prepare(opts: PrepareOptions) -> dict:
    """Write `<out>/<split>.parquet` and return the summary (rows per split, skips, containment agreement)."""
    t0 = time.perf_counter()
    report = SkipReport()
    trajs = list(tqdm(iter_trajectories(opts.alfred, opts.splits, report), desc="load", disable=not opts.progress))
    builder = SceneBuilder(opts.layouts, opts.object_types or default_object_types(opts.layouts), trajs)
    rows: dict[str, list[dict]] = defaultdict(list)
    checks: dict[str, ContainmentCheck] = defaultdict(ContainmentCheck)
    no_annotation = Counter()
    for traj in tqdm(trajs, desc="scenes", disable=not opts.progress):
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
        "seconds": round(time.perf_counter() - t0, 2),
    }
    if opts.summary_json:
        Path(opts.summary_json).parent.mkdir(parents=True, exist_ok=True)
        Path(opts.summary_json).write_text(json.dumps(summary, indent=2))
    return summary
