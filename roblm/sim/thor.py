"""AI2-THOR backend: the Simulator interface on an `ai2thor` Controller, save/restore by teleport or replay."""
from __future__ import annotations

import math
import os
import shutil
from dataclasses import dataclass, field
from typing import Any

from roblm.alfred.trajectories import Pose, Trajectory
from roblm.errors import UserError
from roblm.sim.navigation import navigator
from roblm.alfred.scene import Scene, SceneObject
from roblm.alfred import camera as view
from roblm.options import opt
from roblm.sim.reach import check_mode
from roblm.sim.base import KNIVES, OK, ActionResult, Simulator, closed_holder, fail, holders

# Actions that change nothing but the agent's pose: undoing them is one TeleportFull.
POSE_ACTIONS = frozenset({"TeleportFull", "MoveAhead", "RotateLeft", "RotateRight", "LookUp", "LookDown"})
LOOK_DEGREES = 15          # ALFRED's camera step (roblm.sim.navigation plans in these)


class ThorUnavailable(UserError):
    """AI2-THOR cannot start here; the message names the cause."""


@dataclass
class ThorOptions:
    """How the Controller starts and how plans are executed in it."""

    platform: str = opt("auto", "thor: auto (CloudRendering with a GPU, else Linux64 on $DISPLAY), CloudRendering or "
                        "Linux64", choices=("auto", "CloudRendering", "Linux64"))
    x_display: str | None = opt(None, "thor: X display for Linux64, e.g. :0 (default: $DISPLAY)")
    width: int = opt(300, "thor: frame width, pixels")
    height: int = opt(300, "thor: frame height, pixels")
    visibility_distance: float = opt(1.5, "thor: metres within which objects can be acted on (ALFRED's)")
    grid_size: float = opt(0.25, "thor: the navigation grid, metres")
    navigation: str = opt("teleport", "thor: teleport (one TeleportFull per GotoLocation) or steps (the A* "
                          "MoveAhead/Rotate/Look actions)", choices=("teleport", "steps"))
    api: str = opt("5", "thor: action API, 5 (ai2thor 5.x: PutObject(objectId=receptacle)) or 2.1 (ALFRED's THOR "
                   "build: receptacleObjectId)", choices=("5", "2.1"))
    local_executable_path: str | None = opt(None, "thor: path of a local Unity build (offline machines)",
                                            aliases=("--thor-local-executable",))
    commit_id: str | None = opt(None, "thor: pin the Unity build by commit (ALFRED used THOR 2.1.0)")
    gpu_device: int | None = opt(None, "thor: the GPU index CloudRendering renders on")
    server_timeout: float = opt(100.0, "thor: seconds for the Unity process to answer")
    controller: str = opt("ai2thor", "thor: ai2thor (a real Controller) or standin (THOR's formats over the "
                          "symbolic scene, for dry runs)", choices=("ai2thor", "standin"))
    reach: str = "visible"               # visible: THOR judges (no forceAction); location: ALFRED's PDDL, forced

    def __post_init__(self):
        check_mode(self.reach)


def choose_platform(opts: ThorOptions) -> str:
    """CloudRendering where an NVIDIA GPU is visible, else Linux64 on an X display; the cause when neither."""
    if opts.platform != "auto":
        return opts.platform
    if shutil.which("nvidia-smi"):
        return "CloudRendering"
    if opts.x_display or os.environ.get("DISPLAY"):
        return "Linux64"
    raise ThorUnavailable("AI2-THOR needs an NVIDIA GPU (CloudRendering: nvidia-smi not found) or an X display for "
                          "Linux64 ($DISPLAY unset; start Xvfb and set --thor-x-display)")


def start_controller(opts: ThorOptions):
    """A headless ai2thor Controller, or ThorUnavailable naming why it could not start."""
    try:
        import ai2thor.platform
        from ai2thor.controller import Controller
    except ImportError as e:
        raise ThorUnavailable(f"the ai2thor package is not installed ({e}); pip install 'roblm[thor]'") from e
    platform = choose_platform(opts)
    kwargs: dict[str, Any] = dict(width=opts.width, height=opts.height, gridSize=opts.grid_size,
                                  visibilityDistance=opts.visibility_distance, snapToGrid=False,
                                  rotateStepDegrees=90, renderDepthImage=False, renderInstanceSegmentation=False,
                                  platform=getattr(ai2thor.platform, platform), server_timeout=opts.server_timeout)
    if platform == "Linux64":
        kwargs["x_display"] = opts.x_display or os.environ.get("DISPLAY", ":0").lstrip(":")
    for key in ("local_executable_path", "commit_id", "gpu_device"):
        if getattr(opts, key) is not None:
            kwargs[key] = getattr(opts, key)
    try:
        return Controller(**kwargs)
    except Exception as e:  # download failures, no Vulkan, no X server: all end here with their cause
        raise ThorUnavailable(f"AI2-THOR did not start on {platform}: {type(e).__name__}: {e} (its Unity build is "
                              f"downloaded on first start; offline machines need --thor-local-executable)") from e


@dataclass(frozen=True)
class ThorSnapshot:
    """Where to roll back to: the length of the action log and the wrapper's own state at that point."""

    log_len: int
    pose: Pose
    at: frozenset[str]
    hot: frozenset[str]
    cool: frozenset[str]
    clean: frozenset[str]
    low_actions: int
    path_m: float
    objects: tuple = field(compare=False, default=())   # metadata at save time, for checks and diagnostics


def _pose_of(agent: dict) -> Pose:
    p, r = agent["position"], agent["rotation"]
    return Pose(round(p["x"], 2), round(p["z"], 2), int(round(r["y"])) % 360, int(round(agent["cameraHorizon"])),
                round(p["y"], 4))


class ThorSimulator(Simulator):
    """ALFRED's task semantics on AI2-THOR: THOR runs the physics; heat/cool/clean are tracked as ALFRED's env does."""

    def __init__(self, controller, options: ThorOptions | None = None):
        self.c = controller
        self.opts = options or ThorOptions()
        self.reach = self.opts.reach
        self.replays = 0          # restores that needed a reset and replay (not just a teleport)

    # --- setup -------------------------------------------------------------------------------------------------
    def reset(self, scene: Scene, trajectory: Trajectory | None = None) -> None:
        """Load the floor plan and set the trajectory's object poses, toggles, dirty/empty state and agent pose."""
        self.scene, self.traj = scene, trajectory
        self.nav = navigator(scene.floor_plan, scene.grid)
        self.log: list[dict] = []
        self._setup()
        self.at: frozenset[str] = frozenset()
        self.hot = self.cool = self.clean = frozenset()
        self.low, self.path_m = 0, 0.0
        self.initial_parent = {oid: self.container(oid) for oid in self.object_ids()
                               if self._obj(oid).get("pickupable")}

    def _setup(self) -> None:
        s, t = self.scene, self.traj
        ev = self.c.reset(scene=s.floor_plan)
        self.meta = ev.metadata
        if t is not None:
            if t.object_toggles:
                self._raw("SetObjectToggles", objectToggles=list(t.object_toggles))
            if t.dirty_and_empty:
                self._raw("SetStateOfAllObjects", StateChange="CanBeDirty", forceAction=True)
                self._raw("SetStateOfAllObjects", StateChange="CanBeFilled", forceAction=False)
            poses = [{"objectName": p.name, "position": dict(zip("xyz", p.position)),
                      "rotation": dict(zip("xyz", p.rotation))} for p in t.object_poses]
            if not self._raw("SetObjectPoses", objectPoses=poses):
                raise ThorUnavailable(f"SetObjectPoses failed for {s.trial_id} in {s.floor_plan}: "
                                      f"{self.meta.get('errorMessage', '')}")
        a = s.agent
        self._raw("TeleportFull", x=a.x, y=a.y, z=a.z, rotation={"x": 0, "y": a.rotation, "z": 0},
                  horizon=a.horizon, standing=True)
        self._index(match=True)

    def _index(self, match: bool = False) -> None:
        """Map THOR objectIds to the scene's ids: matched once per reset (equal ids for the same build, else the
        nearest object of the same type), later only new objects (slices follow their parent's mapping)."""
        self.by_thor = {o["objectId"]: o for o in self.meta["objects"]}
        if match:
            self.to_scene: dict[str, str] = {}
            for tid, o in self.by_thor.items():
                base = tid if tid in self.scene.objects else None
                if base is None and "Sliced" not in tid:
                    same = [(math.dist(self._xyz(o), so.position), oid) for oid, so in self.scene.objects.items()
                            if so.type == o["objectType"]]
                    base = min(same)[1] if same and min(same)[0] < 0.3 else None
                self.to_scene[tid] = base or tid
        new = [t for t in self.by_thor if t not in self.to_scene]
        for tid in new:
            head, _, tail = tid.rpartition("|")
            self.to_scene[tid] = f"{self.to_scene[head]}|{tail}" if "Sliced" in tail and head in self.to_scene else tid
        if match or new:
            self.to_thor = {v: k for k, v in self.to_scene.items()}
            self.unmatched = sorted(oid for oid in self.scene.objects if oid not in self.to_thor)

    @staticmethod
    def _xyz(o: dict) -> tuple[float, float, float]:
        p = o["position"]
        return (p["x"], p["y"], p["z"])

    # --- the wire ----------------------------------------------------------------------------------------------
    def _raw(self, action: str, **args) -> bool:
        ev = self.c.step(action=action, **args)
        self.meta = ev.metadata
        return bool(self.meta["lastActionSuccess"])

    def _do(self, action: str, count: int = 1, **args) -> ActionResult:
        """A logged THOR step: success, or the failure with THOR's message."""
        ok = self._raw(action, **args)
        self._index()
        if not ok:
            return fail(f"thor:{action}:{self.meta.get('errorMessage', '')}".rstrip(":"))
        self.log.append({"action": action, **args})
        self.low += count
        return OK

    def _tid(self, oid: str) -> str:
        return self.to_thor.get(oid, oid)

    def _obj(self, oid: str) -> dict:
        return self.by_thor.get(self._tid(oid), {})

    # --- save / restore ----------------------------------------------------------------------------------------
    def save(self) -> ThorSnapshot:
        return ThorSnapshot(len(self.log), self.agent_pose(), self.at, self.hot, self.cool, self.clean, self.low,
                            self.path_m, tuple(sorted(self.by_thor)))

    def restore(self, snap: ThorSnapshot) -> None:
        """Teleport back when only the pose changed since `snap`; else reset the scene and replay the log to it.

        THOR has no state load: objects moved, opened, toggled or sliced are rebuilt by replaying the same
        actions from the trajectory's initial state, which is exact up to THOR's physics settling (PutObject
        places with placeStationary, so replays land where the first run did).
        """
        since = self.log[snap.log_len:]
        if not all(a["action"] in POSE_ACTIONS for a in since):
            log = self.log[:snap.log_len]
            self._setup()
            self.replays += 1
            for a in log:
                self._raw(**a)
            self.log = list(log)
        if since or self.agent_pose() != snap.pose:
            p = snap.pose
            self._raw("TeleportFull", x=p.x, y=p.y, z=p.z, rotation={"x": 0, "y": p.rotation, "z": 0},
                      horizon=p.horizon, standing=True)
            self.log = self.log[:snap.log_len]
        self._index()
        self.at, self.hot, self.cool, self.clean = snap.at, snap.hot, snap.cool, snap.clean
        self.low, self.path_m = snap.low_actions, snap.path_m

    # --- queries (read from THOR's metadata) --------------------------------------------------------------------
    def located_at(self) -> frozenset[str]:
        return self.at

    def counters(self) -> tuple[int, float]:
        return self.low, self.path_m

    def holding(self) -> str | None:
        inv = self.meta.get("inventoryObjects") or []
        return self.to_scene.get(inv[0]["objectId"], inv[0]["objectId"]) if inv else None

    def container(self, oid: str) -> str | None:
        """The innermost receptacle holding `oid` (THOR lists every receptacle an object is in)."""
        parents = [p for p in (self._obj(oid).get("parentReceptacles") or []) if p in self.by_thor]
        if not parents:
            return None
        inner = [p for p in parents if any(p in (self.by_thor[q].get("receptacleObjectIds") or []) for q in parents)]
        return self.to_scene.get((inner or parents)[0])

    def present(self, oid: str) -> bool:
        o = self._obj(oid)
        return bool(o) and not o.get("isSliced", False)

    def is_(self, prop: str, oid: str) -> bool:
        o = self._obj(oid)
        if prop == "open":
            return bool(o.get("isOpen"))
        if prop == "on":
            if self.object(oid).type == "SinkBasin":
                return bool((f := self._faucet(oid)) and self.by_thor[f].get("isToggled"))
            return bool(o.get("isToggled"))
        if prop == "sliced":
            return bool(o.get("isSliced"))
        return oid in {"clean": self.clean, "hot": self.hot, "cool": self.cool}[prop]

    def object_ids(self) -> list[str]:
        return [self.to_scene[t] for t, o in self.by_thor.items() if not o.get("isSliced")]

    def instances(self, word: str) -> list[str]:
        out = []
        for tid, o in self.by_thor.items():
            w = o["objectType"].lower()
            if not o.get("isSliced") and (w == word or (w.endswith("sliced") and w.removesuffix("sliced") == word)):
                out.append(self.to_scene[tid])
        return out

    def object(self, oid: str) -> SceneObject:
        if oid in self.scene.objects:
            return self.scene.objects[oid]
        o = self._obj(oid)
        head = oid.rpartition("|")[0]
        pose = self.scene.objects[head].pose if head in self.scene.objects else None
        return SceneObject(oid, o.get("objectType", oid.split("|")[0]), self._xyz(o) if o else (0.0, 0.0, 0.0),
                           bool(o.get("pickupable")), bool(o.get("receptacle")), bool(o.get("openable")),
                           bool(o.get("toggleable")), bool(o.get("sliceable")), pose=pose)

    def agent_pose(self) -> Pose:
        return _pose_of(self.meta["agent"])

    def moved(self, oid: str, depth: int = 0) -> bool:
        if oid not in self.initial_parent or depth > 8:
            return False
        p = self.container(oid)
        return p != self.initial_parent[oid] or (p is not None and self.moved(p, depth + 1))

    def position(self, oid: str) -> tuple[float, float, float]:
        return self._xyz(self._obj(oid))

    def top(self, oid: str) -> str:
        seen = 0
        while (p := self.container(oid)) and seen < 8:
            oid, seen = p, seen + 1
        return oid

    def reachable(self, oid: str, horizon: int | None = None) -> bool:
        """`visible`: THOR's own flag (in view, within visibilityDistance); for another camera horizon, predicted
        with roblm.alfred.camera's rule. `location`: what the agent went to, what lies in or on it, and what it holds."""
        if oid == self.holding():
            return True
        if self.reach == "location":
            return oid in self.at or self.top(oid) in self.at
        here = self.agent_pose()
        if horizon is None or horizon == here.horizon:
            return bool(self._obj(oid).get("visible"))
        o = self.object(oid)
        points = (self.position(oid),) + (o.extent if not o.movable else ())
        return closed_holder(self, oid) is None and view.sees(here, points, horizon, o.movable, view.seen_from((o.pose, *o.poses)))

    # --- actions -----------------------------------------------------------------------------------------------
    def navigate(self, pose: Pose, at: tuple[str, ...] = ()) -> ActionResult:
        route = self.nav.route(self.agent_pose(), pose)
        if not route.ok:
            return fail(route.reason)
        if self.opts.navigation == "steps":
            here, start = self.agent_pose(), self.nav.snap(self.agent_pose(), self.nav.piece[self.nav.snap(pose)[:2]])
            if (round(here.x / 0.25), round(here.z / 0.25)) != start[:2]:
                # the A* path starts at the grid cell nearest the agent (some ALFRED start poses lie off the grid)
                if not (r := self._do("TeleportFull", count=0, x=start[0] * 0.25, y=here.y, z=start[1] * 0.25,
                                      rotation={"x": 0, "y": here.rotation, "z": 0}, horizon=here.horizon,
                                      standing=True)).ok:
                    return r
            for a in route.actions:
                args = {"degrees": LOOK_DEGREES} if a.startswith("Look") else {}
                if not (r := self._do(a, **args)).ok:
                    return r
        else:
            y, rot = self.agent_pose().y, {"x": 0, "y": pose.rotation, "z": 0}
            r = self._do("TeleportFull", count=len(route.actions), x=pose.x, y=y, z=pose.z, rotation=rot,
                         horizon=pose.horizon, standing=True)
            if not r.ok:   # some interaction poses lie just off THOR's grid: stand on the grid cell A* ends at
                gx, gz, _ = self.nav.snap(pose)
                r = self._do("TeleportFull", count=len(route.actions), x=gx * 0.25, y=y, z=gz * 0.25, rotation=rot,
                             horizon=pose.horizon, standing=True)
                if not r.ok:
                    return r
        self.at = frozenset(at).union(*(holders(self, a) for a in at))
        self.path_m += route.length_m
        return ActionResult(True, "", route.actions, route.length_m)

    def look(self, horizon: int) -> ActionResult:
        here = self.agent_pose().horizon
        acts = view.look_actions(here, horizon)
        for a in acts:
            if not (r := self._do(a, degrees=LOOK_DEGREES)).ok:
                return r
        return ActionResult(True, "", acts)

    @property
    def _force(self) -> bool:
        # `location`: ALFRED's env forces interactions once the agent stands at the object; `visible`: THOR judges
        return self.reach == "location"

    def _interact(self, action: str, oid: str) -> ActionResult:
        return self._check(oid) or self._do(action, objectId=self._tid(oid), forceAction=self._force)

    def open(self, oid: str) -> ActionResult:
        if self.is_("open", oid):
            return fail("already_open")
        return self._interact("OpenObject", oid)

    def close(self, oid: str) -> ActionResult:
        if not self.is_("open", oid):
            return fail("not_open")
        r = self._interact("CloseObject", oid)
        if r.ok and self.object(oid).type == "Fridge":   # ALFRED's env: closing a fridge cools what is inside
            self.cool |= self._inside(oid)
        return r

    def pickup(self, oid: str) -> ActionResult:
        if self.holding() is not None:
            return fail("hand_full")
        return self._interact("PickupObject", oid)

    def put(self, receptacle: str) -> ActionResult:
        held = self.holding()
        if held is None:
            return fail("not_holding")
        if (bad := self._check(receptacle)):
            return bad
        rid = self._tid(receptacle)
        if self.opts.api == "2.1":
            args = dict(objectId=self._tid(held), receptacleObjectId=rid)
        else:
            args = dict(objectId=rid)
        # ALFRED's env always forces a put (thor_env.py), which lifts THOR's default receptacle-type restrictions
        return self._do("PutObject", forceAction=True, placeStationary=True, **args)

    def _inside(self, oid: str) -> frozenset[str]:
        return frozenset(self.to_scene.get(t, t) for t in (self._obj(oid).get("receptacleObjectIds") or []))

    def _faucet(self, basin: str) -> str | None:
        """The faucet that fills a sink basin: the nearest Faucet (ALFRED toggles it to clean)."""
        x, _, z = self.position(basin)
        taps = [(math.hypot(o["position"]["x"] - x, o["position"]["z"] - z), t) for t, o in self.by_thor.items()
                if o["objectType"] == "Faucet"]
        return min(taps)[1] if taps else None

    def toggle_on(self, oid: str) -> ActionResult:
        kind = self.object(oid).type
        if kind == "SinkBasin":
            if (bad := self._check(oid)):
                return bad
            tap = self._faucet(oid)
            if tap is None:
                return fail("no_faucet")
            if self.by_thor[tap].get("isToggled"):
                return fail("already_on")
            r = self._do("ToggleObjectOn", objectId=tap, forceAction=True)   # the basin was checked; its tap is not a scene object
            if r.ok:
                self.clean |= self._inside(oid)
            return r
        if self.is_("on", oid):
            return fail("already_on")
        if kind == "Microwave" and self.is_("open", oid):
            return fail("microwave_open")
        r = self._interact("ToggleObjectOn", oid)
        if r.ok and kind == "Microwave":   # ALFRED's env: switching a microwave on heats what is inside
            self.hot |= self._inside(oid)
        return r

    def toggle_off(self, oid: str) -> ActionResult:
        if not self.is_("on", oid):
            return fail("not_on")
        if self.object(oid).type == "SinkBasin":
            return self._check(oid) or self._do("ToggleObjectOff", objectId=self._faucet(oid), forceAction=True)
        return self._interact("ToggleObjectOff", oid)

    def slice(self, oid: str) -> ActionResult:
        held = self.holding()
        if held is None or self.object(held).type not in KNIVES:
            return fail("no_knife")
        if oid == held:
            return fail("object_held")
        if not self._obj(oid).get("sliceable"):
            return fail("not_sliceable") if self.present(oid) else fail("no_such_object")
        return self._interact("SliceObject", oid)


class ThorBackend:
    """One THOR controller per process (it is slow to start); each call resets it to a trajectory's start."""

    def __init__(self, options: ThorOptions | None = None, controller=None):
        self.opts = options or ThorOptions()
        if controller is None:
            if self.opts.controller == "standin":
                from roblm.sim.thor_standin import StandInController
                controller = StandInController(self.opts.visibility_distance, self.opts.grid_size)
            else:
                controller = start_controller(self.opts)
        self.controller = controller
        self.sim = ThorSimulator(controller, self.opts)

    def __call__(self, scene: Scene, trajectory: Trajectory) -> ThorSimulator:
        if hasattr(self.controller, "stage"):   # the stand-in is handed the scene that THOR would load itself
            self.controller.stage(scene)
        self.sim.reset(scene, trajectory)
        return self.sim
