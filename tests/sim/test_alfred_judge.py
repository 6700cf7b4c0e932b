"""roblm's goal conditions against ALFRED's own judge (env/tasks.py, loaded unchanged from ../shared/alfred/reference)
on the final states of many plans for every trajectory of the sample, under both reach modes."""
from __future__ import annotations

import json
import random
from collections import Counter
from dataclasses import replace

import pytest

from roblm.dataset.plan import Plan, PlanStep, parse_plan
from roblm.sim.check_simulator import corrupted
from roblm.sim.goals import env_marks, goal_conditions, thor_metadata
from roblm.sim.grounding import Executor, StepIds
from roblm.sim.symbolic import SymbolicSimulator
from tests.conftest import ALFRED, SAMPLE
from benchmarks.alfred_reference import AlfredJudge, load_tasks, write_reward_config

REFERENCE = ALFRED / "reference"
ACTIONS = ("GotoLocation", "PickupObject", "PutObject", "ToggleObject", "SliceObject", "HeatObject", "CoolObject",
           "CleanObject")


@pytest.fixture(scope="module")
def alfred_tasks():
    if not (REFERENCE / "env" / "tasks.py").is_file():
        pytest.fail(f"ALFRED's judge is not at {REFERENCE}/env/tasks.py (../shared/alfred/reference)")
    return load_tasks(REFERENCE)


@pytest.fixture(scope="module")
def judges(alfred_tasks, trajectories, tmp_path_factory):
    rc = write_reward_config(tmp_path_factory.mktemp("alfred") / "rewards.json")
    out = {}
    for t in trajectories:
        raw = json.loads((SAMPLE / "json_2.1.0" / t.split / t.task / t.trial_id / "traj_data.json").read_text())
        out[t.trial_id] = AlfredJudge(alfred_tasks, raw, rc)
    return out


def random_plan(scene, rng: random.Random, n: int = 8) -> Plan:
    """Steps drawn from the scene's words: most fail, some move, slice, heat or toggle something."""
    movable = sorted({o.word for o in scene.objects.values() if o.movable})
    fixed = sorted({o.word for o in scene.objects.values() if o.receptacle})
    toggles = sorted({o.word for o in scene.objects.values() if o.toggleable}) or fixed
    steps = []
    for _ in range(n):
        a = rng.choice(ACTIONS)
        if a == "GotoLocation":
            steps.append(PlanStep(a, (rng.choice(fixed + movable),)))
        elif a == "PutObject":
            steps.append(PlanStep(a, (rng.choice(movable), rng.choice(fixed))))
        elif a == "ToggleObject":
            steps.append(PlanStep(a, (rng.choice(toggles),)))
        else:
            steps.append(PlanStep(a, (rng.choice(movable),)))
    return Plan(tuple(steps))


def substring_plans(traj, scene) -> list[Plan]:
    """The expert's plan with its object replaced by every scene type whose THOR id contains the goal's type or is
    contained in it (Pencil for Pen, ButterKnife for Knife, a whole object for its slices), or by any other type."""
    truth = Plan.of(traj)
    first = next((s for s in truth.steps if s.action == "PickupObject"), None)
    if first is None:
        return []
    old = first.args[0]
    target = traj.pddl_params["object_target"]
    words = sorted({o.word for o in scene.objects.values() if o.movable and "sliced" not in o.word})
    related = [w for w in words if w != old and (target.lower() in w or w in target.lower())]
    rng = random.Random(traj.trial_id)
    picks = related + rng.sample(words, min(2, len(words)))
    return [Plan(tuple(PlanStep(s.action, tuple(w if a == old else a for a in s.args)) for s in truth.steps))
            for w in dict.fromkeys(picks) if w != old]


def edited_states(sim: SymbolicSimulator, traj, rng: random.Random, n: int = 8):
    """States no plan need reach: objects moved into receptacles (objects whose id holds a goal's type among them:
    slices, a Pencil for Pen), targets sliced, lamps switched, objects marked cleaned, heated or cooled, something
    held."""
    p = traj.pddl_params
    goal_names = [x for x in (p["object_target"], p.get("mrecep_target")) if x]
    start = sim.save()
    whole = [o for o in sim.object_ids() if o in sim.slices_of and any(x in o for x in goal_names)]
    for k in range(n):
        sim.restore(replace(start, sliced=start.sliced | frozenset(whole[:1] if k % 2 else ())))
        st = sim.save()
        ids = sim.object_ids()
        movable = [o for o in ids if sim.object(o).movable]
        recs = [o for o in ids if sim.object(o).receptacle]
        named = [o for o in movable if any(x in o for x in goal_names)]
        relatives = [o for o in named if sim.object(o).type not in goal_names]
        parents = [o for o in recs if p.get("parent_target") and p["parent_target"] in o] or recs
        parent = dict(st.parent)
        moved = rng.sample(named, min(len(named), rng.randint(1, 3))) + relatives[:2]
        for o in moved + rng.sample(movable, min(3, len(movable))):
            parent[o] = rng.choice(parents + recs[:3])
        lamps = [o for o in ids if sim.object(o).toggleable]
        on = frozenset(rng.sample(lamps, min(len(lamps), rng.randint(0, 2))))
        marked = frozenset(rng.sample(moved + movable, min(len(movable), rng.randint(0, 4))))
        held = rng.choice([None] + named + movable[:2])
        if held is not None:
            parent[held] = None
        sim.restore(replace(st, parent=parent, on=on, clean=marked, hot=marked, cool=frozenset(list(marked)[:2]),
                            held=held))
        yield
    sim.restore(start)


def cases(traj, builder, reach):
    """(name, final simulator) for every plan and state the test judges on one trajectory."""
    scene = builder.build(traj)
    truth = Plan.of(traj)
    yield "start", SymbolicSimulator(scene, reach)
    runs = [("expert", truth, None), ("expert_ids", truth, StepIds.of(traj))]
    runs += [(f"prefix_{k}", Plan(truth.steps[:k]), None) for k in range(1, len(truth.steps))]
    runs += [(f"corrupt_{name}", parse_plan(text).plan, ids)
             for _, _, name, text, ids in corrupted([traj], builder) if name != "garbage"]
    runs += [("substitute", p, None) for p in substring_plans(traj, scene)]
    rng = random.Random(f"random|{traj.trial_id}|{reach}")
    runs += [("random", random_plan(scene, rng), None) for _ in range(4)]
    for name, plan, ids in runs:
        sim = SymbolicSimulator(scene, reach)
        Executor(sim).run(plan, ids, traj.task_type, traj.pddl_params)
        yield name, sim
        if name == "expert":
            for _ in edited_states(sim, traj, random.Random(f"edit|{traj.trial_id}|{reach}")):
                yield "edited", sim


@pytest.mark.parametrize("reach", ["visible", "location"])
def test_goal_conditions_equal_alfreds_judge_on_every_case(reach, trajectories, builder, judges):
    seen: Counter = Counter()
    rules_differ = 0
    for t in trajectories:
        judge = judges[t.trial_id]
        for name, sim in cases(t, builder, reach):
            ours = goal_conditions(sim, t.task_type, t.pddl_params, "alfred")
            theirs = judge(thor_metadata(sim), env_marks(sim))
            assert (ours.satisfied, ours.total) == theirs, (reach, t.task, name, sim.holding())
            seen[(name.split("_")[0], ours.success)] += 1
            rules_differ += ours != goal_conditions(sim, t.task_type, t.pddl_params, "exact")
    total = sum(seen.values())
    # the cases cover successes and failures of every kind, and states where the two name rules differ
    assert total > 1500, total
    assert seen[("expert", True)] >= 95 and seen[("corrupt", False)] > 300 and seen[("random", False)] > 150
    assert seen[("edited", True)] > 0 and seen[("edited", False)] > 50
    assert rules_differ >= 15, rules_differ


def test_lamp_switched_on_then_left_is_no_success(trajectories, builder, judges):
    """ALFRED wants the lamp on and in view at the end: switching it on and walking away fails, in both judges."""
    looked = 0
    for t in (t for t in trajectories if t.task_type == "look_at_obj_in_light"):
        for reach in ("visible", "location"):
            for _, _, name, text, _ in corrupted([t], builder):
                if name != "lamp_walk_away":
                    continue
                sim = SymbolicSimulator(builder.build(t), reach)
                ex = Executor(sim).run(parse_plan(text).plan, None, t.task_type, t.pddl_params)
                assert all(s.ok for s in ex.steps) and not ex.success, (t.task, reach)
                assert judges[t.trial_id](thor_metadata(sim), env_marks(sim)) == (1, 2)
                looked += 1
    assert looked >= 8


def test_pick_two_counts_one_receptacle_instance(trajectories, builder, judges):
    """Two objects in two drawers are one goal condition of two, in roblm as in ALFRED."""
    split = 0
    for t in (t for t in trajectories if t.task_type == "pick_two_obj_and_place"):
        for _, scene, name, text, ids in corrupted([t], builder):
            if name != "pick_two_split":
                continue
            sim = SymbolicSimulator(scene, "location")
            ex = Executor(sim).run(parse_plan(text).plan, ids, t.task_type, t.pddl_params)
            assert (ex.goal.satisfied, ex.goal.total) == judges[t.trial_id](thor_metadata(sim), env_marks(sim))
            assert not ex.success
            split += 1
    assert split >= 3
