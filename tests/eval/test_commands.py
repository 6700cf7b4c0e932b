"""`roblm evaluate`, `simulate` and `baseline`: presets of the one core, each writing a run folder `roblm report`
reads; their rows equal the distributed job's."""
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from roblm.cli import main
from roblm.eval.config import EvalConfig
from roblm.eval.execute import run_local
from roblm.eval.run import plan_shards
from roblm.eval.summary import read_samples
from tests.conftest import LAYOUTS, SAMPLE

KEY = ["split", "trial_id", "annotation", "sample"]
SAME = ["generated", "parsed", "action_acc", "argument_acc", "full_acc", "success", "goal_fraction", "subtask",
        "sim_steps", "failure_reason"]
ROOT = Path(__file__).resolve().parents[2]
RUN_FILES = {"config.yaml", "samples", "metrics.parquet", "summary.json", "runs.jsonl"}


@pytest.fixture(scope="module")
def evaluate_run(prepared_sample, tiny_checkpoint, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("evaluate")
    out, summary = tmp / "ev", tmp / "ev.json"
    assert main(["evaluate", "--checkpoint", str(tiny_checkpoint), "--data", str(prepared_sample), "--simulate",
                 "--alfred", str(SAMPLE), "--layouts", str(LAYOUTS), "--out", str(out), "--summary-json", str(summary),
                 "--no-progress"]) == 0
    return out, json.loads(summary.read_text())


def test_evaluate_simulate_equals_the_distributed_rows(evaluate_run, prepared_sample, tiny_checkpoint, tmp_path):
    out, s = evaluate_run
    assert RUN_FILES <= {p.name for p in out.iterdir()}
    rows = read_samples(out)
    assert len(rows) == 84 and rows.error.isna().all() and rows.groupby(KEY).size().max() == 1
    assert s["rows"] == 84 and set(s["by_split"]) == {"valid_seen", "valid_unseen"}
    assert s["by_split"]["valid_seen"]["success"] == round(float(rows[rows.split == "valid_seen"].success.mean()), 4)
    local = run_local(EvalConfig(data=str(prepared_sample), alfred=str(SAMPLE), layouts=str(LAYOUTS),
                                 checkpoint=str(tiny_checkpoint)), tmp_path, "local")
    a = rows.sort_values(KEY).reset_index(drop=True)[KEY + SAME].astype(str)
    b = read_samples(local.out).sort_values(KEY).reset_index(drop=True)[KEY + SAME].astype(str)
    pd.testing.assert_frame_equal(a, b)


def test_simulate_writes_a_run_with_a_row_per_trajectory(tmp_path):
    out = tmp_path / "sim"
    assert main(["simulate", "--alfred", str(SAMPLE), "--layouts", str(LAYOUTS), "--splits", "valid_seen,valid_unseen",
                 "--use-ids", "--out", str(out), "--summary-json", str(tmp_path / "s.json"), "--no-progress"]) == 0
    s = json.loads((tmp_path / "s.json").read_text())
    assert s["rows"] == 28 and s["errors"] == 0 and all(v["success"] == 1.0 for v in s["by_split"].values())
    df = read_samples(out)
    assert len(df) == 28 and df.success.all() and (df.goal_fraction == 1.0).all() and df.use_ids.all()
    # ALFRED's judge by default; the exact rules' verdict beside it, and the summary counts where they differ
    assert (df.goal_rules == "alfred").all() and df.success_other_rules.notna().all()
    assert s["goal_rules_disagree"]["of"] == 28 and s["goal_rules_disagree"]["rows"] == int(
        (df.success != df.success_other_rules).sum())
    assert df.sim_steps.iloc[0][0]["action"] == "GotoLocation" and (df.steps_ok == df.n_steps_true).all()
    assert df.groupby(["split", "trial_id"]).size().max() == 1
    prov = [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]
    assert len(prov) == 1 and prov[0]["cores"] and prov[0]["start"] <= prov[0]["end"] and "gpu" in prov[0]
    assert {"torch", "transformers", "ray", "pyarrow", "up-fast-downward"} <= set(prov[0]["packages"])
    assert prov[0]["git_dirty"] in (True, False, None) and prov[0]["shards_run"] == 2
    # a second run into the folder refuses to mix, --resume finishes it (nothing left to do)
    assert main(["simulate", "--alfred", str(SAMPLE), "--layouts", str(LAYOUTS), "--splits", "valid_seen,valid_unseen", "--use-ids",
                 "--out", str(out), "--no-progress"]) == 2
    assert main(["simulate", "--alfred", str(SAMPLE), "--layouts", str(LAYOUTS), "--splits", "valid_seen,valid_unseen", "--use-ids",
                 "--out", str(out), "--no-progress", "--resume"]) == 0
    assert len((out / "runs.jsonl").read_text().splitlines()) == 2   # every attempt recorded


def test_goal_rules_are_part_of_a_runs_identity():
    kw = dict(data=None, alfred=str(SAMPLE), layouts=str(LAYOUTS), planner="expert", per_trajectory=True)
    assert EvalConfig(**kw).hash() != EvalConfig(**kw, goal_rules="exact").hash()
    with pytest.raises(ValueError, match="goal-rules"):
        EvalConfig(**kw, goal_rules="loose")


def test_a_row_keeps_the_other_goal_rules_verdict(trajectories, builder):
    """A pencil held in the lamp's light: the leaderboard counts it for Pen (alfred), `exact` does not; each row
    says both."""
    from roblm.dataset.plan import Plan
    from roblm.eval.scoring import simulate_sample
    t = next(t for t in trajectories if t.task == "look_at_obj_in_light-Pen-None-DeskLamp-323")
    truth = Plan.of(t).text()
    pencil = truth.replace("(pen)", "(pencil)")
    assert pencil != truth
    scene = builder.build(t)
    a = simulate_sample(scene, t, pencil, truth, goal_rules="alfred")
    e = simulate_sample(scene, t, pencil, truth, goal_rules="exact")
    assert all(s["ok"] for s in a["sim_steps"])
    assert (a["goal_rules"], a["success"], a["success_other_rules"]) == ("alfred", True, False)
    assert (e["goal_rules"], e["success"], e["success_other_rules"]) == ("exact", False, True)
    assert (e["goal_satisfied"], e["goal_total"]) == (1, 2)   # the lamp on in view; no pen held


def test_baseline_on_the_sample(tmp_path):
    out = tmp_path / "fd"
    assert main(["baseline", "--alfred", str(SAMPLE), "--layouts", str(LAYOUTS), "--splits", "valid_seen",
                 "--workers", "2", "--out", str(out), "--summary-json", str(tmp_path / "fd.json"), "--no-progress"]) == 0
    s = json.loads((tmp_path / "fd.json").read_text())
    assert s["problems"] == 14 and s["status"] == {"solved": 14}
    assert s["solved_reach_goal"] == 1.0 and s["validator_simulator_agreement"] == 1.0
    # unified-planning grounds pick-two goals object by object: one may outlast its 30 s, a verdict-less row
    assert s["validator_checked"] + len(s["validator_no_verdict"]) == 14 and s["validator_checked"] >= 10
    assert all("validator_timeout" in v["validator_message"] for v in s["validator_no_verdict"])
    df = read_samples(out)
    assert len(df) == 14 and df.success.all() and df.validator_valid.dropna().all()
    assert set(df.fd_status) == {"solved"} and (df.gen_seconds > 0).all() and df.fd_plan.map(len).gt(0).all()


def test_validation_subset_is_per_task_type(trajectories):
    cfg = EvalConfig(data=None, alfred=str(SAMPLE), layouts=str(LAYOUTS), planner="fd", per_trajectory=True,
                     splits=("train", "valid_seen", "valid_unseen"), fd_validate=True, validate_per_type=1)
    rows = [r for _, shard in plan_shards(cfg) for r in shard]
    picked = [r["task_type"] for r in rows if r["validate"]]
    assert sorted(picked) == sorted({t.task_type for t in trajectories})


def test_report_renders_the_runs_of_every_command(evaluate_run, prepared_sample, tmp_path):
    sim, fd = tmp_path / "sim", tmp_path / "fd"
    assert main(["simulate", "--alfred", str(SAMPLE), "--layouts", str(LAYOUTS), "--splits", "valid_seen", "--out", str(sim), "--no-progress"]) == 0
    assert main(["baseline", "--alfred", str(SAMPLE), "--layouts", str(LAYOUTS), "--splits", "valid_seen", "--no-validate", "--out", str(fd),
                 "--no-progress"]) == 0
    r = subprocess.run([sys.executable, str(ROOT / "jobs" / "eval.py"), "--local", "--planner", "expert", "--data",
                        str(prepared_sample), "--alfred", str(SAMPLE), "--layouts", str(LAYOUTS), "--splits",
                        "valid_seen", "--out", str(tmp_path), "--run-id", "job"], capture_output=True, text=True,
                       cwd=ROOT, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    assert main(["report", str(evaluate_run[0]), str(sim), str(fd), str(tmp_path / "job"), "--out", str(tmp_path / "r")]) == 0
    text = (tmp_path / "r" / "report.md").read_text()
    assert (tmp_path / "r" / "accuracy.png").stat().st_size > 0
    for label in ("roblm/none act", "expert act", "fd act", "expert [job] act"):
        assert label in text, label


@pytest.mark.parametrize("args, says", [
    (["simulate", "--reach", "near"], "invalid choice: 'near'"),
    (["baseline", "--time-limit", "0"], "time-limit 0"),
    (["simulate", "--data", "/nonexistent"], "--data: /nonexistent not found"),
    (["simulate", "--workers", "0"], "--workers 0"),
    (["simulate", "--goal-rules", "loose"], "invalid choice: 'loose'"),
])
def test_bad_options_exit_2_before_work(args, says, tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        raise SystemExit(main([*args, "--alfred", str(SAMPLE), "--layouts", str(LAYOUTS), "--out", str(tmp_path / "x"),
                               "--no-progress"]))
    assert e.value.code == 2 and says in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_evaluate_refuses_a_context_the_checkpoint_was_not_trained_with(prepared_sample, tiny_checkpoint, tmp_path,
                                                                         capsys):
    assert main(["evaluate", "--checkpoint", str(tiny_checkpoint), "--data", str(prepared_sample),
                 "--context", "scene_graph", "--out", str(tmp_path / "x")]) == 2
    assert "trained with context none" in capsys.readouterr().err


def test_evaluate_without_simulation_scores_only(prepared_sample, tiny_checkpoint, tmp_path):
    out = tmp_path / "scored"
    assert main(["evaluate", "--checkpoint", str(tiny_checkpoint), "--data", str(prepared_sample), "--max-samples", "3",
                 "--no-simulate", "--out", str(out), "--summary-json", str(tmp_path / "s.json"), "--no-progress"]) == 0
    df = read_samples(out)
    assert len(df) == 6 and not df.simulated.any() and df.success.isna().all() and df.error.isna().all()
    s = json.loads((tmp_path / "s.json").read_text())
    assert s["by_split"]["valid_seen"]["success"] is None and s["by_split"]["valid_seen"]["parsed"] is not None


@pytest.mark.parametrize("run_id", ["../../escaped", "/abs/path", "a/b", "..", "x/../../y"])
def test_a_run_id_cannot_leave_out(run_id, prepared_sample, tmp_path):
    """--run-id names one folder inside --out: a path that climbs out, an absolute one or a nested one exits 2
    naming it, and nothing is written anywhere."""
    out = tmp_path / "deep" / "out"
    r = subprocess.run([sys.executable, str(ROOT / "jobs" / "eval.py"), "--local", "--planner", "expert", "--data",
                        str(prepared_sample), "--alfred", str(SAMPLE), "--layouts", str(LAYOUTS), "--splits",
                        "valid_seen", "--out", str(out), "--run-id", run_id, "--no-progress"], capture_output=True,
                       text=True, cwd=ROOT, timeout=300)
    assert r.returncode == 2 and "--run-id" in r.stderr and "Traceback" not in r.stderr, r.stderr[-2000:]
    assert list(tmp_path.iterdir()) == [] and not Path("/abs/path").exists()


@pytest.mark.parametrize("args, says", [
    (["--top-p", "2"], "--top-p 2"), (["--top-p", "0"], "--top-p 0"), (["--top-k", "-5"], "--top-k -5"),
    (["--planner-timeout", "-5"], "--planner-timeout -5"), (["--max-samples", "-3"], "--max-samples -3"),
    (["--max-plan-steps", "0"], "--max-plan-steps 0"), (["--splits", "valid_seen,nosuchsplit"], "nosuchsplit"),
    (["--planner", "llm", "--llm-model", "m", "--endpoint", "http://127.0.0.1:9/v1", "--max-answer-bytes", "0"],
     "--max-answer-bytes 0"),
])
def test_bad_values_exit_2_and_leave_no_run_folder(args, says, prepared_sample, tmp_path):
    r = subprocess.run([sys.executable, str(ROOT / "jobs" / "eval.py"), "--local", "--planner", "expert", "--data",
                        str(prepared_sample), "--alfred", str(SAMPLE), "--layouts", str(LAYOUTS), "--splits",
                        "valid_seen", "--out", str(tmp_path / "out"), "--no-progress", *args], capture_output=True,
                       text=True, cwd=ROOT, timeout=300)
    assert r.returncode == 2 and says in r.stderr and "Traceback" not in r.stderr, r.stderr[-2000:]
    assert not (tmp_path / "out").exists()


def test_a_split_with_no_samples_stops_the_run_before_its_folder_and_a_fixed_start_takes_the_same_id(
        prepared_sample, tmp_path):
    """A prepared split without rows is said before any folder is written, so once the input is fixed the same
    --run-id starts (a failed start used to leave a config.yaml that refused it as another configuration)."""
    import pyarrow.parquet as pq
    data = tmp_path / "data"
    shutil.copytree(prepared_sample, data)
    full = pq.read_table(data / "valid_seen.parquet")
    pq.write_table(full.slice(0, 0), data / "valid_seen.parquet")
    args = [sys.executable, str(ROOT / "jobs" / "eval.py"), "--local", "--planner", "expert", "--data", str(data),
            "--alfred", str(SAMPLE), "--layouts", str(LAYOUTS), "--splits", "valid_seen", "--out",
            str(tmp_path / "out"), "--run-id", "r", "--no-progress"]
    r = subprocess.run(args, capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert r.returncode == 2 and "--splits valid_seen: no samples of valid_seen in" in r.stderr, r.stderr[-2000:]
    assert not (tmp_path / "out").exists()
    pq.write_table(full, data / "valid_seen.parquet")
    r = subprocess.run(args, capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert len(pd.read_parquet(tmp_path / "out" / "r" / "samples")) == full.num_rows


def test_report_says_a_run_is_unfinished(prepared_sample, tmp_path):
    cfg = EvalConfig(data=str(prepared_sample), alfred=str(SAMPLE), layouts=str(LAYOUTS), planner="expert",
                     splits=("valid_seen",), max_samples=12, shard_size=4)
    run = Path(run_local(cfg, tmp_path, "r").out)
    rep = lambda: subprocess.run([sys.executable, "-m", "roblm.cli", "report", str(run), "--out", str(tmp_path / "rep")],
                                 capture_output=True, text=True, cwd=ROOT, timeout=300)
    r = rep()
    assert r.returncode == 0 and "unfinished" not in r.stderr + (tmp_path / "rep" / "report.md").read_text()
    (run / "samples" / "valid_seen-0001.parquet").unlink()   # as a run stopped before that shard was written
    r = rep()
    assert r.returncode == 0 and "is unfinished: 2 of 3 shards written (missing valid_seen-0001)" in r.stderr
    assert "**Unfinished**" in (tmp_path / "rep" / "report.md").read_text()
