"""Distributed evaluation: `ray job submit --working-dir . -- python jobs/eval.py ...` (or plain `python jobs/eval.py`)."""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import dataclass, field, fields
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the working dir Ray ships holds roblm/

from roblm import storage  # noqa: E402
from roblm.dataset.graph2nl import CONTEXT_MODES  # noqa: E402
from roblm.eval.config import (DECODERS, EvalConfig, OptionError, absolute, llm_checkpoint, planner_args,  # noqa: E402
                               planner_help, planner_timeout, resolve_context)
from roblm.planners.lm.options import ENSEMBLE_HELP  # noqa: E402
from roblm.options import add_dataclass_args, opt  # noqa: E402
from roblm.planners.llm.options import LLMOptions, llm_fields  # noqa: E402


@dataclass
class EvalOptions:
    data: str = opt(os.environ.get("ROBLM_DATA", "results/demo/data"), "output folder of `roblm prepare`")
    alfred: str = opt(os.environ.get("ROBLM_ALFRED", "../shared/alfred"), "ALFRED json folder or archive")
    layouts: str = opt(os.environ.get("ROBLM_LAYOUTS", ""), "layouts folder (default: <alfred>/layouts)")
    splits: str = opt("valid_seen,valid_unseen", "comma-separated splits")
    planner: str = opt("roblm", planner_help())
    plans: str = opt("", "--planner file: the plans file (JSONL, Parquet or CSV: split, trial_id, annotation, plan, "
                     "optionally sample)")
    planner_args: str = opt("", "a JSON object of settings for a planner class (its cfg.planner_args)")
    planner_timeout: float = opt(-1.0, "seconds a planner may take for one batch before its samples become error "
                                 "rows (0: no limit; default: 600 for planners from outside, no limit for roblm's own)")
    checkpoint: str = opt("", "RobLM checkpoint folder")
    ensemble: str = opt("", ENSEMBLE_HELP)
    context: str = opt("", "context mode: none, scene_knowledge, scene_graph, full, scene_graph_in (default: the "
                       "checkpoint's training setting; none for fd and expert)", choices=("", *CONTEXT_MODES))
    symbols: bool = opt(None, "context as 3-letter relation symbols (default: the checkpoint's training setting)")
    instructions: str = opt("", "goal, or steps (the goal and ALFRED's step descriptions); default: the "
                            "checkpoint's training setting", choices=("", "goal", "steps"))
    force_context: bool = opt(False, "allow --context/--symbols/--instructions other than the checkpoint was trained with")
    decoding: str = opt("greedy", "greedy, sample or beam", choices=("greedy", "sample", "beam"))
    num_samples: int = opt(1, "sample: plans per goal")
    top_k: int = opt(10, "sample: top-k (the paper: 10)")
    top_p: float = opt(0.9, "sample: nucleus p (the paper: 0.9); the llm planner sends it as top_p")
    num_beams: int = opt(4, "beam: beams")
    batch_size: int = opt(64, "roblm: prompts per generation batch")
    constrained: bool = opt(False, "grammar- and scene-constrained decoding")
    max_new_tokens: int = opt(256, "longest plan, in tokens (roblm; the llm planner sends it as max_tokens)")
    decoder: str = opt("roblm", "greedy and sample: roblm's loop (one model call per choice: the tokens the plan "
                       "grammar forces go with the chosen one; finished rows leave the batch) or transformers' "
                       "generate, one call per token (beam search always)", choices=DECODERS)
    select: str = opt("first", "first: a row per generated plan; feasible: per sample the first candidate the "
                      "simulator can execute (never checking the goal)", choices=("first", "feasible"))
    candidates: int = opt(0, "with --select feasible: N candidates per sample (sets --num-samples)")
    greedy_first: bool = opt(False, "with --select feasible: the greedy plan is the first candidate and is executed "
                             "first; the other N-1 are decoded only for samples where one of its steps fails")
    replan: int = opt(0, "roblm: when a simulated step fails, keep the steps carried out and decode the rest again "
                      "(greedy, constrained, the failed step banned at its position), at most R times a sample")
    candidate_cap: int = opt(32, "most grounding candidates tried per step")
    fd_time_limit: float = opt(30.0, "Fast Downward: seconds per problem")
    fd_validate: bool = opt(False, "Fast Downward: check each plan with unified-planning's validator")
    use_ids: bool = opt(False, "expert: ground with ALFRED's own instance ids")
    per_trajectory: bool = opt(False, "one sample per trajectory (its plan and first goal), not per annotation")
    simulator: str = opt("symbolic", "simulator backend: symbolic (embedded) or thor (AI2-THOR, needs ai2thor)",
                         choices=("symbolic", "thor"))
    reach: str = opt("visible", "what the simulated agent can act on: visible (in the camera's view within 1.5 m, "
                     "as in AI2-THOR) or location (ALFRED's PDDL: what it went to and what lies there)",
                     choices=("visible", "location"))
    goal_rules: str = opt("alfred", "which objects a goal's type names: alfred (the leaderboard's judge: the type is "
                          "a substring of the objectId, a Pencil counts for Pen) or exact (the type itself)",
                          choices=("alfred", "exact"))
    thor_platform: str = opt("auto", "thor: auto (CloudRendering with a GPU, else Linux64 on $DISPLAY), "
                             "CloudRendering or Linux64")
    thor_x_display: str = opt("", "thor: X display for Linux64, e.g. :0")
    thor_navigation: str = opt("teleport", "thor: teleport (one TeleportFull per GotoLocation) or steps "
                               "(the A* MoveAhead/Rotate/Look actions)")
    thor_api: str = opt("5", "thor: action API, 5 (ai2thor 5.x) or 2.1 (ALFRED's THOR build)")
    thor_local_executable: str = opt("", "thor: path of a local Unity build (offline machines)")
    thor_controller: str = opt("ai2thor", "thor: ai2thor (real Controller) or standin (THOR's formats over the "
                               "symbolic scene, for dry runs)")
    thor_gpus: float = opt(0.0, "thor: GPUs per simulator actor")
    thor_memory_gb: float = opt(4.0, "thor: memory per simulator actor (GiB, a Ray resource)")
    shard_size: int = opt(64, "annotations per shard (one Ray task each)")
    planner_actors: int = opt(1, "planner actors: roblm generation actors (each loads the model once), fd solver "
                              "actors (the expert plans inside the simulator actors)")
    generation_threads: int = opt(1, "roblm on CPUs: torch threads of each generation actor (it asks Ray for one CPU "
                                  "whatever this is)")
    simulator_actors: int = opt(1, "simulator actors (each caches trajectories and scenes)")
    max_in_flight: int = opt(0, "shards submitted at once (0: 2 per actor of the larger pool, 4 in a sweep); more "
                             "keeps both pools busy when a shard goes back and forth between them (--greedy-first, "
                             "--replan)")
    actor_start_timeout: float = opt(600.0, "seconds for every actor to be placed and ready; then the job stops "
                                     "naming the resources it asked for and the cluster's")
    gpus_per_actor: float = opt(0.0, "GPUs each planner actor (roblm, llm --llm-backend hf, a planner class; not fd) "
                                "asks Ray for, whatever the cluster holds at start (an autoscaler adds GPU nodes for "
                                "it); 0: on CPUs")
    keep_actors: float = opt(0.0, "leave this job's actors alive (detached, named by what they loaded) for this many "
                             "minutes without a call: a later job with the same planner settings, checkpoint and data "
                             "content reuses them instead of loading again (needs a running cluster: ray job submit, "
                             "or RAY_ADDRESS); 0: they end with the job")
    max_samples: int = opt(0, "only the first N annotations of each split (0: all)")
    seed: int = opt(0, "seed for sampling")
    out: str = opt(os.environ.get("ROBLM_RESULTS", "results"), "results folder, local or s3:// / gs://; the run goes to "
                   "<out>/<run-id>/ (absolute under `ray job submit`)")
    run_id: str = opt("", "run name (default: <planner>-<config hash>)")
    resume: bool = opt(False, "finish an interrupted run: finished shards are kept, only missing ones run")
    retry_errors: bool = opt(False, "with --resume: also run again every sample of the finished shards that is an "
                             "error row (a server that was down, a planner time-out); the other rows are kept")
    local: bool = opt(False, "no Ray: the same per-shard work in this process")
    ray_num_cpus: int = opt(0, "CPUs of the Ray instance this job starts when RAY_ADDRESS is unset (0: all cores)")
    git_commit: str = opt("", "commit to record (default: ROBLM_GIT_COMMIT or git rev-parse HEAD)")
    max_error_rate: float = opt(0.01, "exit non-zero when more than this share of rows are errors (after writing them)")
    sweep: str = opt("", "a YAML file of configurations run as one job, sharing actors: base: (options as here, "
                     "without the dashes), runs: (a list of option sets merged over base), grid: (option -> list of "
                     "values: their product); each writes the run folder it writes alone, and <out>/sweep-<name>/ "
                     "indexes them (docs/sweeps.md)")
    llm: dict = field(default_factory=dict, metadata={"help": None})   # the LLM options group (LLMOptions)

    def __post_init__(self):
        """Checks that need no Ray and no model: a bad option stops the job before any work starts. The
        configuration's own checks (choices, ranges, paths made absolute) run in EvalConfig."""
        trained = self.checkpoint if self.planner == "roblm" else llm_checkpoint(self.planner, self.llm)
        if self.planner == "roblm" and self.checkpoint:
            self.checkpoint = absolute(self.checkpoint, "--checkpoint")
        if trained:
            self.context, self.symbols, self.instructions = resolve_context(
                trained, self.context or None, self.symbols, self.force_context, self.instructions or None)
        elif self.planner == "llm":
            self.context, self.symbols, self.instructions = (self.context or "none", bool(self.symbols),
                                                             self.instructions or "goal")
        else:
            self.context, self.symbols, self.instructions = self.context or "none", bool(self.symbols), "goal"
        job = submitted_job_dir()
        if job and not storage.is_uri(self.out) and not os.path.isabs(self.out):
            raise OptionError(f"--out {self.out}: a relative path under `ray job submit` lands in the job's temporary "
                              f"working directory ({job}), which is deleted with the job; give an absolute path on "
                              f"storage the cluster keeps, or s3://bucket/prefix (gs://...)")
        if not 0 <= self.max_error_rate <= 1:
            raise OptionError(f"--max-error-rate {self.max_error_rate}: a share between 0 and 1")
        for name in ("gpus_per_actor", "thor_gpus", "thor_memory_gb"):
            if getattr(self, name) < 0:
                raise OptionError(f"--{name.replace('_', '-')} {getattr(self, name)}: not negative")
        if self.max_in_flight < 0:
            raise OptionError(f"--max-in-flight {self.max_in_flight}: 0 (default) or more")
        for name in ("planner_actors", "simulator_actors", "generation_threads"):
            if getattr(self, name) < 1:
                raise OptionError(f"--{name.replace('_', '-')} {getattr(self, name)}: at least 1")
        if self.keep_actors < 0:
            raise OptionError(f"--keep-actors {self.keep_actors}: minutes, 0 or more")
        if self.keep_actors and (self.local or not os.environ.get("RAY_ADDRESS")):
            raise OptionError("--keep-actors: a job on a Ray of its own (or --local) ends it, and its actors with it; "
                              "submit to a running cluster (ray job submit, or set RAY_ADDRESS)")
        if self.retry_errors and not self.resume:
            raise OptionError("--retry-errors: with --resume (it runs a finished run's error rows again)")
        self.config = EvalConfig(
            data=self.data, alfred=self.alfred, layouts=self.layouts or os.path.join(self.alfred, "layouts"),
            planner=self.planner, planner_args=planner_args(self.planner_args),
            planner_timeout=planner_timeout(self.planner_timeout), plans=self.plans or None,
            llm=self.llm if self.planner == "llm" else {}, checkpoint=self.checkpoint or None,
            ensemble=tuple(c for c in self.ensemble.split(",") if c), splits=tuple(self.splits.split(",")),
            context=self.context, symbols=self.symbols, instructions=self.instructions, decoding=self.decoding,
            num_samples=self.candidates or self.num_samples, top_k=self.top_k, top_p=self.top_p,
            num_beams=self.num_beams, batch_size=self.batch_size, select=self.select,
            greedy_first=self.greedy_first, replan=self.replan,
            constrained=self.constrained, max_new_tokens=self.max_new_tokens, decoder=self.decoder, candidate_cap=self.candidate_cap, fd_time_limit=self.fd_time_limit,
            validate=self.fd_validate, use_ids=self.use_ids, per_trajectory=self.per_trajectory, seed=self.seed,
            shard_size=self.shard_size, max_samples=self.max_samples or None, simulator=self.simulator,
            reach=self.reach, goal_rules=self.goal_rules, thor=thor_options(self) if self.simulator == "thor" else {})


def submitted_job_dir() -> str | None:
    """The working directory Ray unpacked this job into, when it runs as `ray job submit --working-dir ...`."""
    cfg = os.environ.get("RAY_JOB_CONFIG_JSON_ENV_VAR")   # set by Ray's job manager for the entrypoint
    if not cfg:
        return None
    try:
        working_dir = json.loads(cfg).get("runtime_env", {}).get("working_dir")
    except (ValueError, AttributeError):
        working_dir = None
    return os.getcwd() if working_dir else None


def build_parser() -> argparse.ArgumentParser:
    """The command line of EvalOptions (names, types, choices; the checks that read files run in EvalOptions)."""
    ap = argparse.ArgumentParser(description=__doc__)
    add_dataclass_args(ap, EvalOptions, skip=("llm",))
    add_dataclass_args(ap.add_argument_group("--planner llm"), LLMOptions)
    ap.add_argument("--no-progress", action="store_true", help="no progress bar (or log lines)")
    ap.add_argument("-q", "--quiet", action="store_const", const=-1, dest="verbosity", default=0, help="warnings only")
    ap.add_argument("-v", "--verbose", action="store_const", const=1, dest="verbosity", help="debug messages")
    ap.add_argument("--debug", action="store_true", help="show the traceback of a user's error too")
    return ap


MANNERS = ("no_progress", "verbosity", "debug")


@dataclass
class SweepRequest:
    sweep: str


def parse(argv=None) -> tuple[EvalOptions | SweepRequest, dict]:
    """The options, and how the job speaks (progress, verbosity, debug); a bad option: one line, exit 2, before
    Ray starts."""
    ap = build_parser()
    args = vars(ap.parse_args(argv))
    llm = {f.name: args.pop(f.name) for f in llm_fields()}
    manners = {k: args.pop(k) for k in MANNERS}
    if args["sweep"]:   # the command line is the sweep's base: each configuration is checked whole (sweep_entries)
        return SweepRequest(args["sweep"]), manners
    try:
        return EvalOptions(**args, llm=llm if args["planner"] == "llm" else {}), manners
    except OptionError as e:
        print(f"jobs/eval.py: {e}", file=sys.stderr)
        sys.exit(2)


def thor_options(o: EvalOptions) -> dict:
    """The ThorOptions fields the command line sets (the rest keep their defaults)."""
    t = {"platform": o.thor_platform, "navigation": o.thor_navigation, "api": o.thor_api,
         "controller": o.thor_controller}
    if o.thor_x_display:
        t["x_display"] = o.thor_x_display
    if o.thor_local_executable:
        t["local_executable_path"] = o.thor_local_executable
    return t


def main(argv=None) -> int:
    from roblm.errors import run_command
    from roblm.progress import setup_logging
    o, manners = parse(argv)
    setup_logging(manners["verbosity"])
    progress = not manners["no_progress"]
    if o.sweep:
        return run_command("jobs/eval.py", lambda: run_sweep(o, argv, progress), manners["debug"])
    return run_command("jobs/eval.py", lambda: run(o, progress), manners["debug"])


# Options of the job, not of a configuration: a sweep takes them from the command line and its base only
JOB_OPTIONS = ("planner_actors", "simulator_actors", "generation_threads", "max_in_flight", "actor_start_timeout",
               "gpus_per_actor", "thor_gpus", "thor_memory_gb", "local", "ray_num_cpus", "out", "resume",
               "retry_errors", "git_commit", "max_error_rate", "sweep", "keep_actors")


def _coerce(name: str, value, source: str):
    """A YAML value as the option's type (lists of splits or checkpoints joined with commas)."""
    from roblm.errors import UserError
    f = next((f for f in fields(EvalOptions) if f.name == name), None)
    typ = str(f.type) if f is not None else ""
    if typ == "str":
        return ",".join(map(str, value)) if isinstance(value, list) else str(value)
    if typ == "bool" and not isinstance(value, bool):
        raise UserError(f"--sweep {source}: {name}: true or false, not {value!r}")
    if typ in ("int", "float"):
        try:
            return int(value) if typ == "int" else float(value)
        except (TypeError, ValueError):
            raise UserError(f"--sweep {source}: {name}: a number, not {value!r}") from None
    return value


def sweep_entries(o: SweepRequest, argv) -> tuple[str, list[EvalOptions], list]:
    """The sweep file's configurations as options, each validated before any work (a bad one: a UserError naming
    it), and as SweepEntry."""
    import yaml

    from roblm.errors import UserError
    from roblm.eval.sweep import SweepEntry, check_entries, expand
    try:
        doc = yaml.safe_load(Path(o.sweep).read_text())
    except (OSError, yaml.YAMLError) as e:
        raise UserError(f"--sweep {o.sweep}: cannot be read ({type(e).__name__}: {str(e)[:200]})") from None
    name, base, sets = expand(doc, o.sweep)
    defaults = vars(build_parser().parse_args(argv))
    names = set(defaults)
    out, entries = [], []
    for i, raw in enumerate(sets):
        merged = {k.replace("-", "_"): v for k, v in base.items()} | {k.replace("-", "_"): v for k, v in raw.items()}
        what = ", ".join(f"{k}={v}" for k, v in raw.items()) or "base"
        bad = sorted(set(merged) - names)
        if bad:
            raise UserError(f"--sweep {o.sweep}: configuration {i} ({what}): unknown option(s) {', '.join(bad)}")
        job = sorted(k for k in raw if k.replace("-", "_") in JOB_OPTIONS)
        if job:
            raise UserError(f"--sweep {o.sweep}: configuration {i} ({what}): {', '.join(job)} is the job's, "
                            f"not a configuration's: set it on the command line or in base")
        args = defaults | {k: _coerce(k, v, o.sweep) for k, v in merged.items()} | {"sweep": ""}
        llm = {f.name: args.pop(f.name) for f in llm_fields()}
        for k in MANNERS:
            args.pop(k)
        try:
            eo = EvalOptions(**args, llm=llm if args["planner"] == "llm" else {})
        except OptionError as e:
            raise UserError(f"--sweep {o.sweep}: configuration {i} ({what}): {e}") from None
        out.append(eo)
        entries.append(SweepEntry(eo.config, eo.run_id or f"{eo.config.planner}-{eo.config.hash()}", dict(raw)))
    check_entries(entries, o.sweep)
    return name, out, entries


def _init_ray(o: EvalOptions) -> float:
    import ray
    address = os.environ.get("RAY_ADDRESS")
    t = time.perf_counter()
    ray.init(address=address, include_dashboard=False, log_to_driver=False,
             num_cpus=None if address or not o.ray_num_cpus else o.ray_num_cpus)
    return round(time.perf_counter() - t, 2)


def _ray_plan(o: EvalOptions):
    from roblm.eval.ray_runner import RayPlan
    return RayPlan(o.planner_actors, o.simulator_actors, o.gpus_per_actor, thor_gpus=o.thor_gpus,
                   thor_memory_gb=o.thor_memory_gb, actor_start_timeout=o.actor_start_timeout,
                   generation_threads=o.generation_threads, max_in_flight=o.max_in_flight or None,
                   keep_minutes=o.keep_actors)


def run_sweep(o: SweepRequest, argv, progress: bool) -> int:
    from roblm.eval.sweep import run_sweep_local, run_sweep_ray, write_index
    name, options, entries = sweep_entries(o, argv)
    job = options[0]   # the command line and base: what the job is
    t0 = time.perf_counter()
    try:
        if job.local:
            infos = run_sweep_local(entries, job.out, job.resume, progress, job.retry_errors)
        else:
            init_s = _init_ray(job)
            infos = run_sweep_ray(entries, job.out, job.resume, _ray_plan(job), name, progress,
                                  job.git_commit or None, job.retry_errors, {"ray_init_s": init_s})
    except RuntimeError as e:
        sys.exit(f"jobs/eval.py: {e}")
    seconds = time.perf_counter() - t0
    index = write_index(storage.join(job.out, f"sweep-{name}"), name, entries, infos, seconds)
    print(json.dumps({"sweep": name, "dir": str(storage.join(job.out, f"sweep-{name}")),
                      "configurations": len(entries), "seconds": round(seconds, 1),
                      "runs": [{k: r[k] for k in ("run_id", "rows", "errors")} for r in index["runs"]]}, indent=2))
    worst = max((r["errors"] / r["rows"] for r in index["runs"] if r["rows"]), default=0.0)
    return 1 if worst > job.max_error_rate else 0


def run(o: EvalOptions, progress: bool) -> int:
    from roblm.eval.ray_runner import run_ray
    from roblm.eval.run import run_local
    cfg = o.config
    t0 = time.perf_counter()
    try:
        if o.local:
            info = run_local(cfg, o.out, o.run_id or None, o.resume, progress=progress, retry=o.retry_errors)
        else:
            ray_init_s = _init_ray(o)
            info = run_ray(cfg, o.out, o.run_id or None, o.resume, _ray_plan(o), progress=progress,
                           commit=o.git_commit or None, timings={"ray_init_s": ray_init_s}, retry=o.retry_errors)
    except RuntimeError as e:   # ThorUnavailable, actors that cannot start: the cause, not a traceback (exit 1)
        sys.exit(f"jobs/eval.py: {e}")
    s = info.summary
    seconds = time.perf_counter() - t0
    brief = {"run_id": info.run_id, "run_dir": str(info.out), "rows": s["rows"], "errors": s["errors"],
             "seconds": round(seconds, 1), "rows_per_s": round(s["rows"] / seconds, 2) if seconds else None,
             "shards_run": len(info.shards), "retried_samples": info.retried, "timings": info.timings,
             **{split: {k: v[k] for k in ("action_acc", "argument_acc", "full_acc", "success", "goal_fraction")}
                for split, v in s["by_split"].items()}}
    print(json.dumps(brief, indent=2))
    if s["rows"] and s["errors"] / s["rows"] > o.max_error_rate:
        print(f"jobs/eval.py: {s['errors']} of {s['rows']} rows are errors (more than --max-error-rate "
              f"{o.max_error_rate}); see the error column of {info.out}/samples", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
