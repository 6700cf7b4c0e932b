"""Closed-loop evaluation (`--loop step`): one row per episode with its trace, the expert scoring what plan mode
scores, and every way an agent can go wrong (raises, hangs, answers garbage or too few) still one row each."""
from __future__ import annotations

import sys

import pandas as pd
import pytest

from roblm.eval.config import EvalConfig, OptionError
from roblm.eval.execute import run_local
from tests.conftest import LAYOUTS, SAMPLE

KEY = ["split", "trial_id", "annotation", "sample"]
AGENTS = '''
"""A user's agents, written as docs/agents.md shows."""
import time

from roblm.planners.agents.base import Action, Agent


class FirstAdmissible(Agent):
    """The first admissible command that is not `done`, with a thought."""

    def act(self, histories):
        return [Action(next(c for c in h.admissible if c != "done"), thought="the first one") for h in histories]


class Raises(Agent):
    def act(self, histories):
        if histories[0].key[0] == "valid_unseen" and histories[0].step == 2:
            raise RuntimeError("my agent broke")
        return ["GotoLocation(countertop)" for _ in histories]


class RaisesOnOne(Agent):
    """Raises at its third turn of one episode (planner_args' trial and annotation), wherever in a round it is."""

    def act(self, histories):
        a = self.cfg.planner_args
        if any(h.key[1:] == (a["trial"], a["annotation"]) and h.step == 2 for h in histories):
            raise ValueError("I cannot act in this one")
        return [next(c for c in h.admissible if c != "done") for h in histories]


class Hangs(Agent):
    def act(self, histories):
        if histories[0].key[0] == "valid_seen":
            time.sleep(30)
        return ["done" for _ in histories]


class Garbage(Agent):
    def act(self, histories):
        return [42 if h.step == 0 and i == 0 else "lorem ipsum dolor" for i, h in enumerate(histories)]


class TooFew(Agent):
    def act(self, histories):
        return ["done" for _ in histories[:-1]]


class BadThenGood(Agent):
    """--candidates 2: an action that never applies, then the expert's."""

    def propose(self, histories, k):
        out = []
        for h in histories:
            steps = [s.split(".", 1)[1] for s in h.plan.split()]
            out.append(["PutObject(spaceship,moon)", steps[h.step] if h.step < len(steps) else "done"][:k])
        return out

    def act(self, histories):
        return [a[0] for a in self.propose(histories, 1)]
'''


@pytest.fixture(scope="module")
def user_agents(tmp_path_factory):
    root = tmp_path_factory.mktemp("agents")
    (root / "myagents.py").write_text(AGENTS)
    sys.path.insert(0, str(root))
    yield "myagents"
    sys.path.remove(str(root))
    sys.modules.pop("myagents", None)


def cfg_for(prepared, planner, **kw) -> EvalConfig:
    return EvalConfig(data=str(prepared), alfred=str(SAMPLE), layouts=str(LAYOUTS), planner=planner, loop="step",
                      shard_size=8, **kw)


def rows_of(info) -> pd.DataFrame:
    return pd.read_parquet(f"{info.out}/samples").sort_values(KEY).reset_index(drop=True)


@pytest.mark.parametrize("dialect,reach", [("roblm", "visible"), ("roblm", "location"), ("alfworld", "location")])
def test_the_expert_agent_scores_what_plan_mode_scores(dialect, reach, prepared_sample, tmp_path):
    """Every annotation of both validation splits: one row per episode, the success and goal conditions of the
    expert's plan in plan mode, its trace turn by turn; in the roblm dialect the actions read are the plan."""
    plan = rows_of(run_local(EvalConfig(data=str(prepared_sample), alfred=str(SAMPLE), layouts=str(LAYOUTS),
                                        planner="expert", reach=reach), tmp_path, "plan"))
    step = rows_of(run_local(cfg_for(prepared_sample, "expert", dialect=dialect, reach=reach), tmp_path, "step"))
    assert len(step) == len(plan) > 28 and step.error.isna().all() and step.groupby(KEY).size().max() == 1
    pd.testing.assert_frame_equal(step[KEY + ["success", "goal_satisfied", "goal_total"]],
                                  plan[KEY + ["success", "goal_satisfied", "goal_total"]])
    assert set(step.loop) == {"step"} and set(step.dialect) == {dialect} and set(step.reach) == {reach}
    assert set(step.stop_reason) == {"goal"} and (step.invalid_actions == 0).all() and set(step.failure_class) == {"none"}
    for r in step.itertuples():
        assert len(r.trace) == r.steps and all(t["ok"] and t["observation"] for t in r.trace)
        assert r.trace[-1]["goal_satisfied"] == r.goal_satisfied
    if dialect == "roblm":
        assert (step.generated == step.target_plan).all() and step.full_acc.all()
    else:
        assert step.generated.str.contains("go to ").all() and step.full_acc.isna().all()


def test_an_agent_that_raises_in_one_episode_costs_that_episodes_row_alone(user_agents, prepared_sample, tmp_path):
    one = pd.read_parquet(prepared_sample / "valid_seen.parquet").iloc[5]
    cfg = cfg_for(prepared_sample, f"{user_agents}:RaisesOnOne", max_steps=4,
                  planner_args={"trial": one.trial_id, "annotation": int(one.annotation)})
    df = rows_of(run_local(cfg, tmp_path, "one"))
    assert len(df) == 84 and df.groupby(KEY).size().max() == 1
    bad = df[df.error.notna()]
    assert len(bad) == 1 and (bad.iloc[0].trial_id, bad.iloc[0].annotation) == (one.trial_id, one.annotation)
    assert bad.iloc[0].error_kind == "ValueError" and "I cannot act in this one" in bad.iloc[0].traceback
    assert bad.iloc[0].steps == 2 and (df[df.error.isna()].stop_reason == "max_steps").all()


def test_the_alfworld_expert_plays_every_train_trial_of_the_sample(prepared_sample, tmp_path):
    """Two train trials go to a receptacle at the PDDL location the agent already stands at (ALFWorld refuses that
    `go to`): the expert goes nowhere there, and every episode is played to its goal."""
    df = rows_of(run_local(cfg_for(prepared_sample, "expert", dialect="alfworld", splits=("train",)), tmp_path, "t"))
    assert len(df) == 66 and df.error.isna().all() and df.success.all() and (df.invalid_actions == 0).all()


def test_plan_figures_are_null_for_alfworld_commands_in_error_rows_too(user_agents, prepared_sample, tmp_path):
    """No plan in the grammar, no plan figure: null in summary.json and metrics.parquet, "–" in the report, never
    0.0; the error row counts as a failure in success."""
    import json
    import subprocess
    one = pd.read_parquet(prepared_sample / "valid_seen.parquet").iloc[5]
    cfg = cfg_for(prepared_sample, f"{user_agents}:RaisesOnOne", max_steps=4, dialect="alfworld",
                  splits=("valid_seen",), planner_args={"trial": one.trial_id, "annotation": int(one.annotation)})
    info = run_local(cfg, tmp_path, "na")
    s = json.loads((tmp_path / "na" / "summary.json").read_text())["by_split"]["valid_seen"]
    assert s["errors"] == 1 and s["success"] == 0.0 and "full_acc" not in s["micro"]
    assert all(s[c] is None and s["mean_over_task_types"][c] is None for c in ("parsed", "action_acc", "argument_acc",
                                                                              "full_acc"))
    # what a step-mode split reports instead: success, steps, refused commands, goal progress
    ep, rows = s["episodes"], rows_of(info)
    played = rows[rows.error.isna()]
    assert ep["episodes"] == len(rows) and ep["errors"] == 1 and ep["success"] == s["success"]
    assert ep["steps_mean"] == round(played.steps.mean(), 2) and ep["goal_fraction"] == s["goal_fraction"]
    assert ep["invalid_command_rate"] == round(played.invalid_actions.sum() / played.steps.sum(), 4)
    m = pd.read_parquet(tmp_path / "na" / "metrics.parquet")
    assert m.full_acc.isna().all() and m.success.notna().all()
    r = subprocess.run([sys.executable, "-m", "roblm.cli", "report", str(info.out), "--out", str(tmp_path / "rep")],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    table = (tmp_path / "rep" / "report.md").read_text().split("| mean |")[1].splitlines()[0]
    assert table.count("–") == 3 and "0.000" in table   # act, arg, full; SR 0 (the agent reaches no goal in 4 turns)


def test_agents_that_raise_hang_or_answer_garbage_give_a_row_per_episode(user_agents, prepared_sample, tmp_path):
    n = len(rows_of(run_local(cfg_for(prepared_sample, "expert", max_samples=6), tmp_path, "ref")))
    got = {}
    for name in ("FirstAdmissible", "Raises", "Hangs", "Garbage", "TooFew"):
        cfg = cfg_for(prepared_sample, f"{user_agents}:{name}", max_samples=6, max_steps=5, planner_timeout=2.0)
        got[name] = rows_of(run_local(cfg, tmp_path, name))
        assert len(got[name]) == n == 12 and got[name].groupby(KEY).size().max() == 1, name
    first = got["FirstAdmissible"]
    assert first.error.isna().all() and set(first.stop_reason) <= {"max_steps", "goal"}
    assert (first.failure_class == first.success.map({True: "none", False: "goal_unmet"})).all()
    assert set(got["Raises"][got["Raises"].error.notna()].failure_class) == {"error"}
    assert all(t["thought"] == "the first one" for tr in first.trace for t in tr)
    raises = got["Raises"]
    assert (raises[raises.split == "valid_unseen"].error.str.contains("my agent broke")).all()
    assert (raises[raises.split == "valid_unseen"].stop_reason == "error").all()
    assert (raises[raises.split == "valid_unseen"].steps == 2).all()   # the turns before it broke are kept
    assert raises[raises.split == "valid_seen"].error.isna().all()
    hangs = got["Hangs"]
    assert (hangs[hangs.split == "valid_seen"].error_kind == "AgentTimeout").all()
    assert hangs[hangs.split == "valid_unseen"].error.isna().all()
    assert (hangs[hangs.split == "valid_unseen"].stop_reason == "done").all()
    garbage = got["Garbage"]
    bad = garbage[garbage.error_kind == "AgentAnswer"]
    assert len(bad) == 2 and bad.error.str.contains("answered int 42").all()   # the first episode of each shard
    rest = garbage[garbage.error.isna()]
    assert (rest.invalid_actions == rest.steps).all() and (rest.stop_reason == "max_steps").all()
    assert all(t["reason"] == "unreadable" and t["observation"].startswith("Nothing happens") for tr in rest.trace
               for t in tr)
    assert (got["TooFew"].error_kind == "AgentAnswer").all()


def test_candidates_keep_the_first_action_that_applies(user_agents, prepared_sample, tmp_path):
    cfg = cfg_for(prepared_sample, f"{user_agents}:BadThenGood", max_samples=4, num_samples=2)
    r = rows_of(run_local(cfg, tmp_path, "cands"))
    assert r.success.all() and (r.invalid_actions == 0).all()
    assert all(t["candidates"] == 2 for tr in r.trace for t in tr if t["read"] != "done")
    one = rows_of(run_local(cfg_for(prepared_sample, f"{user_agents}:BadThenGood", max_samples=4), tmp_path, "one"))
    assert not one.success.any() and (one.invalid_actions == one.steps).all()


def test_step_options_are_checked_before_any_work(prepared_sample, user_agents):
    with pytest.raises(OptionError, match="unknown agent"):
        cfg_for(prepared_sample, "zork")
    with pytest.raises(OptionError, match="Agent subclass"):
        cfg_for(prepared_sample, "roblm.planners.expert:ExpertPlanner")
    with pytest.raises(OptionError, match="--replan"):
        cfg_for(prepared_sample, "expert", replan=1)
    with pytest.raises(OptionError, match="max-steps"):
        cfg_for(prepared_sample, "expert", max_steps=0)
    with pytest.raises(OptionError, match="llm-model"):
        cfg_for(prepared_sample, "llm")
    assert cfg_for(prepared_sample, "expert", dialect="alfworld").reach == "location"
    a, b = cfg_for(prepared_sample, "expert"), cfg_for(prepared_sample, "expert", max_steps=20)
    plan = EvalConfig(data=str(prepared_sample), alfred=str(SAMPLE), layouts=str(LAYOUTS), planner="expert")
    assert len({a.hash(), b.hash(), plan.hash()}) == 3


@pytest.fixture(scope="module")
def alfworld_tree(tmp_path_factory):
    """A json_2.1.1 tree of ALFWorld's own game files from the shared ones: 4 games as valid_seen, 3 as valid_unseen
    (one of them a movable task ALFWorld does not play), and one game file broken in valid_unseen."""
    import tarfile
    from tests.conftest import ALFRED
    src = tmp_path_factory.mktemp("alfworld_src")
    with tarfile.open(ALFRED.parent / "alfworld" / "json_2.1.1_valid_train.tar.xz") as tar:
        tar.extractall(src, filter="data")
    trials = sorted((src / "json_2.1.1" / "valid_train").glob("*/*/game.tw-pddl"))
    root = tmp_path_factory.mktemp("alfworld")
    import shutil
    picks = {"valid_seen": trials[0:4], "valid_unseen": trials[40:42]}
    for split, games in picks.items():
        for g in games:
            shutil.copytree(g.parent, root / "json_2.1.1" / split / g.parent.parent.name / g.parent.name)
    moved = root / "json_2.1.1" / "valid_unseen" / "pick_and_place_with_movable_recep-X-Bowl-Y-1"
    shutil.copytree(trials[5].parent, moved / trials[5].parent.name)
    broken = root / "json_2.1.1" / "valid_unseen" / trials[50].parent.parent.name / trials[50].parent.name
    shutil.copytree(trials[50].parent, broken)
    (broken / "game.tw-pddl").write_text('{"solvable": true, "grammar": "nonsense", "pddl_domain": "(", '
                                         '"pddl_problem": ""}')
    return root, broken / "game.tw-pddl"


@pytest.mark.parametrize("planner", ["expert", "random"])
def test_alfworld_game_files_one_row_per_game(alfworld_tree, planner, tmp_path):
    """--alfworld-data: the games ALFWorld plays (the movable task skipped), one row each, `success` ALFWorld's
    `won`; the expert (Fast Downward on the game's own PDDL) wins every game, the broken file is an error row
    naming it; count in = count out."""
    root, broken = alfworld_tree
    cfg = EvalConfig(data=None, alfred=None, layouts=None, planner=planner, loop="step", dialect="alfworld", alfworld_data=str(root),
                     splits=("valid_seen", "valid_unseen"), shard_size=2, max_steps=30)
    rows = rows_of(run_local(cfg, tmp_path, planner))
    assert rows.groupby("split").size().to_dict() == {"valid_seen": 4, "valid_unseen": 3}
    bad = rows[rows.error.notna()]
    assert len(bad) == 1 and str(broken) in bad.error.iloc[0] and bad.source.iloc[0].endswith("game.tw-pddl")
    good = rows[rows.error.isna()]
    assert good.trace.map(len).eq(good.steps).all() and good.source.str.startswith("json_2.1.1/").all()
    if planner == "expert":
        assert good.success.all() and (good.invalid_actions == 0).all() and set(good.stop_reason) == {"goal"}
    else:
        assert (good.steps <= 30).all() and good.goal.str.len().gt(0).all()


def test_alfworld_data_options_are_checked_before_any_work(alfworld_tree, tmp_path):
    root, _ = alfworld_tree
    with pytest.raises(OptionError, match="--loop step --dialect alfworld"):
        EvalConfig(data=None, alfred=None, layouts=None, planner="expert", loop="step", dialect="roblm", alfworld_data=str(root), splits=("valid_seen",))
    with pytest.raises(OptionError, match="nosuch.*valid_seen, valid_unseen"):
        EvalConfig(data=None, alfred=None, layouts=None, planner="expert", loop="step", dialect="alfworld", alfworld_data=str(root), splits=("nosuch",))
