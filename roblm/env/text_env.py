"""ALFRED episodes as a Gymnasium text environment, one or a batch stepped together."""
from __future__ import annotations

import json
import string
import time
import traceback
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from roblm.dataset.graph2nl import CONTEXT_MODES
from roblm.dataset.samples import World, context_column
from roblm.env.alfworld_dialect import AlfworldGame
from roblm.env.game import Episode, Game
from roblm.env.roblm_dialect import RoblmGame
from roblm.options import OptionError
from roblm.sim.goals import GOAL_RULES, goal_conditions
from roblm.sim.grounding import DEFAULT_CANDIDATE_CAP
from roblm.sim.reach import REACH_MODES
from roblm.sim.symbolic import SymbolicSimulator

DIALECTS: dict[str, type[Game]] = {"roblm": RoblmGame, "alfworld": AlfworldGame}
DIALECT_REACH = {"roblm": "visible", "alfworld": "location"}   # alfworld: ALFWorld's PDDL locations only
_TEXT = gym.spaces.Text(max_length=1 << 20, charset=string.printable)


@dataclass
class EnvOptions:
    """How episodes are played: the dialect, the reach rule, the step limit, what the first observation tells."""

    dialect: str = "roblm"
    reach: str = ""                 # "": the dialect's own (roblm: visible, alfworld: location)
    max_steps: int = 50
    context: str = "none"           # roblm dialect: the Graph2NL context of the first observation
    symbols: bool = False
    goal_rules: str = "alfred"
    candidate_cap: int = DEFAULT_CANDIDATE_CAP

    def __post_init__(self):
        if self.dialect in DIALECTS:
            self.reach = self.reach or DIALECT_REACH.get(self.dialect, "visible")
        for name, value, allowed in (("dialect", self.dialect, tuple(DIALECTS)), ("reach", self.reach, REACH_MODES),
                                     ("context", self.context, CONTEXT_MODES), ("goal_rules", self.goal_rules,
                                                                                GOAL_RULES)):
            if value not in allowed:
                raise OptionError(f"--{name.replace('_', '-')} must be one of {', '.join(allowed)}, not {value!r}")
        if self.dialect == "alfworld" and self.reach != "location":
            raise OptionError("the alfworld dialect acts where ALFWorld does, at PDDL locations: --reach location")
        if self.max_steps < 1:
            raise OptionError(f"--max-steps must be at least 1, not {self.max_steps}")


def episode_of(row: dict, opts: EnvOptions) -> Episode:
    """A prepared sample row as an episode (its annotation's goal, the chosen context)."""
    col = context_column(opts.context, opts.symbols)
    pddl = row.get("pddl_params")
    return Episode(row["split"], row["trial_id"], int(row.get("annotation", 0)), row["goal"],
                   row.get(col, "") if col else "", row.get("plan", ""), row.get("task_type", ""),
                   json.loads(pddl) if isinstance(pddl, str) else dict(pddl or {}))


class TextEnv(gym.Env):
    """One ALFRED episode at a time over roblm's symbolic simulator (`reset(options={"episode": i})`)."""

    metadata = {"render_modes": ["ansi"]}

    def __init__(self, world: World, rows: list[dict] = (), options: EnvOptions | None = None,
                 episodes: list[Episode] | None = None):
        self.world, self.opts = world, options or EnvOptions()
        self.episodes = episodes if episodes is not None else [episode_of(r, self.opts) for r in rows]
        self.observation_space = _TEXT
        self.action_space = _TEXT
        self.game: Game | None = None
        self.steps = 0
        self.last = ""

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[str, dict]:
        super().reset(seed=seed)
        options = options or {}
        i = options.get("episode")
        if i is None:
            i = int(self.np_random.integers(len(self.episodes)))
        if not 0 <= i < len(self.episodes):
            raise IndexError(f"episode {i} is not one of the {len(self.episodes)} episodes")
        e = self.episode = self.episodes[i]
        traj = self.world.trajectory(e.split, e.trial_id)
        sim = SymbolicSimulator(self.world.scene(e.split, e.trial_id), self.opts.reach)
        self.game = DIALECTS[self.opts.dialect](sim, e, traj, self.opts.candidate_cap, self.opts.goal_rules)
        self.steps, self.ended = 0, False
        self.last = self.game.intro()
        return self.last, self._info(None)

    def _goal(self) -> tuple[int, int]:
        e = self.episode
        g = goal_conditions(self.game.sim, e.task_type, e.pddl, self.opts.goal_rules)
        return g.satisfied, g.total

    def _info(self, outcome) -> dict:
        # an action that did not apply left the state as it was, and a walk moves no object: the goal conditions
        # stay (but for a look-at goal, whose lamp must be in view from where the agent stands)
        if outcome is None or outcome.ok and (not outcome.moved_only or
                                              self.episode.task_type == "look_at_obj_in_light"):
            self.goal = self._goal()
        sat, total = self.goal
        info = {"admissible_commands": self.game.admissible(), "goal_conditions": (sat, total),
                "won": total > 0 and sat == total, "steps": self.steps, "episode": self.episode.key}
        if outcome is not None:
            info |= {"action_read": outcome.read, "action_ok": outcome.ok, "action_reason": outcome.reason}
        return info

    def step(self, action: str) -> tuple[str, float, bool, bool, dict]:
        if self.game is None or self.ended:
            raise RuntimeError("step() after the episode ended: call reset()")
        self.steps += 1
        outcome = self.game.step(str(action))
        info = self._info(outcome)
        terminated = info["won"] or outcome.done
        # (the step limit is a wrapper's, `limited`: Gymnasium's TimeLimit, as `gymnasium.make` adds it)
        info["stop_reason"] = ("goal" if info["won"] else "done") if terminated else ""
        self.ended = terminated
        self.last = outcome.observation
        return self.last, float(info["won"]), terminated, False, info

    def snapshot(self) -> tuple:
        """Everything step() changes, for trying an action and taking it back (--candidates K)."""
        return self.game.snapshot(), self.steps, self.ended, self.goal, self.last

    def restore(self, snap: tuple) -> None:
        game, self.steps, self.ended, self.goal, self.last = snap
        self.game.restore(game)

    def render(self) -> str:
        return self.last


class StepLimit(gym.wrappers.TimeLimit):
    """Gymnasium's TimeLimit, saying why the episode stopped (`stop_reason: max_steps`), its count kept with the
    episode's snapshot (an action tried and taken back is no step)."""

    def reset(self, **kwargs):
        self.stopped = False
        return super().reset(**kwargs)

    def step(self, action):
        if getattr(self, "stopped", False):
            raise RuntimeError("step() after the episode ended: call reset()")
        obs, reward, terminated, truncated, info = super().step(action)
        if truncated and not terminated:
            info["stop_reason"] = "max_steps"
        self.stopped = terminated or truncated
        return obs, reward, terminated, truncated, info

    def snapshot(self) -> tuple:
        return self.env.unwrapped.snapshot(), self._elapsed_steps, self.stopped

    def restore(self, snap: tuple) -> None:
        inner, self._elapsed_steps, self.stopped = snap
        self.env.unwrapped.restore(inner)


def limited(env: gym.Env, max_steps: int) -> StepLimit:
    """`env` ended after `max_steps` actions (truncated), as `gymnasium.make(..., max_episode_steps=N)` ends it."""
    return StepLimit(env, max_episode_steps=max_steps)


def make(world: World, rows: list[dict], options: EnvOptions | None = None) -> StepLimit:
    """One TextEnv over `rows` with its options' step limit: what a run plays (the raw TextEnv has none)."""
    options = options or EnvOptions()
    return limited(TextEnv(world, rows, options), options.max_steps)


class VectorTextEnv:
    """A batch of episodes stepped together, each its own (step-limited) environment: `step(actions)` with one
    action per episode, None for one that ended (it stays ended: no automatic reset, so that every episode gives
    exactly one result). An environment that raises is that episode's value, not the batch's: its info holds
    `error` and `error_kind`, and it is ended."""

    def __init__(self, world: World | None = None, rows: list[dict] = (), options: EnvOptions | None = None,
                 envs: list[gym.Env] | None = None):
        """The episodes of `rows` (each `make`'s env over them), or `envs` (any of TextEnv's kind, limited)."""
        self.world, self.opts = world, options or EnvOptions()
        self.episodes = [episode_of(r, self.opts) for r in rows]
        self.given = envs
        self.envs: list[gym.Env] = []
        self.done: list[bool] = []
        self.seconds: list[float] = []   # each environment's last reset or step, in seconds

    @property
    def num_envs(self) -> int:
        return len(self.envs)

    def reset(self, episodes: list[int] | None = None, seed: int | None = None) -> tuple[list[str], list[dict]]:
        """Episode `episodes[k]` of the rows in environment k (or each given env reset)."""
        if self.given is not None:
            self.envs, episodes = list(self.given), [0] * len(self.given)
        else:
            self.envs = [limited(TextEnv(self.world, options=self.opts, episodes=self.episodes), self.opts.max_steps)
                         for _ in episodes]
        self.done, self.seconds = [False] * len(self.envs), [0.0] * len(self.envs)
        obs, infos = [""] * len(self.envs), [{}] * len(self.envs)
        for k, (env, i) in enumerate(zip(self.envs, episodes)):
            t0 = time.perf_counter()
            try:
                obs[k], infos[k] = env.reset(seed=None if seed is None else seed + k, options={"episode": i})
            except Exception as e:   # the episode cannot start (its scene, its game file): its value, not the batch's
                obs[k], infos[k], self.done[k] = "", failure(e), True
            self.seconds[k] = time.perf_counter() - t0
        return obs, infos

    def step(self, actions: list[str | None]) -> tuple[list[str], np.ndarray, np.ndarray, np.ndarray, list[dict]]:
        if len(actions) != len(self.envs):
            raise ValueError(f"{len(actions)} actions for {len(self.envs)} episodes")
        n = len(self.envs)
        obs, infos = [""] * n, [{}] * n
        rew, term, trunc = np.zeros(n), np.zeros(n, bool), np.zeros(n, bool)
        for k, (env, a) in enumerate(zip(self.envs, actions)):
            if self.done[k] or a is None:
                obs[k], infos[k] = getattr(env.unwrapped, "last", ""), {"skipped": True}
                term[k] = self.done[k]
                continue
            t0 = time.perf_counter()
            try:
                obs[k], rew[k], term[k], trunc[k], infos[k] = env.step(a)
            except Exception as e:   # the environment failed on this action: that episode's value
                obs[k], infos[k], term[k] = "", failure(e), True
            self.seconds[k] = time.perf_counter() - t0
            self.done[k] = bool(term[k] or trunc[k])
        return obs, rew, term, trunc, infos


def failure(e: Exception) -> dict:
    """An episode's info when its environment raised: the exception's type, message and traceback."""
    return {"error": f"{type(e).__name__}: {e}", "error_kind": type(e).__name__,
            "traceback": traceback.format_exc(limit=5)}
