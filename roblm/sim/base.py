"""The simulator interface every backend implements, its action results, and queries built on it."""
from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any
from dataclasses import dataclass

from roblm.alfred import camera as view
from roblm.alfred.scene import Scene, SceneObject
from roblm.alfred.trajectories import Pose


def holders(sim: "Simulator", oid: str) -> list[str]:
    """What `oid` lies in, innermost first."""
    out, p = [], sim.container(oid)
    while p and len(out) < 8:
        out.append(p)
        p = sim.container(p)
    return out


def closed_holder(sim: "Simulator", oid: str) -> str | None:
    """The closed receptacle `oid` lies in (directly or through movable receptacles): it hides `oid`."""
    return next((h for h in holders(sim, oid) if sim.object(h).openable and not sim.is_("open", h)), None)


KNIVES = ("Knife", "ButterKnife")


@dataclass(frozen=True)
class ActionResult:
    ok: bool
    reason: str = ""               # not_holding, receptacle_closed, no_such_object, not_reachable, ...
    low_actions: tuple[str, ...] = ()
    path_m: float = 0.0


OK = ActionResult(True)


def fail(reason: str) -> ActionResult:
    return ActionResult(False, reason)


class Simulator(ABC):
    """What every backend offers: reset, primitive actions, save/restore, queries."""

    reach: str = "visible"   # roblm.sim.reach.REACH_MODES: what the agent can act on
    scene: Scene | None = None   # the scene reset() loaded (its grid and objects' extents and poses)

    @abstractmethod
    def reset(self, scene: Scene) -> None: ...

    @abstractmethod
    def navigate(self, pose: Pose, at: tuple[str, ...] = ()) -> ActionResult: ...

    @abstractmethod
    def open(self, oid: str) -> ActionResult: ...

    @abstractmethod
    def close(self, oid: str) -> ActionResult: ...

    @abstractmethod
    def pickup(self, oid: str) -> ActionResult: ...

    @abstractmethod
    def put(self, receptacle: str) -> ActionResult: ...

    @abstractmethod
    def toggle_on(self, oid: str) -> ActionResult: ...

    @abstractmethod
    def toggle_off(self, oid: str) -> ActionResult: ...

    @abstractmethod
    def slice(self, oid: str) -> ActionResult: ...

    @abstractmethod
    def look(self, horizon: int) -> ActionResult:
        """Tilt the camera to `horizon` degrees (LookUp / LookDown in 15-degree steps)."""

    @abstractmethod
    def save(self) -> Any: ...

    @abstractmethod
    def restore(self, snapshot: Any) -> None: ...

    # Queries
    @abstractmethod
    def holding(self) -> str | None: ...

    @abstractmethod
    def container(self, oid: str) -> str | None: ...

    @abstractmethod
    def present(self, oid: str) -> bool: ...

    @abstractmethod
    def is_(self, prop: str, oid: str) -> bool:
        """prop: open, on, clean, hot, cool, sliced."""

    @abstractmethod
    def object_ids(self) -> list[str]: ...

    def fixed_at(self, key: tuple[tuple[int, int], int]) -> set[str]:
        """Fixed objects acted on from this (grid cell, rotation): their interaction pose, or a pose a trajectory
        of the floor plan acted on them from."""
        return {o for o in self.object_ids() if not (ob := self.object(o)).movable
                and any((p.grid, p.rotation) == key for p in (ob.pose, *ob.poses) if p is not None)}

    @abstractmethod
    def instances(self, word: str) -> list[str]:
        """Present objects an argument word names: its type, or that type's slices."""

    @abstractmethod
    def object(self, oid: str) -> SceneObject: ...

    @abstractmethod
    def agent_pose(self) -> Pose: ...

    @abstractmethod
    def reachable(self, oid: str, horizon: int | None = None) -> bool:
        """Whether the agent can act on `oid` now (with the camera at `horizon`, if given)."""

    def view_horizons(self, oid: str) -> list[int]:
        """Camera horizons, nearest first, from which `oid` could be acted on without moving."""
        return [h for h in sorted(view.HORIZONS, key=lambda h: (abs(h - self.agent_pose().horizon), h))
                if self.reachable(oid, h)]

    @abstractmethod
    def located_at(self) -> frozenset[str]:
        """The objects whose interaction pose the agent stands at."""

    @abstractmethod
    def moved(self, oid: str) -> bool:
        """Whether the object (or what carries it) left where it started."""

    @abstractmethod
    def position(self, oid: str) -> tuple[float, float, float]: ...

    @abstractmethod
    def top(self, oid: str) -> str:
        """The outermost thing holding `oid` (itself when it lies in nothing movable)."""

    @abstractmethod
    def counters(self) -> tuple[int, float]:
        """Low-level actions taken and metres walked since reset."""

    def _check(self, oid: str) -> ActionResult | None:
        """The failure of acting on `oid` (gone, or out of reach), or None."""
        if not self.present(oid):
            return fail("no_such_object")
        if not self.reachable(oid):
            return fail("not_reachable")
        return None
