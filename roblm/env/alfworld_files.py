"""ALFWorld's own game files (`json_2.1.1/<split>/<task>/<trial>/game.tw-pddl`) played as ALFWorld plays them: TextWorld's
PDDL engine (`tw_pddl`) with ALFWorld's names (`AlfredDemangler`), in the file's own logic or in ALFWorld 0.4.2's."""
from __future__ import annotations

import json
import os
import re
import string
from collections import Counter
from importlib import resources
from pathlib import Path

import gymnasium as gym

from roblm.env.tw_pddl import NOTHING, Game, GameFileError

LOGICS = ("file", "0.4.2")
TASK_TYPES = {1: "pick_and_place_simple", 2: "look_at_obj_in_light", 3: "pick_clean_then_place_in_recep",
              4: "pick_heat_then_place_in_recep", 5: "pick_cool_then_place_in_recep", 6: "pick_two_obj_and_place"}
_UNMANGLE = (("_bar_", "|"), ("_minus_", "-"), ("_plus_", "+"), ("_dot_", "."), ("_comma_", ","))


def alfred_names(ids) -> dict[str, str]:
    """ALFWorld's names (`AlfredDemangler`, shuffle off): an id's type part (`basin` added where the id says basin),
    numbered per type from the count down in the ids' sorted order; an id with no `_bar_` keeps itself and a space."""
    ids = sorted(ids)
    count = Counter()
    for i in ids:
        name, sep, _ = i.partition("_bar_")
        if sep:
            count[name + ("basin" if "basin" in i else "")] += 1
    left = {k: list(range(1, n + 1)) for k, n in count.items()}
    out = {}
    for i in ids:
        text = i
        for a, b in _UNMANGLE:
            text = text.replace(a, b)
        name, sep, _ = text.partition("|")
        if not sep:
            out[i] = f"{text} "
            continue
        name += "basin" if "basin" in i else ""
        out[i] = f"{name} {left[name].pop()}"
    return out


def task_sentence(grammar: str) -> str:
    """A game file's own task sentence (its grammar's `task` rule), without the closing period."""
    m = re.search(r'"Your task is to: (.*?)\.?"', grammar)
    return m.group(1) if m else "UNKNOWN GOAL"


def logic_042() -> tuple[str, str]:
    """ALFWorld 0.4.2's domain and grammar (alfworld/data/alfred.pddl, alfred.twl2), as its wheel carries them."""
    base = resources.files("roblm.env") / "alfworld_logic"
    return (base / "alfred.pddl").read_text(), (base / "alfred.twl2").read_text()


def game_data(path: str | Path, logic: str = "file") -> dict:
    """A game file's JSON, in its own logic or (`0.4.2`) with 0.4.2's domain and grammar and the file's problem and
    task sentence (as `alfworld-play-tw` puts them together)."""
    if logic not in LOGICS:
        raise GameFileError(f"logic must be one of {', '.join(LOGICS)}, not {logic!r}")
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise GameFileError(f"{path}: not a readable game file ({type(e).__name__}: {e})") from None
    if not isinstance(data, dict) or not isinstance(data.get("grammar"), str):
        raise GameFileError(f"{path}: not a game file (no 'grammar' text)")
    if logic == "0.4.2":
        domain, grammar = logic_042()
        data = dict(data, pddl_domain=domain, grammar=grammar.replace("UNKNOWN GOAL", task_sentence(data["grammar"])))
    return data


def load(path: str | Path, logic: str = "file") -> Game:
    """One ALFWorld game file, ready to reset and step."""
    return Game(game_data(path, logic), alfred_names, str(path))


def read_transcripts(path: str | Path) -> dict:
    """ALFWorld's engine's transcripts (benchmarks/alfworld_files.py record): {logic, walks, steps, games: [...]}."""
    import lzma
    with lzma.open(path, "rt", encoding="utf-8") as f:
        return json.load(f)


def replay(rec: dict, data_root: str | Path, walks: int | None = None, game: Game | None = None) -> dict:
    """One recorded game played again by roblm along the same commands: the steps compared, and the first where
    roblm's first observation or observation, admissible list (in order) or `won` is not ALFWorld's."""
    if "error" in rec:
        return {"game": rec["game"], "steps": 0, "walks": 0, "engine_error": rec["error"], "difference": None}
    g = game or load(Path(data_root) / rec["game"], rec["logic"])
    lists, n = rec["admissible"], 0
    for w, walk in enumerate(rec["walks"][:walks]):
        g.reset()
        for k, (cmd, obs, ai, won, _score, _done) in enumerate(walk):
            if k:
                g.step(cmd)
            n += 1
            ours, theirs = (g.feedback, g.admissible, g.won), (obs, lists[ai], won)
            if ours != theirs:
                what = [name for name, a, b in zip(("observation", "admissible", "won"), ours, theirs) if a != b]
                return {"game": rec["game"], "steps": n, "walks": w + 1, "difference": {
                    "walk": w, "step": k, "command": cmd, "what": what,
                    "roblm": {x: v for x, v in zip(("observation", "admissible", "won"), ours) if x in what},
                    "alfworld": {x: v for x, v in zip(("observation", "admissible", "won"), theirs) if x in what}}}
    return {"game": rec["game"], "steps": n, "walks": min(len(rec["walks"]), walks or 10**9), "difference": None}


def why_not_played(root: str, types=tuple(TASK_TYPES.values())) -> str:
    """Why ALFWorld's `collect_game_files` leaves a trial folder out ('' where it plays it): a movable or Sliced
    task (by the path), a task type not asked for, no game file, or a game file that says it is unsolvable."""
    if "movable" in root or "Sliced" in root:
        return "movable and sliced tasks are not supported"
    try:
        with open(os.path.join(root, "traj_data.json"), encoding="utf-8") as f:
            task_type = json.load(f).get("task_type")
    except (OSError, ValueError, AttributeError) as e:
        return f"traj_data.json unreadable ({type(e).__name__})"
    if task_type not in types:
        return "task type not asked for"
    game = os.path.join(root, "game.tw-pddl")
    if not os.path.exists(game):
        return "no game.tw-pddl"
    try:
        with open(game, encoding="utf-8") as f:
            data = json.load(f)
    except (OSError, ValueError) as e:
        return f"game.tw-pddl unreadable ({type(e).__name__})"
    if not isinstance(data, dict) or "solvable" not in data:
        return "game.tw-pddl has no 'solvable' key"
    return "" if data["solvable"] else "unsolvable"


def game_rows(folder: str | Path, split: str) -> list[dict]:
    """One sample row per game ALFWorld plays in `<folder>/json_2.1.1/<split>` (as `collect_game_files` chooses them,
    in path order), plus one per trial whose game file cannot be read (its episode is an error row naming it)."""
    root = Path(folder) / "json_2.1.1" / split
    rows = []
    for traj in sorted(root.glob("*/*/traj_data.json")):
        trial = traj.parent
        why = why_not_played(str(trial))
        if why and "unreadable" not in why and "'solvable'" not in why:
            continue
        game = trial / "game.tw-pddl"
        try:
            task_type = json.loads(traj.read_text(encoding="utf-8")).get("task_type", "")
            goal = task_sentence(json.loads(game.read_text(encoding="utf-8"))["grammar"])
        except (OSError, ValueError, KeyError, TypeError, AttributeError):
            task_type, goal = trial.parent.name.split("-", 1)[0], ""
        rows.append({"split": split, "trial_id": trial.name, "annotation": 0, "task": trial.parent.name,
                     "task_type": task_type, "goal": goal, "plan": "", "pddl_params": "{}",
                     "source": str(game.relative_to(folder)), "gamefile": str(game)})
    return rows


class GameEnv(gym.Env):
    """One ALFWorld game file as roblm's step loop plays it (TextEnv's interface; the step limit is a wrapper's,
    `roblm.env.text_env.limited`): ALFWorld's words, admissible commands and `won`; a command the game does not
    admit changes nothing ("Nothing happens.", not ok)."""

    observation_space = action_space = gym.spaces.Text(max_length=1 << 20, charset=string.printable)

    def __init__(self, gamefile: str, logic: str = "file"):
        self.gamefile, self.logic = gamefile, logic
        self.game: Game | None = None
        self.steps, self.ended, self.goal, self.last = 0, False, (0, 1), ""

    def reset(self, *, seed=None, options=None) -> tuple[str, dict]:
        if self.game is None:
            self.game = load(self.gamefile, self.logic)
        self.last = self.game.reset()
        self.steps, self.ended = 0, False
        self.goal = (int(self.game.won), 1)
        return self.last, self._info()

    def _info(self) -> dict:
        return {"admissible_commands": self.game.admissible, "goal_conditions": self.goal,
                "won": bool(self.goal[0]), "steps": self.steps}

    def step(self, action: str) -> tuple[str, float, bool, bool, dict]:
        if self.game is None or self.ended:
            raise RuntimeError("step() after the episode ended: call reset()")
        cmd = str(action).strip()
        ok = cmd in self.game.admissible
        self.last = self.game.step(cmd) if ok else NOTHING
        self.steps += 1
        won = self.game.won
        self.goal = (int(won), 1)
        self.ended = won
        info = self._info() | {"action_read": cmd, "action_ok": ok, "action_reason": "" if ok else "not_admissible",
                               "stop_reason": "goal" if won else ""}
        return self.last, float(won), won, False, info

    def render(self) -> str:
        return self.last

    def snapshot(self) -> tuple:
        return self.game.save(), self.steps, self.ended, self.goal, self.last

    def restore(self, snap: tuple) -> None:
        game, self.steps, self.ended, self.goal, self.last = snap
        self.game.restore(game)
