"""ALFRED's goal conditions per task type, counted as the leaderboard's judge counts them, on THOR-style metadata.

The judge reads what ALFRED's own one reads (`env/tasks.py`): THOR's `objects` (`objectId`, `pickupable`,
`receptacle`, `receptacleObjectIds`, `toggleable`, `isToggled`, `visible`, `parentReceptacles`), the
`inventoryObjects`, and the env's cleaned, heated and cooled id sets. `thor_metadata` and `env_marks` write a
roblm simulator's state in those terms; a live THOR event's metadata can be judged as it is.
"""
from __future__ import annotations

import functools
from collections import defaultdict
from dataclasses import dataclass

from roblm.alfred.trajectories import TASK_TYPES
from roblm.sim.base import Simulator, holders

# alfred: a goal's type names every object whose objectId contains it (the leaderboard's substring test: a Pencil
# counts for Pen, a slice for its whole type); exact: the object's type must be the goal's.
GOAL_RULES = ("alfred", "exact")
_MARKED = {"pick_clean_then_place_in_recep": "cleaned", "pick_heat_then_place_in_recep": "heated",
           "pick_cool_then_place_in_recep": "cooled"}


def check_rules(rules: str) -> str:
    if rules not in GOAL_RULES:
        raise ValueError(f"goal rules must be one of {', '.join(GOAL_RULES)}, not {rules!r}")
    return rules


@dataclass(frozen=True)
class GoalResult:
    satisfied: int
    total: int

    @property
    def success(self) -> bool:
        return self.satisfied == self.total

    @property
    def fraction(self) -> float:
        return self.satisfied / self.total if self.total else 0.0


def targets(pddl: dict) -> dict[str, str]:
    """The task's object, parent, toggle and movable-receptacle types; a sliced goal's object is `<type>Sliced`."""
    out = {k: pddl.get(f"{k}_target") or "" for k in ("object", "parent", "toggle", "mrecep")}
    if pddl.get("object_sliced"):
        out["object"] += "Sliced"
    return out


def names(rules: str, name: str, obj: dict) -> bool:
    """Whether a goal's type `name` names the THOR object `obj` under the rules."""
    return names_id(rules, name, obj["objectId"], obj["objectType"])


@functools.lru_cache(maxsize=1024)
def _named(rules: str, used: tuple[str, ...], objects: tuple[tuple[str, str], ...]) -> frozenset[str]:
    """The ids among `objects` ((id, type), ...) that one of the names in `used` names (a scene's, once)."""
    return frozenset(o for o, t in objects if any(names_id(rules, n, o, t) for n in used))


def names_id(rules: str, name: str, oid: str, type_: str) -> bool:
    """`names` of an object given by its id and type."""
    if rules == "alfred":
        return name in oid               # case-sensitive, as the leaderboard's: "Glassbottle" names no GlassBottle
    t, n = type_.lower(), name.lower()
    return t == n or t == n + "basin"    # the Sink a goal names is THOR's SinkBasin (likewise Bathtub)


def judge(metadata: dict, marks: dict[str, set[str]], task_type: str, pddl: dict, rules: str = "alfred") -> GoalResult:
    """(satisfied, total) of a task's goal conditions on THOR metadata and the env's marked sets."""
    tg = targets(pddl)
    objs = metadata["objects"]

    def having(name: str, prop: str) -> list[dict]:
        return [o for o in objs if o[prop] and names(rules, name, o)]

    def contents(o: dict) -> list[str]:
        return o["receptacleObjectIds"] or []

    pickupables = having(tg["object"], "pickupable")
    picked = {p["objectId"] for p in pickupables}
    s, ts = 0, 0
    if "Sliced" in tg["object"]:
        # a slice exists only once the target was sliced
        n_sliced = sum("Sliced" in p["objectId"] for p in pickupables)
        two = task_type == "pick_two_obj_and_place"
        ts += 2 if two else 1
        s += min(n_sliced, 2) if two else int(n_sliced >= 1)
    if task_type == "look_at_obj_in_light":
        ts += 2
        inv = metadata.get("inventoryObjects") or []
        s += bool(inv) and inv[0]["objectId"] in picked
        s += any(t["isToggled"] and t["visible"] for t in having(tg["toggle"], "toggleable"))
        return GoalResult(int(s), ts)
    receptacles = having(tg["parent"], "receptacle")
    if task_type == "pick_and_place_simple":
        ts += 1
        s += any(p in contents(r) for r in receptacles for p in picked)
    elif task_type == "pick_two_obj_and_place":
        ts += 2
        # one receptacle instance must hold both: the best one counts
        s += min(max((sum(p in contents(r) for p in picked) for r in receptacles), default=0), 2)
    elif task_type in _MARKED:
        ts += 3
        done = marks.get(_MARKED[task_type], set())
        in_place = {p for r in receptacles for p in contents(r) if p in picked}
        treated = {p for p in picked if p in done}
        s += bool(in_place) + bool(treated) + bool(in_place & treated)
    elif task_type == "pick_and_place_with_movable_recep":
        ts += 3
        movables = having(tg["mrecep"], "pickupable")
        rids = {r["objectId"] for r in receptacles}
        s += any(p in contents(m) for m in movables for p in picked)
        s += any(m["objectId"] in contents(r) for r in receptacles for m in movables)
        s += any(any(p in contents(m) for p in picked) and rids & set(m["parentReceptacles"])
                 for m in movables if m["parentReceptacles"] is not None and m["receptacleObjectIds"] is not None)
    else:
        raise ValueError(f"unknown task type {task_type!r}")
    return GoalResult(int(s), ts)


def seen(sim: Simulator, oid: str) -> bool:
    """THOR's `visible` for the judge: under `visible` the camera rule from the agent's pose now; under `location`,
    at the object's location (what the agent went to, or lies in or on it)."""
    return oid != sim.holding() and sim.reachable(oid)


def thor_metadata(sim: Simulator, only: set[str] | None = None, among: set[str] | None = None) -> dict:
    """The simulator's state as THOR's event metadata (`objects`, `inventoryObjects`); `only`: the `visible` test
    (the one costly field) for these ids alone, False for the rest; `among`: the entries of these objects alone
    (their fields as in the whole metadata: what they hold counts every object)."""
    ids = sim.object_ids()
    inside: dict[str, list[str]] = defaultdict(list)
    for o in ids:
        if (c := sim.container(o)) is not None:
            inside[c].append(o)
    held = sim.holding()
    objs = []
    for o in (ids if among is None else [o for o in ids if o in among]):
        ob = sim.object(o)
        up = holders(sim, o)
        objs.append({"objectId": o, "objectType": ob.type, "pickupable": ob.movable, "receptacle": ob.receptacle,
                     "receptacleObjectIds": sorted(inside[o]) if ob.receptacle else None,
                     "parentReceptacles": up or None, "toggleable": ob.toggleable, "isToggled": sim.is_("on", o),
                     "openable": ob.openable, "isOpen": sim.is_("open", o), "sliceable": ob.sliceable,
                     "isSliced": sim.is_("sliced", o), "isPickedUp": o == held,
                     "visible": (only is None or o in only) and seen(sim, o)})
    inv = [{"objectId": held, "objectType": sim.object(held).type}] if held is not None else []
    return {"objects": objs, "inventoryObjects": inv}


def env_marks(sim: Simulator, among: set[str] | None = None) -> dict[str, set[str]]:
    """ALFRED's env's sets (thor_env.py): what was in the sink when a faucet went on, in the microwave when it went
    on, in the fridge when it closed (objects present at that moment; a later slice is a new id, unmarked);
    `among`: of these objects alone."""
    ids = sim.object_ids() if among is None else [o for o in sim.object_ids() if o in among]
    return {"cleaned": {o for o in ids if sim.is_("clean", o)}, "heated": {o for o in ids if sim.is_("hot", o)},
            "cooled": {o for o in ids if sim.is_("cool", o)}}


def goal_conditions(sim: Simulator, task_type: str, pddl: dict, rules: str = "alfred") -> GoalResult:
    """Goal-condition counts as ALFRED's judge gives them (env/tasks.py), on the simulator's state."""
    if task_type not in TASK_TYPES:
        raise ValueError(f"unknown task type {task_type!r}")
    # the judge reads `visible` of toggleable objects only (the lamp of a look-at goal)
    look = task_type == "look_at_obj_in_light"
    toggles = {o for o in sim.object_ids() if sim.object(o).toggleable} if look else set()
    rules = check_rules(rules)
    # the judge reads only the objects its task's target types name (`having`): the metadata of those alone, the
    # same verdict for a fraction of the work (an empty target name names every object: then all of them)
    tg = targets(pddl)
    used = [tg[k] for k in (("object", "toggle") if look else ("object", "parent", "mrecep")
                            if task_type == "pick_and_place_with_movable_recep" else ("object", "parent"))]
    among = None
    if all(used):
        among = _named(rules, tuple(used), tuple((o, sim.object(o).type) for o in sim.object_ids()))
    return judge(thor_metadata(sim, toggles, among), env_marks(sim, among), task_type, pddl, rules)
