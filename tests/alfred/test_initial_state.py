"""ALFWorld's initial_state.pddl files read as THOR's metadata, and roblm's reconstructed scenes held to them on the
188 shared trials (benchmarks/alfworld_scenes.py gives the same figures per type)."""
from __future__ import annotations

import tarfile
from pathlib import Path

import pytest

from benchmarks.alfworld_scenes import builders, measure
from roblm.alfred.initial_state import iter_initial_states, parse_initial_state, read_initial_state
from roblm.alfred.scene import SceneBuilder
from roblm.alfred.trajectories import DataError
from tests.conftest import ALFRED, LAYOUTS, TYPES

ARCHIVE = ALFRED.parent / "alfworld" / "json_2.1.1_valid_train.tar.xz"


@pytest.fixture(scope="module")
def root(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("alfworld_states")
    with tarfile.open(ARCHIVE) as tar:
        tar.extractall(out, filter="data")
    return out


@pytest.fixture(scope="module")
def measured(root) -> dict:
    states, trajs, built = builders(root, ALFRED)
    return {name: measure(b, states, trajs) for name, b in built.items()}


def test_a_state_is_read_as_thor_spells_it(root):
    folder = next((root / "json_2.1.1" / "valid_train").glob("*/trial_T20190909_085137_911990"))
    s = read_initial_state(folder)
    text = (folder / "initial_state.pddl").read_text()
    assert s.floor_plan == "FloorPlan302" and len(s.receptacles) == text.split("(:init")[0].count(" - receptacle")
    bed = s.receptacles["Bed|+01.24|+00.00|-00.90"]   # loc|0|-3|1|60
    assert (bed.grid, bed.rotation, bed.horizon) == ((0, -3), 90, 60)
    assert s.types["Drawer|+00.31|+00.17|+01.23"] == "Drawer" and "Drawer|+00.31|+00.17|+01.23" in s.openable
    assert s.contained["DeskLamp|+00.48|+00.67|+01.35"] == ("SideTable|+00.31|+00.46|+01.23",)
    assert "?o" not in str(s.contained)   # the goal's facts are not the start's


def test_an_object_in_two_receptacles_keeps_both(root):
    both = [s for s in iter_initial_states(root) for o, rs in s.contained.items() if len(rs) > 1]
    assert len(both) >= 50   # a pot across two burners, a mug in the coffee machine and on the counter


def test_a_broken_state_file_is_one_error_naming_it_and_the_others_are_read(root, tmp_path):
    import shutil
    trials = sorted((root / "json_2.1.1" / "valid_train").glob("*/*"))[:3]
    for t in trials:
        shutil.copytree(t, tmp_path / "json_2.1.1" / "valid_train" / t.parent.name / t.name)
    bad = tmp_path / "json_2.1.1" / "valid_train" / trials[1].parent.name / trials[1].name / "initial_state.pddl"
    bad.write_text(bad.read_text().replace("(receptacleAtLocation", "(elsewhere"))
    errors: list = []
    assert len(list(iter_initial_states(tmp_path, errors))) == 2
    assert len(errors) == 1 and str(bad) in str(errors[0]) and "receptacleAtLocation" in str(errors[0])
    with pytest.raises(DataError, match="no \\(:objects"):
        parse_initial_state("(define (problem p))", "t", "FloorPlan1")


def test_a_trials_own_file_never_enters_its_own_scene(root):
    from roblm.alfred.trajectories import load_trajectory
    folder = next((root / "json_2.1.1" / "valid_train").glob("*/trial_T20190909_085137_911990"))
    state, traj = read_initial_state(folder), load_trajectory(folder / "traj_data.json", "train")
    alone, with_own = SceneBuilder(LAYOUTS, TYPES, [traj]), SceneBuilder(LAYOUTS, TYPES, [traj])
    with_own.add_state(state)
    assert with_own.build(traj) == alone.build(traj)   # every object, extent, pose and containment
    other = type(state)(**{**state.__dict__, "trial_id": "another_trial"})   # the same house, another trial's file
    with_own.add_state(other)
    assert set(with_own.build(traj).objects) - set(alone.build(traj).objects)


def test_reconstructed_scenes_meet_the_targets_with_the_floor_plans_other_alfworld_files(measured):
    """Receptacle instances >= 0.97 and containment >= 0.95 (issue 42) with the ALFWorld files of each trial's floor
    plan's other trials; 0.9823 and 0.9537 at this commit (lamps 72 of 84, openable per instance 0.995)."""
    r = measured["alfred+alfworld"]
    assert r["trials"] == 188
    assert r["receptacle_instances"]["rate"] >= 0.97, r["receptacle_instances"]
    assert r["containment"]["rate"] >= 0.95, r["containment"]
    assert r["lamps"]["agree"] >= 0.85 * r["lamps"]["of"] and r["openable_per_instance"]["rate"] >= 0.99


def test_from_alfreds_data_alone_the_figures_are_what_they_were(measured):
    """ALFRED's data alone cannot list a receptacle no plan of the house visits (0.865 of instances at this commit,
    containment 0.890): held here so that a change that loses more shows."""
    r = measured["alfred"]
    assert r["receptacle_instances"]["rate"] >= 0.86 and r["containment"]["rate"] >= 0.88
    assert not r["receptacle_instances"]["extra"].get("SinkBasin")   # a plan's basin is THOR's Sink|...|SinkBasin
