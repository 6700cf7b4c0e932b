"""ALFWorld's own game files (`json_2.1.1/<split>/<task>/<trial>/game.tw-pddl`) played as ALFWorld plays them: TextWorld's
PDDL engine (`tw_pddl`) with ALFWorld's names (`AlfredDemangler`), in the file's own logic or in ALFWorld 0.4.2's."""
from __future__ import annotations

import json
import re
from collections import Counter
from importlib import resources
from pathlib import Path

from roblm.env.tw_pddl import Game, GameFileError

LOGICS = ("file", "0.4.2")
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
