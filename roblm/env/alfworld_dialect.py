"""The `alfworld` dialect: ALFWorld's text game (numbered instances, `go to cabinet 4`, `take apple 1 from
countertop 1`), partially observable, over roblm's simulator with ALFRED's PDDL reach (docs/agents.md)."""
from __future__ import annotations

import functools
import math
import re
from collections import defaultdict

from roblm.alfred.objects import CLEANABLE, COOLABLE, HEATABLE, LAMP_TYPES
from roblm.dataset.plan import PlanStep
from roblm.env.game import Game, Outcome, said_done
from roblm.sim.base import KNIVES, Simulator
from roblm.sim.grounding import APPLIANCE, interaction_pose, primitives, sharing_pose

NOTHING = "Nothing happens."
HELP = ("Available commands:\n  look:                             look around your current location\n"
        "  inventory:                        check your current inventory\n"
        "  go to (receptacle):               move to a receptacle\n  open (receptacle):                open a receptacle\n"
        "  close (receptacle):               close a receptacle\n"
        "  take (object) from (receptacle):  take an object from a receptacle\n"
        "  move (object) to (receptacle):  place an object in or on a receptacle\n"
        "  examine (something):              examine a receptacle or an object\n"
        "  use (object):                     use an object\n"
        "  heat (object) with (receptacle):  heat an object using a receptacle\n"
        "  clean (object) with (receptacle): clean an object using a receptacle\n"
        "  cool (object) with (receptacle):  cool an object using a receptacle\n"
        "  slice (object) with (object):     slice an object using a sharp object")   # ALFWorld's, alfred.twl2
WELCOME = "-= Welcome to TextWorld, ALFRED! =-"
LAMPS = LAMP_TYPES
# what ALFWorld's data mark cleanable, heatable and coolable (ALFRED's action-object sets; alfworld/gen/constants.py
# has a bowl cool too): its domain cleans, heats and cools these alone (the problems roblm writes say the same)
TREATABLE = {"CleanObject": CLEANABLE, "HeatObject": HEATABLE, "CoolObject": COOLABLE | {"Bowl"}}
OPENABLE = ("Fridge", "Cabinet", "Microwave", "Drawer", "Safe", "Box")   # what ALFWorld opens and closes
_PATTERNS = [(name, re.compile(p)) for name, p in (
    ("goto", r"go to (.+)"), ("open", r"open (.+)"), ("close", r"close (.+)"), ("take", r"take (.+) from (.+)"),
    ("put", r"move (.+) to (.+)"), ("put", r"put (.+?) (?:in/on|in|on|into|onto) (.+)"),
    ("heat", r"heat (.+) with (.+)"), ("cool", r"cool (.+) with (.+)"), ("clean", r"clean (.+) with (.+)"),
    ("slice", r"slice (.+) with (.+)"), ("use", r"(?:use|toggle|turn on) (.+)"), ("look", r"look"),
    ("inventory", r"(?:inventory|inv|i)"), ("examine", r"(?:examine|x) (.+)"), ("help", r"help"))]
TASKS = {   # ALFWorld's task sentences (its goal library's templates), by ALFRED task type
    "pick_and_place_simple": "put {a} {obj} in {recep}.",
    "look_at_obj_in_light": "look at {obj} under the {lamp}.",
    "pick_clean_then_place_in_recep": "put a clean {obj} in {recep}.",
    "pick_heat_then_place_in_recep": "put a hot {obj} in {recep}.",
    "pick_cool_then_place_in_recep": "put a cool {obj} in {recep}.",
    "pick_two_obj_and_place": "put two {obj} in {recep}.",
    "pick_and_place_with_movable_recep": "put {a} {obj} in {a} {mrecep} in {recep}.",
}


def task_text(task_type: str, pddl: dict) -> str:
    """The task as ALFWorld words it (lowercase type names, `some` before what comes sliced)."""
    low = {k: str(pddl.get(k) or "").lower() for k in ("object_target", "parent_target", "toggle_target",
                                                       "mrecep_target")}
    sliced = bool(pddl.get("object_sliced"))
    obj = ("sliced " if sliced else "") + low["object_target"]
    return TASKS.get(task_type, "put {a} {obj} in {recep}.").format(
        a="some" if sliced else "a", obj=obj, recep=low["parent_target"], lamp=low["toggle_target"],
        mrecep=low["mrecep_target"])


def listing(names: list[str]) -> str:
    """ALFWorld's lists: `a apple 1, a bread 1, and a knife 2` (its article is always `a`)."""
    items = [f"a {n}" for n in names]
    if not items:
        return "nothing"
    if len(items) == 1:
        return items[0]
    return ", ".join(items[:-1]) + ", and " + items[-1]


def pddl_name(oid: str) -> str:
    """An id as ALFRED's PDDL problems spell it: `Cabinet|+00.68|-02.20` -> `Cabinet_bar__plus_00_dot_68_bar_...`."""
    for a, b in (("-", "_minus_"), ("|", "_bar_"), ("+", "_plus_"), (".", "_dot_"), (",", "_comma_")):
        oid = oid.replace(a, b)
    return oid


def alfworld_word(sim: Simulator, oid: str) -> str:
    """The word ALFWorld's demangler names an object by: its id's type part, lowercased, `basin` added where the
    id says basin (`Sink|...|SinkBasin` -> sinkbasin); the type's word for an id of another form, and for the
    slices a simulator makes (ALFWorld's games have none)."""
    word = sim.object(oid).word
    if "|" not in oid or word.endswith(("sliced", "cracked")):
        return word
    return oid.split("|", 1)[0].lower() + ("basin" if "basin" in oid.lower() else "")


def numbered(sim: Simulator, ids) -> dict[str, str]:
    """Each instance's name, `cabinet 4`, as ALFWorld's demangler names a game's PDDL objects: per word, in the
    order of their (lowercased) PDDL names, the first getting the highest number."""
    return dict(_numbered(tuple((o, alfworld_word(sim, o)) for o in ids)))


@functools.lru_cache(maxsize=1024)
def _numbered(words_of: tuple[tuple[str, str], ...]) -> tuple[tuple[str, str], ...]:
    # a pure function of the ids and their words: a scene's episodes (one per annotation) name it once
    words = dict(words_of)
    order = sorted(words, key=lambda o: pddl_name(o).lower())
    left: dict[str, int] = defaultdict(int)
    for o in order:
        left[words[o]] += 1
    out = []
    for o in order:
        out.append((o, f"{words[o]} {left[words[o]]}"))
        left[words[o]] -= 1
    return tuple(out)


def loc_key(pose) -> tuple[int, int, int, int]:
    """A pose as ALFRED's PDDL location (`loc|x|z|rotation|horizon`: 0.25 m grid, quarter turns)."""
    return round(pose.x / 0.25), round(pose.z / 0.25), (pose.rotation // 90) % 4, int(pose.horizon)


def _by_number(name: str) -> tuple[str, int]:
    """ALFWorld's order of the room's receptacles: by type, the highest number first."""
    word, _, k = name.rpartition(" ")
    return word, -int(k)


def _by_name(name: str) -> tuple[str, int]:
    word, _, k = name.rpartition(" ")
    return word, int(k)


class AlfworldGame(Game):
    """ALFWorld's commands on instances; what the agent sees is what lies at the receptacle it went to."""

    dialect = "alfworld"

    def __init__(self, sim: Simulator, *a, **k):
        super().__init__(sim, *a, **k)
        self.name = numbered(sim, sim.objects if hasattr(sim, "objects") else sim.object_ids())
        self.id = {n: o for o, n in self.name.items()}
        self.receptacles = [o for o in sim.object_ids() if (ob := sim.object(o)).receptacle and not ob.movable
                            and interaction_pose(sim, o) is not None]
        self.host = self._lamp_hosts()
        self.loc = self._locations()
        # where the agent is: the receptacle it went to (None: the middle of the room); it may start at one, as an
        # ALFWorld game starts at the PDDL location of the start pose
        start = [r for r in sorted(self.receptacles, key=lambda r: _by_name(self.name[r]))
                 if self.loc[r] == loc_key(sim.agent_pose())]
        self.here: str | None = None
        if start:
            self.here = start[0]
            sim.navigate(sim.agent_pose(), self._reach(start[0]))
        # ALFRED's movable-receptacle tasks, which ALFWorld skips: only there can objects go into (and come out of)
        # a bowl, a plate, a pot (ALFWorld's PDDL has them in no receptacle)
        self.movable_task = "movable" in self.episode.task_type
        # ALFWorld's slicing marks the object sliced and makes no pieces; ALFRED's sliced tasks (which ALFWorld
        # skips) need the pieces, and there (only) they are objects of the game
        self.sliced_task = bool(self.episode.pddl.get("object_sliced"))
        self.toggled: frozenset[str] = frozenset()   # ALFWorld's isToggled: set by `use`, never cleared
        self.sliced: frozenset[str] = frozenset()    # ALFWorld's isSliced, outside a sliced task (no pieces made)

    def _locations(self) -> dict[str, tuple[int, int, int, int]]:
        """Each receptacle's PDDL location: its interaction pose's, or (receptacles sharing a pose: a sink's two
        basins, ALFRED's PDDL has them at one location) that of the first of them by id."""
        sim, out = self.sim, {}
        for r in self.receptacles:
            pose = interaction_pose(sim, r)
            first = min({r} | (sharing_pose(sim, pose) & set(self.receptacles)))
            out[r] = loc_key(interaction_pose(sim, first))
        return out

    def _lamp_hosts(self) -> dict[str, list[str]]:
        """Fixed lamps that lie in no receptacle, by the receptacle they are used from (ALFWorld has a desk lamp on
        a desk, dresser or side table; roblm's scenes do not say which)."""
        sim, out = self.sim, defaultdict(list)
        for o in sim.object_ids():
            ob = sim.object(o)
            if ob.type not in LAMPS or sim.container(o) is not None or not self.receptacles:
                continue
            # a lamp stands on a surface, never in a drawer or cabinet: the open-topped receptacle sharing its
            # pose, else the nearest one on the floor plan
            surfaces = [r for r in self.receptacles if not sim.object(r).openable] or self.receptacles
            share = [r for r in surfaces if ob.pose is not None and r in sharing_pose(sim, ob.pose)]
            x, _, z = sim.position(o)
            host = share[0] if share else min(surfaces, key=lambda r: (math.hypot(sim.position(r)[0] - x,
                                                                                 sim.position(r)[2] - z), r))
            out[host].append(o)
        return out

    # --- what the agent is told --------------------------------------------------------------------------------
    def intro(self) -> str:
        where = self._look()[0] if self.here is not None else self._middle()
        return f"{WELCOME}\n\n{where}\n\nYour task is to: {task_text(self.episode.task_type, self.episode.pddl)}"

    def here_all(self) -> list[str]:
        """The receptacles at the agent's PDDL location (`loc`): the one it went to first, then the others there."""
        if self.here is None:
            return []
        k = self.loc[self.here]
        return [self.here] + sorted((r for r in self.receptacles if r != self.here and self.loc[r] == k),
                                    key=lambda r: _by_name(self.name[r]))

    def _reach(self, r: str) -> tuple[str, ...]:
        """What the simulator may act on from r's pose: r, what shares that pose, the lamps used from them."""
        sim, pose = self.sim, interaction_pose(self.sim, r)
        near = {r} | sharing_pose(sim, pose)
        return tuple(sorted(near | {lamp for h in near for lamp in self.host.get(h, ())}))

    def shown(self, o: str) -> bool:
        """An object of ALFWorld's game: anything but the pieces a slicing made, outside a sliced task."""
        return self.sliced_task or not self.sim.object(o).type.endswith("Sliced")

    def objects(self) -> list[str]:
        return [o for o in self.sim.object_ids() if self.shown(o)]

    def contents(self, r: str) -> list[str]:
        sim = self.sim
        inside = [o for o in self.objects() if sim.container(o) == r and o != sim.holding()]
        return sorted((self.name[o] for o in inside + self.host.get(r, [])), key=_by_number)

    def openable(self, r: str) -> bool:
        """Opened and closed by the agent: ALFWorld's openable types (a toilet's lid, a laptop: always open)."""
        return self.sim.object(r).openable and self.sim.object(r).type in OPENABLE

    def _lid(self, r: str) -> None:
        """What ALFWorld never closes (a toilet, a laptop) but THOR's state may: opened as part of the command."""
        if self.sim.object(r).openable and not self.openable(r) and not self.sim.is_("open", r):
            self.sim.open(r)

    def describe(self, r: str) -> str:
        sim, n = self.sim, self.name[r]
        if self.openable(r):
            if not sim.is_("open", r):
                return f"The {n} is closed."
            return f"The {n} is open. In it, you see {listing(self.contents(r))}."
        return f"On the {n}, you see {listing(self.contents(r))}."

    # --- acting ------------------------------------------------------------------------------------------------
    def _obj(self, name: str) -> str | None:
        o = self.id.get(name.strip().removeprefix("the ").strip())
        return o if o is not None and self.sim.present(o) and self.shown(o) else None

    def step(self, action: str) -> Outcome:
        if said_done(action):
            return Outcome("done", True, "", "You stop.", done=True)
        text = " ".join(action.strip().lower().rstrip(".").split())
        for kind, pattern in _PATTERNS:
            m = pattern.fullmatch(text)
            if m:
                said, reason = getattr(self, "_" + kind)(*m.groups())
                if reason:
                    return Outcome(text, False, reason, NOTHING)
                return Outcome(text, True, "", said,
                               moved_only=kind in ("goto", "look", "inventory", "examine", "help"))
        return Outcome("", False, "unreadable", NOTHING)

    def _goto(self, name: str):
        r = self._obj(name)
        if r is None or r not in self.receptacles:
            return "", "no_such_receptacle"
        if r in self.here_all():
            return "", "already_there"
        res = self.sim.navigate(interaction_pose(self.sim, r), self._reach(r))
        if not res.ok:
            return "", res.reason
        self.here = r
        return f"You arrive at {self.name[r]}. {self.describe(r)}", ""

    def _at(self, name: str) -> tuple[str | None, str]:
        r = self._obj(name)
        if r is None:
            return None, "no_such_object"
        if not self._here(r):
            return None, "not_here"
        return r, ""

    def _here(self, oid: str) -> bool:
        """At the agent's PDDL location: a receptacle there, a lamp used from one, or in or on one of those."""
        at = set(self.here_all())
        at |= {lamp for h in at for lamp in self.host.get(h, ())}
        return oid in at or self.sim.top(oid) in at

    def _fixed(self, r: str) -> bool:
        """A receptacle ALFWorld's PDDL has as one (not a bowl or a plate), or any in a movable-receptacle task."""
        return r in self.loc or self.movable_task

    def _open(self, name: str):
        r, why = self._at(name)
        if why or not self.openable(r):
            return "", why or "not_openable"
        res = self.sim.open(r)
        return (f"You open the {self.name[r]}. {self.describe(r)}", "") if res.ok else ("", res.reason)

    def _close(self, name: str):
        r, why = self._at(name)
        if why or not self.openable(r):
            return "", why or "not_openable"
        res = self.sim.close(r)
        return (f"You close the {self.name[r]}.", "") if res.ok else ("", res.reason)

    def _take(self, obj: str, rec: str):
        r, why = self._at(rec)
        o = self._obj(obj)
        if why or o is None or self.sim.container(o) != r or not self._fixed(r):
            return "", why or "not_there"
        self._lid(self.sim.top(o))
        res = self.sim.pickup(o)
        return (f"You pick up the {self.name[o]} from the {self.name[r]}.", "") if res.ok else ("", res.reason)

    def _put(self, obj: str, rec: str):
        r, why = self._at(rec)
        o = self._obj(obj)
        if why or o is None or o != self.sim.holding() or not self._fixed(r):
            return "", why or ("not_holding" if o != self.sim.holding() else "not_a_receptacle")
        self._lid(r)
        res = self.sim.put(r)
        return (f"You move the {self.name[o]} to the {self.name[r]}.", "") if res.ok else ("", res.reason)

    def _treat(self, action: str, obj: str, tool: str):
        r, why = self._at(tool)
        o = self._obj(obj)
        if why or o is None or o != self.sim.holding():
            return "", why or "not_holding"
        if self.sim.object(r).type != APPLIANCE[action]:
            return "", "wrong_appliance"
        if self.sim.object(o).type not in TREATABLE[action]:
            return "", "not_" + action.removesuffix("Object").lower() + "able"
        snap = self.sim.save()
        for prim in primitives(self.sim, PlanStep(action, (self.sim.object(o).word,)), r):
            res = prim()
            if not res.ok:
                self.sim.restore(snap)
                return "", res.reason
        return f"You {action.removesuffix('Object').lower()} the {self.name[o]} using the {self.name[r]}.", ""

    def _heat(self, obj, tool):
        return self._treat("HeatObject", obj, tool)

    def _cool(self, obj, tool):
        return self._treat("CoolObject", obj, tool)

    def _clean(self, obj, tool):
        return self._treat("CleanObject", obj, tool)

    def _slice(self, obj: str, tool: str):
        o, k = self._obj(obj), self._obj(tool)
        if o is None or k is None or k != self.sim.holding() or self.sim.object(k).type not in KNIVES:
            return "", "no_knife"
        if not self._here(o) or not self.sim.object(o).sliceable:   # ALFWorld's: at the location, open or not
            return "", "not_here"
        if self.sliced_task:   # ALFRED's pieces, which its goal names
            res = self.sim.slice(o)
            if not res.ok:
                return "", res.reason
        else:   # ALFWorld's: the object stays, sliced (and slices again, changing nothing)
            self.sliced |= {o}
        return f"You sliced the {self.name[o]} with the {self.name[k]}.", ""

    def _use(self, name: str):
        o = self._obj(name)
        if o is None or self.sim.object(o).type not in LAMPS or not self._here(o):   # ALFWorld toggles only lamps
            return "", "not_here"
        on = self.sim.is_("on", o)   # ALFWorld's `use` switches on, or off again
        res = self.sim.toggle_off(o) if on else self.sim.toggle_on(o)
        if not res.ok:
            return "", res.reason
        # and marks it toggled for good: ALFWorld's grammar then says "turn on" at every use
        self.toggled |= {o}
        return f"You turn on the {self.name[o]}.", ""

    def _look(self):
        if self.here is None:   # ALFWorld's look from the start: no receptacle stands there (the intro lists them)
            return "You are in the middle of a room. Looking quickly around you, you see nothing.", ""
        names = sorted((self.name[r] for r in self.here_all()), key=_by_number)   # ALFWorld's order, not the walk's
        # (objects on the floor at a location, which ALFWorld lists after "Next to it", are none in ALFRED's scenes)
        return f"You are facing the {names[0] if len(names) == 1 else ', '.join(names[:-1]) + ', and ' + names[-1]}" \
               f". Next to it, you see nothing.", ""

    def _middle(self) -> str:
        rec = sorted((self.name[r] for r in self.receptacles), key=_by_number)
        return f"You are in the middle of a room. Looking quickly around you, you see {listing(rec)}."

    def _help(self):
        return HELP, ""

    def _inventory(self):
        held = self.sim.holding()
        return (f"You are carrying: a {self.name[held]}." if held else "You are not carrying anything."), ""

    def _examine(self, name: str):
        o = self._obj(name)
        if o is None:
            return "", "no_such_object"
        if o in self.here_all():
            return self.describe(o), ""
        if o == self.sim.holding() or self._here(o):
            return self._about(o), ""
        return "", "not_here"

    def _about(self, o: str) -> str:
        """ALFWorld's `examine` of an object: its grammar's first rule that holds (`examineObject.feedback`)."""
        sim, n, ob = self.sim, self.name[o], self.sim.object(o)
        if ob.receptacle:
            inside = sorted((self.name[x] for x in self.objects() if sim.container(x) == o), key=_by_name)
            return f"This is a normal {n}. In it, you see {listing(inside)}."
        hot, cool, clean = (sim.is_(p, o) for p in ("hot", "cool", "clean"))
        # a whole object sliced, or a piece of one (ALFRED's sliced tasks)
        sliced = o in self.sliced or ob.type.endswith("Sliced")
        for holds, said in ((clean and hot and sliced, "hot and clean sliced"),
                            (clean and cool and sliced, "cool and clean sliced"), (clean and sliced, "clean sliced"),
                            (hot and sliced, "hot sliced"), (cool and sliced, "cool sliced"),
                            (clean and hot, "hot and clean"), (clean and cool, "cool and clean"), (hot, "hot"),
                            (clean, "clean"), (cool, "cold")):
            if holds:
                return f"This is a {said} {n}."
        if ob.type in LAMPS and o in self.toggled:   # ("is off" needs a deleted isToggled, which nothing deletes)
            return f"This {n} is on."
        if sliced:
            return f"This is a sliced {n}."
        return f"There's nothing special about {n}."

    def _state(self):
        return self.here, self.toggled, self.sliced

    def _set_state(self, state) -> None:
        self.here, self.toggled, self.sliced = state

    def admissible(self) -> list[str]:
        """ALFWorld's admissible commands: the actions of its PDDL domain whose preconditions hold here."""
        sim, held, here = self.sim, self.sim.holding(), self.here_all()
        out = [f"go to {self.name[r]}" for r in self.receptacles if r not in here] + ["help", "inventory", "look"]
        if held is not None:
            out.append(f"examine {self.name[held]}")
        for r in here:
            out.append(f"examine {self.name[r]}")
            if self.openable(r):
                out.append(f"close {self.name[r]}" if sim.is_("open", r) else f"open {self.name[r]}")
        # the receptacles here that are open or have no door, and (a movable-receptacle task) what stands in them
        places = [r for r in here if not self.openable(r) or sim.is_("open", r)]
        objects = self.objects()
        things = [o for o in objects if sim.container(o) in places and o != held]
        if self.movable_task:
            places += [o for o in things if sim.object(o).receptacle]
        if held is None:
            out += [f"take {self.name[o]} from {self.name[sim.container(o)]}" for o in objects
                    if sim.container(o) in places]
        else:
            out += [f"move {self.name[held]} to {self.name[r]}" for r in places if r != held]
            for action, t in APPLIANCE.items():
                if sim.object(held).type in TREATABLE[action]:
                    out += [f"{action.removesuffix('Object').lower()} {self.name[held]} with {self.name[r]}"
                            for r in here if sim.object(r).type == t]
            if sim.object(held).type in KNIVES:   # what lies at this location, in a closed receptacle too
                out += [f"slice {self.name[o]} with {self.name[held]}" for o in objects
                        if o != held and sim.object(o).sliceable and sim.top(o) in here]
        lamps = [lamp for r in here for lamp in self.host.get(r, [])]
        lamps += [o for o in sim.object_ids() if sim.object(o).type in LAMPS and sim.container(o) in places]
        out += [f"use {self.name[o]}" for o in lamps]
        return sorted(set(out))


def expert_game_commands(world, key: tuple) -> list[str]:
    """The expert's ALFWorld commands for episode `key` (split, trial_id, annotation) of `world`."""
    from roblm.env.game import Episode
    from roblm.sim.symbolic import SymbolicSimulator
    split, trial, annotation = key
    traj = world.trajectory(split, trial)
    episode = Episode(split, trial, int(annotation), "", "", "", traj.task_type, traj.pddl_params)
    return expert_commands(AlfworldGame(SymbolicSimulator(world.scene(split, trial), "location"), episode, traj))


def _stand_at(game: AlfworldGame, steps, ids, k: int) -> str | None:
    """Where the expert stands for step k: the receptacle it acts on, or where its object lies."""
    if k >= len(steps) or ids[k] is None:
        return None
    sim, st, sid = game.sim, steps[k], ids[k]
    if st.action in APPLIANCE or st.action == "PutObject":
        r = sid.object_id if st.action in APPLIANCE else sid.receptacle_id
        return sim.top(r) if r else None
    o = sid.object_id
    if o and sim.object(o).type in LAMPS and sim.container(o) is None:
        return next((h for h, lamps in game.host.items() if o in lamps), None)
    return sim.top(o) if o else None


def expert_commands(game: AlfworldGame) -> list[str]:
    """The expert's plan as ALFWorld commands, with the `open` and `close` steps ALFRED's high-level plans leave
    out: played on `game` (a fresh game of the episode, left at the plan's end); a command that does not apply
    raises, naming it."""
    from roblm.sim.grounding import StepIds, located   # the trajectory's instances, as the scene spells them

    sim, traj = game.sim, game.traj
    steps = traj.steps
    ids = located(steps, StepIds.of(traj), sim.scene)
    out: list[str] = []

    def run(cmd: str) -> None:
        o = game.step(cmd)
        if not o.ok:
            raise RuntimeError(f"{game.episode.trial_id}: expert command {cmd!r} does not apply ({o.reason})")
        out.append(cmd)

    place = functools.partial(_stand_at, game, steps, ids)

    def opened(r: str) -> bool:
        if game.openable(r) and not sim.is_("open", r):
            run(f"open {game.name[r]}")
            return True
        return False

    for k, (st, sid) in enumerate(zip(steps, ids)):
        if st.action == "GotoLocation":
            r = place(k + 1)
            # (a receptacle at the PDDL location the agent is at needs no `go to`: ALFWorld refuses one there)
            if r is not None and r not in game.here_all():
                run(f"go to {game.name[r]}")
        elif st.action == "PickupObject":
            o = sid.object_id
            r = sim.container(o)
            shut = opened(sim.top(o))
            run(f"take {game.name[o]} from {game.name[r]}")
            if shut:
                run(f"close {game.name[sim.top(r)]}")
        elif st.action == "PutObject":
            held, r = sim.holding(), sid.receptacle_id
            shut = opened(sim.top(r))
            run(f"move {game.name[held]} to {game.name[r]}")
            if shut:
                run(f"close {game.name[sim.top(r)]}")
        elif st.action in APPLIANCE:
            appliance = place(k) or game.here   # (maybe not the receptacle gone to first at this location)
            run(f"{st.action.removesuffix('Object').lower()} {game.name[sim.holding()]} with {game.name[appliance]}")
        elif st.action == "SliceObject":
            run(f"slice {game.name[sid.object_id]} with {game.name[sim.holding()]}")
        elif st.action == "ToggleObject":
            run(f"use {game.name[sid.object_id]}")
    return out
