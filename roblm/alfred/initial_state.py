"""ALFWorld's `initial_state.pddl` of a trial: AI2-THOR's own metadata at the trial's start, as ALFWorld wrote it
(every receptacle with its THOR id and interaction location, what lies in what, what opens): evidence for the
scenes roblm builds of trials that have no such file."""
from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

from roblm.alfred.trajectories import DataError, Pose

_FACT = re.compile(r"\(([A-Za-z]\w*)((?:\s+[^\s()]+)+)\s*\)")
_DECL = re.compile(r"(\S+)\s+-\s+(\w+)")


def thor_id(name: str) -> str:
    """A PDDL name as THOR spells the id: `Cabinet_bar__plus_00_dot_68_bar_...` -> `Cabinet|+00.68|...`."""
    for a, b in (("_minus_", "-"), ("_bar_", "|"), ("_plus_", "+"), ("_dot_", "."), ("_comma_", ",")):
        name = name.replace(a, b)
    return name


@dataclass(frozen=True)
class InitialState:
    """One trial's start as its `initial_state.pddl` gives it, in THOR's ids."""

    trial_id: str
    floor_plan: str
    receptacles: dict[str, Pose]                # fixed receptacle id -> the location ALFWorld interacts from
    types: dict[str, str]                       # every object and receptacle id -> its THOR type
    contained: dict[str, tuple[str, ...]]       # object id -> every receptacle it lies in (THOR: a pot on two burners)
    openable: frozenset[str] = frozenset()
    pickupable: frozenset[str] = frozenset()
    toggleable: frozenset[str] = frozenset()
    located: dict[str, Pose] = field(default_factory=dict)   # object id -> the location ALFWorld reaches it from
    source: str = field(default="", compare=False)


def parse_initial_state(text: str, trial_id: str, floor_plan: str, source: str = "<memory>") -> InitialState:
    """The `(:objects ...)` declarations and `(:init ...)` facts of an ALFWorld problem (its goal is not read)."""
    try:
        head, rest = text.split("(:objects", 1)[1].split("(:init", 1)
    except (IndexError, ValueError):
        raise DataError(source, "initial_state.pddl", "no (:objects ...) and (:init ...) sections") from None
    init = rest.split("(:goal", 1)[0]
    kinds = {name: kind for name, kind in _DECL.findall(head)}
    facts: dict[str, list[tuple[str, ...]]] = {}
    for pred, args in _FACT.findall(init):
        facts.setdefault(pred, []).append(tuple(args.split()))
    types = {thor_id(a[0]): a[1].removesuffix("Type") for a in facts.get("objectType", []) + facts.get(
        "receptacleType", []) if len(a) == 2}
    at = {thor_id(a[0]): a[1] for a in facts.get("receptacleAtLocation", []) if len(a) == 2}
    recs = {thor_id(n) for n, k in kinds.items() if k == "receptacle"}
    missing = sorted(r for r in recs if r not in at)
    if not recs or missing:
        raise DataError(source, "receptacleAtLocation", f"no location for {', '.join(missing[:3]) or 'any receptacle'}")
    try:
        where = {r: Pose.from_loc(thor_id(at[r])) for r in recs}
    except ValueError as e:
        raise DataError(source, "receptacleAtLocation", f"not a loc|x|z|rotation|horizon: {e}") from None
    contained: dict[str, tuple[str, ...]] = {}
    for a in facts.get("inReceptacle", []) + facts.get("inReceptacleObject", []):
        if len(a) == 2:
            contained[thor_id(a[0])] = contained.get(thor_id(a[0]), ()) + (thor_id(a[1]),)
    one = lambda p: frozenset(thor_id(a[0]) for a in facts.get(p, []) if a)   # noqa: E731
    try:
        located = {thor_id(a[0]): Pose.from_loc(thor_id(a[1])) for a in facts.get("objectAtLocation", []) if len(a) == 2}
    except ValueError as e:
        raise DataError(source, "objectAtLocation", f"not a loc|x|z|rotation|horizon: {e}") from None
    return InitialState(trial_id, floor_plan, where, types, contained, one("openable"), one("pickupable"),
                        one("toggleable"), located, source)


def read_initial_state(folder: str | Path) -> InitialState:
    """A trial folder's `initial_state.pddl`, with the floor plan its `traj_data.json` names."""
    folder = Path(folder)
    try:
        text = (folder / "initial_state.pddl").read_text()
        floor_plan = json.loads((folder / "traj_data.json").read_text())["scene"]["floor_plan"]
    except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError) as e:
        raise DataError(str(folder), "initial_state.pddl", f"unreadable: {type(e).__name__}: {e}") from None
    return parse_initial_state(text, folder.name, str(floor_plan), str(folder / "initial_state.pddl"))


def iter_initial_states(root: str | Path, errors: list | None = None) -> Iterator[InitialState]:
    """Every trial under `root` (a folder holding `json_2.1.1/`, or that folder) with an `initial_state.pddl`; a
    file that cannot be read is appended to `errors` (a DataError) and skipped, else raised."""
    root = Path(root)
    base = root / "json_2.1.1" if (root / "json_2.1.1").is_dir() else root
    if not base.is_dir():
        raise DataError(str(root), "--alfworld-data", "no such folder (it should hold json_2.1.1/)")
    for path in sorted(base.glob("*/*/*/initial_state.pddl")):
        try:
            yield read_initial_state(path.parent)
        except DataError as e:
            if errors is None:
                raise
            errors.append(e)
