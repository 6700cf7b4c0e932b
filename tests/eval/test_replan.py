"""Replanning after a failed step: what the loop keeps, bans and records, and that it never reads the goal."""
from __future__ import annotations

import pandas as pd
import pytest

from roblm.dataset.plan import parse_plan
from roblm.dataset.samples import scene_words
from roblm.eval.config import EvalConfig, OptionError
from roblm.eval.replan import replan
from roblm.eval.workers import SimulationWorker
from roblm.planners.base import Planned
from tests.conftest import LAYOUTS, SAMPLE


class TruthPlanner:
    """Continues every prefix with the sample's ground-truth steps from that position; records what it is asked."""

    def __init__(self, give: str = "truth"):
        self.asked, self.give = [], give

    def continue_plans(self, rows, prefixes, bans):
        self.asked += list(zip(prefixes, bans))
        out = []
        for r, p, b in zip(rows, prefixes, bans):
            truth = r["plan"].split()
            rest = truth[len(p.split()):] if self.give == "truth" else [f"{b.index}.{b.action}({','.join(b.args)})"]
            out.append(" ".join(p.split() + rest))
        return out, 0.02


def _cfg(prepared, **kw):
    # a configuration the workers can use without a checkpoint; the tests then set cfg.replan, all replan() reads
    return EvalConfig(data=str(prepared), alfred=str(SAMPLE), layouts=str(LAYOUTS), planner="expert",
                      splits=("valid_seen",), **kw)


def _wrong_goto(sim, row, want_reason: str) -> str | None:
    """The row's true plan with its first GotoLocation sent elsewhere, failing first with `want_reason`."""
    from roblm.eval.scoring import first_failure
    truth = parse_plan(row["plan"]).plan
    scene, traj = sim.world.scene(row["split"], row["trial_id"]), sim.world.trajectory(row["split"], row["trial_id"])
    present = sorted(scene_words(row))
    for word in (["bathtubbasin", "garbagecan", "sofa", "toilet"] if want_reason == "no_such_object" else present):
        if word == truth.steps[0].args[0] or (want_reason == "no_such_object" and word in present):
            continue
        text = row["plan"].replace(f"0.GotoLocation({truth.steps[0].args[0]})", f"0.GotoLocation({word})", 1)
        f = first_failure(scene, traj, text, [], backend=sim.backend)
        if f is not None and f["reason"] == want_reason:
            return text
    return None


def test_replanning_keeps_what_was_done_bans_the_failure_and_never_reads_the_goal(prepared_sample, monkeypatch):
    from roblm.sim import grounding
    cfg = _cfg(prepared_sample)
    cfg.replan = 2
    sim = SimulationWorker(cfg)
    rows = pd.read_parquet(prepared_sample / "valid_seen.parquet").to_dict("records")
    cases = []
    for reason in ("no_such_object", "not_reachable"):
        row = next(r for r in rows if _wrong_goto(sim, r, reason))
        cases.append((reason, row, _wrong_goto(sim, row, reason)))
    planner = TruthPlanner()
    real = grounding.goal_conditions

    def goal_check(*a, **k):
        raise AssertionError("replanning read the goal")
    monkeypatch.setattr(grounding, "goal_conditions", goal_check)
    out = replan([c[1] for c in cases], [Planned([c[2]], 0.1) for c in cases], cfg, planner, sim)
    monkeypatch.setattr(grounding, "goal_conditions", real)
    # absent type: the GotoLocation itself failed and is banned; object out of reach after the walk: the walk is
    # what is banned and decoded again, the walk itself stays carried out (an abandoned one)
    (p1, b1), (p2, b2) = planner.asked
    assert (p1, b1.index, b1.action) == ("", 0, "GotoLocation") and (p2, b2.index, b2.action) == ("", 0, "GotoLocation")
    assert out[0].fields["replans"][0]["action"] == "GotoLocation"
    assert out[1].fields["replans"][0]["step"] == 1 and out[1].fields["replans"][0]["reason"] == "not_reachable"
    assert out[1].executed == [{"step": None, "action": "GotoLocation", "args": list(b2.args),
                                "instance": out[1].executed[0]["instance"]}]
    for (reason, row, wrong), p in zip(cases, out):
        assert p.texts == [row["plan"]] and p.fields["initial_plan"] == wrong and p.fields["n_replans"] == 1
    scored = sim.score([c[1] for c in cases], out)   # the goal is checked once, here
    plain = sim.score([c[1] for c in cases], [Planned([c[1]["plan"]]) for c in cases])
    assert all(s["success"] and s["generated"] == c[1]["plan"] for s, c in zip(scored, cases))
    assert scored[1]["low_actions"] > plain[1]["low_actions"]   # the abandoned walk is counted
    assert scored[0]["replans"][0]["banned"].startswith("0.GotoLocation(")
    from roblm.eval.rows import sample_table
    from roblm.eval.summary import aggregate, summarize
    rows = scored + [plain[0] | {"sample": 1, "replans": [], "n_replans": 0}]   # and one sample not replanned
    df = sample_table([r | {"replan": 2} for r in rows]).to_pandas()
    s = summarize(df, aggregate(df))["by_split"]["valid_seen"]["replanning"]
    assert s == {"samples_replanned": round(2 / 3, 4), "replans_per_sample": round(2 / 3, 4)}


def test_putting_what_is_not_in_hand_bans_that_object_there(prepared_sample):
    cfg = _cfg(prepared_sample)
    cfg.replan = 1
    sim = SimulationWorker(cfg)
    row = next(r for r in pd.read_parquet(prepared_sample / "valid_seen.parquet").to_dict("records")
               if r["task_type"] == "pick_and_place_simple")
    steps = parse_plan(row["plan"]).plan.steps
    put = next(k for k, s in enumerate(steps) if s.action == "PutObject")
    other = next(w for w in sorted(scene_words(row)) if w != steps[put].args[0])
    wrong = row["plan"].replace(f"PutObject({steps[put].args[0]},", f"PutObject({other},")
    planner = TruthPlanner()
    out = replan([row], [Planned([wrong])], cfg, planner, sim)
    (prefix, ban), = planner.asked
    assert (ban.index, ban.action, ban.args) == (put, "PutObject", (other,)) and len(prefix.split()) == put
    assert out[0].fields["replans"][0]["reason"] == "holding_other_object" and out[0].texts == [row["plan"]]
    assert sim.score([row], out)[0]["success"]


def test_replans_stop_after_r_and_only_for_failures(prepared_sample):
    cfg = _cfg(prepared_sample)
    sim = SimulationWorker(cfg)
    rows = pd.read_parquet(prepared_sample / "valid_seen.parquet").head(2).to_dict("records")
    stubborn = TruthPlanner(give="the same failed step")
    wrong = "0.GotoLocation(bathtubbasin) 1.PickupObject(bathtubbasin)"
    for r in (0, 1, 3):
        cfg.replan = r
        stubborn.asked = []
        out = replan(rows, [Planned([wrong]), Planned([rows[1]["plan"]])], cfg, stubborn, sim)
        assert out[0].fields["n_replans"] == r and len(stubborn.asked) == r   # the good plan is never replanned
        assert out[1].fields["n_replans"] == 0 and out[1].texts == [rows[1]["plan"]]
    assert replan(rows[:1], [Planned([], failure="timeout")], cfg, stubborn, sim)[0].fields["n_replans"] == 0


def test_a_sample_whose_failure_cannot_be_found_is_an_error_row_and_the_others_replan(prepared_sample, monkeypatch):
    """The simulator raising on one sample (a grounding bug) makes that sample's error row, with the exception's
    type and traceback; the other sample is replanned and scored."""
    import roblm.eval.workers as workers
    cfg = _cfg(prepared_sample)
    cfg.replan = 2
    sim = SimulationWorker(cfg)
    rows = pd.read_parquet(prepared_sample / "valid_seen.parquet").drop_duplicates("trial_id").head(2).to_dict("records")
    wrong = "0.GotoLocation(bathtubbasin) 1.PickupObject(bathtubbasin)"
    real = workers.first_failure

    def broken_for_one(scene, traj, *a, **k):
        if traj.trial_id == rows[0]["trial_id"]:
            raise KeyError("a grounding bug")
        return real(scene, traj, *a, **k)
    monkeypatch.setattr(workers, "first_failure", broken_for_one)
    out = replan(rows, [Planned([wrong]), Planned([wrong])], cfg, TruthPlanner(), sim)
    assert out[0].texts == [] and out[0].fields["error_kind"] == "KeyError" and "a grounding bug" in out[0].fields["traceback"]
    assert out[1].fields["n_replans"] >= 1 and "error" not in out[1].fields
    scored = sim.score(rows, out)
    assert [r["error_kind"] for r in scored][:1] == ["KeyError"] and scored[1].get("error") is None


@pytest.mark.parametrize("kw, says", [(dict(replan=-1), "--replan -1"),
                                      (dict(replan=1), "needs a planner that can continue a plan"),
                                      (dict(replan=1, simulate=False), "needs a planner that can continue a plan")])
def test_bad_replan_options_are_refused(prepared_sample, kw, says):
    with pytest.raises(OptionError, match=says):
        _cfg(prepared_sample, **kw)
