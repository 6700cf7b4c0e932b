"""Run folders as the reporting commands read them: a folder's label and rows, its configuration, and a sweep
folder standing for its runs (a leaf: report, compare, html_report and sweep all read through it)."""
from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

from roblm import storage
from roblm.eval.summary import read_samples, scored


def load_run(run_dir: str | Path) -> tuple[str, pd.DataFrame]:
    """A run folder of any command (`roblm evaluate`, `simulate`, `baseline`, `jobs/eval.py`): label and rows,
    the metric columns scored under the one rule (error rows count as failures)."""
    df = scored(read_samples(run_dir))
    r = df.iloc[0]
    label = r["planner"] if r["planner"] != "roblm" else f"roblm/{r['context'] or 'none'}" + \
        ("/sym" if r.get("symbols") else "") + ("/steps" if r.get("instructions") == "steps" else "") + \
        (f"/{r['decoding']}" if r["decoding"] != "greedy" else "") + \
        ("/constrained" if r.get("constrained") else "")
    if r.get("use_ids"):
        label += "/ids"
    if r.get("loop") == "step":   # an agent acting step by step, not a plan
        label += f" [step, {r.get('dialect')}]"
    if r.get("reach") == "location":   # task success under ALFRED's PDDL reach, not the camera's
        label += " [location]"
    if r.get("goal_rules") == "exact":   # goals name exact types, not the leaderboard's substrings
        label += " [exact names]"
    return label, df


def _config_yaml(run_dir: str) -> dict:
    """A run folder's config.yaml ({} where there is none)."""
    import yaml
    path = storage.join(run_dir, "config.yaml")
    return yaml.safe_load(storage.read_bytes(path)) if storage.is_file(path) else {}


def read_config(run_dir: str) -> dict:
    """The configuration a run folder's config.yaml records ({} where there is none)."""
    return _config_yaml(run_dir).get("config", {})


def unfinished(run_dir: str) -> str | None:
    """What a run folder lacks to be whole, in words (None when whole): shards its config.yaml planned that have no
    file yet, or, in a folder an older roblm wrote (no shard list), a missing summary.json."""
    planned = _config_yaml(run_dir).get("shards")
    done = {n.removesuffix(".parquet") for n in storage.list_names(storage.join(run_dir, "samples"), ".parquet")}
    if planned is not None:
        missing = [n for n in planned if n not in done]
        if missing:
            return (f"{run_dir} is unfinished: {len(planned) - len(missing)} of {len(planned)} shards written "
                    f"(missing {', '.join(missing[:3])}{' ...' if len(missing) > 3 else ''}); its figures cover "
                    f"those rows only; --resume finishes it")
        return None
    if not storage.is_file(storage.join(run_dir, "summary.json")):
        return f"{run_dir} may be unfinished: it has no summary.json (a finished run writes one); --resume finishes it"
    return None


def run_dirs(paths: list[str]) -> list[str]:
    """Run folders, where a sweep folder (with sweep.json) stands for its runs, in its order."""
    out = []
    for p in paths:
        index = storage.join(p, "sweep.json")
        if storage.is_file(index):
            out += [r["run_dir"] for r in json.loads(storage.read_bytes(index))["runs"]]
        else:
            out.append(p)
    return out
