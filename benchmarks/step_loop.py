"""The step loop's cost against its env's: `jobs/eval.py --local --loop step` for the expert over the sample's valid
splits, CPU seconds of the whole process (imports, data, actors' classes, episodes, aggregation) for 1 episode a
split and for all of them, and the raw text env (`roblm.env.TextEnv`) along the same expert's commands.

  python benchmarks/step_loop.py [--dialect alfworld|roblm] [--repeats 3]

Fixed cost: the 1-episode run's CPU seconds; marginal: (all - one) / (episodes - 2), as episodes per CPU second;
each the least of --repeats runs.
Writes benchmarks/results/step_loop.json."""
from __future__ import annotations

import argparse
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.common import ALFRED, save  # noqa: E402

SPLITS = "valid_seen,valid_unseen"


def cpu_of(cmd: list[str]) -> float:
    """The child's user + system CPU seconds."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(cmd, check=True, cwd=ROOT, capture_output=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime


def loop_runs(data: Path, dialect: str, repeats: int) -> dict:
    import pandas as pd
    out = {}
    for n in (1, 0):
        cpus = []
        for _ in range(repeats):
            work = Path(tempfile.mkdtemp(prefix="step_loop-"))
            cpus.append(cpu_of([sys.executable, "jobs/eval.py", "--local", "--loop", "step", "--dialect", dialect,
                                "--planner", "expert", "--data", str(data), "--alfred", str(ALFRED / "sample"),
                                "--layouts", str(ALFRED / "layouts"), "--splits", SPLITS, "--max-samples", str(n),
                                "--out", str(work), "--run-id", "r", "--no-progress", "-q"]))
            rows = len(pd.read_parquet(work / "r" / "samples"))
            shutil.rmtree(work)
        # the least of the repeats (as timeit takes it): on a shared VM a run is only ever slowed, and the marginal
        # is a difference of two such figures (a median let it swing 230-325 between runs of one commit)
        out["one" if n else "all"] = {"episodes": rows, "cpu_s": sorted(cpus), "cpu_s_median": sorted(cpus)[len(cpus) // 2],
                                      "cpu_s_min": min(cpus)}
    one, every = out["one"], out["all"]
    marginal = (every["cpu_s_min"] - one["cpu_s_min"]) / (every["episodes"] - one["episodes"])
    out["fixed_cpu_s"] = round(one["cpu_s_min"], 3)
    out["marginal_episodes_per_cpu_s"] = round(1 / marginal, 1)
    return out


def raw_env(data: Path, dialect: str, repeats: int) -> dict:
    """TextEnv alone: every episode reset and stepped along the expert agent's commands (made once, not timed)."""
    import pandas as pd
    from roblm.dataset.samples import World
    from roblm.env.text_env import EnvOptions, make
    from roblm.planners.agents.base import History
    from roblm.planners.agents.expert import ExpertAgent
    from roblm.eval.config import EvalConfig
    rows = [r for s in SPLITS.split(",") for r in pd.read_parquet(data / f"{s}.parquet").to_dict("records")]
    world = World(str(ALFRED / "sample"), str(ALFRED / "layouts"), str(data), tuple(SPLITS.split(",")))
    cfg = EvalConfig(data=str(data), alfred=str(ALFRED / "sample"), layouts=str(ALFRED / "layouts"), planner="expert",
                     loop="step", dialect=dialect, splits=tuple(SPLITS.split(",")))
    env = make(world, rows, EnvOptions(dialect=dialect, reach=cfg.reach, max_steps=cfg.max_steps))
    expert = ExpertAgent(cfg, world)
    commands = []
    for i, r in enumerate(rows):
        env.reset(options={"episode": i})
        h = History(env.unwrapped.episode.key, dialect, r["goal"], [], plan=r["plan"])
        commands.append(expert._commands(h))
    best = None
    for _ in range(repeats):
        t0, steps = time.process_time(), 0
        for i, cmds in enumerate(commands):
            env.reset(options={"episode": i})
            for c in cmds:
                steps += 1
                if any(env.step(c)[2:4]):
                    break
        cpu = time.process_time() - t0
        best = cpu if best is None else min(best, cpu)
    return {"episodes": len(rows), "steps": steps, "cpu_s": round(best, 3),
            "episodes_per_cpu_s": round(len(rows) / best, 1)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dialect", default="alfworld", choices=("alfworld", "roblm"))
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--data", default="", help="the sample prepared (default: roblm prepare of it, here)")
    a = ap.parse_args()
    data = Path(a.data) if a.data else Path(tempfile.mkdtemp(prefix="step_loop-data-"))
    if not a.data:
        from roblm.dataset.prepare import PrepareOptions, prepare
        prepare(PrepareOptions(str(ALFRED / "sample"), str(ALFRED / "layouts"), str(data), progress=False))
    result = {"dialect": a.dialect, "splits": SPLITS, "loop": loop_runs(data, a.dialect, a.repeats),
              "raw_env": raw_env(data, a.dialect, a.repeats)}
    save(f"step_loop_{a.dialect}", result)
    loop, env = result["loop"], result["raw_env"]
    print(f"[{a.dialect}] jobs/eval.py --local: fixed {loop['fixed_cpu_s']} CPU-s, marginal "
          f"{loop['marginal_episodes_per_cpu_s']} episodes/CPU-s ({loop['all']['episodes']} episodes); raw env "
          f"{env['episodes_per_cpu_s']} episodes/CPU-s ({env['steps']} steps)")


if __name__ == "__main__":
    main()
