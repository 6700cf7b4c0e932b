"""The evaluation core's contracts: one row schema, errors as failures, options checked before work, provenance."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pyarrow.dataset as ds
import pytest

from roblm.eval.config import EvalConfig, OptionError
from roblm.eval.rows import SAMPLE_SCHEMA, base_row
from roblm.eval.run import prepare_run, write_shard
from roblm.eval.summary import aggregate, read_samples
from roblm.eval.workers import SimulationWorker
from roblm.planners.base import Planned, Planner
from tests.conftest import LAYOUTS, SAMPLE

ROOT = Path(__file__).resolve().parents[2]


def _rows(cfg, prepared):
    """Rows of every kind: a scored and simulated sample, an error row first."""
    sim = SimulationWorker(cfg)
    r = pd.read_parquet(prepared / "valid_seen.parquet").head(2).to_dict("records")
    good = sim.score(r[:1], [Planned([r[0]["plan"]])])
    unparseable = sim.score(r[1:2], [Planned(["0.Pickup(((("])])
    missing = sim.score([{**r[1], "trial_id": "trial_absent"}], [Planned([r[1]["plan"]])])
    error = [base_row(r[1], 0, cfg) | {"error": "TimeoutError: planner", "error_kind": "TimeoutError"}]
    return error + good + unparseable + missing


def _mixed_run(prepared, tmp_path, name: str, first_shard: int) -> Path:
    """A run folder of every row kind in two shards, the first beginning with the error row."""
    cfg = EvalConfig(data=str(prepared), alfred=str(SAMPLE), layouts=str(LAYOUTS), planner="expert",
                     splits=("valid_seen",))
    info = prepare_run(cfg, tmp_path, name, False)
    rows = _rows(cfg, prepared)
    write_shard(info.out / "samples" / "valid_seen-0000.parquet", rows[:first_shard], info, cfg)
    write_shard(info.out / "samples" / "valid_seen-0001.parquet", rows[first_shard:], info, cfg)
    return info.out / "samples"


def test_every_row_kind_writes_the_full_schema_and_reads_as_one_table(prepared_sample, tmp_path):
    samples = _mixed_run(prepared_sample, tmp_path, "mixed", 2)
    df = pd.read_parquet(samples)
    assert list(df.columns) == SAMPLE_SCHEMA.names and len(df) == 4
    table = ds.dataset(samples, format="parquet").to_table()
    assert table.schema.equals(SAMPLE_SCHEMA) and table.num_rows == 4
    good = df[df["error"].isna() & df["parsed"].astype(bool)].iloc[0]
    assert good["success"] and len(good["sim_steps"]) > 0
    assert df["error"].notna().sum() == 2 and df.loc[df["error"].notna(), "error_kind"].notna().all()
    assert df["traceback"].notna().sum() == 1   # the missing trajectory's, not lost beside other rows


def test_error_rows_count_as_failures(prepared_sample, tmp_path):
    cfg = EvalConfig(data=str(prepared_sample), alfred=str(SAMPLE), layouts=str(LAYOUTS), planner="expert",
                     splits=("valid_seen",))
    info = prepare_run(cfg, tmp_path, "errors", False)
    rows = _rows(cfg, prepared_sample)
    write_shard(info.out / "samples" / "valid_seen-0000.parquet", rows, info, cfg)
    m = aggregate(read_samples(info.out))
    assert int(m["n"].sum()) == 4 and int(m["errors"].sum()) == 2
    # 1 of 4 succeeds: the two error rows are failures, not left out of the mean
    assert (m["success"] * m["n"]).sum() == pytest.approx(1.0)


def test_a_rows_column_the_schema_lacks_is_refused(prepared_sample, tmp_path):
    cfg = EvalConfig(data=str(prepared_sample), alfred=str(SAMPLE), layouts=str(LAYOUTS), planner="expert")
    info = prepare_run(cfg, tmp_path, "bad", False)
    with pytest.raises(ValueError, match="schema lacks"):
        write_shard(info.out / "samples" / "x.parquet", [{"split": "valid_seen", "surprise": 1}], info, cfg)


def _job(*args):
    return subprocess.run([sys.executable, str(ROOT / "jobs" / "eval.py"), *args], capture_output=True, text=True,
                          timeout=120, env={"PATH": "/usr/bin:/bin", "RAY_ADDRESS": "127.0.0.1:1"})


@pytest.mark.parametrize("args, says", [
    (["--planner", "FD"], "unknown planner 'FD'"),
    (["--planner", "roblm", "--decoding", "gredy"], "invalid choice: 'gredy'"),
    (["--planner", "expert", "--reach", "near"], "invalid choice: 'near'"),
    (["--planner", "roblm"], "needs --checkpoint"),
    (["--planner", "expert", "--data", "/nonexistent"], "--data: /nonexistent not found"),
    (["--planner", "expert", "--shard-size", "0"], "--shard-size 0"),
    (["--planner", "fd", "--replan", "2"], "--replan: needs a planner that can continue a plan"),
    (["--planner", "expert", "--greedy-first"], "--greedy-first: a choice among a model's candidates"),
    (["--planner", "expert", "--max-in-flight", "-1"], "--max-in-flight -1"),
    (["--planner", "expert", "--generation-threads", "0"], "--generation-threads 0"),
])
def test_bad_options_exit_2_before_ray_starts(prepared_sample, args, says):
    base = ["--data", str(prepared_sample), "--alfred", str(SAMPLE), "--layouts", str(LAYOUTS)]
    r = _job(*base, *args)
    # RAY_ADDRESS points nowhere: had the job reached ray.init it would fail differently, after a time-out
    assert r.returncode == 2 and says in r.stderr, r.stderr[-2000:]


def test_relative_out_is_refused_under_ray_job_submit(prepared_sample):
    """Under `ray job submit --working-dir`, a relative --out would land in the job's temporary copy (lost with it)."""
    base = ["--data", str(prepared_sample), "--alfred", str(SAMPLE), "--layouts", str(LAYOUTS), "--planner", "expert"]
    job_env = {"RAY_JOB_CONFIG_JSON_ENV_VAR": json.dumps({"runtime_env": {"working_dir": "gcs://_ray_pkg_x.zip"}})}
    r = subprocess.run([sys.executable, str(ROOT / "jobs" / "eval.py"), *base, "--out", "results"], capture_output=True,
                       text=True, timeout=120, env={"PATH": "/usr/bin:/bin", "RAY_ADDRESS": "127.0.0.1:1", **job_env})
    assert r.returncode == 2 and "--out results: a relative path under `ray job submit`" in r.stderr, r.stderr[-2000:]


def test_context_comes_from_the_checkpoint_and_a_mismatch_is_refused(prepared_sample, tiny_checkpoint):
    base = ["--data", str(prepared_sample), "--alfred", str(SAMPLE), "--layouts", str(LAYOUTS), "--planner", "roblm",
            "--checkpoint", str(tiny_checkpoint)]
    r = _job(*base, "--context", "scene_graph")
    assert r.returncode == 2 and "trained with context none" in r.stderr, r.stderr[-2000:]


def test_config_hash_follows_the_checkpoints_content_not_its_path(prepared_sample, tiny_checkpoint, tmp_path):
    import shutil
    copy = tmp_path / "ckpt"
    shutil.copytree(tiny_checkpoint, copy)
    cfg = lambda ck: EvalConfig(data=str(prepared_sample), alfred=str(SAMPLE), layouts=str(LAYOUTS), checkpoint=str(ck))
    assert cfg(tiny_checkpoint).hash() == cfg(copy).hash()          # same weights elsewhere: same run
    prepare_run(cfg(copy), tmp_path / "runs", "r", False)
    w = copy / "model.safetensors"
    w.write_bytes(w.read_bytes()[:-8] + b"retrain!")               # retrained into the same folder
    assert cfg(copy).hash() != cfg(tiny_checkpoint).hash()
    with pytest.raises(ValueError, match="another configuration"):
        prepare_run(cfg(copy), tmp_path / "runs", "r", True)         # --resume refuses to mix two models' rows


def test_an_ensemble_is_checked_before_work_and_its_members_content_is_in_the_hash(prepared_sample, tiny_checkpoint,
                                                                                    tmp_path):
    import shutil
    copy = tmp_path / "ckpt"
    shutil.copytree(tiny_checkpoint, copy)
    cfg = lambda *ens, **kw: EvalConfig(data=str(prepared_sample), alfred=str(SAMPLE), layouts=str(LAYOUTS),
                                        checkpoint=str(tiny_checkpoint), ensemble=tuple(map(str, ens)), **kw)
    assert cfg().hash() != cfg(copy).hash() == cfg(tiny_checkpoint).hash()   # members by content, not by path
    with pytest.raises(OptionError, match="roblm's loop only"):
        cfg(copy, decoding="beam", num_samples=2)
    with pytest.raises(OptionError, match="not found"):
        cfg(tmp_path / "nowhere")
    (copy / "tokenizer.json").write_text((copy / "tokenizer.json").read_text().replace('"<BOS>"', '"<BEGIN>"', 1))
    with pytest.raises(OptionError, match="another tokenizer"):
        cfg(copy)
    r = _job("--data", str(prepared_sample), "--alfred", str(SAMPLE), "--layouts", str(LAYOUTS), "--planner", "fd",
             "--ensemble", str(tiny_checkpoint))
    assert r.returncode == 2 and "--ensemble: checkpoints for --planner roblm" in r.stderr, r.stderr[-2000:]


def test_planner_timeouts_and_unreadable_trajectories_are_rows_of_the_full_schema(prepared_sample, tmp_path):
    """A planner without a plan (Fast Downward out of time) is a scored failure, not simulated; a trajectory that
    could not be read is an error row: both keep every column, and count as failures."""
    from roblm.eval.run import process_shard
    from roblm.eval.workers import PlannerWorker
    cfg = EvalConfig(data=str(prepared_sample), alfred=str(SAMPLE), layouts=str(LAYOUTS), planner="fd",
                     splits=("valid_seen",), fd_time_limit=0.01)
    sim = SimulationWorker(cfg)
    rows = pd.read_parquet(prepared_sample / "valid_seen.parquet").head(2).to_dict("records")
    broken = {"split": "valid_seen", "trial_id": "trial_broken", "annotation": 0, "task_type": None, "goal": "",
              "plan": "", "data_error": "valid_seen/x/trial_broken/traj_data.json: field 'plan': missing"}
    out = process_shard(rows + [broken], cfg, PlannerWorker(cfg, world=sim.world), sim)
    info = prepare_run(cfg, tmp_path, "kinds", False)
    write_shard(info.out / "samples" / "valid_seen-0000.parquet", out, info, cfg)
    df = read_samples(info.out)
    assert list(df.columns) == SAMPLE_SCHEMA.names and len(df) == 3
    timeout = df[df.trial_id != "trial_broken"]
    assert set(timeout.fd_status) == {"timeout"} and timeout.error.isna().all() and not timeout.simulated.any()
    assert (timeout.failure_reason == "timeout").all() and not timeout.success.any()
    bad = df[df.trial_id == "trial_broken"].iloc[0]
    assert bad.error_kind == "DataError" and "field 'plan'" in bad.error
    m = aggregate(df)
    assert m.n.sum() == 3 and m.errors.sum() == 1 and (m.success == 0).all()


def test_a_run_reads_as_one_table_in_pandas_pyarrow_polars_and_duckdb(prepared_sample, tmp_path):
    samples = _mixed_run(prepared_sample, tmp_path, "read", 1)   # a shard of an error row alone
    assert len(pd.read_parquet(samples)) == 4
    assert ds.dataset(samples, format="parquet").to_table().num_rows == 4
    import duckdb
    import polars
    assert polars.read_parquet(f"{samples}/*.parquet").height == 4
    assert duckdb.sql(f"select count(*) from '{samples}/*.parquet'").fetchall() == [(4,)]


def test_read_samples_is_pandas_read_of_the_folder_shard_by_shard(prepared_sample, tmp_path):
    from roblm.errors import CorruptFile
    samples = _mixed_run(prepared_sample, tmp_path, "shards", 1)
    whole = pd.read_parquet(samples)
    pd.testing.assert_frame_equal(read_samples(samples.parent), whole)
    cols = ["trial_id", "success", "error", "step_acc"]
    pd.testing.assert_frame_equal(read_samples(samples.parent, cols), whole[cols])
    (samples / "valid_seen-0001.parquet").write_bytes(b"PAR1 not parquet")
    with pytest.raises(CorruptFile, match="valid_seen-0001.parquet"):
        read_samples(samples.parent, cols)


def test_a_simulator_builds_the_navigation_of_its_samples_floor_plans_at_start_up(prepared_sample):
    from roblm.sim.navigation import navigator
    rows = pd.read_parquet(prepared_sample / "valid_seen.parquet", columns=["floor_plan"])
    for n in (None, 1):
        cfg = EvalConfig(data=str(prepared_sample), alfred=str(SAMPLE), layouts=str(LAYOUTS), planner="expert",
                         splits=("valid_seen",), max_samples=n)
        navigator.cache_clear()
        sim = SimulationWorker(cfg)
        assert navigator.cache_info().currsize == rows.floor_plan.head(n).nunique() == sim.floor_plans_ready()
        # the trajectories are still parsed only when a sample needs one
        r = pd.read_parquet(prepared_sample / "valid_seen.parquet").head(1).to_dict("records")
        assert sim.score(r, [Planned([r[0]["plan"]])])[0]["success"]
        assert navigator.cache_info().misses == rows.floor_plan.head(n).nunique()


def test_micro_and_macro_means_with_bootstrap_intervals():
    from roblm.eval.summary import intervals
    # 90 samples of one type all right, 10 of another all wrong: micro 0.9, macro 0.5
    g = pd.DataFrame({"task_type": ["a"] * 90 + ["b"] * 10, "full_acc": [1.0] * 90 + [0.0] * 10,
                      "action_acc": [1.0] * 45 + [0.0] * 45 + [1.0] * 10, "argument_acc": [1.0] * 100,
                      "success": [float("nan")] * 100})
    iv = intervals(g)
    assert iv["micro"]["full_acc"]["value"] == 0.9 and iv["macro"]["full_acc"]["value"] == 0.5
    assert iv["macro"]["full_acc"]["ci95"] == [0.5, 0.5]       # within-type resampling of constant types
    lo, hi = iv["micro"]["action_acc"]["ci95"]
    assert lo < iv["micro"]["action_acc"]["value"] == 0.55 < hi and 0.4 < lo and hi < 0.7
    assert "success" not in iv["micro"]                        # nothing simulated: no figure, not a zero
    assert intervals(g) == iv                                  # seeded


def test_feasible_selection_never_checks_the_goal(prepared_sample, monkeypatch):
    """The selector executes candidates step by step; the goal conditions raise if it ever evaluated them."""
    from roblm.eval.scoring import select_feasible
    from roblm.sim import grounding
    cfg = EvalConfig(data=str(prepared_sample), alfred=str(SAMPLE), layouts=str(LAYOUTS), planner="expert",
                     splits=("valid_seen",))
    sim = SimulationWorker(cfg)
    r = pd.read_parquet(prepared_sample / "valid_seen.parquet").iloc[0].to_dict()
    truth = r["plan"]
    no_goto = " ".join(s for s in truth.split() if "GotoLocation" not in s)
    bad = "0.PickupObject(((("

    def goal_check(*a, **k):
        raise AssertionError("the selector read the goal")
    monkeypatch.setattr(grounding, "goal_conditions", goal_check)
    scene, traj = sim.world.scene(r["split"], r["trial_id"]), sim.world.trajectory(r["split"], r["trial_id"])
    rank, oks, feasible = select_feasible(scene, traj, [bad, no_goto, truth, truth], backend=sim.backend)
    assert rank == 2 and feasible and oks[2] == len(truth.split()) and oks[1] < len(no_goto.split())
    n = len(truth.split())
    impossible = f"{truth} {n}.SliceObject(sofa)"   # every step of the truth, then one no robot could do
    rank, oks, feasible = select_feasible(scene, traj, [bad, impossible], backend=sim.backend)   # none feasible: most steps
    assert rank == 1 and oks == [0, n] and not feasible


def test_feasible_rows_record_candidates_rank_and_steps(prepared_sample, tmp_path):
    cfg = EvalConfig(data=str(prepared_sample), alfred=str(SAMPLE), layouts=str(LAYOUTS), planner="expert",
                     splits=("valid_seen",), decoding="sample", num_samples=3, select="feasible")
    sim = SimulationWorker(cfg)
    rows = pd.read_parquet(prepared_sample / "valid_seen.parquet").head(2).to_dict("records")
    planned = [Planned(["0.GotoLocation(sofa)", r["plan"], r["plan"]], 0.01) for r in rows]
    out = sim.score(rows, sim.select(rows, planned))
    assert len(out) == 2 and all(o["chosen_rank"] == 1 and o["candidates"] == 3 and o["success"] for o in out)
    assert all(len(o["candidate_steps_ok"]) == 3 and o["gen_seconds"] == pytest.approx(0.03) for o in out)
    with pytest.raises(ValueError, match="--select feasible"):
        EvalConfig(data=str(prepared_sample), alfred=str(SAMPLE), layouts=str(LAYOUTS), planner="expert",
                   select="feasible")


class GroundTruth(Planner):
    """A planner from outside: each sample's ground-truth plan."""

    def plan(self, rows):
        return [Planned([r["plan"]]) for r in rows]


@pytest.mark.parametrize("planner,cut", [("expert", None), ("roblm", 13), ("tests.eval.test_core:GroundTruth", 7)])
def test_streamed_shards_are_the_cut_shards(prepared_sample, tiny_checkpoint, planner, cut):
    """The shards a run reads one at a time from the data are the ones cut from every sample at once: names, rows,
    order; a built-in planner's rows carry its own context and the scene's objects, one from outside all."""
    from roblm.dataset.prepare import CONTEXT_COLUMNS
    from roblm.dataset.samples import context_column
    from roblm.eval.run import plan_shards, shard_names, stream_shards
    extra = {"checkpoint": str(tiny_checkpoint)} if planner == "roblm" else {}
    cfg = EvalConfig(data=str(prepared_sample), alfred=str(SAMPLE), layouts=str(LAYOUTS), planner=planner,
                     splits=("valid_unseen", "valid_seen"), shard_size=4, max_samples=cut, **extra)
    cut_whole, streamed = plan_shards(cfg), list(stream_shards(cfg))
    assert [n for n, _ in streamed] == shard_names(cfg) == [n for n, _ in cut_whole]
    assert streamed == cut_whole and sum(map(len, (r for _, r in streamed))) > 8
    contexts = {c for _, rows in streamed for r in rows for c in r if c.startswith("context_")}
    expected = {"expert": {"context_scene_knowledge_words"},
                "roblm": {"context_scene_knowledge_words", context_column(cfg.context, cfg.symbols)} - {None}}
    assert contexts == expected.get(planner, set(CONTEXT_COLUMNS))
