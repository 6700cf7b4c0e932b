"""ALFWorld's own game files played by roblm and held to ALFWorld 0.4.2's engine, step by step, without ALFWorld
installed: its transcripts on the 188 shared games (tests/data/alfworld_files/, benchmarks/alfworld_files.py record),
in the file's own logic and in 0.4.2's; its game lists and order of play; a ReAct-style runner on the drop-in."""
from __future__ import annotations

import json
import tarfile
from pathlib import Path

import pytest

import roblm.env.alfworld_compat as environment
from roblm.env import alfworld_files, tw_grammar, tw_pddl
from roblm.env.alfworld_files import LOGICS, load, read_transcripts, replay
from roblm.env.tw_pddl import GameFileError
from tests.conftest import ALFRED

DATA = Path(__file__).resolve().parents[1] / "data" / "alfworld_files"
ARCHIVE = ALFRED.parent / "alfworld" / "json_2.1.1_valid_train.tar.xz"
WALKS = 3       # the expert and two random walks per game here; benchmarks/alfworld_replay.py: all of them


@pytest.fixture(scope="module")
def root(tmp_path_factory) -> Path:
    if not ARCHIVE.exists():
        pytest.fail(f"ALFWorld's game files not found at {ARCHIVE} (../shared/alfworld)")
    out = tmp_path_factory.mktemp("alfworld")
    with tarfile.open(ARCHIVE) as tar:
        tar.extractall(out, filter="data")
    return out


@pytest.fixture(scope="module", params=LOGICS)
def transcripts(request) -> dict:
    return read_transcripts(DATA / f"{request.param}.json.xz")


def test_every_game_is_alfworlds_at_every_step(root, transcripts):
    """Every first observation, observation, admissible list (in order) and `won` of ALFWorld's engine, along its
    expert's walkthrough and seeded random walks (one command in ten one no game admits), on all 188 games."""
    games = transcripts["games"]   # (of the shared 188: those recorded, `games_found` the ones found)
    assert transcripts["games_found"] == 188 and len(games) >= 150 and not [g for g in games if "error" in g]
    results = [replay(rec, root, WALKS) for rec in games]
    differ = [r for r in results if r["difference"]]
    assert not differ, json.dumps(differ[:2], indent=1)[:3000]
    assert sum(r["steps"] for r in results) > len(games) * WALKS * 10
    won = [rec["walks"][0][-1][3] for rec in games]
    assert sum(won) == len([g for g in games if g["walkthrough"]]) > 0.95 * len(games)   # its expert wins where it plans


def _changed_rules():
    """Rules of TextWorld's engine roblm follows, each changed the way a plausible bug would change it."""
    yield "every ground action an operator", lambda mp: mp.setattr(tw_pddl.Game, "_keeps", classmethod(
        lambda *a: True))
    plain_names = alfworld_files.alfred_names

    def ascending(ids):
        names = plain_names(ids)
        by = {}
        for i in sorted(ids):
            by.setdefault(names[i].rsplit(" ", 1)[0], []).append(i)
        return {i: f"{w} {k}" if names[i].strip() != w else names[i]
                for w, group in by.items() for k, i in enumerate(group, 1)}
    yield "numbers counted up", lambda mp: mp.setattr(alfworld_files, "alfred_names", ascending)
    plain_assign = tw_grammar.assignments
    yield "lists in reverse order", lambda mp: mp.setattr(tw_grammar, "assignments",
                                                          lambda *a: plain_assign(*a)[::-1])
    yield "a rule's leading newline said", lambda mp: mp.setattr(tw_grammar, "_skip", lambda text, i: i)


@pytest.mark.parametrize("change", [c for c, _ in _changed_rules()])
def test_a_changed_rule_fails_against_alfworld(root, change, monkeypatch):
    apply = dict(_changed_rules())[change]
    apply(monkeypatch)
    differ = 0
    for logic in LOGICS:
        for rec in read_transcripts(DATA / f"{logic}.json.xz")["games"][:12]:
            differ += bool(replay(rec, root, 6)["difference"])
    assert differ > 0


def test_the_compiled_join_finds_what_the_join_finds_in_every_state(root):
    """`JoinPlan.all` (each action's precondition compiled into nested loops) against `JoinPlan.run` (the same plan
    interpreted), and `Game._keeps` (Fast Downward's operator rule compiled) against `Game._changes`, every clause
    of every schema, in each state along a random walk of 12 games in both logics."""
    checked = 0
    for logic in LOGICS:
        for rec in read_transcripts(DATA / f"{logic}.json.xz")["games"][:12]:
            g = load(root / rec["game"], logic)
            for row in rec["walks"][1][:12]:
                if row[0]:
                    g.step(row[0])
                for name, plans in g._plans.items():   # (made at load)
                    s = g.domain.schemas[name]
                    for clause, plan, keeps in plans:
                        found = plan.all(g.facts)
                        assert found == list(plan.run(g.facts)), (rec["game"], row[0])
                        # and the compiled `_changes`, on each grounding
                        assert [keeps is True or keeps(v) for v in found] == [
                            g._changes(s, clause, dict(zip(plan.names, v))) for v in found], (rec["game"], name)
                        checked += 1
    assert checked > 1000


def test_game_lists_and_order_of_play_are_alfworlds(root):
    """The drop-in collects the games ALFWorld's AlfredTWEnv collects (all task types, or some), and its env plays
    them in ALFWorld's order (TextWorld's seeded shuffle), one game or a batch at a time."""
    doc = json.loads((DATA / "collect.json").read_text())
    config = json.loads(json.dumps(doc["config"]).replace(doc["data_root"], str(root)))
    for key, types in (("game_files_123456", [1, 2, 3, 4, 5, 6]), ("game_files_26", [2, 6])):
        config["env"]["task_types"] = types
        env = environment.AlfredTWEnv(config, train_eval="eval_out_of_distribution")
        ours = sorted(str(Path(p).relative_to(root)) for p in env.game_files)
        assert ours == sorted(doc[key]) and env.num_games == len(doc[key])
    assert len(doc["game_files_123456"]) == 188 and 0 < len(doc["game_files_26"]) < 188
    files = [str(root / f) for f in doc["game_files_123456"]]
    for batch in (1, 3):
        env = environment.BatchEnv(files, environment.EnvInfos(won=True, admissible_commands=True,
                                                               extras=["gamefile"]), batch_size=batch)
        order = []
        while len(order) < len(doc[f"reset_order_batch{batch}"]):
            obs, infos = env.reset()
            assert len(obs) == batch and set(infos) == {"won", "admissible_commands", "extra.gamefile"}
            order += [str(Path(g).relative_to(root)) for g in infos["extra.gamefile"]]
        assert order == doc[f"reset_order_batch{batch}"]


def test_react_runner_runs_unchanged_but_for_the_import(root):
    """ReAct's `alfworld_run` loop (ysymyth/ReAct, alfworld.ipynb) as written, with `import alfworld.agents.environment`
    replaced by roblm's drop-in: its prompt handling, `think:` steps and `process_ob`; an "LLM" that answers with
    ALFWorld's expert's walkthrough. It sees ALFWorld's observations and wins where that expert wins."""
    recs = {r["game"]: r for r in read_transcripts(DATA / "file.json.xz")["games"]}
    doc = json.loads((DATA / "collect.json").read_text())   # ALFWorld's base_config.yaml's parts, as recorded
    config = json.loads(json.dumps(doc["config"]).replace(doc["data_root"], str(root)))
    config["env"]["task_types"] = [1, 2, 3, 4, 5, 6]
    split = "eval_out_of_distribution"
    env = getattr(environment, config["env"]["type"])(config, train_eval=split)
    env = env.init_env(batch_size=1)
    seen: list[tuple[str, str]] = []
    plan: list[str] = []

    def llm(prompt, stop=("\n",)):
        return plan.pop(0) if plan else "look"

    def process_ob(ob):
        if ob.startswith('You arrive at loc '):
            ob = ob[ob.find('. ') + 2:]
        return ob

    def alfworld_run(prompt, to_print=True, ob=''):
        init_prompt = prompt + ob + '\n>'
        prompt = ''
        for i in range(1, 50):
            action = llm(init_prompt + prompt, stop=['\n']).strip()
            observation, reward, done, info = env.step([action])
            observation, reward, done = process_ob(observation[0]), info['won'][0], done[0]
            if action.startswith('think:'):
                observation = 'OK.'
            seen.append((action, observation))
            prompt += f' {action}\n{observation}\n>'
            if done:
                return reward
        return 0

    wins = 0
    for _ in range(8):
        ob, info = env.reset()
        ob = '\n'.join(ob[0].split('\n\n')[1:])
        name = '/'.join(info['extra.gamefile'][0].split('/')[-3:-1])
        rec = recs[f"json_2.1.1/valid_train/{name}/game.tw-pddl"]
        plan[:] = ["think: To solve the task, I need to find it first."] + rec["walkthrough"]
        seen.clear()
        wins += alfworld_run("", ob=ob)
        expert = rec["walks"][0]
        assert seen[0] == ("think: To solve the task, I need to find it first.", "OK.")
        assert [o for _, o in seen[1:]] == [process_ob(row[1]) for row in expert[1:]]
    assert wins == 8


def test_register_games_and_make_as_textworld(root):
    """Runners that skip AlfredTWEnv: `register_games(files, request_infos, wrappers=[AlfredDemangler, AlfredInfos])`
    then `make`; a step limit ends the episode (`done`), and a game that is done stays as it ended."""
    rec = read_transcripts(DATA / "0.4.2.json.xz")["games"][0]
    env_id = environment.register_games([str(root / rec["game"])], environment.EnvInfos(
        won=True, admissible_commands=True, score=True, extras=["gamefile"]), batch_size=1, max_episode_steps=2,
        wrappers=[environment.AlfredDemangler(shuffle=False), environment.AlfredInfos], logic="0.4.2")
    env = environment.make(env_id)
    obs, infos = env.reset()
    assert obs[0] == rec["walks"][0][0][1] and infos["admissible_commands"][0] == rec["admissible"][0]
    _, scores, dones, _ = env.step(["help"])
    assert dones == (False,) and scores == (0,)
    obs2, _, dones, infos = env.step(["look"])
    assert dones == (True,)
    assert env.step(["inventory"])[0] == obs2
    with pytest.raises(ValueError, match="shuffle"):
        environment.register_games([], wrappers=[environment.AlfredDemangler(shuffle=True)])
    with pytest.raises(ValueError, match="facts"):
        environment.register_games([], {"facts": True})


@pytest.mark.parametrize("damage, says", [
    (lambda d: "not json{", "not a readable game file"),
    (lambda d: json.dumps({"pddl_domain": d["pddl_domain"]}), "no 'grammar'"),
    (lambda d: json.dumps(dict(d, pddl_problem=d["pddl_problem"].replace("(:init", "(:init (", 1))), "unbalanced"),
    (lambda d: json.dumps(dict(d, grammar=d["grammar"].replace('"rhs"', '"rhx"', 1))), "'rhs'"),
    (lambda d: json.dumps(dict(d, grammar=d["grammar"].replace("{lend.name}", "{__import__('os').name}"))),
     "only names"),
    (lambda d: json.dumps(dict(d, grammar=d["grammar"].replace("action look {", "action lookx {"))),
     "no template for the domain's look"),
])
def test_a_broken_game_file_is_named(root, tmp_path, damage, says):
    src = next(root.glob("json_2.1.1/*/*/*/game.tw-pddl"))
    bad = tmp_path / "game.tw-pddl"
    bad.write_text(damage(json.loads(src.read_text())))
    with pytest.raises(GameFileError) as e:
        load(bad)
    assert str(bad) in str(e.value) and says in str(e.value)


def test_the_planner_expert_is_alfworlds_and_replans(root):
    """DAgger's training env (`general.training_method: dagger`, `env.expert_type: planner`) gives
    `extra.expert_plan`, batched as ALFWorld batches it: at the start, ALFWorld's own planner's plan (its recorded
    walkthrough: optimal, ties broken alike); after a step off the plan, a new plan from there, which wins; an
    inadmissible command keeps the plan. ALFWorld's handcoded expert is refused, naming why."""
    doc = json.loads((DATA / "collect.json").read_text())
    config = json.loads(json.dumps(doc["config"]).replace(doc["data_root"], str(root)))
    walkthrough = {g["game"]: g["walkthrough"] for g in read_transcripts(DATA / "file.json.xz")["games"]}
    config["general"]["training_method"] = "dagger"
    config["env"]["expert_type"] = "handcoded"
    with pytest.raises(ValueError, match="handcoded expert .* not reproduced"):
        environment.AlfredTWEnv(config, train_eval="train").init_env(1)
    config["env"]["expert_type"] = "planner"
    config["dataset"]["num_train_games"] = 3
    env = environment.AlfredTWEnv(config, train_eval="train").init_env(batch_size=3)
    obs, infos = env.reset()
    plans = infos["extra.expert_plan"]
    games = [str(Path(g).relative_to(root)) for g in infos["extra.gamefile"]]
    assert sum(p == walkthrough[g] for p, g in zip(plans, games)) >= 2 and all(plans)
    detour = [next(c for c in a if c != p[0] and c.startswith("go to")) for a, p in
              zip(infos["admissible_commands"], plans)]
    _, _, _, infos = env.step(["jump"] * 3)   # admitted nowhere: nothing changes, nor does the plan
    assert infos["extra.expert_plan"] == plans
    _, _, _, infos = env.step(detour)
    for _ in range(40):
        if all(infos["won"]):
            break
        _, _, dones, infos = env.step([p[0] if p else "look" for p in infos["extra.expert_plan"]])
    assert all(infos["won"]) and infos["extra.expert_plan"] == [[], [], []]
