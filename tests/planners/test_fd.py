"""PDDL problems, the FD-accepted domain, Fast Downward from the wheel, plan conversion and the baseline."""
import re

from roblm.planners.fd.validate import validate_plan
from dataclasses import replace

from roblm.planners.fd.solver import _convert, find_domain, solve, solve_trajectory, to_high_level
from roblm.sim.grounding import Executor
from roblm.planners.fd.pddl import fd_domain, problem
from roblm.dataset.plan import parse_plan
from roblm.sim.symbolic import SymbolicSimulator
from tests.conftest import LAYOUTS, SAMPLE

DOMAIN = find_domain(SAMPLE)


def test_domain_transform_keeps_actions_and_drops_costs():
    original = open(DOMAIN).read()
    text = fd_domain(DOMAIN)
    assert "totalCost" not in text and "(:functions" not in text
    assert ":equality" in text and "(:constants" in text and "SinkBasinType" in text
    actions = lambda t: sorted(re.findall(r"\(:action\s+(\S+)", t))
    assert actions(text) == actions(original) and len(actions(text)) >= 10


def test_problem_of_the_plate_trajectory(builder, plate_traj):
    prob = problem(builder.build(plate_traj), plate_traj, builder.types)
    assert "(:goal" in prob.text and "PlateType" in prob.text and "FridgeType" in prob.text
    assert "(atLocation agent1 " in prob.text and "(isCool " in prob.text.split("(:goal")[1]
    assert all(isinstance(v, str) for v in prob.names.values()) and prob.locations


def test_solve_convert_and_execute_with_fd_instances(builder, plate_traj):
    scene = builder.build(plate_traj)
    res = solve_trajectory(scene, plate_traj, builder.types, DOMAIN, time_limit=30)
    assert res.status == "solved" and res.fd_plan
    plan = parse_plan(res.plan_text).plan
    assert [s.action for s in plan.steps][-2:] == ["GotoLocation", "PutObject"]
    assert "CoolObject" in plan.actions and len(res.step_ids) == len(plan.steps)
    ex = Executor(SymbolicSimulator(scene)).run(plan, res.step_ids, plate_traj.task_type, plate_traj.pddl_params)
    assert ex.success, ex.failure_reason
    prob = problem(scene, plate_traj, builder.types)
    assert to_high_level(res.fd_plan, prob) == plan
    # FD's own instances: the plate it picks from the dining table is the one it puts in the cabinet
    ids = {s.action: i for s, i in zip(plan.steps, res.step_ids)}
    pick, cool, put = ids["PickupObject"], ids["CoolObject"], ids["PutObject"]
    assert pick.object_id == put.object_id and pick.object_id.startswith("Plate|")
    assert pick.receptacle_id.startswith("DiningTable|") and put.receptacle_id.startswith("Cabinet|")
    assert cool.object_id.startswith("Fridge|")
    assert all(i.location for s, i in zip(plan.steps, res.step_ids) if s.action == "GotoLocation")
    ok, msg = validate_plan(fd_domain(DOMAIN), res.problem, res.fd_plan)
    assert ok is True and msg == "VALID"
    bad, _ = validate_plan(fd_domain(DOMAIN), res.problem, res.fd_plan[:-1])   # the last put left out
    assert bad is False


def test_look_at_goals_want_the_agent_at_the_lit_lamp(builder, trajectories):
    """ALFRED's goal (gen/goal_library.py): holding the object at the lamp's location. With the lamp on from the
    start, Fast Downward must still end there; its plan then meets ALFRED's judge (the lamp in view) in both modes."""
    looks = [t for t in trajectories if t.task_type == "look_at_obj_in_light"]
    for t in looks:
        scene = builder.build(t)
        lamp = next(o for o in scene.objects.values() if o.type == t.pddl_params["toggle_target"])
        scene = replace(scene, toggled_on=scene.toggled_on | {lamp.object_id})
        prob = problem(scene, t, builder.types)
        assert "(atLocation agent1 ?x)" in prob.text.split("(:goal")[1]
        res = solve(fd_domain(DOMAIN), prob.text, 30)
        assert res.solved, res.message
        steps = _convert(res.fd_plan, prob)
        assert not any(s.action == "ToggleObject" for s, _ in steps)   # already on
        for reach in ("visible", "location"):
            ids = [i for _, i in steps] if reach == "location" else [replace(i, location=None) for _, i in steps]
            ex = Executor(SymbolicSimulator(scene, reach)).run(to_high_level(res.fd_plan, prob), ids, t.task_type,
                                                                t.pddl_params)
            assert ex.success, (t.task, reach, ex.failure_reason, res.fd_plan)
    assert len(looks) >= 5


def test_pruned_problem_keeps_what_the_goal_needs(builder, plate_traj):
    scene = builder.build(plate_traj)
    full, pruned = problem(scene, plate_traj, builder.types, prune=False), problem(scene, plate_traj, builder.types)
    kinds = lambda prob: {scene.objects[o].type for o in prob.names.values() if o in scene.objects}
    assert kinds(pruned) < kinds(full) and len(pruned.locations) < len(full.locations)
    # the plate's table, the goal's cabinets and the fridge the task cools in stay
    assert {"Plate", "DiningTable", "Cabinet", "Fridge"} <= kinds(pruned)
    assert "Microwave" not in kinds(pruned) and "Microwave" in kinds(full)


def test_unsolvable_pruned_problem_falls_back_to_the_full_one(builder, plate_traj, monkeypatch):
    import roblm.planners.fd.pddl as pddl
    monkeypatch.setattr(pddl, "_usable", lambda scene, traj, keep, fixed, lamps: ([], []))   # prunes every receptacle
    res = solve_trajectory(builder.build(plate_traj), plate_traj, builder.types, DOMAIN, time_limit=30)
    assert res.status == "solved" and res.message.startswith("pruned problem unsolvable")
    assert "(receptacleType fridge_" in res.problem   # the full problem: the pruned one had no receptacles


def test_failures_are_results_not_exceptions(builder, plate_traj):
    prob = problem(builder.build(plate_traj), plate_traj, builder.types)
    dom = fd_domain(DOMAIN)
    goal = prob.text.index("(:goal")
    impossible = prob.text[:goal] + "(:goal (and (holds agent1 agent1)))\n)"
    assert solve(dom, impossible, time_limit=20).status == "unsolvable"
    assert solve(dom, "(define (problem broken", time_limit=20).status == "translator_error"
    assert solve("(define (domain nope))", prob.text, time_limit=20).status == "translator_error"


def test_distributed_fd_rows_simulate_with_fd_instances(prepared_sample, tmp_path):
    import pandas as pd
    from roblm.eval.config import EvalConfig
    from roblm.eval.execute import run_local
    cfg = EvalConfig(data=str(prepared_sample), alfred=str(SAMPLE), layouts=str(LAYOUTS), planner="fd",
                     splits=("valid_seen",), shard_size=16)
    info = run_local(cfg, tmp_path, "fd")
    df = pd.concat([pd.read_parquet(f) for f in sorted((info.out / "samples").glob("*.parquet"))])
    n = len(pd.read_parquet(prepared_sample / "valid_seen.parquet"))
    assert len(df) == n and df["error"].isna().all() and (df["fd_status"] == "solved").all()
    assert df["success"].all() and all(len(s) == len(p.split()) for s, p in zip(df["subtask"], df["target_plan"]))
