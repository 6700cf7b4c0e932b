"""What ALFRED's agent camera sees in AI2-THOR: pose, field of view, horizon and distance."""
from __future__ import annotations

import math
from functools import lru_cache
from typing import Iterable, Sequence

from roblm.alfred.trajectories import Pose

VISIBILITY_M = 1.5        # ALFRED's THOR setting visibilityDistance: the radius of the capsule around the agent's
                          # vertical axis within which THOR looks for visible objects
CAMERA_HEIGHT_M = 0.75    # ALFRED's CAMERA_HEIGHT_OFFSET: the camera above the agent's position
OBJECT_RADIUS_M = 0.1   # THOR's range test meets an object's collider, which reaches this far beyond its centre
HALF_FOV = math.radians(45.0)   # ALFRED's 90-degree field of view on square 300x300 frames
HORIZONS = tuple(range(-30, 61, 15))   # the camera horizons THOR allows, in ALFRED's 15-degree look steps

Point = tuple[float, float, float]


def camera(pose: Pose) -> Point:
    return pose.x, pose.y + CAMERA_HEIGHT_M, pose.z


def in_view(pose: Pose, point: Point, horizon: float | None = None, radius: float = 0.0) -> bool:
    """Whether `point` lies inside the camera's view frustum and within THOR's visibility distance.

    THOR (GetAllVisibleSimObjPhysics) takes the objects whose colliders overlap a capsule of radius
    visibilityDistance around the agent's vertical axis, then keeps those with a point in the camera's viewport;
    so the distance is horizontal, from the agent's axis to the collider (`radius` beyond the point), and the
    view test is the camera frustum."""
    cx, cy, cz = camera(pose)
    vx, vy, vz = point[0] - cx, point[1] - cy, point[2] - cz
    if vx * vx + vz * vz > (VISIBILITY_M + radius) ** 2:
        return False
    yaw = math.radians(pose.rotation)
    pitch = math.radians(pose.horizon if horizon is None else horizon)   # positive horizon looks down
    right = vx * math.cos(yaw) - vz * math.sin(yaw)
    ahead = vx * math.sin(yaw) + vz * math.cos(yaw)
    depth = ahead * math.cos(pitch) - vy * math.sin(pitch)
    up = ahead * math.sin(pitch) + vy * math.cos(pitch)
    if depth <= 1e-6:
        return False
    lim = depth * math.tan(HALF_FOV) + 1e-9
    return abs(right) <= lim and abs(up) <= lim


def could_see(pose: Pose, points: Iterable[Point]) -> bool:
    """In range and within the horizontal field of view at some camera horizon (cheap: for ranking poses)."""
    lim = math.degrees(HALF_FOV)
    for x, _, z in points:
        dx, dz = x - pose.x, z - pose.z
        if dx * dx + dz * dz <= VISIBILITY_M ** 2 and \
                abs((math.degrees(math.atan2(dx, dz)) - pose.rotation + 180.0) % 360.0 - 180.0) <= lim:
            return True
    return False


def any_in_view(pose: Pose, points: Iterable[Point], horizon: float | None = None, radius: float = 0.0) -> bool:
    return any(in_view(pose, p, horizon, radius) for p in points)


@lru_cache(maxsize=1 << 18)
def _any_in_view(pose: Pose, points: tuple[Point, ...], horizon: int, radius: float) -> bool:
    # The grounding search and candidate selection ask the same pose about the same points again and again
    # (a fixed receptacle's extent never moves): a pure function of its arguments, so its answers are kept.
    return any_in_view(pose, points, horizon, radius)


def seen_from(poses: Iterable[Pose | None]) -> frozenset[tuple[tuple[int, int], int, int]]:
    """The (grid cell, rotation, horizon) keys of the poses a fixed object was acted on from."""
    return frozenset((p.grid, p.rotation, p.horizon) for p in poses if p is not None)


def sees(pose: Pose, points: Sequence[Point], horizon: int | None = None, movable: bool = True,
         recorded: frozenset = frozenset()) -> bool:
    """The `visible` rule (the agent's camera at `pose`, tilted to `horizon`): a fixed object is seen from a pose a
    trajectory of its floor plan acted on it from; else some point of it (its centre, or for a fixed receptacle
    where objects were recorded on it) is in view, a movable object's collider counting OBJECT_RADIUS_M."""
    h = pose.horizon if horizon is None else horizon
    if not movable and (pose.grid, pose.rotation, h) in recorded:
        return True
    return _any_in_view(pose, tuple(points), h, OBJECT_RADIUS_M if movable else 0.0)


def nearest_in_view(pose: Pose, points: Sequence[Point]) -> Point | None:
    """The point of an extent in view and nearest the camera (where a put object lands on a receptacle)."""
    c = camera(pose)
    seen = [p for p in points if in_view(pose, p)]
    return min(seen, key=lambda p: (math.dist(c, p), p)) if seen else None


def look_actions(current: int, horizon: int) -> tuple[str, ...]:
    steps = (horizon - current) // 15
    return ("LookDown",) * steps if steps > 0 else ("LookUp",) * (-steps)
