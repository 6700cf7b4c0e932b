"""`make paper`'s pipeline (benchmarks/paper.py) end to end at smoke scale: every step's command runs, paper.json and
paper.md hold every table, a second run resumes (nothing runs again), and PAPER_MODEL trains from a local GPT-2
folder. The figures at paper scale are benchmarks/results/paper.json's."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SECTIONS = ("## Accuracy", "## Sub-task success per action", "## Sampling", "## First instruction",
            "## Inference speed", "## Beyond the paper")


def _paper(out: Path, *args, **env) -> subprocess.CompletedProcess:
    e = dict(os.environ, PAPER_THREADS="1", PATH=f"{Path(sys.executable).parent}:{os.environ['PATH']}", **env)
    return subprocess.run([sys.executable, "benchmarks/paper.py", "--smoke", "--out", str(out), *args], cwd=ROOT,
                          env=e, capture_output=True, text=True, timeout=900)


def test_make_paper_runs_every_step_writes_every_table_and_resumes(tmp_path):
    out = tmp_path / "paper"
    # three of the six models (each trains and evaluates as the others do; the rest show "–"), to keep the suite short
    r = _paper(out, "--models", "none,full,first_instruction")
    assert r.returncode == 0, r.stderr[-3000:]
    doc = json.loads((out / "paper.json").read_text())
    assert set(doc["runs"]) == {"none", "full", "first_instruction", "fd", "none_sampled_0", "none_sampled_1",
                                "none_sampled_2", "speed_none", "speed_full"}
    assert all(set(v) == {"valid_seen", "valid_unseen"} for k, v in doc["runs"].items() if not k.startswith("speed"))
    assert set(doc["sampling"]) == {"0", "1", "2"}   # the sampling table's runs read (each seed's Pick Simple rows)
    md = (out / "paper.md").read_text()
    assert all(s in md for s in SECTIONS) and (out / "accuracy.png").stat().st_size > 1000
    assert md.count("tiny` preset") >= 5   # the scale said on every table
    again = _paper(out, "--models", "none,full,first_instruction")
    assert again.returncode == 0 and "$ " not in again.stdout   # everything was there: nothing ran again
    user = _paper(tmp_path / "user", "--models", "none", PAPER_MODEL=str(out / "models" / "none"), PAPER_EPOCHS="1")
    assert user.returncode == 0, user.stderr[-3000:]
    assert f"--model {out / 'models' / 'none'} --epochs 1" in user.stdout
    assert json.loads((tmp_path / "user" / "paper.json").read_text())["model"] == str(out / "models" / "none")
    # a second run's rates held to a first's: equal ones pass, one rate changed fails naming it
    same = _paper(out, "--models", "none,full,first_instruction", "--check", str(out / "paper.json"))
    assert same.returncode == 0 and "every rate equals the committed run's" in same.stdout
    doc["runs"]["fd"]["valid_seen"]["success"] = -1.0
    (tmp_path / "other.json").write_text(json.dumps(doc))
    other = _paper(out, "--models", "none,full,first_instruction", "--check", str(tmp_path / "other.json"))
    assert other.returncode == 1 and "/runs/fd/valid_seen/success: -1.0 !=" in other.stdout


def _paper_module():
    import importlib.util
    spec = importlib.util.spec_from_file_location("paper_bench", ROOT / "benchmarks" / "paper.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_committed_paper_run_holds_every_table_and_every_readme_figure():
    """benchmarks/results/paper.json, one full `make paper` run (its machine and time named): paper.md made from it
    holds every table beside the paper's numbers, with a line on why they differ, and every RobLM figure the
    README shows."""
    import re
    paper = _paper_module()
    doc = json.loads((ROOT / "benchmarks" / "results" / "paper.json").read_text())
    assert doc["scale"] == "paper" and doc["machine"] and doc["seconds_total"] > 0
    assert set(paper.MODELS) | {"fd"} <= set(doc["runs"]) and all(
        doc["runs"][n][s]["n"] > 800 for n in (*paper.MODELS, "fd") for s in paper.SPLITS)
    md = paper.markdown(doc)
    assert all(s in md for s in SECTIONS) and all(why in md for why in paper.WHY.values())
    readme = (ROOT / "README.md").read_text()
    rows = [line for line in readme.splitlines() if line.startswith("| RobLM")]
    figures = [f for line in rows for f in re.findall(r"\b0\.\d{3}\b", line)]
    assert rows and figures and [f for f in figures if f not in md] == []
