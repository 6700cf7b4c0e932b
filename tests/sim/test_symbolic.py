from hypothesis import HealthCheck, given, settings, strategies as st

from roblm.sim.grounding import Executor, StepIds
from roblm.sim.goals import goal_conditions
from roblm.dataset.plan import Plan, PlanStep
from roblm.sim.symbolic import SymbolicSimulator

MICROWAVE = "Microwave|+01.83|+00.90|-01.35"


def _sim(builder, traj):
    return SymbolicSimulator(builder.build(traj))


def test_every_expert_plan_reaches_its_goal_with_ids(builder, trajectories):
    for t in trajectories:
        ex = Executor(_sim(builder, t)).run(Plan.of(t), StepIds.of(t), t.task_type, t.pddl_params)
        assert ex.success, (t.task, ex.failure_reason)
        assert ex.goal.fraction == 1.0 and all(s.ok for s in ex.steps)


def test_expert_plans_from_words_only(builder, trajectories):
    results = {}
    for t in trajectories:
        ex = Executor(_sim(builder, t)).run(Plan.of(t), None, t.task_type, t.pddl_params)
        results[t.task] = ex
    by_type = {}
    for task, ex in results.items():
        by_type.setdefault(task.split("-")[0], []).append(ex.success)
    assert all(any(v) for v in by_type.values()) and len(by_type) == 7
    failed = sorted(k for k, ex in results.items() if not ex.success)
    # Words cannot say which box holds the statue: the one known failure on the sample.
    assert failed == ["pick_and_place_with_movable_recep-Statue-Box-CoffeeTable-204"]


def test_plate_cooling_goal_conditions(builder, plate_traj):
    sim = _sim(builder, plate_traj)
    assert goal_conditions(sim, plate_traj.task_type, plate_traj.pddl_params).satisfied == 0
    ex = Executor(sim).run(Plan.of(plate_traj), None, plate_traj.task_type, plate_traj.pddl_params)
    assert ex.success and (ex.goal.satisfied, ex.goal.total) == (3, 3)
    shelf, plate = ex.steps[0].instance, ex.steps[1].instance
    # Words only: the nearest shelf from which a plate can be taken, and a plate within reach there.
    assert shelf.startswith("Shelf|") and plate.startswith("Plate|") and sim.container(plate).startswith("Cabinet|")
    assert sim.is_("cool", plate)
    assert ex.low_actions > 20 and ex.path_m > 0


def test_wrong_plans_fail_with_reasons(builder, plate_traj):
    sim = _sim(builder, plate_traj)
    ex = Executor(sim).run(Plan((PlanStep("PutObject", ("plate", "cabinet")), PlanStep("PickupObject", ("unicorn",)),
                                 PlanStep("GotoLocation", ("shelf",)), PlanStep("PickupObject", ("plate",)),
                                 PlanStep("SliceObject", ("apple",)), PlanStep("CoolObject", ("plate",)))),
                           None, plate_traj.task_type, plate_traj.pddl_params)
    assert [(s.ok, s.reason) for s in ex.steps] == [
        (False, "not_holding"), (False, "no_such_object"), (True, ""), (True, ""), (False, "no_knife"),
        (False, "not_reachable")]
    assert not ex.success and ex.failure_reason == "step 0 PutObject(plate,cabinet): not_holding"


def test_primitive_preconditions(builder, plate_traj):
    sim = _sim(builder, plate_traj)
    fridge = "Fridge|-00.04|+00.00|+02.18"
    assert sim.pickup("Nothing|+00.00|+00.00|+00.00").reason == "no_such_object"
    assert sim.put(fridge).reason == "not_holding"
    pose = sim.object(fridge).pose
    assert sim.navigate(pose, (fridge,)).ok
    cabinet_items = [o for o, p in sim.state.parent.items() if p == fridge]
    if cabinet_items:
        assert sim.pickup(cabinet_items[0]).reason == "receptacle_closed"
    assert sim.open(fridge).ok and sim.open(fridge).reason == "already_open"
    assert sim.close(fridge).ok and sim.toggle_on(fridge).reason == "not_toggleable"


ACTIONS = st.lists(st.tuples(st.sampled_from(["navigate", "open", "close", "pickup", "put", "on", "off", "slice"]),
                             st.integers(0, 10_000)), max_size=25)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                 HealthCheck.too_slow])
@given(ACTIONS, ACTIONS)
def test_restore_is_exact(builder, trajectories, before, after):
    t = next(t for t in trajectories if t.task.startswith("pick_clean_then_place_in_recep-TomatoSliced"))
    sim = _sim(builder, t)
    ids = sorted(sim.objects)
    posed = [o for o in ids if sim.object(o).pose is not None]

    def play(seq):
        for act, k in seq:
            oid = ids[k % len(ids)]
            if act == "navigate":
                o = posed[k % len(posed)]
                sim.navigate(sim.object(o).pose, (o,))
            else:
                {"open": sim.open, "close": sim.close, "pickup": sim.pickup, "put": sim.put, "on": sim.toggle_on,
                 "off": sim.toggle_off, "slice": sim.slice}[act](oid)
    play(before)
    snap = sim.save()
    frozen = (snap.pose, snap.at, snap.held, dict(snap.parent), snap.opened, snap.on, snap.clean, snap.hot, snap.cool,
              snap.sliced, snap.slice_home, snap.low_actions, snap.path_m)
    play(after)
    sim.restore(snap)
    assert sim.state == snap
    s = sim.state
    assert (s.pose, s.at, s.held, s.parent, s.opened, s.on, s.clean, s.hot, s.cool, s.sliced, s.slice_home,
            s.low_actions, s.path_m) == frozen
    # The snapshot itself was not changed by what ran after it.
    play(after)
    assert dict(snap.parent) == frozen[3]
