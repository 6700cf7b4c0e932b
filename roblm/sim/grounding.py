"""Task grounding (high-level step -> primitives), geometric grounding (word -> instances), plan execution."""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import Callable

from roblm.alfred.trajectories import Pose, Trajectory
from roblm.sim.goals import GoalResult, goal_conditions
from roblm.dataset.plan import Plan, PlanStep
from roblm.alfred.camera import could_see
from roblm.alfred.scene import viewing_pose
from roblm.sim.base import KNIVES, OK, ActionResult, Simulator, closed_holder, fail, holders

APPLIANCE = {"HeatObject": "Microwave", "CoolObject": "Fridge", "CleanObject": "SinkBasin"}
PROPERTY = {"HeatObject": "hot", "CoolObject": "cool", "CleanObject": "clean"}
DEFAULT_CANDIDATE_CAP = 32


@dataclass(frozen=True)
class StepIds:
    """Instance ids of a ground-truth step (ALFRED's planner_action), for execution with `--use-ids`."""

    object_id: str | None = None
    receptacle_id: str | None = None
    location: Pose | None = None
    at: tuple[str, ...] = ()      # GotoLocation: what the steps up to the next GotoLocation act on there

    @classmethod
    def of(cls, traj: Trajectory) -> list["StepIds"]:
        return [cls(s.object_id, s.receptacle_id, s.location) for s in traj.steps]


@dataclass(frozen=True)
class StepOutcome:
    index: int
    action: str
    args: tuple[str, ...]
    ok: bool
    reason: str
    instance: str            # the instance the step was grounded to ("" when none worked)
    candidates: int          # candidates tried for this step
    low_actions: int
    pose: tuple[float, float, int] = ()   # where the agent stood after the step (x, z, rotation), for maps


@dataclass
class Execution:
    steps: list[StepOutcome]
    goal: GoalResult | None
    low_actions: int = 0
    path_m: float = 0.0
    seconds: float = 0.0

    @property
    def success(self) -> bool:
        return self.goal is not None and self.goal.success

    @property
    def candidates_tried(self) -> int:
        return sum(s.candidates for s in self.steps)

    @property
    def failure_reason(self) -> str:
        bad = next((s for s in self.steps if not s.ok), None)
        if bad is not None:
            return f"step {bad.index} {bad.action}({','.join(bad.args)}): {bad.reason}"
        return "" if self.success else "goal_not_reached"


def where(sim: Simulator) -> tuple[float, float, int]:
    """The agent's place on the floor plan now: x, z (metres) and rotation (degrees)."""
    p = sim.agent_pose()
    return (round(p.x, 3), round(p.z, 3), int(p.rotation))


def word_matches(sim: Simulator, oid: str, word: str) -> bool:
    """An argument word names a type (`apple`), and also that type's slices."""
    t = sim.object(oid).type.lower()
    return t == word or t == word + "sliced"


def interaction_pose(sim: Simulator, oid: str) -> Pose | None:
    """Where to stand for `oid` (`<id>#view`: a pose facing the object itself; `<id>#k`: the k-th pose trajectories
    acted on it from): its own pose, or that of the fixed receptacle it now lies in."""
    oid, _, k = oid.partition("#")
    if k == "view":
        return viewing_pose(sim.scene.grid, sim.position(oid))
    if k:
        return sim.object(sim.top(oid)).poses[int(k)]
    return sim.object(sim.top(oid)).pose or sim.object(oid).pose


def goto_target(inst: str) -> str:
    return inst.partition("#")[0]


def points_of(sim: Simulator, oid: str) -> tuple[tuple[float, float, float], ...]:
    return (sim.position(oid),) + sim.object(oid).extent


def step_targets(sim: Simulator, step: PlanStep) -> list[str]:
    """The instances a step could act on (for choosing where to stand before it)."""
    if step.action in APPLIANCE:
        return [o for o in sim.object_ids() if sim.object(o).type == APPLIANCE[step.action]]
    word = step.args[-1] if step.action == "PutObject" else (step.args[0] if step.args else "")
    return sim.instances(word)


def goto_candidates(sim: Simulator, insts: list[str], following: list[PlanStep]) -> list[str]:
    """Where to stand for a GotoLocation, best first (docs/simulation.md); `following`: the steps up to the next
    GotoLocation. `visible`: each instance at its interaction pose, and at a pose facing it (a movable object)
    or facing what the following steps act on where it lies on it (`<id>#view`); poses from which more of the
    following steps' objects could be seen first. `location`: each instance's PDDL locations (`<id>#k`), those
    where the next step's object is."""
    if sim.reach == "location":
        nxt = step_targets(sim, following[0]) if following else []
        # ALFRED's PDDL locations of a receptacle: its interaction pose and every pose the floor plan's
        # trajectories acted on it from (`<id>#k`); first those where the next step's object is
        out, seen = [], set()
        for rank, o in enumerate(insts):
            for k, pose in enumerate((interaction_pose(sim, o), *sim.object(sim.top(o)).poses)):
                at = frozenset({o, sim.top(o)} | sharing_pose(sim, pose))
                if at in seen:
                    continue   # what the agent can act on there is what an earlier candidate gave
                seen.add(at)
                there = any(t in at or sim.top(t) in at for t in nxt)
                out.append((not there, k > 0, rank, k, o if k == 0 else f"{o}#{k - 1}"))
        # where the next step's object is not, the next step cannot succeed: drop those (unless none is there)
        if any(not c[0] for c in out):
            out = [c for c in out if not c[0]]
        else:
            out = [c for c in out if not c[1]]
        return [c for *_, c in sorted(out)]
    per_step = [step_targets(sim, st) for st in following]
    points = [[points_of(sim, o) for o in ts] for ts in per_step]
    movable = list(dict.fromkeys(t for ts in per_step for t in ts if sim.object(t).movable))
    out = []
    for rank, o in enumerate(insts):
        top = sim.top(o)
        poses = [(o, interaction_pose(sim, o))]
        # where a robot would stand to look at a movable object, or at what it will act on there
        looks = [o] if sim.object(o).movable else [t for t in movable if sim.top(t) == top]
        poses += [(f"{t}#view", viewing_pose(sim.scene.grid, sim.position(t))) for t in looks]
        for k, (c, pose) in enumerate(poses):
            if pose is not None:
                seen = sum(any(could_see(pose, p) for p in ps) for ps in points)
                out.append((-seen, rank, k, c))
    return list(dict.fromkeys(c for *_, c in sorted(out)))


def joining(sim: Simulator) -> set[str]:
    """Receptacles where the plan already put an object of the type held: a second one goes there too (ALFRED's
    pick-two goal wants both in one receptacle instance)."""
    held = sim.holding()
    if held is None:
        return set()
    t = sim.object(held).type
    return {c for o in sim.instances(sim.object(held).word) if o != held and sim.object(o).type == t and sim.moved(o)
            and (c := sim.container(o)) is not None}


def ground_argument(sim: Simulator, word: str, role: str) -> list[str]:
    """Every instance an argument word may mean, best first: reachable ones, then nearest to the agent."""
    a = sim.agent_pose()
    cands = sim.instances(word)
    if role == "receptacle":
        cands = [o for o in cands if sim.object(o).receptacle]
    elif role == "goto":
        cands = [o for o in cands if interaction_pose(sim, o) is not None]
    slices_first = any(sim.object(o).type.endswith("Sliced") for o in cands)
    at = sim.located_at()
    used = joining(sim) if role in ("receptacle", "goto") else set()

    def key(o: str):
        x, _, z = sim.position(o)
        sliced_rank = 0 if (not slices_first or sim.object(o).type.endswith("Sliced")) else 1
        # What lies in the receptacle the agent went to comes first, then anything within reach.
        reach = 0 if role == "goto" else (0 if o in at or sim.top(o) in at else 1 if sim.reachable(o) else 2)
        # Objects to pick that the plan already moved come last: a plan rarely undoes its own work. An object to
        # slice, or a (movable) receptacle to put into, that it moved comes first: it was moved for that.
        moved = (not sim.moved(o)) if role in ("slice", "receptacle") else sim.moved(o)
        return (sliced_rank, moved, o not in used, reach, round(math.hypot(x - a.x, z - a.z), 6), o)
    return sorted(cands, key=key)


def appliances(sim: Simulator, action: str) -> list[str]:
    t = APPLIANCE[action]
    a = sim.agent_pose()
    c = [o for o in sim.object_ids() if sim.object(o).type == t]
    return sorted(c, key=lambda o: (not sim.reachable(o), round(math.hypot(sim.position(o)[0] - a.x,
                                                                            sim.position(o)[2] - a.z), 6), o))


def face(sim: Simulator, oid: str) -> ActionResult:
    """Tilt the camera until `oid` is in view, as ALFRED's expert does (LookUp/LookDown, counted)."""
    if sim.reach != "visible" or sim.reachable(oid):
        return OK
    horizons = sim.view_horizons(oid)
    return sim.look(horizons[0]) if horizons else OK   # out of view at every horizon: the action will say so


def primitives(sim: Simulator, step: PlanStep, inst: str) -> list[Callable[[], ActionResult]]:
    """Task grounding: the primitive actions of one high-level step on a chosen instance."""
    a = step.action

    def on(act: Callable[[str], ActionResult], oid: str) -> Callable[[], ActionResult]:
        def run() -> ActionResult:
            looked = face(sim, oid)
            return act(oid) if looked.ok else looked
        return run

    if a == "GotoLocation":
        pose, inst = interaction_pose(sim, inst), goto_target(inst)
        at = tuple(sorted({inst, sim.top(inst)} | sharing_pose(sim, pose)))
        return [lambda: sim.navigate(pose, at)]
    if a == "PickupObject":
        if (c := closed_holder(sim, inst)):
            return [on(sim.open, c), on(sim.pickup, inst), on(sim.close, c)]
        return [on(sim.pickup, inst)]
    if a == "PutObject":
        # open what is closed: the receptacle itself, or the one a movable receptacle stands in
        c = inst if sim.object(inst).openable and not sim.is_("open", inst) else closed_holder(sim, inst)
        if c:
            return [on(sim.open, c), on(sim.put, inst), on(sim.close, c)]
        return [on(sim.put, inst)]
    held = sim.holding()
    if a == "HeatObject":
        return [on(sim.open, inst), on(sim.put, inst), on(sim.close, inst), on(sim.toggle_on, inst),
                on(sim.toggle_off, inst), on(sim.open, inst), on(sim.pickup, held), on(sim.close, inst)]
    if a == "CoolObject":
        return [on(sim.open, inst), on(sim.put, inst), on(sim.close, inst), on(sim.open, inst),
                on(sim.pickup, held), on(sim.close, inst)]
    if a == "CleanObject":
        return [on(sim.put, inst), on(sim.toggle_on, inst), on(sim.toggle_off, inst), on(sim.pickup, held)]
    if a == "SliceObject":
        if (c := closed_holder(sim, inst)):
            return [on(sim.open, c), on(sim.slice, inst), on(sim.close, c)]
        return [on(sim.slice, inst)]
    if a == "ToggleObject":
        return [on(sim.toggle_on, inst)]
    raise ValueError(f"unknown action {a!r}")


def sharing_pose(sim: Simulator, pose: Pose | None) -> set[str]:
    """Fixed objects at `pose`: whose interaction pose it is, or that a trajectory of the floor plan acted on from
    there (in ALFRED's PDDL these share one location)."""
    return set() if pose is None else sim.fixed_at((pose.grid, pose.rotation))


def precheck(sim: Simulator, step: PlanStep) -> str:
    """A failed precondition that no instance can fix ('' when none)."""
    held = sim.holding()
    if step.action == "PutObject" and held is None:
        return "not_holding"
    if step.action == "PutObject" and not word_matches(sim, held, step.args[0]):
        return "holding_other_object"
    if step.action in APPLIANCE and held is None:
        return "not_holding"
    if step.action == "SliceObject" and (held is None or sim.object(held).type not in KNIVES):
        return "no_knife"
    return ""


def post_condition(sim: Simulator, step: PlanStep) -> bool:
    """Whether the state satisfies what `step` is for (used for lookahead and sub-task success)."""
    a, w = step.action, step.args[0] if step.args else ""
    if a == "GotoLocation":
        # there when an instance, or what it is shut in (to be opened next), can be acted on from here
        return any(sim.reachable(x) or sim.view_horizons(x) for o in sim.instances(w) for x in (o, *holders(sim, o)))
    if a == "PickupObject":
        return sim.holding() is not None and word_matches(sim, sim.holding(), w)
    if a == "PutObject":
        return any((c := sim.container(o)) and sim.object(c).type.lower() == step.args[1] for o in sim.instances(w))
    if a in PROPERTY:
        return sim.holding() is not None and sim.is_(PROPERTY[a], sim.holding())
    if a == "SliceObject":
        return any(sim.object(o).type.endswith("Sliced") for o in sim.instances(w))
    if a == "ToggleObject":
        return any(sim.is_("on", o) for o in sim.instances(w))
    return False


def picked_later(step: PlanStep, later) -> str | None:
    """For a walk to slice `x`: the receptacle word where the plan will pick `x` (a slice) up afterwards, if it says."""
    word, where = step.args[0], None
    for st in later:
        if st.action == "GotoLocation":
            where = st.args[0]
        elif st.action == "PickupObject" and st.args[0] == word:
            return where
    return None


def candidates(sim: Simulator, step: PlanStep, ids: StepIds | None, fresh: bool = False,
               following: list[PlanStep] = (), later: list[PlanStep] = ()) -> list[str]:
    """Instances to try for a step; `fresh` leaves out objects the plan already moved; `following` are the steps
    after a GotoLocation up to the next one (where to stand depends on what comes there), `later` the steps after
    those."""
    if ids is not None:
        if step.action == "GotoLocation":
            return [] if ids.location is None else [f"loc|{ids.location.grid[0]}|{ids.location.grid[1]}|"
                                                    f"{ids.location.rotation // 90}|{ids.location.horizon}"]
        inst = {"PutObject": ids.receptacle_id}.get(step.action, ids.object_id)
        if inst and not sim.present(inst) and sim.is_("sliced", inst):
            # a planner that names the whole object after slicing it (FD: one PDDL object) means a slice of it
            return [o for o in sim.object_ids() if o.startswith(inst + "|")][:1]
        return [inst] if inst and sim.present(inst) else []
    if step.action in APPLIANCE:
        return appliances(sim, step.action)
    role = {"GotoLocation": "goto", "PutObject": "receptacle", "SliceObject": "slice"}.get(step.action, "object")
    out = ground_argument(sim, step.args[-1] if step.action == "PutObject" else step.args[0], role)
    if step.action == "SliceObject":
        out = [o for o in out if not sim.object(o).type.endswith("Sliced")]
    if step.action == "PickupObject" and any(sim.object(o).type.endswith("Sliced") for o in out):
        out = [o for o in out if sim.object(o).type.endswith("Sliced")]   # once sliced, `apple` means a slice
    if fresh and step.action == "PickupObject":
        out = [o for o in out if not sim.moved(o)]
    if step.action == "GotoLocation":
        if following and following[0].action in ("SliceObject", "PutObject") and \
                following[0].args[-1] == step.args[0]:
            # the walk to what the plan moved to use it there; to slice, the one lying where the plan will pick
            # the slice up
            there = picked_later(step, later) if following[0].action == "SliceObject" else None
            out = sorted(out, key=lambda o: (not sim.moved(o),
                                             there is not None and sim.object(sim.top(o)).word != there))
        out = goto_candidates(sim, out, list(following))
    return out


@dataclass(frozen=True)
class Attempt:
    ok: bool
    reason: str
    instance: str
    candidates: int

    def outcome(self, index: int, step: PlanStep, low_actions: int, pose: tuple = ()) -> StepOutcome:
        return StepOutcome(index, step.action, step.args, self.ok, self.reason, self.instance, self.candidates,
                           low_actions, pose)


@dataclass
class Executor:
    """Runs a high-level plan in a simulator, trying each candidate grounding under save()/restore()."""

    sim: Simulator
    candidate_cap: int = DEFAULT_CANDIDATE_CAP
    search_budget: int = 256   # GotoLocation candidates tried in the backtracking search, per plan
    fresh: bool = False        # during lookahead: first try plans that leave moved objects alone
    goal_rules: str = "alfred"  # roblm.sim.goals.GOAL_RULES: which objects a goal's type names

    def _apply(self, step: PlanStep, inst: str, ids: StepIds | None) -> ActionResult:
        if ids is not None and step.action == "GotoLocation" and ids.location is not None:
            # Standing at a recorded interaction pose puts the agent "at" the receptacles that use it.
            cell = ids.location.grid
            at = tuple(o for o in self.sim.object_ids()
                       if self.sim.object(o).pose is not None and self.sim.object(o).pose.grid == cell) + ids.at
            return self.sim.navigate(ids.location, at)
        for prim in primitives(self.sim, step, inst):
            r = prim()
            if not r.ok:
                return r
        return OK if post_condition(self.sim, step) else fail("post_condition_unmet")

    def attempt(self, step: PlanStep, ids: StepIds | None = None) -> Attempt:
        """The first candidate whose primitives succeed and reach the step's post-condition; no effect on failure."""
        reason = precheck(self.sim, step)
        if reason:
            return Attempt(False, reason, "", 0)
        cands = candidates(self.sim, step, ids, self.fresh)[: self.candidate_cap]
        if not cands:
            return Attempt(False, "no_such_object", "", 0)
        first_reason = ""
        for n, inst in enumerate(cands, 1):
            snap = self.sim.save()
            r = self._apply(step, inst, ids)
            if r.ok:
                return Attempt(True, "", inst, n)
            first_reason = first_reason or r.reason
            self.sim.restore(snap)
        return Attempt(False, first_reason, "", len(cands))

    def _segment(self, seg: list[tuple[int, PlanStep, StepIds | None]], stop_on_fail: bool = False
                 ) -> list[StepOutcome]:
        out = []
        for i, st, sid in seg:
            start = self.sim.counters()[0]
            out.append(self.attempt(st, sid).outcome(i, st, self.sim.counters()[0] - start, where(self.sim)))
            if stop_on_fail and not out[-1].ok:
                break
        return out

    def _search(self, segs: list, k: int, budget: list[int]) -> list[StepOutcome] | None:
        """Depth-first over GotoLocation choices until every step succeeds; None if not found within budget."""
        if k == len(segs):
            return []
        i, step, sid, seg = segs[k]
        sim = self.sim
        if step.action != "GotoLocation":
            res = self._segment([(i, step, sid)] + seg, stop_on_fail=True)
            if all(o.ok for o in res) and (tail := self._search(segs, k + 1, budget)) is not None:
                return res + tail
            return None
        snap = sim.save()
        tried = 0
        for fresh in ((True, False) if sid is None else (False,)):
            self.fresh = fresh
            for inst in candidates(sim, step, sid, following=[st for _, st, _ in seg], later=after(segs, k))[
                    : self.candidate_cap]:
                if budget[0] <= 0:
                    self.fresh = False
                    return None
                budget[0] -= 1
                tried += 1
                start = sim.counters()[0]
                if self._apply(step, inst, sid).ok:
                    first = StepOutcome(i, step.action, step.args, True, "", inst, tried, sim.counters()[0] - start,
                                       where(sim))
                    rest = self._segment(seg, stop_on_fail=True)
                    self.fresh = False
                    if all(o.ok for o in rest) and (tail := self._search(segs, k + 1, budget)) is not None:
                        return [first] + rest + tail
                    self.fresh = fresh
                sim.restore(snap)
        self.fresh = False
        return None

    def _goto(self, i: int, step: PlanStep, sid: StepIds | None, seg, later=()) -> list[StepOutcome]:
        """A GotoLocation candidate is right when the steps up to the next GotoLocation succeed from there."""
        sim = self.sim
        snap = sim.save()
        tried, best = 0, None
        for fresh in ((True, False) if sid is None else (False,)):
            self.fresh = fresh
            cands = candidates(sim, step, sid, following=[st for _, st, _ in seg], later=later)[: self.candidate_cap]
            for inst in cands:
                tried += 1
                start = sim.counters()[0]
                r = self._apply(step, inst, sid)
                if r.ok:
                    first = StepOutcome(i, step.action, step.args, True, "", inst, tried, sim.counters()[0] - start,
                                       where(sim))
                    rest = self._segment(seg)
                    score = sum(o.ok for o in rest)
                    if score == len(seg):
                        self.fresh = False
                        return [first] + rest
                    if best is None or score > best[0]:
                        best = (score, inst, fresh)
                sim.restore(snap)
            if not cands:
                break
        self.fresh = False
        if best is None:
            bad = Attempt(False, "no_such_object" if tried == 0 else "no_path", "", tried)
            return [bad.outcome(i, step, 0, where(sim))] + self._segment(seg)
        # No candidate lets every following step succeed: take the one that lets the most succeed.
        _, inst, fresh = best
        start = sim.counters()[0]
        self._apply(step, inst, sid)
        first = StepOutcome(i, step.action, step.args, True, "", inst, tried, sim.counters()[0] - start,
                                       where(sim))
        self.fresh = fresh
        rest = self._segment(seg)
        self.fresh = False
        return [first] + rest

    def run(self, plan: Plan, ids: list[StepIds] | None = None, task_type: str | None = None,
            pddl: dict | None = None) -> Execution:
        """Execute every step (a failed step has no effect and the rest still run); then check the goal."""
        t0 = time.perf_counter()
        steps = list(plan.steps)
        sids = located(steps, ids, self.sim.scene)
        segs, i = [], 0
        while i < len(steps):   # a segment: a step (usually GotoLocation) and the steps up to the next one
            j = i + 1
            while j < len(steps) and steps[j].action != "GotoLocation":
                j += 1
            if sids[i] is not None and steps[i].action == "GotoLocation":
                # the planner went there for what it then acts on (ALFRED's PDDL: objects at that location)
                acted = (x for k in range(i + 1, j) if sids[k] for x in (sids[k].object_id, sids[k].receptacle_id))
                sids[i] = replace(sids[i], at=tuple(dict.fromkeys(x for x in acted if x)))
            segs.append((i, steps[i], sids[i], [(k, steps[k], sids[k]) for k in range(i + 1, j)]))
            i = j
        snap = self.sim.save()
        out = self._search(segs, 0, [self.search_budget])
        if out is None:
            # No grounding makes every step succeed: greedy, best effort per segment, every step reported.
            self.sim.restore(snap)
            out = []
            for k, (i, step, sid, seg) in enumerate(segs):
                if step.action == "GotoLocation":
                    out += self._goto(i, step, sid, seg, after(segs, k))
                else:
                    out += self._segment([(i, step, sid)] + seg)
        goal = goal_conditions(self.sim, task_type, pddl, self.goal_rules) if task_type and pddl else None
        low, path = self.sim.counters()
        return Execution(out, goal, low, path, time.perf_counter() - t0)

    def continue_from(self, plan: Plan, done: list[dict], task_type: str | None = None,
                      pddl: dict | None = None) -> Execution:
        """A plan some of whose steps were already carried out: `done` lists, in the order they happened, the steps
        carried out (`step`: the plan position, or None for a walk replanning abandoned; `action`, `args`,
        `instance`); they are replayed as they were (replanning does not undo them), and the plan's steps after
        the carried-out ones are executed as `run` does; then the goal, when asked."""
        t0 = time.perf_counter()
        out = []
        for d in done:
            step = PlanStep(d["action"], tuple(d["args"]))
            start = self.sim.counters()[0]
            r = self._apply(step, d["instance"], None)
            if not r.ok:   # the simulator is deterministic: a step that succeeded succeeds again from the same state
                raise RuntimeError(f"{step} carried out with {d['instance']} fails on replay: {r.reason}")
            if d["step"] is not None:
                out.append(StepOutcome(d["step"], step.action, step.args, True, "", d["instance"], 1,
                                       self.sim.counters()[0] - start, where(self.sim)))
        rest = self.run(Plan(tuple(plan.steps[len(out):])), task_type=task_type, pddl=pddl)
        out += [replace(o, index=o.index + len(out)) for o in rest.steps]
        return Execution(out, rest.goal, rest.low_actions, rest.path_m, time.perf_counter() - t0)


def after(segs: list, k: int) -> list[PlanStep]:
    """The plan's steps after segment k."""
    return [st for _, first, _, seg in segs[k + 1:] for st in (first, *(x for _, x, _ in seg))]


def located(steps, ids: list[StepIds] | None, scene=None) -> list[StepIds | None]:
    """Per step, the planner's instances as the scene spells them (Scene.canonical), or None where the grounding
    chooses (a GotoLocation without a pose)."""
    if not ids:
        return [None] * len(steps)
    canon = scene.canonical if scene is not None else (lambda oid: oid)
    return [None if s is None or st.action == "GotoLocation" and s.location is None
            else replace(s, object_id=canon(s.object_id), receptacle_id=canon(s.receptacle_id))
            for st, s in zip(steps, ids)]


def for_reach(ids: list[StepIds] | None, reach: str) -> list[StepIds] | None:
    """A PDDL planner's instances for execution: under `visible` its GotoLocation poses are dropped, as a PDDL
    location is a receptacle's one interaction pose, from which the object may be out of view; the grounding then
    finds where to stand. Under `location` they are kept."""
    if not ids or reach == "location":
        return ids
    return [replace(s, location=None) if s.location is not None and s.object_id is None else s for s in ids]


def subtask_success(sim: Simulator, execution: Execution, plan: Plan, truth: Plan,
                    ids: list[StepIds] | None = None) -> list[bool]:
    """Per ground-truth step i: predicted step i succeeded, executed from the state reached so far, and the
    state then meets ground-truth step i's post-condition. `sim` must be freshly reset to the same scene;
    `ids` are the instances the execution used, if it used any."""
    out = []
    replay = Executor(sim)
    ids = located(plan.steps, ids, sim.scene)
    for k, gt in enumerate(truth.steps):
        o = execution.steps[k] if k < len(execution.steps) else None
        if o is not None and o.ok:
            replay._apply(plan.steps[k], o.instance, ids[k] if k < len(ids) else None)
        out.append(o is not None and o.ok and post_condition(sim, gt))
    return out
