"""The cluster files parse and carry what a run needs: Ray's own schema for the `ray up` YAML; for the KubeRay
RayJob, the fields its issue names and an entrypoint that jobs/eval.py's parser accepts; the Dockerfile installs
from the constraints file."""
import importlib.util
import shlex
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
CLUSTER = ROOT / "cluster"


def _eval_parser():
    spec = importlib.util.spec_from_file_location("jobs_eval", ROOT / "jobs" / "eval.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod   # its dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod.build_parser()


def test_ray_up_yaml_passes_rays_schema():
    pytest.importorskip("ray")
    from ray.autoscaler._private.util import prepare_config, validate_config
    cfg = yaml.safe_load((CLUSTER / "ray-cluster.yaml").read_text())
    validate_config(prepare_config(cfg))                  # Ray's defaults filled in, then its schema: raises if broken
    assert cfg["docker"]["image"] and cfg["docker"]["worker_image"]
    commands = " ".join(cfg.get("setup_commands") or [])
    assert "|| true" not in commands and "pip install" not in commands   # the image holds everything, pinned
    assert "--dashboard-host=127.0.0.1" in " ".join(cfg["head_start_ray_commands"])


def test_kuberay_job_carries_deadline_teardown_gpus_and_volumes():
    job = yaml.safe_load((CLUSTER / "kuberay.yaml").read_text())
    assert job["apiVersion"] == "ray.io/v1" and job["kind"] == "RayJob"
    spec = job["spec"]
    assert spec["shutdownAfterJobFinishes"] is True and spec["activeDeadlineSeconds"] > 0
    cluster = spec["rayClusterSpec"]
    head = cluster["headGroupSpec"]
    # the default submission mode submits from a pod inside the cluster: the dashboard must listen there
    assert head["rayStartParams"]["dashboard-host"] == "0.0.0.0" and cluster["authOptions"]["mode"] == "token"
    argv = shlex.split(spec["entrypoint"])
    assert argv[:2] == ["python", "/app/jobs/eval.py"]
    args = _eval_parser().parse_args(argv[2:])            # every option exists, with valid values
    assert Path(args.out).is_absolute() or "://" in args.out
    gpus = sum(g["replicas"] * float(g["rayStartParams"].get("num-gpus", 0)) for g in cluster["workerGroupSpecs"])
    assert args.gpus_per_actor > 0 and gpus >= args.planner_actors * args.gpus_per_actor   # no actor left pending
    for group in [head] + cluster["workerGroupSpecs"]:
        pod = group["template"]["spec"]
        claims = {v["name"] for v in pod["volumes"] if "persistentVolumeClaim" in v}
        for c in pod["containers"]:
            assert c["image"].split(":")[0] == "your-registry/roblm"
            assert {m["name"] for m in c["volumeMounts"]} & claims
            gpu = c["resources"]["limits"].get("nvidia.com/gpu")
            assert (gpu is not None) == ("num-gpus" in group["rayStartParams"])


def test_dockerfile_installs_the_tested_versions():
    text = (CLUSTER / "Dockerfile").read_text()
    assert "ARG BASE=" in text and "ARG TORCH_INDEX=" in text
    assert "-c cluster/constraints.txt" in text and "COPY cluster/constraints.txt" in text
    pins = dict(line.split("==") for line in (CLUSTER / "constraints.txt").read_text().splitlines()
                if "==" in line and not line.startswith("#"))
    assert {"torch", "transformers", "ray", "up-fast-downward", "pyarrow", "pandas"} <= set(pins)


def test_jobs_eval_takes_the_sampling_options_roblm_evaluate_takes(prepared_sample):
    """--top-p, --top-k, --num-beams and --batch-size reach the run's configuration (docs/planners.md names --top-p)."""
    spec = importlib.util.spec_from_file_location("jobs_eval", ROOT / "jobs" / "eval.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    from tests.conftest import LAYOUTS, SAMPLE
    from roblm.eval.options import parse
    config = lambda *a: parse(vars(mod.build_parser().parse_args(  # noqa: E731
        ["--planner", "expert", "--data", str(prepared_sample), "--alfred", str(SAMPLE), "--layouts", str(LAYOUTS),
         "--local", *a])), "jobs/eval.py").config
    c = config("--top-p", "0.5", "--top-k", "3", "--num-beams", "2", "--batch-size", "8")
    assert (c.top_p, c.top_k, c.num_beams, c.batch_size) == (0.5, 3, 2, 8)
    d = config()
    assert (d.top_p, d.top_k, d.num_beams, d.batch_size) == (0.9, 10, 4, 64)
