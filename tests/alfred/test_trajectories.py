import io
import json
import tarfile

import pytest

from roblm.alfred.trajectories import DataError, Pose, SkipReport, iter_trajectories, load_trajectory, object_id, parse_object_id
from tests.conftest import PLATE_TRIAL, SAMPLE


def _raw():
    return json.loads((SAMPLE / "json_2.1.0" / PLATE_TRIAL / "traj_data.json").read_text())


def test_load_sample_counts(trajectories):
    by_split = {}
    for t in trajectories:
        by_split[t.split] = by_split.get(t.split, 0) + 1
    assert by_split == {"train": 21, "valid_seen": 14, "valid_unseen": 14}
    assert len({t.task_type for t in trajectories}) == 7


def test_plate_trajectory_fields(plate_traj):
    t = plate_traj
    assert (t.task_type, t.floor_plan, t.split) == ("pick_cool_then_place_in_recep", "FloorPlan7", "valid_seen")
    assert [s.action for s in t.steps] == ["GotoLocation", "PickupObject", "GotoLocation", "CoolObject",
                                           "GotoLocation", "PutObject"]
    assert t.steps[0].location == Pose(3.25, 1.75, 90, 60)
    assert t.steps[1].object_id == "Plate|+03.69|+00.89|+01.86"
    assert t.steps[1].source_receptacle[0] == "Shelf"
    assert object_id(*t.steps[1].source_receptacle) == "Shelf|+03.69|+00.87|+01.64"
    assert t.low_action_count == 66
    assert t.agent_pose == Pose(-0.75, 0.75, 0, 30, 0.9009992)
    assert t.annotations[0].goal == "Put a chilled plate in a cabinet."
    assert t.pddl_params["object_target"] == "Plate"
    assert any(o.object_id == "Plate|+03.69|+00.89|+01.86" for o in t.object_poses)


def test_parse_object_id():
    assert parse_object_id("Sink|+00.02|+00.77|-01.71|SinkBasin") == ("SinkBasin", (0.02, 0.77, -1.71))
    assert parse_object_id("Tomato|+00.52|+00.98|+00.31|TomatoSliced_1")[0] == "TomatoSliced"
    assert object_id("Fridge", (-0.04, 0.0, 2.18)) == "Fridge|-00.04|+00.00|+02.18"


@pytest.mark.parametrize("mutate, field", [
    (lambda d: d.pop("task_type"), "task_type"),
    (lambda d: d.__setitem__("task_type", "juggle"), "task_type"),
    (lambda d: d["scene"].__setitem__("floor_plan", 7), "scene.floor_plan"),
    (lambda d: d["plan"]["high_pddl"][1]["discrete_action"].pop("args"), "plan.high_pddl[1].discrete_action.args"),
    (lambda d: d["scene"]["object_poses"][2]["position"].__setitem__("x", "left"), "scene.object_poses[2].position.x"),
    (lambda d: d["plan"]["high_pddl"][0]["planner_action"].pop("location"), "plan.high_pddl[0].planner_action.location"),
])
def test_bad_fields_name_file_and_field(tmp_path, mutate, field):
    raw = _raw()
    mutate(raw)
    f = tmp_path / "valid_seen" / "task" / "trial" / "traj_data.json"
    f.parent.mkdir(parents=True)
    f.write_text(json.dumps(raw))
    with pytest.raises(DataError) as e:
        load_trajectory(f)
    assert e.value.field == field and str(f) in str(e.value)


def test_truncated_json_is_reported_and_counted(tmp_path):
    root = tmp_path / "json_2.1.0"
    good = (SAMPLE / "json_2.1.0" / PLATE_TRIAL / "traj_data.json").read_text()
    for i, text in enumerate([good, good[: len(good) // 2], good]):
        f = root / "valid_seen" / f"task{i}" / "trial" / "traj_data.json"
        f.parent.mkdir(parents=True)
        f.write_text(text)
    with pytest.raises(DataError, match="invalid JSON"):
        list(iter_trajectories(tmp_path, ("valid_seen",)))
    rep = SkipReport()
    got = list(iter_trajectories(tmp_path, ("valid_seen",), rep))
    assert len(got) == 2 and len(rep.errors) == 1 and rep.loaded["valid_seen"] == 2
    assert "task1" in rep.errors[0].source and rep.errors[0].field == "<json>"


def test_tar_stream_equals_folder(tmp_path):
    archive = tmp_path / "json_2.1.0.tar.xz"
    with tarfile.open(archive, "w:xz") as tf:
        tf.add(SAMPLE / "json_2.1.0" / "valid_seen", arcname="json_2.1.0/valid_seen")
        info = tarfile.TarInfo("json_2.1.0/valid_seen/broken/trial/traj_data.json")
        data = b'{"task_type": "pick_and_place_simple"'
        info.size = len(data)
        tf.addfile(info, io.BytesIO(data))
    rep = SkipReport()
    from_tar = list(iter_trajectories(archive, ("valid_seen",), rep))
    from_dir = list(iter_trajectories(SAMPLE, ("valid_seen",)))
    assert [t.trial_id for t in from_tar] == [t.trial_id for t in from_dir]
    assert [t.steps for t in from_tar] == [t.steps for t in from_dir]
    assert len(rep.errors) == 1 and "broken" in rep.errors[0].source


def test_saved_trajectories_load_back_equal(tmp_path, trajectories):
    from roblm.alfred.trajectories import load_trajectories, save_trajectories
    path = tmp_path / "t.jsonl.gz"
    save_trajectories(path, trajectories)
    back = load_trajectories(path)
    assert back == trajectories and len(back) == 49
    plate = next(t for t in back if t.trial_id == "trial_T20190907_231206_512424")
    assert isinstance(plate.steps[0].args, tuple) and isinstance(plate.object_poses[0].position, tuple)


def test_broken_saved_record_names_file_and_line(tmp_path, trajectories):
    import gzip
    from roblm.alfred.trajectories import save_trajectories, load_trajectories
    path = tmp_path / "t.jsonl.gz"
    save_trajectories(path, trajectories[:2])
    lines = gzip.open(path, "rt").read().splitlines()
    rec = json.loads(lines[1])
    del rec["steps"]
    with gzip.open(path, "wt") as f:
        f.write(lines[0] + "\n" + json.dumps(rec) + "\n")
    with pytest.raises(DataError, match="steps") as e:
        load_trajectories(path)
    assert e.value.source == f"{path}:2"


def test_an_empty_state_change_argument_is_the_object_in_hand(tmp_path):
    """ALFRED leaves a CoolObject/CleanObject/HeatObject argument empty in 20 trajectories: it is the held object."""
    raw = _raw()
    cool = next(hp for hp in raw["plan"]["high_pddl"] if hp["discrete_action"]["action"] == "CoolObject")
    cool["discrete_action"]["args"] = [""]
    f = tmp_path / "valid_seen" / "task" / "trial_x" / "traj_data.json"
    f.parent.mkdir(parents=True)
    f.write_text(json.dumps(raw))
    t = load_trajectory(f)
    step = next(s for s in t.steps if s.action == "CoolObject")
    assert step.args == ("plate",)
