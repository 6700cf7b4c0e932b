"""A* navigation on a scene's reachable grid: low-level MoveAhead / Rotate / Look actions between poses."""
from __future__ import annotations

import functools
import gc
from dataclasses import dataclass

import networkx as nx

from roblm.alfred.trajectories import Pose

# Heading in quarter turns -> grid step (THOR: rotation 0 faces +z, 90 faces +x).
STEP = {0: (0, 1), 1: (1, 0), 2: (0, -1), 3: (-1, 0)}
MAX_GAP = 3   # missing cells (0.25 m each) bridged between pieces of a split grid


@dataclass(frozen=True)
class Route:
    actions: tuple[str, ...]     # MoveAhead, RotateLeft, RotateRight, LookUp, LookDown
    length_m: float              # metres walked
    ok: bool = True
    reason: str = ""


class Navigator:
    """A* over (x, z, heading) states of one floor plan's grid, cached per start and goal."""

    def __init__(self, grid: frozenset[tuple[int, int]]):
        self.grid = grid
        g = nx.DiGraph()
        right, left, ahead = ({"acts": (a,), "weight": 1} for a in ("RotateRight", "RotateLeft", "MoveAhead"))
        # the edges in one call (a graph per floor plan, built as each run starts); one attribute dict per kind,
        # copied by networkx into each edge as add_edge would
        g.add_edges_from(edge for (x, z) in grid for r in range(4) for edge in (
            ((x, z, r), (x, z, (r + 1) % 4), right), ((x, z, r), (x, z, (r - 1) % 4), left),
            *((((x, z, r), (x + STEP[r][0], z + STEP[r][1], r), ahead),)
              if (x + STEP[r][0], z + STEP[r][1]) in grid else ())))
        self.graph = g
        self.bridges = self._bridge_components(max_gap=MAX_GAP)
        self.piece = {}
        for k, comp in enumerate(nx.weakly_connected_components(g)):
            for (x, z, _) in comp:
                self.piece[(x, z)] = k
        self._route = functools.lru_cache(maxsize=4096)(self._route_uncached)

    def _bridge_components(self, max_gap: int) -> int:
        """Join grid pieces split by a few missing cells (layouts miss some that THOR's agent walks through)."""
        cells = nx.Graph()
        cells.add_nodes_from(self.grid)
        cells.add_edges_from(((x, z), (x + dx, z + dz)) for (x, z) in self.grid for dx, dz in ((1, 0), (0, 1))
                             if (x + dx, z + dz) in self.grid)
        comps = sorted(nx.connected_components(cells), key=lambda c: (-len(c), min(c)))
        # each cell's piece, looked up (a union of every other piece per piece was quadratic in the pieces)
        piece_of = {c: j for j, comp in enumerate(comps) for c in comp}
        n = 0
        for i, comp in enumerate(comps[1:], 1):
            best = None
            for (x, z) in sorted(comp):
                for r, (dx, dz) in STEP.items():
                    for k in range(2, max_gap + 2):
                        j = piece_of.get((x + k * dx, z + k * dz))
                        if j is not None and j != i:   # another piece
                            if best is None or k < best[0]:
                                best = (k, (x, z), r)
                            break
                        if j == i:
                            break
            if best is None:
                continue
            k, (x, z), r = best
            dx, dz = STEP[r]
            a, b = (x, z), (x + k * dx, z + k * dz)
            self.graph.add_edge((*a, r), (*b, r), acts=("MoveAhead",) * k, weight=k)
            self.graph.add_edge((*b, (r + 2) % 4), (*a, (r + 2) % 4), acts=("MoveAhead",) * k, weight=k)
            n += 1
        return n

    def snap(self, pose: Pose, piece: int | None = None) -> tuple[int, int, int]:
        return self._snap(pose.x, pose.z, pose.rotation, piece)

    @functools.lru_cache(maxsize=8192)
    def _snap(self, x: float, z: float, rotation: int, piece: int | None) -> tuple[int, int, int]:
        """The grid state nearest a pose (poses can sit off the grid), optionally within one connected piece."""
        gx, gz = x / 0.25, z / 0.25
        cells = self.grid if piece is None else [c for c in self.grid if self.piece[c] == piece]
        cell = min(cells, key=lambda c: ((c[0] - gx) ** 2 + (c[1] - gz) ** 2, c))
        return cell[0], cell[1], int(round(rotation / 90.0)) % 4

    def route(self, start: Pose, goal: Pose) -> Route:
        """Low-level actions from `start` to `goal`, camera horizon included."""
        g = self.snap(goal)
        # A start off the grid (some ALFRED start poses are) snaps into the goal's piece of the grid.
        s = self.snap(start, self.piece[g[:2]])
        moves, length, ok, reason = self._route(s, g)
        dh = int(goal.horizon - start.horizon) // 15
        look = ("LookDown",) * dh if dh > 0 else ("LookUp",) * (-dh)
        return Route(moves + look, length, ok, reason)

    def waypoints(self, start: Pose, goal: Pose) -> tuple[float, ...]:
        """The cells a route from `start` to `goal` walks through, as flat x, z metres (for maps)."""
        g = self.snap(goal)
        s = self.snap(start, self.piece[g[:2]])
        try:
            path = nx.astar_path(self.graph, s, g, heuristic=lambda a, b: abs(a[0] - b[0]) + abs(a[1] - b[1]),
                                 weight="weight")
        except nx.NetworkXNoPath:
            return ()
        cells = [c[:2] for k, c in enumerate(path) if k == 0 or c[:2] != path[k - 1][:2]]
        return tuple(round(v * 0.25, 3) for c in cells for v in c)

    def _route_uncached(self, s: tuple[int, int, int], g: tuple[int, int, int]) -> tuple[tuple[str, ...], float, bool, str]:
        if not self.grid:
            return (), 0.0, False, "no_grid"
        h = lambda a, b: abs(a[0] - b[0]) + abs(a[1] - b[1])
        try:
            path = nx.astar_path(self.graph, s, g, heuristic=h, weight="weight")
        except nx.NetworkXNoPath:
            return (), 0.0, False, "no_path"
        acts = tuple(a for u, v in zip(path, path[1:]) for a in self.graph.edges[u, v]["acts"])
        return acts, 0.25 * acts.count("MoveAhead"), True, ""


@functools.lru_cache(maxsize=256)
def navigator(floor_plan: str, grid: frozenset[tuple[int, int]]) -> Navigator:
    # a floor plan's graph is some 10^4 small dicts, none in a cycle: the cyclic collector's passes while they are
    # made (over them and every object the run already holds) took half the time of building it
    collecting = gc.isenabled()
    gc.disable()
    try:
        return Navigator(grid)
    finally:
        if collecting:
            gc.enable()
