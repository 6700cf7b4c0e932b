"""`roblm evaluate`: generate plans for prepared samples, score them, optionally execute them in simulation."""
from __future__ import annotations

import json
from collections import defaultdict
from dataclasses import asdict, dataclass, field
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from roblm.generate import GenerationConfig, add_decoding_args, decoding_config, generate_for
from roblm.grounding import DEFAULT_CANDIDATE_CAP
from roblm.lm import load_checkpoint
from roblm.prepare import context_column
from roblm.reach import REACH_MODES, check_mode
from roblm.scoring import SymbolicBackend, domain_words, score_sample, simulate_sample


@dataclass
class EvaluateOptions:
    checkpoint: str
    data: str
    out: str
    splits: tuple[str, ...] = ("valid_seen", "valid_unseen")
    context: str | None = None          # default: the checkpoint's training context
    symbols: bool | None = None
    generation: GenerationConfig = field(default_factory=GenerationConfig)
    simulate: bool = False
    alfred: str | None = None
    layouts: str | None = None
    object_types: str = ""
    candidate_cap: int = DEFAULT_CANDIDATE_CAP
    max_samples: int | None = None
    summary_json: str | None = None
    progress: bool = True
    reach: str = "visible"

    def __post_init__(self):
        check_mode(self.reach)


def load_samples(data: str, splits: tuple[str, ...], max_samples: int | None = None) -> pd.DataFrame:
    df = pd.concat([pd.read_parquet(Path(data) / f"{s}.parquet") for s in splits], ignore_index=True)
    return df.head(max_samples) if max_samples else df


def evaluate(opts: EvaluateOptions) -> dict:
    """Rows per (annotation, generated sample) in `<out>/<split>.parquet` and a summary per split and task type."""
    m, training = load_checkpoint(opts.checkpoint)
    context = opts.context or training.get("context", "none")
    symbols = training.get("symbols", False) if opts.symbols is None else opts.symbols
    col = context_column(context, symbols)
    df = load_samples(opts.data, opts.splits, opts.max_samples)
    rows = df.to_dict("records")
    domain = domain_words(rows)
    texts, gen_seconds = generate_for(m, rows, col, opts.generation, domain)
    builder, trajs, scenes = None, {}, {}
    if opts.simulate:
        if not opts.alfred or not opts.layouts:
            raise ValueError("--simulate needs --alfred and --layouts")
        from roblm.prepare import evaluation_builder, evaluation_trajectories
        found = evaluation_trajectories(opts.alfred, opts.data, opts.splits)
        trajs = {(t.split, t.trial_id): t for t in found}
        builder = evaluation_builder(opts.layouts, opts.object_types, found, opts.data)
    backend = SymbolicBackend(opts.reach)
    per_plan = gen_seconds / max(1, sum(len(t) for t in texts))
    out_rows = []
    for r, gens in zip(rows, texts):
        for k, text in enumerate(gens):
            row = {"split": r["split"], "trial_id": r["trial_id"], "annotation": int(r["annotation"]), "sample": k,
                   "task_type": r["task_type"], "goal": r["goal"], "context": context, "symbols": symbols,
                   "decoding": opts.generation.decoding, "constrained": opts.generation.constrained,
                   "reach": opts.reach, "target_plan": r["plan"], **score_sample(r, text), "gen_seconds": per_plan, "error": None}
            if builder is not None:
                traj = trajs.get((r["split"], r["trial_id"]))
                if traj is None:
                    row["error"] = f"trajectory {r['split']}/{r['trial_id']} not found under {opts.alfred}"
                else:
                    try:
                        key = (r["split"], r["trial_id"])
                        if key not in scenes:   # one scene per trajectory, shared by its annotations and samples
                            scenes[key] = builder.build(traj)
                        row |= simulate_sample(scenes[key], traj, text, r["plan"], opts.candidate_cap, backend)
                    except Exception as e:   # a sample that fails is an error row, never a lost sample
                        row["error"] = f"{type(e).__name__}: {e}"
            out_rows.append(row)
    out = Path(opts.out)
    out.mkdir(parents=True, exist_ok=True)
    for split in opts.splits:
        part = [x for x in out_rows if x["split"] == split]
        tmp = out / f".{split}.parquet.tmp"
        pq.write_table(pa.Table.from_pylist(part), tmp)
        tmp.replace(out / f"{split}.parquet")
    summary = summarize(out_rows)
    summary |= {"checkpoint": opts.checkpoint, "context": context, "symbols": symbols,
                "generation": asdict(opts.generation), "samples": len(rows), "plans": len(out_rows),
                "generation_seconds": round(gen_seconds, 2), "plans_per_s": round(len(out_rows) / gen_seconds, 2)}
    if opts.summary_json:
        Path(opts.summary_json).parent.mkdir(parents=True, exist_ok=True)
        Path(opts.summary_json).write_text(json.dumps(summary, indent=2))
    return summary


def summarize(rows: list[dict]) -> dict:
    """Mean accuracies per split and task type (and the mean over task types), step accuracy per action."""
    groups = defaultdict(list)
    for r in rows:
        groups[(r["split"], r["task_type"])].append(r)
    keys = ["parsed", "args_in_scene", "action_acc", "argument_acc", "full_acc"] + (["success", "goal_fraction"] if rows and "success" in rows[0] else [])
    mean = lambda rs, k: round(sum(float(x.get(k) or 0) for x in rs) / len(rs), 4) if rs else None
    out: dict = {"by_split": {}}
    for split in sorted({r["split"] for r in rows}):
        types = sorted(t for s, t in groups if s == split)
        per_type = {t: {k: mean(groups[(split, t)], k) for k in keys} | {"n": len(groups[(split, t)])} for t in types}
        srows = [r for r in rows if r["split"] == split]
        steps, subs = defaultdict(list), defaultdict(list)
        for r in srows:
            for s in r["step_acc"]:
                steps[s["action"]].append(s["ok"])
            for s in r.get("subtask") or []:
                subs[s["action"]].append(s["ok"])
        out["by_split"][split] = {
            "n": len(srows), "overall": {k: mean(srows, k) for k in keys},
            "mean_over_task_types": {k: round(sum(v[k] for v in per_type.values()) / len(per_type), 4) for k in keys},
            "by_task_type": per_type,
            "step_accuracy_by_action": {a: round(sum(v) / len(v), 4) for a, v in sorted(steps.items())},
            "subtask_success_by_action": {a: round(sum(v) / len(v), 4) for a, v in sorted(subs.items())},
        }
    return out


def register_cli(sub, common, locations) -> None:
    p = sub.add_parser("evaluate", help="generate, score and (optionally) simulate plans of a checkpoint")
    p.add_argument("--checkpoint", required=True, help="checkpoint folder from `roblm train`")
    p.add_argument("--data", required=True, help="output folder of `roblm prepare`")
    p.add_argument("--splits", default="valid_seen,valid_unseen")
    p.add_argument("--context", default=None, help="context mode (default: the checkpoint's)")
    p.add_argument("--symbols", action="store_true", default=None, help="symbol context (default: the checkpoint's)")
    add_decoding_args(p)
    p.add_argument("--simulate", action="store_true", help="execute plans in the symbolic simulator")
    p.add_argument("--alfred", default=None, help="with --simulate: ALFRED json (env ROBLM_ALFRED)")
    p.add_argument("--layouts", default=None, help="with --simulate: layouts folder (env ROBLM_LAYOUTS)")
    p.add_argument("--object-types", default="")
    p.add_argument("--candidate-cap", type=int, default=DEFAULT_CANDIDATE_CAP)
    p.add_argument("--reach", default="visible", choices=REACH_MODES,
                   help="with --simulate: visible (THOR's camera view within 1.5 m) or location (ALFRED's PDDL)")
    p.add_argument("--max-samples", type=int, default=None, help="evaluate only the first N annotations")
    p.add_argument("--out", required=True)
    p.add_argument("--summary-json", default=None)
    p.add_argument("--no-progress", action="store_true")

    def run(args) -> int:
        import os
        alfred = args.alfred or os.environ.get("ROBLM_ALFRED")
        layouts = args.layouts or os.environ.get("ROBLM_LAYOUTS") or (alfred and os.path.join(alfred, "layouts"))
        cfg = decoding_config(args)
        s = evaluate(EvaluateOptions(args.checkpoint, args.data, args.out, tuple(args.splits.split(",")),
                                     args.context, args.symbols, cfg, args.simulate, alfred, layouts,
                                     args.object_types, args.candidate_cap, args.max_samples, args.summary_json,
                                     not args.no_progress, args.reach))
        brief = {sp: v["mean_over_task_types"] for sp, v in s["by_split"].items()}
        print(json.dumps({"mean_over_task_types": brief, "plans_per_s": s["plans_per_s"]}, indent=2))
        return 0
    p.set_defaults(func=run)
