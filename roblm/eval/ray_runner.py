"""The core on Ray: one task per shard, feeding a pool of planner actors (RobLM generation, GPU where there is
one; Fast Downward with its time limit) and a pool of simulator actors; shards go to the least loaded actors."""
from __future__ import annotations

import json
import time
from collections import defaultdict
from dataclasses import asdict

from roblm.eval.config import EvalConfig
from roblm.eval.options import RayOptions
from roblm.errors import UserError
from roblm.eval.execute import RunEntry, execute  # noqa: F401  (roblm.eval.ray_runner.RunEntry)
from roblm.eval.run import RunInfo, process_shard
from roblm.eval.workers import Routed, SweepWorker, inline



def _ray_shard(rows: list[dict], cfg: EvalConfig, planner, sim) -> list[dict]:
    import ray
    return process_shard(rows, cfg, planner, sim, lambda method, *a: ray.get(method.remote(*a)))


def _shard_worker_ready(actors_ready: list) -> int:
    """A shard task's worker process, started and this module imported, held until the actors are ready."""
    import os
    import ray
    ray.get(actors_ready)
    return os.getpid()


def actors_ready(actors: list, in_flight: int, timeout: float) -> list[dict]:
    """Each actor's ready() once it is constructed. Meanwhile one shard-task worker per shard in flight starts
    and imports (a second or two each), so that the first shards do not pay for them."""
    import ray
    ready = [a.ready.remote() for a in actors]
    # the refs go in a list, so the tasks run now and wait inside, each holding its own worker process
    workers = [ray.remote(_shard_worker_ready).options(num_cpus=0).remote(ready) for _ in range(in_flight)]
    starts = ray.get(ready, timeout=timeout)
    ray.get(workers, timeout=timeout)
    return starts


def planner_resources(cfg: EvalConfig, plan: RayOptions) -> dict:
    """What a planner actor asks Ray for: a CPU, and its GPU share (roblm, llm's hf backend, a class; not fd)."""
    res = {"num_cpus": plan.cpus_per_planner_actor}
    if cfg.planner != "fd" and plan.gpus_per_actor > 0:
        res["num_gpus"] = plan.gpus_per_actor
    return res


def simulator_resources(cfg: EvalConfig, plan: RayOptions) -> dict:
    """What a simulator actor asks for: a CPU; a THOR actor renders, so its GPU share and memory."""
    if cfg.simulator != "thor":
        return {"num_cpus": 1}
    res = {"num_cpus": plan.thor_cpus, "num_gpus": plan.thor_gpus, "memory": int(plan.thor_memory_gb * 2**30)}
    return {k: v for k, v in res.items() if v}


WARM_NAMESPACE = "roblm-warm"


def warm_key(kind: str, cfg: EvalConfig, res: dict, threads: int | None, commit: str) -> str:
    """What a kept actor was made for, by content: its kind, roblm's code, what it loads (a planner: its planner,
    checkpoints and settings of a class or an LLM; a simulator: the data, layouts and backend) and what it asked."""
    from roblm.eval.config import content_digest, llm_identity
    from roblm import storage
    ck = lambda c: content_digest(storage.local(c), ("*.safetensors", "tokenizer.json")) if c else None  # noqa: E731
    if kind == "planner":
        what = [cfg.planner, ck(cfg.checkpoint), [ck(c) for c in cfg.ensemble], cfg.planner_args,
                llm_identity(asdict(cfg.llm)) if cfg.llm else {}, threads]
    else:
        what = [cfg.data and content_digest(storage.local(cfg.data), ("*.parquet", "evidence.json", "trajectories/*")),
                None if cfg.data else cfg.alfred, content_digest(cfg.layouts, ("*.npy", "*.json")), cfg.simulator,
                cfg.thor and asdict(cfg.thor)]
    import json
    from roblm.digest import text_digest
    return text_digest(json.dumps([kind, commit, what, res], sort_keys=True, default=str), "sha1", 12)


def kept_actors(kind: str, cfgs: dict, plan: RayOptions, res: dict, n: int, commit: str) -> tuple[list, int]:
    """`--keep-actors`: n actors of `kind` for these configurations that outlive the job, named by warm_key: those
    an earlier job left are reused (their model and trajectories loaded), the others are started detached; each
    exits after plan.keep_actors minutes without a call (the latest job's figure). Returns them and how many were
    reused."""
    import ray
    first = next(iter(cfgs.values()))
    threads = plan.generation_threads if kind == "planner" else None
    key = warm_key(kind, first, res, threads, commit)
    Actor = ray.remote(SweepWorker)
    actors, reused = [], 0
    for i in range(n):
        name = f"roblm-{kind}-{key}-{i}"
        try:
            actors.append(ray.get_actor(name, namespace=WARM_NAMESPACE))
            reused += 1
        except ValueError:   # none left by an earlier job (or it exited when idle)
            actors.append(Actor.options(name=name, namespace=WARM_NAMESPACE, lifetime="detached", get_if_exists=True,
                                        max_restarts=0, **res).remote(kind, {}, threads, plan.keep_actors * 60))
    for a in actors:   # held until the job ends (release_kept): the idle clock starts then
        a.hold.remote(plan.keep_actors * 60)
    return actors, reused


def release_kept(actors: list) -> None:
    """The job is done with its kept actors: from now on they exit after their idle time."""
    import ray
    try:
        ray.get([a.release.remote() for a in actors], timeout=30)
    except Exception:   # an actor that already exited needs no release
        pass


def peak_memory(actors: list) -> dict:
    """peak_rss_mb: the driver's peak resident memory and the largest of each actor kind's, MiB (the actors
    counted so far, while the driver's rows are still to be aggregated: finish_run adds its own figure)."""
    import ray
    from roblm.eval.workers import peak_rss_mb
    out = {"driver": peak_rss_mb()}
    try:
        got = ray.get([a.peak_memory.remote() for a in actors], timeout=60)
        kinds = ray.get([a.kind_name.remote() for a in actors], timeout=60)
    except Exception:   # an actor lost at the end: no figure, not a failed run
        got, kinds = [], []
    for kind, mb in zip(kinds, got):
        kind = "simulator" if kind == "sim" else kind
        out[kind] = max(out.get(kind, 0.0), mb)
    return {"peak_rss_mb": out}


class ActorsNotStarted(UserError):
    """Actors that could not start (more resources asked than the cluster has, THOR without a display)."""


def not_started(e, actors: list, plan: RayOptions, asked: list[tuple[int, str, dict]]) -> UserError | None:
    """Actors that could not start, killed, and the one-line cause: actors not placeable within the time-out
    (asking for more than the cluster has), naming what each pool asked for and what the cluster has, or an actor
    that failed on a user's error (THOR without a display, say); None for anything else (a bug: its traceback)."""
    import ray
    _kill(actors)
    if isinstance(e, ray.exceptions.GetTimeoutError):
        what = ", ".join(f"{n} {kind} actor(s) x {res}" for n, kind, res in asked)
        return ActorsNotStarted(f"actors not ready within {plan.actor_start_timeout:.0f} s: asked for {what}; the "
                            f"cluster has {ray.cluster_resources()}")
    cause = e
    for _ in range(4):   # Ray wraps an actor's own error (ActorDiedError -> RayTaskError -> the exception)
        if isinstance(cause, UserError):
            return ActorsNotStarted(f"actors could not start: {cause}")
        cause = getattr(cause, "cause", None)
    return None


def _kill(actors: list) -> None:
    import ray
    for a in actors:
        ray.kill(a)


def planner_group(cfg) -> str | None:
    """Configurations whose planners one pool of actors serves: the same planner loading the same things
    (checkpoints, a class's settings, an LLM's backend and model); None for planners that run inline."""
    if inline(cfg):
        return None
    llm = {k: getattr(cfg.llm, k) for k in ("llm_backend", "llm_model", "endpoint")} if cfg.llm else {}
    return json.dumps([cfg.planner, cfg.checkpoint, list(cfg.ensemble), cfg.planner_args, llm], sort_keys=True,
                      default=str)


def _actors(entries: list[RunEntry], plan: RayOptions, name: str, commit: str | None) -> tuple:
    """The simulator actors every configuration shares and a pool of planner actors per planner group, created
    (not yet ready) with what the plan asks, never what the cluster happens to hold now (an autoscaler adds nodes
    for what is asked); with --keep-actors, those an earlier job left are reused. Returns the simulators, the
    pools, the calls that prepare kept actors, how many were reused, and what each pool asked for."""
    import ray
    cfgs = {e.run_id: e.cfg for e in entries}
    groups: dict[str, dict] = defaultdict(dict)
    for e in entries:
        if (g := planner_group(e.cfg)) is not None:
            groups[g][e.run_id] = e.cfg
    sim_res = simulator_resources(entries[0].cfg, plan)
    pool_res = {g: planner_resources(next(iter(m.values())), plan) for g, m in groups.items()}
    asked = [(plan.planner_actors, "planner", pool_res[g]) for g in groups] + [
        (plan.simulator_actors, "simulator", sim_res)]
    prepared, reused = [], 0
    if plan.keep_actors:
        from roblm.eval.config import git_commit
        code = commit or git_commit() or ""
        sims, reused = kept_actors("sim", cfgs, plan, sim_res, plan.simulator_actors, code)
        pools = {}
        for g, m in groups.items():
            pools[g], n = kept_actors("planner", m, plan, pool_res[g], plan.planner_actors, code)
            reused += n
            prepared += [a.ensure.remote(k, c) for a in pools[g] for k, c in m.items()]
        prepared += [a.ensure.remote(k, c) for a in sims for k, c in cfgs.items()]
        return sims, pools, prepared, reused, asked
    Actor = ray.remote(SweepWorker)
    # A call to an actor being restarted (its node lost, say) waits for the new one (-1: retried for as long as the
    # actor can restart, which `retries` bounds); a fixed count is spent in the seconds a lost node takes to notice.
    opts = dict(max_restarts=plan.retries, max_task_retries=-1)
    # Named, so that operators (and the fault tests) can find them: `ray.get_actor("roblm-sim-<run>-0")`.
    sims = [Actor.options(name=f"roblm-sim-{name}-{i}", **sim_res, **opts).remote("sim", cfgs)
            for i in range(plan.simulator_actors)]
    pools = {g: [Actor.options(name=f"roblm-planner-{name}-g{j}-{i}", **pool_res[g], **opts)
                 .remote("planner", m, plan.generation_threads) for i in range(plan.planner_actors)]
             for j, (g, m) in enumerate(groups.items())}
    return sims, pools, prepared, reused, asked


def schedule(entries: list[RunEntry], out, resume: bool = False, plan: RayOptions | None = None,
             name: str | None = None, progress: bool = True, commit: str | None = None, retry: bool = False,
             timings: dict | None = None) -> list[RunInfo]:
    """Every configuration's shards on one set of actors (a job is a sweep of one), through the one executor: the
    least loaded actors take the next shard, configuration after configuration; a shard whose retries are spent
    becomes error rows. `timings`: phases the caller measured before (ray.init)."""
    import ray
    plan, name = plan or RayOptions(), name or entries[0].run_id
    # Actors start first: they import and load (the model, the trajectories) while the executor cuts the shards.
    workers = RayWorkers(entries, plan, name, commit)
    try:
        return execute(entries, out, workers, resume, retry, progress, name, commit, timings)
    except (ray.exceptions.RayActorError, ray.exceptions.GetTimeoutError) as e:
        err = not_started(e, workers.actors, plan, workers.asked)
        if err is None:
            raise
        raise err from e
    finally:   # kept actors exit when idle; the others end with the job, also when a run folder refused it
        workers.close()


class RayWorkers:
    """The executor's workers on Ray: a pool of simulator actors and a pool of planner actors per planner; a shard
    is a task (it holds no CPU: it only waits on actors) that calls the least loaded ones. A lost actor restarts
    and a lost task is retried (`RayOptions.retries`); then the shard's samples are error rows."""

    lost = (Exception,)

    def __init__(self, entries: list[RunEntry], plan: RayOptions, name: str, commit: str | None):
        import ray
        self.plan, self.t0, self.created = plan, time.perf_counter(), time.time()
        self.sims, self.pools, self.prepared, self.reused, self.asked = _actors(entries, plan, name, commit)
        self.actors = self.sims + [a for p in self.pools.values() for a in p]
        # One in-flight rule: 4 shards per actor of the largest pool. Queued calls keep both pools fed when a shard
        # goes back and forth between them, or consecutive shards load them unequally (a sweep's configurations).
        self.limit = plan.max_in_flight or 4 * max(len(self.sims), *(len(p) for p in self.pools.values()), 1)
        self.task = ray.remote(_ray_shard).options(num_cpus=0, max_retries=plan.retries, retry_exceptions=False)
        self.load = {id(a): 0 for a in self.actors}   # shards in flight per actor
        self.where: dict = {}
        self.extra = {**({"sweep": name} if len(entries) > 1 else {}),
                      **({"kept_actors": len(self.actors)} if plan.keep_actors else {})}

    def world(self, cfg: EvalConfig):
        return None   # the simulator actors load their own

    def started(self, cut_s: float) -> dict:
        """Once every actor is ready: how long they and the shards' cut took."""
        import ray
        ray.get(self.prepared, timeout=self.plan.actor_start_timeout)
        starts = actors_ready(self.actors, self.limit, self.plan.actor_start_timeout)
        return {"actors_s": round(time.perf_counter() - self.t0, 2), "cut_s": round(cut_s, 2),
                "actor_wait_s": round(max(0.0, max(r["started"] for r in starts) - self.created), 2),
                "actor_init_s": round(max(r["init_s"] for r in starts), 2), **self.extra,
                **({"reused_actors": self.reused} if self.plan.keep_actors else {})}

    def submit(self, run_id: str, cfg: EvalConfig, rows: list[dict]):
        pool = self.pools.get(planner_group(cfg), [])
        # the least loaded actors take the next shard (not actor k mod n): a slow actor holds no one back
        p = min(pool, key=lambda a: self.load[id(a)]) if pool else None
        m = min(self.sims, key=lambda a: self.load[id(a)])
        ref = self.task.remote(rows, cfg, Routed(p, run_id) if p is not None else None, Routed(m, run_id))
        self.where[ref] = [a for a in (p, m) if a is not None]
        for a in self.where[ref]:
            self.load[id(a)] += 1
        return ref

    def ready(self, handles: list) -> list:
        import ray
        return ray.wait(handles, num_returns=1)[0]

    def result(self, ref) -> list[dict]:
        import ray
        for a in self.where.pop(ref):
            self.load[id(a)] -= 1
        return ray.get(ref)

    def memory(self) -> dict:
        return peak_memory(self.actors)

    def close(self) -> None:
        release_kept(self.actors) if self.plan.keep_actors else _kill(self.actors)


def run_ray(cfg: EvalConfig, out, run_id: str | None = None, resume: bool = False, plan: RayOptions | None = None,
            progress: bool = True, commit: str | None = None, timings: dict | None = None,
            retry: bool = False) -> RunInfo:
    """One configuration on Ray: `schedule` of a sweep of one."""
    entry = RunEntry(cfg, run_id or f"{cfg.planner}-{cfg.hash()}")
    return schedule([entry], out, resume, plan, entry.run_id, progress, commit, retry, timings)[0]
