"""The AI2-THOR backend against THOR's request/response formats (the stand-in); live THOR tests skip here."""
import os
import sys

import pytest

from roblm.eval.config import EvalConfig
from roblm.eval.execute import run_local
from roblm.sim.grounding import Executor
from roblm.dataset.plan import Plan
from roblm.sim.symbolic import SymbolicSimulator
from roblm.sim.thor import ThorBackend, ThorOptions, ThorUnavailable, choose_platform, start_controller
from roblm.sim.thor_standin import StandInController
from tests.conftest import LAYOUTS, SAMPLE

LIVE = os.environ.get("ROBLM_THOR_LIVE") == "1"
NO_LIVE = "AI2-THOR cannot start on this machine: its Unity build is downloaded at run time (set ROBLM_THOR_LIVE=1 " \
          "where THOR runs)"


def run(backend, builder, traj):
    return Executor(backend(builder.build(traj), traj)).run(Plan.of(traj), None, traj.task_type, traj.pddl_params)


@pytest.mark.parametrize("navigation", ["teleport", "steps"])
def test_expert_plans_succeed_as_in_the_symbolic_simulator(trajectories, builder, navigation):
    thor = ThorBackend(ThorOptions(navigation=navigation, controller="standin"))
    outcomes = []
    for t in trajectories:
        sym = Executor(SymbolicSimulator(builder.build(t))).run(Plan.of(t), None, t.task_type, t.pddl_params)
        ex = run(thor, builder, t)
        outcomes.append((t.trial_id, sym.success, ex.success, ex.goal.fraction if ex.goal else None,
                         sym.goal.fraction if sym.goal else None))
    assert [o[1] for o in outcomes] == [o[2] for o in outcomes]
    assert [o[3] for o in outcomes] == [o[4] for o in outcomes]
    assert sum(o[2] for o in outcomes) == len(trajectories) - 1   # the one the symbolic simulator fails too


def test_reset_and_actions_speak_thor(plate_traj, builder):
    c = StandInController()
    sim = ThorBackend(ThorOptions(), controller=c)(builder.build(plate_traj), plate_traj)
    setup = [r["action"] for r in c.requests]
    setup = setup[:setup.index("TeleportFull") + 1]
    # ALFRED's restore order: toggles, dirty/empty state, object poses, then the agent
    assert setup[0] == "Reset" and setup[-2:] == ["SetObjectPoses", "TeleportFull"]
    assert set(setup[1:-2]) <= {"SetObjectToggles", "SetStateOfAllObjects"}
    poses = next(r for r in c.requests if r["action"] == "SetObjectPoses")["objectPoses"]
    assert len(poses) == len(plate_traj.object_poses)
    assert set(poses[0]) == {"objectName", "position", "rotation"} and set(poses[0]["position"]) == {"x", "y", "z"}
    tp = next(r for r in c.requests if r["action"] == "TeleportFull")
    a = plate_traj.agent_pose
    assert (tp["x"], tp["z"], tp["rotation"], tp["horizon"], tp["standing"]) == (
        a.x, a.z, {"x": 0, "y": a.rotation, "z": 0}, a.horizon, True)
    ex = Executor(sim).run(Plan.of(plate_traj), None, plate_traj.task_type, plate_traj.pddl_params)
    assert ex.success
    acts = [r for r in c.requests if r["action"] in ("OpenObject", "PutObject", "CloseObject")]
    fridge = next(r for r in acts if r["action"] == "OpenObject" and r["objectId"].startswith("Fridge"))
    assert fridge["forceAction"] is False   # under `visible` THOR itself judges what the agent sees
    put = next(r for r in acts if r["action"] == "PutObject")
    assert set(put) == {"action", "objectId", "forceAction", "placeStationary"}   # ai2thor 5: objectId = receptacle
    cooled = [o for o in sim.object_ids() if sim.is_("cool", o)]
    sym = SymbolicSimulator(builder.build(plate_traj))
    Executor(sym).run(Plan.of(plate_traj), None, plate_traj.task_type, plate_traj.pddl_params)
    # ALFRED's rule: closing the fridge cools what is inside it (the plate and what the fridge held)
    assert "Plate" in {sim.object(o).type for o in cooled} and set(cooled) == {o for o in sym.state.cool if sym.present(o)}


def test_location_reach_forces_interactions_as_alfreds_env(plate_traj, builder):
    c = StandInController()
    sim = ThorBackend(ThorOptions(reach="location"), controller=c)(builder.build(plate_traj), plate_traj)
    assert Executor(sim).run(Plan.of(plate_traj), None, plate_traj.task_type, plate_traj.pddl_params).success
    acts = [r for r in c.requests if r["action"] in ("OpenObject", "PickupObject", "PutObject", "CloseObject")]
    assert acts and all(r["forceAction"] is True for r in acts)


def test_puts_are_forced_as_in_alfreds_env(plate_traj, builder):
    # THOR refuses a put its default receptacle types do not allow unless forced; ALFRED's env forces every put
    c = StandInController(fits=lambda obj, recep: False)
    sim = ThorBackend(ThorOptions(reach="visible"), controller=c)(builder.build(plate_traj), plate_traj)
    assert Executor(sim).run(Plan.of(plate_traj), None, plate_traj.task_type, plate_traj.pddl_params).success
    puts = [r for r in c.requests if r["action"] == "PutObject"]
    assert puts and all(r["forceAction"] is True for r in puts)
    # and the stand-in does apply THOR's rule to a put that is not forced
    last = puts[-1]["objectId"]   # the receptacle the plan put its object in last, in view from where it ends
    held = next(o for o in c.objects if o.startswith(plate_traj.pddl_params["object_target"]))
    assert c.step(action="PickupObject", objectId=held, forceAction=True).metadata["lastActionSuccess"]
    c.objects[last]["isOpen"] = True
    ev = c.step(action="PutObject", objectId=last, forceAction=False)
    assert not ev.metadata["lastActionSuccess"] and "cannot be placed" in ev.metadata["errorMessage"]
    assert c.step(action="PutObject", objectId=last, forceAction=True).metadata["lastActionSuccess"]


def test_alfred_thor_api_names_the_receptacle_separately(plate_traj, builder):
    c = StandInController()
    sim = ThorBackend(ThorOptions(api="2.1"), controller=c)(builder.build(plate_traj), plate_traj)
    assert Executor(sim).run(Plan.of(plate_traj), None, plate_traj.task_type, plate_traj.pddl_params).success
    put = next(r for r in c.requests if r["action"] == "PutObject")
    assert put["objectId"].startswith("Plate") and "receptacleObjectId" in put


def metadata_state(c: StandInController) -> list:
    ev = c._event("state", True)
    return sorted((o["objectId"], str(o["position"]), o["isOpen"], o["isToggled"], o["isSliced"],
                   tuple(o["parentReceptacles"] or ()), o["isPickedUp"]) for o in ev.metadata["objects"]) + \
        [str(ev.metadata["agent"]), str(ev.metadata["inventoryObjects"])]


def test_restore_of_save_gives_back_thor_state(trajectories, builder):
    t = next(t for t in trajectories if t.task_type == "pick_heat_then_place_in_recep" and "Slice" in Plan.of(t).text())
    c = StandInController()
    sim = ThorBackend(ThorOptions(), controller=c)(builder.build(t), t)
    steps = Plan.of(t).steps
    ex = Executor(sim)
    # half the plan, a snapshot, the rest (slicing, heating), then back
    ex.run(Plan(steps[:2]), None)
    snap, before = sim.save(), metadata_state(c)
    replays = sim.replays
    sim.restore(snap)
    assert metadata_state(c) == before and sim.replays == replays      # nothing changed: no replay
    assert all(o.ok for o in ex.run(Plan(steps[2:]), None).steps)
    assert metadata_state(c) != before
    replays = sim.replays
    sim.restore(snap)
    assert metadata_state(c) == before
    assert sim.replays == replays + 1
    assert sim.counters() == (snap.low_actions, snap.path_m) and sim.located_at() == snap.at
    # a pose-only change rolls back by teleport alone
    p = sim.agent_pose()
    sim.navigate(sim.object(next(o for o in sim.object_ids() if sim.object(o).pose)).pose)
    sim.restore(snap)
    assert sim.agent_pose() == p and sim.replays == replays + 1 and metadata_state(c) == before


def test_failed_thor_action_is_a_reason_not_an_exception(plate_traj, builder):
    c = StandInController()
    sim = ThorBackend(ThorOptions(), controller=c)(builder.build(plate_traj), plate_traj)
    fridge = next(o for o in sim.object_ids() if o.startswith("Fridge"))
    r = sim.put(fridge)
    assert not r.ok and r.reason == "not_holding"
    assert not sim.pickup("Nothing|+00.00|+00.00|+00.00").ok
    r = sim._do("FlyAway")
    assert not r.ok and r.reason.startswith("thor:FlyAway:Invalid action")


def test_no_thor_means_a_clear_cause(monkeypatch):
    monkeypatch.setitem(sys.modules, "ai2thor", None)
    with pytest.raises(ThorUnavailable, match="ai2thor package is not installed"):
        start_controller(ThorOptions())
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.setenv("PATH", "/nonexistent")
    with pytest.raises(ThorUnavailable, match=r"nvidia-smi not found.*DISPLAY unset"):
        choose_platform(ThorOptions())
    assert choose_platform(ThorOptions(x_display=":1")) == "Linux64"


def test_eval_job_runs_on_the_thor_backend(prepared_sample, tmp_path):
    common = dict(data=str(prepared_sample), alfred=str(SAMPLE), layouts=str(LAYOUTS), planner="expert",
                  splits=("valid_seen",), shard_size=16)
    sym = run_local(EvalConfig(**common), tmp_path, "sym")
    thor = run_local(EvalConfig(**common, simulator="thor", thor={"controller": "standin"}), tmp_path, "thor")
    import pandas as pd
    a = pd.concat([pd.read_parquet(f) for f in sorted((sym.out / "samples").glob("*.parquet"))])
    b = pd.concat([pd.read_parquet(f) for f in sorted((thor.out / "samples").glob("*.parquet"))])
    assert len(a) == len(b) > 0 and b["error"].isna().all()
    assert a["success"].tolist() == b["success"].tolist() and a["goal_fraction"].tolist() == b["goal_fraction"].tolist()


@pytest.mark.skipif(not LIVE, reason=NO_LIVE)
def test_live_thor_runs_an_expert_plan(plate_traj, builder):
    backend = ThorBackend(ThorOptions(api=os.environ.get("ROBLM_THOR_API", "5")))
    ex = run(backend, builder, plate_traj)
    assert ex.success, ex.failure_reason


def test_eval_job_stops_with_the_cause_when_thor_cannot_start(prepared_sample, tmp_path, monkeypatch, capsys):
    import importlib.util
    from pathlib import Path
    monkeypatch.setitem(sys.modules, "ai2thor", None)   # as on a machine without the package
    spec = importlib.util.spec_from_file_location("eval_job", Path(__file__).resolve().parents[2] / "jobs" / "eval.py")
    job = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, "eval_job", job)   # dataclasses look their module up there
    spec.loader.exec_module(job)
    assert job.main(["--local", "--planner", "expert", "--simulator", "thor", "--data", str(prepared_sample),
                     "--alfred", str(SAMPLE), "--layouts", str(LAYOUTS), "--out", str(tmp_path),
                     "--max-samples", "2"]) == 2   # ThorUnavailable: a user's error, one line
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("jobs/eval.py: ") and "ai2thor package is not installed" in err[0]
