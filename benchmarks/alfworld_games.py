"""ALFWorld's own engine on games made from roblm's scenes, to hold the `alfworld` dialect against it.

  python benchmarks/alfworld_games.py write --out DIR                 # roblm's venv: PDDL problems + the expert
  ALFWORLD_PY benchmarks/alfworld_games.py record --games DIR         # ALFWorld's venv: its generator, its engine
  ALFWORLD_PY benchmarks/alfworld_games.py speed --games DIR          # ALFWorld's engine, random admissible steps

`write` builds each valid trial of the sample as roblm's `alfworld` dialect plays it: its `initial_state.pddl`
(roblm.env.alfworld_problem) beside its `traj_data.json`, and the expert's plan as ALFWorld commands. `record` puts
ALFWorld's goal (its goal library) into each problem, runs ALFWorld's generator unchanged (`alfworld-generate
--end 100000`: its default end drops the last trial), plays every game it made in ALFWorld's engine (first
observation, admissible commands, and the observation after each of the expert's commands, then the same along
ALFWorld's own walkthrough and `--walks` seeded random walks of 30 commands) and writes the transcripts to tests/data/alfworld_transcripts.json.xz, which the suite
checks the dialect against without ALFWorld. ALFWorld's venv: `python -m venv V && V/bin/pip install
alfworld==0.4.2` (its TextWorld builds from source, minutes); `record` and `speed` import no roblm."""
from __future__ import annotations

import argparse
import json
import random
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TRANSCRIPTS = ROOT / "tests" / "data" / "alfworld_transcripts.json.xz"
SPLITS = ("valid_seen", "valid_unseen")
WALK_STEPS = 30   # commands per seeded random walk
NOT_ADMITTED = ("jump", "go to the moon", "take everything", "look around", "")


def write(out: Path) -> None:
    """Each valid trial's ALFWorld problem (goal left for `record`), traj_data.json and the expert's commands."""
    sys.path.insert(0, str(ROOT))
    from benchmarks.common import ALFRED
    from roblm.dataset.samples import World
    from roblm.env.alfworld_dialect import AlfworldGame, expert_commands
    from roblm.env.alfworld_problem import problem
    from roblm.env.game import Episode
    from roblm.sim.symbolic import SymbolicSimulator
    world = World(str(ALFRED / "sample"), str(ALFRED / "layouts"), None, SPLITS,
                  str(ALFRED / "ai2thor_object_types.csv"))
    n = 0
    for (split, trial), traj in sorted(world.trajectories.items()):
        game = lambda: AlfworldGame(SymbolicSimulator(world.scene(split, trial), "location"),  # noqa: E731
                                    Episode(split, trial, 0, "", "", "", traj.task_type, traj.pddl_params), traj)
        src = next((ALFRED / "sample").glob(f"json_2.1.0/{split}/*/{trial}/traj_data.json"))
        folder = out / "json_2.1.0" / split / src.parent.parent.name / trial
        folder.mkdir(parents=True, exist_ok=True)
        shutil.copy(src, folder / "traj_data.json")
        (folder / "initial_state.pddl").write_text(problem(game(), world.builder.types))
        try:
            expert, error = expert_commands(game()), None
        except RuntimeError as e:   # a plan the dialect cannot replay: recorded, and the test says so
            expert, error = [], str(e)
        (folder / "roblm.json").write_text(json.dumps({"split": split, "trial_id": trial, "task_type": traj.task_type,
                                                       "expert": expert, "expert_error": error}, indent=1))
        n += 1
    print(f"{n} trials written under {out}")


def _goal(traj: dict) -> str:
    """ALFWorld's goal of a trial, as its data writes it (augment_pddl_states.py: get_goal_pddl, '#' -> '-')."""
    import alfworld.gen.goal_library as glib
    p = traj["pddl_params"]
    kind = traj["task_type"] + ("_slice" if p["object_sliced"] else "")
    return glib.gdict[kind]["pddl"].format(obj=p["object_target"], recep=p["parent_target"],
                                           toggle=p["toggle_target"], mrecep=p["mrecep_target"]).replace("#", "-")


def _engine():
    """ALFWorld's text engine as its generator and its users load it: TextWorld's PDDL env, ALFWorld's naming."""
    import textworld
    from textworld.envs import PddlEnv
    from alfworld.agents.environment.alfred_tw_env import AlfredDemangler, AlfredInfos
    env = PddlEnv(textworld.EnvInfos(admissible_commands=True, won=True, extras=["gamefile"]))
    return AlfredInfos(AlfredDemangler(env, shuffle=False))


def _games(games: Path) -> list[Path]:
    return sorted((games / "tw").glob("**/game.tw-pddl"))


def fill_goals(games: Path) -> None:
    """ALFWorld's goal in place of the line `write` left for it, in each problem that still has that line."""
    marker = ";; the goal:"
    for pddl in sorted((games / "json_2.1.0").glob("**/initial_state.pddl")):
        text = pddl.read_text()
        if marker in text:
            traj = json.loads((pddl.parent / "traj_data.json").read_text())
            lines = [(_goal(traj) if line.startswith(marker) else line) for line in text.splitlines()]
            pddl.write_text("\n".join(lines) + "\n")


def make_games(games: Path) -> list[Path]:
    """The goals filled in, then ALFWorld's generator, unchanged, over the folder (once): the games it made."""
    fill_goals(games)
    tw = games / "tw"
    if not _games(games):
        import alfworld
        exe, data = Path(sys.executable).parent / "alfworld-generate", Path(alfworld.__file__).parent / "data"
        # the domain and grammar the wheel carries (the default paths are alfworld-download's, not fetched here)
        r = subprocess.run([str(exe), "--data_path", str(games / "json_2.1.0"), "--save_path", str(tw / "json_2.1.0"),
                            "--domain", str(data / "alfred.pddl"), "--grammar", str(data / "alfred.twl2"),
                            "--end", "100000", "--verbose"], capture_output=True, text=True)
        print(r.stdout[-3000:], r.stderr[-3000:], sep="\n")
        if r.returncode != 0:
            raise SystemExit(f"alfworld-generate failed ({r.returncode})")
    return _games(games)


def play(env, game: Path, commands: list[str], rng: random.Random | None = None, steps: int = 0) -> dict:
    """One game from its start along `commands` (with `rng`: `steps` random admissible commands, one in ten a
    command no game admits): what the engine says and admits at each point."""
    env.load(str(game))
    state = env.reset()
    out = {"intro": state.feedback, "admissible": list(state.admissible_commands), "steps": []}
    for k in range(len(commands) if rng is None else steps):
        adm = state.admissible_commands
        cmd = commands[k] if rng is None else (rng.choice(NOT_ADMITTED) if rng.random() < 0.1 else rng.choice(adm))
        state, _, done = env.step(cmd)
        out["steps"].append({"command": cmd, "observation": state.feedback,
                             "admissible": list(state.admissible_commands), "won": bool(state["won"]),
                             "done": bool(done)})
        if done:
            break
    return out


def record(games: Path, out: Path, walks: int = 10) -> None:
    import alfworld
    found = make_games(games)
    env = _engine()
    records = []
    for game in found:
        data = json.loads(game.read_text())
        folder = games / "json_2.1.0" / game.parent.relative_to(games / "tw" / "json_2.1.0")
        meta = json.loads((folder / "roblm.json").read_text())
        rec = {"split": meta["split"], "trial_id": meta["trial_id"], "task_type": meta["task_type"],
               "solvable": bool(data.get("solvable")), "walkthrough": data.get("walkthrough") or []}
        try:
            rec["expert"] = play(env, game, meta["expert"]) | {"error": meta["expert_error"]}
            rec["alfworld_expert"] = play(env, game, rec["walkthrough"])
            rec["walks"] = [play(env, game, [], random.Random(f"{meta['trial_id']}|{k}"), WALK_STEPS)
                            for k in range(walks)]
        except Exception as e:   # a game ALFWorld's engine cannot play: a record that says so (count in = out)
            rec["engine_error"] = f"{type(e).__name__}: {e}"
            print(f"{meta['split']}/{meta['trial_id']}: ALFWorld's engine fails: {rec['engine_error']}")
            records.append(rec)
            continue
        records.append(rec)
        print(f"{meta['split']}/{meta['trial_id']}: roblm's expert "
              f"{'wins' if rec['expert']['steps'] and rec['expert']['steps'][-1]['won'] else 'does not win'}, "
              f"ALFWorld's {'wins' if rec['alfworld_expert']['steps'] and rec['alfworld_expert']['steps'][-1]['won'] else 'does not win'}")
    trials = sorted(p.parent.name for p in (games / "json_2.1.0").glob("**/roblm.json"))
    import alfworld.gen.goal_library as glib
    # ALFWorld's generator draws each game's task sentence from its type's templates (unseeded): the test accepts any
    templates = {r["task_type"]: glib.gdict[r["task_type"]]["templates"] for r in records}
    doc = {"alfworld": getattr(alfworld, "__version__", "0.4.2"), "task_templates": templates,
           "trials_written": len(trials),
           "games": len(records), "skipped_by_generator": sorted(set(trials) - {r["trial_id"] for r in records}),
           "records": records}
    out.parent.mkdir(parents=True, exist_ok=True)
    import lzma   # (xz: 6 MB of JSON is 0.2 MB)
    with lzma.open(out, "wt", encoding="utf-8", preset=9 | lzma.PRESET_EXTREME) as f:
        json.dump(doc, f, separators=(",", ":"), ensure_ascii=False)
    print(f"{len(records)} games of {len(trials)} trials recorded in {out}")


def speed(games: Path, steps: int, max_steps: int = 50, seed: int = 0) -> None:
    """ALFWorld's engine stepping random admissible commands over the games, a new game whenever one ends (as
    alfworld/alfworld#23 measures it): steps and resets per second, printed as JSON."""
    found = make_games(games)
    env, rng = _engine(), random.Random(seed)
    n = resets = 0
    t_reset = 0.0
    t0 = time.perf_counter()
    while n < steps:
        t = time.perf_counter()
        env.load(str(found[resets % len(found)]))
        state = env.reset()
        t_reset += time.perf_counter() - t
        resets += 1
        for _ in range(max_steps):
            state, _, done = env.step(rng.choice(state.admissible_commands))
            n += 1
            if done or n >= steps:
                break
    total = time.perf_counter() - t0
    print(json.dumps({"games": len(found), "steps": n, "episodes": resets, "seconds": round(total, 2),
                      "steps_per_s": round(n / (total - t_reset), 1), "resets_per_s": round(resets / t_reset, 2)}))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="what", required=True)
    w = sub.add_parser("write", help="roblm's side: each valid trial's problem and the expert's commands")
    w.add_argument("--out", type=Path, required=True)
    r = sub.add_parser("record", help="ALFWorld's side: generate the games, record its engine's transcripts")
    r.add_argument("--games", type=Path, required=True)
    r.add_argument("--out", type=Path, default=TRANSCRIPTS)
    r.add_argument("--walks", type=int, default=10, help="seeded random walks per game, 30 commands each")
    s = sub.add_parser("speed", help="ALFWorld's engine: random admissible steps per second")
    s.add_argument("--games", type=Path, required=True)
    s.add_argument("--steps", type=int, default=500)
    a = ap.parse_args()
    if a.what == "write":
        write(a.out)
    elif a.what == "record":
        record(a.games, a.out, a.walks)
    else:
        speed(a.games, a.steps)


if __name__ == "__main__":
    main()
