"""`roblm evaluate`, `roblm simulate` and `roblm baseline`: presets of the evaluation core (roblm.eval.run), run
locally; each writes a run folder (config.yaml, samples/*.parquet, metrics.parquet, summary.json)."""
from __future__ import annotations

import json
import os
from pathlib import Path

from roblm import storage
from roblm.errors import UserError
from roblm.eval.config import ConfigOptions, EvalConfig
from roblm.eval.options import JobOptions, Options, add_option_groups, parse
from roblm.options import OptionError, add_options, add_summary_flag, pick

# the options of the presets, as the one dataclass states them (their own defaults apart)
PRESET = ("data", "candidate_cap", "reach", "goal_rules", "max_samples")


def _run_options(p, workers_default: int | None) -> None:
    """What every preset takes about its run folder; `--workers` where the planner can fork (not RobLM: it decodes
    on threads)."""
    if workers_default is not None:
        p.add_argument("--workers", type=int, default=workers_default, help="processes (forked; share the loaded scenes)")
    p.add_argument("--out", required=True, help="the run folder to write")
    add_options(p, JobOptions, only=("resume", "retry_errors"))


def run_preset(o: Options, args, brief) -> int:
    """Run the core in this process into the run folder --out, print a brief summary, copy it to --summary-json
    (a bad option has stopped it already: Options' checks, a UserError)."""
    from roblm.eval.execute import run_local
    if getattr(args, "workers", 1) < 1:
        raise OptionError(f"--workers {args.workers}: at least 1")
    parent, name = (str(args.out).rstrip("/").rsplit("/", 1) if storage.is_uri(args.out)
                    else (Path(args.out).resolve().parent, Path(args.out).resolve().name))
    info = run_local(o.config, parent, name, o.job.resume, getattr(args, "workers", 1), not args.no_progress,
                     o.job.retry_errors)
    if args.summary_json:
        Path(args.summary_json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.summary_json).write_text(json.dumps(info.summary, indent=2, default=str))
    print(json.dumps(brief(info.summary), indent=2, default=str))
    return 0


def _preset(args, **fixed) -> Options:
    """A preset's Options: what its command line gives (the common location options too), and what it fixes."""
    given = pick(ConfigOptions, args) | {"data": args.data or ""}
    given |= {"alfred": args.alfred or "", "layouts": args.layouts or ""}
    if not given["alfred"] and not given["layouts"]:
        raise UserError("no data location: pass --alfred or set ROBLM_ALFRED")
    return Options(config=EvalConfig(**given | fixed), job=JobOptions(out=str(args.out), resume=args.resume,
                                                                         retry_errors=args.retry_errors))


def _per_split(s: dict, keys) -> dict:
    return {sp: {k: v.get(k) for k in keys} for sp, v in s["by_split"].items()}


def register_simulate(sub, common) -> None:
    p = sub.add_parser("simulate", help="execute every ground-truth plan in the symbolic simulator (one row each)")
    common(p, every_split=True)
    add_options(p, ConfigOptions, only=(*PRESET, "use_ids"), defaults={"data": None})
    add_options(p, ConfigOptions, only=("planner",), defaults={"planner": "expert"})   # (the expert's, always)
    _run_options(p, os.cpu_count() or 1)

    def run(args) -> int:
        if args.planner != "expert":
            raise OptionError(f"--planner {args.planner}: roblm simulate executes the expert's plans (roblm evaluate "
                              f"and jobs/eval.py run any planner)")
        return run_preset(_preset(args, planner="expert", per_trajectory=True), args, lambda s: {
            "rows": s["rows"], "errors": s["errors"], "success": _per_split(s, ("n", "success")),
            "failure_reasons": s["failure_reasons"], "seconds": s["provenance"]["timings"]})
    p.set_defaults(func=run)


def register_baseline(sub, common) -> None:
    p = sub.add_parser("baseline", help="Fast Downward baseline: solve, score, simulate, validate")
    common(p)
    add_options(p, ConfigOptions, only=(*PRESET, "fd_time_limit", "fd_search", "fd_domain", "fd_validate",
                                        "validate_per_type"), defaults={"data": None, "fd_validate": True})
    _run_options(p, os.cpu_count() or 1)

    def run(args) -> int:
        keys = ("problems", "status", "solved_rate", "solved_reach_goal", "validator_simulator_agreement",
                "seconds_mean", "seconds_p95")
        o = _preset(args, planner="fd", per_trajectory=True, shard_size=8)
        return run_preset(o, args, lambda s: {k: s.get(k) for k in keys} | {
            "success": _per_split(s, ("n", "success")), "seconds": s["provenance"]["timings"]})
    p.set_defaults(func=run)


def register_evaluate(sub, common) -> None:
    p = sub.add_parser("evaluate", help="plan, score and simulate every annotation in this process: a RobLM "
                                        "checkpoint, plans from a file, a prompted LLM or a planner class (the options "
                                        "of jobs/eval.py, without Ray's)")
    add_option_groups(p, job=False)
    add_summary_flag(p)
    _run_options(p, None)

    def run(args) -> int:
        o = parse(vars(args) | {"out": str(args.out)}, "roblm evaluate")
        return run_preset(o, args, lambda s: {
            "mean_over_task_types": {sp: v["mean_over_task_types"] for sp, v in s["by_split"].items()},
            "rows": s["rows"], "errors": s["errors"], "seconds": s["provenance"]["timings"]})
    p.set_defaults(func=run)
