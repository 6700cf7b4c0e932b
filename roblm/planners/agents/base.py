"""The agent interface: a batch of episode histories in, one action each out."""
from __future__ import annotations

from abc import abstractmethod
from dataclasses import dataclass, field

from roblm.planners.base import Kind


@dataclass
class History:
    """One episode so far, as an agent sees it: what it was told after each of its actions."""

    key: tuple                              # (split, trial_id, annotation)
    dialect: str                            # roblm or alfworld (roblm.env)
    goal: str
    observations: list[str]                 # the first observation, then one per action
    actions: list[str] = field(default_factory=list)   # the action carried out each turn, as the agent gave it
    answers: list[str] = field(default_factory=list)   # each turn's whole answer (a model's, thoughts and all)
    admissible: list[str] = field(default_factory=list)  # the commands that make sense now
    plan: str = ""                          # the expert's plan: for the expert agent alone

    @property
    def step(self) -> int:
        return len(self.actions)


@dataclass
class Action:
    """An agent's answer for one episode: the action to carry out, and what else it wrote (a ReAct thought)."""

    text: str
    thought: str = ""
    raw: str = ""                            # the whole answer, as the model wrote it
    seconds: float = 0.0
    fields: dict = field(default_factory=dict)   # agent-specific trace fields (tokens, cache hits)


class Agent(Kind):
    """A kind of agent; `roblm.planners.agents.AGENTS` names the built-in ones."""

    @abstractmethod
    def act(self, histories: list[History]) -> list[Action]:
        """One Action per history, in order."""

    # the row columns `summarize` reads beyond roblm.eval.summary.SUMMARY_COLUMNS
    summary_columns: tuple[str, ...] = ("steps", "invalid_actions", "stop_reason")

    @staticmethod
    def summarize(df, cfg=None) -> dict:
        """Per split: mean actions per episode, the share of actions that did not apply, how episodes ended."""
        return {"episodes": episode_figures(df)}

    def propose(self, histories: list[History], k: int) -> list[list[Action]]:
        """--candidates K: up to K actions per history, best first; the environment keeps the first that applies.
        By default: the one action of `act`."""
        return [[a] for a in self.act(histories)]


def episode_figures(df) -> dict:
    out = {}
    for split, g in df.groupby("split"):
        steps = g["steps"].fillna(0)
        out[split] = {"episodes": len(g), "mean_steps": round(float(steps.mean()), 3),
                      "invalid_action_share": round(float(g["invalid_actions"].fillna(0).sum() / max(1, steps.sum())),
                                                    4),
                      "stop_reasons": {k: int(v) for k, v in g["stop_reason"].fillna("error").value_counts().items()}}
    return out
