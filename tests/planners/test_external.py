"""Planners from outside: a class in a package roblm has never seen (`module:Class`), one an installed package
registers as an entry point, and every way such a planner can go wrong, each sample still one row."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from roblm.eval.config import EvalConfig, OptionError
from roblm.eval.execute import run_local
from roblm.eval.run import plan_shards
from tests.conftest import LAYOUTS, SAMPLE

ROOT = Path(__file__).resolve().parents[2]
KEY = ["split", "trial_id", "annotation", "sample"]
PACKAGE = '''
"""A user's planners, written as docs/planners.md shows."""
import time

from roblm.planners.base import Planned, Planner


class Echo(Planner):
    """Answers each sample's ground-truth plan as numbered prose steps (mapped onto the grammar by roblm)."""

    def plan(self, rows):
        return [prose(r["plan"], self.cfg.planner_args.get("style", "prose")) for r in rows]


def prose(plan, style):
    if style == "plan":
        return plan
    words = {"GotoLocation": "go to the {}", "PickupObject": "pick up the {}", "PutObject": "put the {} in the {}",
             "CoolObject": "cool the {}", "HeatObject": "heat the {}", "CleanObject": "clean the {}",
             "SliceObject": "slice the {}", "ToggleObject": "turn on the {}"}
    steps = []
    for i, step in enumerate(plan.split()):
        action, args = step.split(".", 1)[1].rstrip(")").split("(")
        steps.append(f"{i + 1}. " + words[action].format(*args.split(",")).capitalize())
    return "\\n".join(steps)


class TooFew(Planner):
    def plan(self, rows):
        if rows[0]["split"] == "valid_unseen":
            return [r["plan"] for r in rows[:-1]]
        return [r["plan"] for r in rows]


class Raises(Planner):
    def plan(self, rows):
        if rows[0]["split"] == "valid_unseen":
            raise RuntimeError("my planner broke")
        return [Planned([r["plan"]], 0.5) for r in rows]


class RaisesOnOne(Planner):
    """Raises for one sample (planner_args' trial and annotation), wherever in a batch it is."""

    def plan(self, rows):
        a = self.cfg.planner_args
        if any(r["trial_id"] == a["trial"] and r["annotation"] == a["annotation"] for r in rows):
            raise ValueError("I cannot plan this one")
        return [r["plan"] for r in rows]


class Hangs(Planner):
    def plan(self, rows):
        if rows[0]["split"] == "valid_seen":
            time.sleep(30)
        return [r["plan"] for r in rows]


class Weird(Planner):
    def plan(self, rows):
        return [42 if i == 0 else r["plan"] for i, r in enumerate(rows)]


class NotAPlanner:
    pass
'''


@pytest.fixture(scope="module")
def user_package(tmp_path_factory):
    """`myplanners` on a folder of its own, with an installed package's metadata registering `echo`."""
    root = tmp_path_factory.mktemp("site")
    (root / "myplanners").mkdir()
    (root / "myplanners" / "__init__.py").write_text("")
    (root / "myplanners" / "planners.py").write_text(PACKAGE)
    dist = root / "myplanners-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: myplanners\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text("[roblm.planners]\necho = myplanners.planners:Echo\n")
    return root


def _job(root, *args, timeout=300):
    env = {"PATH": str(Path(sys.executable).parent) + ":/usr/bin:/bin", "PYTHONPATH": str(root),
           "HOME": str(root)}
    return subprocess.run([sys.executable, str(ROOT / "jobs" / "eval.py"), *args], capture_output=True, text=True,
                          timeout=timeout, env=env, cwd=ROOT)


def _data(prepared):
    return ["--data", str(prepared), "--alfred", str(SAMPLE), "--layouts", str(LAYOUTS)]


def cfg_for(prepared, planner, **kw) -> EvalConfig:
    return EvalConfig(data=str(prepared), alfred=str(SAMPLE), layouts=str(LAYOUTS), planner=planner, shard_size=8, **kw)


@pytest.fixture
def on_path(user_package, monkeypatch):
    monkeypatch.syspath_prepend(str(user_package))
    return user_package


def test_a_class_from_an_unseen_package_runs_through_jobs_eval(user_package, prepared_sample, tmp_path):
    r = _job(user_package, "--local", "--planner", "myplanners.planners:Echo", *_data(prepared_sample),
             "--out", str(tmp_path), "--run-id", "echo")
    assert r.returncode == 0, r.stderr[-3000:]
    df = pd.read_parquet(tmp_path / "echo" / "samples")
    assert len(df) == 84 and df.groupby(KEY).size().max() == 1 and df.error.isna().all()
    assert (df.answer_form == "list").all()                 # numbered prose steps read into the grammar
    assert df.full_acc.mean() == 1.0 and df.success.mean() > 0.95
    assert set(df.planner) == {"myplanners.planners:Echo"}


def test_an_entry_point_is_listed_and_runs(user_package, prepared_sample, tmp_path):
    h = _job(user_package, "--help")
    assert h.returncode == 0 and "echo" in " ".join(h.stdout.split())
    r = _job(user_package, "--local", "--planner", "echo", "--planner-args", '{"style": "plan"}',
             *_data(prepared_sample), "--out", str(tmp_path), "--run-id", "ep", "--max-samples", "8")
    assert r.returncode == 0, r.stderr[-3000:]
    df = pd.read_parquet(tmp_path / "ep" / "samples")
    assert len(df) == 16 and (df.answer_form == "plan").all() and df.full_acc.all()


@pytest.mark.parametrize("planner, says", [
    ("nosuch.module:Planner", "cannot import nosuch.module"),
    ("myplanners.planners:Missing", "has no Missing"),
    ("myplanners.planners:NotAPlanner", "not a roblm.planners.base.Planner subclass"),
    ("myplanners planners", "unknown planner"),
])
def test_a_planner_that_cannot_be_had_stops_the_run_before_any_work(user_package, prepared_sample, tmp_path,
                                                                    planner, says):
    r = _job(user_package, "--local", "--planner", planner, *_data(prepared_sample), "--out", str(tmp_path),
             timeout=120)
    assert r.returncode == 2 and says in r.stderr, r.stderr[-2000:]
    assert not any(tmp_path.iterdir())


def test_too_few_answers_still_give_one_row_per_sample(on_path, prepared_sample, tmp_path):
    df = pd.read_parquet(run_local(cfg_for(prepared_sample, "myplanners.planners:TooFew"), tmp_path, "few").out / "samples")
    assert len(df) == 84 and df.groupby(KEY).size().max() == 1
    unseen = df[df.split == "valid_unseen"]
    assert unseen.error.notna().all() and df[df.split == "valid_seen"].error.isna().all()
    assert (unseen.error_kind == "PlannerAnswer").all()
    # each of the batch's samples asked alone: answered none
    assert unseen.error.str.contains(r"planner myplanners.planners:TooFew: plan\(\) answered 0 times for 1 sample").all()


def test_a_planner_that_raises_for_one_sample_costs_that_samples_row_alone(on_path, prepared_sample, tmp_path):
    one = pd.read_parquet(prepared_sample / "valid_unseen.parquet").iloc[3]
    cfg = cfg_for(prepared_sample, "myplanners.planners:RaisesOnOne",
                  planner_args={"trial": one.trial_id, "annotation": int(one.annotation)})
    df = pd.read_parquet(run_local(cfg, tmp_path, "one").out / "samples")
    assert len(df) == 84 and df.groupby(KEY).size().max() == 1
    bad = df[df.error.notna()]
    assert len(bad) == 1 and bad.iloc[0].trial_id == one.trial_id and bad.iloc[0].annotation == one.annotation
    assert bad.iloc[0].error_kind == "ValueError" and "I cannot plan this one" in bad.iloc[0].traceback
    assert df[df.error.isna()].full_acc.eq(1.0).all()


def test_a_planner_that_raises_hangs_or_answers_nonsense_gives_error_rows_naming_it(on_path, prepared_sample,
                                                                                    tmp_path):
    raises = pd.read_parquet(run_local(cfg_for(prepared_sample, "myplanners.planners:Raises"), tmp_path, "r").out / "samples")
    assert len(raises) == 84
    bad = raises[raises.error.notna()]
    assert set(bad.split) == {"valid_unseen"} and len(bad) == 42
    assert (bad.error_kind == "RuntimeError").all() and bad.error.str.contains("raised RuntimeError: my planner broke").all()
    assert bad.traceback.str.contains("my planner broke").all() and not bad.success.any()
    assert (raises[raises.error.isna()].gen_seconds == 0.5).all()     # a planner's own time is kept

    hangs = pd.read_parquet(run_local(cfg_for(prepared_sample, "myplanners.planners:Hangs", planner_timeout=1.0),
                                      tmp_path, "h").out / "samples")
    assert len(hangs) == 84
    seen, unseen = hangs[hangs.split == "valid_seen"], hangs[hangs.split == "valid_unseen"]
    assert (seen.error_kind == "PlannerTimeout").all() and seen.error.str.contains("--planner-timeout 1 s").all()
    assert unseen.error.isna().all()

    cfg = cfg_for(prepared_sample, "myplanners.planners:Weird")
    weird = pd.read_parquet(run_local(cfg, tmp_path, "w").out / "samples")
    assert len(weird) == 84
    assert (weird.error_kind == "PlannerAnswer").sum() == len(plan_shards(cfg))   # the first sample of each shard
    assert weird[weird.error.notna()].error.str.contains("answered int 42").all()


def test_the_planners_source_and_settings_are_in_the_hash(on_path, prepared_sample):
    a = cfg_for(prepared_sample, "myplanners.planners:Echo").hash()
    assert a == cfg_for(prepared_sample, "myplanners.planners:Echo").hash()
    assert a != cfg_for(prepared_sample, "myplanners.planners:Echo", planner_args={"style": "plan"}).hash()
    src = on_path / "myplanners" / "planners.py"
    old = src.read_text()
    try:
        src.write_text(old + "\n# changed\n")
        assert a != cfg_for(prepared_sample, "myplanners.planners:Echo").hash()
    finally:
        src.write_text(old)
    assert cfg_for(prepared_sample, "myplanners.planners:Echo").planner_timeout == 600.0
    assert cfg_for(prepared_sample, "expert").planner_timeout == 0.0
    with pytest.raises(OptionError, match="--planner-timeout"):
        cfg_for(prepared_sample, "myplanners.planners:Echo", planner_timeout=-5.0)


def test_a_planner_actor_reads_the_domain_words_at_start_up_not_in_its_first_batch():
    from roblm.planners.guard import GuardedPlanner
    read = []

    class Echo:
        def plan(self, rows):
            return [r["plan"] for r in rows]

    g = GuardedPlanner(Echo(), "echo", None, lambda: read.append(1) or frozenset({"apple"}))
    g.prepare()
    g.prepare()
    assert read == [1]
    out = g.plan([{"plan": "0.GotoLocation(apple)", "context_scene_knowledge_words": "[objects = apple]"}])
    assert read == [1] and out[0].texts
