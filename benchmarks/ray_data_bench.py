"""Ray Data against roblm's shard scheduler (roblm.eval.ray_runner), on the same work in one run on this machine:
throughput, peak memory, a simulator actor killed mid-run, and the modes that go back and forth between planner
and simulator (replanning, greedy first). Writes benchmarks/results/ray_data.json; docs/design.md has the choice.

    python benchmarks/ray_data_bench.py       # ROBLM_DATA / ROBLM_CHECKPOINT, else results/bench/{data,model-none}

Ray Data's pipeline (built here only, for the comparison): the shards as a dataset of one item each, then
`map_batches` with an actor pool of planners (a PlannerWorker per actor) and one of simulators (a
SimulationWorker per actor), streaming to Parquet with `write_parquet`. A stage of `map_batches` hands its output
to the next and never back, so replanning and greedy first, which call the planner again after the simulator has
executed, run as one fused stage: a planner and a simulator in each actor. Every variant runs in a process of its
own (its peak memory its own) on a local Ray of 3 logical CPUs: a planner actor, a simulator actor, and the
driver's shard tasks or Ray Data's operators between them, as `make demo` runs."""
from __future__ import annotations

import importlib.util
import json
import os
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchmarks.common import ALFRED, ROOT, save  # noqa: E402
from benchmarks.sweep_bench import CKPT, DATA, KEY, ensure_inputs, stable  # noqa: E402

WORK = ROOT / "results" / "bench" / "ray_data"
MODES = {   # name: (options as on the command line, Ray Data's form of it)
    "greedy": ([], "stages"),
    "feasible8": (["--decoding", "sample", "--candidates", "8", "--select", "feasible", "--constrained"], "stages"),
    "replan2": (["--constrained", "--replan", "2"], "fused"),
    "greedy_first8": (["--decoding", "sample", "--candidates", "8", "--select", "feasible", "--greedy-first",
                       "--constrained"], "fused"),
}
NUM_CPUS = 3


def config(mode: str):
    """The configuration jobs/eval.py makes of the mode's command line."""
    spec = importlib.util.spec_from_file_location("eval_job", ROOT / "jobs" / "eval.py")
    job = sys.modules["eval_job"] = importlib.util.module_from_spec(spec)   # its dataclasses look their module up
    spec.loader.exec_module(job)
    from roblm.eval.options import parse
    args = job.build_parser().parse_args(["--data", str(DATA), "--alfred", str(ALFRED), "--checkpoint", str(CKPT),
                                          "--splits", "valid_seen", *MODES[mode][0]])
    return parse(vars(args), "ray_data_bench").config


class PlanStage:
    """Ray Data's planner stage: a shard's rows in, the rows and their Planned out."""

    def __init__(self, cfg):
        from roblm.eval.workers import PlannerWorker
        self.worker = PlannerWorker(cfg, 1)

    def __call__(self, batch: dict) -> dict:
        import pickle
        out = []
        for blob in batch["rows"]:
            rows = json.loads(blob)
            out.append(pickle.dumps((rows, self.worker.plan(rows))))
        return {"planned": out}


class SimStage:
    """Ray Data's simulator stage: selection (--select feasible) and scoring, the shard's rows out as Parquet
    rows; `fused`: the planner in this actor too, the shard's whole loop (roblm.eval.run.process_shard) here."""

    def __init__(self, cfg, fused: bool = False, commit: str = ""):
        from roblm.eval.workers import PlannerWorker, SimulationWorker
        self.cfg, self.sim, self.commit, self.hash = cfg, SimulationWorker(cfg), commit, cfg.hash()
        self.planner = PlannerWorker(cfg, 1) if fused else None

    def __call__(self, batch: dict):
        import pickle
        import pyarrow as pa
        from roblm.eval.candidates import select
        from roblm.eval.rows import sample_table
        from roblm.eval.run import process_shard
        from roblm.sim.failures import row_class
        tables = []
        for blob in batch["planned" if self.planner is None else "rows"]:
            if self.planner is not None:
                result = process_shard(json.loads(blob), self.cfg, self.planner, self.sim)
            else:
                rows, planned = pickle.loads(blob)
                if self.cfg.select == "feasible":
                    planned = select(rows, planned, self.cfg, None, self.sim)
                result = self.sim.score(rows, planned)
                for r in result:   # as process_shard sets it
                    r["failure_class"] = row_class(r)
            for r in result:   # as write_shard sets them
                r.update(run_id="ray_data", git_commit=self.commit, config_hash=self.hash, seed=self.cfg.seed)
            tables.append(sample_table(result))
        return pa.concat_tables(tables)


def killer(match: str, after_s: float, log: dict) -> threading.Thread:
    """`after_s` seconds from now, the process of the first Ray worker whose title (`ray::<class>...`) holds
    `match` is killed (SIGKILL, as a crash would end it); Ray restarts the actor or gives its calls up."""
    def run():
        import signal
        time.sleep(after_s)
        for proc in Path("/proc").iterdir():
            try:
                title = (proc / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
            except OSError:
                continue
            if title.startswith("ray::") and match in title:
                os.kill(int(proc.name), signal.SIGKILL)
                log["killed"] = title.strip()[:80]
                return
        log["killed"] = None
    t = threading.Thread(target=run, daemon=True)
    t.start()
    return t


def run_variant(variant: str, mode: str, kill_after: float) -> dict:
    """One variant in this process: `scheduler` (run_ray) or `ray_data`; the sample rows under WORK."""
    import ray
    from roblm.eval.config import git_commit
    from roblm.eval.ray_runner import RayOptions, run_ray
    from roblm.eval.run import plan_shards
    from roblm.eval.workers import peak_rss_mb
    cfg = config(mode)
    out = WORK / f"{variant}-{mode}{'-kill' if kill_after else ''}"
    shutil.rmtree(out, ignore_errors=True)
    t0 = time.perf_counter()
    ray.init(num_cpus=NUM_CPUS, include_dashboard=False, log_to_driver=False)
    t_init, log = time.perf_counter() - t0, {}
    if variant.startswith("scheduler"):   # scheduler4: 4 shards in flight instead of 2
        if kill_after:
            killer("SimulationWorker", kill_after, log)
        plan = RayOptions(1, 1, max_in_flight=4 if variant == "scheduler4" else 2)
        info = run_ray(cfg, out.parent, out.name, plan=plan, progress=False)
        rows, first = info.summary["rows"], info.timings["first_shard_s"]
    else:
        import ray.data
        ctx = ray.data.DataContext.get_current()
        ctx.enable_progress_bars = False
        shards = [{"shard": name, "rows": json.dumps(rows, default=str)} for name, rows in plan_shards(cfg)]
        ds = ray.data.from_items(shards, override_num_blocks=len(shards))
        fused = MODES[mode][1] == "fused"
        if not fused:
            ds = ds.map_batches(PlanStage, fn_constructor_args=(cfg,), batch_size=1, concurrency=1, num_cpus=1)
        ds = ds.map_batches(SimStage, fn_constructor_args=(cfg, fused, git_commit()), batch_size=1, concurrency=1, num_cpus=1,
                            batch_format="default")
        if kill_after:
            killer("SimStage", kill_after, log)
        ds.write_parquet(str(out / "samples"))
        rows, first = len(stable(out)), None
    seconds = time.perf_counter() - t0
    memory = {"driver": peak_rss_mb()}
    ray.shutdown()
    import pandas as pd
    keys = pd.read_parquet(out / "samples", columns=KEY)
    duplicates = int(keys.duplicated().sum())
    return {"variant": variant, "mode": mode, "rows": rows, "seconds": round(seconds, 1),
            "ray_init_s": round(t_init, 2), "rows_per_s": round(rows / seconds, 2), "first_shard_s": first,
            "driver_peak_rss_mb": memory["driver"], "duplicate_rows": duplicates, **({"killed": log.get("killed")} if kill_after else {})}


def in_process(variant: str, mode: str, kill_after: float = 0.0) -> dict:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "PATH": f"{Path(sys.executable).parent}:{os.environ['PATH']}"}
    r = subprocess.run([sys.executable, __file__, "one", variant, mode, str(kill_after)], cwd=ROOT, env=env,
                       capture_output=True, text=True)
    if r.returncode != 0:
        return {"variant": variant, "mode": mode, "error": r.stderr[-1500:]}
    return json.loads(r.stdout.strip().splitlines()[-1])


def main() -> None:
    if sys.argv[1:2] == ["one"]:
        print(json.dumps(run_variant(sys.argv[2], sys.argv[3], float(sys.argv[4]))))
        return
    ensure_inputs()
    WORK.mkdir(parents=True, exist_ok=True)
    results: dict = {}
    for mode in MODES:
        for variant in ("scheduler", "ray_data", "scheduler4"):
            results[f"{variant}/{mode}"] = r = in_process(variant, mode)
            print(r, flush=True)
        for other in ("ray_data", "scheduler4"):
            if "error" not in results[f"{other}/{mode}"]:
                same = stable(WORK / f"scheduler-{mode}").equals(stable(WORK / f"{other}-{mode}"))
                results[f"{other}/{mode}"]["rows_identical"] = bool(same)
    for variant in ("scheduler", "ray_data"):   # a simulator actor killed 12 s into the greedy run
        results[f"{variant}/greedy-kill"] = r = in_process(variant, "greedy", 12.0)
        print(r, flush=True)
    save("ray_data", {"split": "valid_seen", "checkpoint": str(CKPT), "num_cpus": NUM_CPUS,
                      "actors": {"planner": 1, "simulator": 1}, "runs": results})


if __name__ == "__main__":
    main()
