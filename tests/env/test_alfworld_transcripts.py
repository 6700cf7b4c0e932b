"""The `alfworld` dialect against ALFWorld's own engine, without ALFWorld installed: transcripts its engine gave on
the games its generator made from roblm's scenes (tests/data/alfworld_transcripts.json.xz, recorded by
benchmarks/alfworld_games.py): the first observation, the admissible commands and the observation after each of
the expert's commands and along seeded random walks, on every game made from the sample's validation trials; both
experts win in both engines."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from roblm.dataset.samples import World
from roblm.env.alfworld_dialect import AlfworldGame, expert_commands
from roblm.env.game import Episode
from roblm.sim.goals import goal_conditions
from roblm.sim.symbolic import SymbolicSimulator
from tests.conftest import ALFRED, LAYOUTS, SAMPLE

DATA = Path(__file__).resolve().parents[1] / "data" / "alfworld_transcripts.json.xz"
VALID = ("valid_seen", "valid_unseen")


@pytest.fixture(scope="module")
def doc() -> dict:
    import lzma
    with lzma.open(DATA, "rt", encoding="utf-8") as f:
        return json.load(f)


@pytest.fixture(scope="module")
def world():
    return World(str(SAMPLE), str(LAYOUTS), None, VALID, str(ALFRED / "ai2thor_object_types.csv"))


def game_of(world: World, rec: dict) -> AlfworldGame:
    traj = world.trajectory(rec["split"], rec["trial_id"])
    return AlfworldGame(SymbolicSimulator(world.scene(rec["split"], rec["trial_id"]), "location"),
                        Episode(rec["split"], rec["trial_id"], 0, "", "", "", traj.task_type, traj.pddl_params), traj)


def engine_text(text: str) -> str:
    """An observation as ALFWorld's engine prints it, without the blank lines and spaces around it."""
    return text.strip()


def same_intro(ours: str, theirs: str, templates: list[str], pddl: dict) -> bool:
    """The first observations agree: word for word, but for the task sentence, which ALFWorld's generator draws
    from its task type's templates without a seed (the dialect says the first; either is ALFWorld's)."""
    head, _, task = ours.partition("\n\nYour task is to: ")
    their_head, _, their_task = theirs.partition("\n\nYour task is to: ")
    p = {k: str(pddl.get(k) or "").lower() for k in ("object_target", "parent_target", "toggle_target")}
    said = {t.format(obj=p["object_target"], recep=p["parent_target"], toggle=p["toggle_target"]) + "."
            for t in templates}
    return head == their_head and task in said and their_task in said


def test_every_valid_trial_alfworld_keeps_is_a_recorded_game(doc, world):
    """ALFWorld's generator skips movable-receptacle and sliced tasks (by their folder's name); every other
    validation trial of the sample became a game its engine plays."""
    keeps = {t for (s, t), traj in world.trajectories.items() if "movable" not in traj.task and "Sliced" not in traj.task}
    assert doc["trials_written"] == len(world.trajectories) == 28
    assert {r["trial_id"] for r in doc["records"]} == keeps and len(keeps) == doc["games"] == 22
    assert not [r["trial_id"] for r in doc["records"] if "engine_error" in r]


def test_the_first_observation_and_admissible_commands_are_alfworlds(doc, world):
    for rec in doc["records"]:
        g = game_of(world, rec)
        assert same_intro(g.intro(), engine_text(rec["expert"]["intro"]), doc["task_templates"][rec["task_type"]],
                          g.traj.pddl_params), rec["trial_id"]
        assert g.admissible() == rec["expert"]["admissible"], rec["trial_id"]   # in ALFWorld's order


@pytest.mark.parametrize("who", ["expert", "alfworld_expert"])
def test_each_observation_along_an_experts_commands_is_alfworlds(doc, world, who):
    """roblm's expert (the trajectory's plan, with the opening ALFRED's plans leave out) and ALFWorld's own
    handcoded expert: after each command, the same observation and the same admissible commands."""
    for rec in doc["records"]:
        g = game_of(world, rec)
        for k, step in enumerate(rec[who]["steps"]):
            out = g.step(step["command"])
            where = f"{rec['trial_id']} step {k} {step['command']!r}"
            assert out.observation == engine_text(step["observation"]), where
            assert g.admissible() == step["admissible"], where


def test_along_seeded_random_walks_every_observation_and_admissible_list_is_alfworlds(doc, world):
    """10 walks of 30 commands per game, each a random admissible command (one in ten one no game admits), as
    ALFWorld's engine played them: the same observation and admissible list (in order) after every command. These
    held the dialect to ALFWorld's rules: clean, heat and cool for what ALFWorld's data mark so alone; `examine` on
    or off for lamps alone, "on" once used (ALFWorld's isToggled is never cleared, so `use` always "turns on");
    slicing what lies at the location, in a closed receptacle too, again if sliced, with no pieces made."""
    walks = steps = 0
    for rec in doc["records"]:
        for w, walk in enumerate(rec["walks"]):
            g = game_of(world, rec)
            for k, step in enumerate(walk["steps"]):
                out = g.step(step["command"])
                where = f"{rec['trial_id']} walk {w} step {k} {step['command']!r}"
                assert out.observation == engine_text(step["observation"]), where
                assert g.admissible() == step["admissible"], where
                steps += 1
            walks += 1
    assert walks == 10 * doc["games"] and steps > 6000


def test_both_experts_win_in_both_engines(doc, world):
    """roblm's expert wins every game in ALFWorld's engine; ALFWorld's own expert, where its generator found it
    solves the game, wins it in roblm's dialect too (ALFWorld's goal, and ALFRED's conditions in roblm)."""
    for rec in doc["records"]:
        steps = rec["expert"]["steps"]
        assert steps and steps[-1]["won"], f"{rec['trial_id']}: roblm's expert does not win in ALFWorld's engine"
        if not rec["solvable"]:
            continue
        assert rec["alfworld_expert"]["steps"][-1]["won"], rec["trial_id"]
        g = game_of(world, rec)
        for step in rec["alfworld_expert"]["steps"]:
            assert g.step(step["command"]).ok, f"{rec['trial_id']}: {step['command']!r} does not apply in roblm"
        goal = goal_conditions(g.sim, g.traj.task_type, g.traj.pddl_params, "alfred")
        assert goal.success, f"{rec['trial_id']}: ALFWorld's expert leaves {goal.satisfied}/{goal.total} in roblm"
    solved = sum(r["solvable"] for r in doc["records"])
    assert solved >= 18, f"ALFWorld's expert solved only {solved} games"


def test_the_recorded_expert_is_the_expert_of_this_code(doc, world):
    """The commands played in ALFWorld's engine are the ones roblm's expert gives now, up to where ALFWorld's
    game ended won (else: record again)."""
    for rec in doc["records"]:
        played = [s["command"] for s in rec["expert"]["steps"]]
        assert played == expert_commands(game_of(world, rec))[:len(played)], rec["trial_id"]
