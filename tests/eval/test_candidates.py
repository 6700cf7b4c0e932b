"""--greedy-first: the greedy plan is executed first; more candidates are decoded only where one of its steps fails."""
from __future__ import annotations

import pandas as pd
import pytest

from roblm.eval.config import EvalConfig, OptionError
from roblm.eval.run import process_shard
from roblm.eval.workers import SimulationWorker
from roblm.planners.base import Planned
from tests.conftest import LAYOUTS, SAMPLE


class GreedyThenTruth:
    """Greedy plans given per row; more candidates: a plan no robot could do, then the ground truth."""

    def __init__(self, greedy: list[str], fail: bool = False):
        self.greedy, self.fail, self.asked = greedy, fail, []

    def plan(self, rows):
        return [Planned([g], 0.1) for g in self.greedy]

    def more_candidates(self, rows):
        self.asked += [r["trial_id"] for r in rows]
        if self.fail:
            raise RuntimeError("generation failed")
        return [Planned(["0.SliceObject(sofa)", r["plan"]], 0.05) for r in rows]


def _cfg(prepared):
    # workers without a checkpoint: the expert's configuration, then the flag the loop reads
    cfg = EvalConfig(data=str(prepared), alfred=str(SAMPLE), layouts=str(LAYOUTS), planner="expert",
                     splits=("valid_seen",), decoding="sample", num_samples=3, select="feasible")
    cfg.greedy_first = True
    return cfg


def test_more_candidates_only_where_the_greedy_plan_fails_and_never_the_goal(prepared_sample, monkeypatch):
    from roblm.sim import grounding
    cfg = _cfg(prepared_sample)
    sim = SimulationWorker(cfg)
    rows = pd.read_parquet(prepared_sample / "valid_seen.parquet").head(3).to_dict("records")
    no_goto = " ".join(s for s in rows[1]["plan"].split() if "GotoLocation" not in s)
    planner = GreedyThenTruth([rows[0]["plan"], no_goto, "0.PickupObject(("])

    def goal_check(*a, **k):
        raise AssertionError("the selector read the goal")
    real = grounding.goal_conditions
    monkeypatch.setattr(grounding, "goal_conditions", goal_check)
    from roblm.eval import scoring, workers
    from roblm.eval.candidates import select
    monkeypatch.setattr(workers, "_EXECUTED", type(workers._EXECUTED)())   # no plan executed before in this process
    runs, run = [], scoring.Executor.run
    monkeypatch.setattr(scoring.Executor, "run",
                        lambda self, plan, *a, **k: runs.append(plan) or run(self, plan, *a, **k))
    chosen = select(rows, planner.plan(rows), cfg, planner, sim)
    monkeypatch.setattr(grounding, "goal_conditions", real)
    monkeypatch.setattr(scoring.Executor, "run", run)
    # each greedy plan once; then only the new candidates, not the greedy plan again; and a plan once per scene
    # (the process keeps executable-step counts: annotations of one trajectory share their candidates' runs)
    executed = [(0, rows[0]["plan"]), (1, no_goto), (2, "0.PickupObject((")] + \
        [(i, t) for i in (1, 2) for t in ("0.SliceObject(sofa)", rows[i]["plan"])]
    assert len(runs) == len({(rows[i]["trial_id"], t) for i, t in executed})
    assert planner.asked == [rows[1]["trial_id"], rows[2]["trial_id"]]   # not the sample whose greedy plan works
    assert [c.fields["candidates"] for c in chosen] == [1, 3, 3]
    assert [c.fields["chosen_rank"] for c in chosen] == [0, 2, 2]
    assert all(c.fields["chosen_feasible"] for c in chosen)
    assert chosen[1].fields["candidate_steps_ok"][0] < len(no_goto.split())   # the greedy plan's count is kept

    out = process_shard(rows, cfg, planner, sim)
    assert [o["success"] for o in out] == [True, True, True]
    assert [o["greedy_first"] for o in out] == [True] * 3
    # a sample's planner time: its greedy plan's, plus its N-1 candidates' where they were decoded
    assert [o["gen_seconds"] for o in out] == pytest.approx([0.1, 0.2, 0.2])


def test_a_failed_batch_of_candidates_becomes_error_rows(prepared_sample):
    cfg = _cfg(prepared_sample)
    sim = SimulationWorker(cfg)
    rows = pd.read_parquet(prepared_sample / "valid_seen.parquet").head(2).to_dict("records")
    out = process_shard(rows, cfg, GreedyThenTruth(["0.PickupObject((", "0.PickupObject(("], fail=True), sim)
    assert len(out) == 2 and all(o["error_kind"] == "RuntimeError" and o["success"] is False for o in out)


def test_greedy_first_needs_feasible_selection_of_a_checkpoint(prepared_sample):
    with pytest.raises(OptionError, match="--greedy-first"):
        EvalConfig(data=str(prepared_sample), alfred=str(SAMPLE), layouts=str(LAYOUTS), planner="expert",
                   splits=("valid_seen",), greedy_first=True)
