"""--planner file: plans made anywhere (JSONL, Parquet, CSV) scored and simulated like roblm's own, and the way
back from `roblm prompts`."""
from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from roblm.eval.config import EvalConfig, OptionError
from roblm.eval.execute import run_local
from tests.conftest import LAYOUTS, SAMPLE

ROOT = Path(__file__).resolve().parents[2]
KEY = ["split", "trial_id", "annotation", "sample"]


def samples(prepared) -> pd.DataFrame:
    return pd.concat([pd.read_parquet(prepared / f"{s}.parquet") for s in ("valid_seen", "valid_unseen")])


def plans_of(prepared) -> pd.DataFrame:
    df = samples(prepared)[["split", "trial_id", "annotation", "plan"]].reset_index(drop=True)
    return df


def write(df: pd.DataFrame, path: Path) -> Path:
    if path.suffix == ".jsonl":
        df.to_json(path, orient="records", lines=True)
    elif path.suffix == ".parquet":
        df.to_parquet(path)
    else:
        df.to_csv(path, index=False)
    return path


def cfg_for(prepared, plans, **kw) -> EvalConfig:
    return EvalConfig(data=str(prepared), alfred=str(SAMPLE), layouts=str(LAYOUTS), planner="file", plans=str(plans),
                      shard_size=16, **kw)


def rows(info) -> pd.DataFrame:
    return pd.read_parquet(Path(info.out) / "samples").sort_values(KEY).reset_index(drop=True)


def test_every_format_scores_and_simulates_every_sample(prepared_sample, tmp_path):
    plans = plans_of(prepared_sample)
    out = {}
    for suffix in (".jsonl", ".parquet", ".csv"):
        f = write(plans, tmp_path / f"plans{suffix}")
        out[suffix] = rows(run_local(cfg_for(prepared_sample, f), tmp_path, f"run{suffix}"))
    for df in out.values():
        assert len(df) == 84 and df.error.isna().all() and df.simulated.all() and df.full_acc.all()
        assert df.success.mean() > 0.95
    cols = ["generated", "success", "goal_fraction", "failure_reason"]
    pd.testing.assert_frame_equal(out[".jsonl"][KEY + cols], out[".csv"][KEY + cols])
    pd.testing.assert_frame_equal(out[".jsonl"][KEY + cols], out[".parquet"][KEY + cols])


def test_missing_plans_are_error_rows_and_stray_keys_are_reported(prepared_sample, tmp_path):
    plans = plans_of(prepared_sample)
    dropped = plans.iloc[[0, 50]]
    stray = pd.DataFrame([{"split": "valid_seen", "trial_id": "trial_nowhere", "annotation": 0, "plan": "x"}])
    f = write(pd.concat([plans.drop(index=[0, 50]), stray]), tmp_path / "plans.jsonl")
    info = run_local(cfg_for(prepared_sample, f), tmp_path, "missing")
    df = rows(info)
    assert len(df) == 84 and df.groupby(KEY).size().max() == 1
    bad = df[df.error.notna()]
    assert len(bad) == 2 and set(bad.error_kind) == {"MissingPlan"} and not bad.success.any()
    assert set(bad.trial_id) == set(dropped.trial_id) and bad.error.str.contains("no plan in").all()
    s = json.loads((Path(info.out) / "summary.json").read_text())["plans_file"]
    assert s["samples_without_plan"] == 2 and s["keys_matching_no_sample"] == 1
    assert s["unmatched_examples"] == ["valid_seen/trial_nowhere/0"]


def test_a_plan_that_is_no_text_is_that_samples_error_row_and_a_list_of_steps_is_read(prepared_sample, tmp_path):
    plans = plans_of(prepared_sample).astype({"plan": object})
    steps = plans.plan[3].split(") ")
    wrong = {0: None, 1: {"steps": ["GotoLocation(countertop)"]}, 2: [1, 2]}
    for i, v in wrong.items():
        plans.at[i, "plan"] = v
    plans.at[3, "plan"] = [s if s.endswith(")") else s + ")" for s in steps]   # the steps as a list: one a line
    for suffix in (".jsonl", ".parquet"):
        f = plans.to_json(tmp_path / f"p{suffix}", orient="records", lines=True) if suffix == ".jsonl" else None
        if suffix == ".parquet":
            f = tmp_path / "p.parquet"
            # Parquet holds one type a column: the list column holds lists of texts, null, and a list of numbers
            pd.DataFrame({**{c: plans[c] for c in ("split", "trial_id", "annotation")},
                          "plan": [None if i in (0, 1) else [str(x) for x in v] if i == 2 else
                                   (v if isinstance(v, list) else [v]) for i, v in plans.plan.items()]}).to_parquet(f)
        df = rows(run_local(cfg_for(prepared_sample, tmp_path / f"p{suffix}"), tmp_path, f"p{suffix[1:]}"))
        assert len(df) == 84
        bad = df[df.error.notna()]
        want = {0, 1, 2} if suffix == ".jsonl" else {0, 1}
        keys = plans.loc[sorted(want), ["trial_id", "annotation"]].astype(str).agg("/".join, axis=1)
        assert set(bad.trial_id + "/" + bad.annotation.astype(str)) == set(keys)
        assert set(bad.error_kind) == {"PlanField"} and bad.error.str.contains(str(tmp_path / f"p{suffix}")).all()
        assert bad.error.str.contains(r"row \d+: plan is (?:null|dict|list)", regex=True).all()
        listed = df[(df.trial_id == plans.trial_id[3]) & (df.annotation == plans.annotation[3])].iloc[0]
        assert pd.isna(listed.error) and listed.full_acc == 1.0


def _job(*args):
    return subprocess.run([sys.executable, str(ROOT / "jobs" / "eval.py"), *args], capture_output=True, text=True,
                          timeout=120, cwd=ROOT)


@pytest.mark.parametrize("change, says", [
    ("duplicate", "duplicate key split=valid_seen trial_id="),
    ("no_plan_column", "no column(s) plan"),
    ("bad_annotation", "annotation 'first' is not a whole number"),
    ("not_a_table", "cannot be read"),
])
def test_a_bad_plans_file_stops_the_run_before_any_work(prepared_sample, tmp_path, change, says):
    plans = plans_of(prepared_sample)
    if change == "duplicate":
        plans = pd.concat([plans, plans.iloc[[3]]])
    elif change == "no_plan_column":
        plans = plans.drop(columns=["plan"])
    elif change == "bad_annotation":
        plans = plans.astype({"annotation": object})
        plans.loc[5, "annotation"] = "first"
    f = write(plans, tmp_path / "plans.jsonl")
    if change == "not_a_table":
        f.write_text("{not json\n")
    r = _job("--local", "--planner", "file", "--plans", str(f), "--data", str(prepared_sample), "--alfred", str(SAMPLE),
             "--layouts", str(LAYOUTS), "--out", str(tmp_path / "runs"))
    assert r.returncode == 2 and says in r.stderr, r.stderr[-2000:]
    assert str(f) in r.stderr and not (tmp_path / "runs").exists()


def test_the_file_content_is_the_runs_identity_not_its_path(prepared_sample, tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    f = write(plans_of(prepared_sample), tmp_path / "a" / "plans.jsonl")
    g = shutil.copy(f, tmp_path / "b" / "answers-of-my-model.jsonl")
    assert cfg_for(prepared_sample, f).hash() == cfg_for(prepared_sample, g).hash()
    changed = plans_of(prepared_sample)
    changed.loc[0, "plan"] = "0.GotoLocation(sofa)"
    write(changed, Path(g))
    assert cfg_for(prepared_sample, f).hash() != cfg_for(prepared_sample, g).hash()
    with pytest.raises(OptionError, match="needs --plans"):
        EvalConfig(data=str(prepared_sample), alfred=str(SAMPLE), layouts=str(LAYOUTS), planner="file")


def test_several_plans_per_annotation_are_rows_or_candidates(prepared_sample, tmp_path):
    plans = plans_of(prepared_sample).head(6)
    wrong = plans.assign(plan="0.PickupObject(sofa)", sample=0)
    both = pd.concat([wrong, plans.assign(sample=1)])
    f = write(both, tmp_path / "plans.parquet")
    first = rows(run_local(cfg_for(prepared_sample, f, splits=("valid_seen",), max_samples=6), tmp_path, "first"))
    assert len(first) == 12 and list(first["sample"].unique()) == [0, 1]
    assert not first[first["sample"] == 0].success.any() and first[first["sample"] == 1].success.mean() > 0.8
    chosen = rows(run_local(cfg_for(prepared_sample, f, splits=("valid_seen",), max_samples=6, select="feasible"),
                            tmp_path, "feasible"))
    assert len(chosen) == 6 and (chosen.chosen_rank == 1).all() and (chosen.candidates == 2).all()
    assert list(chosen.generated) == list(plans.plan)


def test_prompts_out_answers_back_through_a_plans_file(prepared_sample, tmp_path):
    """The way a model anywhere is scored: `roblm prompts` (one line per sample), answers in any form keyed as the
    prompts are, `--planner file`."""
    out = tmp_path / "prompts.jsonl"
    r = subprocess.run([sys.executable, "-m", "roblm.cli", "prompts", "--data", str(prepared_sample),
                        "--prompt-template", "roblm", "--out", str(out)], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    lines = [json.loads(ln) for ln in out.read_text().splitlines()]
    assert len(lines) == 84 and len({ln["key"] for ln in lines}) == 84    # one line per sample of both splits
    assert all(ln["prompt"].endswith("<BOS>") for ln in lines)
    truth = {(s, t, a): p for s, t, a, p in plans_of(prepared_sample).itertuples(index=False)}
    answers = []
    for ln in lines:   # a model that answers in a numbered list of calls, CamelCase, numbered from 1
        steps = truth[(ln["split"], ln["trial_id"], ln["annotation"])].split()
        listed = "\n".join(f"{i + 1}. {s.split('.', 1)[1].replace('(', '(The ')}" for i, s in enumerate(steps))
        answers.append({k: ln[k] for k in ("split", "trial_id", "annotation")} | {"plan": "Plan:\n" + listed})
    f = write(pd.DataFrame(answers), tmp_path / "answers.jsonl")
    df = rows(run_local(cfg_for(prepared_sample, f), tmp_path, "answers"))
    assert len(df) == 84 and df.error.isna().all() and (df.answer_form == "calls").all() and df.full_acc.all()
    assert df.completion.str.startswith("Plan:").all()
