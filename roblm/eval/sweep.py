"""Sweeps: many configurations as one job (`jobs/eval.py --sweep FILE.yaml`) sharing actors, samples and scenes;
each configuration writes exactly the run folder it writes alone."""
from __future__ import annotations

import itertools
import json
import logging
import time
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

from roblm import storage
from roblm.errors import UserError

log = logging.getLogger("roblm.sweep")
SWEEP_KEYS = ("name", "base", "runs", "grid")


@dataclass
class SweepEntry:
    """One configuration of a sweep: its config, run id, and the options it sets beyond the sweep's base."""

    cfg: object
    run_id: str
    varies: dict


def expand(doc, source: str) -> tuple[str, dict, list[dict]]:
    """A sweep file's name, `base` and option sets: each of `runs` (default: one, empty) merged over `base`, times
    every combination of `grid` (each key a list of values)."""
    if not isinstance(doc, dict):
        raise UserError(f"--sweep {source}: a YAML mapping with base:, runs: and/or grid: is expected")
    unknown = sorted(set(doc) - set(SWEEP_KEYS))
    if unknown:
        raise UserError(f"--sweep {source}: unknown key(s) {', '.join(unknown)} (it may have {', '.join(SWEEP_KEYS)})")
    base, runs, grid = doc.get("base") or {}, doc.get("runs") or [{}], doc.get("grid") or {}
    if not isinstance(base, dict):
        raise UserError(f"--sweep {source}: base: options as a mapping (name: value), not {type(base).__name__}")
    if not isinstance(runs, list) or not all(isinstance(r, dict) for r in runs):
        raise UserError(f"--sweep {source}: runs: a list of option mappings")
    if not isinstance(grid, dict) or not all(isinstance(v, list) and v for v in grid.values()):
        raise UserError(f"--sweep {source}: grid: a mapping of option -> a non-empty list of values")
    sets = [r | dict(zip(grid, combo)) for r in runs for combo in itertools.product(*grid.values())]
    name = str(doc.get("name") or Path(source).stem)
    return name, base, sets


def planner_group(cfg) -> str | None:
    """Configurations whose planners one pool of actors serves: the same planner loading the same things
    (checkpoints, a class's settings, an LLM's backend and model); None for planners that run inline."""
    from roblm.eval.workers import inline
    if inline(cfg):
        return None
    llm = {k: cfg.llm.get(k) for k in ("llm_backend", "llm_model", "endpoint")} if cfg.llm else {}
    return json.dumps([cfg.planner, cfg.checkpoint, list(cfg.ensemble), cfg.planner_args, llm], sort_keys=True,
                      default=str)


def check_entries(entries: list[SweepEntry], source: str) -> None:
    """Two configurations may not write one run folder."""
    seen: dict[str, int] = {}
    for i, e in enumerate(entries):
        if e.run_id in seen:
            raise UserError(f"--sweep {source}: configurations {seen[e.run_id]} and {i} are the same run "
                            f"({e.run_id}): the same settings, or the same --run-id")
        seen[e.run_id] = i


def _finish(info, cfg, timings: dict) -> None:
    from roblm.eval.run import finish_run
    info.timings = timings
    finish_run(info, cfg)
    log.info("%s: %d rows, written to %s", info.run_id, info.summary["rows"], info.out)


def run_sweep_local(entries: list[SweepEntry], out, resume: bool, progress: bool, retry: bool = False) -> list:
    """Each configuration in this process, one after the other (no Ray)."""
    from roblm.eval.run import run_local
    return [run_local(e.cfg, out, e.run_id, resume, progress=progress, retry=retry) for e in entries]


def run_sweep_ray(entries: list[SweepEntry], out, resume: bool, plan, sweep: str, progress: bool = True,
                  commit: str | None = None, retry: bool = False, timings: dict | None = None) -> list:
    """Every configuration's shards on one set of actors: simulator actors shared by all, a pool of planner actors
    per planner group; the least loaded actors take the next shard, configuration after configuration, and each
    run is finished (metrics, summary) as its last shard is written."""
    import ray

    from roblm.eval.ray_runner import (_kill, _ray_shard, actors_ready, not_started, planner_resources, release_kept,
                                       simulator_resources)
    from roblm.eval.rows import base_row, error_fields
    from roblm.eval.run import prepare_run, shard_path, write_shard
    from roblm.eval.workers import Routed, SweepWorker
    from roblm.progress import progress as bar_for
    t0, created = time.perf_counter(), time.time()
    Actor = ray.remote(SweepWorker)
    opts = dict(max_restarts=plan.retries, max_task_retries=-1)
    cfgs = {e.run_id: e.cfg for e in entries}
    groups: dict[str, dict] = defaultdict(dict)
    for e in entries:
        g = planner_group(e.cfg)
        if g is not None:
            groups[g][e.run_id] = e.cfg
    prepared, reused = [], 0
    if plan.keep_minutes:   # --keep-actors: actors an earlier job left, or new ones that outlive this sweep
        from roblm.eval.config import git_commit
        from roblm.eval.ray_runner import kept_actors
        code = commit or git_commit() or ""
        sims, reused = kept_actors("sim", cfgs, plan, simulator_resources(entries[0].cfg, plan),
                                   plan.simulator_actors, code)
        pools = {}
        for g, m in groups.items():
            pools[g], n = kept_actors("planner", m, plan, planner_resources(next(iter(m.values())), plan),
                                      plan.planner_actors, code)
            reused += n
            prepared += [a.ensure.remote(k, c) for a in pools[g] for k, c in m.items()]
        prepared += [a.ensure.remote(k, c) for a in sims for k, c in cfgs.items()]
    else:
        sims = [Actor.options(name=f"roblm-sim-{sweep}-{i}", **simulator_resources(entries[0].cfg, plan), **opts)
                .remote("sim", cfgs) for i in range(plan.simulator_actors)]
        pools = {g: [Actor.options(name=f"roblm-planner-{sweep}-g{j}-{i}",
                                   **planner_resources(next(iter(m.values())), plan), **opts)
                     .remote("planner", m, plan.generation_threads) for i in range(plan.planner_actors)]
                 for j, (g, m) in enumerate(groups.items())}
    actors = sims + [a for p in pools.values() for a in p]
    # 4 shards in flight per actor (a job alone: 2): consecutive shards of a sweep belong to configurations that
    # load the pools unequally (decoding-heavy, selection-heavy, back and forth), and queued calls keep both fed
    limit = plan.max_in_flight or 4 * max(len(sims), *(len(p) for p in pools.values()), 1)
    try:
        infos = {e.run_id: prepare_run(e.cfg, out, e.run_id, resume, commit, retry=retry) for e in entries}
        ray.get(prepared, timeout=plan.actor_start_timeout)
        starts = actors_ready(actors, limit, plan.actor_start_timeout)
    except (ray.exceptions.RayActorError, ray.exceptions.GetTimeoutError) as e:
        sim_res = simulator_resources(entries[0].cfg, plan)
        asked = [(len(p), "planner", planner_resources(next(iter(groups[g].values())), plan))
                 for g, p in pools.items()]
        raise not_started(e, actors, plan, asked + [(len(sims), "simulator", sim_res)]) from e
    except BaseException:   # no actor outlives a sweep that cannot start (kept ones exit when idle)
        if plan.keep_minutes:
            release_kept(actors)
        else:
            _kill(actors)
        raise
    t1 = time.perf_counter()
    shared = {**(timings or {}), "actors_s": round(t1 - t0, 2),
              "actor_wait_s": round(max(0.0, max(r["started"] for r in starts) - created), 2),
              "actor_init_s": round(max(r["init_s"] for r in starts), 2), "sweep": sweep,
              **({"kept_actors": len(actors), "reused_actors": reused} if plan.keep_minutes else {})}
    task = ray.remote(_ray_shard).options(num_cpus=0, max_retries=plan.retries, retry_exceptions=False)
    # configuration after configuration, each run's rows read as its shards are submitted
    todo = ((e.run_id, name, rows) for e in entries for name, rows in infos[e.run_id].shards)
    pending = next(todo, None)
    left = {e.run_id: len(infos[e.run_id].shards) for e in entries}
    for rid in [r for r, n in left.items() if n == 0]:   # resumed and already complete
        _finish(infos[rid], cfgs[rid], shared | {"shards_s": 0.0})
    load = {id(a): 0 for a in actors}
    bar = bar_for(total=sum(left.values()), desc=f"sweep {sweep} ({len(entries)} runs)", enabled=progress)
    running: dict = {}
    begun: dict[str, float] = {}
    while pending is not None or running:
        while pending is not None and len(running) < limit:
            (rid, name, rows), pending = pending, next(todo, None)
            cfg = cfgs[rid]
            pool = pools.get(planner_group(cfg), [])
            p = min(pool, key=lambda a: load[id(a)]) if pool else None
            m = min(sims, key=lambda a: load[id(a)])
            ref = task.remote(rows, cfg, Routed(p, rid) if p is not None else None, Routed(m, rid))
            running[ref] = (rid, name, rows, p, m)
            begun.setdefault(rid, time.perf_counter())
            for a in (p, m):
                if a is not None:
                    load[id(a)] += 1
        ready, _ = ray.wait(list(running), num_returns=1)
        for ref in ready:
            rid, name, rows, p, m = running.pop(ref)
            for a in (p, m):
                if a is not None:
                    load[id(a)] -= 1
            try:
                result = ray.get(ref)
            except Exception as e:   # retries spent: the shard's samples become error rows, none is lost
                result = [base_row(r, 0, cfgs[rid]) | error_fields(e, with_traceback=False) for r in rows]
            write_shard(shard_path(infos[rid], name), result, infos[rid], cfgs[rid])
            bar.update(1)
            left[rid] -= 1
            if left[rid] == 0:
                _finish(infos[rid], cfgs[rid], shared | {"shards_s": round(time.perf_counter() - begun[rid], 2)})
    bar.close()
    if plan.keep_minutes:
        release_kept(actors)
    else:
        _kill(actors)
    return [infos[e.run_id] for e in entries]


def write_index(sweep_dir, name: str, entries: list[SweepEntry], infos: list, seconds: float) -> dict:
    """sweep.json and sweep.md: a line per configuration (what it varies, its run folder, micro and macro success
    and exact match with their 95% intervals over all its rows), read by `roblm report` and `roblm compare`."""
    from roblm.eval.summary import intervals, scored, summary_rows
    lines = []
    for e, info in zip(entries, infos):
        df = scored(summary_rows(info.out))
        iv = intervals(df[df.task_type.notna()])
        figure = lambda kind, c: iv[kind].get(c)   # noqa: E731
        lines.append({"run_id": e.run_id, "run_dir": str(info.out), "config_hash": info.config_hash, "varies": e.varies,
                      "rows": int(len(df)), "errors": int(df.is_error.sum()),
                      **{f"{kind}_{short}": figure(kind, c) for kind in ("micro", "macro")
                         for short, c in (("success", "success"), ("exact_match", "full_acc"))}})
    index = {"sweep": name, "configurations": len(entries), "seconds": round(seconds, 1), "runs": lines}
    storage.make_dirs(sweep_dir)
    storage.write_bytes(storage.join(sweep_dir, "sweep.json"), json.dumps(index, indent=2, default=str).encode())
    storage.write_bytes(storage.join(sweep_dir, "sweep.md"), render_index(index).encode())
    return index


def render_index(index: dict) -> str:
    def cell(v) -> str:
        return "-" if not v else f"{v['value']:.3f} [{v['ci95'][0]:.3f}, {v['ci95'][1]:.3f}]"
    out = [f"# Sweep {index['sweep']}: {index['configurations']} configurations, {index['seconds']} s", "",
           "| run | varies | rows | errors | success (micro) | success (macro) | exact match (micro) | exact match (macro) |",
           "|---|---|---|---|---|---|---|---|"]
    for r in index["runs"]:
        varies = ", ".join(f"{k}={v}" for k, v in r["varies"].items()) or "-"
        out.append(f"| `{r['run_id']}` | {varies} | {r['rows']} | {r['errors']} | {cell(r['micro_success'])} | "
                   f"{cell(r['macro_success'])} | {cell(r['micro_exact_match'])} | {cell(r['macro_exact_match'])} |")
    return "\n".join(out) + "\n"


def run_dirs(paths: list[str]) -> list[str]:
    """Run folders, where a sweep folder (with sweep.json) stands for its runs, in its order."""
    out = []
    for p in paths:
        index = storage.join(p, "sweep.json")
        if storage.is_file(index):
            out += [r["run_dir"] for r in json.loads(storage.read_bytes(index))["runs"]]
        else:
            out.append(p)
    return out
