"""A job's options: the run's configuration (EvalConfig, itself the tree of what is evaluated, decoding, the LLM and
THOR), Ray's resources and the job's own, nested in `Options`; one parser (`add_option_groups`) for `roblm evaluate`
and `jobs/eval.py`, and a sweep file's configurations read through the same dataclasses (`Options.from_dict`)."""
from __future__ import annotations

import json
import os
from dataclasses import dataclass, field

from roblm import storage
from roblm.eval.config import ConfigOptions, EvalConfig, LoopOptions
from roblm.options import OptionError, add_options, add_progress_flag, coerce, from_dict, opt, option_fields
from roblm.planners.llm.options import LLMOptions
from roblm.planners.lm.options import GenerationConfig
from roblm.sim.thor import ThorOptions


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


# the groups of one configuration (EvalConfig's option fields, the LLM's and THOR's), and of a job; a sweep's
# configurations may set only the first
CONFIG_GROUPS = (("config", ConfigOptions, ""), ("loop", LoopOptions, ""), ("decoding", GenerationConfig, ""),
                 ("llm", LLMOptions, ""), ("thor", ThorOptions, "thor_"))
JOB_GROUPS = (("ray", RayOptions, ""), ("job", JobOptions, ""))
NESTED = ("llm", "thor")   # groups nested in the configuration, each built where its planner or simulator is used


@dataclass
class Options:
    """One job's options: the run's configuration (validated before any work), Ray's and the job's."""

    config: EvalConfig
    ray: RayOptions = field(default_factory=RayOptions)
    job: JobOptions = field(default_factory=JobOptions)

    @classmethod
    def from_dict(cls, values: dict, source: str) -> "Options":
        """Options from a flat mapping of option names (a parsed command line, a sweep file's configuration): each
        value to its group, coerced to its field's type; an unknown name is an error naming it. The LLM's and
        THOR's groups are kept for `--planner llm` and `--simulator thor` alone."""
        flat = {k.replace("-", "_"): v for k, v in values.items()}
        known = {prefix + f.name for _, c, prefix in CONFIG_GROUPS + JOB_GROUPS for f in option_fields(c)}
        unknown = sorted(set(flat) - known)
        if unknown:
            raise OptionError(f"{source}: unknown option(s) {', '.join(unknown)}")
        groups = {}
        for name, cls_, prefix in CONFIG_GROUPS + JOB_GROUPS:
            names = {f.name for f in option_fields(cls_)}
            groups[name] = {k[len(prefix):]: coerce(cls_, k[len(prefix):], v, source) for k, v in flat.items()
                            if k.startswith(prefix) and k[len(prefix):] in names}
        config = groups["config"] | groups["loop"] | groups["decoding"]
        used = {"llm": config.get("planner", "roblm") == "llm", "thor": config.get("simulator") == "thor"}
        nested = {g: groups[g] if used[g] else {} for g in NESTED}
        # the job's and Ray's options first: their checks are quick, the configuration's read files and import planners
        ray, job = from_dict(RayOptions, groups["ray"], source), from_dict(JobOptions, groups["job"], source)
        return cls(EvalConfig(**config, **nested), ray, job)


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


def add_option_groups(ap, job: bool = True) -> None:
    """Every group's fields as options of `ap`, with one name, type, default and set of choices everywhere; `job`:
    with the Ray and job groups (jobs/eval.py), else without (roblm evaluate, which runs in its own process)."""
    titles = {"config": None, "loop": "step by step (--loop step)", "decoding": "decoding", "llm": "--planner llm", "thor": "--simulator thor",
              "ray": "Ray", "job": "the job"}
    for name, cls_, prefix in CONFIG_GROUPS + (JOB_GROUPS if job else ()):
        add_options(ap if titles[name] is None else ap.add_argument_group(titles[name]), cls_, prefix=prefix)
    add_progress_flag(ap)


def parse(values: dict, source: str) -> Options:
    """Options from a parsed command line (argparse's namespace as a mapping): its options' values, as a sweep's."""
    known = {prefix + f.name for _, c, prefix in CONFIG_GROUPS + JOB_GROUPS for f in option_fields(c)}
    return Options.from_dict({k: v for k, v in values.items() if k in known}, source)
