"""The planner interface: a batch of sample rows in, one `Planned` per row out."""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:   # only for annotations: the core imports planners, never the other way round
    from roblm.dataset.samples import World


@dataclass
class Planned:
    """What a planner made of one sample row."""

    texts: list[str]                     # plan texts, one per generated sample (parsed by the core, never here)
    seconds: float = 0.0                 # planner time per plan
    step_ids: list | None = None         # StepIds per step: the instances the planner chose (None: ground words)
    fields: dict[str, Any] = field(default_factory=dict)   # planner-specific row columns (fd_status, ...)
    failure: str | None = None           # no plan (a time-out, unsolvable): scored, not simulated, a failure
    executed: list[dict] | None = None   # replanning: the steps carried out before the last replan (in order)


@dataclass(frozen=True)
class Ban:
    """A step a replanned plan must not write at its position (the step that failed there); `args` may stop short
    of the action's arity, banning every step that starts with them."""

    index: int
    action: str
    args: tuple[str, ...]


class Kind(ABC):
    """What every planner and agent class has: a name, its options checked before work, its world, readiness."""

    name: str = ""
    inline = False          # cheap enough to run beside the simulator: no pool of its own

    @classmethod
    def needs_world(cls, cfg) -> bool:
        """Whether it reads trajectories and scenes (else the rows' or episodes' text alone)."""
        return False

    @classmethod
    def check(cls, cfg) -> None:
        """Its options, checked before any work starts: raise ValueError naming the option and what is wrong."""

    def __init__(self, cfg, world: "World | None" = None):
        self.cfg, self.world = cfg, world

    def ready(self) -> bool:
        """Returns once constructed (a model loaded): Ray actors are awaited on it."""
        return True


class Planner(Kind):
    """A kind of planner; `roblm.planners.PLANNERS` names every kind, each in its own module."""

    @abstractmethod
    def plan(self, rows: list[dict]) -> list[Planned]:
        """One Planned per row; a failure is a Planned with empty texts and its reason in fields, not a raise."""

    def continue_plans(self, rows: list[dict], prefixes: list[str], bans: list) -> tuple[list[str], float]:
        """Per row, a whole plan: `prefix` (steps carried out) then new steps, never its `Ban` (the failed step) at
        the ban's position; and the seconds it took."""
        raise NotImplementedError(f"the {self.name} planner cannot replan")

    def more_candidates(self, rows: list[dict]) -> list[Planned]:
        """--greedy-first: per row, the candidates after its greedy plan (`plan` gave that plan alone)."""
        raise NotImplementedError(f"the {self.name} planner has no candidates beyond its plan")

    # the row columns `summarize` reads beyond roblm.eval.summary.SUMMARY_COLUMNS (a run's summary reads no others)
    summary_columns: tuple[str, ...] = ()

    @staticmethod
    def summarize(df, cfg=None) -> dict:
        """Planner-specific figures of a run's sample rows (a pandas DataFrame of SUMMARY_COLUMNS and
        `summary_columns`, the metrics as floats under the error rule: roblm.eval.summary.scored) for summary.json."""
        return {}
