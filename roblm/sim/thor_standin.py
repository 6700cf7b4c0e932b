"""A stand-in for ai2thor's Controller: THOR's request and metadata formats over a scene, for tests and dry runs.

It answers `reset(scene=...)` and `step(action=..., **args)` with events whose `metadata` has the shape of
AI2-THOR's (objects with objectId, objectType, position, rotation, visible, isOpen, isToggled, isSliced,
parentReceptacles, receptacleObjectIds, pickupable, ...; agent; inventoryObjects; lastActionSuccess;
errorMessage). Its physics is roblm's scene reconstruction: where SetObjectPoses puts an object, its container
is the one `roblm.alfred.scene` reconstructed. It is no evidence about THOR's physics, only about the backend's
translation to and from THOR's API.
"""
from __future__ import annotations

import copy
import math
from collections.abc import Callable
from dataclasses import dataclass

from roblm.alfred.trajectories import Pose, object_id
from roblm.alfred.camera import nearest_in_view, seen_from, sees
from roblm.alfred.scene import Scene
from roblm.sim.symbolic import SLICES

OBJECT_KEYS = ("objectId", "objectType", "name", "position", "rotation", "visible", "isInteractable", "receptacle",
               "toggleable", "isToggled", "breakable", "isBroken", "canFillWithLiquid", "isFilledWithLiquid",
               "dirtyable", "isDirty", "canBeUsedUp", "isUsedUp", "cookable", "isCooked", "temperature",
               "isHeatSource", "isColdSource", "sliceable", "isSliced", "openable", "isOpen", "openness",
               "pickupable", "isPickedUp", "moveable", "mass", "salientMaterials", "receptacleObjectIds", "distance",
               "parentReceptacles", "isMoving")


@dataclass
class Event:
    """What Controller.step returns, as far as the backend reads it."""

    metadata: dict


def _thor_object(oid: str, type_: str, pos: tuple[float, float, float], **flags) -> dict:
    o = {k: False for k in OBJECT_KEYS}
    o |= {"objectId": oid, "objectType": type_, "name": oid.replace("|", "_"), "position": dict(zip("xyz", pos)),
          "rotation": {"x": 0.0, "y": 0.0, "z": 0.0}, "temperature": "RoomTemp", "openness": 0.0, "mass": 0.0,
          "salientMaterials": None, "receptacleObjectIds": None, "distance": 0.0, "parentReceptacles": None}
    return o | flags


class StandInController:
    """ai2thor.controller.Controller's `reset` and `step`, over a staged roblm Scene."""

    def __init__(self, visibility_distance: float = 1.5, grid_size: float = 0.25,
                 fits: Callable[[str, str], bool] | None = None):
        self.visibility = visibility_distance
        self.grid = grid_size
        self.fits = fits   # (object type, receptacle type) -> THOR's default placement rule; forceAction lifts it
        self.staged: Scene | None = None
        self.requests: list[dict] = []   # every request, as THOR would receive it
        self.steps = 0

    def stage(self, scene: Scene) -> None:
        """The scene the next reset loads (THOR loads it from its build; the stand-in needs to be given it)."""
        self.staged = scene

    # --- the Controller API --------------------------------------------------------------------------------------
    def reset(self, scene: str | None = None, **init_params) -> Event:
        s = self.staged
        if s is None or s.floor_plan != scene:
            raise ValueError(f"stand-in has no scene staged for {scene!r}")
        self.requests.append({"action": "Reset", "scene": scene} | init_params)
        self.objects: dict[str, dict] = {}
        for oid, o in s.objects.items():
            self.objects[oid] = _thor_object(oid, o.type, o.position, receptacle=o.receptacle, openable=o.openable,
                                             toggleable=o.toggleable, sliceable=o.sliceable, pickupable=o.movable,
                                             moveable=o.movable, receptacleObjectIds=[] if o.receptacle else None)
        self.agent = {"name": "agent", "position": {"x": s.agent.x, "y": s.agent.y, "z": s.agent.z},
                      "rotation": {"x": 0.0, "y": float(s.agent.rotation), "z": 0.0},
                      "cameraHorizon": float(s.agent.horizon), "isStanding": True, "inHighFrictionArea": False}
        self.held: str | None = None
        for oid, o in s.objects.items():
            if o.type == "SinkBasin":   # THOR's sinks have a faucet; roblm's scenes leave faucets out
                fid = object_id("Faucet", o.position)
                self.objects[fid] = _thor_object(fid, "Faucet", o.position, toggleable=True)
        self._place_initial()
        return self._event("Reset", True)

    def step(self, action=None, **args) -> Event:
        if isinstance(action, dict):
            args, action = {**action, **args}, action["action"]
        self.requests.append({"action": action} | copy.deepcopy(args))
        self.steps += 1
        handler = getattr(self, f"_a_{action}", None)
        if handler is None:
            return self._event(action, False, f"Invalid action: {action}")
        err = handler(**args)
        return self._event(action, err is None, err or "")

    def stop(self) -> None:
        pass

    # --- state -------------------------------------------------------------------------------------------------
    def _place_initial(self) -> None:
        for oid, o in self.objects.items():
            rec = self.staged.containment.get(oid)
            if o["pickupable"] and rec in self.objects:
                self._put_into(oid, rec, move=False)

    def _parents(self, rid: str) -> list[str]:
        return [rid] + list(self.objects[rid]["parentReceptacles"] or [])

    def _put_into(self, oid: str, rid: str, move: bool = True) -> None:
        self._take_out(oid)
        o = self.objects[oid]
        o["parentReceptacles"] = self._parents(rid)
        if move:   # where PutObject lands an object: the receptacle's point in view nearest the camera
            r = self.objects[rid]
            spot = nearest_in_view(self._pose(), self._points(r)) if not r["pickupable"] else None
            o["position"] = dict(zip("xyz", spot)) if spot else dict(r["position"])
        self.objects[rid]["receptacleObjectIds"] = (self.objects[rid]["receptacleObjectIds"] or []) + [oid]
        for k in self._contents(oid):
            self.objects[k]["parentReceptacles"] = [oid] + o["parentReceptacles"]
            self.objects[k]["position"] = dict(o["position"])

    def _take_out(self, oid: str) -> None:
        for p in self.objects[oid]["parentReceptacles"] or []:
            ids = self.objects[p]["receptacleObjectIds"] or []
            if oid in ids:
                ids.remove(oid)
        self.objects[oid]["parentReceptacles"] = []

    def _contents(self, rid: str) -> list[str]:
        return list(self.objects[rid]["receptacleObjectIds"] or [])

    def _pose(self) -> Pose:
        a = self.agent
        return Pose(a["position"]["x"], a["position"]["z"], int(round(a["rotation"]["y"])) % 360,
                    int(round(a["cameraHorizon"])), a["position"]["y"])

    def _points(self, o: dict) -> tuple:
        """The object's position, and for a fixed receptacle its extent (the same points the symbolic backend uses)."""
        so = self.staged.objects.get(o["objectId"])
        pos = tuple(o["position"][k] for k in "xyz")
        return (pos,) + (so.extent if so is not None and not so.movable else ())

    def _visible(self, o: dict) -> bool:
        """roblm.alfred.camera's `visible` rule, as the symbolic backend applies it (THOR would render and raycast)."""
        if o["objectId"] == self.held:
            return True
        for p in o["parentReceptacles"] or []:
            if self.objects[p]["openable"] and not self.objects[p]["isOpen"]:
                return False   # enclosed objects are out of view
        so = self.staged.objects.get(o["objectId"])
        if so is not None and not so.movable:
            return sees(self._pose(), self._points(o), None, False, seen_from((so.pose, *so.poses)))
        return sees(self._pose(), self._points(o), None, True)

    def _event(self, action: str, ok: bool, error: str = "") -> Event:
        a = self.agent["position"]
        objs = []
        for o in self.objects.values():
            o = copy.deepcopy(o)
            o["distance"] = math.dist((a["x"], a["y"], a["z"]), tuple(o["position"][k] for k in "xyz"))
            o["visible"] = o["isInteractable"] = self._visible(o)
            o["isPickedUp"] = o["objectId"] == self.held
            objs.append(o)
        inv = [{"objectId": self.held, "objectType": self.objects[self.held]["objectType"]}] if self.held else []
        return Event({"objects": objs, "agent": copy.deepcopy(self.agent), "inventoryObjects": inv,
                      "lastAction": action, "lastActionSuccess": ok, "errorMessage": error, "actionReturn": None,
                      "sceneName": self.staged.floor_plan, "screenWidth": 300, "screenHeight": 300})

    def _target(self, objectId: str, forceAction: bool = False) -> tuple[dict | None, str | None]:
        o = self.objects.get(objectId)
        if o is None:
            return None, f"Object ID appears to be invalid: {objectId}"
        if not forceAction and not self._visible(o):
            return None, f"{objectId} is not visible"
        return o, None

    # --- actions (the subset ALFRED uses) ------------------------------------------------------------------------
    def _a_TeleportFull(self, x, y, z, rotation, horizon, standing=True, **_):
        if (round(x / self.grid), round(z / self.grid)) not in self.staged.grid:
            return f"Teleport target ({x}, {z}) is not a reachable position"
        rot = rotation["y"] if isinstance(rotation, dict) else rotation
        self.agent["position"] = {"x": x, "y": y, "z": z}
        self.agent["rotation"] = {"x": 0.0, "y": float(rot), "z": 0.0}
        self.agent["cameraHorizon"] = float(horizon)
        self.agent["isStanding"] = standing
        return None

    def _a_MoveAhead(self, moveMagnitude=None, **_):
        step = moveMagnitude or self.grid
        r = math.radians(self.agent["rotation"]["y"])
        p = self.agent["position"]
        # no collision model: the stand-in trusts the A* path (which bridges small gaps in the layout grid)
        p["x"], p["z"] = round(p["x"] + step * math.sin(r), 2), round(p["z"] + step * math.cos(r), 2)
        return None

    def _rotate(self, sign: int, degrees=None):
        self.agent["rotation"]["y"] = float((self.agent["rotation"]["y"] + sign * (degrees or 90)) % 360)

    def _a_RotateLeft(self, degrees=None, **_):
        self._rotate(-1, degrees)

    def _a_RotateRight(self, degrees=None, **_):
        self._rotate(1, degrees)

    def _look(self, sign: int, degrees):
        h = self.agent["cameraHorizon"] + sign * degrees
        if not -30 <= h <= 60:
            return f"can't look beyond {h} degrees"
        self.agent["cameraHorizon"] = float(h)
        return None

    def _a_LookDown(self, degrees=30, **_):
        return self._look(1, degrees)

    def _a_LookUp(self, degrees=30, **_):
        return self._look(-1, degrees)

    def _a_SetObjectPoses(self, objectPoses, **_):
        keep = {}
        for p in objectPoses:
            type_ = p["objectName"].split("_")[0]
            pos = tuple(p["position"][k] for k in "xyz")
            keep[object_id(type_, pos)] = p
        for oid in [k for k, o in self.objects.items() if o["pickupable"] and k not in keep]:
            self._take_out(oid)
            del self.objects[oid]   # THOR removes moveable objects that the poses leave out
        for oid, p in keep.items():
            if oid not in self.objects:
                return f"no object named {p['objectName']}"
            self.objects[oid]["rotation"] = dict(p["rotation"])
        return None

    def _a_SetObjectToggles(self, objectToggles, **_):
        for t in objectToggles:
            for o in self.objects.values():
                if o["objectType"] == t["objectType"] and o["toggleable"]:
                    o["isToggled"] = bool(t["isOn"])
        return None

    def _a_SetStateOfAllObjects(self, StateChange, forceAction=False, **_):
        return None

    def _a_OpenObject(self, objectId, forceAction=False, **_):
        o, err = self._target(objectId, forceAction)
        if err or not o["openable"] or o["isOpen"]:
            return err or f"{objectId} can't be opened"
        o["isOpen"], o["openness"] = True, 1.0
        return None

    def _a_CloseObject(self, objectId, forceAction=False, **_):
        o, err = self._target(objectId, forceAction)
        if err or not o["isOpen"]:
            return err or f"{objectId} is not open"
        o["isOpen"], o["openness"] = False, 0.0
        return None

    def _a_PickupObject(self, objectId, forceAction=False, **_):
        o, err = self._target(objectId, forceAction)
        if err:
            return err
        if self.held is not None:
            return "Agent hand has something in it already! Can't pick up anything else"
        if not o["pickupable"]:
            return f"{objectId} must have the Pickupable property"
        if any(self.objects[p]["openable"] and not self.objects[p]["isOpen"] for p in o["parentReceptacles"] or []):
            return f"{objectId} is inside a closed receptacle"
        self._take_out(objectId)
        self.held = objectId
        for k in self._contents(objectId):
            self.objects[k]["parentReceptacles"] = [objectId]
        return None

    def _a_PutObject(self, objectId, forceAction=False, placeStationary=True, receptacleObjectId=None, **_):
        rid = receptacleObjectId or objectId   # THOR 2.1: objectId is the held object; THOR 5: the receptacle
        r, err = self._target(rid, forceAction)
        if err:
            return err
        if self.held is None:
            return "Nothing in Hand to put"
        if not r["receptacle"]:
            return f"{rid} is not a receptacle"
        if r["openable"] and not r["isOpen"]:
            return f"{rid} is closed"
        if not forceAction and self.fits and not self.fits(self.objects[self.held]["objectType"], r["objectType"]):
            return f"{self.held} cannot be placed in {rid}"
        held, self.held = self.held, None
        self._put_into(held, rid)
        return None

    def _a_ToggleObjectOn(self, objectId, forceAction=False, **_):
        o, err = self._target(objectId, forceAction)
        if err or not o["toggleable"] or o["isToggled"]:
            return err or f"{objectId} can't be toggled on"
        o["isToggled"] = True
        return None

    def _a_ToggleObjectOff(self, objectId, forceAction=False, **_):
        o, err = self._target(objectId, forceAction)
        if err or not o["isToggled"]:
            return err or f"{objectId} is not on"
        o["isToggled"] = False
        return None

    def _a_SliceObject(self, objectId, forceAction=False, **_):
        o, err = self._target(objectId, forceAction)
        if err or not o["sliceable"] or o["isSliced"]:
            return err or f"{objectId} can't be sliced"
        o["isSliced"] = True
        where = (o["parentReceptacles"] or [None])[0]
        for k in range(1, SLICES + 1):
            sid = f"{objectId}|{o['objectType']}Sliced_{k}"
            pos = tuple(o["position"][c] for c in "xyz")
            self.objects[sid] = _thor_object(sid, o["objectType"] + "Sliced", pos, pickupable=True, moveable=True)
            if where:
                self._put_into(sid, where, move=False)
        return None
