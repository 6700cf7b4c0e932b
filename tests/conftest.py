"""Shared fixtures: the ALFRED sample in ../shared/alfred (or ROBLM_ALFRED)."""
from __future__ import annotations

import os
from pathlib import Path

import pytest

ALFRED = Path(os.environ.get("ROBLM_ALFRED", Path(__file__).resolve().parents[1].parent / "shared" / "alfred"))
SAMPLE = ALFRED / "sample"
LAYOUTS = ALFRED / "layouts"
TYPES = ALFRED / "ai2thor_object_types.csv"
PLATE_TRIAL = "valid_seen/pick_cool_then_place_in_recep-Plate-None-Cabinet-7/trial_T20190907_231206_512424"


def pytest_configure(config):
    if not SAMPLE.is_dir():
        raise pytest.UsageError(f"ALFRED sample not found at {SAMPLE}: set ROBLM_ALFRED to the shared alfred folder")


@pytest.fixture(scope="session")
def trajectories():
    from roblm.data import iter_trajectories
    return list(iter_trajectories(SAMPLE, ("train", "valid_seen", "valid_unseen")))


@pytest.fixture(scope="session")
def builder(trajectories):
    from roblm.scene import SceneBuilder
    return SceneBuilder(LAYOUTS, TYPES, trajectories)


@pytest.fixture(scope="session")
def plate_traj(trajectories):
    return next(t for t in trajectories if t.trial_id == "trial_T20190907_231206_512424")
