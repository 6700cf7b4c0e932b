"""Command-line manners: a user's error is one line on stderr and exit 2 (no traceback; `--debug` shows it), long
commands log a few lines when not on a terminal, and `roblm --version` is the string runs record."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import LAYOUTS, SAMPLE

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent


def run(*args, timeout=300, **kw) -> subprocess.CompletedProcess:
    env = {"PATH": f"{BIN}:/usr/bin:/bin", "HOME": os.environ.get("HOME", "/root"), **kw.pop("env", {})}
    return subprocess.run(list(args), capture_output=True, text=True, timeout=timeout, cwd=ROOT, env=env, **kw)


def roblm(*args, **kw):
    return run(sys.executable, "-m", "roblm.cli", *args, **kw)


def job(script, *args, **kw):
    return run(sys.executable, str(ROOT / "jobs" / script), *args, **kw)


def one_line(r: subprocess.CompletedProcess, prog: str) -> str:
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2, (r.returncode, r.stderr[-3000:])
    assert "Traceback" not in r.stderr and len(lines) == 1, r.stderr[-3000:]
    assert lines[0].startswith(f"{prog}: "), lines[0]
    return lines[0]


MISSING = "/nonexistent/roblm-test"


@pytest.mark.parametrize("prog, cmd", [
    ("roblm prepare", lambda o: roblm("prepare", "--alfred", MISSING, "--out", o)),
    ("roblm report", lambda o: roblm("report", MISSING, "--out", o)),
    ("roblm simulate", lambda o: roblm("simulate", "--alfred", MISSING, "--layouts", str(LAYOUTS), "--out", o)),
    ("roblm baseline", lambda o: roblm("baseline", "--alfred", MISSING, "--layouts", str(LAYOUTS), "--out", o)),
    ("roblm check-simulator", lambda o: roblm("check-simulator", "--alfred", MISSING, "--layouts", str(LAYOUTS),
                                              "--summary-json", o)),
    ("roblm train", lambda o: roblm("train", "--data", MISSING, "--out", o, "--model-config", "tiny")),
    ("roblm generate", lambda o: roblm("generate", "--checkpoint", MISSING, "--goal", "put a mug away")),
    ("roblm evaluate", lambda o: roblm("evaluate", "--checkpoint", MISSING, "--data", MISSING, "--out", o)),
    ("roblm prompts", lambda o: roblm("prompts", "--data", MISSING, "--out", o)),
    ("roblm data fetch", lambda o: roblm("data", "fetch", "--dest", o, "--json-url", f"file://{MISSING}.tar.xz",
                                         "--layouts-url", f"file://{MISSING}.zip")),
    ("jobs/eval.py", lambda o: job("eval.py", "--local", "--planner", "expert", "--data", MISSING, "--out", o)),
    ("jobs/train.py", lambda o: job("train.py", "--data", MISSING, "--out", o, "--model-config", "tiny")),
    ("cluster/local.sh", lambda o: run("bash", str(ROOT / "cluster" / "local.sh"), "kill-worker", "7")),
    ("cluster/local.sh", lambda o: run("bash", str(ROOT / "cluster" / "local.sh"), "restart")),
])
def test_a_missing_input_is_one_line_and_exit_2(prog, cmd, tmp_path):
    line = one_line(cmd(str(tmp_path / "out")), prog)
    print(line)   # the closing note lists them


def _corrupt_data(tmp_path: Path, prepared: Path) -> Path:
    data = tmp_path / "data"
    data.mkdir()
    for f in prepared.iterdir():
        if f.is_file():
            (data / f.name).write_bytes(f.read_bytes())
    (data / "valid_seen.parquet").write_bytes(b"PAR1 this is not parquet")
    return data


def test_a_corrupt_input_is_one_line_and_exit_2(prepared_sample, tmp_path):
    data = _corrupt_data(tmp_path, prepared_sample)
    line = one_line(job("eval.py", "--local", "--planner", "expert", "--data", str(data), "--alfred", str(SAMPLE),
                        "--layouts", str(LAYOUTS), "--out", str(tmp_path / "runs")), "jobs/eval.py")
    assert "valid_seen.parquet" in line
    line = one_line(roblm("train", "--data", str(data), "--out", str(tmp_path / "ckpt"), "--model-config", "tiny",
                          "--no-progress"), "roblm train")
    assert "parquet" in line.lower()
    run_dir = tmp_path / "run" / "samples"
    run_dir.mkdir(parents=True)
    (run_dir / "valid_seen-0000.parquet").write_bytes(b"garbage")
    line = one_line(roblm("report", str(tmp_path / "run"), "--out", str(tmp_path / "rep")), "roblm report")
    assert "valid_seen-0000.parquet" in line or "samples" in line
    archive = tmp_path / "alfred"
    archive.mkdir()
    (archive / "json_2.1.0.tar.xz").write_bytes(b"not an xz archive")
    line = one_line(roblm("prepare", "--alfred", str(archive), "--layouts", str(LAYOUTS), "--out",
                          str(tmp_path / "prep"), "--no-progress"), "roblm prepare")
    assert "json_2.1.0.tar.xz" in line


def test_prepare_refuses_a_file_as_out_and_splits_it_cannot_write_before_any_work(tmp_path):
    target = tmp_path / "a_file"
    target.write_text("mine")
    base = ("prepare", "--alfred", str(SAMPLE), "--layouts", str(LAYOUTS), "--no-progress")
    line = one_line(roblm(*base, "--out", str(target)), "roblm prepare")
    assert f"--out {target}" in line and "is a file" in line and target.read_text() == "mine"
    line = one_line(roblm(*base, "--out", str(target / "sub")), "roblm prepare")
    assert "is a file" in line
    line = one_line(roblm(*base, "--out", str(tmp_path / "p"), "--splits", "valid_seen,nosuchsplit"), "roblm prepare")
    assert "nosuchsplit" in line and "valid_unseen" in line and not (tmp_path / "p").exists()
    # a split ALFRED has, which this input does not hold: said, and nothing written
    line = one_line(roblm(*base, "--out", str(tmp_path / "p"), "--splits", "tests_seen"), "roblm prepare")
    assert "no trajectories of tests_seen" in line and not (tmp_path / "p").exists()


def test_debug_shows_the_traceback_of_a_users_error_and_a_bug_keeps_its_own(tmp_path):
    r = roblm("--debug", "prompts", "--data", MISSING, "--out", str(tmp_path / "p"))
    assert r.returncode == 2 and "Traceback" in r.stderr and r.stderr.strip().splitlines()[-1].startswith("roblm prompts:")


def test_version_is_the_string_runs_record(prepared_sample, tmp_path):
    r = roblm("--version")
    assert r.returncode == 0 and r.stdout.startswith("roblm ")
    out = tmp_path / "runs"
    j = job("eval.py", "--local", "--planner", "expert", "--data", str(prepared_sample), "--alfred", str(SAMPLE),
            "--layouts", str(LAYOUTS), "--out", str(out), "--run-id", "v", "--max-samples", "2", "-q")
    assert j.returncode == 0, j.stderr[-2000:]
    recorded = json.loads((out / "v" / "runs.jsonl").read_text().splitlines()[-1])["roblm_version"]
    assert recorded == r.stdout.strip()
    assert j.stderr.strip() == ""   # -q: warnings only


def test_prepare_into_a_file_logs_a_few_lines(tmp_path):
    log = tmp_path / "prepare.log"
    with open(log, "w") as f:
        r = subprocess.run([sys.executable, "-m", "roblm.cli", "prepare", "--alfred", str(SAMPLE), "--layouts",
                            str(LAYOUTS), "--out", str(tmp_path / "prep")], stdout=f, stderr=subprocess.STDOUT,
                           cwd=ROOT, timeout=600)
    assert r.returncode == 0, log.read_text()[-3000:]
    text = log.read_text()
    assert len(text.encode()) < 4096, text[-2000:]
    assert "scenes:" in text and "\r" not in text            # lines, not a redrawn bar
    quiet = tmp_path / "quiet.log"
    with open(quiet, "w") as f:
        subprocess.run([sys.executable, "-m", "roblm.cli", "prepare", "--alfred", str(SAMPLE), "--layouts",
                        str(LAYOUTS), "--out", str(tmp_path / "prep2"), "--no-progress"], stdout=f,
                       stderr=subprocess.STDOUT, cwd=ROOT, timeout=600, check=True)
    assert "scenes:" not in quiet.read_text()


def test_make_uses_a_project_venv_unless_one_is_active(tmp_path):
    env = {"PATH": "/usr/bin:/bin", "HOME": os.environ.get("HOME", "/root")}
    venv = tmp_path / "venv"
    r = subprocess.run(["make", "-n", "install", f"VENV={venv}"], capture_output=True, text=True, cwd=ROOT, env=env)
    assert r.returncode == 0, r.stderr
    assert f"python3 -m venv {venv}" in r.stdout and "python -m pip install" in r.stdout
    where = subprocess.run(["make", "-s", f"VENV={venv}", "--eval", "where:; @echo $$PATH", "where"],
                           capture_output=True, text=True, cwd=ROOT, env=env)
    assert where.stdout.strip().split(":")[0] == str(venv / "bin")    # the project's venv comes first
    active = subprocess.run(["make", "-n", "install", f"VENV={venv}"], capture_output=True, text=True, cwd=ROOT,
                            env=env | {"VIRTUAL_ENV": str(Path(sys.executable).parents[1]),
                                       "PATH": f"{BIN}:/usr/bin:/bin"})
    assert "-m venv" not in active.stdout and "python -m pip install" in active.stdout


# flags whose name means each command's own thing (what it writes, what its seed or batch is, how long it runs)
OWN_FLAGS = {"--out": "what each command writes", "--seed": "train's initialisation, the corruptions, sampling",
             "--batch-size": "train's optimizer batch, a generation batch", "--max-steps": "train's optimizer steps, "
             "an episode's actions", "--layouts": "report: the maps' layouts, the run's own by default"}


def _parsers() -> dict:
    import argparse
    import importlib.util
    from roblm.cli import build_parser
    spec = importlib.util.spec_from_file_location("jobs_eval_flags", ROOT / "jobs" / "eval.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    out = {"jobs/eval.py": mod.build_parser()}

    def walk(p, name):
        for a in p._actions:
            if isinstance(a, argparse._SubParsersAction):
                for n, sp in a.choices.items():
                    out[f"{name} {n}"] = sp
                    walk(sp, f"{name} {n}")
    walk(build_parser(), "roblm")
    return out


def test_each_flag_is_declared_once():
    """Where commands share a flag it is one declaration: the same help text and choices everywhere (a command may
    state another default: prepare's every split); and no `--flag` string is written twice in an add_argument."""
    import ast
    import re
    seen: dict = {}
    for cmd, p in _parsers().items():
        for a in p._actions:
            for s in a.option_strings:
                if s.startswith("--") and s not in ("--help", *OWN_FLAGS):
                    said = (re.sub(r" \(default: [^)]*\)$", "", a.help or ""), tuple(a.choices or ()))
                    seen.setdefault(s, {}).setdefault(said, []).append(cmd)
    assert len(seen) > 120
    twice = {f: list(v.values()) for f, v in seen.items() if len(v) > 1}
    assert twice == {}
    written = {}
    for f in [*(ROOT / "roblm").rglob("*.py"), *(ROOT / "jobs").glob("*.py")]:
        for n in ast.walk(ast.parse(f.read_text())):
            if isinstance(n, ast.Call) and ast.unparse(n.func).endswith("add_argument"):
                for s in (a.value for a in n.args if isinstance(a, ast.Constant) and str(a.value).startswith("--")):
                    written.setdefault(s, []).append(f"{f.relative_to(ROOT)}:{n.lineno}")
    assert {s: w for s, w in written.items() if len(w) > 1 and s not in OWN_FLAGS} == {}
    assert seen["--splits"] and len({c for v in seen["--splits"].values() for c in v}) >= 7
