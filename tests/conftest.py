"""Shared fixtures: the ALFRED sample in ../shared/alfred (or ROBLM_ALFRED)."""
from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

# tests check behaviour, not timings: a property test beside the Ray tests (niced) draws its inputs slowly, which is
# no failure of the code under test
settings.register_profile("roblm", deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("roblm")

# resolved here: a Ray job runs in a copy of the working dir, where a relative path means nothing
ALFRED = Path(os.environ.get("ROBLM_ALFRED", Path(__file__).resolve().parents[1].parent / "shared" / "alfred")).resolve()
SAMPLE = ALFRED / "sample"
# Under pytest-xdist (`make test`: two workers on two cores) each worker's torch, and what it starts, keeps to one
# thread: two workers each wanting both cores made training and decoding two to three times slower
# (ROBLM_TEST_THREADS: make test's niced run beside the Ray tests)
TORCH_THREADS = int(os.environ.get("ROBLM_TEST_THREADS") or (1 if os.environ.get("PYTEST_XDIST_WORKER") else 2))
if TORCH_THREADS == 1:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
LAYOUTS = ALFRED / "layouts"
TYPES = ALFRED / "ai2thor_object_types.csv"
# `make test` names one folder for both its phases: the sample prepared and the tiny model trained once, not in each
# pytest process (removed when make test ends)
SHARED = os.environ.get("ROBLM_TEST_SHARED")
PLATE_TRIAL = "valid_seen/pick_cool_then_place_in_recep-Plate-None-Cabinet-7/trial_T20190907_231206_512424"


# The modules with tests that start or reach Ray clusters. Those tests (marked `ray`, or using a cluster fixture) never
# run two at once: a cluster's `ray stop --force` ends every Ray process on the machine, and a driver whose cluster is
# gone exits; beside other tests their clusters wait on actors twice as long. `make test` runs them first, alone
# (`-m ray`), then everything else (`-m "not ray"`, these modules' other tests too) on two workers.
RAY_MODULES = ("tests/eval/test_ray_runner.py", "tests/eval/test_sweep.py", "tests/eval/test_multinode.py")
CLUSTER_FIXTURES = {"ray_head", "two_node_cluster"}


@pytest.hookimpl(tryfirst=True)   # before `-m` selects by marker
def pytest_collection_modifyitems(config, items):
    """Tests on a Ray cluster marked `ray`; under `pytest -n N --dist loadgroup` they form one group, and every
    module's other tests a group of the module (its module fixtures, a trained model, a served one, built once, in
    one worker)."""
    root = Path(__file__).resolve().parents[1]
    for item in items:
        path = Path(str(item.fspath)).resolve().relative_to(root).as_posix()
        if CLUSTER_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.ray)
        ray = item.get_closest_marker("ray") is not None
        if ray and path not in RAY_MODULES:
            raise pytest.UsageError(f"{item.nodeid} needs a Ray cluster: put it in one of {RAY_MODULES} (make test "
                                    "runs those modules' ray tests alone)")
        item.add_marker(pytest.mark.xdist_group("ray" if ray else path))


def pytest_configure(config):
    if not SAMPLE.is_dir():
        raise pytest.UsageError(f"ALFRED sample not found at {SAMPLE}: set ROBLM_ALFRED to the shared alfred folder")


@pytest.fixture(scope="session")
def trajectories():
    from roblm.alfred.trajectories import iter_trajectories
    return list(iter_trajectories(SAMPLE, ("train", "valid_seen", "valid_unseen")))


@pytest.fixture(scope="session")
def builder(trajectories):
    from roblm.alfred.scene import SceneBuilder
    return SceneBuilder(LAYOUTS, TYPES, trajectories)


@pytest.fixture(scope="session")
def plate_traj(trajectories):
    return next(t for t in trajectories if t.trial_id == "trial_T20190907_231206_512424")


def built_once(name: str, build, tmp_path_factory) -> Path:
    """A session fixture's folder: built in this session's temporary folder, or where ROBLM_TEST_SHARED names a
    folder, once for every pytest process of one `make test` (the first to come builds it, the others wait)."""
    if not SHARED:
        out = tmp_path_factory.mktemp(name.split("/")[0])
        out = out / name.split("/", 1)[1] if "/" in name else out
        build(out)
        return out
    from filelock import FileLock
    out = Path(SHARED) / name
    with FileLock(str(Path(SHARED) / name.split("/")[0]) + ".lock"):
        if not (out.parent / f".{out.name}.done").exists():
            shutil.rmtree(out, ignore_errors=True)
            (out.parent if "/" in name else out).mkdir(parents=True, exist_ok=True)   # as mktemp leaves them
            build(out)
            (out.parent / f".{out.name}.done").touch()
    return out


@pytest.fixture(scope="session")
def prepared_sample(tmp_path_factory):
    """`roblm prepare` of the sample (all splits)."""
    from roblm.dataset.prepare import PrepareOptions, prepare
    return built_once("prepared", lambda out: prepare(PrepareOptions(str(SAMPLE), str(LAYOUTS), str(out),
                                                                     progress=False)), tmp_path_factory)


@pytest.fixture(scope="session")
def tiny_reference(prepared_sample, tiny_checkpoint, tmp_path_factory):
    """The tiny checkpoint's greedy run over both validation splits in this process (shards of 8): the rows the
    distributed runs of the same configuration must equal (whatever their shard size: only the hash differs)."""
    from roblm.eval.config import EvalConfig
    from roblm.eval.execute import run_local
    cfg = EvalConfig(data=str(prepared_sample), alfred=str(SAMPLE), layouts=str(LAYOUTS), planner="roblm",
                     checkpoint=str(tiny_checkpoint), shard_size=8)
    return run_local(cfg, tmp_path_factory.mktemp("reference"), "reference").out


@pytest.fixture(scope="session")
def tiny_checkpoint(prepared_sample, tmp_path_factory):
    """A tiny no-context RobLM trained for a few seconds on the sample's train split."""
    from roblm.planners.lm.train import TrainOptions, train
    return built_once("ckpt/tiny-none", lambda out: train(TrainOptions(
        str(prepared_sample), str(out), model_config="tiny", vocab_size=500, epochs=3, lr=3e-3, batch_size=8,
        progress=False, threads=TORCH_THREADS)), tmp_path_factory)
