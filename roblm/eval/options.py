"""The options of an evaluation, one dataclass per concern (what is evaluated, decoding, the LLM, THOR, Ray, the
job), nested in `Options`; one parser (`build_parser`) for `roblm evaluate` and `jobs/eval.py`, and a sweep file's
configurations read through the same dataclasses (`Options.from_dict`)."""
from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass, field

from roblm import storage
from roblm.dataset.graph2nl import CONTEXT_MODES
from roblm.dataset.samples import INSTRUCTIONS
from roblm.eval.config import (DIALECTS, FD_SEARCH, LOOPS, MAX_PLAN_STEPS, SELECTS, SIMULATORS, EvalConfig,
                               absolute, llm_checkpoint, planner_help, resolve_context)
from roblm.options import OptionError, add_options, from_dict, opt, option_fields, pick
from roblm.planners.llm.options import LLMOptions
from roblm.planners.lm.options import ENSEMBLE_HELP, GenerationConfig
from roblm.sim.goals import GOAL_RULES
from roblm.sim.grounding import DEFAULT_CANDIDATE_CAP
from roblm.sim.reach import REACH_MODES
from roblm.sim.thor import ThorOptions


@dataclass
class ConfigOptions:
    """What is evaluated, on what, and how it is scored (with GenerationConfig, LLMOptions and ThorOptions: a
    configuration)."""

    data: str = opt(os.environ.get("ROBLM_DATA", "results/demo/data"), "output folder of `roblm prepare`")
    alfred: str = opt(os.environ.get("ROBLM_ALFRED", "../shared/alfred"), "ALFRED json folder or archive")
    layouts: str = opt(os.environ.get("ROBLM_LAYOUTS", ""), "layouts folder (default: <alfred>/layouts)")
    object_types: str = opt("", "ai2thor_object_types.csv (default: beside the layouts)")
    splits: tuple = opt(("valid_seen", "valid_unseen"), "comma-separated splits")
    planner: str = opt("roblm", planner_help())
    plans: str = opt("", "--planner file: the plans file (JSONL, Parquet or CSV: split, trial_id, annotation, plan, "
                     "optionally sample)")
    planner_args: str = opt("", "a JSON object of settings for a planner class (its cfg.planner_args)")
    planner_timeout: float = opt(-1.0, "seconds a planner may take for one batch before its samples become error "
                                 "rows (0: no limit; -1, the default: 600 for planners from outside; roblm's own are "
                                 "bounded per sample by their own limits: fd by --fd-time-limit, llm by "
                                 "--request-timeout per attempt, roblm by --max-new-tokens, file and expert look "
                                 "plans up)")
    checkpoint: str = opt("", "--planner roblm: checkpoint folder from `roblm train`")
    ensemble: tuple = opt((), ENSEMBLE_HELP, metavar="CKPT[,CKPT...]")
    context: str | None = opt(None, "context mode (default: the checkpoint's training setting; none for other "
                              "planners)", choices=CONTEXT_MODES)
    symbols: bool = opt(None, "context as 3-letter relation symbols (default: the checkpoint's training setting)")
    instructions: str | None = opt(None, "goal, steps (the goal and ALFRED's step descriptions) or first (the goal and "
                                   "the first step's description); default: the "
                                   "checkpoint's training setting", choices=INSTRUCTIONS)
    force_context: bool = opt(False, "allow --context/--symbols/--instructions other than the checkpoint's training")
    select: str = opt("first", "first: a row per generated plan; feasible: per sample the first candidate the "
                      "simulator can execute step by step (never checking the goal), else the one with most "
                      "executable steps", choices=SELECTS)
    candidates: int = opt(0, "with --select feasible: N candidates per sample (sets --num-samples; 0: --num-samples)")
    greedy_first: bool = opt(False, "with --select feasible: the greedy plan is the first candidate and is executed "
                             "first; the other N-1 are decoded only for samples where one of its steps fails")
    replan: int = opt(0, "when a simulated step fails, keep the steps carried out and decode the rest again (greedy, "
                      "constrained, the failed step banned at its position), at most R times a sample", metavar="R")
    candidate_cap: int = opt(DEFAULT_CANDIDATE_CAP, "most grounding candidates tried per step")
    fd_time_limit: float = opt(30.0, "Fast Downward: seconds per problem (translate + search)",
                               aliases=("--time-limit",))
    fd_search: str = opt(FD_SEARCH, "Fast Downward: the search configuration", aliases=("--search",))
    fd_domain: str = opt("", "Fast Downward: ALFRED's PDDL domain (default: <alfred>/pddl or beside it)",
                         aliases=("--domain",))
    fd_validate: bool = opt(False, "Fast Downward: check each plan with unified-planning's validator",
                            aliases=("--validate",))
    validate_per_type: int = opt(0, "Fast Downward: validate only the first N problems of each task type (0: all)")
    use_ids: bool = opt(False, "expert: ground with ALFRED's own instance ids")
    per_trajectory: bool = opt(False, "one sample per trajectory (its plan and first goal), not per annotation")
    simulate: bool = opt(True, "execute the plans in the simulator (--no-simulate: score the plans only)")
    simulator: str = opt("symbolic", "simulator backend: symbolic (embedded) or thor (AI2-THOR, needs ai2thor; "
                         "--thor-* options)", choices=SIMULATORS)
    reach: str = opt("visible", "what the simulated agent can act on: visible (in the camera's view within 1.5 m, as "
                     "in AI2-THOR) or location (ALFRED's PDDL: what it went to and what lies there)", choices=REACH_MODES)
    goal_rules: str = opt("alfred", "which objects a goal's type names: alfred (the leaderboard's judge: the type is "
                          "a substring of the objectId, a Pencil counts for Pen) or exact (the type itself); rows keep "
                          "the other rules' verdict in success_other_rules", choices=GOAL_RULES)
    shard_size: int = opt(64, "samples per shard (one unit of work: a Ray task, a finished file)")
    max_samples: int = opt(0, "only the first N samples of each split (0: all)")
    max_plan_steps: int = opt(MAX_PLAN_STEPS, "a plan of more steps is its sample's error row (PlanTooLong), never "
                              "scored or simulated (ALFRED's longest expert plans have under 100)")


@dataclass
class LoopOptions:
    """Step-by-step evaluation: an agent acts in roblm's text environment (roblm.env), one action per turn."""

    loop: str = opt("plan", "plan: the planner writes the whole plan, then the simulator runs it; step: an agent "
                    "(--planner expert, random, llm, or package.module:Class) acts one step at a time, seeing what "
                    "each action did (docs/agents.md)", choices=LOOPS)
    dialect: str = opt("roblm", "--loop step: roblm (actions in the plan grammar, GotoLocation(fridge)) or alfworld "
                       "(ALFWorld's text game: go to fridge 1, take apple 1 from countertop 1; acts at PDDL "
                       "locations: sets --reach location)", choices=DIALECTS)
    max_steps: int = opt(50, "--loop step: actions per episode before it is cut off (stop_reason max_steps)")
    agent_template: str = opt("plain", "--loop step --planner llm: plain (the observations and the model's actions "
                              "as a chat) or react (the model may write `think: ...` lines, kept in the trace, not "
                              "carried out), or a text file holding your own instructions (the system message)")
    agent_turns: int = opt(0, "--loop step --planner llm: the prompt holds the first observation and the last N "
                           "turns (a model's context is finite); 0: every turn")
    alfworld_data: str = opt("", "--loop step --dialect alfworld: a folder holding ALFWorld's json_2.1.1/ (what "
                             "alfworld-download installs, $ALFWORLD_DATA): its game files are the episodes, one row "
                             "per game, the games ALFWorld's AlfredTWEnv collects; --splits are folders of json_2.1.1/ "
                             "(valid_seen: ALFWorld's eval_in_distribution, valid_unseen: eval_out_of_distribution); "
                             "--data and --alfred are not read")
    alfworld_logic: str = opt("file", "--alfworld-data: each game in its file's own logic (file: what ALFWorld's "
                              "AlfredTWEnv plays) or in ALFWorld 0.4.2's (0.4.2: `move X to Y`, `help`)",
                              choices=("file", "0.4.2"))


@dataclass
class RayOptions:
    """What a job asks Ray for: actors, their resources, and how many shards are in flight."""

    planner_actors: int = opt(1, "planner actors: roblm generation actors (each loads the model once), fd solver "
                              "actors (the expert plans inside the simulator actors)")
    simulator_actors: int = opt(1, "simulator actors (each caches trajectories and scenes)")
    generation_threads: int = opt(1, "roblm on CPUs: torch threads of each generation actor (it asks Ray for one CPU "
                                  "whatever this is)")
    max_in_flight: int = opt(0, "shards submitted at once (0: 4 per actor of the largest pool); more keeps both "
                             "pools busy when a shard goes back and forth between them (--greedy-first, --replan)")
    actor_start_timeout: float = opt(600.0, "seconds for every actor to be placed and ready; then the job stops "
                                     "naming the resources it asked for and the cluster's")
    gpus_per_actor: float = opt(0.0, "GPUs each planner actor (roblm, llm --llm-backend hf, a planner class; not fd) "
                                "asks Ray for, whatever the cluster holds at start (an autoscaler adds GPU nodes for "
                                "it); 0: on CPUs")
    thor_gpus: float = opt(0.0, "thor: GPUs per simulator actor")
    thor_memory_gb: float = opt(4.0, "thor: memory per simulator actor (GiB, a Ray resource)")
    keep_actors: float = opt(0.0, "leave this job's actors alive (detached, named by what they loaded) for this many "
                             "minutes without a call: a later job with the same planner settings, checkpoint and data "
                             "content reuses them instead of loading again (needs a running cluster: ray job submit, "
                             "or RAY_ADDRESS); a reused actor keeps the latest job's figure; 0: they end with the job")
    ray_num_cpus: int = opt(0, "CPUs of the Ray instance this job starts when RAY_ADDRESS is unset (0: all cores)")
    local: bool = opt(False, "no Ray: the same per-shard work in this process")
    cpus_per_planner_actor: float = 1.0
    thor_cpus: float = 1.0               # per simulator actor with --simulator thor
    retries: int = 3                     # restarts of a lost actor, retries of a lost shard task

    def __post_init__(self):
        for name in ("gpus_per_actor", "thor_gpus", "thor_memory_gb", "max_in_flight", "keep_actors", "ray_num_cpus"):
            if getattr(self, name) < 0:
                raise OptionError(f"--{name.replace('_', '-')} {getattr(self, name)}: not negative")
        for name in ("planner_actors", "simulator_actors", "generation_threads"):
            if getattr(self, name) < 1:
                raise OptionError(f"--{name.replace('_', '-')} {getattr(self, name)}: at least 1")
        if self.keep_actors and (self.local or not os.environ.get("RAY_ADDRESS")):
            raise OptionError("--keep-actors: a job on a Ray of its own (or --local) ends it, and its actors with it; "
                              "submit to a running cluster (ray job submit, or set RAY_ADDRESS)")


@dataclass
class JobOptions:
    """Where a job writes, whether it resumes, and when it fails."""

    out: str = opt(os.environ.get("ROBLM_RESULTS", "results"), "results folder, local or s3:// / gs://; the run goes "
                   "to <out>/<run-id>/ (absolute under `ray job submit`)")
    run_id: str = opt("", "run name (default: <planner>-<config hash>)")
    resume: bool = opt(False, "finish an interrupted run: finished shards are kept, only missing ones run")
    retry_errors: bool = opt(False, "with --resume: also run again every sample of the finished shards that is an "
                             "error row (a server that was down, a planner time-out); the other rows are kept")
    git_commit: str = opt("", "commit to record (default: ROBLM_GIT_COMMIT or git rev-parse HEAD)")
    max_error_rate: float = opt(0.01, "exit 1 when more than this share of a run's rows are errors (after writing "
                                "them)")
    sweep: str = opt("", "a YAML file of configurations run as one job, sharing actors: base: (options as here, "
                     "without the dashes), runs: (a list of option sets merged over base), grid: (option -> list of "
                     "values: their product); each writes the run folder it writes alone, and <out>/sweep-<name>/ "
                     "indexes them (docs/sweeps.md)")

    def __post_init__(self):
        if self.run_id:
            try:
                storage.check_name(self.run_id, "--run-id")
            except ValueError as e:
                raise OptionError(str(e)) from None
        if not 0 <= self.max_error_rate <= 1:
            raise OptionError(f"--max-error-rate {self.max_error_rate}: a share between 0 and 1")
        if self.retry_errors and not self.resume:
            raise OptionError("--retry-errors: with --resume (it runs a finished run's error rows again)")
        job = submitted_job_dir()
        if job and not storage.is_uri(self.out) and not os.path.isabs(self.out):
            raise OptionError(f"--out {self.out}: a relative path under `ray job submit` lands in the job's temporary "
                              f"working directory ({job}), which is deleted with the job; give an absolute path on "
                              f"storage the cluster keeps, or s3://bucket/prefix (gs://...)")


# the groups of one configuration, and of a job (a sweep's configurations may set only the first)
CONFIG_GROUPS = (("config", ConfigOptions, ""), ("loop", LoopOptions, ""), ("decoding", GenerationConfig, ""),
                 ("llm", LLMOptions, ""), ("thor", ThorOptions, "thor_"))
JOB_GROUPS = (("ray", RayOptions, ""), ("job", JobOptions, ""))


@dataclass
class Options:
    """One evaluation's options, by concern; `config` is the EvalConfig they make, validated before any work."""

    config: ConfigOptions = field(default_factory=ConfigOptions)
    loop: LoopOptions = field(default_factory=LoopOptions)
    decoding: GenerationConfig = field(default_factory=GenerationConfig)
    llm: dict = field(default_factory=dict)     # LLMOptions' fields: built (and checked) for --planner llm only
    thor: dict = field(default_factory=dict)    # ThorOptions' fields: built for --simulator thor only
    ray: RayOptions = field(default_factory=RayOptions)
    job: JobOptions = field(default_factory=JobOptions)

    def __post_init__(self):
        self.eval_config = eval_config(self)

    @classmethod
    def from_dict(cls, values: dict, source: str) -> "Options":
        """Options from a flat mapping of option names (a parsed command line, a sweep file's configuration): each
        value to its group, coerced to its field's type; an unknown name is an error naming it."""
        flat = {k.replace("-", "_"): v for k, v in values.items()}
        known = {prefix + f.name for _, c, prefix in CONFIG_GROUPS + JOB_GROUPS for f in option_fields(c)}
        unknown = sorted(set(flat) - known)
        if unknown:
            raise OptionError(f"{source}: unknown option(s) {', '.join(unknown)}")
        groups = {}
        for name, cls_, prefix in CONFIG_GROUPS + JOB_GROUPS:
            mine = {k[len(prefix):]: v for k, v in flat.items() if k.startswith(prefix) and k[len(prefix):] in
                    {f.name for f in option_fields(cls_)}}
            if name in ("llm", "thor"):   # built inside EvalConfig, where the planner and simulator are known
                groups[name] = {k: _typed(cls_, k, v, source) for k, v in mine.items()}
            else:
                groups[name] = from_dict(cls_, mine, source)
        return cls(**groups)


def _typed(cls_, name: str, value, source: str):
    from roblm.options import coerce
    return coerce(cls_, name, value, source)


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


def planner_args(text: str) -> dict:
    """--planner-args: a JSON object."""
    if not text:
        return {}
    try:
        d = json.loads(text)
    except ValueError as e:
        raise OptionError(f"--planner-args {text!r}: not JSON ({e})") from e
    if not isinstance(d, dict):
        raise OptionError(f"--planner-args {text!r}: a JSON object is expected")
    return d


def eval_config(o: Options) -> EvalConfig:
    """The configuration the options make: the checkpoint's training context unless given (a mismatch is an error
    unless forced), paths resolved, the planner's and simulator's settings as their dataclasses."""
    c, d, lp = o.config, o.decoding, o.loop
    llm = o.llm if c.planner == "llm" else {}
    checkpoint = absolute(c.checkpoint, "--checkpoint") if c.checkpoint and c.planner == "roblm" else c.checkpoint
    trained = checkpoint if c.planner == "roblm" else llm_checkpoint(c.planner, llm)
    if c.planner == "roblm" and not (checkpoint and storage.is_file(storage.join(checkpoint, "model.safetensors"))):
        raise OptionError("--planner roblm needs --checkpoint, a folder from roblm train with model.safetensors"
                          + (f" ({checkpoint} holds none)" if checkpoint else ""))
    if trained:
        context, symbols, instructions = resolve_context(trained, c.context or None, c.symbols, c.force_context,
                                                         c.instructions or None)
    else:
        context, symbols = c.context or "none", bool(c.symbols)
        instructions = c.instructions or "goal"
    # the scenes' folders where they are read (simulation, fd, ids, per trajectory), else where they exist
    scenes = c.simulate or c.planner == "fd" or c.use_ids or c.per_trajectory or not c.data
    alfred = c.alfred if c.alfred and (scenes or os.path.exists(c.alfred)) else None
    layouts = c.layouts or (os.path.join(alfred, "layouts") if alfred else "")
    return EvalConfig(
        data=c.data or None, alfred=alfred, layouts=layouts if scenes or os.path.exists(layouts) else None,
        object_types=c.object_types, planner=c.planner, planner_args=planner_args(c.planner_args),
        planner_timeout=None if c.planner_timeout == -1 else c.planner_timeout, plans=c.plans or None,
        llm=llm, checkpoint=checkpoint or None, ensemble=tuple(c.ensemble), splits=tuple(c.splits),
        context=context, symbols=symbols, instructions=instructions, decoding=d.decoding,
        num_samples=c.candidates or d.num_samples, top_k=d.top_k, top_p=d.top_p, num_beams=d.num_beams,
        batch_size=d.batch_size, max_new_tokens=d.max_new_tokens, constrained=d.constrained, decoder=d.decoder,
        select=c.select, greedy_first=c.greedy_first, candidate_cap=c.candidate_cap, replan=c.replan,
        fd_time_limit=c.fd_time_limit, fd_search=c.fd_search, fd_domain=c.fd_domain or None,
        validate=c.fd_validate, validate_per_type=c.validate_per_type or None, use_ids=c.use_ids,
        per_trajectory=c.per_trajectory, simulate=c.simulate, seed=d.seed, simulator=c.simulator, reach=c.reach,
        goal_rules=c.goal_rules, thor=o.thor if c.simulator == "thor" else {}, shard_size=c.shard_size,
        max_samples=c.max_samples or None, max_plan_steps=c.max_plan_steps, loop=lp.loop, dialect=lp.dialect, max_steps=lp.max_steps,
        agent_template=lp.agent_template, agent_turns=lp.agent_turns, alfworld_data=lp.alfworld_data or None,
        alfworld_logic=lp.alfworld_logic)


def add_option_groups(ap, job: bool = True) -> None:
    """Every group's fields as options of `ap`, with one name, type, default and set of choices everywhere; `job`:
    with the Ray and job groups (jobs/eval.py), else without (roblm evaluate, which runs in its own process)."""
    titles = {"config": None, "loop": "step by step (--loop step)", "decoding": "decoding", "llm": "--planner llm", "thor": "--simulator thor",
              "ray": "Ray", "job": "the job"}
    for name, cls_, prefix in CONFIG_GROUPS + (JOB_GROUPS if job else ()):
        add_options(ap if titles[name] is None else ap.add_argument_group(titles[name]), cls_, prefix=prefix)
    ap.add_argument("--no-progress", action="store_true", help="no progress bar (or log lines)")


def parse(values: dict, source: str) -> Options:
    """Options from a parsed command line (argparse's namespace as a mapping), each group's fields picked."""
    groups = {}
    for name, cls_, prefix in CONFIG_GROUPS + JOB_GROUPS:
        got = pick(cls_, values, prefix=prefix)
        groups[name] = got if name in ("llm", "thor") else cls_(**got)
    return Options(**groups)


def flat_values(o: Options) -> dict:
    """Options as the flat mapping of option names a sweep's configurations are merged over."""
    out = {}
    for name, cls_, prefix in CONFIG_GROUPS + JOB_GROUPS:
        group = getattr(o, name)
        got = group if isinstance(group, dict) else asdict(group)
        out |= {prefix + f.name: got[f.name] for f in option_fields(cls_) if f.name in got}
    return out
