"""The core on Ray: one task per shard, feeding a pool of planner actors (RobLM generation, GPU where there is
one; Fast Downward with its time limit) and a pool of simulator actors; shards go to the least loaded actors."""
from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from roblm.eval.config import EvalConfig
from roblm.eval.rows import base_row, error_fields
from roblm.eval.run import RunInfo, finish_run, prepare_run, process_shard, shard_path, write_shard
from roblm.eval.workers import PlannerWorker, SimulationWorker, inline


@dataclass
class RayPlan:
    planner_actors: int = 1                  # RobLM: generation actors (each loads the model); fd: solver actors
    simulator_actors: int = 1
    gpus_per_planner_actor: float = 0.0      # GPUs each planner actor asks for (roblm, llm, a class; not fd)
    cpus_per_planner_actor: float = 1.0
    generation_threads: int = 1
    max_in_flight: int | None = None         # shards submitted at once (default: 2 per actor)
    retries: int = 3
    thor_cpus: float = 1.0                   # per simulator actor with --simulator thor
    thor_gpus: float = 0.0
    thor_memory_gb: float = 4.0
    actor_start_timeout: float = 600.0       # seconds for every actor to be placed and ready, else the job stops
    keep_minutes: float = 0.0                # --keep-actors: actors stay (detached, named) this long idle after the job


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


def planner_resources(cfg: EvalConfig, plan: RayPlan) -> dict:
    """What a planner actor asks Ray for: a CPU, and its GPU share (roblm, llm's hf backend, a class; not fd)."""
    res = {"num_cpus": plan.cpus_per_planner_actor}
    if cfg.planner != "fd" and plan.gpus_per_planner_actor > 0:
        res["num_gpus"] = plan.gpus_per_planner_actor
    return res


def simulator_resources(cfg: EvalConfig, plan: RayPlan) -> dict:
    """What a simulator actor asks for: a CPU; a THOR actor renders, so its GPU share and memory."""
    if cfg.simulator != "thor":
        return {"num_cpus": 1}
    res = {"num_cpus": plan.thor_cpus, "num_gpus": plan.thor_gpus, "memory": int(plan.thor_memory_gb * 2**30)}
    return {k: v for k, v in res.items() if v}


def _start_actors(cfg: EvalConfig, plan: RayPlan, run_id: str) -> tuple[list, list, dict, dict]:
    """The planner and simulator actors, created (not yet ready), with the resources each asks for: what the
    plan states, never what the cluster happens to hold now (an autoscaler adds nodes for what is asked)."""
    import ray
    # A call to an actor being restarted (its node lost, say) waits for the new one (-1: retried for as long as the
    # actor can restart, which `retries` bounds); a fixed count is spent in the seconds a lost node takes to notice.
    opts = dict(max_restarts=plan.retries, max_task_retries=-1)
    planners, planner_res = [], planner_resources(cfg, plan)
    if not inline(cfg):
        Planner = ray.remote(PlannerWorker)
        # Named, so that operators (and the fault tests) can find them: `ray.get_actor("roblm-sim-<run>-0")`.
        planners = [Planner.options(name=f"roblm-{cfg.planner}-{run_id}-{i}", **planner_res, **opts)
                    .remote(cfg, plan.generation_threads) for i in range(plan.planner_actors)]
    sim_res = simulator_resources(cfg, plan)
    Sim = ray.remote(SimulationWorker)
    sims = [Sim.options(name=f"roblm-sim-{run_id}-{i}", **sim_res, **opts).remote(cfg)
            for i in range(plan.simulator_actors)]
    return planners, sims, planner_res, sim_res


WARM_NAMESPACE = "roblm-warm"


def warm_key(kind: str, cfg: EvalConfig, res: dict, threads: int | None, commit: str) -> str:
    """What a kept actor was made for, by content: its kind, roblm's code, what it loads (a planner: its planner,
    checkpoints and settings of a class or an LLM; a simulator: the data, layouts and backend) and what it asked."""
    from roblm.eval.config import content_digest, llm_identity
    from roblm import storage
    ck = lambda c: content_digest(storage.local(c), ("*.safetensors", "tokenizer.json")) if c else None  # noqa: E731
    if kind == "planner":
        what = [cfg.planner, ck(cfg.checkpoint), [ck(c) for c in cfg.ensemble], cfg.planner_args,
                llm_identity(cfg.llm) if cfg.llm else {}, threads]
    else:
        what = [cfg.data and content_digest(storage.local(cfg.data), ("*.parquet", "evidence.json", "trajectories/*")),
                None if cfg.data else cfg.alfred, content_digest(cfg.layouts, ("*.npy", "*.json")), cfg.simulator,
                cfg.thor]
    import hashlib
    import json
    blob = json.dumps([kind, commit, what, res], sort_keys=True, default=str)
    return hashlib.sha1(blob.encode()).hexdigest()[:12]


def kept_actors(kind: str, cfgs: dict, plan: RayPlan, res: dict, n: int, commit: str) -> tuple[list, int]:
    """`--keep-actors`: n actors of `kind` for these configurations that outlive the job, named by warm_key: those
    an earlier job left are reused (their model and trajectories loaded), the others are started detached; each
    exits after plan.keep_minutes without a call. Returns them and how many were reused."""
    import ray
    from roblm.eval.workers import SweepWorker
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
                                        max_restarts=0, **res).remote(kind, {}, threads, plan.keep_minutes * 60))
    for a in actors:   # held until the job ends (release_kept): the idle clock starts then
        a.hold.remote()
    return actors, reused


def release_kept(actors: list) -> None:
    """The job is done with its kept actors: from now on they exit after their idle time."""
    import ray
    try:
        ray.get([a.release.remote() for a in actors], timeout=30)
    except Exception:   # an actor that already exited needs no release
        pass


def peak_memory(planners: list, sims: list) -> dict:
    """peak_rss_mb: the driver's peak resident memory and the largest of each actor kind's, MiB (the actors
    counted so far, while the driver's rows are still to be aggregated: finish_run adds its own figure)."""
    import ray
    from roblm.eval.workers import peak_rss_mb
    out = {"driver": peak_rss_mb()}
    for kind, actors in (("planner", planners), ("simulator", sims)):
        try:
            got = ray.get([a.peak_memory.remote() for a in actors], timeout=60)
        except Exception:   # an actor lost at the end: no figure, not a failed run
            got = []
        if got:
            out[kind] = max(got)
    return {"peak_rss_mb": out}


def not_started(e, actors: list, plan: RayPlan, asked: list[tuple[int, str, dict]]) -> RuntimeError:
    """Actors that could not start, killed, and the one-line cause: an actor that failed (THOR without a display,
    say), or actors not placeable within the time-out (asking for more than the cluster has), naming what each
    pool asked for and what the cluster has."""
    import ray
    _kill(actors)
    if isinstance(e, ray.exceptions.GetTimeoutError):
        what = ", ".join(f"{n} {kind} actor(s) x {res}" for n, kind, res in asked)
        return RuntimeError(f"actors not ready within {plan.actor_start_timeout:.0f} s: asked for {what}; the "
                            f"cluster has {ray.cluster_resources()}")
    return RuntimeError(f"actors could not start: {e}")


def _kill(actors: list) -> None:
    import ray
    for a in actors:
        ray.kill(a)


def run_ray(cfg: EvalConfig, out: str | Path, run_id: str | None = None, resume: bool = False,
            plan: RayPlan | None = None, progress: bool = True, commit: str | None = None,
            timings: dict | None = None, retry: bool = False) -> RunInfo:
    """Shard tasks on the connected Ray cluster; finished shards are written as they complete. `timings`: phases
    the caller measured before (ray.init), recorded with the run's."""
    import ray
    from roblm.progress import progress as bar_for
    plan = plan or RayPlan()
    run_id = run_id or f"{cfg.planner}-{cfg.hash()}"
    t0, created = time.perf_counter(), time.time()
    reused = 0
    if plan.keep_minutes:   # actors an earlier job left, or new ones that outlive this job
        from roblm.eval.config import git_commit
        from roblm.eval.workers import Routed
        key, planner_res, sim_res = cfg.hash(), planner_resources(cfg, plan), simulator_resources(cfg, plan)
        code = commit or git_commit() or ""
        raw_p, rp = kept_actors("planner", {key: cfg}, plan, planner_res, plan.planner_actors, code) \
            if not inline(cfg) else ([], 0)
        raw_s, rs = kept_actors("sim", {key: cfg}, plan, sim_res, plan.simulator_actors, code)
        reused = rp + rs
        prepared = [a.ensure.remote(key, cfg) for a in raw_p + raw_s]
        planners, sims = [Routed(a, key) for a in raw_p], [Routed(a, key) for a in raw_s]
    else:
        # Actors start first: they import and load (the model, the trajectories) while this process cuts the shards.
        planners, sims, planner_res, sim_res = _start_actors(cfg, plan, run_id)
        raw_p, raw_s = planners, sims
        prepared = []
    limit = plan.max_in_flight or 2 * max(len(planners), len(sims))
    try:
        info = prepare_run(cfg, out, run_id, resume, commit, retry=retry)
        t_cut = time.perf_counter() - t0
        ray.get(prepared, timeout=plan.actor_start_timeout)
        starts = actors_ready(raw_s + raw_p, limit, plan.actor_start_timeout)
    except (ray.exceptions.RayActorError, ray.exceptions.GetTimeoutError) as e:
        asked = [(len(planners), "planner", planner_res)] if planners else []
        raise not_started(e, raw_s + raw_p, plan, asked + [(len(sims), "simulator", sim_res)]) from e
    except BaseException:   # a run folder that refuses this run: no actor outlives it (kept ones exit when idle)
        if not plan.keep_minutes:
            _kill(raw_s + raw_p)
        else:
            release_kept(raw_s + raw_p)
        raise
    t1 = time.perf_counter()
    # Shard tasks only orchestrate (they wait on actors), so they hold no CPU.
    task = ray.remote(_ray_shard).options(num_cpus=0, max_retries=plan.retries, retry_exceptions=False)
    todo = iter(info.shards)   # rows read as shards are submitted, let go once written
    pending = next(todo, None)
    running: dict = {}
    bar = bar_for(total=len(info.shards), desc=f"shards ({info.run_id})", enabled=progress)
    first_shard = None
    load = {"planner": [0] * len(planners), "sim": [0] * len(sims)}   # shards in flight per actor
    while pending is not None or running:
        while pending is not None and len(running) < limit:
            (name, rows), pending = pending, next(todo, None)
            # the least loaded actors take the next shard (not actor k mod n): a slow actor holds no one back
            p = min(range(len(planners)), key=lambda i: (load["planner"][i], i)) if planners else None
            m = min(range(len(sims)), key=lambda i: (load["sim"][i], i))
            ref = task.remote(rows, cfg, planners[p] if planners else None, sims[m])
            running[ref] = (name, rows, p, m)
            if p is not None:
                load["planner"][p] += 1
            load["sim"][m] += 1
        ready, _ = ray.wait(list(running), num_returns=1)
        for ref in ready:
            name, rows, p, m = running.pop(ref)
            if p is not None:
                load["planner"][p] -= 1
            load["sim"][m] -= 1
            try:
                result = ray.get(ref)
            except Exception as e:   # retries spent: the shard's samples become error rows, none is lost
                result = [base_row(r, 0, cfg) | error_fields(e, with_traceback=False) for r in rows]
            write_shard(shard_path(info, name), result, info, cfg)
            first_shard = first_shard or round(time.perf_counter() - t0, 2)
            bar.update(1)
    bar.close()
    memory = peak_memory(raw_p, raw_s)
    # start-up apart: until the slowest actor's construction began (placement, a worker process) and its longest
    # construction (imports, the model, the trajectories)
    info.timings = {**(timings or {}), "actors_s": round(t1 - t0, 2), "cut_s": round(t_cut, 2),
                    "actor_wait_s": round(max(0.0, max(r["started"] for r in starts) - created), 2),
                    "actor_init_s": round(max(r["init_s"] for r in starts), 2),
                    "shards_s": round(time.perf_counter() - t1, 2), "first_shard_s": first_shard, **memory,
                    **({"kept_actors": len(raw_s + raw_p), "reused_actors": reused} if plan.keep_minutes else {})}
    if plan.keep_minutes:
        release_kept(raw_s + raw_p)
    finish_run(info, cfg)
    return info
