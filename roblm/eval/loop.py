"""Closed-loop evaluation (`--loop step`): agents act step by step in roblm.env, one row per episode."""
from __future__ import annotations

import time
from pathlib import Path

from roblm.dataset.samples import World
from roblm.env.text_env import EnvOptions, TextEnv, VectorTextEnv, episode_of, failure, limited
from roblm.eval.rows import base_row
from roblm.eval.scoring import score_sample
from roblm.planners.agents.base import Action, History
from roblm.sim.grounding import where

COUNTED = ("prompt_tokens", "completion_tokens", "llm_retries", "llm_cache_hits")

def pose(env) -> list | None:
    """Where the agent stands in roblm's simulator (an ALFWorld game file has no metric pose: None)."""
    sim = getattr(env.game, "sim", None)
    return list(where(sim)) if sim is not None else None


def counters(env) -> tuple:
    """Low-level actions and metres walked in roblm's simulator (None, None in an ALFWorld game file)."""
    sim = getattr(env.game, "sim", None)
    if sim is None:
        return None, None
    low, path = sim.counters()
    return low, round(path, 3)


def env_options(cfg) -> EnvOptions:
    """The environment a run's episodes are played in (its reach, goal rules, context, step limit)."""
    return EnvOptions(cfg.dialect, cfg.reach, cfg.max_steps, cfg.context, cfg.symbols, cfg.goal_rules,
                      cfg.candidate_cap)


class Episodes:
    """A shard's episodes in a simulator worker, kept between rounds: one vector of step-limited environments
    (roblm.env.text_env.VectorTextEnv), each episode's history and trace."""

    def __init__(self, world: World, cfg, rows: list[dict]):
        self.cfg, self.rows = cfg, rows
        opts = env_options(cfg)
        eps = [episode_of(r, opts) for r in rows]
        if cfg.alfworld_data:   # ALFWorld's own game files
            from roblm.env.alfworld_files import GameEnv
            raw = [GameEnv(r["gamefile"], cfg.alfworld_logic) for r in rows]
        else:
            raw = [TextEnv(world, options=opts, episodes=[e]) for e in eps]
        self.vec = VectorTextEnv(envs=[limited(env, cfg.max_steps) for env in raw])
        self.envs = raw
        self.histories: list[History | None] = []
        self.traces: list[list[dict]] = [[] for _ in rows]
        self.ends: list[dict] = [{} for _ in rows]
        self.sim_s = [0.0] * len(rows)
        self.agent_s = [0.0] * len(rows)
        self.counts: list[dict] = [{} for _ in rows]   # an llm agent's tokens, retries and cache hits
        self.start: list[list | None] = [None] * len(rows)
        obs, infos = self.vec.reset()
        for k, (o, info, e) in enumerate(zip(obs, infos, eps)):
            if "error" in info:   # the episode cannot start (its scene): an error row
                self.ends[k] = {"stop_reason": "error", **{c: info[c] for c in ("error", "error_kind", "traceback")}}
                self.histories.append(None)
                continue
            self.sim_s[k] += self.vec.seconds[k]
            self.start[k] = pose(raw[k])
            self.histories.append(History(e.key, opts.dialect, e.goal, [o], admissible=info["admissible_commands"],
                                          plan=e.plan))

    def active(self) -> list[int]:
        return [k for k, h in enumerate(self.histories) if h is not None and not self.ends[k]]

    def apply(self, index: list[int], proposals: list[list[Action]]) -> None:
        """One round: per active episode the first of its proposed actions that applies (tried on its environment
        and taken back), then every episode's action in one step of the vector."""
        actions: list[str | None] = [None] * len(self.rows)
        chosen: dict[int, tuple[Action, int]] = {}
        for k, acts in zip(index, proposals):
            err = next((a.fields for a in acts if a.fields.get("error")), None)
            if err:   # the agent failed on this episode (raised, timed out, answered nothing usable)
                self.ends[k] = {"stop_reason": "error", "error": err["error"], "error_kind": err.get("error_kind"),
                                "traceback": err.get("traceback")}
                continue
            self.agent_s[k] += sum(a.seconds for a in acts[:1])
            t0 = time.perf_counter()
            try:
                chosen[k] = self._first_that_applies(self.envs[k], acts)
            except Exception as ex:   # the environment failed on this action: the episode is an error row
                self.ends[k] = {"stop_reason": "error", **failure(ex)}
                continue
            self.sim_s[k] += time.perf_counter() - t0
            actions[k] = chosen[k][0].text
        obs, _, term, trunc, infos = self.vec.step(actions)
        for k, (a, tried) in chosen.items():
            info = infos[k]
            if "error" in info:
                self.ends[k] = {"stop_reason": "error", **{c: info[c] for c in ("error", "error_kind", "traceback")}}
                continue
            self.sim_s[k] += self.vec.seconds[k]
            h = self.histories[k]
            h.actions.append(a.text)
            h.answers.append(a.raw or a.text)
            h.observations.append(obs[k])
            for c in COUNTED:
                if a.fields.get(c) is not None:
                    self.counts[k][c] = self.counts[k].get(c, 0) + a.fields[c]
            h.admissible = info["admissible_commands"]
            self.traces[k].append({"action": a.text, "thought": a.thought, "read": info["action_read"],
                                   "ok": info["action_ok"], "reason": info["action_reason"], "observation": obs[k],
                                   "candidates": tried, "goal_satisfied": info["goal_conditions"][0],
                                   "pose": pose(self.envs[k])})
            if term[k] or trunc[k]:
                self.ends[k] = {"stop_reason": info["stop_reason"], "info": info}

    @staticmethod
    def _first_that_applies(env, acts: list[Action]) -> tuple[Action, int]:
        """The first action that applies (each tried on the environment and taken back), and how many were
        tried; the first when none does."""
        if len(acts) == 1:
            return acts[0], 1
        snap = env.snapshot()
        for n, a in enumerate(acts, 1):
            ok = env.step(a.text)[4]["action_ok"]
            env.restore(snap)
            if ok:
                return a, n
        return acts[0], len(acts)

    def _llm(self) -> dict:
        o = self.cfg.llm
        return {} if o is None else {"llm_backend": o.llm_backend, "llm_model": o.llm_model,
                                     "prompt_template": Path(self.cfg.agent_template).name}

    def results(self) -> list[dict]:
        """One row per episode (those the agent never ended stopped where they stand)."""
        out = []
        for k, r in enumerate(self.rows):
            row = base_row(r, 0, self.cfg) | self.counts[k] | self._llm()
            end, h, env = self.ends[k], self.histories[k], self.envs[k]
            trace = self.traces[k]
            if h is None or end.get("stop_reason") == "error":
                row |= {"success": False, "stop_reason": "error", "error": end.get("error"),
                        "error_kind": end.get("error_kind"), "traceback": end.get("traceback"),
                        "steps": len(trace), "trace": trace}
                out.append(row)
                continue
            sat, total = env.goal
            read = [t["read"] for t in trace if t["read"] and t["read"] != "done"]
            if self.cfg.dialect == "roblm":
                row |= score_sample(r, " ".join(f"{i}.{s}" for i, s in enumerate(read)))
            else:
                row["generated"] = "; ".join(read)
            won = total > 0 and sat == total
            row |= {"simulated": True, "success": won, "goal_satisfied": sat, "goal_total": total,
                    "goal_fraction": sat / total if total else 0.0, "steps": len(trace),
                    "invalid_actions": sum(not t["ok"] for t in trace), "stop_reason": end.get("stop_reason", ""),
                    "failure_reason": "" if won else end.get("stop_reason", "goal_not_reached"),
                    # (an episode is not a plan: its class is whether the goal was reached)
                    "failure_class": "none" if won else "goal_unmet",
                    "low_actions": counters(env)[0], "path_m": counters(env)[1],
                    "gen_seconds": self.agent_s[k], "sim_seconds": self.sim_s[k], "trace": trace,
                    "start_pose": self.start[k]}
            out.append(row)
        return out


def play(rows: list[dict], sim, agent, call) -> list[dict]:
    """A shard's episodes to their end: each round the agent answers every active episode in one batch, the
    simulator worker carries the actions out (`call(method, *args)` runs a worker's method here or on Ray)."""
    token, index, histories = call(sim.episodes_start, rows)
    while index:
        try:
            proposals = call(agent.propose, histories)
        except Exception as e:   # the agent's worker failed on the batch: its episodes end as error rows
            from roblm.planners.agents.guard import error_action
            proposals = [[error_action("", type(e).__name__, f"{type(e).__name__}: {e}")] for _ in index]
        index, histories = call(sim.episodes_step, token, index, proposals)
    return call(sim.episodes_finish, token)
