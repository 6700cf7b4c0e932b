"""roblm.env's speed in one process: environment steps per second with random admissible actions (both dialects,
as alfworld/alfworld#23 measures ALFWorld's), resets per second, and memory per active episode (a batch held);
and, in the same run, ALFWorld's own engine on the same games (those its generator made from the sample,
benchmarks/alfworld_games.py), where ALFWORLD_PYTHON names the python of a venv with alfworld installed and
ALFWORLD_GAMES the folder `alfworld_games.py write` filled (and `record` generated)."""
from __future__ import annotations

import gc
import json
import os
import random
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchmarks.common import ALFRED, save  # noqa: E402
from roblm.dataset.samples import World, load_samples  # noqa: E402
from roblm.env.text_env import EnvOptions, VectorTextEnv, make  # noqa: E402

SPLITS = ("valid_seen", "valid_unseen")
STEPS = 20000
MAX_STEPS = 50      # ALFWorld's usual episode length
ALFWORLD_STEPS = 1000   # ALFWorld's engine is two orders of magnitude slower


def random_steps(env, n: int, seed: int = 0) -> dict:
    """n steps of random admissible actions (not `done`), a new random episode whenever one ends."""
    rng = random.Random(seed)
    obs, info = env.reset(seed=seed)
    steps = resets = 0
    t0 = time.perf_counter()
    while steps < n:
        a = rng.choice([c for c in info["admissible_commands"] if c != "done"])
        obs, reward, term, trunc, info = env.step(a)
        steps += 1
        if term or trunc:
            obs, info = env.reset()
            resets += 1
    s = time.perf_counter() - t0
    return {"steps": steps, "episodes": resets, "seconds": round(s, 2), "steps_per_s": round(steps / s, 1)}


def memory_per_episode(world: World, rows: list[dict], dialect: str, n: int = 200) -> dict:
    """Bytes Python allocates per active episode: a batch of n episodes reset and held, a few steps taken."""
    gc.collect()
    tracemalloc.start()
    base = tracemalloc.get_traced_memory()[0]
    vec = VectorTextEnv(world, rows, EnvOptions(dialect=dialect, max_steps=MAX_STEPS))
    obs, infos = vec.reset([k % len(rows) for k in range(n)])
    rng = random.Random(0)
    for _ in range(5):
        acts = [None if done else rng.choice([c for c in i.get("admissible_commands", ["done"]) if c != "done"]
                                             or ["done"]) for done, i in zip(vec.done, infos)]
        obs, _, _, _, infos = vec.step(acts)
    held = tracemalloc.get_traced_memory()[0] - base
    tracemalloc.stop()
    return {"episodes_held": n, "kib_per_episode": round(held / n / 1024, 1)}


def alfworld_engine(steps: int) -> dict | None:
    """ALFWorld's engine stepping random admissible commands on the games made from the sample (another venv)."""
    py, games = os.environ.get("ALFWORLD_PYTHON"), os.environ.get("ALFWORLD_GAMES")
    if not (py and games):
        return None
    r = subprocess.run([py, str(Path(__file__).with_name("alfworld_games.py")), "speed", "--games", games,
                        "--steps", str(steps)], capture_output=True, text=True, check=True)
    return json.loads(r.stdout.strip().splitlines()[-1])


def main() -> None:
    world = World(str(ALFRED / "sample"), str(ALFRED / "layouts"), None, SPLITS,
                  str(ALFRED / "ai2thor_object_types.csv"))
    rows = [r for rs in load_samples(None, SPLITS, world=world).values() for r in rs]
    games = os.environ.get("ALFWORLD_GAMES")
    if games:   # the games ALFWorld's generator made: the same episodes in both engines
        made = {p.parent.name for p in Path(games).glob("tw/**/game.tw-pddl")}
        rows = [r for r in rows if r["trial_id"] in made]
    for r in rows:   # scenes built once (a simulator actor caches them): steps, not scene building, are timed
        world.scene(r["split"], r["trial_id"])
    out = {"episodes": len(rows), "max_steps": MAX_STEPS, "steps_timed": STEPS}
    for dialect in ("roblm", "alfworld"):
        env = make(world, rows, EnvOptions(dialect=dialect, max_steps=MAX_STEPS))
        random_steps(env, 500)   # warm: navigation graphs and routes of the floor plans
        out[dialect] = random_steps(env, STEPS) | memory_per_episode(world, rows, dialect)
        t0 = time.perf_counter()
        for k in range(200):
            env.reset(options={"episode": k % len(rows)})
        out[dialect]["resets_per_s"] = round(200 / (time.perf_counter() - t0), 1)
    engine = alfworld_engine(ALFWORLD_STEPS)
    if engine:
        out["alfworld_engine"] = engine
        for dialect in ("roblm", "alfworld"):
            out[dialect]["x_alfworld_engine"] = round(out[dialect]["steps_per_s"] / engine["steps_per_s"], 1)
    save("env_bench", out)


if __name__ == "__main__":
    main()
