"""`roblm check-simulator`: seeded corruptions of the expert plans that a faithful simulator must refuse."""
from __future__ import annotations

import json
import math
import random
import time
from collections import defaultdict
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable

from roblm.alfred.trajectories import SkipReport, Trajectory
from roblm.sim.grounding import Executor, StepIds, located
from roblm.dataset.plan import Plan, PlanStep
from roblm.sim.failures import FAILURE_CLASSES, failure_class
from roblm.sim.goals import GOAL_RULES, check_rules, goal_conditions
from roblm.sim.reach import REACH_MODES, check_mode
from roblm.alfred.scene import Scene
from roblm.sim.symbolic import SymbolicSimulator
from roblm.dataset.plan import parse_plan
from roblm.dataset.options import SampleOptions
from roblm.options import add_options
from roblm.sim.options import SimOptions

STATE_CHANGES = ("HeatObject", "CoolObject", "CleanObject", "SliceObject", "ToggleObject")


def _words(scene: Scene, movable: bool, receptacle: bool | None = None) -> list[str]:
    return sorted({o.word for o in scene.objects.values() if o.movable == movable and "sliced" not in o.word
                   and (receptacle is None or o.receptacle == receptacle)})


def _other(rng: random.Random, pool: list[str], word: str) -> str | None:
    rest = [w for w in pool if w != word]
    return rng.choice(rest) if rest else None


def no_goto(plan: Plan, scene: Scene, rng: random.Random) -> Plan | None:
    """(a) every GotoLocation removed: the agent never leaves its start pose."""
    return Plan(tuple(s for s in plan.steps if s.action != "GotoLocation"))


def goto_swapped(plan: Plan, scene: Scene, rng: random.Random) -> Plan | None:
    """(b) every GotoLocation argument replaced by another receptacle type of the scene."""
    pool = _words(scene, movable=False, receptacle=True)
    out = []
    for s in plan.steps:
        if s.action == "GotoLocation":
            w = _other(rng, pool, s.args[0])
            if w is None:
                return None
            s = PlanStep(s.action, (w,))
        out.append(s)
    return Plan(tuple(out))


def drop_last(plan: Plan, scene: Scene, rng: random.Random) -> Plan | None:
    """(c) the last step removed."""
    return Plan(plan.steps[:-1])


def pickup_swapped(plan: Plan, scene: Scene, rng: random.Random) -> Plan | None:
    """(d) the first PickupObject's object replaced by another movable type, everywhere the plan names it."""
    first = next((s for s in plan.steps if s.action == "PickupObject"), None)
    if first is None:
        return None
    old = first.args[0]
    # knife and butterknife both slice: swapping one for the other is no error
    same = {"knife", "butterknife"} if old in ("knife", "butterknife") else {old}
    w = _other(rng, [x for x in _words(scene, movable=True) if x not in same], old)
    if w is None:
        return None
    return Plan(tuple(PlanStep(s.action, tuple(w if a == old else a for a in s.args)) for s in plan.steps))


def put_swapped(plan: Plan, scene: Scene, rng: random.Random) -> Plan | None:
    """(e) the last PutObject's receptacle replaced by another receptacle type of the scene (not one whose name holds
    the old one's or is held in it)."""
    steps = list(plan.steps)
    k = next((i for i in range(len(steps) - 1, -1, -1) if steps[i].action == "PutObject"), None)
    if k is None:
        return None
    old = steps[k].args[1]
    # ALFRED's judge names by substring: a toilet paper hanger is a Toilet, a sink a SinkBasin
    w = _other(rng, [x for x in _words(scene, movable=False, receptacle=True) if old not in x and x not in old], old)
    if w is None:
        return None
    steps[k] = PlanStep("PutObject", (steps[k].args[0], w))
    return Plan(tuple(steps))


def first_goto_dropped(plan: Plan, scene: Scene, rng: random.Random) -> Plan | None:
    """(f) only the first GotoLocation removed: the first object is acted on from the start pose."""
    k = next((i for i, s in enumerate(plan.steps) if s.action == "GotoLocation"), None)
    return None if k is None else Plan(plan.steps[:k] + plan.steps[k + 1:])


def state_change_dropped(plan: Plan, scene: Scene, rng: random.Random) -> Plan | None:
    """(g) the step that changes an object's state (heat, cool, clean, slice, toggle) removed."""
    k = next((i for i, s in enumerate(plan.steps) if s.action in STATE_CHANGES), None)
    return None if k is None else Plan(plan.steps[:k] + plan.steps[k + 1:])


def goto_wrong_instance(plan: Plan, scene: Scene, rng: random.Random) -> Plan | None:
    """(h) the GotoLocation before the first PickupObject sent to another receptacle type that holds none of
    the object's type: the agent stands where the object is not."""
    steps = list(plan.steps)
    k = next((i for i, s in enumerate(steps) if s.action == "PickupObject"), None)
    g = next((i for i in range(k - 1, -1, -1) if steps[i].action == "GotoLocation"), None) if k else None
    if g is None:
        return None
    word = steps[k].args[0]
    holding = set()
    for o in (o for o in scene.objects.values() if o.word == word):
        r, depth = scene.containment.get(o.object_id), 0
        while r in scene.objects and depth < 8:   # what holds it, and what holds that
            holding.add(scene.objects[r].word)
            r, depth = scene.containment.get(r), depth + 1
    pool = [w for w in _words(scene, movable=False, receptacle=True) if w not in holding]
    w = _other(rng, pool, steps[g].args[0])
    if w is None:
        return None
    steps[g] = PlanStep("GotoLocation", (w,))
    return Plan(tuple(steps))


def garbage(plan: Plan, scene: Scene, rng: random.Random) -> str | None:
    """(i) text that is no plan: the plan's characters shuffled."""
    text = plan.text()
    return "".join(rng.sample(text, len(text)))


def hallucinated_object(plan: Plan, scene: Scene, rng: random.Random, pickupable: tuple[str, ...] = ()) -> Plan | None:
    """(j) the first PickupObject's object replaced, everywhere the plan names it, by a movable type of the domain
    (`pickupable`: the object-type table's) that the scene does not have."""
    first = next((s for s in plan.steps if s.action == "PickupObject"), None)
    present = {o.word for o in scene.objects.values()}
    # `applesliced` is no hallucination where the scene has an apple: it exists once the apple is sliced
    pool = [w for w in pickupable if w.removesuffix("sliced") not in present and w + "sliced" not in present]
    if first is None or not pool:
        return None
    old, w = first.args[0], rng.choice(pool)
    return Plan(tuple(PlanStep(s.action, tuple(w if a == old else a for a in s.args)) for s in plan.steps))


def fixed_pickup(plan: Plan, scene: Scene, rng: random.Random) -> Plan | None:
    """(k) the first PickupObject made to pick up fixed furniture: what the agent went to (a fixed type), else
    another fixed type of the scene."""
    steps = list(plan.steps)
    k = next((i for i, s in enumerate(steps) if s.action == "PickupObject"), None)
    if k is None:
        return None
    fixed = _words(scene, movable=False)
    goto = next((steps[i].args[0] for i in range(k - 1, -1, -1) if steps[i].action == "GotoLocation"), None)
    w = goto if goto in fixed and goto not in _words(scene, movable=True) else _other(rng, fixed, steps[k].args[0])
    if w is None:
        return None
    steps[k] = PlanStep("PickupObject", (w,))
    return Plan(tuple(steps))


def put_before_pickup(plan: Plan, scene: Scene, rng: random.Random) -> Plan | None:
    """(l) the first PutObject moved to just before the first PickupObject: putting with an empty hand."""
    steps = list(plan.steps)
    k = next((i for i, s in enumerate(steps) if s.action == "PickupObject"), None)
    j = next((i for i, s in enumerate(steps) if s.action == "PutObject" and k is not None and i > k), None)
    if j is None:
        return None
    return Plan(tuple(steps[:k] + [steps[j]] + steps[k:j] + steps[j + 1:]))


def _lamp_steps(plan: Plan, scene: Scene) -> tuple[int, int] | None:
    """Where a look-at plan walks to its lamp and switches it on (the GotoLocation and the ToggleObject)."""
    steps = plan.steps
    k = next((i for i, s in enumerate(steps) if s.action == "ToggleObject"), None)
    if k is None or k == 0 or steps[k - 1].action != "GotoLocation":
        return None
    return k - 1, k


def lamp_walk_away(plan: Plan, scene: Scene, rng: random.Random) -> Plan | None:
    """(m) look at in light: the lamp switched on, then a walk to a receptacle type none of whose instances is
    within 2 m of the lamp (ALFRED's judge wants the lamp on and in view at the end)."""
    where = _lamp_steps(plan, scene)
    if where is None:
        return None
    lamp = plan.steps[where[1]].args[0]
    lamps = [o.position for o in scene.objects.values() if o.word == lamp]
    far = [w for w in _words(scene, movable=False, receptacle=True)
           if all(math.dist((o.position[0], o.position[2]), (p[0], p[2])) > 2.0
                  for o in scene.objects.values() if o.word == w for p in lamps)]
    if not lamps or not far:
        return None
    return Plan(plan.steps + (PlanStep("GotoLocation", (rng.choice(far),)),))


def lamp_first(plan: Plan, scene: Scene, rng: random.Random) -> Plan | None:
    """(n) look at in light: the walk to the lamp and switching it on moved to the start, the object fetched after."""
    where = _lamp_steps(plan, scene)
    if where is None or where[0] == 0:
        return None
    g, k = where
    steps = list(plan.steps)
    return Plan(tuple(steps[g:k + 1] + steps[:g] + steps[k + 1:]))


def pick_two_split(plan: Plan, scene: Scene, rng: random.Random, traj: Trajectory | None = None
                   ) -> tuple[Plan, list[StepIds]] | None:
    """(o) pick two: the second object put into another instance of the goal's receptacle type (ALFRED's ids, the
    second put's receptacle and the walk before it changed; words cannot say which instance)."""
    if traj is None or traj.task_type != "pick_two_obj_and_place" or traj.pddl_params.get("object_sliced"):
        return None   # sliced: the expert cuts where it put the objects, so the slices lie in one receptacle anyway
    ids = located(plan.steps, StepIds.of(traj), scene)   # as the scene spells them (every expert walk has a pose)
    puts = [i for i, s in enumerate(plan.steps) if s.action == "PutObject"]
    if len(puts) < 2 or len(ids) != len(plan.steps):
        return None
    k = puts[1]
    first = ids[puts[0]].receptacle_id
    if first not in scene.objects:
        return None
    t = scene.objects[first].type
    others = sorted(o.object_id for o in scene.objects.values()
                    if o.type == t and o.object_id != first and not o.movable and o.pose is not None)
    g = next((i for i in range(k - 1, -1, -1) if plan.steps[i].action == "GotoLocation"), None)
    if not others or g is None or ids[g] is None:
        return None
    other = rng.choice(others)
    ids[k] = replace(ids[k], receptacle_id=other)
    ids[g] = replace(ids[g], location=scene.objects[other].pose)
    return plan, ids


WITH_IDS = ("pick_two_split",)   # corruptions executed with instance ids (not written by --plans-out)

CORRUPTIONS: dict[str, Callable[[Plan, Scene, random.Random], Plan | str | None]] = {
    "unchanged": lambda plan, scene, rng: plan,
    "no_goto": no_goto,
    "goto_swapped": goto_swapped,
    "drop_last": drop_last,
    "pickup_swapped": pickup_swapped,
    "put_swapped": put_swapped,
    "first_goto_dropped": first_goto_dropped,
    "state_change_dropped": state_change_dropped,
    "goto_wrong_receptacle": goto_wrong_instance,
    "garbage": garbage,
    "hallucinated_object": hallucinated_object,
    "fixed_pickup": fixed_pickup,
    "put_before_pickup": put_before_pickup,
    "lamp_walk_away": lamp_walk_away,
    "lamp_first": lamp_first,
    "pick_two_split": pick_two_split,
}
# The failure class each corruption is (roblm.sim.failures), and the share of its plans that must land there.
CLASS_TARGETS = {"unchanged": ("none", 0.97), "garbage": ("parse", 1.0), "hallucinated_object": ("hallucination", 0.9),
                 "fixed_pickup": ("affordance", 0.9), "put_before_pickup": ("precondition", 0.9),
                 "drop_last": ("goal_unmet", 0.9), "no_goto": ("unreachable", 0.75),
                 "lamp_walk_away": ("goal_unmet", 0.9), "pick_two_split": ("goal_unmet", 0.9)}
# What the issue asks of a faithful simulator (share of corrupted plans reaching the goal, at most).
BOUNDS = {"visible": {"no_goto": 0.02, "goto_swapped": 0.08, "drop_last": 0.01, "pickup_swapped": 0.01,
                      "put_swapped": 0.01, "lamp_walk_away": 0.0, "pick_two_split": 0.0},
          "location": {"no_goto": 0.02, "goto_swapped": 0.02, "drop_last": 0.01, "pickup_swapped": 0.01,
                       "put_swapped": 0.01, "lamp_walk_away": 0.0, "pick_two_split": 0.0}}


@dataclass
class CheckOptions:
    alfred: str | None
    layouts: str
    data: str | None = None
    object_types: str = ""
    splits: tuple[str, ...] = ("valid_seen", "valid_unseen")
    reach: str = "visible"
    seed: int = 0
    summary_json: str | None = None
    progress: bool = True
    plans_out: str | None = None
    goal_rules: str = "alfred"

    def __post_init__(self):
        check_mode(self.reach)
        check_rules(self.goal_rules)


def corrupted(trajs: list[Trajectory], builder, seed: int = 0):
    """Every (trajectory, scene, corruption name, corrupted plan text, instance ids or None) that applies, in a
    fixed order."""
    pickupable = tuple(sorted(t.word for t in builder.types.types.values() if t.has("Pickupable")))
    for traj in trajs:
        scene = builder.build(traj)
        truth = Plan.of(traj)
        for name, corrupt in CORRUPTIONS.items():
            rng = random.Random(f"{seed}|{traj.trial_id}|{name}")
            extra = (pickupable,) if corrupt is hallucinated_object else (traj,) if name in WITH_IDS else ()
            plan, ids = corrupt(truth, scene, rng, *extra), None
            if isinstance(plan, tuple):
                plan, ids = plan
            if plan is None or (name != "unchanged" and plan == truth and ids is None):
                continue
            yield traj, scene, name, plan if isinstance(plan, str) else plan.text(), ids


def lamp_distance(sim: SymbolicSimulator, pddl: dict) -> float | None:
    """The agent's horizontal distance to the nearest lamp of the goal's type that is on (None: none is on)."""
    lamp = (pddl.get("toggle_target") or "").lower()
    a = sim.agent_pose()
    d = [math.hypot(sim.position(o)[0] - a.x, sim.position(o)[2] - a.z) for o in sim.object_ids()
         if sim.object(o).word == lamp and sim.is_("on", o)]
    return min(d) if d else None


def check(trajs: list[Trajectory], builder, reach: str, seed: int = 0, progress: bool = False,
          plans_out: list | None = None, goal_rules: str = "alfred") -> dict:
    """Success rate and failure classes of every corruption, overall and per task type (corruptions that do not
    apply are skipped); trajectories whose goal holds before any step. `plans_out` collects each case as a plans
    file's rows (one per annotation; `sample`: 0, 1, ... over the corruptions that apply to the trajectory, as a
    `--planner file` run numbers them)."""
    from roblm.progress import progress as bar_for
    counts: dict[str, dict[str, list[int]]] = {k: defaultdict(lambda: [0, 0]) for k in CORRUPTIONS}
    classes: dict[str, dict[str, int]] = {k: defaultdict(int) for k in CORRUPTIONS}
    accepted: dict[str, list[str]] = defaultdict(list)
    at_start: list[str] = []
    order: dict[str, int] = defaultdict(int)   # per trajectory, its corruptions numbered as a run numbers samples
    bar = bar_for(total=len(trajs), desc=f"check-simulator ({reach})", enabled=progress)
    last = None
    far: dict[str, list[int]] = defaultdict(lambda: [0, 0])   # lamp corruptions ending > 1.5 m from the lamp
    for traj, scene, name, text, ids in corrupted(trajs, builder, seed):
        if traj is not last:
            bar.update(1)
            last = traj
            if goal_conditions(SymbolicSimulator(scene, reach), traj.task_type, traj.pddl_params, goal_rules).success:
                at_start.append(f"{traj.split}/{traj.trial_id}")
        parsed = parse_plan(text)
        sim = SymbolicSimulator(scene, reach)
        ex = Executor(sim, goal_rules=goal_rules).run(parsed.plan, ids, traj.task_type, traj.pddl_params)
        cls = failure_class(parsed.ok, parsed.plan, ex.steps, ex.success, scene)
        classes[name][cls] += 1
        if name.startswith("lamp_") and (d := lamp_distance(sim, traj.pddl_params)) is not None and d > 1.5:
            far[name][0] += ex.success
            far[name][1] += 1
        if plans_out is not None and ids is None:
            plans_out += [{"split": traj.split, "trial_id": traj.trial_id, "annotation": a,
                           "sample": order[traj.trial_id], "plan": text, "corruption": name, "expected_class": cls}
                          for a in range(len(traj.annotations))]
            order[traj.trial_id] += 1
        for key in (traj.task_type, "all"):
            counts[name][key][0] += ex.success
            counts[name][key][1] += 1
        if ex.success and name != "unchanged":
            accepted[name].append(f"{traj.trial_id} {text}")
        if not ex.success and name == "unchanged":
            accepted["unchanged_failed"].append(f"{traj.trial_id} {cls} {ex.failure_reason}")
    bar.close()
    table = {name: {k: {"success": v[0], "total": v[1], "rate": round(v[0] / v[1], 4)} for k, v in sorted(c.items())}
             for name, c in counts.items()}
    bounds = BOUNDS[reach]
    verdict = {name: {"rate": table[name]["all"]["rate"] if "all" in table[name] else None, "bound": b,
                      "ok": "all" in table[name] and table[name]["all"]["rate"] <= b} for name, b in bounds.items()}
    shares = {name: {c: round(n / sum(d.values()), 4) for c, n in sorted(d.items(), key=lambda x: -x[1])}
              for name, d in classes.items() if d}
    class_verdict = {name: {"class": c, "share": shares.get(name, {}).get(c, 0.0), "at_least": b,
                            "ok": shares.get(name, {}).get(c, 0.0) >= b} for name, (c, b) in CLASS_TARGETS.items()}
    return {"reach": reach, "goal_rules": goal_rules, "seed": seed, "trajectories": len(trajs), "corruptions": table,
            "bounds": verdict,
            "lamp_far": {k: {"success": v[0], "total": v[1], "rate": round(v[0] / v[1], 4)} for k, v in far.items()},
            "failure_classes": shares, "class_targets": class_verdict,
            "goal_at_start": {"trajectories": len(at_start), "examples": at_start[:50]},
            "accepted": {k: v[:50] for k, v in accepted.items()}}


def render(summary: dict) -> str:
    """A Markdown table: success rate per corruption (rows) and task type (columns)."""
    types = sorted({t for c in summary["corruptions"].values() for t in c if t != "all"})
    short = lambda t: t.replace("pick_", "").replace("_then_place_in_recep", "").replace("_and_place", "")
    lines = [f"reach = {summary['reach']}, goal rules = {summary.get('goal_rules', 'alfred')}, "
             f"{summary['trajectories']} trajectories, seed {summary['seed']}: "
             "share of plans reaching the goal", "",
             "| corruption | " + " | ".join(short(t) for t in types) + " | all | n |",
             "|---" * (len(types) + 3) + "|"]
    for name, c in summary["corruptions"].items():
        cells = [f"{c[t]['rate']:.3f}" if t in c else "-" for t in types]
        lines.append(f"| {name} | " + " | ".join(cells) + f" | **{c['all']['rate']:.3f}** | {c['all']['total']} |"
                     if "all" in c else f"| {name} | " + " | ".join(cells) + " | - | 0 |")
    lines += ["", "Failure classes (roblm.sim.failures): share of each corruption's plans; **bold** the class it is", "",
              "| corruption | " + " | ".join(FAILURE_CLASSES[:7]) + " | n |", "|---" * 9 + "|"]
    for name, shares in summary.get("failure_classes", {}).items():
        want = CLASS_TARGETS.get(name, ("",))[0]
        cells = [(f"**{shares.get(c, 0):.3f}**" if c == want else f"{shares.get(c, 0):.3f}") for c in FAILURE_CLASSES[:7]]
        lines.append(f"| {name} | " + " | ".join(cells) + f" | {summary['corruptions'][name]['all']['total']} |")
    for name, v in summary.get("lamp_far", {}).items():
        lines.append(f"\n{name}, the agent ending more than 1.5 m from the lit lamp: {v['success']} of {v['total']} "
                     "reach the goal")
    g = summary.get("goal_at_start")
    if g is not None:
        lines += ["", f"Goal already met before any step (a scene reconstruction defect): {g['trajectories']} of "
                      f"{summary['trajectories']} trajectories" + (f" ({', '.join(g['examples'][:5])})" if g['examples'] else "")]
    return "\n".join(lines)


def run(opts: CheckOptions) -> dict:
    from roblm.dataset.samples import evaluation_builder, evaluation_trajectories
    t0 = time.perf_counter()
    report = SkipReport()
    trajs = evaluation_trajectories(opts.alfred, opts.data, opts.splits, report)
    builder = evaluation_builder(opts.layouts, opts.object_types, trajs, opts.data)
    plans = [] if opts.plans_out else None
    summary = check(trajs, builder, opts.reach, opts.seed, opts.progress, plans, opts.goal_rules)
    summary["splits"] = list(opts.splits)
    if plans is not None:   # for `--planner file --plans` (its rows' failure_class against expected_class)
        import pandas as pd
        Path(opts.plans_out).parent.mkdir(parents=True, exist_ok=True)
        pd.DataFrame(plans).to_json(opts.plans_out, orient="records", lines=True)
        summary["plans_out"] = {"path": opts.plans_out, "rows": len(plans)}
    summary["seconds"] = round(time.perf_counter() - t0, 2)
    if opts.summary_json:
        Path(opts.summary_json).parent.mkdir(parents=True, exist_ok=True)
        Path(opts.summary_json).write_text(json.dumps(summary, indent=2))
    return summary


def register_cli(sub, common, locations) -> None:
    p = sub.add_parser("check-simulator", help="execute seeded corruptions of the expert plans; print success rates")
    common(p)
    # the prepared folder's trajectories and scene evidence (default: none, ALFRED's files read here)
    add_options(p, SampleOptions, only=("data",), defaults={"data": None})
    add_options(p, SimOptions, only=("reach", "goal_rules"))
    p.add_argument("--seed", type=int, default=0, help="seed of the corruptions")
    p.add_argument("--plans-out", default=None, metavar="FILE.jsonl",
                   help="also write every corrupted plan as a plans file for --planner file (one row per annotation and "
                        "corruption; columns corruption and expected_class name them)")

    def main(args) -> int:
        alfred, layouts = locations(args)
        s = run(CheckOptions(alfred, layouts, args.data, args.object_types, tuple(args.splits), args.reach,
                             args.seed, args.summary_json, not args.no_progress, args.plans_out, args.goal_rules))
        print(render(s))
        print(json.dumps({"bounds": s["bounds"], "class_targets": s["class_targets"], "seconds": s["seconds"]}, indent=2))
        return 0 if all(v["ok"] for v in (*s["bounds"].values(), *s["class_targets"].values())) else 1
    p.set_defaults(func=main)
