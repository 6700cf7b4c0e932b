"""`roblm evaluate`: generate plans for prepared samples, score them, optionally execute them in simulation."""
from __future__ import annotations

import json
from collections import defaultdict
from dataclasses import asdict, dataclass, field
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from roblm.data import Trajectory, iter_trajectories
from roblm.generate import GenerationConfig, add_decoding_args, decoding_config, generate
from roblm.grounding import DEFAULT_CANDIDATE_CAP, Executor, subtask_success
from roblm.lm import LoadedModel, load_checkpoint
from roblm.metrics import plan_accuracy
from roblm.plan import parse_plan
from roblm.prepare import context_column
from roblm.scene import Scene
from roblm.sim import SymbolicSimulator


def scene_words(row: dict) -> frozenset[str]:
    """The object words of a sample's scene, read from its scene-knowledge context."""
    text = row["context_scene_knowledge_words"]
    return frozenset(w.strip() for w in text.split("=", 1)[1].rstrip("]").split(",") if w.strip())


def domain_words(rows: list[dict]) -> frozenset[str]:
    """The object words of every scene in `rows`: what a no-context model may name when constrained."""
    return frozenset().union(*(scene_words(r) for r in rows)) if rows else frozenset()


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


def symbolic_backend(scene: Scene, traj: Trajectory) -> SymbolicSimulator:
    """The embedded backend: a fresh symbolic simulator at the trajectory's initial state."""
    return SymbolicSimulator(scene)


def simulate_sample(scene: Scene, traj: Trajectory, text: str, truth_text: str,
                    candidate_cap: int = DEFAULT_CANDIDATE_CAP, backend=symbolic_backend, ids=None) -> dict:
    """Execute a generated plan (words only, multi-candidate grounding) from the trajectory's initial scene.

    `backend(scene, traj)` returns a Simulator reset to that state (symbolic, or roblm.thor.ThorBackend);
    `ids` (StepIds per step) execute a planner's own instance choices, as for Fast Downward's plans.
    """
    plan, truth = parse_plan(text).plan, parse_plan(truth_text).plan
    ex = Executor(backend(scene, traj), candidate_cap).run(plan, ids, traj.task_type, traj.pddl_params)
    sub = subtask_success(backend(scene, traj), ex, plan, truth, ids)
    return {"success": ex.success, "goal_fraction": ex.goal.fraction if ex.goal else 0.0,
            "sim_steps": [asdict(s) | {"args": list(s.args)} for s in ex.steps],
            "subtask": [{"action": gt.action, "ok": ok} for gt, ok in zip(truth.steps, sub)],
            "failure_reason": ex.failure_reason, "low_actions": ex.low_actions, "candidates_tried": ex.candidates_tried,
            "sim_seconds": ex.seconds}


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


def load_samples(data: str, splits: tuple[str, ...], max_samples: int | None = None) -> pd.DataFrame:
    df = pd.concat([pd.read_parquet(Path(data) / f"{s}.parquet") for s in splits], ignore_index=True)
    return df.head(max_samples) if max_samples else df


def generate_for(m: LoadedModel, rows: list[dict], col: str | None, cfg: GenerationConfig,
                 domain: frozenset[str]) -> tuple[list[list[str]], float]:
    """Generations for rows: constrained arguments are the scene's words with context, the domain's without."""
    prompts = [(r["goal"], r[col] if col else "") for r in rows]
    words = [scene_words(r) if col else domain for r in rows] if cfg.constrained else None
    g = generate(m, prompts, cfg, words)
    return g.texts, g.seconds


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
    builder, trajs = None, {}
    if opts.simulate:
        if not opts.alfred or not opts.layouts:
            raise ValueError("--simulate needs --alfred and --layouts")
        from roblm.prepare import evaluation_builder
        found = list(iter_trajectories(opts.alfred, opts.splits))
        trajs = {(t.split, t.trial_id): t for t in found}
        builder = evaluation_builder(opts.layouts, opts.object_types, found, opts.data)
    per_plan = gen_seconds / max(1, sum(len(t) for t in texts))
    out_rows = []
    for r, gens in zip(rows, texts):
        for k, text in enumerate(gens):
            row = {"split": r["split"], "trial_id": r["trial_id"], "annotation": int(r["annotation"]), "sample": k,
                   "task_type": r["task_type"], "goal": r["goal"], "context": context, "symbols": symbols,
                   "decoding": opts.generation.decoding, "constrained": opts.generation.constrained,
                   "target_plan": r["plan"], **score_sample(r, text), "gen_seconds": per_plan, "error": None}
            if builder is not None:
                traj = trajs.get((r["split"], r["trial_id"]))
                if traj is None:
                    row["error"] = f"trajectory {r['split']}/{r['trial_id']} not found under {opts.alfred}"
                else:
                    try:
                        row |= simulate_sample(builder.build(traj), traj, text, r["plan"], opts.candidate_cap)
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
                                     not args.no_progress))
        brief = {sp: v["mean_over_task_types"] for sp, v in s["by_split"].items()}
        print(json.dumps({"mean_over_task_types": brief, "plans_per_s": s["plans_per_s"]}, indent=2))
        return 0
    p.set_defaults(func=run)
