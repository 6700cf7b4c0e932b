"""One option mechanism: `roblm evaluate` and `jobs/eval.py` take one set of flags with one default and one set of
choices, a sweep's configurations are read through the same dataclasses with their types, only the UserError family
becomes a one-line exit, and the job is a thin main over one scheduler."""
from __future__ import annotations

import argparse
import ast
import importlib.util
import sys
from pathlib import Path

import pytest

from tests.conftest import LAYOUTS, SAMPLE

ROOT = Path(__file__).resolve().parents[2]


def _job():
    spec = importlib.util.spec_from_file_location("jobs_eval_options", ROOT / "jobs" / "eval.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


def _evaluate_parser() -> argparse.ArgumentParser:
    from roblm.eval.commands import register_evaluate
    ap = argparse.ArgumentParser()
    register_evaluate(ap.add_subparsers(dest="command"), None)
    return ap._subparsers._group_actions[0].choices["evaluate"]


def _flags(ap: argparse.ArgumentParser) -> dict:
    return {s: (a.dest, a.default, tuple(a.choices) if a.choices else None, type(a).__name__)
            for a in ap._actions for s in a.option_strings}


def test_evaluate_and_the_job_take_one_set_of_flags_with_one_default_and_choices():
    job, evaluate = _flags(_job().build_parser()), _flags(_evaluate_parser())
    own = {"--out", "--summary-json", "-h", "--help"}   # evaluate's --out is the run folder itself
    shared = set(evaluate) - own
    assert len(shared) > 80 and shared <= set(job), sorted(shared - set(job))
    differ = {f: (job[f], evaluate[f]) for f in shared if job[f] != evaluate[f]}
    assert differ == {}
    for f in ("--candidates", "--context", "--top-p", "--num-beams", "--thor-controller", "--answer-format"):
        assert f in shared
    assert job["--context"][2] == evaluate["--context"][2] and "" not in job["--context"][2]


def _base(prepared_sample) -> dict:
    return {"planner": "expert", "data": str(prepared_sample), "alfred": str(SAMPLE), "layouts": str(LAYOUTS)}


def test_a_sweep_configuration_is_read_through_the_dataclasses_with_their_types(prepared_sample):
    from roblm.eval.options import Options
    o = Options.from_dict(_base(prepared_sample) | {"splits": ["valid_seen"], "top-p": 0.5, "num_samples": 3.0,
                                                    "decoding": "sample", "max_samples": "4", "simulate": False,
                                                    "thor_controller": "standin", "planner_actors": 2}, "sweep.yaml")
    c = o.config
    assert c.splits == ("valid_seen",) and c.top_p == 0.5 and c.max_samples == 4 and not c.simulate
    assert c.num_samples == 3 and isinstance(c.num_samples, int) and o.ray.planner_actors == 2
    assert c.thor is None   # --thor-* are read, and used only with --simulator thor


@pytest.mark.parametrize("values, says", [
    ({"top_p": "high"}, "top_p: a number, not 'high'"),
    ({"num_samples": 2.5}, "num_samples: an integer, not 2.5"),
    ({"simulate": "yes"}, "simulate: true or false, not 'yes'"),
    ({"temprature": 0.7}, "unknown option(s) temprature"),
    ({"decoding": "nucleus"}, "--decoding 'nucleus': one of greedy, sample, beam"),
    ({"planner_actors": 0}, "--planner-actors 0: at least 1"),
    ({"retry_errors": True}, "--retry-errors: with --resume"),
])
def test_a_bad_value_in_a_sweep_file_names_the_file_the_option_and_the_value(prepared_sample, values, says):
    from roblm.eval.options import Options
    from roblm.options import OptionError
    with pytest.raises(OptionError) as e:
        Options.from_dict(_base(prepared_sample) | values, "sweep.yaml")
    assert says in str(e.value)


def test_only_the_user_error_family_is_a_one_line_exit(capsys):
    from roblm.errors import MissingInput, UserError, run_command
    assert run_command("prog", lambda: (_ for _ in ()).throw(UserError("--x 3: at least 4"))) == 2
    assert capsys.readouterr().err == "prog: --x 3: at least 4\n"
    assert run_command("prog", lambda: (_ for _ in ()).throw(MissingInput("/a/b: not found"))) == 2
    for bug in (FileNotFoundError("/tmp/inside-the-code"), ValueError("a bug"), RuntimeError("a bug"), KeyError("k")):
        with pytest.raises(type(bug)):   # the project's own bugs keep their traceback
            run_command("prog", lambda: (_ for _ in ()).throw(bug))


def test_the_error_rate_gate_names_each_run_over_the_limit():
    gate = _job().too_many_errors
    runs = [{"run_id": "a", "rows": 100, "errors": 1, "run_dir": "r/a"},
            {"run_id": "b", "rows": 100, "errors": 2, "run_dir": "r/b"}, {"run_id": "c", "rows": 0, "errors": 0}]
    assert gate(runs, 0.01) == ["jobs/eval.py: b: 2 of 100 rows are errors (more than --max-error-rate 0.01); see the "
                                "error column of r/b/samples"]
    assert gate(runs, 0.02) == [] and len(gate(runs, 0.0)) == 2


def test_a_job_with_too_many_error_rows_exits_1_after_writing_them(prepared_sample, tmp_path):
    """Plans for some samples only: the others are error rows (written, counted), and the gate exits 1."""
    import json
    import subprocess
    plans = tmp_path / "plans.jsonl"
    plans.write_text(json.dumps({"split": "valid_seen", "trial_id": "none", "annotation": 0, "plan": "x"}) + "\n")
    args = [sys.executable, str(ROOT / "jobs" / "eval.py"), "--local", "--planner", "file", "--plans", str(plans),
            "--data", str(prepared_sample), "--alfred", str(SAMPLE), "--layouts", str(LAYOUTS), "--splits",
            "valid_seen", "--max-samples", "3", "--out", str(tmp_path / "runs"), "--run-id", "gate", "-q",
            "--no-progress"]
    r = subprocess.run(args, capture_output=True, text=True, cwd=ROOT)
    brief = json.loads(r.stdout)
    assert brief["rows"] == 3 and brief["errors"] == 3
    assert r.returncode == 1 and "gate: 3 of 3 rows are errors" in r.stderr
    assert subprocess.run(args + ["--resume", "--max-error-rate", "1"], capture_output=True, cwd=ROOT).returncode == 0


def _calls(path: Path, name: str) -> list[str]:
    """The functions of `path` that call `name` (an attribute call such as ray.wait)."""
    out = []
    for fn in ast.walk(ast.parse(path.read_text())):
        if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
            if any(isinstance(n, ast.Call) and ast.unparse(n.func) == name for n in ast.walk(fn)):
                out.append(fn.name)
    return out


def test_one_executor_and_a_thin_job():
    """Shards are driven in one place (roblm.eval.execute.ShardLoop: it alone writes a shard and finishes a run),
    here or on Ray (RayWorkers.ready alone waits on Ray)."""
    files = list((ROOT / "roblm").rglob("*.py")) + list((ROOT / "jobs").glob("*.py"))
    for call, where in (("ray.wait", {"roblm/eval/ray_runner.py": ["ready"]}),
                        ("write_shard", {"roblm/eval/execute.py": ["collect"]}),
                        ("finish_run", {"roblm/eval/execute.py": ["finish"]})):
        calls = {str(f.relative_to(ROOT)): _calls(f, call) for f in files}
        assert {f: c for f, c in calls.items() if c} == where
    assert len((ROOT / "jobs" / "eval.py").read_text().splitlines()) <= 120


# Every flag each command took at 80780c0, before issue 35 rebuilt the parsers: the public interface keeps them
# all (`roblm simulate --planner expert` was lost once, and `make demo` stopped there).
BEFORE = {
    "simulate": "--alfred --candidate-cap --data --debug --goal-rules --help --layouts --max-samples --no-progress --object-types --out --planner --quiet --reach --resume --retry-errors --splits --summary-json --use-ids --verbose --workers",
    "baseline": "--alfred --candidate-cap --data --debug --domain --goal-rules --help --layouts --max-samples --no-progress --no-validate --object-types --out --quiet --reach --resume --retry-errors --search --splits --summary-json --time-limit --validate-per-type --verbose --workers",
    "evaluate": "--alfred --answer-format --api-key-env --batch-size --candidate-cap --candidates --checkpoint --concurrency --constrained --context --data --debug --decoder --decoding --endpoint --ensemble --force-context --goal-rules --greedy-first --help --instructions --layouts --llm-api --llm-backend --llm-cache --llm-model --max-new-tokens --max-retries --max-samples --no-progress --num-beams --num-samples --object-types --out --planner --planner-args --planner-timeout --plans --prompt-template --quiet --reach --replan --request-timeout --resume --retry-errors --schema-field --seed --select --shots --simulate --splits --summary-json --symbols --temperature --top-k --top-p --verbose",
    "train": "--batch-size --card-samples --context --data --debug --device --epochs --help --instructions --loss --lr --max-length --max-minutes --max-steps --max-train-samples --model --model-config --no-progress --out --quiet --seed --symbol-tokens --symbols --threads --verbose --vocab-size",
    "prompts": "--context --data --debug --help --instructions --llm-api --max-samples --out --prompt-template --quiet --shots --splits --symbols --verbose",
    "jobs/eval.py": "--actor-start-timeout --alfred --answer-format --api-key-env --batch-size --candidate-cap --candidates --checkpoint --concurrency --constrained --context --data --debug --decoder --decoding --endpoint --ensemble --fd-time-limit --fd-validate --force-context --generation-threads --git-commit --goal-rules --gpus-per-actor --greedy-first --help --instructions --keep-actors --layouts --llm-api --llm-backend --llm-cache --llm-model --local --max-error-rate --max-in-flight --max-new-tokens --max-retries --max-samples --no-progress --num-beams --num-samples --out --per-trajectory --planner --planner-actors --planner-args --planner-timeout --plans --prompt-template --quiet --ray-num-cpus --reach --replan --request-timeout --resume --retry-errors --run-id --schema-field --seed --select --shard-size --shots --simulator --simulator-actors --splits --sweep --symbols --temperature --thor-api --thor-controller --thor-gpus --thor-local-executable --thor-memory-gb --thor-navigation --thor-platform --thor-x-display --top-k --top-p --use-ids --verbose",
}


@pytest.mark.parametrize("command", sorted(BEFORE))
def test_every_flag_a_command_took_before_the_new_parser_is_still_taken(command):
    if command == "jobs/eval.py":
        ap = _job().build_parser()
    else:
        from roblm.cli import build_parser
        sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
        ap = sub.choices[command]
    have = {s for a in ap._actions for s in a.option_strings}
    assert not [f for f in BEFORE[command].split() if f not in have]


def test_a_run_folders_config_read_back_is_the_same_run(prepared_sample, tmp_path):
    """config.yaml holds the configuration tree as it ran: read back, it is the same configuration, the same hash."""
    import yaml
    from roblm.eval.config import EvalConfig
    from roblm.eval.run import prepare_run
    from roblm.eval.runs import read_config
    o = _job().build_parser().parse_args(["--planner", "expert", "--data", str(prepared_sample), "--alfred",
                                          str(SAMPLE), "--layouts", str(LAYOUTS), "--splits", "valid_seen",
                                          "--max-samples", "3", "--planner-args", '{"k": 1}', "--candidate-cap", "7"])
    from roblm.eval.options import parse
    cfg = parse(vars(o), "test").config
    info = prepare_run(cfg, tmp_path, "r", resume=False)
    back = EvalConfig(**read_config(str(info.out)))
    assert back == cfg and back.hash() == cfg.hash() == info.config_hash
    assert back.planner_args == {"k": 1} and back.candidate_cap == 7 and back.max_samples == 3
    assert yaml.safe_load((tmp_path / "r" / "config.yaml").read_text())["config"]["candidate_cap"] == 7
