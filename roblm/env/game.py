"""One episode's text game: what a dialect implements (read an action, carry it out, say what happened)."""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

from roblm.alfred.trajectories import Trajectory
from roblm.sim.base import Simulator, closed_holder

DONE_WORDS = ("done", "stop", "finish", "end")   # the agent says it is done (terminated, stop_reason "done")


@dataclass(frozen=True)
class Episode:
    """One (split, trial, annotation) of the prepared data: what the agent is told, and what the judge reads."""

    split: str
    trial_id: str
    annotation: int
    goal: str
    context: str
    plan: str                 # the expert's plan (plan grammar), for the expert agent and the report
    task_type: str
    pddl: dict

    @property
    def key(self) -> tuple[str, str, int]:
        return self.split, self.trial_id, self.annotation


@dataclass(frozen=True)
class Outcome:
    """One action's effect: the action as it was read, whether it applied and why not, what the agent is told."""

    read: str                 # the action as the dialect read it ("" when it could not read one)
    ok: bool
    reason: str               # "" when ok; unreadable, not_admissible, not_holding, no_such_object, ...
    observation: str
    done: bool = False        # the agent said it is done
    moved_only: bool = False  # only where the agent stands changed (a walk, a look): no object's state


class Game(ABC):
    """A dialect's game over one simulator reset to an episode's initial state."""

    dialect: str = ""

    def __init__(self, sim: Simulator, episode: Episode, traj: Trajectory, candidate_cap: int = 32,
                 goal_rules: str = "alfred"):
        self.sim, self.episode, self.traj = sim, episode, traj
        self.candidate_cap, self.goal_rules = candidate_cap, goal_rules

    @abstractmethod
    def intro(self) -> str:
        """The first observation."""

    @abstractmethod
    def step(self, action: str) -> Outcome: ...

    @abstractmethod
    def admissible(self) -> list[str]:
        """The commands that make sense now (those that can apply; others may still be tried)."""

    def snapshot(self) -> tuple:
        """The game's state (the simulator's and the dialect's own), for trying an action and taking it back."""
        return self.sim.save(), self._state()

    def restore(self, snap: tuple) -> None:
        self.sim.restore(snap[0])
        self._set_state(snap[1])

    def _state(self):
        return None

    def _set_state(self, state) -> None:
        pass


def said_done(text: str) -> bool:
    t = text.strip().strip(".!").lower().removesuffix("()").strip()
    return t in DONE_WORDS


def visible_here(sim: Simulator) -> list[str]:
    """Movable objects in or on what the agent stands at, not shut in anything closed, not held: what it sees."""
    at = sim.located_at()
    held = sim.holding()
    out = []
    for o in sim.object_ids():
        ob = sim.object(o)
        if not ob.movable or o == held or sim.container(o) is None:
            continue
        if sim.top(o) in at and closed_holder(sim, o) is None:
            out.append(o)
    return out


def join_words(words: list[str]) -> str:
    """`a, b and c`."""
    return words[0] if len(words) == 1 else ", ".join(words[:-1]) + " and " + words[-1]
