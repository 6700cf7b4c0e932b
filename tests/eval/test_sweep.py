"""`jobs/eval.py --sweep`: configurations as one Ray job (a real local Ray started by the job), each writing the run
folder it writes alone; a bad configuration stops the sweep before any work; the index feeds report and compare."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
import yaml

from roblm.eval.execute import run_local
from tests.conftest import LAYOUTS, SAMPLE
from tests.eval.test_ray_runner import cfg_for, rows_of, stable

ROOT = Path(__file__).resolve().parents[2]


def _sweep_file(path: Path, prepared, checkpoint, runs, grid=None) -> Path:
    doc = {"base": {"data": str(prepared), "alfred": str(SAMPLE), "layouts": str(LAYOUTS), "checkpoint": str(checkpoint),
                    "splits": ["valid_seen"], "max_samples": 16, "shard_size": 8, "simulator_actors": 1},
           "runs": runs}
    if grid:
        doc["grid"] = grid
    path.write_text(yaml.safe_dump(doc))
    return path


def _job(*args, timeout=900):
    return subprocess.run([sys.executable, "jobs/eval.py", *map(str, args)], capture_output=True, text=True,
                          cwd=ROOT, timeout=timeout)


@pytest.mark.ray   # the job starts a local Ray
def test_sweep_rows_equal_separate_runs(prepared_sample, tiny_checkpoint, tmp_path):
    f = _sweep_file(tmp_path / "decodings.yaml", prepared_sample, tiny_checkpoint,
                    runs=[{"decoding": "greedy"}, {"decoding": "greedy", "constrained": True},
                          {"decoding": "sample", "num_samples": 2, "seed": 3}])
    r = _job("--sweep", f, "--out", tmp_path / "out", "--ray-num-cpus", "2", "--no-progress")
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-3000:]
    index = json.loads((tmp_path / "out" / "sweep-decodings" / "sweep.json").read_text())
    assert index["configurations"] == 3 and [x["rows"] for x in index["runs"]] == [16, 16, 32]
    assert all(x["micro_exact_match"]["ci95"][0] <= x["micro_exact_match"]["value"] for x in index["runs"])
    md = (tmp_path / "out" / "sweep-decodings" / "sweep.md").read_text()
    assert "constrained=True" in md and "| success (micro) |" in md
    alone = [dict(), dict(constrained=True), dict(decoding="sample", num_samples=2, seed=3)]
    for run, kw in zip(index["runs"], alone):
        cfg = cfg_for(prepared_sample, tiny_checkpoint, splits=("valid_seen",), max_samples=16, **kw)
        assert run["config_hash"] == cfg.hash() and run["run_id"] == f"roblm-{cfg.hash()}"
        local = run_local(cfg, tmp_path / "alone", run["run_id"])
        pd.testing.assert_frame_equal(stable(rows_of(Path(run["run_dir"]))), stable(rows_of(local.out)))
        summary = json.loads((Path(run["run_dir"]) / "summary.json").read_text())
        assert summary["rows"] == run["rows"] and summary["provenance"]["timings"]["sweep"] == "decodings"
    # a sweep folder stands for its runs in report and compare
    rep = subprocess.run([sys.executable, "-m", "roblm.cli", "report", tmp_path / "out" / "sweep-decodings", "--out",
                          tmp_path / "rep"], capture_output=True, text=True, cwd=ROOT)
    assert rep.returncode == 0 and (tmp_path / "rep" / "report.md").read_text().count("roblm/") >= 3, rep.stderr
    # resumable on its own: the same configuration alone, --resume, finds every shard written
    again = _job("--data", prepared_sample, "--alfred", SAMPLE, "--layouts", LAYOUTS, "--checkpoint", tiny_checkpoint,
                 "--splits", "valid_seen", "--max-samples", "16", "--shard-size", "8", "--out", tmp_path / "out",
                 "--resume", "--local", "--no-progress")
    assert again.returncode == 0 and json.loads(again.stdout)["shards_run"] == 0, again.stderr[-2000:]


def test_a_bad_configuration_stops_the_sweep_before_any_work(prepared_sample, tiny_checkpoint, tmp_path):
    f = _sweep_file(tmp_path / "bad.yaml", prepared_sample, tiny_checkpoint,
                    runs=[{"decoding": "greedy"}], grid={"decoding": ["greedy", "nucleus"]})
    r = _job("--sweep", f, "--out", tmp_path / "out", "--local")
    assert r.returncode == 2 and "configuration 1 (decoding=nucleus)" in r.stderr, r.stderr
    assert not (tmp_path / "out").exists()
    for runs, said in (([{"planner_actors": 2}], "is the job's"), ([{"decodnig": "beam"}], "unknown option(s) decodnig"),
                       ([{"decoding": "greedy"}, {"decoding": "greedy"}], "are the same run")):
        r = _job("--sweep", _sweep_file(tmp_path / "x.yaml", prepared_sample, tiny_checkpoint, runs), "--out",
                 tmp_path / "out", "--local")
        assert r.returncode == 2 and said in r.stderr, r.stderr
    assert not (tmp_path / "out").exists()


def test_an_llm_sweep_of_two_models_gets_two_planner_groups(prepared_sample):
    """Each model its own pool of planner actors (before issue 35's fix, every LLM configuration of a sweep shared
    one: the group read `llm["backend"]` and `["model"]`, keys the config does not have)."""
    from roblm.eval.ray_runner import planner_group
    llm = lambda model, backend="hf": cfg_for(prepared_sample, planner="llm", llm={  # noqa: E731
        "llm_backend": backend, "llm_model": model, "endpoint": "http://127.0.0.1:1/v1"})
    a, b = planner_group(llm("/models/a")), planner_group(llm("/models/b"))
    assert a != b and planner_group(llm("/models/a")) == a
    assert planner_group(llm("m", "openai")) != planner_group(llm("m", "hf"))
