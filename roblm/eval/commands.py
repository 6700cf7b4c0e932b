"""`roblm evaluate`, `roblm simulate` and `roblm baseline`: presets of the evaluation core (roblm.eval.run), run
locally; each writes a run folder (config.yaml, samples/*.parquet, metrics.parquet, summary.json)."""
from __future__ import annotations

import json
import os
import sys
from pathlib import Path

from roblm import storage
from roblm.errors import UserError
from roblm.eval.config import (FD_SEARCH, EvalConfig, OptionError, llm_checkpoint, planner_args, planner_help,
                               planner_timeout, resolve_context)
from roblm.sim.grounding import DEFAULT_CANDIDATE_CAP
from roblm.sim.goals import GOAL_RULES
from roblm.sim.reach import REACH_MODES

REACH_HELP = "visible: in the camera's view within 1.5 m (AI2-THOR); location: ALFRED's PDDL locations"
GOAL_RULES_HELP = ("which objects a goal's type names: alfred (the leaderboard's judge: the type is a substring of "
                   "the objectId, so a Pencil counts for Pen and a slice for its whole type) or exact (the type "
                   "itself); rows keep the other rules' verdict in success_other_rules")


def _run_options(p, workers_default: int | None) -> None:
    """The options every preset shares; `--workers` where the planner can fork (not RobLM: it decodes on threads)."""
    p.add_argument("--reach", default="visible", choices=REACH_MODES, help=REACH_HELP)
    p.add_argument("--goal-rules", default="alfred", choices=GOAL_RULES, help=GOAL_RULES_HELP)
    p.add_argument("--candidate-cap", type=int, default=DEFAULT_CANDIDATE_CAP, help="most candidates tried per step")
    p.add_argument("--max-samples", type=int, default=None, help="only the first N samples of each split")
    if workers_default is not None:
        p.add_argument("--workers", type=int, default=workers_default, help="processes (forked; share the loaded scenes)")
    p.add_argument("--out", required=True, help="the run folder to write")
    p.add_argument("--resume", action="store_true", help="finish an interrupted run in --out: finished shards are kept")
    p.add_argument("--retry-errors", action="store_true",
                   help="with --resume: also run again every sample of the finished shards that is an error row (a "
                        "server that was down, a planner time-out); the other rows are kept")


def run_preset(cfg_kw: dict, args, brief) -> int:
    """Validate (exit 2 naming the option), run the core, print a brief summary, copy it to --summary-json."""
    from roblm.eval.run import run_local
    try:
        cfg = EvalConfig(**cfg_kw)
    except OptionError as e:
        print(f"roblm {args.command}: {e}", file=sys.stderr)
        return 2
    if args.workers < 1:
        print(f"roblm {args.command}: --workers {args.workers}: at least 1", file=sys.stderr)
        return 2
    if args.retry_errors and not args.resume:
        print(f"roblm {args.command}: --retry-errors: with --resume (it runs a finished run's error rows again)",
              file=sys.stderr)
        return 2
    parent, name = (str(args.out).rstrip("/").rsplit("/", 1) if storage.is_uri(args.out)
                    else (Path(args.out).resolve().parent, Path(args.out).resolve().name))
    try:
        info = run_local(cfg, parent, name, args.resume, args.workers, not args.no_progress, args.retry_errors)
    except ValueError as e:   # a run folder of another configuration, or results without --resume
        print(f"roblm {args.command}: {e}", file=sys.stderr)
        return 2
    if args.summary_json:
        Path(args.summary_json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.summary_json).write_text(json.dumps(info.summary, indent=2, default=str))
    print(json.dumps(brief(info.summary), indent=2, default=str))
    return 0


def _per_split(s: dict, keys) -> dict:
    return {sp: {k: v.get(k) for k in keys} for sp, v in s["by_split"].items()}


def _data_paths(args) -> dict:
    alfred = args.alfred or os.environ.get("ROBLM_ALFRED")
    layouts = args.layouts or os.environ.get("ROBLM_LAYOUTS") or (alfred and os.path.join(alfred, "layouts"))
    if not layouts:
        raise UserError("no data location: pass --alfred or set ROBLM_ALFRED")
    return {"alfred": alfred, "layouts": layouts, "object_types": args.object_types or ""}


def register_simulate(sub, common) -> None:
    p = sub.add_parser("simulate", help="execute every ground-truth plan in the symbolic simulator (one row each)")
    common(p)
    p.add_argument("--planner", default="expert", choices=["expert"], help="whose plans to execute")
    p.add_argument("--use-ids", action="store_true", help="ground with ALFRED's planner_action instance ids")
    p.add_argument("--data", default=None, help="prepared data folder: its trajectories and scene evidence "
                                                "(default: read --alfred, scenes from these splits)")
    _run_options(p, os.cpu_count() or 1)

    def run(args) -> int:
        kw = _data_paths(args) | dict(data=args.data, planner="expert", splits=tuple(args.splits.split(",")),
                                      use_ids=args.use_ids, per_trajectory=True, candidate_cap=args.candidate_cap,
                                      reach=args.reach, goal_rules=args.goal_rules, max_samples=args.max_samples)
        return run_preset(kw, args, lambda s: {"rows": s["rows"], "errors": s["errors"],
                                               "success": _per_split(s, ("n", "success")),
                                               "failure_reasons": s["failure_reasons"],
                                               "seconds": s["provenance"]["timings"]})
    p.set_defaults(func=run)


def register_baseline(sub, common) -> None:
    p = sub.add_parser("baseline", help="Fast Downward baseline: solve, score, simulate, validate")
    common(p)
    p.set_defaults(splits="valid_seen,valid_unseen")
    p.add_argument("--time-limit", type=float, default=30.0, help="seconds per problem (translate + search)")
    p.add_argument("--search", default=FD_SEARCH, help="FD search configuration")
    p.add_argument("--domain", default=None, help="ALFRED PDDL domain (default: <alfred>/pddl or beside it)")
    p.add_argument("--no-validate", action="store_true", help="skip the unified-planning validator")
    p.add_argument("--validate-per-type", type=int, default=None,
                   help="validate only the first N problems of each task type (the validator takes seconds each)")
    p.add_argument("--data", default=None, help="prepared data folder: its trajectories and scene evidence "
                                                "(default: read --alfred, scenes from these splits)")
    _run_options(p, os.cpu_count() or 1)

    def run(args) -> int:
        kw = _data_paths(args) | dict(data=args.data, planner="fd", splits=tuple(args.splits.split(",")),
                                      per_trajectory=True, fd_time_limit=args.time_limit, fd_search=args.search,
                                      fd_domain=args.domain, validate=not args.no_validate,
                                      validate_per_type=args.validate_per_type, candidate_cap=args.candidate_cap,
                                      reach=args.reach, goal_rules=args.goal_rules, max_samples=args.max_samples, shard_size=8)
        keys = ("problems", "status", "solved_rate", "solved_reach_goal", "validator_simulator_agreement",
                "seconds_mean", "seconds_p95")
        return run_preset(kw, args, lambda s: {k: s.get(k) for k in keys} | {
            "success": _per_split(s, ("n", "success")), "seconds": s["provenance"]["timings"]})
    p.set_defaults(func=run)


def register_evaluate(sub, common) -> None:
    from roblm.options import add_dataclass_args
    from roblm.planners.llm.options import LLMOptions, llm_fields
    from roblm.planners.lm.options import ENSEMBLE_HELP, add_decoding_args
    p = sub.add_parser("evaluate", help="plan, score and (optionally) simulate every annotation: a RobLM checkpoint, "
                                        "plans from a file, a prompted LLM or a planner class")
    common(p)
    p.set_defaults(splits="valid_seen,valid_unseen")
    p.add_argument("--planner", default="roblm", help=planner_help())
    p.add_argument("--checkpoint", default=None, help="--planner roblm: checkpoint folder from `roblm train`")
    p.add_argument("--plans", default=None, help="--planner file: the plans file (JSONL, Parquet or CSV: split, "
                                                 "trial_id, annotation, plan, optionally sample)")
    p.add_argument("--planner-args", default="", help="a JSON object of settings for a planner class")
    p.add_argument("--planner-timeout", type=float, default=-1.0,
                   help="seconds a planner may take for one batch before its samples become error rows (0: no "
                        "limit; default: 600 for planners from outside, no limit for roblm's own)")
    p.add_argument("--ensemble", default="", metavar="CKPT[,CKPT...]", help=ENSEMBLE_HELP)
    p.add_argument("--data", required=True, help="output folder of `roblm prepare`")
    p.add_argument("--context", default=None, help="context mode (default: the checkpoint's)")
    p.add_argument("--symbols", action="store_true", default=None, help="symbol context (default: the checkpoint's)")
    p.add_argument("--instructions", default=None, choices=["goal", "steps"],
                   help="goal, or goal and ALFRED's step descriptions (default: the checkpoint's)")
    p.add_argument("--force-context", action="store_true",
                   help="allow a context, symbols or instructions other than the checkpoint's")
    add_decoding_args(p)
    p.add_argument("--select", default="first", choices=["first", "feasible"],
                   help="first: a row per generated plan; feasible: per sample the first candidate the simulator can "
                        "execute step by step (never checking the goal), else the one with most executable steps")
    p.add_argument("--candidates", type=int, default=None, help="with --select feasible: N candidates (--num-samples)")
    p.add_argument("--greedy-first", action="store_true",
                   help="with --select feasible: the greedy plan is the first candidate and is executed first; the "
                        "other N-1 are decoded only for samples where one of its steps fails (the same choice "
                        "rule, decoding N only where it is needed)")
    p.add_argument("--replan", type=int, default=0, metavar="R",
                   help="with --simulate: when a step fails, keep the steps carried out and decode the rest again "
                        "(greedy, constrained, the failed step banned at its position), at most R times a sample")
    p.add_argument("--simulate", action="store_true", help="execute plans in the symbolic simulator")
    _run_options(p, None)

    add_dataclass_args(p.add_argument_group("--planner llm"), LLMOptions)

    def run(args) -> int:
        llm = {f.name: getattr(args, f.name) for f in llm_fields()} if args.planner == "llm" else {}
        if args.planner == "roblm" and not (args.checkpoint and (Path(args.checkpoint) / "model.safetensors").is_file()):
            print(f"roblm evaluate: --checkpoint: {args.checkpoint} holds no model.safetensors (--planner roblm "
                  f"needs a checkpoint folder from roblm train)", file=sys.stderr)
            return 2
        trained = args.checkpoint if args.planner == "roblm" else llm_checkpoint(args.planner, llm)
        try:
            if trained:
                context, symbols, instructions = resolve_context(trained, args.context, args.symbols,
                                                                 args.force_context, args.instructions)
            else:
                context, symbols, instructions = args.context or "none", bool(args.symbols), args.instructions or "goal"
            extra = dict(planner_args=planner_args(args.planner_args), plans=args.plans, llm=llm,
                         planner_timeout=planner_timeout(args.planner_timeout))
        except OptionError as e:
            print(f"roblm evaluate: {e}", file=sys.stderr)
            return 2
        paths = _data_paths(args) if args.simulate else {"alfred": None, "layouts": None, "object_types": ""}
        kw = paths | extra | dict(data=args.data, planner=args.planner, checkpoint=args.checkpoint,
                          ensemble=tuple(c for c in args.ensemble.split(",") if c),
                          splits=tuple(args.splits.split(",")), context=context, symbols=symbols,
                          instructions=instructions,
                          decoding=args.decoding, num_samples=args.candidates or args.num_samples, top_k=args.top_k,
                          top_p=args.top_p, select=args.select, greedy_first=args.greedy_first, replan=args.replan,
                          num_beams=args.num_beams, batch_size=args.batch_size, max_new_tokens=args.max_new_tokens,
                          constrained=args.constrained, decoder=args.decoder, seed=args.seed, simulate=args.simulate,
                          candidate_cap=args.candidate_cap, reach=args.reach, goal_rules=args.goal_rules, max_samples=args.max_samples)
        args.workers = 1   # one process: a model decodes on threads
        return run_preset(kw, args, lambda s: {
            "mean_over_task_types": {sp: v["mean_over_task_types"] for sp, v in s["by_split"].items()},
            "rows": s["rows"], "errors": s["errors"], "seconds": s["provenance"]["timings"]})
    p.set_defaults(func=run)
