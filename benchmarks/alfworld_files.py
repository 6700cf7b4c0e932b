"""ALFWorld 0.4.2's own engine on ALFWorld's own game files: transcripts to hold roblm's interpreter to, and speed.

  ALFWORLD_PY benchmarks/alfworld_files.py record --data DIR [--walks 20 --steps 30] [--out FILE]
  ALFWORLD_PY benchmarks/alfworld_files.py speed --data DIR [--steps 500]

DIR holds `json_2.1.1/<split>/<task>/<trial>/game.tw-pddl` (what `alfworld-download` installs; the shared sample:
`tar xJf ../shared/alfworld/json_2.1.1_valid_train.tar.xz -C DIR`). Every game is played in both logics:
- `file`: the game file as it is (its own domain, grammar and task sentence), as ALFWorld's `AlfredTWEnv` plays it;
- `0.4.2`: the domain and grammar the 0.4.2 wheel carries (`alfworld/data/alfred.pddl`, `alfred.twl2`), with the
  file's problem and the file's own task sentence in place of `UNKNOWN GOAL` (as `alfworld-play-tw` puts them
  together, but for the sentence it draws unseeded).
Each game is played through TextWorld's PDDL engine wrapped as ALFWorld wraps it (`AlfredDemangler`, `AlfredInfos`):
the first observation and admissible commands, then along ALFWorld's expert (the planner's walkthrough) and along
`--walks` seeded random walks of `--steps` commands (a random admissible command, one in ten a command no game
admits), each step's observation, admissible commands (in order), `won`, score and done. The transcripts go to
tests/data/alfworld_files/<logic>.json.xz. ALFWorld's venv: `python -m venv V && V/bin/pip install
alfworld==0.4.2`. This script imports no roblm."""
from __future__ import annotations

import argparse
import json
import lzma
import os
import random
import re
import sys
import tempfile
import time
from multiprocessing import Pool
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "tests" / "data" / "alfworld_files"
LOGICS = ("file", "0.4.2")
NOT_ADMITTED = ("jump", "go to the moon", "take everything", "look around", "")


def games_under(data: Path) -> list[Path]:
    return sorted(data.glob("json_2.1.1/*/*/*/game.tw-pddl"))


def task_sentence(grammar: str) -> str:
    """The file's own task sentence (its grammar's `task` rule), without the closing period."""
    m = re.search(r'"Your task is to: (.*?)\.?"', grammar)
    return m.group(1) if m else "UNKNOWN GOAL"


def gamedata(path: Path, logic: str) -> dict:
    data = json.loads(path.read_text())
    if logic == "0.4.2":
        import alfworld.info as info
        grammar = Path(info.ALFRED_TWL2_PATH).read_text().replace("UNKNOWN GOAL", task_sentence(data["grammar"]))
        data = dict(data, pddl_domain=Path(info.ALFRED_PDDL_PATH).read_text(), grammar=grammar)
    return data


def engine():
    """TextWorld's PDDL env as ALFWorld's AlfredTWEnv wraps it, with the planner's walkthrough asked for."""
    import textworld
    from textworld.envs import PddlEnv
    from textworld.envs.wrappers import Filter
    from alfworld.agents.environment.alfred_tw_env import AlfredDemangler, AlfredInfos
    infos = textworld.EnvInfos(admissible_commands=True, won=True, score=True, extras=["gamefile", "walkthrough"])
    return Filter(AlfredInfos(AlfredDemangler(PddlEnv(infos), shuffle=False)))


def walk(env, commands, table: dict, rng: random.Random | None = None, steps: int = 0) -> list:
    """Reset, then each command (or, with rng, `steps` random ones): [command, obs, admissible list's index, won,
    score, done] per step; the first row is the reset's ["", obs, index, won, 0, False]."""
    obs, infos = env.reset()

    def ref(adm):
        return table.setdefault(tuple(adm), len(table))

    rows = [["", obs, ref(infos["admissible_commands"]), bool(infos["won"]), 0, False]]
    commands = list(commands)
    for k in range(len(commands) if rng is None else steps):
        adm = infos["admissible_commands"]
        cmd = commands[k] if rng is None else (rng.choice(NOT_ADMITTED) if rng.random() < 0.1 else rng.choice(adm))
        obs, score, done, infos = env.step(cmd)
        rows.append([cmd, obs, ref(infos["admissible_commands"]), bool(infos["won"]), int(score), bool(done)])
        if done:
            break
    return rows


def record_game(args) -> dict:
    path, data_root, logic, walks, steps = args
    rel = str(path.relative_to(data_root))
    env = engine()
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        game = Path(tmp) / "game.tw-pddl"
        game.write_text(json.dumps(gamedata(path, logic)))
        try:
            env.load(str(game))
            table: dict = {}
            _, infos = env.reset()
            expert = list(infos.get("extra.walkthrough") or [])
            out = {"game": rel, "logic": logic, "walkthrough": expert, "walks": [walk(env, expert, table)]}
            for k in range(walks):
                out["walks"].append(walk(env, (), table, random.Random(f"{rel}|{logic}|{k}"), steps))
            out["admissible"] = [list(a) for a, _ in sorted(table.items(), key=lambda kv: kv[1])]
        except Exception as e:   # a game the engine cannot play: a record that says so (count in = count out)
            out = {"game": rel, "logic": logic, "error": f"{type(e).__name__}: {e}"}
    out["seconds"] = round(time.perf_counter() - t0, 2)
    return out


def record(data: Path, walks: int, steps: int, out: Path, jobs: int) -> None:
    import alfworld
    found = games_under(data)
    out.mkdir(parents=True, exist_ok=True)
    for logic in LOGICS:
        t0 = time.perf_counter()
        with Pool(jobs) as pool:
            recs = []
            for i, rec in enumerate(pool.imap(record_game, [(p, data, logic, walks, steps) for p in found])):
                recs.append(rec)
                if i % 10 == 0 or "error" in rec:
                    print(f"[{logic}] {i + 1}/{len(found)} {rec['game']} {rec.get('error', '')} ({rec['seconds']} s)",
                          flush=True)
        doc = {"alfworld": alfworld.__version__ if hasattr(alfworld, "__version__") else "0.4.2", "logic": logic,
               "walks": walks, "steps": steps, "games": recs, "seconds": round(time.perf_counter() - t0, 1)}
        path = out / f"{logic}.json.xz"
        with lzma.open(path, "wt", preset=9 | lzma.PRESET_EXTREME) as f:
            json.dump(doc, f, separators=(",", ":"), ensure_ascii=False)
        print(f"[{logic}] {len(recs)} games, {sum('error' in r for r in recs)} errors -> {path} "
              f"({path.stat().st_size / 1e6:.2f} MB, {doc['seconds']} s)")


def speed(data: Path, steps: int, max_steps: int = 50, seed: int = 0, logic: str = "file") -> dict:
    """ALFWorld's engine on random admissible commands over the games, a new game whenever one ends: steps/s (not
    counting resets) and ms per reset (load not counted: reset alone, as a runner resets a loaded game)."""
    found = games_under(data)
    env, rng = engine(), random.Random(seed)
    n = resets = 0
    t_reset = t_step = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        while n < steps:
            game = Path(tmp) / f"g{resets}.tw-pddl"
            game.write_text(json.dumps(gamedata(found[resets % len(found)], logic)))
            env.load(str(game))
            t = time.perf_counter()
            _, infos = env.reset()
            t_reset += time.perf_counter() - t
            resets += 1
            for _ in range(max_steps):
                t = time.perf_counter()
                _, _, done, infos = env.step(rng.choice(infos["admissible_commands"]))
                t_step += time.perf_counter() - t
                n += 1
                if done or n >= steps:
                    break
    res = {"engine": "ALFWorld 0.4.2 (TextWorld 1.7 PddlEnv)", "logic": logic, "games": len(found), "steps": n,
           "episodes": resets, "steps_per_s": round(n / t_step, 2), "reset_ms": round(1000 * t_reset / resets, 1)}
    print(json.dumps(res))
    return res


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="what", required=True)
    r = sub.add_parser("record", help="transcripts of ALFWorld's engine on every game, in both logics")
    r.add_argument("--data", type=Path, required=True, help="the folder holding json_2.1.1/")
    r.add_argument("--walks", type=int, default=20, help="seeded random walks per game and logic")
    r.add_argument("--steps", type=int, default=30, help="commands per random walk")
    r.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    r.add_argument("--out", type=Path, default=OUT)
    s = sub.add_parser("speed", help="ALFWorld's engine: random admissible steps per second, ms per reset")
    s.add_argument("--data", type=Path, required=True)
    s.add_argument("--steps", type=int, default=500)
    s.add_argument("--logic", choices=LOGICS, default="file")
    a = ap.parse_args()
    if a.what == "record":
        record(a.data, a.walks, a.steps, a.out, a.jobs)
    else:
        speed(a.data, a.steps, logic=a.logic)


if __name__ == "__main__":
    sys.exit(main())
