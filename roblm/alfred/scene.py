"""The scene of a trajectory: objects, receptacles, positions, initial containment, agent pose, reachable grid."""
from __future__ import annotations

import functools
import json
import math
import os
from collections import defaultdict
from dataclasses import asdict, astuple, dataclass, field, replace
from pathlib import Path
from typing import Callable, Iterable

import numpy as np

from roblm.alfred.initial_state import InitialState
from roblm.alfred.trajectories import DataError, Pose, Trajectory, object_id, parse_object_id
from roblm.alfred.objects import LAMP_TYPES, MOVABLE_RECEPTACLES, ObjectTypes, load_object_types
from roblm.alfred.camera import CAMERA_HEIGHT_M

GRID = 0.25


def room_type(floor_plan: str) -> str:
    """AI2-THOR's numbering: 1-30 kitchens, 201-230 living rooms, 301-330 bedrooms, 401-430 bathrooms."""
    n = int(floor_plan.removeprefix("FloorPlan"))
    return {0: "Kitchen", 2: "LivingRoom", 3: "Bedroom", 4: "Bathroom"}.get(n // 100, "Unknown")


@dataclass(frozen=True)
class Layout:
    """What the per-floor-plan layout files say: reachable grid, receptacle interaction poses, object types."""

    floor_plan: str
    grid: frozenset[tuple[int, int]]
    receptacle_poses: dict[str, Pose]
    object_types: tuple[str, ...]

    def approach_pose(self, position: tuple[float, float, float], agent_height: float = 0.9) -> Pose:
        """A reachable pose facing `position`, about 0.75 m away (for objects with no recorded pose)."""
        x, y, z = position
        cells = _cells(self.grid)
        # numpy finds the few cells within a hair of the best; the exact rule (math.hypot, then the cell) picks
        # among them, so the pose is the one the plain loop over every cell gives
        d = np.abs(np.hypot(cells[:, 0] * GRID - x, cells[:, 1] * GRID - z) - 0.75)
        near = cells[d <= d.min() + 1e-9]
        best = min(((int(gx), int(gz)) for gx, gz in near),
                   key=lambda g: (abs(math.hypot(g[0] * GRID - x, g[1] * GRID - z) - 0.75), g))
        dx, dz = x - best[0] * GRID, z - best[1] * GRID
        rot = int(round(math.degrees(math.atan2(dx, dz)) / 90.0)) % 4 * 90
        dist = max(math.hypot(dx, dz), 0.25)
        horizon = int(round(math.degrees(math.atan2(agent_height + 0.675 - y, dist)) / 15.0)) * 15
        return Pose(best[0] * GRID, best[1] * GRID, rot, max(-30, min(60, horizon)))


@functools.lru_cache(maxsize=256)
def _cells(grid: frozenset[tuple[int, int]]) -> np.ndarray:
    return np.array(sorted(grid), dtype=np.int64).reshape(-1, 2)


@functools.lru_cache(maxsize=65536)
def viewing_pose(grid: frozenset[tuple[int, int]], position: tuple[float, float, float],
                 agent_height: float = 0.9) -> Pose | None:
    """A grid pose from which the camera sees `position` near the centre of its view, 0.5-1.25 m away."""
    x, y, z = position
    best = None
    for gx, gz in grid:
        dx, dz = x - gx * GRID, z - gz * GRID
        d = math.hypot(dx, dz)
        if not 0.5 <= d <= 1.25:
            continue
        bearing = math.degrees(math.atan2(dx, dz)) % 360.0
        rot = int(round(bearing / 90.0)) % 4 * 90
        off = abs((bearing - rot + 180.0) % 360.0 - 180.0)
        cost = (off / 45.0 + abs(d - 0.8), gx, gz)
        if best is None or cost < best[0]:
            best = (cost, gx, gz, rot, d)
    if best is None:
        return None
    _, gx, gz, rot, d = best
    horizon = int(round(math.degrees(math.atan2(agent_height + CAMERA_HEIGHT_M - y, d)) / 15.0)) * 15
    return Pose(gx * GRID, gz * GRID, rot, max(-30, min(60, horizon)))


@functools.lru_cache(maxsize=256)
def load_layout(layouts: str, floor_plan: str) -> Layout:
    """Read `<floor_plan>-layout.npy`, `-openable.json` and `-objects.json` from the layouts folder."""
    d = Path(layouts)
    try:
        pts = np.load(d / f"{floor_plan}-layout.npy", allow_pickle=False)
        grid = frozenset((int(round(x / GRID)), int(round(z / GRID))) for x, z in pts[:, :2])
        openable = json.loads((d / f"{floor_plan}-openable.json").read_text())
        poses = {k: Pose(float(v[0]), float(v[1]), int(v[2]) % 360, int(v[3])) for k, v in openable.items()}
        types = tuple(json.loads((d / f"{floor_plan}-objects.json").read_text()))
    except FileNotFoundError as e:
        raise DataError(str(e.filename), "layouts", f"layout file missing for {floor_plan}") from None
    return Layout(floor_plan, grid, poses, types)


@dataclass(frozen=True)
class SceneObject:
    object_id: str
    type: str
    position: tuple[float, float, float]
    movable: bool                  # from object_poses (pickupable); False for fixed receptacles
    receptacle: bool
    openable: bool = False
    toggleable: bool = False
    sliceable: bool = False
    pose: Pose | None = None       # where the agent stands to interact with it
    from_plans: bool = False       # known only from plans (fixed receptacles the layouts omit): not for context
    extent: tuple[tuple[float, float, float], ...] = ()   # surface points besides the centre (fixed receptacles)
    poses: tuple[Pose, ...] = ()   # every pose the floor plan's trajectories acted on it from (ALFRED's locations)

    @property
    def word(self) -> str:
        return self.type.lower()


@dataclass
class Scene:
    trial_id: str
    floor_plan: str
    room_type: str
    agent: Pose
    objects: dict[str, SceneObject]
    containment: dict[str, str]               # movable object id -> receptacle id at the start
    containment_source: dict[str, str]        # object id -> own | floorplan | geometry
    grid: frozenset[tuple[int, int]]
    object_types: tuple[str, ...]             # types present, from -objects.json
    toggled_on: frozenset[str] = frozenset()
    dirty_and_empty: bool = False
    aliases: dict[str, str] = field(default_factory=dict)   # an id the trajectory's plan spells -> the scene's id

    def canonical(self, oid: str | None) -> str | None:
        """The scene's id of an object the trajectory's plan names `oid` (one THOR object, one id)."""
        return self.aliases.get(oid, oid) if oid else oid

    def instances(self, word: str) -> list[SceneObject]:
        """Every object whose type word (lowercase type) is `word`."""
        w = word.lower()
        return [o for o in self.objects.values() if o.word == w]

    @property
    def receptacles(self) -> list[SceneObject]:
        return [o for o in self.objects.values() if o.receptacle]

    @functools.cached_property
    def fixed_by_pose(self) -> dict[tuple[tuple[int, int], int], frozenset[str]]:
        """(grid cell, rotation) -> the fixed objects acted on from there (interaction pose, or trajectories')."""
        out: dict = {}
        for o in self.objects.values():
            if not o.movable:
                for key in {(p.grid, p.rotation) for p in (o.pose, *o.poses) if p is not None}:
                    out.setdefault(key, set()).add(o.object_id)
        return {k: frozenset(v) for k, v in out.items()}


@dataclass(frozen=True)
class Evidence:
    """A pickup seen in a trajectory: this object, at this position, was taken from this receptacle."""

    trial_id: str
    object_id: str
    object_type: str
    position: tuple[float, float, float]
    receptacle_id: str
    picked: bool = True      # False: inferred from a movable-receptacle plan that never picks the object


def plan_id_aliases(traj: Trajectory) -> dict[str, str]:
    """Pose-derived ids -> the plan's ids where the two round a coordinate differently (-00.235 -> -00.23 / -00.24)."""
    plan_ids = {i for s in traj.steps for i in (s.object_id, s.receptacle_id) if i and "Sliced" not in i}
    poses = {o.object_id: o for o in traj.object_poses}
    out = {}
    for pid in plan_ids - poses.keys():
        t, (x, y, z) = parse_object_id(pid)
        for o in traj.object_poses:
            if o.type == t and same_place(o.position, (x, y, z)):
                out[o.object_id] = pid
                break
    return out


def own_evidence(traj: Trajectory) -> list[Evidence]:
    """Initial containment the trajectory's own plan proves: first pickups of objects not moved before."""
    aliases = plan_id_aliases(traj)
    poses = {aliases.get(o.object_id, o.object_id): o for o in traj.object_poses}
    moved: set[str] = set()
    out = []
    for s in traj.steps:
        # a slice lies where its whole object was: picking a slice tells where the unmoved whole object started
        oid = "|".join(s.object_id.split("|")[:4]) if s.object_id and "Sliced" in s.object_id else s.object_id
        if s.action == "PickupObject" and oid and oid not in moved:
            o = poses.get(oid)
            if o is not None and s.source_receptacle is not None:
                rtype, rpos = s.source_receptacle
                out.append(Evidence(traj.trial_id, oid, o.type, o.position, object_id(rtype, rpos)))
        if s.action in ("PickupObject", "PutObject") and oid:
            moved.add(oid)
    out += _already_in_mrecep(traj, poses, out)
    return out


def _already_in_mrecep(traj: Trajectory, poses: dict, found: list[Evidence]) -> list[Evidence]:
    """A movable-receptacle plan that never picks its target proves the target started in that receptacle."""
    p = traj.pddl_params
    if traj.task_type != "pick_and_place_with_movable_recep":
        return []
    target, mrecep = p.get("object_target", ""), p.get("mrecep_target", "")
    picked = [s.object_id for s in traj.steps if s.action == "PickupObject" and s.object_id]
    base = target.removesuffix("Sliced")
    if any(parse_object_id(i)[0].removesuffix("Sliced") == base for i in picked):
        return []   # the plan picks the target (or a slice of it): it did not start in the movable receptacle
    holder = next((poses[i] for i in picked if i in poses and poses[i].type == mrecep), None)
    if holder is None:
        return []
    cands = [(k, o) for k, o in poses.items() if o.type == target]
    if not cands:
        return []
    k, o = min(cands, key=lambda ko: (sum((a - b) ** 2 for a, b in zip(ko[1].position, holder.position)), ko[0]))
    return [Evidence(traj.trial_id, k, o.type, o.position, next(i for i, h in poses.items() if h is holder), False)]


# Tasks whose goal is where objects are, nothing else: an object the expert moves into a receptacle type was in
# none of that type (else the goal would not need it moved); a heated or cleaned object may go back where it was.
PLACING_TASKS = ("pick_and_place_simple", "pick_two_obj_and_place", "pick_and_place_with_movable_recep")


def _basin(t: str) -> str:
    return t + "Basin" if t in ("Sink", "Bathtub") else t   # goals name a sink or its basin alike


def impossible_starts(traj: Trajectory) -> Callable[[SceneObject, str], bool]:
    """Whether an object cannot have started in a receptacle, by what ALFRED guarantees: an episode never starts
    with its goal met. So an object the plan puts into a receptacle did not start in it (else an empty plan might
    succeed); in a task of placing alone, in no receptacle of that type; and in a pick-and-place or pick-two task
    no object of the target type started in the goal's receptacle type (unless the goal wants it sliced). Receptacles are compared by type and position (plans
    write -00.00 as 00.00)."""
    places: dict[str, tuple] = {}
    for s in traj.steps:   # the scene's ids are the plan's
        if s.action == "PutObject" and s.object_id and s.receptacle_id and "Sliced" not in s.object_id:
            places.setdefault(s.object_id, parse_object_id(s.receptacle_id))
    placing = traj.task_type in PLACING_TASKS
    p = traj.pddl_params or {}
    target, parent = p.get("object_target", ""), _basin(p.get("parent_target", ""))
    # pick two: the expert moves two, so none was there (one would have needed one move). Not where the goal
    # wants slices: the whole object may lie in the goal's receptacle, to be sliced there
    simple = traj.task_type in ("pick_and_place_simple", "pick_two_obj_and_place") and target and parent \
        and not p.get("object_sliced")

    def banned(o: SceneObject, rid: str) -> bool:
        t, pos = parse_object_id(rid)
        put = places.get(o.object_id)
        if put is not None and (put == (t, pos) or (placing and _basin(put[0]) == _basin(t))):
            return True
        return bool(simple and o.type == target and _basin(t) == parent)
    return banned


def same_place(a: tuple[float, float, float], b: tuple[float, float, float]) -> bool:
    """Two objectIds' coordinates name one place: they differ by a rounding at most (-00.235 as -00.23 or -00.24;
    -00.00 and 00.00 are one number)."""
    return all(abs(x - y) <= 0.0101 for x, y in zip(a, b))


@functools.lru_cache(maxsize=256)
def _fixed_index(layouts: str, floor_plan: str) -> dict[str, tuple[tuple[tuple[float, float, float], str], ...]]:
    """The layout's receptacles by type, with their positions (what a plan's spelling is matched against)."""
    out: dict[str, list] = defaultdict(list)
    for rid in load_layout(layouts, floor_plan).receptacle_poses:
        t, pos = parse_object_id(rid)
        out[t].append((pos, rid))
    return {t: tuple(v) for t, v in out.items()}


# a basin's centre lies up to 0.5 m from its bathtub's or sink's (x, z) in THOR; a double sink's two, 0.8 m apart
BASIN_REACH_M = 0.75


def _fix_sink_id(rid: str, known: Iterable[str]) -> str:
    """THOR's id of a basin a plan spells by its own coordinates (`SinkBasin|x|y|z`): `Sink|...|SinkBasin`, the
    known basin of that kind at those coordinates, else the nearest in (x, z) within BASIN_REACH_M."""
    kind = rid.split("|")[0]
    if not kind.endswith("Basin") or rid.count("|") != 3:
        return rid
    basins = [k for k in known if k.endswith("|" + kind) and k.count("|") == 4]
    for k in basins:
        if k.split("|")[1:4] == rid.split("|")[1:4]:
            return k
    x, _, z = parse_object_id(rid)[1]
    near = sorted((math.hypot(px - x, pz - z), k) for k in basins for px, _, pz in [parse_object_id(k)[1]])
    return near[0][1] if near and near[0][0] <= BASIN_REACH_M else rid


class SceneBuilder:
    """Builds scenes; holds layouts, the type table and the containment evidence of every floor plan."""

    def __init__(self, layouts: str | os.PathLike, object_types: str | os.PathLike | ObjectTypes,
                 trajectories: Iterable[Trajectory] = ()):
        self.layouts = str(layouts)
        self.types = object_types if isinstance(object_types, ObjectTypes) else load_object_types(str(object_types))
        self.evidence: dict[str, list[Evidence]] = defaultdict(list)
        # where ALFWorld's initial_state.pddl files put each object: evidence of containment (rule 2) for the floor
        # plan's other trials only, never of a receptacle's extent (a trial's own file stays out of its own scene)
        self.state_evidence: dict[str, list[Evidence]] = defaultdict(list)
        # Fixed receptacles that layouts do not list (StoveBurner, CoffeeMachine, ...), seen in plans: id -> pose
        self.extra_receptacles: dict[str, dict[str, Pose]] = defaultdict(dict)
        # Poses the floor plan's trajectories stood at to act on each fixed object: id -> poses
        self.view_poses: dict[str, dict[str, set[Pose]]] = defaultdict(lambda: defaultdict(set))
        # Fixed receptacles and lamps that ALFWorld's initial_state.pddl files of the floor plan's trials list (THOR's
        # metadata): id -> (type, interaction pose, the trials whose files list it); a trial's own file is never
        # used for its own scene (a trial that has one is played from ALFWorld's game file instead)
        self.state_fixed: dict[str, dict[str, tuple[str, Pose, bool, frozenset[str]]]] = defaultdict(dict)
        for t in trajectories:
            self.add(t)

    def add(self, traj: Trajectory) -> None:
        """Record a trajectory's evidence (containment, receptacles it visits) for its floor plan."""
        fp = traj.floor_plan
        known = self._layout(fp).receptacle_poses
        for ev in own_evidence(traj):
            rid = self.canonical(fp, ev.receptacle_id)
            self.evidence[fp].append(Evidence(ev.trial_id, ev.object_id, ev.object_type, ev.position, rid))
        loc = None
        for s in traj.steps:
            if s.action == "GotoLocation":
                loc = s.location
                continue
            source = object_id(*s.source_receptacle) if s.action == "PickupObject" and s.source_receptacle else None
            for rid in (s.receptacle_id, s.object_id, source):
                if loc is not None and rid and "Sliced" not in rid and \
                        self._fixed_type(parse_object_id(rid)[0]):
                    self.view_poses[fp][self.canonical(fp, rid)].add(loc)
            for rid in (s.receptacle_id, s.object_id if s.action in ("HeatObject", "CoolObject", "CleanObject") else None):
                rid = self.canonical(fp, rid)
                if rid and rid not in known and parse_object_id(rid)[0] not in MOVABLE_RECEPTACLES:
                    self.extra_receptacles[fp].setdefault(rid, loc)
            if s.action == "PickupObject" and s.source_receptacle:
                rid = self.canonical(fp, object_id(*s.source_receptacle))
                if rid not in known and s.source_receptacle[0] not in MOVABLE_RECEPTACLES:
                    self.extra_receptacles[fp].setdefault(rid, loc)
            # (a lamp another plan of the house toggles is left out of this scene: a plan in words cannot say which
            # of two lamps it means, and Fast Downward's look-at plans, which light one and come back to "the"
            # lamp, failed on 26 of valid_unseen's samples with them; benchmarks/README.md)

    def add_state(self, state: InitialState) -> None:
        """Record a trial's `initial_state.pddl` for its floor plan: its fixed receptacles (and whether each opens)
        and lamps, and where each pickupable object lay (containment evidence, as a pickup is)."""
        fp, fixed = state.floor_plan, self.state_fixed[state.floor_plan]
        lamps = {o: state.located.get(o) for o in state.toggleable - state.pickupable
                 if state.types.get(o) in LAMP_TYPES}
        for rid, pose in [*state.receptacles.items(), *lamps.items()]:
            if pose is None or state.types.get(rid) in MOVABLE_RECEPTACLES:
                continue
            cid = self.canonical(fp, rid)
            t, pose, opens, trials = fixed.get(cid, (state.types.get(rid) or parse_object_id(rid)[0], pose,
                                                     rid in state.openable, frozenset()))
            fixed[cid] = (t, pose, opens, trials | {state.trial_id})
        for oid in sorted(state.pickupable):
            for rid in state.contained.get(oid, ()):
                if rid in state.receptacles and state.types.get(rid) not in MOVABLE_RECEPTACLES:
                    t, pos = parse_object_id(oid)
                    self.state_evidence[fp].append(Evidence(state.trial_id, oid, state.types.get(oid, t), pos,
                                                            self.canonical(fp, rid)))

    def grid(self, floor_plan: str) -> frozenset[tuple[int, int]]:
        """The floor plan's reachable cells: the layout's, and every cell its trajectories' agent stood on (the
        layouts omit some: 403 of the 2,471 cells the archive's trajectories stood on)."""
        stood = {p.grid for ps in self.view_poses.get(floor_plan, {}).values() for p in ps}
        base = self._layout(floor_plan).grid
        return base if stood <= base else base | frozenset(stood)

    def canonical(self, floor_plan: str, rid: str | None) -> str | None:
        """The scene's id of a fixed object a plan spells `rid`: the layout's object of that type at that place (or
        one an earlier trajectory's plan named), else `rid`. Layout objects are never merged with each other: a
        double cabinet's two doors lie a centimetre apart and have poses of their own."""
        if not rid or "Sliced" in rid:
            return rid
        layout = self._layout(floor_plan)
        known = layout.receptacle_poses
        if rid in known:
            return rid
        extras = self.extra_receptacles.get(floor_plan, {})
        rid = _fix_sink_id(rid, [*known, *extras, *self.state_fixed.get(floor_plan, {})])
        if rid in known or rid in extras:
            return rid
        try:
            t, pos = parse_object_id(rid)
        except (ValueError, IndexError):
            return rid
        near = list(_fixed_index(self.layouts, floor_plan).get(t, ()))
        near += [(parse_object_id(k)[1], k) for k in extras if parse_object_id(k)[0] == t]
        near = [(sum(abs(x - y) for x, y in zip(p, pos)), k) for p, k in near if same_place(p, pos)]
        return min(near)[1] if near else rid

    def _fixed_type(self, type_: str) -> bool:
        info = self.types.get(type_)
        return type_ not in MOVABLE_RECEPTACLES and not (info is not None and info.has("Pickupable"))

    def save_evidence(self, path: str | os.PathLike) -> None:
        """Write the evidence and extra receptacles of every floor plan (so later runs build the same scenes)."""
        plans = sorted(set(self.evidence) | set(self.extra_receptacles) | set(self.view_poses) | set(self.state_fixed)
                       | set(self.state_evidence))
        doc = {fp: {"evidence": [astuple(e) for e in self.evidence.get(fp, [])],
                    "extra_receptacles": {r: asdict(p) if p else None
                                          for r, p in self.extra_receptacles.get(fp, {}).items()},
                    "view_poses": {r: sorted(astuple(p) for p in ps)
                                   for r, ps in sorted(self.view_poses.get(fp, {}).items())},
                    "state_fixed": {r: [t, astuple(p), opens, sorted(trials)]
                                    for r, (t, p, opens, trials) in sorted(self.state_fixed.get(fp, {}).items())},
                    "state_evidence": [astuple(e) for e in self.state_evidence.get(fp, [])]}
               for fp in plans}
        tmp = Path(f"{path}.tmp")
        tmp.write_text(json.dumps(doc))
        tmp.replace(path)

    def load_evidence(self, path: str | os.PathLike) -> None:
        """Add the evidence that `save_evidence` wrote (for instance `<prepared data>/evidence.json`)."""
        try:
            doc = json.loads(Path(path).read_text())
            for fp, d in doc.items():
                for rid, p in d["extra_receptacles"].items():
                    self.extra_receptacles[fp].setdefault(self.canonical(fp, rid), Pose(**p) if p else None)
                self.evidence[fp] += [Evidence(t, o, ty, tuple(pos), self.canonical(fp, r), bool(pk))
                                      for t, o, ty, pos, r, pk in d["evidence"]]
                for rid, ps in d.get("view_poses", {}).items():
                    self.view_poses[fp][self.canonical(fp, rid)].update(Pose(*p) for p in ps)
                for rid, (t, p, opens, trials) in d.get("state_fixed", {}).items():
                    self.state_fixed[fp][rid] = (t, Pose(*p), bool(opens), frozenset(trials))
                self.state_evidence[fp] += [Evidence(t, o, ty, tuple(pos), r, bool(pk))
                                            for t, o, ty, pos, r, pk in d.get("state_evidence", [])]
        except (OSError, ValueError, KeyError, TypeError) as e:
            raise DataError(str(path), "evidence", f"unreadable scene evidence: {type(e).__name__}: {e}") from e

    def _layout(self, floor_plan: str) -> Layout:
        return load_layout(self.layouts, floor_plan)

    def build(self, traj: Trajectory, own: bool = True) -> Scene:
        """The scene at the trajectory's start; `own=False` infers containment without its own evidence."""
        layout = self._layout(traj.floor_plan)
        objects: dict[str, SceneObject] = {}
        for rid, pose in layout.receptacle_poses.items():
            objects[rid] = self._object(rid, False, pose)
        for rid, pose in self.extra_receptacles.get(traj.floor_plan, {}).items():
            if rid not in objects:
                objects[rid] = self._object(rid, False, pose or layout.approach_pose(parse_object_id(rid)[1]), plans=True)
        for rid, (t, pose, opens, trials) in self.state_fixed.get(traj.floor_plan, {}).items():
            if trials - {traj.trial_id}:   # THOR's metadata says whether this instance opens
                ob = objects.get(rid) or self._object(rid, False, pose, t, plans=True)
                objects[rid] = replace(ob, openable=opens) if ob.receptacle else ob
        aliases = plan_id_aliases(traj)
        for op in traj.object_poses:
            oid = aliases.get(op.object_id, op.object_id)
            if oid not in objects:
                objects[oid] = self._object(oid, True, layout.approach_pose(op.position), op.type, op.position)
        # Objects the plan toggles or uses but that object_poses omits (lamps are fixed): add from the plan's ids,
        # each spelled as the scene spells it (one THOR object, one scene object)
        spelled = {}
        for s in traj.steps:
            for pid in (s.object_id, s.receptacle_id):
                oid = pid if not pid or pid in objects else self.canonical(traj.floor_plan, pid)
                if oid != pid:
                    spelled[pid] = oid
                if oid and oid not in objects and "Sliced" not in oid:
                    objects[oid] = self._object(oid, False, layout.approach_pose(parse_object_id(oid)[1]), plans=True)
        containment, source = self.infer_containment(traj, objects, own)
        objects = self._with_extents(traj.floor_plan, objects, containment)
        on = frozenset(oid for oid, o in objects.items()
                       if o.toggleable and any(t.get("objectType") == o.type and t.get("isOn") for t in traj.object_toggles))
        return Scene(traj.trial_id, traj.floor_plan, room_type(traj.floor_plan), traj.agent_pose, objects,
                     containment, source, self.grid(traj.floor_plan), layout.object_types, on, traj.dirty_and_empty,
                     {k: v for k, v in spelled.items() if v in objects})

    def _with_extents(self, floor_plan: str, objects: dict[str, SceneObject], containment: dict[str, str]
                      ) -> dict[str, SceneObject]:
        """Fixed objects' extent (where objects were recorded on them: this scene, the floor plan's pickups) and the
        poses the floor plan's trajectories stood at to act on them.

        THOR sees a large receptacle (counter top, cabinet, sink) where any part of it is in view, and its centre
        can lie metres from the part the agent faces; the recorded objects mark where its surface is."""
        points: dict[str, set] = defaultdict(set)
        for oid, rid in containment.items():
            points[rid].add(objects[oid].position)
        for e in self.evidence.get(floor_plan, []):
            if e.picked:
                points[e.receptacle_id].add(tuple(e.position))
        # and the poses trajectories acted on it from: THOR showed it there (roblm.alfred.camera.sees)
        views = self.view_poses.get(floor_plan, {})
        out = dict(objects)
        for rid, o in objects.items():
            if o.movable:
                continue
            used = views.get(rid, set())
            out[rid] = replace(o, extent=tuple(sorted(p for p in points[rid] if p != o.position)),
                               poses=tuple(sorted(used, key=astuple)))
        return out

    def _object(self, oid: str, movable: bool, pose: Pose | None, type_: str | None = None,
                position: tuple[float, float, float] | None = None, plans: bool = False) -> SceneObject:
        t, pos = parse_object_id(oid)
        t, pos = type_ or t, position or pos
        info = self.types.get(t)
        has = (lambda p: info is not None and info.has(p))
        return SceneObject(oid, t, pos, movable, self.types.is_receptacle(t),
                           has("Openable"), has("Toggleable"), has("Sliceable"), pose, plans)

    def infer_containment(self, traj: Trajectory, objects: dict[str, SceneObject], own: bool = True
                          ) -> tuple[dict[str, str], dict[str, str]]:
        """Containment of each movable object: own evidence, then other trajectories' nearest evidence, then geometry."""
        containment, source = {}, {}
        mine = {e.object_id: e.receptacle_id for e in own_evidence(traj)} if own else {}
        mine = {k: self.canonical(traj.floor_plan, _fix_sink_id(v, objects)) for k, v in mine.items()}
        others = [e for e in (*self.evidence.get(traj.floor_plan, []), *self.state_evidence.get(traj.floor_plan, []))
                  if e.trial_id != traj.trial_id]
        ev_pos = np.array([e.position for e in others]) if others else np.zeros((0, 3))
        fixed = [o for o in objects.values() if o.receptacle and not o.movable]
        # ALFRED never starts an episode with its goal met: the inference never places an object where that
        # would make it so (own evidence comes from the episode itself and stands)
        banned = impossible_starts(traj) if own else (lambda o, rid: False)
        for o in objects.values():
            if not o.movable:
                continue
            if o.object_id in mine:
                containment[o.object_id], source[o.object_id] = mine[o.object_id], "own"
                continue
            rid = None
            if len(others):
                # Height weighs more: shelves and cabinets stack at one (x, z).
                d = np.linalg.norm((ev_pos - np.array(o.position)) * (1.0, 3.0, 1.0), axis=1)
                # Same receptacle if another trajectory's object lay within 0.5 m of here at a similar height.
                order = np.argsort(d, kind="stable")
                for i in order[:3]:
                    e = others[i]
                    if d[i] < 0.5 and e.receptacle_id in objects and e.receptacle_id != o.object_id \
                            and not objects[e.receptacle_id].movable and not banned(o, e.receptacle_id):
                        rid = e.receptacle_id
                        break
            if rid is not None:
                containment[o.object_id], source[o.object_id] = rid, "floorplan"
                continue
            rid = self._nearest_receptacle(o, [r for r in fixed if not banned(o, r.object_id)])
            if rid is not None:
                containment[o.object_id], source[o.object_id] = rid, "geometry"
        return containment, source

    def _nearest_receptacle(self, o: SceneObject, fixed: list[SceneObject]) -> str | None:
        # Receptacles below or level with the object, compatible types preferred, horizontal distance first.
        def cost(r: SceneObject) -> float:
            dx, dy, dz = o.position[0] - r.position[0], o.position[1] - r.position[1], o.position[2] - r.position[2]
            penalty = 0.0 if self.types.compatible(o.type, r.type) else 1.0
            return math.hypot(dx, dz) + 0.5 * abs(dy) + penalty + (2.0 if dy < -0.1 else 0.0)
        near = [r for r in fixed if math.hypot(o.position[0] - r.position[0], o.position[2] - r.position[2]) <= 1.5]
        best = min(near, key=lambda r: (cost(r), r.object_id), default=None)
        return best.object_id if best else None   # nothing near: it lies on the floor


@dataclass
class ContainmentCheck:
    """Leave-one-out agreement of inferred containment with each trajectory's own evidence."""

    total: int = 0
    agree: int = 0
    by_source: dict[str, list[int]] = field(default_factory=lambda: defaultdict(lambda: [0, 0]))
    confusions: dict[tuple[str, str], int] = field(default_factory=lambda: defaultdict(int))

    def add(self, builder: SceneBuilder, traj: Trajectory) -> None:
        ev = [e for e in own_evidence(traj) if e.picked]
        if not ev:
            return
        scene = builder.build(traj, own=False)
        for e in ev:
            # the evidence's ids as the scene spells them (a coordinate rounded the other way, -00.00 as 00.00, a
            # sink's basin): one object is one id, not a confusion of two
            truth = builder.canonical(traj.floor_plan, _fix_sink_id(e.receptacle_id, scene.objects))
            got = scene.containment.get(scene.canonical(e.object_id), scene.containment.get(e.object_id))
            src = scene.containment_source.get(e.object_id, "none")
            ok = got == truth
            self.total += 1
            self.agree += ok
            self.by_source[src][0] += ok
            self.by_source[src][1] += 1
            if not ok:
                self.confusions[(truth.split("|")[0], (got or "none").split("|")[0])] += 1

    @property
    def rate(self) -> float:
        return self.agree / self.total if self.total else float("nan")

    def as_dict(self) -> dict:
        top = sorted(self.confusions.items(), key=lambda kv: -kv[1])[:10]
        return {"picked_objects": self.total, "agree": self.agree, "agreement": round(self.rate, 4),
                "by_source": {k: {"agree": v[0], "total": v[1]} for k, v in self.by_source.items()},
                "top_confusions": [{"truth": a, "inferred": b, "count": c} for (a, b), c in top]}
