"""The `visible` and `location` reach rules: camera geometry, the simulator's use of them, the THOR stand-in."""
from __future__ import annotations

import pytest

from roblm.alfred.trajectories import Pose
from roblm.sim.grounding import Executor, StepIds
from roblm.dataset.plan import Plan
from roblm.alfred.camera import VISIBILITY_M, in_view, look_actions, nearest_in_view, sees
from roblm.sim.base import closed_holder
from roblm.sim.symbolic import SymbolicSimulator

AGENT = Pose(0.0, 0.0, 0, 30)     # at the origin, facing +z, camera 30 degrees down


def test_in_view_is_the_camera_frustum_within_the_visibility_distance():
    assert in_view(AGENT, (0.0, 0.9, 1.0))                 # on a counter 1 m ahead
    assert not in_view(AGENT, (0.0, 0.9, -1.0))            # behind
    assert not in_view(AGENT, (1.2, 0.9, 0.6))             # 63 degrees to the right: outside 90-degree view
    assert not in_view(AGENT, (0.0, 0.9, VISIBILITY_M + 0.05))
    assert in_view(AGENT, (0.0, 0.9, VISIBILITY_M + 0.05), radius=0.1)   # the collider reaches into range
    # the range is horizontal (THOR's capsule around the agent's axis): a high shelf 1.4 m ahead is in range
    assert in_view(AGENT, (0.0, 2.0, 1.4), horizon=-30)
    # at the feet: out of view looking ahead, in view looking down 60 degrees
    assert not in_view(AGENT, (0.0, 0.05, 0.3), horizon=0) and in_view(AGENT, (0.0, 0.05, 0.3), horizon=60)
    # rotation 90 faces +x
    assert in_view(Pose(0.0, 0.0, 90, 30), (1.0, 0.9, 0.0)) and not in_view(Pose(0.0, 0.0, 90, 30), (0.0, 0.9, 1.0))


def test_a_fixed_receptacle_is_seen_from_a_pose_it_was_acted_on_from():
    far = [(5.0, 0.9, 5.0)]
    key = frozenset({(AGENT.grid, AGENT.rotation, AGENT.horizon)})
    assert sees(AGENT, far, None, movable=False, recorded=key)
    assert not sees(AGENT, far, 0, movable=False, recorded=key)     # at another horizon: by geometry only
    assert not sees(AGENT, far, None, movable=True, recorded=key)   # poses count for fixed objects only


def test_look_actions_and_put_spot():
    assert look_actions(30, 60) == ("LookDown", "LookDown") and look_actions(30, 0) == ("LookUp", "LookUp")
    assert look_actions(15, 15) == ()
    pts = [(0.0, 0.9, 3.0), (0.0, 0.9, 1.2), (0.0, 0.9, 0.8), (0.0, 0.9, -1.0)]
    assert nearest_in_view(AGENT, pts) == (0.0, 0.9, 0.8)
    assert nearest_in_view(AGENT, [(0.0, 0.9, -1.0)]) is None


def _first_pickup(traj):
    return next(i for i, s in enumerate(traj.steps) if s.action == "PickupObject")


def test_pickup_needs_the_object_in_view_or_at_the_location(builder, plate_traj):
    """The plate trajectory: the agent starts away from the plate; it cannot pick it up before going there."""
    k = _first_pickup(plate_traj)
    plate = plate_traj.steps[k].object_id
    prefix = Plan(Plan.of(plate_traj).steps[k - 1:k + 1])   # GotoLocation(diningtable) PickupObject(plate)
    for reach in ("visible", "location"):
        sim = SymbolicSimulator(builder.build(plate_traj), reach)
        assert not sim.reachable(plate) and sim.pickup(plate).reason == "not_reachable"
        for ids in (None, StepIds.of(plate_traj)[k - 1:k + 1]):
            sim = SymbolicSimulator(builder.build(plate_traj), reach)
            ex = Executor(sim).run(prefix, ids)
            held = sim.holding()   # from words, any plate it can reach; with ALFRED's ids, that plate
            assert all(o.ok for o in ex.steps) and (held == plate if ids else sim.object(held).type == "Plate")


def test_closed_receptacles_hide_what_is_inside(builder, trajectories):
    """An object in a closed fridge is out of view until the fridge is opened (visible) and cannot be taken
    without opening it (both modes)."""
    for t in trajectories:
        scene = builder.build(t)
        inside = [(o, r) for o, r in scene.containment.items() if scene.objects[r].type == "Fridge"]
        if inside:
            break
    else:
        pytest.skip("no object in a fridge in the sample")
    obj, fridge = inside[0]
    sim = SymbolicSimulator(scene, "visible")
    pose = scene.objects[fridge].pose
    assert sim.navigate(pose, (fridge,)).ok
    assert closed_holder(sim, obj) == fridge and not sim.reachable(obj)
    assert sim.pickup(obj).reason == "receptacle_closed"
    h = sim.view_horizons(fridge)
    assert h and sim.look(h[0]).ok and sim.open(fridge).ok
    assert closed_holder(sim, obj) is None


def test_location_mode_acts_only_where_the_agent_went(builder, plate_traj):
    """ALFRED's PDDL: at the plate's shelf the agent reaches the plate and the shelf, and nothing else however
    near."""
    k = _first_pickup(plate_traj)
    sim = SymbolicSimulator(builder.build(plate_traj), "location")
    plate = plate_traj.steps[k].object_id
    shelf = sim.container(plate)
    Executor(sim).run(Plan(Plan.of(plate_traj).steps[k - 1:k + 1]), StepIds.of(plate_traj)[k - 1:k + 1])
    assert sim.holding() == plate and shelf in sim.located_at() and sim.reachable(shelf)
    others = [o for o in sim.object_ids() if o not in sim.located_at() and sim.top(o) not in sim.located_at()]
    assert others and not any(sim.reachable(o) for o in others)
    assert all(sim.reachable(o) == (o in sim.located_at() or sim.top(o) in sim.located_at()) for o in sim.object_ids())


def test_expert_plans_in_both_modes(builder, trajectories):
    """Every sample expert plan succeeds with ALFRED's ids in both modes; from words all but the known one."""
    for reach in ("visible", "location"):
        failed = []
        for t in trajectories:
            ids = Executor(SymbolicSimulator(builder.build(t), reach)).run(Plan.of(t), StepIds.of(t), t.task_type,
                                                                           t.pddl_params)
            assert ids.success, (reach, t.task, ids.failure_reason)
            words = Executor(SymbolicSimulator(builder.build(t), reach)).run(Plan.of(t), None, t.task_type,
                                                                             t.pddl_params)
            if not words.success:
                failed.append(t.task)
        assert failed == ["pick_and_place_with_movable_recep-Statue-Box-CoffeeTable-204"], (reach, failed)


def test_the_thor_stand_in_answers_visible_with_the_same_rule(builder, plate_traj):
    """The stand-in's `visible` flags equal the symbolic simulator's reach at the trajectory's start and after
    going to the plate's receptacle."""
    from roblm.sim.thor import ThorBackend, ThorOptions
    scene = builder.build(plate_traj)
    thor = ThorBackend(ThorOptions(controller="standin", reach="visible"))(scene, plate_traj)
    sym = SymbolicSimulator(scene, "visible")
    goto = plate_traj.steps[_first_pickup(plate_traj) - 1]
    for step in (None, goto):
        if step is not None:
            for sim in (thor, sym):
                assert sim.navigate(step.location).ok
        ids = [o for o in sym.object_ids() if o in scene.objects]
        assert [o for o in ids if thor.reachable(o)] == [o for o in ids if sym.reachable(o)]
        assert any(sym.reachable(o) for o in ids)
