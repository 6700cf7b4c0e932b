"""The embedded symbolic ALFRED simulator: ALFRED's PDDL semantics over a Scene, exact save/restore."""
from __future__ import annotations

from dataclasses import dataclass, replace

from roblm.alfred import camera as view
from roblm.alfred.trajectories import Pose
from roblm.alfred.scene import Scene, SceneObject
from roblm.sim.base import KNIVES, OK, ActionResult, Simulator, closed_holder, fail, holders
from roblm.sim.navigation import navigator
from roblm.sim.reach import check_mode

_PROPERTY = {"open": "opened", "on": "on", "clean": "clean", "hot": "hot", "cool": "cool", "sliced": "sliced"}
SLICES = 10            # slice objects made by SliceObject (ALFRED plans use up to BreadSliced_8)


@dataclass(frozen=True)
class SymbolicState:
    """Everything that changes; immutable sets and a copied dict make save/restore exact and cheap."""

    pose: Pose
    at: frozenset[str]                  # objects whose interaction pose the agent stands at
    held: str | None
    parent: dict[str, str | None]       # movable object -> what it is in or on (None: held or nowhere)
    spot: dict[str, tuple[float, float, float]]   # where a put object lies on a fixed receptacle
    opened: frozenset[str]
    on: frozenset[str]
    clean: frozenset[str]
    hot: frozenset[str]
    cool: frozenset[str]
    sliced: frozenset[str]              # originals that were sliced (their slices are present)
    slice_home: tuple[tuple[str, str | None], ...] = ()   # original -> where it lay when sliced
    low_actions: int = 0
    path_m: float = 0.0


class SymbolicSimulator(Simulator):
    """ALFRED's PDDL semantics over a Scene, with navigation on the layout grid."""

    def __init__(self, scene: Scene | None = None, reach: str = "visible"):
        self.reach = check_mode(reach)
        self.scene: Scene | None = None
        self.state: SymbolicState | None = None
        if scene is not None:
            self.reset(scene)

    # --- setup -------------------------------------------------------------------------------------------------
    def reset(self, scene: Scene) -> None:
        self.scene = scene
        objs = dict(scene.objects)
        for o in scene.objects.values():
            if o.sliceable and o.movable:
                for k in range(1, SLICES + 1):
                    sid = f"{o.object_id}|{o.type}Sliced_{k}"
                    objs[sid] = SceneObject(sid, o.type + "Sliced", o.position, True, False, pose=o.pose)
        # What the camera can see of each object: its centre, and for fixed receptacles their extent.
        self.points = {oid: (o.position,) + o.extent for oid, o in objs.items()}
        self.seen_from = {oid: view.seen_from((o.pose, *o.poses)) for oid, o in objs.items() if not o.movable}
        self.objects = objs
        self.slices_of = {o.object_id: [f"{o.object_id}|{o.type}Sliced_{k}" for k in range(1, SLICES + 1)]
                          for o in scene.objects.values() if o.sliceable and o.movable}
        self.origin_of = {s: orig for orig, ss in self.slices_of.items() for s in ss}
        parent = {oid: scene.containment.get(oid) for oid, o in scene.objects.items() if o.movable}
        for orig, ss in self.slices_of.items():
            for s in ss:
                parent[s] = parent.get(orig)
        self.initial_parent = dict(parent)
        self._ids_cache: dict[frozenset[str], list[str]] = {}
        self.by_word: dict[str, list[str]] = {}
        for oid, o in objs.items():
            self.by_word.setdefault(o.word, []).append(oid)
            if o.type.endswith("Sliced"):
                self.by_word.setdefault(o.word.removesuffix("sliced"), []).append(oid)
        self.nav = navigator(scene.floor_plan, scene.grid)
        self.state = SymbolicState(scene.agent, frozenset(), None, parent, {}, frozenset(), frozenset(scene.toggled_on),
                                   frozenset(), frozenset(), frozenset(), frozenset())

    # --- save / restore ----------------------------------------------------------------------------------------
    def located_at(self) -> frozenset[str]:
        return self.state.at

    def counters(self) -> tuple[int, float]:
        return self.state.low_actions, self.state.path_m

    def save(self) -> SymbolicState:
        return replace(self.state, parent=dict(self.state.parent), spot=dict(self.state.spot))

    def restore(self, snapshot: SymbolicState) -> None:
        self.state = replace(snapshot, parent=dict(snapshot.parent), spot=dict(snapshot.spot))

    # --- queries -----------------------------------------------------------------------------------------------
    def holding(self) -> str | None:
        return self.state.held

    def container(self, oid: str) -> str | None:
        return self.state.parent.get(oid)

    def present(self, oid: str) -> bool:
        if oid not in self.objects:
            return False
        if oid in self.origin_of:
            return self.origin_of[oid] in self.state.sliced
        return oid not in self.state.sliced

    def is_(self, prop: str, oid: str) -> bool:
        return oid in getattr(self.state, _PROPERTY[prop])

    def object_ids(self) -> list[str]:
        key = self.state.sliced   # presence changes only when something is sliced
        ids = self._ids_cache.get(key)
        if ids is None:
            ids = self._ids_cache[key] = [o for o in self.objects if self.present(o)]
        return ids

    def fixed_at(self, key: tuple[tuple[int, int], int]) -> set[str]:
        return set(self.scene.fixed_by_pose.get(key, ()))   # fixed objects are never sliced: always present

    def instances(self, word: str) -> list[str]:
        """Present objects whose type word is `word` or its slices, e.g. `apple` -> apples or apple slices."""
        return [o for o in self.by_word.get(word, ()) if self.present(o)]

    def object(self, oid: str) -> SceneObject:
        return self.objects[oid]

    def agent_pose(self) -> Pose:
        return self.state.pose

    def moved(self, oid: str, depth: int = 0) -> bool:
        s = self.state
        if oid not in s.parent or depth > 8:
            return False
        p = s.parent[oid]
        home = dict(s.slice_home).get(self.origin_of[oid], p) if oid in self.origin_of else self.initial_parent.get(oid)
        return p != home or (p is not None and self.moved(p, depth + 1))

    def position(self, oid: str) -> tuple[float, float, float]:
        """Where an object is now: where it started, in the agent's hand, where it was put, or where what holds it is."""
        s = self.state
        for _ in range(8):
            if oid == s.held:
                return (s.pose.x, s.pose.y, s.pose.z)
            if oid in s.spot:
                return s.spot[oid]
            p = s.parent.get(oid)
            if oid in self.origin_of and not self.moved(oid):
                oid = self.origin_of[oid]   # a slice lies where its whole object was when it was cut
                continue
            if p is None or not self.moved(oid):
                break
            oid = p
        return self.objects[oid].position

    def top(self, oid: str) -> str:
        """The outermost thing holding `oid` (through movable receptacles)."""
        s, seen = self.state, 0
        while s.parent.get(oid) and seen < 8:
            oid, seen = s.parent[oid], seen + 1
        return oid

    def view_points(self, oid: str) -> tuple[tuple[float, float, float], ...]:
        """Where the camera may see `oid`: where it is now, or for a fixed receptacle anywhere on its extent."""
        o = self.objects[oid]
        return self.points[oid] if not o.movable else (self.position(oid),)

    def reachable(self, oid: str, horizon: int | None = None) -> bool:
        s = self.state
        if oid == s.held:
            return True
        if self.reach == "location":
            # ALFRED's PDDL: what the agent went to (and what holds that, to open it), and what lies in or on it
            return oid in s.at or self.top(oid) in s.at
        o = self.objects[oid]
        return closed_holder(self, oid) is None and view.sees(s.pose, self.view_points(oid), horizon, o.movable,
                                                     self.seen_from.get(oid, frozenset()))

    # --- actions -----------------------------------------------------------------------------------------------
    def navigate(self, pose: Pose, at: tuple[str, ...] = ()) -> ActionResult:
        route = self.nav.route(self.state.pose, pose)
        if not route.ok:
            return fail(route.reason)
        at = frozenset(at).union(*(holders(self, a) for a in at))
        self.state = replace(self.state, pose=pose, at=at, low_actions=self.state.low_actions + len(route.actions),
                             path_m=self.state.path_m + route.length_m)
        return ActionResult(True, "", route.actions, route.length_m)

    def look(self, horizon: int) -> ActionResult:
        if horizon not in view.HORIZONS:
            return fail("bad_horizon")
        acts = view.look_actions(self.state.pose.horizon, horizon)
        self.state = replace(self.state, pose=replace(self.state.pose, horizon=horizon),
                             low_actions=self.state.low_actions + len(acts))
        return ActionResult(True, "", acts)

    def _count(self, **changes) -> ActionResult:
        self.state = replace(self.state, low_actions=self.state.low_actions + 1, **changes)
        return OK

    def open(self, oid: str) -> ActionResult:
        if (bad := self._check(oid)):
            return bad
        o = self.objects[oid]
        if not o.openable:
            return fail("not_openable")
        if oid in self.state.opened:
            return fail("already_open")
        if o.type == "Microwave" and oid in self.state.on:
            return fail("microwave_on")
        return self._count(opened=self.state.opened | {oid})

    def close(self, oid: str) -> ActionResult:
        if (bad := self._check(oid)):
            return bad
        if oid not in self.state.opened:
            return fail("not_open")
        s = self.state
        cool = s.cool
        if self.objects[oid].type == "Fridge":
            # ALFRED's env cools what is in a fridge when it closes: what is there now, not slices yet to be cut
            cool = cool | self._inside(oid)
        return self._count(opened=s.opened - {oid}, cool=cool)

    def pickup(self, oid: str) -> ActionResult:
        s = self.state
        if s.held is not None:
            return fail("hand_full")
        if self.present(oid) and closed_holder(self, oid):
            return fail("receptacle_closed")
        if (bad := self._check(oid)):
            return bad
        if not self.objects[oid].movable:
            return fail("not_pickupable")
        parent, spot = dict(s.parent), dict(s.spot)
        parent[oid] = None
        spot.pop(oid, None)
        self.state = replace(s, held=oid, parent=parent, spot=spot, low_actions=s.low_actions + 1)
        return OK

    def put(self, receptacle: str) -> ActionResult:
        s = self.state
        if s.held is None:
            return fail("not_holding")
        if (bad := self._check(receptacle)):
            return bad
        r = self.objects[receptacle]
        if not r.receptacle:
            return fail("not_a_receptacle")
        if receptacle == s.held or self.top(receptacle) == s.held:
            return fail("receptacle_held")
        if r.openable and receptacle not in s.opened:
            return fail("receptacle_closed")
        parent, spot = dict(s.parent), dict(s.spot)
        parent[s.held] = receptacle
        if not r.movable:
            # THOR drops the object where the agent sees the receptacle, nearest the camera
            spot[s.held] = view.nearest_in_view(s.pose, self.points[receptacle]) or r.position
        self.state = replace(s, held=None, parent=parent, spot=spot, low_actions=s.low_actions + 1)
        return OK

    def _inside(self, rid: str) -> set[str]:
        return {k for k, p in self.state.parent.items() if p == rid and self.present(k)}

    def toggle_on(self, oid: str) -> ActionResult:
        if (bad := self._check(oid)):
            return bad
        o, s = self.objects[oid], self.state
        # A sink basin stands for its faucet (the faucet is not a scene object here).
        if not (o.toggleable or o.type == "SinkBasin"):
            return fail("not_toggleable")
        if oid in s.on:
            return fail("already_on")
        if o.type == "Microwave":
            if oid in s.opened:
                return fail("microwave_open")
            return self._count(on=s.on | {oid}, hot=s.hot | self._inside(oid))
        if o.type == "SinkBasin":
            return self._count(on=s.on | {oid}, clean=s.clean | self._inside(oid))
        return self._count(on=s.on | {oid})

    def toggle_off(self, oid: str) -> ActionResult:
        if (bad := self._check(oid)):
            return bad
        if oid not in self.state.on:
            return fail("not_on")
        return self._count(on=self.state.on - {oid})

    def slice(self, oid: str) -> ActionResult:
        s = self.state
        if s.held is None or self.objects[s.held].type not in KNIVES:
            return fail("no_knife")
        if (bad := self._check(oid)):
            return bad
        if oid not in self.slices_of:
            return fail("not_sliceable")
        if oid == s.held:
            return fail("object_held")
        parent = dict(s.parent)
        for sid in self.slices_of[oid]:
            parent[sid] = s.parent.get(oid)
        self.state = replace(s, sliced=s.sliced | {oid}, parent=parent, low_actions=s.low_actions + 1,
                             slice_home=s.slice_home + ((oid, s.parent.get(oid)),))
        return OK
