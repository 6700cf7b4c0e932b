"""What decides a run's results (EvalConfig, validated before any work), its content hash, and its provenance."""
from __future__ import annotations

import datetime as dt
import json
import os
import platform
import shutil
import subprocess
from dataclasses import asdict, dataclass, fields
from pathlib import Path

from roblm.dataset.graph2nl import CONTEXT_MODES
from roblm.dataset.options import ReadOptions, SampleOptions
from roblm.dataset.samples import INSTRUCTIONS
from roblm.sim.grounding import DEFAULT_CANDIDATE_CAP
from roblm import storage
from roblm.digest import content_digest, file_digest, text_digest  # noqa: F401  (roblm.eval.config.content_digest: the same digest)
from roblm.options import OptionError, opt
from roblm.planners.llm.options import LLMOptions
from roblm.planners.lm.options import DECODERS, DECODINGS, CheckpointOptions, GenerationConfig
from roblm.sim.thor import ThorOptions
from roblm.sim.goals import GOAL_RULES
from roblm.sim.options import SimOptions
from roblm.sim.reach import REACH_MODES

PLANNER_NAMES = ("roblm", "fd", "expert", "file", "llm")   # roblm.planners.PLANNERS, without importing any planner
MAX_PLAN_STEPS = 1000        # --max-plan-steps' default: ALFRED's longest expert plans have under 100 steps
EXTERNAL_TIMEOUT_S = 600.0   # --planner-timeout's default for planners roblm does not ship (none for its own)
SIMULATORS = ("symbolic", "thor")
SELECTS = ("first", "feasible")
FD_SEARCH = "lazy_greedy([ff()], preferred=[ff()])"
LOOPS = ("plan", "step")
DIALECTS = ("roblm", "alfworld")                 # roblm.env.text_env.DIALECTS, without importing the environment
AGENT_TEMPLATES = ("plain", "react")
AGENT_NAMES = ("expert", "random", "llm")         # roblm.planners.agents.AGENTS


def planner_help() -> str:
    """--planner's help: every planner installed here."""
    from roblm.planners import installed_planners
    names = ", ".join(installed_planners())
    return (f"who plans: {names} (installed here: roblm needs --checkpoint, fd is Fast Downward, expert the ground "
            f"truth, file reads --plans, llm prompts a model), or a planner class as package.module:Class "
            f"(docs/planners.md)")


@dataclass
class ConfigOptions(SampleOptions, ReadOptions, SimOptions, CheckpointOptions):
    """What is evaluated, on what, and how it is scored: the samples, what the model reads, the simulation and the
    checkpoint as their own groups declare them, and the evaluation's own options."""

    planner: str = opt("roblm", planner_help())
    plans: str = opt("", "--planner file: the plans file (JSONL, Parquet or CSV: split, trial_id, annotation, plan, "
                     "optionally sample)")
    planner_args: dict | str = opt("", "a JSON object of settings for a planner class (its cfg.planner_args; a mapping in a sweep file)")
    planner_timeout: float = opt(-1.0, "seconds a planner may take for one batch before its samples become error "
                                 "rows (0: no limit; -1, the default: 600 for planners from outside; roblm's own are "
                                 "bounded per sample by their own limits: fd by --fd-time-limit, llm by "
                                 "--request-timeout per attempt, roblm by --max-new-tokens, file and expert look "
                                 "plans up)")
    force_context: bool = opt(False, "allow --context/--symbols/--instructions other than the checkpoint's training")
    select: str = opt("first", "first: a row per generated plan; feasible: per sample the first candidate the "
                      "simulator can execute step by step (never checking the goal), else the one with most "
                      "executable steps", choices=SELECTS)
    candidates: int = opt(0, "with --select feasible: N candidates per sample (sets --num-samples; 0: --num-samples)")
    greedy_first: bool = opt(False, "with --select feasible: the greedy plan is the first candidate and is executed "
                             "first; the other N-1 are decoded only for samples where one of its steps fails")
    replan: int = opt(0, "when a simulated step fails, keep the steps carried out and decode the rest again (greedy, "
                      "constrained, the failed step banned at its position), at most R times a sample", metavar="R")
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
    shard_size: int = opt(64, "samples per shard (one unit of work: a Ray task, a finished file)")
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
    alfworld_logic: str = opt("file", "--alfworld-data: each game in its file's own logic (file: what ALFWorld's "
                              "AlfredTWEnv plays) or in ALFWorld 0.4.2's (0.4.2: `move X to Y`, `help`)",
                              choices=("file", "0.4.2"))


@dataclass
class EvalConfig(ConfigOptions, LoopOptions, GenerationConfig):
    """Everything that decides a run's results, one tree: the option groups' fields themselves (no copy, one default
    each), the LLM's and THOR's groups nested; `__post_init__` resolves (the checkpoint's context, absolute paths,
    the planner's settings) and validates before any work. Its hash goes on every row."""

    llm: LLMOptions | None = None         # --planner llm's settings (a mapping of its fields is read as one)
    thor: ThorOptions | None = None       # --simulator thor's settings (a mapping of its fields is read as one)

    def __post_init__(self):
        """What the options leave open, resolved; then choices, ranges and paths (made absolute, so a Ray job's copy
        of the working dir finds them)."""
        self._resolve()
        self._check_values()
        if self.loop == "step":
            self._check_step()
        if self.decoding == "beam":   # beam search is transformers' (its continuations too)
            self.decoder = "transformers"
        decoded = self.planner != "file"   # a plans file brings its own candidates (its `sample` column)
        if self.select == "feasible" and (not self.simulate or decoded and (self.decoding == "greedy" or
                                                                            self.num_samples < 2)):
            raise OptionError("--select feasible: needs simulation and several candidates "
                              "(--decoding sample or beam, --num-samples / --candidates N >= 2)")
        if self.greedy_first and (self.select != "feasible" or self.planner not in ("roblm", "llm")):
            raise OptionError("--greedy-first: a choice among a model's candidates (--planner roblm or llm "
                              "--select feasible --candidates N)")
        if self.replan < 0:
            raise OptionError(f"--replan {self.replan}: replans per sample, 0 or more")
        if self.replan and (self.planner in ("fd", "expert", "file") or not self.simulate):
            raise OptionError("--replan: needs a planner that can continue a plan (roblm, llm, or a planner class with "
                              "continue_plans) and simulation: a step must fail in the simulator before the rest is "
                              "planned again")
        if self.replan and self.select == "first" and self.num_samples > 1:
            raise OptionError("--replan: one plan per sample (--select feasible, or --num-samples 1)")
        if self.fd_time_limit <= 0:
            raise OptionError(f"--fd-time-limit {self.fd_time_limit}: seconds, more than 0")
        self.splits = tuple(self.splits)
        if self.alfworld_data:
            self._check_alfworld()
            self._check_planner()
            return
        self.alfred = absolute(self.alfred, "--alfred") if self.alfred else None
        self.layouts = absolute(self.layouts, "--layouts") if self.layouts else None
        if not self.layouts and (self.simulate or self.planner == "fd" or self.use_ids or self.per_trajectory):
            raise OptionError("--layouts: the scenes need ALFRED's layouts folder (default: <alfred>/layouts)")
        self.data = absolute(self.data, "--data") if self.data else None
        if self.data and not self.per_trajectory:
            for split in self.splits:
                if not storage.is_file(storage.join(self.data, f"{split}.parquet")):
                    raise OptionError(f"--data: {self.data}/{split}.parquet not found (run roblm prepare, or check --splits)")
        if not self.data and not self.per_trajectory:
            raise OptionError("--data: a `roblm prepare` folder is needed to evaluate annotations")
        if not self.data and not self.alfred:
            raise OptionError("--alfred: no trajectories without it (or --data)")
        self.ensemble = tuple(self.ensemble)
        if self.ensemble:
            self._check_ensemble()
        if self.fd_domain:
            self.fd_domain = absolute(self.fd_domain, "--domain")
        self._check_planner()

    def _resolve(self) -> None:
        """The scenes' folders where they are read (simulation, fd, ids, per trajectory), else where they exist; a
        planner's settings as a mapping; the candidates as samples; the checkpoint's training context, symbols and
        instructions unless given (a mismatch is an error unless forced)."""
        self.planner_args = planner_args(self.planner_args)
        if self.candidates:
            self.num_samples = self.candidates
        scenes = self.simulate or self.planner == "fd" or self.use_ids or self.per_trajectory or not self.data
        self.alfred = self.alfred if self.alfred and (scenes or os.path.exists(self.alfred)) else None
        layouts = self.layouts or (os.path.join(self.alfred, "layouts") if self.alfred else "")
        self.layouts = layouts if layouts and (scenes or os.path.exists(layouts)) else None
        self.data = self.data or None
        # (a folder a planner other than roblm never reads decides nothing)
        self.checkpoint = absolute(self.checkpoint, "--checkpoint") if self.checkpoint and self.planner == "roblm" \
            else self.checkpoint or None
        if self.planner == "roblm" and not (self.checkpoint and
                                            storage.is_file(storage.join(self.checkpoint, "model.safetensors"))):
            raise OptionError("--planner roblm needs --checkpoint, a folder from roblm train with model.safetensors"
                              + (f" ({self.checkpoint} holds none)" if self.checkpoint else ""))
        self._typed_groups()
        trained = self.checkpoint if self.planner == "roblm" else llm_checkpoint(self.planner, self.llm)
        if trained:
            self.context, self.symbols, self.instructions = resolve_context(
                trained, self.context or None, self.symbols, self.force_context, self.instructions or None)
        else:
            self.read_defaults()

    def _typed_groups(self) -> None:
        """--planner llm's and --simulator thor's settings as their dataclasses (validated there)."""
        if isinstance(self.llm, dict):
            try:
                self.llm = LLMOptions(**self.llm) if self.llm else None
            except (TypeError, ValueError) as e:
                raise OptionError(str(e)) from e
        if isinstance(self.thor, dict):
            self.thor = ThorOptions(**self.thor) if self.thor or self.simulator == "thor" else None
        if self.simulator == "thor" and self.thor is None:
            self.thor = ThorOptions()
        if self.thor is not None:
            self.thor.reach = self.reach

    def _check_values(self) -> None:
        """Each option's own choices and range."""
        for name, value, choices in (("decoding", self.decoding, DECODINGS),
                                     ("context", self.context, CONTEXT_MODES), ("simulator", self.simulator, SIMULATORS),
                                     ("instructions", self.instructions, INSTRUCTIONS), ("select", self.select, SELECTS),
                                     ("reach", self.reach, REACH_MODES), ("decoder", self.decoder, DECODERS),
                                     ("goal-rules", self.goal_rules, GOAL_RULES), ("loop", self.loop, LOOPS),
                                     ("dialect", self.dialect, DIALECTS)):
            if value not in choices:
                raise OptionError(f"--{name} {value!r}: one of {', '.join(choices)}")
        for name in ("num_samples", "shard_size", "candidate_cap", "batch_size", "max_new_tokens", "num_beams",
                     "max_steps", "max_plan_steps"):
            if getattr(self, name) < 1:
                raise OptionError(f"--{name.replace('_', '-')} {getattr(self, name)}: at least 1")
        if not 0 < self.top_p <= 1:
            raise OptionError(f"--top-p {self.top_p}: a probability mass in (0, 1]")
        if self.top_k < 0:
            raise OptionError(f"--top-k {self.top_k}: 0 (no top-k cut) or more")
        if self.max_samples is not None and self.max_samples < 0:
            raise OptionError(f"--max-samples {self.max_samples}: 0 (all) or more")

    def _check_step(self) -> None:
        """--loop step: an agent in the environment (the alfworld dialect at PDDL locations, as ALFWorld acts)."""
        if self.dialect == "alfworld":
            self.reach = "location"
        if self.agent_template not in AGENT_TEMPLATES:   # a file of the user's own instructions
            if not os.path.isfile(self.agent_template):
                raise OptionError(f"--agent-template {self.agent_template!r}: plain, react, or a text file of "
                                  f"instructions (not found)")
            self.agent_template = absolute(self.agent_template, "--agent-template")
        if self.agent_turns < 0:
            raise OptionError(f"--agent-turns {self.agent_turns}: 0 (every turn) or more")
        if self.simulator != "symbolic":
            raise OptionError("--loop step: the embedded symbolic simulator (--simulator symbolic)")
        if not self.simulate:
            raise OptionError("--loop step: the agent acts in the simulator (not with --no-simulate)")
        if self.select != "first" or self.replan or self.greedy_first or self.use_ids:
            raise OptionError("--loop step: an agent chooses each action itself (--candidates K proposes K actions a "
                              "turn, the first that applies is kept); --select, --replan, --greedy-first and "
                              "--use-ids are for --loop plan")

    def _check_alfworld(self) -> None:
        """--alfworld-data: ALFWorld's own games, each split a folder of json_2.1.1/ holding game files."""
        if self.loop != "step" or self.dialect != "alfworld":
            raise OptionError("--alfworld-data: ALFWorld's games are played step by step: --loop step --dialect alfworld")
        if self.alfworld_logic not in ("file", "0.4.2"):
            raise OptionError(f"--alfworld-logic {self.alfworld_logic!r}: one of file, 0.4.2")
        self.alfworld_data = absolute(self.alfworld_data, "--alfworld-data")
        for split in self.splits:
            folder = Path(self.alfworld_data) / "json_2.1.1" / split
            if not folder.is_dir():
                have = sorted(p.name for p in (Path(self.alfworld_data) / "json_2.1.1").glob("*") if p.is_dir())
                raise OptionError(f"--alfworld-data: {folder} is not a folder (--splits {split!r}; there: "
                                  f"{', '.join(have) or 'no json_2.1.1/ folders'})")
        self.data = self.alfred = self.layouts = None

    def _check_planner(self) -> None:
        """The planner exists and accepts its options (a user's class is imported here, before any work)."""
        from roblm.planners import PlannerNotFound, is_external, planner_class
        from roblm.planners.base import Planner
        if self.planner_timeout is None or self.planner_timeout == -1:   # the default: by who wrote the planner
            self.planner_timeout = EXTERNAL_TIMEOUT_S if is_external(self.planner) else 0.0
        if self.planner_timeout < 0:
            raise OptionError(f"--planner-timeout {self.planner_timeout}: seconds per batch, 0 for no limit")
        if not isinstance(self.planner_args, dict):
            raise OptionError(f"--planner-args: a JSON object of the planner's settings, not {self.planner_args!r}")
        if self.plans:
            self.plans = absolute(self.plans, "--plans")
            if self.planner != "file":
                raise OptionError("--plans: the plans of --planner file")
        if self.llm and self.planner != "llm":
            raise OptionError("--llm-* options: for --planner llm")
        if self.loop == "step":
            from roblm.planners.agents import AgentNotFound, agent_class
            try:
                agent_class(self.planner).check(self)
            except (AgentNotFound, ValueError) as e:
                raise OptionError(str(e)) from e
            return
        if self.planner in ("roblm", "fd", "expert"):   # checked above, without importing them
            return
        try:
            cls = planner_class(self.planner)
            cls.check(self)
        except (PlannerNotFound, ValueError) as e:
            raise OptionError(str(e)) from e
        if self.replan and cls.continue_plans is Planner.continue_plans:
            raise OptionError(f"--replan: planner {self.planner} has no continue_plans")

    def _check_ensemble(self) -> None:
        """Ensemble members: RobLM checkpoints with the first one's tokenizer and training settings, decoded by
        roblm's loop (it averages their log-probabilities per choice; transformers' generate cannot)."""
        if self.planner != "roblm":
            raise OptionError("--ensemble: checkpoints for --planner roblm")
        if self.decoder != "roblm":
            raise OptionError("--ensemble: roblm's loop only (--decoding greedy or sample, --decoder roblm)")
        self.ensemble = tuple(absolute(c, "--ensemble") for c in self.ensemble)

        def tokenizer(c: str) -> bytes | None:
            f = Path(storage.local(c)) / "tokenizer.json"
            return f.read_bytes() if f.is_file() else None

        trained = lambda c: tuple(checkpoint_training(c).get(k) for k in ("context", "symbols", "instructions"))
        for c in self.ensemble:
            if not storage.is_file(storage.join(c, "model.safetensors")):
                raise OptionError(f"--ensemble: {c} holds no model.safetensors")
            if tokenizer(c) != tokenizer(self.checkpoint):
                raise OptionError(f"--ensemble: {c} has another tokenizer than --checkpoint {self.checkpoint}")
            if trained(c) != trained(self.checkpoint):
                raise OptionError(f"--ensemble: {c} was trained with context, symbols, instructions {trained(c)}, "
                                  f"--checkpoint {self.checkpoint} with {trained(self.checkpoint)}")

    def hash(self) -> str:
        """What decides the results, by content: the settings, the checkpoint's weights, the prepared data (or
        the archive) and the layouts (not their paths), so retraining into the same folder gives a new hash."""
        d = asdict(self)
        for k in ("data", "alfred", "layouts", "checkpoint", "ensemble", "object_types", "fd_domain", "planner_timeout",
                  "plans", "llm", "candidates", "force_context", "rank"):   # (candidates: in num_samples)
            d.pop(k)
        # (the names and "unset" values of the configuration before it was one tree: earlier hashes stay)
        d["validate"], d["validate_per_type"] = d.pop("fd_validate"), d["validate_per_type"] or None
        d["max_samples"] = d["max_samples"] or None
        for k in ("alfworld_data", "alfworld_logic"):   # (absent where unused: earlier hashes stay as they were)
            d.pop(k)
        if self.loop == "plan":   # (absent for plans: earlier hashes stay as they were)
            for k in ("loop", "dialect", "max_steps", "agent_template", "agent_turns"):
                d.pop(k)
        elif self.agent_template not in AGENT_TEMPLATES:   # a template file by its content
            d["agent_template"] = file_digest(self.agent_template)
        if not d["planner_args"]:
            d.pop("planner_args")
        if d["max_plan_steps"] == MAX_PLAN_STEPS:   # (absent at its default: earlier hashes stay)
            d.pop("max_plan_steps")
        if self.plans:   # (these keys are absent where unused: earlier hashes stay as they were)
            d["plans_digest"] = file_digest(storage.local(self.plans))
        if self.llm:
            d["llm"] = llm_identity(asdict(self.llm))
        d["thor"] = {k: v for k, v in (d["thor"] or {}).items() if k != "reach"}   # (reach is the run's own)
        if self.planner not in (AGENT_NAMES if self.loop == "step" else PLANNER_NAMES):
            d["planner_source_digest"] = planner_source_digest(self.planner, self.loop == "step")
        digest = lambda c: content_digest(storage.local(c), ("*.safetensors", "tokenizer.json"))
        d["checkpoint_digest"] = digest(self.checkpoint) if self.checkpoint else None
        if self.ensemble:   # (absent without one: single-checkpoint hashes stay as they were)
            d["ensemble_digests"] = [digest(c) for c in self.ensemble]
        if self.alfworld_data:   # the games by their files' content, not their folder's path
            d["alfworld_logic"] = self.alfworld_logic
            d["data_digest"] = content_digest(self.alfworld_data, [f"json_2.1.1/{s}/*/*/game.tw-pddl" for s in
                                                                   self.splits] + [f"json_2.1.1/{s}/*/*/traj_data.json"
                                                                                   for s in self.splits])
        elif self.data:
            d["data_digest"] = content_digest(storage.local(self.data), [f"{s}.parquet" for s in self.splits] + [
                "evidence.json"] + [f"trajectories/{s}.jsonl.gz" for s in self.splits])
        else:
            d["data_digest"] = content_digest(self.alfred, ("json_2.1.0.tar.xz", "json_2.1.0/*/*/*/traj_data.json",
                                                            "*/*/*/traj_data.json"))
        d["layouts_digest"] = content_digest(self.layouts, ("*.npy", "*.json")) if self.layouts else None
        if self.planner == "fd" and self.fd_domain:
            d["domain_digest"] = content_digest(Path(self.fd_domain).parent, (Path(self.fd_domain).name,))
        return text_digest(json.dumps(d, sort_keys=True, default=list), "sha1", 12)


def planner_args(text: dict | str) -> dict:
    """--planner-args: a JSON object (or, from a sweep file or a run's config, the mapping itself)."""
    if isinstance(text, dict):
        return text
    if not text:
        return {}
    try:
        d = json.loads(text)
    except ValueError as e:
        raise OptionError(f"--planner-args {text!r}: not JSON ({e})") from e
    if not isinstance(d, dict):
        raise OptionError(f"--planner-args {text!r}: a JSON object is expected")
    return d


def llm_checkpoint(planner: str, llm: LLMOptions | None) -> str | None:
    """--planner llm with the roblm template on a local RobLM checkpoint: the folder whose training settings are the
    default context, symbols and instructions."""
    model = llm.llm_model if llm else ""
    if planner == "llm" and llm and llm.prompt_template == "roblm" and os.path.isfile(
            os.path.join(model, "roblm_training.json")):
        return model
    return None


def llm_identity(llm: dict) -> dict:
    """The LLM settings that decide answers: the model (a local folder by its content), template (a file by its
    content), shots, sampling; never the endpoint, the key's variable, concurrency, time-outs or the cache."""
    from roblm.planners.llm.options import OPERATIONAL, TEMPLATES
    d = {k: v for k, v in llm.items() if k not in OPERATIONAL}
    if d.get("llm_model"):
        model = d["llm_model"]   # a local folder by its weights and tokenizer (cached per file), a hub id by name
        d["llm_model"] = content_digest(model, ("*.safetensors", "tokenizer*.json")) if Path(model).is_dir() else model
    t = d.get("prompt_template")
    if t and t not in TEMPLATES:
        d["prompt_template"] = file_digest(t)
    return d


def planner_source_digest(name: str, agent: bool = False) -> str | None:
    """A planner (or agent) from outside by the content of its module's source: changed code, another hash."""
    import inspect
    from roblm.planners import planner_class
    from roblm.planners.agents import agent_class
    try:
        src = inspect.getsourcefile((agent_class if agent else planner_class)(name))
        return file_digest(src) if src else None
    except (TypeError, OSError, ValueError):
        return None


def absolute(path: str, option: str) -> str:
    """A local path made absolute, or a store's URI (s3://, gs://) kept as it is; either must exist."""
    if storage.is_uri(path):
        if not storage.exists(path):
            raise OptionError(f"{option}: {path} not found")
        return path
    p = Path(path).expanduser().resolve()
    if not p.exists():
        raise OptionError(f"{option}: {path} not found (resolved to {p})")
    return str(p)


def checkpoint_training(checkpoint: str) -> dict:
    f = Path(storage.local(checkpoint)) / "roblm_training.json"
    return json.loads(f.read_text()) if f.is_file() else {}


def resolve_context(checkpoint: str, context: str | None, symbols: bool | None, force: bool,
                    instructions: str | None = None) -> tuple[str, bool, str]:
    """The checkpoint's training context, symbols and instructions unless given; a mismatch is an OptionError
    unless forced."""
    trained = checkpoint_training(checkpoint)
    want = (trained.get("context", "none"), bool(trained.get("symbols", False)), trained.get("instructions", "goal"))
    got = (context or want[0], want[1] if symbols is None else bool(symbols), instructions or want[2])
    if got != want and not force:
        raise OptionError(f"--context {got[0]} --symbols={got[1]} --instructions {got[2]}: the checkpoint was trained "
                          f"with context {want[0]}, symbols={want[1]}, instructions {want[2]} (pass --force-context to "
                          f"evaluate it so anyway)")
    return got


def _git(*args: str) -> str | None:
    try:
        r = subprocess.run(["git", *args], cwd=Path(__file__).parent, capture_output=True, text=True, timeout=10)
        return r.stdout.strip() if r.returncode == 0 else None
    except (OSError, subprocess.SubprocessError):
        return None


def git_commit() -> str:
    """The commit the code runs at: ROBLM_GIT_COMMIT (set by cluster/submit.sh), else `git rev-parse HEAD`."""
    return os.environ.get("ROBLM_GIT_COMMIT") or _git("rev-parse", "HEAD") or "unknown"


PACKAGES = ("roblm", "torch", "transformers", "tokenizers", "ray", "pyarrow", "pandas", "up-fast-downward",
            "unified-planning", "ai2thor")


def version_string() -> str:
    """What `roblm --version` prints and runs.jsonl records: the package version and the commit."""
    from importlib import metadata
    try:
        v = metadata.version("roblm")
    except metadata.PackageNotFoundError:
        v = "unknown"
    dirty = _git("status", "--porcelain", "--untracked-files=no")
    return f"roblm {v} (commit {git_commit()[:12]}{'-dirty' if dirty else ''})"


def provenance() -> dict:
    """Where and with what a run ran: package versions, cores, GPU, host, commit and whether the tree was dirty."""
    from importlib import metadata
    versions = {}
    for p in PACKAGES:
        try:
            versions[p] = metadata.version(p)
        except metadata.PackageNotFoundError:
            versions[p] = None
    gpu = "none"
    if shutil.which("nvidia-smi"):   # not torch: the driver of a fd or expert run never imports it
        r = subprocess.run(["nvidia-smi", "-L"], capture_output=True, text=True)
        gpu = r.stdout.strip() or "none"
    status = _git("status", "--porcelain", "--untracked-files=no")
    return {"roblm_version": version_string(), "packages": versions, "python": platform.python_version(), "platform": platform.platform(),
            "host": platform.node(), "cores": os.cpu_count(), "gpu": gpu, "git_commit": git_commit(),
            "git_dirty": None if status is None else bool(status), "start": now()}


def now() -> str:
    return dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds")
