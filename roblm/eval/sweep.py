"""Sweeps: many configurations as one job (`jobs/eval.py --sweep FILE.yaml`) sharing actors, samples and scenes;
each configuration writes exactly the run folder it writes alone."""
from __future__ import annotations

import itertools
import json
from pathlib import Path

from roblm import storage
from roblm.errors import UserError

SWEEP_KEYS = ("name", "base", "runs", "grid")


def expand(doc, source: str) -> tuple[str, dict, list[dict]]:
    """A sweep file's name, `base` and option sets: each of `runs` (default: one, empty) merged over `base`, times
    every combination of `grid` (each key a list of values)."""
    if not isinstance(doc, dict):
        raise UserError(f"--sweep {source}: a YAML mapping with base:, runs: and/or grid: is expected")
    unknown = sorted(set(doc) - set(SWEEP_KEYS))
    if unknown:
        raise UserError(f"--sweep {source}: unknown key(s) {', '.join(unknown)} (it may have {', '.join(SWEEP_KEYS)})")
    base, runs, grid = doc.get("base") or {}, doc.get("runs") or [{}], doc.get("grid") or {}
    if not isinstance(base, dict):
        raise UserError(f"--sweep {source}: base: options as a mapping (name: value), not {type(base).__name__}")
    if not isinstance(runs, list) or not all(isinstance(r, dict) for r in runs):
        raise UserError(f"--sweep {source}: runs: a list of option mappings")
    if not isinstance(grid, dict) or not all(isinstance(v, list) and v for v in grid.values()):
        raise UserError(f"--sweep {source}: grid: a mapping of option -> a non-empty list of values")
    sets = [r | dict(zip(grid, combo)) for r in runs for combo in itertools.product(*grid.values())]
    name = str(doc.get("name") or Path(source).stem)
    return name, base, sets


def sweep_entries(path: str, command_line: dict) -> tuple[str, list, list]:
    """A sweep file's configurations, each merged over the command line and `base:`, read through the options'
    dataclasses (Options.from_dict) and validated before any work: a bad one is a UserError naming it. Returns the
    sweep's name, each configuration's Options and its RunEntry."""
    import yaml

    from roblm.eval.options import JOB_GROUPS, Options
    from roblm.eval.execute import RunEntry
    from roblm.options import option_fields
    try:
        doc = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as e:
        raise UserError(f"--sweep {path}: cannot be read ({type(e).__name__}: {str(e)[:200]})") from None
    name, base, sets = expand(doc, path)
    job_options = {prefix + f.name for _, c, prefix in JOB_GROUPS for f in option_fields(c)}
    options, entries = [], []
    for i, raw in enumerate(sets):
        what = ", ".join(f"{k}={v}" for k, v in raw.items()) or "base"
        job = sorted(k for k in raw if k.replace("-", "_") in job_options)
        if job:
            raise UserError(f"--sweep {path}: configuration {i} ({what}): {', '.join(job)} is the job's, "
                            f"not a configuration's: set it on the command line or in base")
        merged = command_line | {k.replace("-", "_"): v for k, v in {**base, **raw}.items()} | {"sweep": ""}
        try:
            o = Options.from_dict(merged, f"--sweep {path}: configuration {i} ({what})")
        except UserError as e:
            raise UserError(e if str(e).startswith("--sweep") else f"--sweep {path}: configuration {i} ({what}): "
                            f"{e}") from None
        options.append(o)
        entries.append(RunEntry(o.config, o.job.run_id or f"{o.config.planner}-{o.config.hash()}",
                                dict(raw)))
    check_entries(entries, path)
    return name, options, entries


def check_entries(entries: list, source: str) -> None:
    """Two configurations may not write one run folder."""
    seen: dict[str, int] = {}
    for i, e in enumerate(entries):
        if e.run_id in seen:
            raise UserError(f"--sweep {source}: configurations {seen[e.run_id]} and {i} are the same run "
                            f"({e.run_id}): the same settings, or the same --run-id")
        seen[e.run_id] = i


def write_index(sweep_dir, name: str, entries: list, infos: list, seconds: float) -> dict:
    """sweep.json and sweep.md: a line per configuration (what it varies, its run folder, micro and macro success
    and exact match with their 95% intervals over all its rows), read by `roblm report` and `roblm compare`."""
    from roblm.eval.summary import intervals, scored, summary_rows
    lines = []
    for e, info in zip(entries, infos):
        df = scored(summary_rows(info.out))
        iv = intervals(df[df.task_type.notna()])
        figure = lambda kind, c: iv[kind].get(c)   # noqa: E731
        lines.append({"run_id": e.run_id, "run_dir": str(info.out), "config_hash": info.config_hash, "varies": e.varies,
                      "rows": int(len(df)), "errors": int(df.is_error.sum()),
                      **{f"{kind}_{short}": figure(kind, c) for kind in ("micro", "macro")
                         for short, c in (("success", "success"), ("exact_match", "full_acc"))}})
    index = {"sweep": name, "configurations": len(entries), "seconds": round(seconds, 1), "runs": lines}
    storage.make_dirs(sweep_dir)
    storage.write_bytes(storage.join(sweep_dir, "sweep.json"), json.dumps(index, indent=2, default=str).encode())
    storage.write_bytes(storage.join(sweep_dir, "sweep.md"), render_index(index).encode())
    return index


def render_index(index: dict) -> str:
    def cell(v) -> str:
        return "-" if not v else f"{v['value']:.3f} [{v['ci95'][0]:.3f}, {v['ci95'][1]:.3f}]"
    out = [f"# Sweep {index['sweep']}: {index['configurations']} configurations, {index['seconds']} s", "",
           "| run | varies | rows | errors | success (micro) | success (macro) | exact match (micro) | exact match (macro) |",
           "|---|---|---|---|---|---|---|---|"]
    for r in index["runs"]:
        varies = ", ".join(f"{k}={v}" for k, v in r["varies"].items()) or "-"
        out.append(f"| `{r['run_id']}` | {varies} | {r['rows']} | {r['errors']} | {cell(r['micro_success'])} | "
                   f"{cell(r['macro_success'])} | {cell(r['micro_exact_match'])} | {cell(r['macro_exact_match'])} |")
    return "\n".join(out) + "\n"
