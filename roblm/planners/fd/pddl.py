"""PDDL for Fast Downward: ALFRED's domain made FD-accepted, and one problem per trajectory from its Scene."""
from __future__ import annotations

import functools
import re
from dataclasses import dataclass, field
from pathlib import Path

from roblm.alfred.trajectories import Pose, Trajectory
from roblm.alfred.objects import ObjectTypes
from roblm.alfred.camera import HORIZONS, OBJECT_RADIUS_M, in_view
from roblm.alfred.scene import Scene, viewing_pose

# Type constants ALFRED's domain uses in preconditions without declaring them.
DOMAIN_CONSTANTS = {"rtype": ("SinkBasinType", "MicrowaveType", "FridgeType"), "otype": ("KnifeType", "ButterKnifeType")}


@functools.lru_cache(maxsize=4)
def fd_domain(path: str) -> str:
    """ALFRED's `PutTaskExtended_domain.pddl`, transformed once for Fast Downward.

    What changes, and why (the semantics of every action's preconditions and effects stay as they are):
    - the numeric functions `(distance ?from ?to)` and `(totalCost)` and every `(increase (totalCost) ...)` are
      removed: FD's translator accepts action costs only as `(total-cost)` with typed, static cost functions,
      and the baseline is satisficing (lazy greedy), where costs do not change which plans are valid;
    - `(:constants ...)` declares the type constants the actions name (`SinkBasinType`, `KnifeType`, ...), which
      the original uses undeclared;
    - `:equality` joins `:adl`'s requirements for goals that need two distinct objects (pick two);
    - SliceObject requires its object not yet cleaned, heated or cooled: in THOR slices are new objects and
      ALFRED's env tracks those states by object id, so a state given before slicing is lost (the original
      lets a planner clean a tomato and slice it afterwards, which no robot's slices would show).
    """
    text = Path(path).read_text()
    text = re.sub(r";[^\n]*", "", text)                                   # comments (some hold parentheses)
    text = re.sub(r"\(:functions[^()]*(\([^()]*\)[^()]*)*\)", "", text)    # the numeric functions block
    text = re.sub(r"\(increase\s*\(totalCost\)\s*(\([^()]*\)|\d+)\s*\)", "", text)
    text = text.replace("(:requirements\n  :adl\n )", "(:requirements :adl :equality)")
    text = re.sub(r"\(:requirements\s+:adl\s*\)", "(:requirements :adl :equality)", text)
    text, n = re.subn(r"(\(:action SliceObject.*?\(sliceable \?co\))",
                      r"\1\n                (not (isClean ?co)) (not (isHot ?co)) (not (isCool ?co))", text, count=1, flags=re.S)
    if n != 1:
        raise ValueError(f"{path}: SliceObject's precondition not found (is this ALFRED's PutTaskExtended domain?)")
    consts = " ".join(f"{' '.join(v)} - {k}" for k, v in DOMAIN_CONSTANTS.items())
    text = re.sub(r"(\(:predicates)", f"(:constants {consts})\n \\1", text, count=1)
    if "totalCost" in text or "(:constants" not in text:
        raise ValueError(f"{path}: the domain transform did not apply (is this ALFRED's PutTaskExtended domain?)")
    return text


def pddl_name(oid: str) -> str:
    """A PDDL-safe name for an AI2-THOR objectId: `Apple|+01.23|+00.95|-00.61` -> `apple_p01_23_p00_95_m00_61`."""
    return re.sub(r"[^a-z0-9_]", "", oid.lower().replace("|", "_").replace("+", "p").replace("-", "m").replace(".", "_"))


def loc_name(p: Pose) -> str:
    gx, gz = p.grid
    return f"loc_{gx}_{gz}_{p.rotation // 90}_{p.horizon}".replace("-", "m")


@dataclass
class Problem:
    text: str
    names: dict[str, str]                      # PDDL name -> objectId (or location name -> Pose)
    words: dict[str, str] = field(default_factory=dict)   # PDDL name -> argument word
    locations: dict[str, Pose] = field(default_factory=dict)


# The appliance each state change needs (ALFRED's domain: CleanObject at a SinkBasin, HeatObject at a Microwave,
# CoolObject at a Fridge).
APPLIANCE = {"pick_clean_then_place_in_recep": "SinkBasin", "pick_heat_then_place_in_recep": "Microwave",
             "pick_cool_then_place_in_recep": "Fridge"}


def problem(scene: Scene, traj: Trajectory, types: ObjectTypes, prune: bool = True) -> Problem:
    """The PDDL problem of a trajectory: its scene's objects, receptacles, locations, initial facts and goal.

    `prune` keeps only the fixed receptacles a plan for this goal can use (those holding the goal's objects, the
    goal's receptacle type, the task's appliance) and the lamps of the goal's type: every operator FD grounds is
    multiplied by the locations, so this is where the translator's time goes. A plan of the pruned problem is a
    plan of the full one (it names only objects both have, with the same facts); the solver falls back to the
    full problem when the pruned one is unsolvable."""
    # Only the goal's object types (and knives for slicing) and whatever holds them: the other movable objects
    # never need to move, and leaving them out shrinks the grounded task about tenfold (translation dominated).
    relevant = set(_goal_types(traj)) | ({"Knife", "ButterKnife"} if traj.pddl_params.get("object_sliced") else set())
    relevant = {t.removesuffix("Sliced") for t in relevant}
    keep = {o.object_id for o in scene.objects.values() if o.movable and o.type in relevant}
    for oid in list(keep):
        holder = scene.containment.get(oid)
        if holder in scene.objects and scene.objects[holder].movable:
            keep.add(holder)
    movable = [o for o in scene.objects.values() if o.object_id in keep]
    fixed = [o for o in scene.objects.values() if not o.movable and o.receptacle and o.pose is not None]
    # Toggleable fixed objects (lamps) are PDDL objects too: ToggleObject takes an object.
    lamps = [o for o in scene.objects.values() if not o.movable and not o.receptacle and o.toggleable and o.pose]
    if prune:
        fixed, lamps = _usable(scene, traj, keep, fixed, lamps)
    names, words, locs = {}, {}, {}
    for o in movable + fixed + lamps:
        n = pddl_name(o.object_id)
        names[n], words[n] = o.object_id, o.word
    start = Pose(scene.agent.x, scene.agent.z, scene.agent.rotation, scene.agent.horizon)
    for p in [start] + [o.pose for o in fixed + lamps]:
        locs.setdefault(loc_name(p), p)
    rec_loc = {o.object_id: loc_name(o.pose) for o in fixed}
    init = ["(atLocation agent1 %s)" % loc_name(start)]
    for o in fixed:
        n = pddl_name(o.object_id)
        init += [f"(receptacleAtLocation {n} {rec_loc[o.object_id]})", f"(receptacleType {n} {o.type}Type)"]
        if o.openable:
            init.append(f"(openable {n})")
    for o in lamps:
        n = pddl_name(o.object_id)
        init += [f"(objectAtLocation {n} {loc_name(o.pose)})", f"(objectType {n} {o.type}Type)", f"(toggleable {n})"]
        if o.object_id in scene.toggled_on:
            init.append(f"(isOn {n})")
    for o in movable:
        init += _movable_facts(o, scene, types, rec_loc, locs)
    otypes = sorted(({o.type + "Type" for o in movable + lamps} | {t.removesuffix("Sliced") + "Type" for t in _goal_types(traj)})
                    - set(DOMAIN_CONSTANTS["otype"]))
    parent = traj.pddl_params.get("parent_target", "")
    rtypes = sorted(({o.type + "Type" for o in fixed} | ({parent + "Type"} if parent else set()))
                    - set(DOMAIN_CONSTANTS["rtype"]))
    objects = (["agent1 - agent"] + [f"{n} - location" for n in sorted(locs)]
               + [f"{pddl_name(o.object_id)} - receptacle" for o in fixed]
               + [f"{pddl_name(o.object_id)} - object" for o in movable + lamps]
               + [f"{t} - otype" for t in otypes] + [f"{t} - rtype" for t in rtypes])
    text = (f"(define (problem {pddl_name(traj.trial_id)})\n (:domain put_task)\n (:objects\n  "
            + "\n  ".join(objects) + "\n )\n (:init\n  " + "\n  ".join(init) + "\n )\n (:goal " + goal(traj) + ")\n)\n")
    return Problem(text, names, words, locs)


def _movable_facts(o, scene: Scene, types: ObjectTypes, rec_loc: dict, locs: dict) -> list[str]:
    """A movable object's facts: its type and properties, what holds it, and where it is (a location of its own
    where it is out of view from its receptacle's pose; on the floor, where the agent would stand); `locs` gains the
    locations it adds."""
    facts = []
    n = pddl_name(o.object_id)
    facts.append(f"(objectType {n} {o.type}Type)")
    info = types.get(o.type)
    for prop, pred in (("Heatable", "heatable"), ("Coolable", "coolable"), ("Cleanable", "cleanable"),
                       ("Sliceable", "sliceable"), ("Toggleable", "toggleable")):
        if info is not None and info.has(prop):
            facts.append(f"({pred} {n})")
    if o.receptacle:
        facts.append(f"(isReceptacleObject {n})")
    holder = scene.containment.get(o.object_id)
    outer = holder
    if holder in scene.objects and scene.objects[holder].movable:
        facts.append(f"(inReceptacleObject {n} {pddl_name(holder)})")
        outer = scene.containment.get(holder)
    if outer in rec_loc:
        loc = rec_loc[outer]
        own = _own_location(scene, o, scene.objects[outer])
        if own is not None:   # out of view from the receptacle's pose: the object has a location of its own
            loc = loc_name(own)
            locs.setdefault(loc, own)
        facts += [f"(inReceptacle {n} {pddl_name(outer)})", f"(objectAtLocation {n} {loc})"]
    else:  # on the floor: where the agent would stand to reach it
        lp = o.pose
        locs.setdefault(loc_name(lp), lp)
        facts.append(f"(objectAtLocation {n} {loc_name(lp)})")
    return facts


def _usable(scene: Scene, traj: Trajectory, keep: set[str], fixed: list, lamps: list) -> tuple[list, list]:
    """The fixed receptacles and lamps a plan for the trajectory's goal can touch."""
    p = traj.pddl_params
    parent = p.get("parent_target", "")
    types = {parent} | ({"SinkBasin"} if parent == "Sink" else set()) | ({"BathtubBasin"} if parent == "Bathtub" else set())
    types |= {APPLIANCE[traj.task_type]} if traj.task_type in APPLIANCE else set()
    holders = set()
    for oid in keep:     # the fixed receptacle around each kept object (through a movable receptacle)
        h = scene.containment.get(oid)
        while h in scene.objects and scene.objects[h].movable:
            h = scene.containment.get(h)
        holders.add(h)
    lamp = p.get("toggle_target")
    return ([o for o in fixed if o.type in types or o.object_id in holders],
            [o for o in lamps if lamp and o.type == lamp])


def _own_location(scene: Scene, o, receptacle) -> Pose | None:
    """Where to stand for an object the camera cannot see from its (open-topped) receptacle's pose at any horizon:
    a pose facing it. In ALFRED's PDDL an object's location is where the agent interacts with it; a 3 m counter
    top's one pose does not see both of its ends."""
    if receptacle.openable or receptacle.pose is None:
        return None
    if any(in_view(receptacle.pose, o.position, h, OBJECT_RADIUS_M) for h in HORIZONS):
        return None
    return viewing_pose(scene.grid, o.position)


def _goal_types(traj: Trajectory) -> list[str]:
    p = traj.pddl_params
    return [t for t in (p.get("object_target"), p.get("mrecep_target"), p.get("toggle_target")) if t]


def _parent(var: str, parent: str) -> str:
    alts = [parent] + (["SinkBasin"] if parent == "Sink" else []) + (["BathtubBasin"] if parent == "Bathtub" else [])
    return "(or " + " ".join(f"(receptacleType {var} {a}Type)" for a in alts) + ")"


def goal(traj: Trajectory) -> str:
    """ALFRED's goal for the task type (gen/goal_library.py; sliced targets: the whole object, sliced, stands for
    a slice): pick two wants both objects in one receptacle, look at wants the agent at the lit lamp's location."""
    p, t = traj.pddl_params, traj.task_type
    obj = p["object_target"].removesuffix("Sliced")
    sliced = " (isSliced ?o)" if p.get("object_sliced") else ""
    parent = p.get("parent_target", "")
    if t == "pick_and_place_simple":
        return f"(exists (?o - object ?r - receptacle) (and (objectType ?o {obj}Type) {_parent('?r', parent)} (inReceptacle ?o ?r){sliced}))"
    if t == "pick_two_obj_and_place":
        s2 = sliced.replace("?o", "?o2")
        return (f"(exists (?o ?o2 - object ?r - receptacle) (and (objectType ?o {obj}Type) (objectType ?o2 {obj}Type) "
                f"(not (= ?o ?o2)) {_parent('?r', parent)} (inReceptacle ?o ?r) "
                f"(inReceptacle ?o2 ?r){sliced}{s2}))")
    if t == "look_at_obj_in_light":
        lamp = p["toggle_target"]
        return (f"(exists (?o ?l - object ?x - location) (and (objectType ?o {obj}Type) (holds agent1 ?o) "
                f"(objectType ?l {lamp}Type) (isOn ?l) (objectAtLocation ?l ?x) (atLocation agent1 ?x){sliced}))")
    if t in ("pick_clean_then_place_in_recep", "pick_heat_then_place_in_recep", "pick_cool_then_place_in_recep"):
        prop = {"pick_clean_then_place_in_recep": "isClean", "pick_heat_then_place_in_recep": "isHot",
                "pick_cool_then_place_in_recep": "isCool"}[t]
        return (f"(exists (?o - object ?r - receptacle) (and (objectType ?o {obj}Type) {_parent('?r', parent)} "
                f"(inReceptacle ?o ?r) ({prop} ?o){sliced}))")
    if t == "pick_and_place_with_movable_recep":
        m = p["mrecep_target"]
        return (f"(exists (?o ?m - object ?r - receptacle) (and (objectType ?o {obj}Type) (objectType ?m {m}Type) "
                f"{_parent('?r', parent)} (inReceptacleObject ?o ?m) (inReceptacle ?m ?r){sliced}))")
    raise ValueError(f"no PDDL goal for task type {t!r}")
