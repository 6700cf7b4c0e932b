"""Distributed evaluation on Ray: one task per shard of annotations, feeding generation and simulator actors."""
from __future__ import annotations

import hashlib
import json
import os
import subprocess
import time
import traceback
import uuid
from dataclasses import asdict, dataclass, field
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from roblm.scoring import SymbolicBackend, domain_words, score_sample, simulate_sample
from roblm.grounding import DEFAULT_CANDIDATE_CAP, for_reach
from roblm.prepare import context_column

PLANNERS = ("roblm", "expert", "fd")

_STEP = pa.struct([("index", pa.int32()), ("action", pa.string()), ("args", pa.list_(pa.string())),
                   ("ok", pa.bool_()), ("reason", pa.string()), ("instance", pa.string()),
                   ("candidates", pa.int32()), ("low_actions", pa.int32())])
_ACTION_OK = pa.list_(pa.struct([("action", pa.string()), ("ok", pa.bool_())]))
# Every sample row, whatever its kind (scored, unparseable, simulation error, planner failure, missing
# trajectory), is written with every column: shards read as one table (results/README.md documents each).
SAMPLE_SCHEMA = pa.schema([
    ("split", pa.string()), ("trial_id", pa.string()), ("annotation", pa.int32()), ("sample", pa.int32()),
    ("task_type", pa.string()), ("planner", pa.string()), ("context", pa.string()), ("symbols", pa.bool_()),
    ("decoding", pa.string()), ("constrained", pa.bool_()), ("reach", pa.string()), ("goal", pa.string()),
    ("target_plan", pa.string()), ("generated", pa.string()), ("parsed_plan", pa.string()), ("parsed", pa.bool_()),
    ("args_in_scene", pa.bool_()), ("parse_errors", pa.list_(pa.string())), ("n_steps_pred", pa.int32()),
    ("n_steps_true", pa.int32()), ("action_acc", pa.bool_()), ("argument_acc", pa.bool_()), ("full_acc", pa.bool_()),
    ("step_acc", _ACTION_OK), ("success", pa.bool_()), ("goal_fraction", pa.float64()), ("sim_steps", pa.list_(_STEP)),
    ("subtask", _ACTION_OK), ("failure_reason", pa.string()), ("low_actions", pa.int32()),
    ("candidates_tried", pa.int32()), ("gen_seconds", pa.float64()), ("sim_seconds", pa.float64()),
    ("shard_seconds", pa.float64()), ("fd_status", pa.string()), ("fd_message", pa.string()),
    ("error", pa.string()), ("error_kind", pa.string()), ("traceback", pa.string()),
    ("run_id", pa.string()), ("git_commit", pa.string()), ("config_hash", pa.string()), ("seed", pa.int64()),
])
METRIC_COLUMNS = ("parsed", "args_in_scene", "action_acc", "argument_acc", "full_acc", "success", "goal_fraction")


@dataclass
class EvalConfig:
    """Everything that decides a run's results; its hash goes on every row."""

    data: str
    alfred: str
    layouts: str
    planner: str = "roblm"
    checkpoint: str | None = None
    splits: tuple[str, ...] = ("valid_seen", "valid_unseen")
    context: str = "none"
    symbols: bool = False
    decoding: str = "greedy"
    num_samples: int = 1
    constrained: bool = False
    candidate_cap: int = DEFAULT_CANDIDATE_CAP
    fd_time_limit: float = 30.0
    seed: int = 0
    simulator: str = "symbolic"           # symbolic | thor
    reach: str = "visible"                # roblm.reach.REACH_MODES: what the simulated agent can act on
    thor: dict = field(default_factory=dict)   # roblm.thor.ThorOptions fields, for --simulator thor
    shard_size: int = 64
    max_samples: int | None = None
    object_types: str = ""

    def hash(self) -> str:
        """What decides the results, by content: the settings, the checkpoint's weights and the prepared data's
        files (not their paths), so retraining into the same folder gives a new hash."""
        d = asdict(self)
        for k in ("data", "alfred", "layouts", "checkpoint", "object_types"):
            d.pop(k)
        d["checkpoint_digest"] = content_digest(self.checkpoint, ("*.safetensors", "tokenizer.json")) \
            if self.checkpoint else None
        d["data_digest"] = content_digest(self.data, [f"{s}.parquet" for s in self.splits] + ["evidence.json"])
        return hashlib.sha1(json.dumps(d, sort_keys=True, default=list).encode()).hexdigest()[:12]


_DIGESTS: dict = {}


def content_digest(folder: str | os.PathLike, patterns) -> str:
    """sha256 over the files of `folder` matching `patterns` (names and bytes), cached per file size and mtime."""
    files = sorted({f for p in patterns for f in Path(folder).glob(p) if f.is_file()})
    h = hashlib.sha256()
    for f in files:
        st = f.stat()
        key = (str(f.resolve()), st.st_size, st.st_mtime_ns)
        if key not in _DIGESTS:
            d = hashlib.sha256()
            with open(f, "rb") as fh:
                for chunk in iter(lambda: fh.read(1 << 20), b""):
                    d.update(chunk)
            _DIGESTS[key] = d.hexdigest()
        h.update(f.name.encode() + b"\0" + _DIGESTS[key].encode())
    return h.hexdigest()[:16]


def git_commit(root: str | Path | None = None) -> str:
    """The commit the code runs at: ROBLM_GIT_COMMIT (set by cluster/submit.sh), else `git rev-parse HEAD`."""
    env = os.environ.get("ROBLM_GIT_COMMIT")
    if env:
        return env
    try:
        r = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root or Path(__file__).parent, capture_output=True,
                           text=True, timeout=10)
        return r.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


class GenerationWorker:
    """Loads a checkpoint once and generates plans for batches of prepared rows (a Ray actor's class)."""

    def __init__(self, cfg: EvalConfig, threads: int | None = None, device: str | None = None):
        import torch
        # torch and transformers load here, in generation actors only: simulator actors and shard tasks,
        # which import this module too, start without them (seconds of CPU each).
        from roblm.generate import GenerationConfig, generate_for
        from roblm.lm import load_checkpoint
        self._generate_for = generate_for
        if threads:
            torch.set_num_threads(threads)
        self.m, _ = load_checkpoint(cfg.checkpoint)
        self.device = device or ("cuda" if torch.cuda.is_available() else "cpu")
        self.m.model.to(self.device)
        self.cfg = cfg
        self.col = context_column(cfg.context, cfg.symbols)
        self.gen = GenerationConfig(cfg.decoding, cfg.num_samples, constrained=cfg.constrained, seed=cfg.seed)

    def ready(self) -> bool:
        """Returns once the actor is constructed (its model loaded)."""
        return True

    def generate(self, rows: list[dict], domain: frozenset[str]) -> tuple[list[list[str]], float]:
        return self._generate_for(self.m, rows, self.col, self.gen, domain)


class SimulationWorker:
    """Keeps trajectories and scenes of the splits cached; scores and executes plans (a Ray actor's class)."""

    def __init__(self, cfg: EvalConfig):
        from roblm.data import SkipReport
        from roblm.prepare import evaluation_builder, evaluation_trajectories
        self.cfg = cfg
        self.report = SkipReport()
        found = evaluation_trajectories(cfg.alfred, cfg.data, cfg.splits, self.report)
        self.trajs = {(t.split, t.trial_id): t for t in found}
        self.builder = evaluation_builder(cfg.layouts, cfg.object_types, found, cfg.data)
        self.scenes: dict = {}
        self.backend = SymbolicBackend(cfg.reach)
        if cfg.simulator == "thor":   # starts THOR once per actor; ThorUnavailable names the cause if it cannot
            from roblm.thor import ThorBackend, ThorOptions
            self.backend = ThorBackend(ThorOptions(**cfg.thor, reach=cfg.reach))
        elif cfg.simulator != "symbolic":
            raise ValueError(f"unknown simulator {cfg.simulator!r}: symbolic or thor")

    def ready(self) -> bool:
        """Returns once the actor is constructed (a THOR actor has started its controller)."""
        return True

    def scene(self, key):
        if key not in self.scenes:
            self.scenes[key] = self.builder.build(self.trajs[key])
        return self.scenes[key]

    def score(self, rows: list[dict], texts: list[list[str]], gen_seconds: list[float],
              step_ids: list | None = None) -> list[dict]:
        """One result row per (annotation, generated plan); failures become rows with `error` set.
        `step_ids`: per row, the instances its planner chose (Fast Downward), else words are grounded."""
        out = []
        for n, (r, gens, secs) in enumerate(zip(rows, texts, gen_seconds)):
            ids = for_reach(step_ids[n], self.cfg.reach) if step_ids else None
            for k, text in enumerate(gens):
                row = base_row(r, k, self.cfg) | {"gen_seconds": secs}
                try:
                    row |= score_sample(r, text)
                    key = (r["split"], r["trial_id"])
                    if key not in self.trajs:
                        raise LookupError(f"trajectory {r['split']}/{r['trial_id']} not found under {self.cfg.alfred}")
                    row |= simulate_sample(self.scene(key), self.trajs[key], text, r["plan"], self.cfg.candidate_cap,
                                           self.backend, ids)
                except Exception as e:  # a sample that fails is an error row, never a lost sample
                    row |= {"error": f"{type(e).__name__}: {e}", "error_kind": type(e).__name__,
                            "traceback": traceback.format_exc(limit=3)}
                out.append(row)
        return out

    def fd_plans(self, rows: list[dict]) -> tuple[list[list[str]], list[float], list[dict]]:
        """Fast Downward plans for rows (one solve per trajectory, shared by its annotations)."""
        from roblm.fast_downward import find_domain, solve_trajectory
        domain = find_domain(self.cfg.alfred)
        cache: dict = {}
        texts, secs, extra = [], [], []
        for r in rows:
            key = (r["split"], r["trial_id"])
            if key not in cache:
                traj = self.trajs.get(key)
                cache[key] = (solve_trajectory(self.scene(key), traj, self.builder.types, domain, self.cfg.fd_time_limit)
                              if traj else None)
            res = cache[key]
            texts.append([res.plan_text if res else ""])
            secs.append(res.seconds if res else 0.0)
            extra.append({"fd_status": res.status if res else "missing", "fd_message": res.message if res else "",
                          "step_ids": res.step_ids if res else None})
        return texts, secs, extra


def base_row(r: dict, sample: int, cfg: EvalConfig) -> dict:
    return {"split": r["split"], "trial_id": r["trial_id"], "annotation": int(r["annotation"]), "sample": sample,
            "task_type": r["task_type"], "planner": cfg.planner, "context": cfg.context if cfg.planner == "roblm" else "",
            "symbols": cfg.symbols, "decoding": cfg.decoding, "constrained": cfg.constrained, "reach": cfg.reach,
            "goal": r["goal"],
            "target_plan": r["plan"], "error": None, "error_kind": None}


def process_shard(rows: list[dict], cfg: EvalConfig, gen, sim, domain: frozenset[str], call) -> list[dict]:
    """A shard's work, written once for both paths: `call(actor_method, *args)` runs it locally or on Ray."""
    t0 = time.perf_counter()
    extra = [{} for _ in rows]
    if cfg.planner == "roblm":
        texts, seconds = call(gen.generate, rows, domain)
        per = seconds / max(1, sum(len(t) for t in texts))
        secs = [per] * len(rows)
    elif cfg.planner == "expert":
        texts, secs = [[r["plan"]] for r in rows], [0.0] * len(rows)
    else:
        texts, secs, extra = call(sim.fd_plans, rows)
    ids = [e.pop("step_ids", None) for e in extra] if cfg.planner == "fd" else None
    out = call(sim.score, rows, texts, secs, ids)
    by_key = {}
    for r, e in zip(rows, extra):
        by_key[(r["split"], r["trial_id"], int(r["annotation"]))] = e
    for row in out:
        row |= by_key.get((row["split"], row["trial_id"], row["annotation"]), {})
        row["shard_seconds"] = time.perf_counter() - t0
    return out


@dataclass
class RunInfo:
    run_id: str
    out: Path
    commit: str
    config_hash: str
    shards: list[tuple[str, list[dict]]] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)   # seconds per phase: actors_s, shards_s
    metrics: pd.DataFrame | None = None                       # what `aggregate` wrote to metrics.parquet


def plan_shards(cfg: EvalConfig) -> list[tuple[str, list[dict]]]:
    """Deterministic shards `<split>-<k>` of the prepared annotations."""
    shards = []
    for split in cfg.splits:
        df = pd.read_parquet(Path(cfg.data) / f"{split}.parquet")
        if cfg.max_samples:
            df = df.head(cfg.max_samples)
        rows = df.to_dict("records")
        for k in range(0, len(rows), cfg.shard_size):
            shards.append((f"{split}-{k // cfg.shard_size:04d}", rows[k:k + cfg.shard_size]))
    return shards


def write_shard(path: Path, rows: list[dict], info: RunInfo, cfg: EvalConfig) -> None:
    """Atomically: a temporary file, then rename; a finished shard file is never half written."""
    for r in rows:
        r.update(run_id=info.run_id, git_commit=info.commit, config_hash=info.config_hash, seed=cfg.seed)
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex[:8]}.tmp")
    pq.write_table(sample_table(rows), tmp)
    tmp.replace(path)


def sample_table(rows: list[dict]) -> pa.Table:
    """Rows as SAMPLE_SCHEMA: every column, missing values null; a column the schema lacks is an error."""
    extra = {k for r in rows for k in r} - set(SAMPLE_SCHEMA.names)
    if extra:
        raise ValueError(f"sample rows carry columns the schema lacks: {sorted(extra)}")
    return pa.Table.from_pylist([{k: r.get(k) for k in SAMPLE_SCHEMA.names} for r in rows], schema=SAMPLE_SCHEMA)


def aggregate(run_dir: Path) -> pd.DataFrame:
    """metrics.parquet: per split x task type x planner, computed from the sample rows. One rule: an error row
    counts as a failure in every mean (accuracies, parsed, success, goal fraction all 0), and `errors` says
    how many there were."""
    files = sorted((run_dir / "samples").glob("*.parquet"))
    df = pd.concat([pd.read_parquet(f) for f in files], ignore_index=True) if files else pd.DataFrame()
    if df.empty:
        return df
    df["is_error"] = df["error"].notna()
    for c in METRIC_COLUMNS:
        df[c] = df[c].astype("float64").where(~df["is_error"], 0.0) if c in df else float("nan")
    g = df.groupby(["split", "task_type", "planner"], dropna=False)
    m = g.agg(n=("trial_id", "size"), errors=("is_error", "sum"), parsed=("parsed", "mean"),
              args_in_scene=("args_in_scene", "mean"),
              action_acc=("action_acc", "mean"), argument_acc=("argument_acc", "mean"), full_acc=("full_acc", "mean"),
              success=("success", "mean"), goal_fraction=("goal_fraction", "mean"),
              gen_seconds=("gen_seconds", "mean")).reset_index()
    for col in ("run_id", "git_commit", "config_hash", "seed", "context", "decoding", "constrained", "reach"):
        m[col] = df[col].iloc[0] if col in df else None
    tmp = run_dir / ".metrics.parquet.tmp"
    m.to_parquet(tmp, index=False)
    tmp.replace(run_dir / "metrics.parquet")
    return m


def prepare_run(cfg: EvalConfig, out: str | Path, run_id: str | None, resume: bool, commit: str | None = None) -> RunInfo:
    """The run folder with config.yaml; with resume, only shards without a finished file remain."""
    import yaml
    out = Path(out)
    run_id = run_id or f"{cfg.planner}-{cfg.hash()}"
    run_dir = out / run_id
    samples = run_dir / "samples"
    h = cfg.hash()
    if (run_dir / "config.yaml").is_file():
        old = yaml.safe_load((run_dir / "config.yaml").read_text())
        if old.get("config_hash") != h:
            raise ValueError(f"{run_dir} holds a run with another configuration ({old.get('config_hash')} != {h}); "
                             f"choose another --run-id")
        if not resume and any(samples.glob("*.parquet")):
            raise ValueError(f"{run_dir} already has results: pass --resume to finish it, or another --run-id")
    samples.mkdir(parents=True, exist_ok=True)
    info = RunInfo(run_id, run_dir, commit or git_commit(), h)
    (run_dir / "config.yaml").write_text(yaml.safe_dump({"run_id": run_id, "config_hash": h, "git_commit": info.commit,
                                                         "config": json.loads(json.dumps(asdict(cfg)))}, sort_keys=True))
    done = {p.stem for p in samples.glob("*.parquet")}
    info.shards = [(name, rows) for name, rows in plan_shards(cfg) if name not in done]
    return info


def run_local(cfg: EvalConfig, out: str | Path, run_id: str | None = None, resume: bool = False) -> RunInfo:
    """The same per-shard work in this process, without Ray (for tests and small runs)."""
    info = prepare_run(cfg, out, run_id, resume)
    gen = GenerationWorker(cfg) if cfg.planner == "roblm" else None
    sim = SimulationWorker(cfg)
    domain = _domain(cfg)
    for name, rows in info.shards:
        write_shard(info.out / "samples" / f"{name}.parquet",
                    process_shard(rows, cfg, gen, sim, domain, lambda f, *a: f(*a)), info, cfg)
    info.metrics = aggregate(info.out)
    return info


def _domain(cfg: EvalConfig) -> frozenset[str]:
    """The object words of every scene of the splits (what a constrained no-context model may name)."""
    col = ["context_scene_knowledge_words"]
    return domain_words([r for s in cfg.splits
                         for r in pd.read_parquet(Path(cfg.data) / f"{s}.parquet", columns=col).to_dict("records")])


def _ray_shard(rows: list[dict], cfg: EvalConfig, gen, sim, domain: frozenset[str]) -> list[dict]:
    import ray
    return process_shard(rows, cfg, gen, sim, domain, lambda method, *a: ray.get(method.remote(*a)))


@dataclass
class RayPlan:
    generation_actors: int = 1
    simulator_actors: int = 1
    gpus_per_generation_actor: float = 1.0   # used only where the cluster has GPUs
    generation_threads: int = 1
    max_in_flight: int | None = None         # shards submitted at once (default: 2 per actor)
    retries: int = 3
    thor_cpus: float = 1.0                   # per simulator actor with --simulator thor
    thor_gpus: float = 0.0
    thor_memory_gb: float = 4.0


def run_ray(cfg: EvalConfig, out: str | Path, run_id: str | None = None, resume: bool = False,
            plan: RayPlan | None = None, progress: bool = True, commit: str | None = None) -> RunInfo:
    """Shard tasks on the connected Ray cluster; finished shards are written as they complete."""
    import ray
    from tqdm import tqdm
    plan = plan or RayPlan()
    info = prepare_run(cfg, out, run_id, resume, commit)
    domain = _domain(cfg)
    t0 = time.perf_counter()
    gpus = plan.gpus_per_generation_actor if ray.cluster_resources().get("GPU", 0) > 0 else 0
    opts = dict(max_restarts=plan.retries, max_task_retries=plan.retries)
    gens = []
    if cfg.planner == "roblm":
        Gen = ray.remote(GenerationWorker)
        gens = [Gen.options(name=f"roblm-gen-{info.run_id}-{i}", num_cpus=1, num_gpus=gpus, **opts)
                .remote(cfg, plan.generation_threads)
                for i in range(plan.generation_actors)]
    Sim = ray.remote(SimulationWorker)
    sim_res: dict = {"num_cpus": 1}
    if cfg.simulator == "thor":   # a THOR actor renders: it asks for its GPU share and memory
        sim_res = {"num_cpus": plan.thor_cpus, "num_gpus": plan.thor_gpus, "memory": int(plan.thor_memory_gb * 2**30)}
    # Named, so that operators (and the fault tests) can find them: `ray.get_actor("roblm-sim-<run>-0")`.
    sims = [Sim.options(name=f"roblm-sim-{info.run_id}-{i}", **sim_res, **opts).remote(cfg)
            for i in range(plan.simulator_actors)]
    try:   # an actor that cannot start (THOR without a display, say) stops the job with its cause, not error rows
        ray.get([s.ready.remote() for s in sims])
        ray.get([g.ready.remote() for g in gens])
    except ray.exceptions.RayActorError as e:
        raise RuntimeError(f"actors could not start: {e}") from e
    t1 = time.perf_counter()
    # Shard tasks only orchestrate (they wait on actors), so they hold no CPU.
    task = ray.remote(_ray_shard).options(num_cpus=0, max_retries=plan.retries, retry_exceptions=False)
    limit = plan.max_in_flight or 2 * max(len(gens), len(sims))
    todo = list(info.shards)
    running: dict = {}
    bar = tqdm(total=len(todo), desc=f"shards ({info.run_id})", disable=not progress)
    load = {"gen": [0] * len(gens), "sim": [0] * len(sims)}   # shards in flight per actor
    while todo or running:
        while todo and len(running) < limit:
            name, rows = todo.pop(0)
            # the least loaded actors take the next shard (not actor k mod n): a slow actor holds no one back
            g = min(range(len(gens)), key=lambda i: (load["gen"][i], i)) if gens else None
            m = min(range(len(sims)), key=lambda i: (load["sim"][i], i))
            ref = task.remote(rows, cfg, gens[g] if gens else None, sims[m], domain)
            running[ref] = (name, rows, g, m)
            if g is not None:
                load["gen"][g] += 1
            load["sim"][m] += 1
        ready, _ = ray.wait(list(running), num_returns=1)
        for ref in ready:
            name, rows, g, m = running.pop(ref)
            if g is not None:
                load["gen"][g] -= 1
            load["sim"][m] -= 1
            try:
                result = ray.get(ref)
            except Exception as e:   # retries spent: the shard's samples become error rows, none is lost
                result = [base_row(r, 0, cfg) | {"error": f"{type(e).__name__}: {e}", "error_kind": type(e).__name__}
                          for r in rows]
            write_shard(info.out / "samples" / f"{name}.parquet", result, info, cfg)
            bar.update(1)
    bar.close()
    info.timings = {"actors_s": round(t1 - t0, 2), "shards_s": round(time.perf_counter() - t1, 2)}
    info.metrics = aggregate(info.out)
    return info
