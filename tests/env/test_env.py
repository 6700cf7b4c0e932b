"""The text environment: the Gymnasium API, both dialects, the expert step by step against plan mode and against
ALFRED's own judge, trying an action and taking it back, batches."""
from __future__ import annotations

import json
import random

import pytest

from roblm.dataset.samples import World, load_samples
from roblm.env.alfworld_dialect import expert_commands
from roblm.env.text_env import EnvOptions, TextEnv, VectorTextEnv, make
from roblm.options import OptionError
from roblm.eval.scoring import SymbolicBackend, simulate_sample
from roblm.sim.goals import env_marks, thor_metadata
from tests.conftest import ALFRED, LAYOUTS, SAMPLE
from benchmarks.alfred_reference import AlfredJudge, load_tasks, write_reward_config

VALID = ("valid_seen", "valid_unseen")


@pytest.fixture(scope="module")
def world():
    return World(str(SAMPLE), str(LAYOUTS), None, VALID, str(ALFRED / "ai2thor_object_types.csv"))


@pytest.fixture(scope="module")
def rows(world):
    return [r for rs in load_samples(None, VALID, world=world).values() for r in rs]


@pytest.fixture(scope="module")
def judge_of(world, rows, tmp_path_factory):
    """ALFRED's own judge (env/tasks.py) of each validation trajectory."""
    tasks = load_tasks(ALFRED / "reference")
    rc = write_reward_config(tmp_path_factory.mktemp("alfred") / "rewards.json")
    out = {}
    for r in rows:
        t = world.trajectory(r["split"], r["trial_id"])
        raw = json.loads((SAMPLE / "json_2.1.0" / t.split / t.task / t.trial_id / "traj_data.json").read_text())
        out[r["trial_id"]] = AlfredJudge(tasks, raw, rc)
    return out


def play(env: TextEnv, i: int, actions: list[str]):
    obs, info = env.reset(options={"episode": i})
    out = [(obs, info)]
    for a in actions:
        obs, reward, term, trunc, info = env.step(a)
        out.append((obs, info))
        if term or trunc:
            return out, (reward, term, trunc, info)
    obs, reward, term, trunc, info = env.step("done")
    return out, (reward, term, trunc, info)


@pytest.mark.parametrize("reach", ["visible", "location"])
def test_the_expert_step_by_step_scores_what_plan_mode_scores(reach, world, rows, judge_of):
    """Every validation sample of the sample data: the expert's steps one at a time end with the success and goal
    conditions plan mode gives the whole plan, and ALFRED's judge gives the final state the same count."""
    env = TextEnv(world, rows, EnvOptions(reach=reach))
    successes = 0
    for i, r in enumerate(rows):
        plan = simulate_sample(world.scene(r["split"], r["trial_id"]), world.trajectory(r["split"], r["trial_id"]),
                               r["plan"], r["plan"], backend=SymbolicBackend(reach))
        steps = [s.split(".", 1)[1] for s in r["plan"].split()]
        _, (reward, term, trunc, info) = play(env, i, steps)
        assert (info["won"], info["goal_conditions"]) == (plan["success"], (plan["goal_satisfied"],
                                                                            plan["goal_total"])), (reach, r["trial_id"])
        assert reward == float(info["won"]) and term and not trunc
        sim = env.game.sim
        assert judge_of[r["trial_id"]](thor_metadata(sim), env_marks(sim)) == info["goal_conditions"]
        successes += info["won"]
    assert len(rows) == 28 and successes == 28   # plan mode's figure on the sample: every expert plan succeeds


def test_alfworld_expert_commands_are_admissible_and_win_as_often(world, rows):
    """The expert's plan as ALFWorld commands (opening what must be opened): each command admissible when given,
    and the goal reached on every sample plan mode reaches it."""
    env = TextEnv(world, rows, EnvOptions(dialect="alfworld"))
    won = 0
    for i, r in enumerate(rows):
        env.reset(options={"episode": i})
        cmds = expert_commands(env.game)
        assert any(c.startswith("open ") for c in cmds) or "Fridge" not in json.dumps(r["pddl_params"])
        obs, info = env.reset(options={"episode": i})
        # in the middle of the room, or (a start pose at a receptacle's PDDL location, as in ALFWorld) at it
        assert obs.startswith(("-= Welcome to TextWorld, ALFRED! =-\n\nYou are in the middle of a room. Looking "
                               "quickly around you, you see a ", "-= Welcome to TextWorld, ALFRED! =-\n\nYou are "
                               "facing the ")) and "\n\nYour task is to: " in obs
        for c in cmds:
            assert c in info["admissible_commands"], (r["trial_id"], c, info["admissible_commands"])
            obs, reward, term, trunc, info = env.step(c)
            assert info["action_ok"] and obs != "Nothing happens.", (c, obs)
            if term:   # the goal holds (the expert's last `close` may be left)
                break
        won += info["won"]
    assert won == 28


def test_actions_that_do_not_apply_and_garbage_say_so(world, rows):
    env = make(world, rows, EnvOptions(max_steps=4))   # TextEnv, its step limit a Gymnasium TimeLimit
    obs, info = env.reset(options={"episode": 0})
    assert obs.startswith(f"Your task is to: {rows[0]['goal'].rstrip('.')}.") and "Your hands are empty." in obs
    assert set(info) >= {"admissible_commands", "goal_conditions", "won", "steps"} and "done" in info["admissible_commands"]
    obs, _, term, trunc, info = env.step("PutObject(apple,countertop)")
    assert not info["action_ok"] and info["action_reason"] == "not_holding" and "failed" in obs and not term
    obs, _, _, _, info = env.step("please open the pod bay doors")
    assert info["action_read"] == "" and info["action_reason"] == "unreadable" and obs.startswith("Nothing happens")
    obs, _, _, _, info = env.step("2. gotolocation( Dresser )")   # the grammar as models write it
    assert info["action_read"] == "GotoLocation(dresser)" and info["action_ok"]
    obs, _, term, trunc, info = env.step("PickupObject(spaceship)")
    assert trunc and not term and info["stop_reason"] == "max_steps" and info["steps"] == 4
    with pytest.raises(RuntimeError, match="reset"):
        env.step("done")
    aw = TextEnv(world, rows, EnvOptions(dialect="alfworld"))
    aw.reset(options={"episode": 0})
    for bad in ("take keychain 1 from dresser 1", "fly to the moon", "open bed 1", "go to sofa 9"):
        obs, _, term, _, info = aw.step(bad)
        assert obs == "Nothing happens." and not info["action_ok"] and not term
    obs, _, _, _, _ = aw.step("inventory")
    assert obs == "You are not carrying anything."
    obs, _, term, _, info = aw.step("done")
    assert term and info["stop_reason"] == "done" and not info["won"]


def test_bad_options_stop_before_any_episode(world, rows):
    with pytest.raises(OptionError, match="dialect"):
        EnvOptions(dialect="zork")
    with pytest.raises(OptionError, match="reach location"):
        EnvOptions(dialect="alfworld", reach="visible")
    with pytest.raises(OptionError, match="max-steps"):
        EnvOptions(max_steps=0)
    assert EnvOptions(dialect="alfworld").reach == "location" and EnvOptions().reach == "visible"


@pytest.mark.parametrize("dialect", ["roblm", "alfworld"])
def test_an_action_tried_and_taken_back_leaves_the_episode_as_it_was(dialect, world, rows):
    env = TextEnv(world, rows, EnvOptions(dialect=dialect))
    rng = random.Random(0)
    env.reset(options={"episode": 3})
    for _ in range(12):
        before = env.snapshot()
        state = (env.game.sim.save(), env.steps, env.render(), sorted(env._info(None)["admissible_commands"]))
        a = rng.choice(env._info(None)["admissible_commands"][:-1])
        env.step(a)
        env.restore(before)
        assert (env.game.sim.save(), env.steps, env.render(), sorted(env._info(None)["admissible_commands"])) == state
        env.step(a)   # and then taken for good
        if env.ended:
            break


@pytest.mark.parametrize("dialect", ["roblm", "alfworld"])
def test_a_batch_steps_as_its_episodes_one_by_one(dialect, world, rows):
    opts = EnvOptions(dialect=dialect, max_steps=6)
    vec = VectorTextEnv(world, rows, opts)
    idx = list(range(0, len(rows), 3))
    obs, infos = vec.reset(idx)
    singles = [make(world, rows, opts) for _ in idx]
    for e, i, o in zip(singles, idx, obs):
        assert e.reset(options={"episode": i})[0] == o
    rng = random.Random(1)
    for _ in range(8):
        acts = [None if vec.done[k] else rng.choice(infos[k]["admissible_commands"]) for k in range(len(idx))]
        obs, rew, term, trunc, infos = vec.step(acts)
        for k, (e, a) in enumerate(zip(singles, acts)):
            if a is None:
                assert infos[k] == {"skipped": True}
                continue
            o, r, t, tr, info = e.step(a)
            assert (o, r, t, tr) == (obs[k], rew[k], term[k], trunc[k]) and info == infos[k]
        infos = [i if "admissible_commands" in i else {"admissible_commands": ["done"]} for i in infos]
    assert all(vec.done)


def test_gymnasiums_own_checker_passes_both_dialects(world, rows):
    from gymnasium.utils.env_checker import check_env
    for d in ("roblm", "alfworld"):
        check_env(TextEnv(world, rows, EnvOptions(dialect=d)), skip_render_check=True)


def test_the_step_limit_is_a_wrapper_and_an_action_tried_is_no_step(world, rows):
    """The raw env has no limit; `make` adds Gymnasium's TimeLimit (stop_reason max_steps), whose count goes with the
    snapshot: trying an action and taking it back leaves the episode's steps as they were."""
    import gymnasium as gym
    raw = TextEnv(world, rows, EnvOptions(max_steps=2))
    raw.reset(options={"episode": 0})
    assert not any(raw.step("look")[3] for _ in range(5))   # (no limit of its own)
    env = make(world, rows, EnvOptions(max_steps=2))
    assert isinstance(env, gym.wrappers.TimeLimit) and env.unwrapped is not env
    env.reset(options={"episode": 0})
    snap = env.snapshot()
    env.step("look")
    env.restore(snap)
    assert not env.step("look")[3]   # the one taken back did not count
    _, _, term, trunc, info = env.step("look")
    assert trunc and not term and info["stop_reason"] == "max_steps"


def test_a_batch_keeps_an_episode_that_raises_to_itself(world, rows):
    class Broken(TextEnv):
        def step(self, action):
            raise ValueError("the simulator broke")
    opts = EnvOptions(max_steps=5)
    from roblm.env.text_env import limited
    envs = [limited(TextEnv(world, rows[k:k + 1], opts), 5) for k in range(2)] + [limited(Broken(world, rows[2:3], opts), 5)]
    vec = VectorTextEnv(envs=envs)
    vec.reset()
    obs, _, term, _, infos = vec.step(["look", "look", "look"])
    assert infos[2]["error_kind"] == "ValueError" and term[2] and vec.done == [False, False, True]
    assert "admissible_commands" in infos[0] and "admissible_commands" in infos[1]
