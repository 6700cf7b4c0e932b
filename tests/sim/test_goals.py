"""The judge's rules on states built for them: names, marks on objects that exist, one object per receptacle."""
from dataclasses import replace

from roblm.alfred.scene import same_place
from roblm.alfred.trajectories import parse_object_id
from roblm.dataset.plan import Plan
from roblm.sim.goals import goal_conditions, judge, targets
from roblm.sim.grounding import Executor, StepIds
from roblm.sim.symbolic import SymbolicSimulator


def _obj(oid, type_, **kw):
    base = {"objectId": oid, "objectType": type_, "pickupable": False, "receptacle": False,
            "receptacleObjectIds": None, "parentReceptacles": None, "toggleable": False, "isToggled": False,
            "visible": False}
    return base | kw


def test_a_goals_type_names_what_its_substring_names_under_alfreds_rules():
    pen = {"object_target": "Pen", "parent_target": "Drawer", "toggle_target": "", "mrecep_target": "",
           "object_sliced": False}
    meta = {"objects": [_obj("Pencil|+01.00|+00.80|+00.50", "Pencil", pickupable=True),
                        _obj("Drawer|+01.00|+00.60|+00.50", "Drawer", receptacle=True,
                             receptacleObjectIds=["Pencil|+01.00|+00.80|+00.50"])], "inventoryObjects": []}
    no_marks = {"cleaned": set(), "heated": set(), "cooled": set()}
    assert judge(meta, no_marks, "pick_and_place_simple", pen, "alfred").success
    assert not judge(meta, no_marks, "pick_and_place_simple", pen, "exact").success
    # ALFRED's THOR spells some types in its own case: the exact rule ignores case
    bottle = pen | {"object_target": "Glassbottle"}
    meta["objects"][0] = _obj("Glassbottle|+01.00|+00.80|+00.50", "GlassBottle", pickupable=True)
    meta["objects"][1]["receptacleObjectIds"] = ["Glassbottle|+01.00|+00.80|+00.50"]
    assert judge(meta, no_marks, "pick_and_place_simple", bottle, "alfred").success
    assert judge(meta, no_marks, "pick_and_place_simple", bottle, "exact").success
    assert targets(pen | {"object_sliced": True})["object"] == "PenSliced"


def test_pick_two_wants_both_in_one_receptacle_and_counts_two_slices():
    p = {"object_target": "Apple", "parent_target": "Plate", "toggle_target": "", "mrecep_target": "",
         "object_sliced": True}
    s1, s2 = "Apple|+00.10|+00.90|+00.00|AppleSliced_1", "Apple|+00.10|+00.90|+00.00|AppleSliced_2"
    objs = [_obj(s1, "AppleSliced", pickupable=True), _obj(s2, "AppleSliced", pickupable=True),
            _obj("Plate|+00.50|+00.90|+00.00", "Plate", receptacle=True, receptacleObjectIds=[s1]),
            _obj("Plate|+00.90|+00.90|+00.00", "Plate", receptacle=True, receptacleObjectIds=[s2])]
    marks = {"cleaned": set(), "heated": set(), "cooled": set()}
    r = judge({"objects": objs, "inventoryObjects": []}, marks, "pick_two_obj_and_place", p)
    assert (r.satisfied, r.total) == (3, 4)   # two slices exist (2), one in the best plate (1)
    objs[2]["receptacleObjectIds"] = [s1, s2]
    assert judge({"objects": objs, "inventoryObjects": []}, marks, "pick_two_obj_and_place", p).success


def test_closing_the_fridge_cools_what_is_in_it_not_slices_yet_to_be_cut(trajectories, builder):
    t = next(t for t in trajectories if t.task_type == "pick_cool_then_place_in_recep")
    sim = SymbolicSimulator(builder.build(t), "location")
    fridge = next(o for o in sim.object_ids() if sim.object(o).type == "Fridge")
    whole = next(o for o in sim.object_ids() if o in sim.slices_of)
    parent = dict(sim.state.parent) | {whole: fridge}
    sim.restore(replace(sim.state, parent=parent, opened=frozenset({fridge}), at=frozenset({fridge})))
    assert sim.close(fridge).ok
    assert whole in sim.state.cool and not any(s in sim.state.cool for s in sim.slices_of[whole])


def test_a_lamp_on_but_out_of_view_fails_look_at(trajectories, builder):
    t = next(t for t in trajectories if t.task_type == "look_at_obj_in_light")
    sim = SymbolicSimulator(builder.build(t))
    ex = Executor(sim).run(Plan.of(t), StepIds.of(t), t.task_type, t.pddl_params)
    assert ex.success
    far = max(sim.scene.grid, key=lambda g: abs(g[0] * 0.25 - sim.agent_pose().x) + abs(g[1] * 0.25 - sim.agent_pose().z))
    sim.restore(replace(sim.state, pose=replace(sim.state.pose, x=far[0] * 0.25, z=far[1] * 0.25)))
    r = goal_conditions(sim, t.task_type, t.pddl_params)
    assert (r.satisfied, r.total) == (1, 2)   # still holding the object; the lamp is on but not in view


def test_no_scene_holds_two_copies_of_one_receptacle(trajectories, builder):
    for t in trajectories:
        scene = builder.build(t)
        layout = set(builder._layout(t.floor_plan).receptacle_poses)
        fixed = [o for o in scene.objects.values() if not o.movable]
        for i, a in enumerate(fixed):
            for b in fixed[i + 1:]:
                ta, pa = parse_object_id(a.object_id)
                tb, pb = parse_object_id(b.object_id)
                if ta == tb and same_place(pa, pb):
                    # a double cabinet's two doors: two layout objects a centimetre apart
                    assert a.object_id in layout and b.object_id in layout, (t.trial_id, a.object_id, b.object_id)
        # the plan's own spellings resolve to the scene's objects
        for s in t.steps:
            if s.receptacle_id:
                assert scene.canonical(s.receptacle_id) in scene.objects, (t.trial_id, s.receptacle_id)
