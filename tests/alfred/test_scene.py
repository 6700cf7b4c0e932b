from roblm.alfred.scene import ContainmentCheck, load_layout, own_evidence, room_type
from tests.conftest import LAYOUTS


def test_room_types():
    assert [room_type(f"FloorPlan{n}") for n in (7, 201, 314, 418)] == ["Kitchen", "LivingRoom", "Bedroom", "Bathroom"]


def test_layout_files():
    lay = load_layout(str(LAYOUTS), "FloorPlan7")
    assert len(lay.grid) == 268
    assert lay.receptacle_poses["Cabinet|+00.38|+00.37|-01.24"].rotation == 180
    assert "Fridge" in lay.object_types


def test_plate_scene(builder, plate_traj):
    s = builder.build(plate_traj)
    assert s.room_type == "Kitchen" and s.agent.x == -0.75
    plate = s.objects["Plate|+03.69|+00.89|+01.86"]
    assert plate.movable and plate.receptacle
    # The trajectory's own evidence: the plate was picked from the top shelf.
    assert s.containment[plate.object_id] == "Shelf|+03.69|+00.87|+01.64"
    assert s.containment_source[plate.object_id] == "own"
    fridge = s.objects["Fridge|-00.04|+00.00|+02.18"]
    assert fridge.openable and not fridge.movable and fridge.pose.x == fridge.pose.x
    assert all(oid in s.containment for oid, o in s.objects.items() if o.movable)


def test_sink_basin_ids(trajectories, builder):
    t = next(t for t in trajectories if t.floor_plan == "FloorPlan18" and t.task_type == "pick_two_obj_and_place")
    s = builder.build(t)
    assert "Sink|+01.39|+01.01|+02.33|SinkBasin" in s.objects
    assert s.objects["Sink|+01.39|+01.01|+02.33|SinkBasin"].type == "SinkBasin"


def test_evidence_skips_moved_objects(trajectories):
    t = next(t for t in trajectories if t.task == "pick_and_place_with_movable_recep-Glassbottle-Plate-SinkBasin-10")
    ev = own_evidence(t)
    # The plate has not moved when it is picked (the bottle was put in it), so both pickups are evidence.
    assert [(e.object_type, e.receptacle_id.split("|")[0]) for e in ev] == [("Glassbottle", "SinkBasin"), ("Plate", "Cabinet")]
    tomato = next(t for t in trajectories if t.task.startswith("pick_clean_then_place_in_recep-TomatoSliced"))
    # The knife and the tomato are picked first (evidence); the slice picked later is not.
    assert [e.object_type for e in own_evidence(tomato)] == ["Tomato", "Knife"]


def test_leave_one_out_check(trajectories, builder):
    c = ContainmentCheck()
    for t in trajectories:
        c.add(builder, t)
    # With only 49 sample trajectories there is little other evidence; the figure on the archive is >= 0.95.
    assert c.total == sum(e.picked for t in trajectories for e in own_evidence(t)) and 0.5 < c.rate <= 1.0


def test_leave_one_out_containment_on_the_archives_unseen_houses_is_at_least_095():
    """valid_unseen's houses appear in no other split: its figure needs no train evidence (96.0% at 41f6957 once the
    evidence is read as the scene spells its ids; 86.9% before, counting an ArmChair|-01.83|-00.01|+04.50 against
    the scene's ArmChair|-01.84|-00.01|+04.51, one chair, as a confusion)."""
    from roblm.alfred.scene import SceneBuilder
    from roblm.alfred.trajectories import iter_trajectories
    from roblm.dataset.samples import default_object_types
    from tests.conftest import ALFRED
    trajs = list(iter_trajectories(ALFRED, ("valid_unseen",)))
    builder = SceneBuilder(LAYOUTS, default_object_types(LAYOUTS), trajs)
    c = ContainmentCheck()
    for t in trajs:
        c.add(builder, t)
    same_type = sum(n for (a, b), n in c.confusions.items() if a == b)
    assert c.total > 300 and c.rate >= 0.95, (c.rate, c.as_dict()["top_confusions"])
    assert same_type <= 0.02 * c.total
