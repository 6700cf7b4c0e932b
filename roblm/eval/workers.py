"""The two kinds of worker a run has (Ray actors' classes, used as plain objects without Ray): planners and
simulators. Each works on one batch of sample rows and is tested so, without Ray."""
from __future__ import annotations

import time
from collections import OrderedDict
from dataclasses import replace

from roblm.dataset.samples import World, splits_domain
from roblm.eval.rows import base_row, error_fields, per_text
from roblm.eval.scoring import (SymbolicBackend, check_plan_length, first_failure, score_sample, select_feasible,
                                simulate_sample)
from roblm.planners import is_external, make_planner, planner_class
from roblm.planners.base import Planned
from roblm.planners.guard import GuardedPlanner


def peak_rss_mb() -> float:
    """This process's peak resident memory so far, in MiB (Linux counts ru_maxrss in KiB)."""
    import resource
    return round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1)


class _Memory:
    def peak_memory(self) -> float:
        """The actor's peak resident memory so far, MiB (recorded with the run's timings)."""
        return peak_rss_mb()


def world_for(cfg) -> World | None:
    """ALFRED's trajectories and scenes of the run (none for ALFWorld's game files, which hold their own)."""
    if getattr(cfg, "alfworld_data", None):
        return None
    return World(cfg.alfred, cfg.layouts, cfg.data, cfg.splits, cfg.object_types)


def kind_class(cfg):
    """The planner class, or with --loop step the agent class, a run's --planner names."""
    if cfg.loop == "step":
        from roblm.planners.agents import agent_class
        return agent_class(cfg.planner)
    return planner_class(cfg.planner)


def needs_world(cfg) -> bool:
    return kind_class(cfg).needs_world(cfg)


def wants_world(cfg) -> bool:
    """A simulation worker reads ALFRED's scenes (`world_for`)."""
    return cfg.simulate or (inline(cfg) and needs_world(cfg))


def inline(cfg) -> bool:
    """Planners (and agents) cheap enough to run beside the simulator (the expert) need no pool of their own."""
    return kind_class(cfg).inline


def guarded_agent(cfg, world: World | None):
    from roblm.planners.agents import make_agent
    from roblm.planners.agents.guard import GuardedAgent
    return GuardedAgent(make_agent(cfg, world), cfg.planner, cfg.planner_timeout, cfg.num_samples)


def guarded(cfg, planner) -> GuardedPlanner:
    """Whatever the planner does with a batch, one answer per sample comes back (--planner-timeout per call); a
    planner from outside has its answers mapped onto the plan grammar, whatever their form."""
    words = (lambda: splits_domain(cfg.data, cfg.splits) if cfg.data else frozenset()) if is_external(cfg.planner) else None
    return GuardedPlanner(planner, cfg.planner, cfg.planner_timeout, words)


class PlannerWorker(_Memory):
    """A planner of the run's kind (model loaded, or trajectories and scenes cached): a Ray actor's class."""

    def __init__(self, cfg, threads: int | None = None, world: World | None = None):
        self.started = time.time()
        if cfg.loop == "step":   # an agent: a batch of episode histories in, actions out
            self.agent = guarded_agent(cfg, world or (world_for(cfg) if needs_world(cfg) else None))
            self.init_seconds = time.time() - self.started
            return
        if cfg.planner == "roblm":
            from roblm.planners.lm.planner import RobLMPlanner
            planner = RobLMPlanner(cfg, threads=threads)
        else:
            planner = make_planner(cfg, world or (world_for(cfg) if needs_world(cfg) else None))
        self.planner = guarded(cfg, planner)
        self.planner.prepare()
        self.init_seconds = time.time() - self.started

    def ready(self) -> dict:
        """When construction began (wall clock) and how long it took: the actor's part of a run's start-up."""
        return {"started": self.started, "init_s": self.init_seconds}

    def plan(self, rows: list[dict]) -> list[Planned]:
        return self.planner.plan(rows)

    def propose(self, histories: list) -> list[list]:
        """--loop step: per episode history, the agent's actions (an error action where it failed)."""
        return self.agent.propose(histories)

    def continue_plans(self, rows: list[dict], prefixes: list[str], bans: list) -> tuple[list[str], float]:
        return self.planner.continue_plans(rows, prefixes, bans)

    def more_candidates(self, rows: list[dict]) -> list[Planned]:
        return self.planner.more_candidates(rows)


# Executable-step counts of plans executed in this process, per sample scene (SimulationWorker._executed): a
# sweep's configurations that select among the same candidates (greedy first with and without replanning)
# execute each once.
_EXECUTED: OrderedDict = OrderedDict()
EXECUTED_KEPT = 8192   # scenes


class SimulationWorker(_Memory):
    """Keeps trajectories and scenes of the splits cached; scores and executes plans (a Ray actor's class)."""

    def __init__(self, cfg, world: World | None = None):
        self.started = time.time()
        self.cfg = cfg
        self.world = world or (world_for(cfg) if wants_world(cfg) else None)
        self.backend = SymbolicBackend(cfg.reach)
        self._planner = None
        if cfg.simulator == "thor":   # starts THOR once per actor; ThorUnavailable names the cause if it cannot
            from roblm.sim.thor import ThorBackend
            self.backend = ThorBackend(cfg.thor)
        if self.world is not None:
            self.floor_plans_ready()
        self.init_seconds = time.time() - self.started

    def floor_plans_ready(self) -> int:
        """The floor plans of the run's samples (the first --max-samples of each prepared split): each one's layout
        read and navigation graph built, once per process at start-up (as a model is loaded), not in the first
        shard that reaches it. How many were built (none without prepared data)."""
        from roblm.sim.navigation import navigator
        built = 0
        for fp in self._run_floor_plans():
            try:
                navigator(fp, self.world.builder.grid(fp))
                built += 1
            except Exception:   # a floor plan that cannot be read: its samples' rows say why, when they reach it
                continue
        return built

    def _run_floor_plans(self) -> list[str]:
        # from the prepared samples' column: the trajectories themselves are parsed only when a sample needs one
        if not self.cfg.data or self.cfg.per_trajectory:
            return []
        from roblm import storage
        plans: set = set()
        for s in self.cfg.splits:
            try:
                f = storage.parquet_file(f"{storage.local(self.cfg.data)}/{s}.parquet")
                col = f.read(["floor_plan"])["floor_plan"]
            except Exception:   # a split that cannot be read is the run's error to report (plan_shards), not this
                continue
            plans.update(col.to_pylist()[:self.cfg.max_samples or None])
        return sorted(p for p in plans if p)

    def ready(self) -> dict:
        """Once the actor is constructed (a THOR actor has started its controller): when construction began and
        how long it took."""
        return {"started": self.started, "init_s": self.init_seconds}

    # --- --loop step: a shard's episodes, kept here between rounds ---------------------------------------------
    def episodes_start(self, rows: list[dict]) -> tuple[str, list[int], list]:
        """A shard's episodes started: a token for the later calls, and the active ones' indices and histories."""
        import uuid
        from roblm.eval.loop import Episodes
        token = uuid.uuid4().hex
        self._episodes = getattr(self, "_episodes", {})
        self._episodes[token] = eps = Episodes(self.world, self.cfg, rows)
        index = eps.active()
        return token, index, [eps.histories[k] for k in index]

    def episodes_step(self, token: str, index: list[int], proposals: list[list]) -> tuple[list[int], list]:
        """One round: the agent's actions carried out; the episodes still active, and their histories."""
        eps = self._episodes[token]
        eps.apply(index, proposals)
        index = eps.active()
        return index, [eps.histories[k] for k in index]

    def episodes_finish(self, token: str) -> list[dict]:
        """One row per episode; the shard's episodes dropped."""
        return self._episodes.pop(token).results()

    def play_episodes(self, rows: list[dict]) -> list[dict]:
        """An inline agent (expert, random) playing a shard's episodes here, round by round."""
        if self._planner is None:
            self._planner = guarded_agent(self.cfg, self.world)
        from roblm.eval.loop import play
        return play(rows, self, self._planner, lambda f, *a: f(*a))

    def plan_and_score(self, rows: list[dict]) -> list[dict]:
        """For planners that run beside the simulator (`inline`)."""
        if self._planner is None:
            self._planner = guarded(self.cfg, make_planner(self.cfg, self.world))
        planned = self._planner.plan(rows)
        if self.cfg.select == "feasible":   # a plans file's candidates
            planned = self.select(rows, planned)
        return self.score(rows, planned)

    def select(self, rows: list[dict], planned: list[Planned]) -> list[Planned]:
        """--select feasible: per sample the candidate chosen by executing each (never checking the goal); a
        sample whose selection fails keeps its error in `fields` and becomes an error row."""
        out = []
        for r, p in zip(rows, planned):
            if not p.texts or (len(p.texts) < 2 and not self.cfg.greedy_first):
                out.append(p)
                continue
            t0 = time.perf_counter()
            try:
                for text in p.texts:
                    check_plan_length(text, self.cfg.max_plan_steps)
                # a second selection (--greedy-first) has the leading candidates' counts from the first, and
                # plans this process executed in the same scene (another configuration's) are not executed again
                seen = self._executed(r)
                known = {**{t: seen[t] for t in p.texts if t in seen},
                         **dict(zip(p.texts, p.fields.get("candidate_steps_ok") or []))}
                rank, oks, feasible = select_feasible(self.world.scene(r["split"], r["trial_id"]),
                                                      self.world.trajectory(r["split"], r["trial_id"]), p.texts,
                                                      self.cfg.candidate_cap, self.backend, known)
                seen.update(zip(p.texts, oks))
            except Exception as e:  # the sample stays a row: an error row
                out.append(replace(p, texts=[], fields=p.fields | error_fields(e)))
                continue
            # one row per sample: its planner time is that of all its candidates
            chosen = {c: [v[rank]] for c, v in (p.fields.get("per_text") or {}).items()}
            out.append(replace(p, texts=[p.texts[rank]], seconds=p.seconds * len(p.texts), fields=p.fields | {
                "per_text": chosen,
                "candidates": len(p.texts), "chosen_rank": rank, "candidate_steps_ok": oks, "chosen_feasible": feasible,
                "select_seconds": p.fields.get("select_seconds", 0.0) + time.perf_counter() - t0}))
        return out

    def _executed(self, r: dict) -> dict:
        """Executable-step counts of the plans this process executed from the start of a sample's scene, by
        everything a count depends on (the world's inputs, the trajectory, the candidate cap, the reach rule); the
        symbolic simulator only: a count is a pure function of those."""
        if not isinstance(self.backend, SymbolicBackend):
            return {}
        c = self.cfg
        key = (c.alfred, c.layouts, c.data, tuple(c.splits), c.object_types, c.candidate_cap, c.reach, r["split"],
               r["trial_id"])
        if key not in _EXECUTED:
            _EXECUTED[key] = {}
            while len(_EXECUTED) > EXECUTED_KEPT:
                _EXECUTED.popitem(last=False)
        return _EXECUTED[key]

    def first_failures(self, rows: list[dict], texts: list[str], executed: list[list[dict]]) -> list[dict | None]:
        """Replanning: per sample, the first step of its plan that fails after the steps carried out (see
        `first_failure`), or None; an error becomes {"error": ...} and ends that sample's replanning."""
        out = []
        for r, text, done in zip(rows, texts, executed):
            try:
                out.append(first_failure(self.world.scene(r["split"], r["trial_id"]),
                                         self.world.trajectory(r["split"], r["trial_id"]), text, done,
                                         self.cfg.candidate_cap, self.backend))
            except Exception as e:   # that sample's replanning ends in an error row naming it
                out.append(error_fields(e))
        return out

    def score(self, rows: list[dict], planned: list[Planned]) -> list[dict]:
        """One result row per (sample row, generated plan); failures become rows with `error` set."""
        out = []
        for r, p in zip(rows, planned):
            if p.fields.get("error"):   # its planner, selection or replanning failed: the sample is an error row
                out.append(base_row(r, 0, self.cfg) | {"gen_seconds": p.seconds} | per_text(p.fields, 0))
                continue
            for k, text in enumerate(p.texts or [""]):
                row = base_row(r, k, self.cfg) | {"gen_seconds": p.seconds} | per_text(p.fields, k)
                try:
                    check_plan_length(text, self.cfg.max_plan_steps)
                    row |= score_sample(r, text)
                    if p.failure:   # no plan to execute: a failure, not an error
                        row |= {"success": False, "goal_fraction": 0.0, "failure_reason": p.failure}
                    elif self.cfg.simulate:
                        traj = self.world.trajectory(r["split"], r["trial_id"])
                        row |= simulate_sample(self.world.scene(r["split"], r["trial_id"]), traj, text, r["plan"],
                                               self.cfg.candidate_cap, self.backend, p.step_ids, p.executed,
                                               self.cfg.goal_rules)
                except Exception as e:  # a sample that fails is an error row, never a lost sample
                    row |= error_fields(e)
                out.append(row)
        return out


class SweepWorker(_Memory):
    """The workers of several configurations in one actor (a sweep's, or actors kept warm between jobs): each
    configuration keeps its own planner or simulator worker, while what they load is loaded once: the trajectories
    and scenes (one World per data, layouts and splits) and a RobLM checkpoint
    (roblm.planners.lm.planner.loaded_model). With `idle_s`, the process exits after that long without a call
    (an actor kept alive after its job, `--keep-actors`). A Ray actor's class."""

    def __init__(self, kind: str, cfgs: dict, threads: int | None = None, idle_s: float = 0.0):
        self.started = time.time()
        self.kind, self.threads, self.worlds, self.workers = kind, threads, {}, {}
        self.last_call, self.busy, self.held, self.idle_s = time.time(), 0, 0, idle_s
        for key, cfg in cfgs.items():
            self.ensure(key, cfg)
        self.init_seconds = time.time() - self.started
        if idle_s > 0:
            import threading
            threading.Thread(target=self._exit_when_idle, daemon=True).start()

    def _world(self, cfg) -> World:
        key = (cfg.alfred, cfg.layouts, cfg.data, tuple(cfg.splits), cfg.object_types)
        if key not in self.worlds:
            self.worlds[key] = world_for(cfg)
        return self.worlds[key]

    def _exit_when_idle(self) -> None:
        import os
        # a call that takes long is no idleness, nor is a job holding the actor (up to an hour without a call:
        # a driver that died holding it); the idle time is the last job's (hold)
        while self.busy or time.time() - self.last_call < (self.idle_s if not self.held else max(self.idle_s, 3600.0)):
            time.sleep(min(1.0, self.idle_s / 4))
        os._exit(0)   # a detached actor's process: Ray sees it gone, and does not restart it

    def ensure(self, key: str, cfg) -> float:
        """Configuration `key`'s worker, made if this actor has none yet; the seconds that took."""
        t0 = time.time()
        self.busy += 1
        try:
            if key not in self.workers:
                if self.kind == "planner":
                    self.workers[key] = PlannerWorker(cfg, self.threads, self._world(cfg) if needs_world(cfg) else None)
                else:
                    self.workers[key] = SimulationWorker(cfg, self._world(cfg) if wants_world(cfg) else None)
        finally:
            self.busy -= 1
            self.last_call = time.time()
        return time.time() - t0

    def ready(self) -> dict:
        return {"started": self.started, "init_s": self.init_seconds}

    def kind_name(self) -> str:
        return self.kind

    def hold(self, idle_s: float | None = None) -> None:
        """A job uses this actor: it does not exit for idleness until the job lets it go, then after this job's
        idle time (its --keep-actors)."""
        self.held += 1
        if idle_s:
            self.idle_s = idle_s
        self.last_call = time.time()

    def release(self) -> None:
        self.held = max(0, self.held - 1)
        self.last_call = time.time()

    def call(self, key: str, method, *args):
        """`method` (a worker class's own, `SimulationWorker.score`) on configuration `key`'s worker."""
        self.busy += 1
        try:
            return method(self.workers[key], *args)
        finally:
            self.busy -= 1
            self.last_call = time.time()


class _Remote:
    """`routed.score.remote(rows, planned)`: SweepWorker.call on the actor, for one configuration's worker."""

    def __init__(self, actor, key: str, method):
        self.actor, self.key, self.method = actor, key, method

    def remote(self, *args):
        return self.actor.call.remote(self.key, self.method, *args)


class Routed:
    """One configuration's view of a SweepWorker actor: the methods of the worker classes process_shard calls (a
    planner actor's PlannerWorker, a simulator actor's SimulationWorker), each `.remote(...)` as a Ray actor's."""

    def __init__(self, actor, key: str):
        self.actor, self.key = actor, key

    def _on(self, method) -> _Remote:
        return _Remote(self.actor, self.key, method)

    plan = property(lambda self: self._on(PlannerWorker.plan))
    more_candidates = property(lambda self: self._on(PlannerWorker.more_candidates))
    continue_plans = property(lambda self: self._on(PlannerWorker.continue_plans))
    propose = property(lambda self: self._on(PlannerWorker.propose))
    plan_and_score = property(lambda self: self._on(SimulationWorker.plan_and_score))
    episodes_start = property(lambda self: self._on(SimulationWorker.episodes_start))
    episodes_step = property(lambda self: self._on(SimulationWorker.episodes_step))
    episodes_finish = property(lambda self: self._on(SimulationWorker.episodes_finish))
    play_episodes = property(lambda self: self._on(SimulationWorker.play_episodes))
    select = property(lambda self: self._on(SimulationWorker.select))
    first_failures = property(lambda self: self._on(SimulationWorker.first_failures))
    score = property(lambda self: self._on(SimulationWorker.score))
