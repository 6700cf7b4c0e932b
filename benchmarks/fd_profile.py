"""Where a Fast Downward problem's time goes (issue: FD at 3 problems/s): problem generation in-process, the
translator (`python -m fast_downward.translate`, interpreter start included), the search binary on its output, and
the whole `fast-downward.py` driver as `roblm baseline` runs it; with the grounded operator count, which the
translator's time follows. Every k-th trajectory of valid_seen + valid_unseen (PROFILE_PROBLEMS, default 48).

Usage: ROBLM_DATA=<roblm prepare folder> python benchmarks/fd_profile.py
"""
from __future__ import annotations

import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchmarks.common import ALFRED, save  # noqa: E402
from roblm.dataset.samples import World  # noqa: E402
from roblm.planners.fd.pddl import fd_domain, problem  # noqa: E402
from roblm.planners.fd.solver import DEFAULT_SEARCH, driver, find_domain  # noqa: E402


def timed(cmd, **kw) -> tuple[float, subprocess.CompletedProcess]:
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True, **kw)
    return time.perf_counter() - t0, r


def main() -> None:
    n = int(os.environ.get("PROFILE_PROBLEMS", 48))
    w = World(str(ALFRED), str(ALFRED / "layouts"), os.environ.get("ROBLM_DATA"), ("valid_seen", "valid_unseen"))
    keys = list(w.trajectories)
    keys = keys[:: max(1, len(keys) // n)][:n]
    domain = fd_domain(find_domain(ALFRED))
    search_bin = Path(driver()).parent / "builds" / "release" / "bin" / "downward"
    rows = []
    t_py, _ = timed([sys.executable, "-c", "pass"])
    for key in keys:
        traj, scene = w.trajectory(*key), w.scene(*key)
        t0 = time.perf_counter()
        prob = problem(scene, traj, w.builder.types)
        gen = time.perf_counter() - t0
        with tempfile.TemporaryDirectory(prefix="fd-prof-") as tmp:
            d, p = Path(tmp) / "domain.pddl", Path(tmp) / "problem.pddl"
            d.write_text(domain)
            p.write_text(prob.text)
            tr, r = timed([sys.executable, "-m", "fast_downward.translate", str(d), str(p), "--sas-file", "output.sas"],
                          cwd=tmp)
            with open(Path(tmp) / "output.sas") as sas:
                se, _ = timed([str(search_bin), "--search", DEFAULT_SEARCH], stdin=sas, cwd=tmp)
            dr, _ = timed([sys.executable, str(driver()), "--plan-file", str(Path(tmp) / "plan"), str(d), str(p),
                           "--search", DEFAULT_SEARCH], cwd=tmp)
        ops = re.search(r"Translator operators: (\d+)", r.stdout)
        rows.append({"task_type": traj.task_type, "trial_id": traj.trial_id, "pddl_names": len(prob.names),
                     "operators": int(ops.group(1)) if ops else None, "generate_s": round(gen, 4),
                     "translate_s": round(tr, 3), "search_s": round(se, 3), "driver_s": round(dr, 3)})
    mean = lambda k: round(statistics.mean(r[k] for r in rows), 3)
    total = mean("driver_s")
    result = {"problems": len(rows), "python_start_s": round(t_py, 3),
              "mean_s": {k: mean(k) for k in ("generate_s", "translate_s", "search_s", "driver_s")},
              "share_of_driver": {k: round(mean(k) / total, 3) for k in ("translate_s", "search_s")},
              "driver_overhead_s": round(total - mean("translate_s") - mean("search_s"), 3),
              "operators_mean": round(statistics.mean(r["operators"] for r in rows if r["operators"])),
              "by_task_type": {t: {"n": len(g), "operators": round(statistics.mean(r["operators"] for r in g)),
                                   "translate_s": round(statistics.mean(r["translate_s"] for r in g), 3),
                                   "search_s": round(statistics.mean(r["search_s"] for r in g), 3)}
                               for t in sorted({r["task_type"] for r in rows})
                               for g in [[r for r in rows if r["task_type"] == t]]},
              "rows": rows}
    save("fd_profile", result)


if __name__ == "__main__":
    main()
