"""ALFWorld's PDDL problem of an episode (its `initial_state.pddl`), written from roblm's scene as ALFWorld's own
data writes it from THOR's (`augment_pddl_states.py`): for `alfworld-generate`, to play the same game in both
engines (benchmarks/alfworld_games.py)."""
from __future__ import annotations

from roblm.alfred.objects import MOVABLE_RECEPTACLES, ObjectTypes
from roblm.env.alfworld_dialect import LAMPS, OPENABLE, TREATABLE, AlfworldGame, loc_key, pddl_name

GOAL = ";; the goal: ALFWorld's goal library's, for the task type (benchmarks/alfworld_games.py fills it in)"


def location(key: tuple[int, int, int, int]) -> str:
    """ALFRED's location name, `loc|x|z|rotation|horizon` (0.25 m grid, quarter turns), as PDDL spells it."""
    return pddl_name("loc|" + "|".join(map(str, key)))


def problem(game: AlfworldGame, types: ObjectTypes, goal: str = GOAL) -> str:
    """The PDDL problem of `game`'s episode at its start: every object of the scene, the receptacles the agent can go
    to at their interaction poses, what lies in what, ALFWorld's openable types, the lamps in the receptacle they are
    used from; `goal`: the `(:goal ...)` section and the problem's closing parenthesis (ALFWorld's goal library)."""
    sim = game.sim
    recs = list(game.receptacles)
    fixed = set(recs)
    objects = [o for o in sim.object_ids() if o not in fixed and sim.present(o)]
    kind = lambda o: sim.object(o).type   # noqa: E731
    where = {r: location(game.loc[r]) for r in recs}
    start = location(loc_key(sim.scene.agent))
    host = {lamp: h for h, lamps in game.host.items() for lamp in lamps}
    otypes = sorted({kind(o) for o in objects})
    rtypes = sorted({kind(r) for r in recs})
    n = pddl_name
    head = ["agent1 - agent"] + [f"{t}Type - otype" for t in otypes] + [f"{t}Type - rtype" for t in rtypes]
    head += [f"{n(o)} - object" for o in sorted(objects)] + [f"{n(r)} - receptacle" for r in sorted(recs)]
    head += [f"{loc} - location" for loc in sorted(set(where.values()) | {start})]
    init = [f"(receptacleType {n(r)} {kind(r)}Type)" for r in recs]
    init += [f"(objectType {n(o)} {kind(o)}Type)" for o in objects]
    # roblm's simulator puts anything in any receptacle (ALFWorld's data: ALFRED's compatibility table), so that
    # both engines play by one rule here (docs/agents.md)
    init += [f"(canContain {rt}Type {ot}Type)" for rt in rtypes for ot in otypes]
    init += [f"(pickupable {n(o)})" for o in objects if sim.object(o).movable]
    init += [f"(isReceptacleObject {n(o)})" for o in objects if kind(o) in MOVABLE_RECEPTACLES]
    init += [f"(openable {n(r)})" for r in recs if kind(r) in OPENABLE]
    init += [f"(atLocation agent1 {start})"]
    init += [f"(opened {n(r)})" for r in recs if kind(r) in OPENABLE and sim.is_("open", r)]
    init += [f"(cleanable {n(o)})" for o in objects if kind(o) in TREATABLE["CleanObject"]]
    init += [f"(heatable {n(o)})" for o in objects if kind(o) in TREATABLE["HeatObject"]]
    init += [f"(coolable {n(o)})" for o in objects if kind(o) in TREATABLE["CoolObject"]]
    init += [f"(toggleable {n(o)})" for o in objects if kind(o) in LAMPS]
    init += [f"(isOn {n(o)})" for o in objects if kind(o) in LAMPS and sim.is_("on", o)]
    init += [f"(sliceable {n(o)})" for o in objects if sim.object(o).sliceable]   # what the dialect slices
    for o in objects:
        c = sim.container(o) or host.get(o)
        if c is None:
            continue
        pred = "inReceptacleObject" if c not in where else "inReceptacle"
        init.append(f"({pred} {n(o)} {n(c)})")
        top = c if c in where else sim.top(c)
        if top in where:
            init.append(f"(objectAtLocation {n(o)} {where[top]})")
    init += sorted(f"(receptacleAtLocation {n(r)} {where[r]})" for r in recs)
    return "\n".join([f"(define (problem plan_{n(game.episode.trial_id)})", "(:domain alfred)", "(:objects", *head, ")", "(:init",
                      *init, ")", goal, ""])
