"""ALFWorld's planner expert on its own game files: Fast Downward on the game's own domain and problem, from the start
or from the state a game is in, its plan said in the game's own command templates (as TextWorld's `policy_commands`
and ALFWorld's `AlfredExpert(expert_type="planner")` say it), each command checked admissible where it is said."""
from __future__ import annotations

import re
from pathlib import Path

from roblm.env.alfworld_files import game_data, load
from roblm.env.tw_pddl import Facts, Game
from roblm.fast_downward import solve

FD_SECONDS = 60.0
SEARCH = "astar(blind())"   # optimal, and its ties broken as TextWorld's planner breaks them (its walkthroughs)


def _section(text: str, head: str) -> tuple[int, int]:
    """Where the s-expression `(head ...)` stands in a PDDL text (start, end), balanced parentheses."""
    m = re.search(r"\(\s*" + re.escape(head) + r"\b", text, re.I)
    if not m:
        return -1, -1
    depth, i = 0, m.start()
    while i < len(text):
        depth += {"(": 1, ")": -1}.get(text[i], 0)
        if depth == 0:
            return m.start(), i + 1
        i += 1
    return m.start(), len(text)


def fd_texts(data: dict, game: Game, current: bool = False) -> tuple[str, str]:
    """The game's domain and problem as Fast Downward's translator takes them: the objects the actions name
    (`SinkType` in CleanObject's precondition), which TextWorld's translator finds among the problem's objects, made
    the domain's constants (Fast Downward reads an action's constants there only); `current`: the initial facts
    are the game's facts now (the file's own text where they are still its start's)."""
    named = game.domain.named_objects()
    consts = {o: game.problem.objects.get(o, t) for o, t in named.items()}
    domain = data["pddl_domain"]
    a, _ = _section(domain, ":predicates")
    domain = domain[:a] + "(:constants " + " ".join(f"{o} - {t}" for o, t in consts.items()) + ")\n " + domain[a:]
    problem = data["pddl_problem"]
    if current and _atoms(game.facts) != _atoms(Facts(game.problem.init)):
        a, b = _section(problem, ":init")
        problem = problem[:a] + "(:init\n  " + "\n  ".join(f"({' '.join(x)})" for x in sorted(_atoms(game.facts))) + \
            "\n )" + problem[b:]
    a, b = _section(problem, ":objects")
    objects = " ".join(f"{o} - {t}" for o, t in game.problem.objects.items() if o not in consts)
    return domain, problem[:a] + f"(:objects {objects})" + problem[b:]


def _atoms(facts: Facts) -> set[tuple]:
    return {(pred, *args) for pred, s in facts.by_pred.items() for args in s}


def plan_commands(path: str | Path, logic: str = "file", time_limit: float = FD_SECONDS) -> list[str]:
    """The game's commands along Fast Downward's plan from its start."""
    data = game_data(path, logic)
    game = load(path, logic)
    plan = plan_from(game, data, time_limit)
    if plan is None:
        raise RuntimeError(f"{path}: Fast Downward found no plan")
    return plan


def plan_from(game: Game, data: dict, time_limit: float = FD_SECONDS, search: str = SEARCH) -> list[str] | None:
    """Fast Downward's plan from the state `game` is in, as the game's commands ([] where the goal holds; None
    where it finds none); the game is left in that state."""
    if game.won:
        return []
    domain, problem = fd_texts(data, game, current=True)
    res = solve(domain, problem, time_limit, search=search)
    if not res.solved:
        return None
    snap, out = game.save(), []
    try:
        for op in res.fd_plan:
            name, *args = op.strip("()").lower().split()
            schema = game.domain.schemas[name]
            cmd = game.command(name, dict(zip((p for p, _ in schema.params), args)))
            if cmd not in game.admissible:
                raise RuntimeError(f"{game.source}: Fast Downward's step {op!r} ({cmd!r}) is not admissible where "
                                   f"it stands")
            game.step(cmd)
            out.append(cmd)
    finally:
        game.restore(snap)
    return out
