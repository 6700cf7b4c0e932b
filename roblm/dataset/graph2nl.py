"""Graph2NL: a networkx scene graph linearised into text, per the RobLM paper's relation table."""
from __future__ import annotations

import math
from dataclasses import dataclass

import networkx as nx

from roblm.alfred.objects import ObjectTypes
from roblm.alfred.scene import Scene

# scene_graph_in (beyond the paper): the scene graph with each object linked only to the receptacle it lies in
CONTEXT_MODES = ("none", "scene_knowledge", "scene_graph", "full", "scene_graph_in")

# (lower bound exclusive, word, symbol), checked top-down; the last row catches the rest.
DISTANCE = ((5.0, "distant", "a"), (4.0, "far", "b"), (3.0, "reachable", "c"), (2.0, "near", "d"),
            (1.0, "close", "e"), (0.5, "closer", "f"), (0.1, "next", "g"), (-math.inf, "in", "h"))
YAW = {"right": "i", "back": "j", "left": "k", "front": "l"}
PITCH = {"above": "m", "below": "n"}
AGENT = "agent"


@dataclass(frozen=True)
class Relation:
    distance: float
    yaw: float      # degrees clockwise from the agent's heading
    pitch: float    # degrees, positive up

    def words(self) -> tuple[str, str, str]:
        d = next(w for lo, w, _ in DISTANCE if self.distance > lo)
        return d, ("above" if self.pitch >= 0 else "below"), yaw_word(self.yaw)

    def symbols(self) -> str:
        d, p, y = self.words()
        return next(s for _, w, s in DISTANCE if w == d) + PITCH[p] + YAW[y]


def yaw_word(yaw: float) -> str:
    y = yaw % 360.0
    if 45 <= y < 135:
        return "right"
    if 135 <= y < 225:
        return "back"
    if 225 <= y < 315:
        return "left"
    return "front"


def relation(a: tuple[float, float, float], b: tuple[float, float, float], heading: float) -> Relation:
    """Where b is seen from a, for an observer facing `heading` (THOR rotation: 0 is +z, 90 is +x)."""
    dx, dy, dz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    flat = math.hypot(dx, dz)
    bearing = math.degrees(math.atan2(dx, dz))
    return Relation(math.sqrt(flat * flat + dy * dy), (bearing - heading) % 360.0, math.degrees(math.atan2(dy, flat)))


def scene_graph(scene: Scene, types: ObjectTypes | None = None, link_radius: float = 1.5,
                lies_in: dict[str, str] | None = None) -> nx.DiGraph:
    """Agent and object nodes; agent->object edges, and receptacle->object edges for compatible types within reach
    (with `lies_in`, object id -> receptacle id: only the receptacle each object lies in)."""
    g = nx.DiGraph()
    a = scene.agent
    apos = (a.x, a.y, a.z)
    g.add_node(AGENT, word="-", pos=apos)
    objs = [o for o in scene.objects.values() if not o.from_plans]
    for o in objs:
        g.add_node(o.object_id, word=o.word, pos=o.position, receptacle=o.receptacle)
        g.add_edge(AGENT, o.object_id, rel=relation(apos, o.position, a.rotation))
    recs = [o for o in objs if o.receptacle]
    for o in objs:
        if not o.movable:
            continue
        if lies_in is not None:   # a receptacle known only from plans stands for the context's one of its type nearest it
            rid = _context_receptacle(scene, lies_in.get(o.object_id), recs)
            linked = [r for r in recs if r.object_id == rid and rid != o.object_id]
        else:   # domain knowledge only (type compatibility and distance): never the plan-derived containment
            linked = [r for r in recs if r.object_id != o.object_id
                      and math.dist(r.position, o.position) <= link_radius
                      and (types is None or types.compatible(o.type, r.type))]
        for r in linked:
            g.add_edge(r.object_id, o.object_id, rel=relation(r.position, o.position, a.rotation))
    return g


def _context_receptacle(scene: Scene, rid: str | None, recs: list) -> str | None:
    r = scene.objects.get(rid) if rid else None
    if r is None or not r.from_plans:
        return rid
    same = [c for c in recs if c.type == r.type]
    return min(same, key=lambda c: (math.dist(c.position, r.position), c.object_id)).object_id if same else None


def path_text(g: nx.DiGraph, path: list[str], symbols: bool) -> str:
    parts = ["-"]
    for u, v in zip(path, path[1:]):
        rel: Relation = g.edges[u, v]["rel"]
        parts.append(rel.symbols() if symbols else " ".join(rel.words()))
        parts.append(g.nodes[v]["word"])
    return " ".join(parts)


def target_paths(g: nx.DiGraph, target: str, cutoff: int = 2, max_paths: int = 3) -> list[list[str]]:
    """Simple paths agent -> target of at most `cutoff` edges, shortest in metres first."""
    paths = list(nx.all_simple_paths(g, AGENT, target, cutoff=cutoff))
    length = lambda p: sum(g.edges[u, v]["rel"].distance for u, v in zip(p, p[1:]))
    paths.sort(key=lambda p: (len(p), round(length(p), 6), p))
    # The direct path first, then the receptacles that may hold it (the interesting part).
    return paths[:max_paths]


def target_words(pddl_params: dict) -> list[str]:
    """Object words the goal is about: target, movable receptacle, lamp (sliced targets are their whole object)."""
    words = []
    for k in ("object_target", "mrecep_target", "toggle_target"):
        v = str(pddl_params.get(k) or "")
        if v:
            words.append(v.removesuffix("Sliced").lower())
    return words


def graph2nl(scene: Scene, mode: str, pddl_params: dict | None = None, symbols: bool = False,
             types: ObjectTypes | None = None, cutoff: int = 2, max_paths: int = 3, max_instances: int = 3,
             lies_in: dict[str, str] | None = None) -> str:
    """The context text of `scene` for one of CONTEXT_MODES, in words or in 3-letter symbols; `scene_graph_in`
    needs `lies_in` (object id -> receptacle id, inferred without the trajectory's own plan)."""
    if mode not in CONTEXT_MODES:
        raise ValueError(f"context mode {mode!r} is not one of {CONTEXT_MODES}")
    if mode == "scene_graph_in" and lies_in is None:
        raise ValueError("context mode scene_graph_in needs where each object lies (lies_in)")
    if mode == "none":
        return ""
    head = f"[{scene.room_type}="
    if mode == "scene_knowledge":
        return head + " " + ", ".join(sorted({t.lower() for t in scene.object_types})) + "]"
    g = scene_graph(scene, types, lies_in=lies_in if mode == "scene_graph_in" else None)
    a = scene.agent
    apos = (a.x, a.y, a.z)
    if mode == "full":
        objs = sorted((o for o in scene.objects.values() if not o.from_plans), key=lambda o: (math.dist(apos, o.position), o.object_id))
        return head + " " + " ".join(path_text(g, [AGENT, o.object_id], symbols) for o in objs) + "]"
    chunks = []
    for w in target_words(pddl_params or {}):
        inst = sorted((o for o in scene.instances(w) if not o.from_plans), key=lambda o: (math.dist(apos, o.position), o.object_id))[:max_instances]
        for o in inst:
            chunks += [path_text(g, p, symbols) for p in target_paths(g, o.object_id, cutoff, max_paths)]
    return head + " " + " ".join(chunks) + "]"
