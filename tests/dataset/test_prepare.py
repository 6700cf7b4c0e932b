import json

import pandas as pd
import pytest

from roblm.cli import main
from roblm.dataset.prepare import CONTEXT_COLUMNS
from tests.conftest import LAYOUTS, SAMPLE


def test_prepare_sample(tmp_path, trajectories):
    args = ["prepare", "--alfred", str(SAMPLE), "--layouts", str(LAYOUTS), "--no-progress"]
    assert main(args + ["--out", str(tmp_path / "a"), "--summary-json", str(tmp_path / "s.json")]) == 0
    assert main(args + ["--out", str(tmp_path / "b")]) == 0
    summary = json.loads((tmp_path / "s.json").read_text())
    n_ann = {s: sum(len(t.annotations) for t in trajectories if t.split == s) for s in ("train", "valid_seen", "valid_unseen")}
    assert summary["rows"] == n_ann == {"train": 66, "valid_seen": 42, "valid_unseen": 42}
    assert summary["skipped"] == 0
    for split in n_ann:
        a = pd.read_parquet(tmp_path / "a" / f"{split}.parquet")
        b = pd.read_parquet(tmp_path / "b" / f"{split}.parquet")
        pd.testing.assert_frame_equal(a, b)   # deterministic
        assert len(a) == n_ann[split] and set(CONTEXT_COLUMNS) <= set(a.columns)
    seen = pd.read_parquet(tmp_path / "a" / "valid_seen.parquet")
    row = seen[seen.trial_id == "trial_T20190907_231206_512424"].iloc[0]
    assert row.plan.startswith("0.GotoLocation(shelf) 1.PickupObject(plate)")
    assert row.goal == "Put a chilled plate in a cabinet."
    assert row.context_scene_graph_symbols.startswith("[Kitchen= - cnk plate")
    assert json.loads(row.pddl_params)["object_target"] == "Plate"


def test_evaluation_builds_the_scenes_of_the_prepared_contexts(prepared_sample, trajectories, builder):
    """evidence.json carries all splits' evidence: valid scenes built from it equal prepare's, context for context."""
    from roblm.dataset.prepare import context_texts
    from roblm.dataset.samples import EVIDENCE, evaluation_builder
    from tests.conftest import LAYOUTS, TYPES
    assert (prepared_sample / EVIDENCE).is_file()
    valid = [t for t in trajectories if t.split != "train"]
    loaded = evaluation_builder(str(LAYOUTS), str(TYPES), valid, prepared_sample)
    rows = pd.read_parquet(prepared_sample / "valid_seen.parquet").drop_duplicates("trial_id").set_index("trial_id")
    for t in valid:
        assert loaded.build(t).containment == builder.build(t).containment
        if t.split == "valid_seen":
            ctx = context_texts(loaded, t)
            assert ctx["context_scene_graph_words"] == rows.loc[t.trial_id, "context_scene_graph_words"]


def test_prepare_keeps_the_trajectories_for_evaluation(prepared_sample, trajectories, tmp_path):
    """Evaluation reads prepare's copy of the parsed trajectories; without it, the ALFRED folder."""
    from roblm.alfred.trajectories import SkipReport
    from roblm.dataset.samples import TRAJECTORIES, evaluation_trajectories
    splits = ("valid_seen", "valid_unseen")
    valid = [t for t in trajectories if t.split in splits]
    assert sorted((prepared_sample / TRAJECTORIES).iterdir()) == [
        prepared_sample / TRAJECTORIES / f"{s}.jsonl.gz" for s in ("train", "valid_seen", "valid_unseen")]
    rep = SkipReport()
    assert evaluation_trajectories(None, prepared_sample, splits, rep) == valid
    assert dict(rep.loaded) == {"valid_seen": 14, "valid_unseen": 14}
    assert evaluation_trajectories(SAMPLE, tmp_path, splits) == valid     # nothing prepared there: read ALFRED
    with pytest.raises(FileNotFoundError, match="no prepared trajectories"):
        evaluation_trajectories(None, tmp_path, splits)


def test_a_world_keeps_its_most_recent_trajectories_and_scenes(prepared_sample, trajectories, monkeypatch):
    """Parsed trajectories and built scenes are bounded caches: one evicted is made again, the same."""
    import roblm.dataset.samples as samples
    from roblm.alfred.trajectories import TrajectoryStore
    monkeypatch.setattr(samples, "SCENES_KEPT", 2)
    monkeypatch.setattr(TrajectoryStore, "PARSED_KEPT", 2)
    world = samples.World(None, str(LAYOUTS), str(prepared_sample), ("valid_seen",))
    keys = sorted(world.trajectories)[:3]
    first = [world.scene(*k) for k in keys]
    assert len(world.scenes) == 2 and len(world.trajectories._parsed) == 2 and keys[0] not in world.scenes
    assert world.scene(*keys[0]) == first[0] and world.trajectory(*keys[0]) == next(
        t for t in trajectories if (t.split, t.trial_id) == keys[0])
    assert list(world.scenes) == [keys[2], keys[0]]


def test_prepare_reads_alfworlds_states_into_the_evidence_and_names_a_broken_one(tmp_path, capsys):
    """--alfworld-data: each initial_state.pddl is floor-plan evidence in evidence.json; an unreadable one is left out
    and named; a folder that is not there stops the run before any work."""
    import tarfile
    from tests.conftest import ALFRED
    src = tmp_path / "aw"
    with tarfile.open(ALFRED.parent / "alfworld" / "json_2.1.1_valid_train.tar.xz") as tar:
        tar.extractall(src, filter="data")
    bad = sorted(src.glob("json_2.1.1/*/*/*/initial_state.pddl"))[5]
    bad.write_text("(define (problem broken)")
    args = ["prepare", "--alfred", str(SAMPLE), "--layouts", str(LAYOUTS), "--no-progress", "--out", str(tmp_path / "o")]
    assert main(args + ["--alfworld-data", str(src), "--summary-json", str(tmp_path / "s.json")]) == 0
    summary = json.loads((tmp_path / "s.json").read_text())
    assert summary["alfworld_states"] == 187 and len(summary["alfworld_states_skipped"]) == 1
    assert str(bad) in summary["alfworld_states_skipped"][0]
    evidence = json.loads((tmp_path / "o" / "evidence.json").read_text())
    listed = {fp for fp, d in evidence.items() if d.get("state_fixed")}
    assert len(listed) >= 80
    capsys.readouterr()
    assert main(args + ["--alfworld-data", str(tmp_path / "nowhere")]) == 2
    assert "--alfworld-data" in capsys.readouterr().err
