"""Shared fixtures: the ALFRED sample in ../shared/alfred (or ROBLM_ALFRED)."""
from __future__ import annotations

import os
from pathlib import Path

import pytest

# resolved here: a Ray job runs in a copy of the working dir, where a relative path means nothing
ALFRED = Path(os.environ.get("ROBLM_ALFRED", Path(__file__).resolve().parents[1].parent / "shared" / "alfred")).resolve()
SAMPLE = ALFRED / "sample"
# Under pytest-xdist (`make test`: two workers on two cores) each worker's torch, and what it starts, keeps to one
# thread: two workers each wanting both cores made training and decoding two to three times slower
TORCH_THREADS = 1 if os.environ.get("PYTEST_XDIST_WORKER") else 2
if os.environ.get("PYTEST_XDIST_WORKER"):
    os.environ.setdefault("OMP_NUM_THREADS", "1")
LAYOUTS = ALFRED / "layouts"
TYPES = ALFRED / "ai2thor_object_types.csv"
PLATE_TRIAL = "valid_seen/pick_cool_then_place_in_recep-Plate-None-Cabinet-7/trial_T20190907_231206_512424"


# Tests that start, stop or reach a Ray cluster: one worker runs them all, one after the other (`ray stop --force` in
# one test would end another's Ray; two clusters on two cores time each other out)
# the modules that start Ray clusters: never two at once (a cluster's `ray stop --force` ends every Ray process on
# the machine, and a driver whose cluster is gone exits), so one group, one worker; `make test` runs them first,
# alone, then the rest on two workers
RAY_MODULES = ("tests/eval/test_ray_runner.py", "tests/eval/test_sweep.py", "tests/eval/test_multinode.py")


def pytest_collection_modifyitems(config, items):
    """Under `pytest -n N --dist loadgroup`: the Ray modules in one group, every other module a group of its own
    (its module fixtures, a trained model, a served one, are built once, in one worker)."""
    root = Path(__file__).resolve().parents[1]
    for item in items:
        path = Path(str(item.fspath)).resolve().relative_to(root).as_posix()
        item.add_marker(pytest.mark.xdist_group("ray" if path in RAY_MODULES else path))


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


@pytest.fixture(scope="session")
def prepared_sample(tmp_path_factory):
    """`roblm prepare` of the sample (all splits)."""
    from roblm.dataset.prepare import PrepareOptions, prepare
    out = tmp_path_factory.mktemp("prepared")
    prepare(PrepareOptions(str(SAMPLE), str(LAYOUTS), str(out), progress=False))
    return out


@pytest.fixture(scope="session")
def tiny_reference(prepared_sample, tiny_checkpoint, tmp_path_factory):
    """The tiny checkpoint's greedy run over both validation splits in this process (shards of 8): the rows the
    distributed runs of the same configuration must equal (whatever their shard size: only the hash differs)."""
    from roblm.eval.config import EvalConfig
    from roblm.eval.run import run_local
    cfg = EvalConfig(data=str(prepared_sample), alfred=str(SAMPLE), layouts=str(LAYOUTS), planner="roblm",
                     checkpoint=str(tiny_checkpoint), shard_size=8)
    return run_local(cfg, tmp_path_factory.mktemp("reference"), "reference").out


@pytest.fixture(scope="session")
def tiny_checkpoint(prepared_sample, tmp_path_factory):
    """A tiny no-context RobLM trained for a few seconds on the sample's train split."""
    from roblm.planners.lm.train import TrainOptions, train
    out = tmp_path_factory.mktemp("ckpt") / "tiny-none"
    train(TrainOptions(str(prepared_sample), str(out), model_config="tiny", vocab_size=500, epochs=3, lr=3e-3,
                       batch_size=8, progress=False, threads=TORCH_THREADS))
    return out
