"""The expert of ALFWorld's own game files: Fast Downward on the game's own domain and problem, its plan said in the
game's own command templates (as ALFWorld's planner expert, `AlfredExpert(expert_type="planner")`, says it)."""
from __future__ import annotations

import re
from pathlib import Path

from roblm.env.alfworld_files import game_data, load
from roblm.planners.fd.solver import solve

FD_SECONDS = 60.0


def game_file(folder: str, split: str, trial_id: str) -> Path:
    found = sorted((Path(folder) / "json_2.1.1" / split).glob(f"*/{trial_id}/game.tw-pddl"))
    if not found:
        raise FileNotFoundError(f"no game.tw-pddl of {split}/{trial_id} under {folder}/json_2.1.1")
    return found[0]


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


def fd_texts(data: dict, game) -> tuple[str, str]:
    """The game's domain and problem as Fast Downward's translator takes them: the objects the actions name
    (`SinkType` in CleanObject's precondition), which TextWorld's translator finds among the problem's objects, made
    the domain's constants (Fast Downward reads an action's constants there only)."""
    named = game.domain.named_objects()
    consts = {o: game.problem.objects.get(o, t) for o, t in named.items()}
    domain = data["pddl_domain"]
    a, _ = _section(domain, ":predicates")
    domain = domain[:a] + "(:constants " + " ".join(f"{o} - {t}" for o, t in consts.items()) + ")\n " + domain[a:]
    problem = data["pddl_problem"]
    a, b = _section(problem, ":objects")
    objects = " ".join(f"{o} - {t}" for o, t in game.problem.objects.items() if o not in consts)
    return domain, problem[:a] + f"(:objects {objects})" + problem[b:]


def plan_commands(path: str | Path, logic: str = "file", time_limit: float = FD_SECONDS) -> list[str]:
    """The game's commands along Fast Downward's plan from its start, each checked admissible where it is said."""
    data = game_data(path, logic)
    game = load(path, logic)
    domain, problem = fd_texts(data, game)
    res = solve(domain, problem, time_limit)
    if not res.solved:
        raise RuntimeError(f"{path}: Fast Downward found no plan ({res.status}: {res.message[:200]})")
    game.reset()
    out = []
    for op in res.fd_plan:
        name, *args = op.strip("()").lower().split()
        schema = game.domain.schemas[name]
        binding = dict(zip((p for p, _ in schema.params), args))
        cmd = game.command(name, binding)
        if cmd not in game.admissible:
            raise RuntimeError(f"{path}: Fast Downward's step {op!r} ({cmd!r}) is not admissible where it stands")
        game.step(cmd)
        out.append(cmd)
    return out


def planned_commands(cfg, key: tuple) -> list[str]:
    split, trial_id, _ = key
    return plan_commands(game_file(cfg.alfworld_data, split, trial_id), cfg.alfworld_logic)
