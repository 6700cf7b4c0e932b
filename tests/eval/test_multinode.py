"""A multi-node Ray cluster started with `cluster/local.sh start --workers 2` (a head without CPUs and two worker
nodes, each a raylet with its own CPUs): a worker node stopped mid-run, the job still finishes with the rows of a
clean run, none twice."""
import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd
import pytest

from roblm.eval.run import plan_shards
from tests.eval.test_ray_runner import KEY, ROOT, _eval_args, cfg_for, rows_of, seen, stable

LOCAL_SH = ROOT / "cluster" / "local.sh"


def _free_ports(n: int) -> list[int]:
    socks = [socket.socket() for _ in range(n)]
    for s in socks:
        s.bind(("127.0.0.1", 0))
    ports = [s.getsockname()[1] for s in socks]
    for s in socks:
        s.close()
    return ports


@pytest.fixture
def two_node_cluster():
    if shutil.which("ray") is None:
        pytest.skip("the ray command is not installed")
    port, dash, worker0 = _free_ports(3)
    tmp = Path(tempfile.mkdtemp(prefix="ray-", dir="/tmp"))   # short: Ray's socket paths must fit in 107 bytes
    env = {**os.environ, "RAY_PORT": str(port), "RAY_DASHBOARD_PORT": str(dash), "RAY_WORKER_PORT0": str(worker0),
           "RAY_WORKER_CPUS": "2", "RAY_AUTH_TOKEN_PATH": str(tmp / "auth_token"), "RAY_TMPDIR": str(tmp),
           # the head notices a lost node within seconds (Ray's defaults: 3 s checks, 5 misses of 10 s each)
           "RAY_health_check_period_ms": "1000", "RAY_health_check_timeout_ms": "1000",
           "RAY_health_check_failure_threshold": "3"}
    env.pop("RAY_ADDRESS", None)
    try:
        r = subprocess.run(["bash", str(LOCAL_SH), "start", "--workers", "2"], env=env, capture_output=True,
                           text=True, timeout=300)
        assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]   # (a half-started cluster is stopped too)
        yield {"gcs": f"127.0.0.1:{port}", "env": env, "worker_port0": worker0}
    finally:
        subprocess.run(["bash", str(LOCAL_SH), "stop"], env=env, capture_output=True, timeout=120)
        shutil.rmtree(tmp, ignore_errors=True)


# Ray caches the first auth token a process reads: this cluster's own token is used only in subprocesses
_VICTIM = """
import json, sys, ray
from ray.util.state import list_actors
ray.init(address=sys.argv[1], log_to_driver=False)
port0 = int(sys.argv[2])
nodes = {n["NodeID"]: n["NodeManagerPort"] - port0 for n in ray.nodes() if n["Alive"]}
on = [a.node_id for a in list_actors(filters=[("state", "=", "ALIVE")])]
print(json.dumps({"workers": sorted(k for k in nodes.values() if k in (0, 1)),
                  "victim": max((0, 1), key=lambda k: sum(nodes.get(n) == k for n in on))}))
"""
_RESTARTS = """
import sys, ray
from ray.util.state import list_actors
ray.init(address=sys.argv[1], log_to_driver=False)
print(sum(a.num_restarts or 0 for a in list_actors(detail=True, limit=1000)))
"""


def test_job_survives_a_stopped_worker_node(two_node_cluster, prepared_sample, tiny_checkpoint, tiny_reference, tmp_path):
    cl = two_node_cluster
    total = len(plan_shards(cfg_for(prepared_sample, tiny_checkpoint, shard_size=4, splits=("valid_seen",))))
    env = {**cl["env"], "RAY_ADDRESS": cl["gcs"]}
    args = [sys.executable, str(ROOT / "jobs" / "eval.py"),
            *_eval_args(prepared_sample, tiny_checkpoint, tmp_path, "node", ["--shard-size", "4", "--splits", "valid_seen"])]
    ray_py = lambda code, *a: subprocess.run([sys.executable, "-c", code, cl["gcs"], *map(str, a)], env=cl["env"],
                                             capture_output=True, text=True, timeout=120, check=True).stdout
    t0 = time.time()
    job = subprocess.Popen(args, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    samples, victim, done = tmp_path / "node" / "samples", None, 0
    while time.time() - t0 < 300 and job.poll() is None:
        done = len(list(samples.glob("*.parquet"))) if samples.is_dir() else 0
        if done >= 2:
            found = json.loads(ray_py(_VICTIM, cl["worker_port0"]).strip().splitlines()[-1])
            assert found["workers"] == [0, 1]           # two worker nodes (and the head)
            victim = found["victim"]                    # the worker node holding most actors
            subprocess.run(["bash", str(LOCAL_SH), "kill-worker", str(victim)], env=cl["env"], check=True)
            break
        time.sleep(0.05)
    assert victim is not None and done < total, f"no worker node stopped mid-run ({done} of {total} shards)"
    out, _ = job.communicate(timeout=600)
    seconds = time.time() - t0
    assert job.returncode == 0, out[-3000:]
    restarts = int(ray_py(_RESTARTS).strip().splitlines()[-1])
    df, reference = rows_of(tmp_path / "node"), seen(rows_of(tiny_reference))
    assert len(df) == len(reference) == 42 and df.groupby(KEY).size().max() == 1
    pd.testing.assert_frame_equal(stable(df).drop(columns=["config_hash"]),
                                  stable(reference).drop(columns=["config_hash"]))
    assert restarts >= 1
    print(f"\nworker node {victim} stopped after {done} of {total} shards; {len(df)} rows, {seconds:.1f} s, "
          f"{restarts} actor restart(s)")
