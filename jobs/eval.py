"""Distributed evaluation: `ray job submit --working-dir . -- python jobs/eval.py ...` (or plain `python jobs/eval.py`)."""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the working dir Ray ships holds roblm/

from roblm import storage  # noqa: E402
from roblm.eval.options import Options, add_option_groups, parse  # noqa: E402
from roblm.options import add_manners  # noqa: E402

PROG = "jobs/eval.py"


def build_parser() -> argparse.ArgumentParser:
    """Options' command line (roblm.eval.options), and how the job speaks."""
    ap = argparse.ArgumentParser(prog=PROG, description=__doc__)
    add_option_groups(ap)
    add_manners(ap)
    return ap


def _init_ray(o: Options) -> dict:
    import ray
    address = os.environ.get("RAY_ADDRESS")
    t = time.perf_counter()
    ray.init(address=address, include_dashboard=False, log_to_driver=False,
             num_cpus=None if address or not o.ray.ray_num_cpus else o.ray.ray_num_cpus)
    return {"ray_init_s": round(time.perf_counter() - t, 2)}


def brief(info, seconds: float) -> dict:
    """What the job prints of a run: its size, time and figures per split."""
    s = info.summary
    return {"run_id": info.run_id, "run_dir": str(info.out), "rows": s["rows"], "errors": s["errors"],
            "seconds": round(seconds, 1), "rows_per_s": round(s["rows"] / seconds, 2) if seconds else None,
            "shards_run": len(info.shards), "retried_samples": info.retried, "timings": info.timings,
            **{split: {k: v[k] for k in ("action_acc", "argument_acc", "full_acc", "success", "goal_fraction")}
               for split, v in s["by_split"].items()}}


def too_many_errors(runs: list[dict], limit: float) -> list[str]:
    """A line per run with more than `limit` of its rows errors (the job then exits 1, its rows written)."""
    return [f"{PROG}: {r['run_id']}: {r['errors']} of {r['rows']} rows are errors (more than --max-error-rate "
            f"{limit}); see the error column of {r['run_dir']}/samples" for r in runs
            if r["rows"] and r["errors"] / r["rows"] > limit]


def run(values: dict, progress: bool) -> int:
    """The job: one configuration, or a sweep's; through the one executor, on Ray or, with --local, here."""
    from roblm.eval.execute import RunEntry, run_all_local
    from roblm.eval.ray_runner import schedule
    from roblm.eval.sweep import sweep_entries, write_index
    if values["sweep"]:   # the command line is the sweep's base: each configuration is checked whole
        name, options, entries = sweep_entries(values["sweep"], values)
        o = options[0]
    else:
        o = parse(values, PROG)
        cfg = o.config
        name, entries = None, [RunEntry(cfg, o.job.run_id or f"{cfg.planner}-{cfg.hash()}")]
    t0, job = time.perf_counter(), o.job
    if o.ray.local:
        infos = run_all_local(entries, job.out, job.resume, progress, job.retry_errors)
    else:
        timings = _init_ray(o)
        infos = schedule(entries, job.out, job.resume, o.ray, name or entries[0].run_id, progress,
                         job.git_commit or None, job.retry_errors, timings)
    seconds = time.perf_counter() - t0
    if name:
        index = write_index(storage.join(job.out, f"sweep-{name}"), name, entries, infos, seconds)
        runs = index["runs"]
        print(json.dumps({"sweep": name, "dir": str(storage.join(job.out, f"sweep-{name}")),
                          "configurations": len(entries), "seconds": round(seconds, 1),
                          "runs": [{k: r[k] for k in ("run_id", "rows", "errors")} for r in runs]}, indent=2))
    else:
        runs = [brief(infos[0], seconds)]
        print(json.dumps(runs[0], indent=2))
    bad = too_many_errors(runs, job.max_error_rate)
    for line in bad:
        print(line, file=sys.stderr)
    return 1 if bad else 0


def main(argv=None) -> int:
    from roblm.errors import run_command
    from roblm.progress import setup_logging
    values = vars(build_parser().parse_args(argv))
    manners = {k: values.pop(k) for k in ("no_progress", "verbosity", "debug")}
    setup_logging(manners["verbosity"])
    return run_command(PROG, lambda: run(values, not manners["no_progress"]), manners["debug"])


if __name__ == "__main__":
    sys.exit(main())
