"""Failure classes: each corruption of the expert plans lands in the class it is, in check-simulator and in the
rows of a run that reads the corrupted plans through `--planner file`."""
from __future__ import annotations

from pathlib import Path

import pandas as pd

from roblm.dataset.plan import Plan, PlanStep
from roblm.eval.config import EvalConfig
from roblm.eval.execute import run_local
from roblm.sim.check_simulator import CLASS_TARGETS, CORRUPTIONS, check
from roblm.sim.failures import alignment, row_class, step_class, step_diff
from tests.conftest import LAYOUTS, SAMPLE


def test_step_classes_on_the_plate_scene(builder, plate_traj):
    scene = builder.build(plate_traj)
    assert step_class(PlanStep("PickupObject", ("unicornhorn",)), "no_such_object", scene) == "hallucination"
    assert step_class(PlanStep("PutObject", ("plate", "spaceship")), "no_such_object", scene) == "hallucination"
    # a counter top cannot be picked up, whatever the simulator said first (it may be out of reach too)
    assert step_class(PlanStep("PickupObject", ("countertop",)), "not_reachable", scene) == "affordance"
    flat = next(o.word for o in scene.objects.values() if not any(x.receptacle for x in scene.instances(o.word)))
    assert step_class(PlanStep("PutObject", ("plate", flat)), "not_holding", scene) == "affordance"
    assert step_class(PlanStep("PutObject", ("plate", "cabinet")), "not_holding", scene) == "precondition"
    assert step_class(PlanStep("PickupObject", ("plate",)), "hand_full", scene) == "precondition"
    assert step_class(PlanStep("PickupObject", ("plate",)), "not_reachable", scene) == "unreachable"
    assert step_class(PlanStep("GotoLocation", ("cabinet",)), "no_path", scene) == "unreachable"


def test_step_diff_and_alignment():
    s = lambda a, *x: PlanStep(a, x)   # noqa: E731
    truth = Plan((s("GotoLocation", "a"), s("PickupObject", "b"), s("GotoLocation", "c"), s("PutObject", "b", "c")))
    assert step_diff(truth, truth) == (0, 0)
    dropped = Plan(truth.steps[:-1])
    assert step_diff(dropped, truth) == (0, 1)
    longer = Plan(truth.steps[:2] + (s("GotoLocation", "x"),) + truth.steps[2:])
    assert step_diff(longer, truth) == (1, 0)
    assert alignment(longer, truth) == [(0, 0), (1, 1), (2, None), (3, 2), (4, 3)]
    swapped = Plan(truth.steps[:1] + (s("PickupObject", "z"),) + truth.steps[2:])
    assert step_diff(swapped, truth) == (1, 1) and alignment(swapped, truth)[1] == (1, 1)


def test_row_class_of_rows_without_a_simulation():
    assert row_class({"error_kind": "MissingPlan", "failure_class": "none"}) == "no_plan"
    assert row_class({"error_kind": "PlannerTimeout"}) == "no_plan"
    assert row_class({"error_kind": "LLMRequestError"}) == "error"
    assert row_class({"simulated": False, "failure_reason": "fd: unsolvable"}) == "no_plan"
    assert row_class({"simulated": False, "parsed": False}) == "parse"
    assert row_class({"simulated": False, "parsed": True}) is None
    assert row_class({"simulated": True, "failure_class": "goal_unmet"}) == "goal_unmet"


def test_corruptions_land_in_their_class(builder, trajectories):
    valid = [t for t in trajectories if t.split != "train"]
    s = check(valid, builder, "visible")
    for name, (cls, share) in CLASS_TARGETS.items():
        got = s["failure_classes"][name].get(cls, 0.0)
        # 28 trajectories: one miss is 3.6%, so the sample's bar is lower than the valid splits' (docs/analysis.md)
        assert got >= min(share, 0.85), (name, cls, s["failure_classes"][name])
    assert s["goal_at_start"]["trajectories"] == 0


def test_rows_of_a_file_run_carry_the_class_check_simulator_gave(prepared_sample, builder, trajectories, tmp_path):
    valid = [t for t in trajectories if t.split != "train"]
    plans: list = []
    check(valid, builder, "visible", plans_out=plans)
    f = tmp_path / "corrupted.jsonl"
    pd.DataFrame(plans).to_json(f, orient="records", lines=True)
    cfg = EvalConfig(data=str(prepared_sample), alfred=str(SAMPLE), layouts=str(LAYOUTS), planner="file",
                     plans=str(f), shard_size=64)
    info = run_local(cfg, tmp_path, "corrupted")
    rows = pd.read_parquet(Path(info.out) / "samples")
    assert len(rows) == len(plans) and rows.error.isna().all()   # count in = count out
    want = pd.DataFrame(plans)
    m = rows.merge(want, on=["split", "trial_id", "annotation", "sample"], validate="one_to_one")
    assert len(m) == len(rows)
    mismatch = m[m.failure_class != m.expected_class]
    # the scene the run builds is the same (prepared evidence = the sample's), so the class is the same
    assert mismatch.empty, mismatch[["corruption", "failure_class", "expected_class", "failure_reason"]].head()
    # and each corruption lands in the class it was built to show (not only the class check-simulator computed
    # with the same classifier: that agreement holds for a broken classifier too)
    present = [n for n in CLASS_TARGETS if (m.corruption == n).any()]   # pick_two_split grounds by ids: no row
    assert len(present) >= len(CLASS_TARGETS) - 1, present
    for name in present:
        cls, share = CLASS_TARGETS[name]
        got = (m[m.corruption == name].failure_class == cls).mean()
        assert got >= min(share, 0.85), (name, cls, got)
    by = m.groupby("corruption").failure_class.agg(lambda x: x.value_counts(normalize=True).to_dict())
    assert by["garbage"] == {"parse": 1.0} and set(m.corruption) <= set(CORRUPTIONS)
    assert (m[m.corruption == "drop_last"].missing_steps == 1).all()
    assert (m[m.corruption == "unchanged"][["extra_steps", "missing_steps"]] == 0).all().all()
