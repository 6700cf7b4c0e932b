"""Distributed evaluation: the per-shard work without Ray, then a real local Ray head: job submission,
an actor killed mid-run, and a driver killed mid-run then resumed."""
import json
import os
import shutil
import signal
import socket
import subprocess
import tempfile
import sys
import threading
import time
from pathlib import Path

import pandas as pd
import pytest

from roblm.eval.config import EvalConfig, git_commit
from roblm.eval.execute import run_local
from roblm.eval.run import plan_shards, process_shard
from roblm.eval.workers import PlannerWorker, SimulationWorker
from tests.conftest import LAYOUTS, SAMPLE

ROOT = Path(__file__).resolve().parents[2]
VOLATILE = ["gen_seconds", "sim_seconds", "shard_seconds", "seconds", "run_id", "traceback"]
KEY = ["split", "trial_id", "annotation", "sample"]


def cfg_for(prepared, checkpoint=None, planner="roblm", **kw):
    return EvalConfig(data=str(prepared), alfred=str(SAMPLE), layouts=str(LAYOUTS), planner=planner,
                      checkpoint=str(checkpoint) if checkpoint else None, shard_size=kw.pop("shard_size", 8), **kw)


def stable(df: pd.DataFrame) -> pd.DataFrame:
    df = df.drop(columns=[c for c in VOLATILE if c in df]).sort_values(KEY).reset_index(drop=True)
    return df.astype(str)


def seen(df: pd.DataFrame) -> pd.DataFrame:
    """A run's valid_seen rows: what the fault tests run (half the samples, the same shards' worth of faults)."""
    return df[df.split == "valid_seen"]


def rows_of(run_dir: Path) -> pd.DataFrame:
    return pd.concat([pd.read_parquet(f) for f in sorted((run_dir / "samples").glob("*.parquet"))], ignore_index=True)


def test_workers_on_one_batch_without_ray(prepared_sample, tiny_checkpoint):
    cfg = cfg_for(prepared_sample, tiny_checkpoint)
    name, rows = plan_shards(cfg)[0]
    gen, sim = PlannerWorker(cfg, threads=2), SimulationWorker(cfg)
    out = process_shard(rows, cfg, gen, sim)
    assert name == "valid_seen-0000" and len(out) == len(rows) == 8
    assert all(r["error"] is None for r in out)
    assert {"generated", "parsed", "action_acc", "success", "subtask", "sim_steps"} <= set(out[0])
    ecfg = cfg_for(prepared_sample, planner="expert")
    expert = process_shard(rows, ecfg, None, SimulationWorker(ecfg, sim.world))   # the expert plans inside the simulator
    assert all(r["success"] and r["full_acc"] for r in expert)


def test_simulator_side_starts_without_torch_or_the_archive(prepared_sample, tmp_path):
    """Simulator actors and shard tasks import no torch, and read prepare's trajectories, not ALFRED's files."""
    code = ("import sys; from roblm.eval.workers import SimulationWorker; from roblm.eval.config import EvalConfig; "
            f"w = SimulationWorker(EvalConfig(data={str(prepared_sample)!r}, alfred=None, planner='expert', "
            f"layouts={str(LAYOUTS)!r})); "
            "print(len(w.world.trajectories), 'torch' in sys.modules, 'transformers' in sys.modules)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.split() == ["28", "False", "False"]


def test_local_run_rows_metrics_and_resume_noop(prepared_sample, tiny_checkpoint, tmp_path):
    cfg = cfg_for(prepared_sample, tiny_checkpoint)
    info = run_local(cfg, tmp_path, "r1")
    df = rows_of(info.out)
    assert len(df) == 84 and df.groupby(KEY).size().max() == 1          # count in = count out, no duplicates
    assert set(df.columns) >= {"run_id", "git_commit", "config_hash", "seed", "planner", "generated", "parsed_plan",
                               "sim_steps", "action_acc", "argument_acc", "full_acc", "subtask", "success",
                               "goal_fraction", "gen_seconds", "error_kind"}
    m = pd.read_parquet(info.out / "metrics.parquet")
    assert m.n.sum() == 84 and set(m.split) == {"valid_seen", "valid_unseen"} and len(m) == 14
    pd.testing.assert_frame_equal(info.metrics, m)   # what the run returns is what it wrote
    mtimes = {p.name: p.stat().st_mtime_ns for p in (info.out / "samples").glob("*.parquet")}
    again = run_local(cfg, tmp_path, "r1", resume=True)
    assert again.shards == [] and mtimes == {p.name: p.stat().st_mtime_ns for p in (info.out / "samples").glob("*.parquet")}
    with pytest.raises(ValueError, match="--resume"):
        run_local(cfg, tmp_path, "r1")
    with pytest.raises(ValueError, match="another configuration"):
        run_local(cfg_for(prepared_sample, tiny_checkpoint, decoding="sample"), tmp_path, "r1", resume=True)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def ray_head(tmp_path_factory):
    if shutil.which("ray") is None:
        pytest.skip("the ray command is not installed")
    import secrets
    port, dash = _free_port(), _free_port()
    # a short folder: Ray's socket paths under it must stay within AF_UNIX's 107 bytes (pytest-xdist's per-worker
    # temporary folders are longer)
    tmp = Path(tempfile.mkdtemp(prefix="roblm-ray-", dir="/tmp"))
    # Ray >= 2.61 starts clusters with token authentication: this cluster's own token, for every client here.
    token = tmp / "auth_token"
    token.write_text(secrets.token_hex(32))
    token.chmod(0o600)
    saved = os.environ.get("RAY_AUTH_TOKEN_PATH")
    os.environ["RAY_AUTH_TOKEN_PATH"] = str(token)   # for ray.init in this process
    env = {**os.environ, "RAY_TMPDIR": str(tmp)}
    try:   # a head that failed half-way is stopped too
        subprocess.run(["ray", "start", "--head", f"--port={port}", "--dashboard-host=127.0.0.1",
                        f"--dashboard-port={dash}", "--num-cpus=2", "--include-dashboard=true", "--disable-usage-stats",
                        # one fake GPU: a resource Ray schedules by, for the GPU-request tests (nothing runs on it)
                        "--num-gpus=1", f"--temp-dir={tmp}"], check=True, capture_output=True, env=env)
        yield {"gcs": f"127.0.0.1:{port}", "dashboard": f"http://127.0.0.1:{dash}", "env": env}
    finally:
        subprocess.run(["ray", "stop", "--force"], capture_output=True, env=env)
        shutil.rmtree(tmp, ignore_errors=True)
        if saved is None:
            os.environ.pop("RAY_AUTH_TOKEN_PATH", None)
        else:
            os.environ["RAY_AUTH_TOKEN_PATH"] = saved


def submit(cmd: list[str], env: dict) -> subprocess.CompletedProcess:
    """`ray job submit ...`, again while the head's job agent is not up (a few seconds after `ray start`, a minute
    on a busy machine)."""
    for _ in range(120):
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=env)
        if "No available agent" not in r.stdout + r.stderr:
            return r
        time.sleep(2)
    return r


def _eval_args(prepared, checkpoint, out, run_id, extra=()):
    return ["--data", str(prepared), "--alfred", str(SAMPLE), "--layouts", str(LAYOUTS), "--planner", "roblm",
            "--checkpoint", str(checkpoint), "--shard-size", "8", "--out", str(out), "--run-id", run_id, *extra]


def test_ray_job_submit(ray_head, prepared_sample, tiny_checkpoint, tiny_reference, tmp_path):
    cmd = ["ray", "job", "submit", "--address", ray_head["dashboard"], "--working-dir", str(ROOT),
           "--runtime-env-json", json.dumps({"excludes": [".git/", "results/", "benchmarks/results/"],
                                             "env_vars": {"ROBLM_GIT_COMMIT": git_commit()}}), "--",
           "python", "jobs/eval.py", *_eval_args(prepared_sample, tiny_checkpoint, tmp_path, "job")]
    r = submit(cmd, ray_head["env"])
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    df = rows_of(tmp_path / "job")
    assert len(df) == 84 and df.groupby(KEY).size().max() == 1 and df.error.isna().all()
    # Greedy decoding is deterministic: the cluster's rows equal the in-process ones.
    pd.testing.assert_frame_equal(stable(df).drop(columns=["config_hash"]),
                                  stable(rows_of(tiny_reference)).drop(columns=["config_hash"]))
    summary = json.loads((tmp_path / "job" / "summary.json").read_text())
    assert summary["rows"] == 84


def test_killed_simulator_actor_changes_nothing(ray_head, prepared_sample, tiny_checkpoint, tiny_reference, tmp_path):
    import ray
    from roblm.eval.ray_runner import RayOptions, run_ray
    cfg = cfg_for(prepared_sample, tiny_checkpoint, shard_size=4, splits=("valid_seen",))
    ray.init(address=ray_head["gcs"], log_to_driver=False)
    try:
        killed = []

        def killer():
            samples = tmp_path / "faulty" / "samples"
            deadline = time.time() + 300
            while time.time() < deadline and not killed:
                if samples.is_dir() and any(samples.glob("*.parquet")):
                    actor = ray.get_actor("roblm-sim-faulty-0")
                    ray.kill(actor, no_restart=False)   # Ray restarts it; its in-flight calls are retried
                    killed.append(time.time())
                time.sleep(0.05)
        t = threading.Thread(target=killer)
        t.start()
        # the generation actor asks for the head's one (fake) GPU: one actor fits it and runs
        info = run_ray(cfg, tmp_path, "faulty", progress=False,
                       plan=RayOptions(1, 1, generation_threads=2, gpus_per_actor=1.0, cpus_per_planner_actor=0.5))
        t.join()
    finally:
        ray.shutdown()
    assert killed, "the simulator actor was never killed"
    faulty, reference = rows_of(info.out), seen(rows_of(tiny_reference))
    assert len(faulty) == len(reference) == 42 and faulty.groupby(KEY).size().max() == 1
    pd.testing.assert_frame_equal(stable(faulty).drop(columns=["config_hash"]),
                                  stable(reference).drop(columns=["config_hash"]))


def test_resume_after_killed_driver(ray_head, prepared_sample, tiny_checkpoint, tmp_path):
    env = {**ray_head["env"], "RAY_ADDRESS": ray_head["gcs"], "PYTHONUNBUFFERED": "1"}
    args = [sys.executable, str(ROOT / "jobs" / "eval.py"), *_eval_args(prepared_sample, tiny_checkpoint, tmp_path, "kill",
                                                                       ["--shard-size", "4", "--splits", "valid_seen"])]
    p = subprocess.Popen(args, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True)
    samples = tmp_path / "kill" / "samples"
    deadline = time.time() + 300
    while time.time() < deadline and len(list(samples.glob("*.parquet"))) < 3 and p.poll() is None:
        time.sleep(0.05)
    os.killpg(p.pid, signal.SIGKILL)
    p.wait()
    before = {f.name: f.stat().st_mtime_ns for f in samples.glob("*.parquet")}
    total = len(plan_shards(cfg_for(prepared_sample, tiny_checkpoint, shard_size=4, splits=("valid_seen",))))
    assert 3 <= len(before) < total, f"driver was not killed mid-run ({len(before)} of {total} shards done)"
    r = subprocess.run(args + ["--resume"], env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout[-3000:]
    summary = json.loads(r.stdout[r.stdout.index("{"):])
    assert summary["shards_run"] == total - len(before)       # only the missing shards ran
    after = {f.name: f.stat().st_mtime_ns for f in samples.glob("*.parquet")}
    assert all(after[k] == v for k, v in before.items())     # finished shards untouched
    df = rows_of(tmp_path / "kill")
    assert len(df) == 42 and df.groupby(KEY).size().max() == 1


def test_fast_downward_runs_in_its_own_actor_pool(ray_head, prepared_sample, tmp_path):
    """FD solves in planner actors of its own (not in the simulator actors); the rows equal the in-process run's."""
    import ray
    from roblm.eval.ray_runner import ActorsNotStarted, RayOptions, run_ray
    cfg = cfg_for(prepared_sample, planner="fd", splits=("valid_seen",), shard_size=4, max_samples=12)
    local = run_local(cfg, tmp_path, "local")
    ray.init(address=ray_head["gcs"], log_to_driver=False)
    try:
        info = run_ray(cfg, tmp_path, "ray", plan=RayOptions(planner_actors=1, simulator_actors=1), progress=False)
        # asking for more than the head's 2 CPUs stops the run with the resources named, it does not hang
        with pytest.raises(ActorsNotStarted, match=r"not ready within 2 s: asked for 2 planner actor\(s\)"):
            run_ray(cfg, tmp_path, "too-many", plan=RayOptions(planner_actors=2, simulator_actors=1,
                                                             actor_start_timeout=2), progress=False)
    finally:
        ray.shutdown()
    df = rows_of(info.out)
    assert len(df) == len(rows_of(local.out)) and (df.fd_status == "solved").all() and df.success.all()
    pd.testing.assert_frame_equal(stable(df).drop(columns=["config_hash"]),
                                  stable(rows_of(local.out)).drop(columns=["config_hash"]))


def test_generation_actors_ask_for_the_gpus_stated(ray_head, prepared_sample, tiny_checkpoint, tmp_path):
    """--gpus-per-actor is each generation actor's request, whatever the cluster holds: more actors than the
    head's one (fake) GPU stop the job within the time-out, naming what was asked and what the cluster has (one
    actor on that GPU runs: test_killed_simulator_actor_changes_nothing); a sweep of two stops the same way, in one
    line (before issue 35's fix, Ray's GetTimeoutError came through the sweep as a traceback)."""
    import ray
    from roblm.eval.ray_runner import ActorsNotStarted, RayOptions, RunEntry, run_ray, schedule
    plan = RayOptions(planner_actors=2, simulator_actors=1, gpus_per_actor=1.0, cpus_per_planner_actor=0.5,
                      actor_start_timeout=2)
    says = r"not ready within 2 s: asked for 2 planner actor\(s\) x \{'num_cpus': 0.5, 'num_gpus': 1.0\}.*'GPU': 1.0"
    cfg = cfg_for(prepared_sample, tiny_checkpoint, splits=("valid_seen",), max_samples=8)
    entries = [RunEntry(cfg_for(prepared_sample, tiny_checkpoint, splits=("valid_seen",), max_samples=4, seed=s),
                        f"s{s}", {"seed": s}) for s in (0, 1)]
    ray.init(address=ray_head["gcs"], log_to_driver=False)
    try:
        t0 = time.time()
        with pytest.raises(ActorsNotStarted, match=says):
            run_ray(cfg, tmp_path, "two-gpus", progress=False, plan=plan)
        with pytest.raises(ActorsNotStarted, match=says):
            schedule(entries, tmp_path, False, plan, "impossible", progress=False)
        assert time.time() - t0 < 60
    finally:
        ray.shutdown()


def test_feasible_candidates_and_replans_are_simulated_across_simulator_actors(ray_head, prepared_sample,
                                                                              tiny_checkpoint, tmp_path):
    """--select feasible --replan on Ray: shards (each with its samples' N candidates) go to two simulator actors,
    each replan (with --greedy-first, each batch of more candidates) back to the generation actor; the rows equal
    the in-process run's (the sampler is seeded per call). Both settings of --greedy-first in one job, on one set
    of actors (a sweep of two)."""
    import ray
    from roblm.eval.ray_runner import RayOptions, RunEntry, schedule
    cfgs = {g: cfg_for(prepared_sample, tiny_checkpoint, splits=("valid_seen",), shard_size=4, decoding="sample",
                       num_samples=4, select="feasible", replan=1, constrained=True, greedy_first=g)
            for g in (False, True)}
    local = {g: run_local(c, tmp_path / "local", f"g{int(g)}") for g, c in cfgs.items()}
    ray.init(address=ray_head["gcs"], log_to_driver=False)
    try:
        # the head's 2 CPUs hold the two simulator actors; the generation actor asks for none here
        infos = schedule([RunEntry(c, f"g{int(g)}", {"greedy_first": g}) for g, c in cfgs.items()], tmp_path / "ray",
                         plan=RayOptions(planner_actors=1, simulator_actors=2, cpus_per_planner_actor=0,
                                         actor_start_timeout=120), name="feasible", progress=False)
    finally:
        ray.shutdown()
    timing = ["config_hash", "select_seconds", "replan_seconds"]
    for (greedy_first, lrun), info in zip(local.items(), infos):
        df = rows_of(info.out)
        assert len(df) == len(rows_of(lrun.out)) and df.error.isna().all()
        # greedy first: 1 candidate where the greedy plan executes, else all 4
        assert ((df.candidates.isin([1, 4]).all() and (df.candidates == 4).any()) if greedy_first
                else (df.candidates == 4).all())
        pd.testing.assert_frame_equal(stable(df).drop(columns=timing), stable(rows_of(lrun.out)).drop(columns=timing))
        assert (df.n_replans > 0).any()


def test_a_planner_class_from_outside_runs_on_ray_with_one_row_per_sample(ray_head, prepared_sample, tmp_path):
    """A package roblm has never seen, shipped to the job (and its actors) with Ray's py_modules; a planner that
    answers too few for some batches still yields one row per sample."""
    from tests.planners.test_external import PACKAGE
    pkg = tmp_path / "site" / "myplanners"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "planners.py").write_text(PACKAGE)
    runtime = {"excludes": [".git/", "results/", "benchmarks/results/", ".venv/", ".venv-ci/"], "py_modules": [str(pkg)],
               "env_vars": {"ROBLM_GIT_COMMIT": git_commit()}}
    cmd = ["ray", "job", "submit", "--address", ray_head["dashboard"], "--working-dir", str(ROOT),
           "--runtime-env-json", json.dumps(runtime), "--", "python", "jobs/eval.py", "--data", str(prepared_sample),
           "--alfred", str(SAMPLE), "--layouts", str(LAYOUTS), "--planner", "myplanners.planners:TooFew",
           "--shard-size", "8", "--out", str(tmp_path), "--run-id", "user", "--max-error-rate", "1"]
    r = submit(cmd, ray_head["env"])
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    df = rows_of(tmp_path / "user")
    assert len(df) == 84 and df.groupby(KEY).size().max() == 1
    assert df[df.split == "valid_seen"].error.isna().all() and df[df.split == "valid_seen"].success.mean() > 0.95
    unseen = df[df.split == "valid_unseen"]
    assert (unseen.error_kind == "PlannerAnswer").all() and unseen.error.str.contains("TooFew").all()


def test_kept_actors_serve_the_next_job_and_exit_when_idle(ray_head, prepared_sample, tiny_checkpoint, tmp_path):
    """--keep-actors: the first job leaves its planner and simulator actors (detached, named by what they
    loaded); the next job with the same checkpoint and data reuses both (no loading) and its rows are the same;
    with nothing calling them they exit."""
    import ray
    env = {**ray_head["env"], "RAY_ADDRESS": ray_head["gcs"]}
    job = lambda run_id, *extra: subprocess.run(   # noqa: E731
        [sys.executable, str(ROOT / "jobs" / "eval.py"), *_eval_args(prepared_sample, tiny_checkpoint, tmp_path, run_id,
                                                                     ["--splits", "valid_seen", "--keep-actors", "0.25",
                                                                      *extra]), "--no-progress"],
        env=env, capture_output=True, text=True, timeout=600)
    cold = job("cold")
    assert cold.returncode == 0, cold.stderr[-3000:]
    warm = job("warm")
    assert warm.returncode == 0, warm.stderr[-3000:]
    t_cold, t_warm = json.loads(cold.stdout)["timings"], json.loads(warm.stdout)["timings"]
    assert t_cold["reused_actors"] == 0 and t_warm["reused_actors"] == t_warm["kept_actors"] == 2
    assert t_warm["first_shard_s"] is not None and t_cold["first_shard_s"] is not None
    pd.testing.assert_frame_equal(stable(rows_of(tmp_path / "cold")), stable(rows_of(tmp_path / "warm")))
    # another decoding of the same checkpoint reuses the same actors (a new worker beside the loaded model); its
    # --keep-actors (3 s) is what the reused actors now keep: with nothing calling them they exit
    other = job("constrained", "--constrained", "--keep-actors", "0.05")
    assert other.returncode == 0 and json.loads(other.stdout)["timings"]["reused_actors"] == 2, other.stderr[-2000:]
    ray.init(address=ray_head["gcs"], log_to_driver=False, namespace="roblm-warm")
    try:
        deadline = time.time() + 60
        names = lambda: [a["name"] for a in ray.util.list_named_actors(all_namespaces=True)   # noqa: E731
                         if a["namespace"] == "roblm-warm"]
        while names() and time.time() < deadline:
            time.sleep(0.5)
        assert names() == [], "kept actors did not exit when idle"
    finally:
        ray.shutdown()
    # without a running cluster the option is refused before any work
    bad = subprocess.run([sys.executable, str(ROOT / "jobs" / "eval.py"), "--keep-actors", "5", "--local"],
                         capture_output=True, text=True, env={k: v for k, v in env.items() if k != "RAY_ADDRESS"})
    assert bad.returncode == 2 and "--keep-actors" in bad.stderr


