from roblm.alfred.trajectories import Pose
from roblm.sim.navigation import Navigator
from roblm.alfred.scene import load_layout
from tests.conftest import LAYOUTS


def test_route_actions_reach_goal():
    nav = Navigator(frozenset((x, z) for x in range(5) for z in range(3)))
    r = nav.route(Pose(0, 0, 0, 30), Pose(1.0, 0.5, 90, 60))
    # Four cells east and two north, facing east at the end, camera down two 15-degree steps.
    assert r.ok and r.actions.count("MoveAhead") == 6 and r.length_m == 1.5
    assert r.actions[-2:] == ("LookDown", "LookDown")
    x, z, h = 0, 0, 0
    step = {0: (0, 1), 1: (1, 0), 2: (0, -1), 3: (-1, 0)}
    for a in r.actions:
        if a == "MoveAhead":
            x, z = x + step[h][0], z + step[h][1]
        elif a == "RotateRight":
            h = (h + 1) % 4
        elif a == "RotateLeft":
            h = (h - 1) % 4
    assert (x, z, h) == (4, 2, 1)


def test_walls_and_bridges():
    grid = frozenset({(0, 0), (1, 0), (2, 0), (2, 1), (2, 2), (1, 2), (0, 2)})
    r = Navigator(grid).route(Pose(0, 0, 0, 0), Pose(0, 0.5, 0, 0))
    assert r.ok and r.actions.count("MoveAhead") == 6   # around the missing cells, not through them
    split = frozenset({(0, 0), (1, 0), (4, 0), (5, 0)})
    nav = Navigator(split)
    assert nav.bridges == 1 and nav.route(Pose(0, 0, 90, 0), Pose(1.25, 0, 90, 0)).ok


def test_real_layout():
    lay = load_layout(str(LAYOUTS), "FloorPlan7")
    nav = Navigator(lay.grid)
    r = nav.route(Pose(-0.75, 0.75, 0, 30), lay.receptacle_poses["Fridge|-00.04|+00.00|+02.18"])
    assert r.ok and r.length_m > 0
