"""The one executor: every run's shards (samples, or games for agents) on a set of workers, in this process or on
Ray, each shard's rows written as it comes back and each run finished (metrics, summary) as its last shard is
written. A single run, a sweep, plan and step mode all go through `execute`; what differs is the workers
(`LocalWorkers` here, `roblm.eval.ray_runner.RayWorkers` on Ray)."""
from __future__ import annotations

import logging
import time
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path

from roblm.eval.config import EvalConfig
from roblm.eval.rows import base_row, error_fields
from roblm.eval.run import RunInfo, finish_run, prepare_run, process_shard, shard_path, write_shard
from roblm.eval.workers import PlannerWorker, SimulationWorker, inline, needs_world, peak_rss_mb, world_for

log = logging.getLogger("roblm.executor")


@dataclass
class RunEntry:
    """One configuration a job runs: its config, its run id, and the options it sets beyond a sweep's base."""

    cfg: EvalConfig
    run_id: str
    varies: dict = field(default_factory=dict)


def execute(entries: list[RunEntry], out, workers, resume: bool = False, retry: bool = False, progress: bool = True,
            name: str | None = None, commit: str | None = None, timings: dict | None = None) -> list[RunInfo]:
    """Every entry's run folder prepared (a refused one stops the job before any work), then their shards on
    `workers`, configuration after configuration, at most `workers.limit` in flight; `timings`: phases measured
    before (ray.init)."""
    t0 = time.perf_counter()
    infos = [prepare_run(e.cfg, out, e.run_id, resume, commit, world=workers.world(e.cfg), retry=retry)
             for e in entries]
    shared = {**(timings or {}), **workers.started(time.perf_counter() - t0)}
    ShardLoop([e.cfg for e in entries], infos, workers, shared).run(name or infos[0].run_id, progress)
    return infos


class ShardLoop:
    """The shards of every run in flight on the workers; a shard whose worker was lost (its retries spent) becomes
    error rows, none is lost; each run finished as its last shard is written."""

    def __init__(self, cfgs: list[EvalConfig], infos: list[RunInfo], workers, shared: dict):
        self.cfgs, self.infos, self.workers, self.shared = cfgs, infos, workers, shared
        # configuration after configuration, each run's rows read as its shards are submitted, let go once written
        self.todo = ((i, shard, rows) for i, info in enumerate(infos) for shard, rows in info.shards)
        self.pending = next(self.todo, None)
        self.left = [len(info.shards) for info in infos]
        self.begun, self.first, self.running = {}, {}, {}
        self.t0 = time.perf_counter()

    def run(self, name: str, progress: bool) -> None:
        from roblm.progress import progress as bar_for
        for i in [i for i, n in enumerate(self.left) if n == 0]:   # resumed and already complete
            self.finish(i)
        desc = f"shards ({name})" if len(self.infos) == 1 else f"sweep {name} ({len(self.infos)} runs)"
        bar = bar_for(total=sum(self.left), desc=desc, enabled=progress)
        while self.pending is not None or self.running:
            while self.pending is not None and len(self.running) < self.workers.limit:
                (i, shard, rows), self.pending = self.pending, next(self.todo, None)
                self.begun.setdefault(i, time.perf_counter())   # (before: here a shard runs inside submit)
                self.running[self.workers.submit(self.infos[i].run_id, self.cfgs[i], rows)] = (i, shard, rows)
            for handle in self.workers.ready(list(self.running)):
                self.collect(handle)
                bar.update(1)
        bar.close()

    def collect(self, handle) -> None:
        i, shard, rows = self.running.pop(handle)
        try:
            result = self.workers.result(handle)
        except self.workers.lost as e:   # the worker was lost and its retries spent: its samples become error rows
            result = [base_row(r, 0, self.cfgs[i]) | error_fields(e, with_traceback=False) for r in rows]
        write_shard(shard_path(self.infos[i], shard), result, self.infos[i], self.cfgs[i])
        self.first.setdefault(i, round(time.perf_counter() - self.t0, 2))
        self.left[i] -= 1
        if self.left[i] == 0:
            self.finish(i)

    def finish(self, i: int) -> None:
        # the workers' peak memory once nothing is queued on them (asking earlier would stall the other runs' shards)
        memory = self.workers.memory() if self.pending is None and not self.running else {}
        now, info = time.perf_counter(), self.infos[i]
        info.timings = self.shared | {"shards_s": round(now - self.begun.get(i, now), 2),
                                      "first_shard_s": self.first.get(i), **memory}
        finish_run(info, self.cfgs[i])
        log.info("%s: %d rows, written to %s", info.run_id, info.summary["rows"], info.out)


_FORKED: dict = {}   # what forked processes inherit (not pickled): the configuration and its loaded workers


def _forked_shard(rows):
    return process_shard(rows, _FORKED["cfg"], _FORKED["planner"], _FORKED["sim"])


class LocalWorkers:
    """A configuration's simulation and planner workers in this process, loaded once per configuration; with
    `processes` > 1, a job of one configuration forks that many processes that share what was loaded (not for the
    RobLM planner: its model runs on threads). Nothing is lost here but by a bug, which stops the job."""

    lost: tuple = ()

    def __init__(self, processes: int = 1):
        self.processes, self.made, self.pool, self.done = processes, {}, None, {}
        self.limit = 1

    def world(self, cfg: EvalConfig):
        key = id(cfg)
        if key not in self.made:
            t = time.perf_counter()
            world = world_for(cfg) if cfg.simulate or needs_world(cfg) or cfg.per_trajectory else None
            self.made[key] = (world, SimulationWorker(cfg, world),
                              None if inline(cfg) else PlannerWorker(cfg, world=world), time.perf_counter() - t)
        return self.made[key][0]

    def started(self, seconds: float) -> dict:
        return {"load_s": round(seconds, 2)}

    def submit(self, rid: str, cfg: EvalConfig, rows: list[dict]):
        _, sim, planner, _ = self.made[id(cfg)]
        if self.processes > 1 and cfg.planner != "roblm" and len(self.made) == 1:
            if self.pool is None:
                import multiprocessing as mp
                _FORKED.update(cfg=cfg, planner=planner, sim=sim)
                self.pool = ProcessPoolExecutor(self.processes, mp_context=mp.get_context("fork"))
                self.limit = 2 * self.processes
            return self.pool.submit(_forked_shard, rows)
        handle = object()
        self.done[handle] = process_shard(rows, cfg, planner, sim)
        return handle

    def ready(self, handles: list) -> list:
        now = [h for h in handles if h in self.done]
        if now:
            return now
        finished, _ = wait([h for h in handles if isinstance(h, Future)], return_when=FIRST_COMPLETED)
        return [h for h in handles if h in finished]   # (in submission order: shards written as they were cut)

    def result(self, handle) -> list[dict]:
        return self.done.pop(handle) if handle in self.done else handle.result()

    def memory(self) -> dict:
        return {"peak_rss_mb": {"driver": peak_rss_mb()}}

    def close(self) -> None:
        if self.pool is not None:
            self.pool.shutdown()
            self.pool = None
            _FORKED.clear()


def run_local(cfg: EvalConfig, out: str | Path, run_id: str | None = None, resume: bool = False, workers: int = 1,
              progress: bool = False, retry: bool = False) -> RunInfo:
    """One configuration in this process (no Ray); `workers` > 1 forks processes that share the loaded
    trajectories and scenes."""
    return run_all_local([RunEntry(cfg, run_id)], out, resume, progress, retry, workers)[0]


def run_all_local(entries: list[RunEntry], out, resume: bool = False, progress: bool = False, retry: bool = False,
                  processes: int = 1) -> list[RunInfo]:
    """A job's configurations in this process, one after the other, through the one executor."""
    workers = LocalWorkers(processes)
    try:
        return execute(entries, out, workers, resume, retry, progress)
    finally:
        workers.close()
