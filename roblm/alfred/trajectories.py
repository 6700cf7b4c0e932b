"""ALFRED trajectories: typed records loaded from a json_2.1.0 folder or its .tar.xz archive."""
from __future__ import annotations

import gzip
import json
import os
import re
import tarfile
from collections import Counter, OrderedDict
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Iterator

from roblm.errors import CorruptFile, UserError

TASK_TYPES = (
    "pick_and_place_simple",
    "pick_two_obj_and_place",
    "look_at_obj_in_light",
    "pick_clean_then_place_in_recep",
    "pick_heat_then_place_in_recep",
    "pick_cool_then_place_in_recep",
    "pick_and_place_with_movable_recep",
)
SPLITS = ("train", "valid_seen", "valid_unseen", "tests_seen", "tests_unseen")
HIGH_ACTIONS = (
    "GotoLocation", "PickupObject", "PutObject", "CoolObject",
    "HeatObject", "CleanObject", "SliceObject", "ToggleObject",
)


STATE_CHANGES = ("CleanObject", "HeatObject", "CoolObject")   # high-level steps on the object held


class DataError(UserError):
    """A trajectory file that cannot be read; names the file and the field."""

    def __init__(self, source: str, field_name: str, message: str):
        self.source, self.field, self.message = source, field_name, message
        super().__init__(f"{source}: field {field_name!r}: {message}")

    @property
    def reason(self) -> str:
        return f"{self.field}: {self.message}"


@dataclass(frozen=True)
class Pose:
    """Agent pose in metres and degrees (rotation about y, camera horizon)."""

    x: float
    z: float
    rotation: int
    horizon: int
    y: float = 0.9

    @classmethod
    def from_loc(cls, loc: str) -> "Pose":
        """Parse ALFRED's `loc|x|z|rotation|horizon` (0.25 m grid, quarter turns)."""
        _, x, z, rot, hor = loc.split("|")
        return cls(int(x) * 0.25, int(z) * 0.25, (int(rot) % 4) * 90, int(hor))

    @property
    def grid(self) -> tuple[int, int]:
        return round(self.x / 0.25), round(self.z / 0.25)


@dataclass(frozen=True)
class Step:
    """One high-level step: discrete action with argument words and the planner's instance ids."""

    action: str
    args: tuple[str, ...]
    object_id: str | None = None          # planner_action.objectId (object, or the receptacle for Heat/Cool/Clean)
    receptacle_id: str | None = None      # PutObject's receptacleObjectId, Pickup's source receptacle
    location: Pose | None = None          # GotoLocation's target pose
    source_receptacle: tuple[str, tuple[float, float, float]] | None = None  # Pickup: (type, position)


@dataclass(frozen=True)
class Annotation:
    goal: str
    step_descriptions: tuple[str, ...]
    index: int


@dataclass(frozen=True)
class ObjectPose:
    name: str
    type: str
    position: tuple[float, float, float]
    rotation: tuple[float, float, float]

    @property
    def object_id(self) -> str:
        return object_id(self.type, self.position)


@dataclass(frozen=True)
class Trajectory:
    trial_id: str
    split: str
    task: str                    # folder name, e.g. pick_and_place_simple-Book-None-Desk-314
    task_type: str
    floor_plan: str
    pddl_params: dict[str, Any]
    steps: tuple[Step, ...]      # without the final NoOp
    low_action_count: int
    agent_pose: Pose
    object_poses: tuple[ObjectPose, ...]
    object_toggles: tuple[dict[str, Any], ...]
    dirty_and_empty: bool
    annotations: tuple[Annotation, ...]
    source: str = ""

    @property
    def scene_number(self) -> int:
        return int(self.floor_plan.removeprefix("FloorPlan"))


def object_id(type_: str, position: tuple[float, float, float]) -> str:
    """AI2-THOR objectId of an object at `position` (x, y, z rounded to two decimals)."""
    x, y, z = position
    return f"{type_}|{x:+06.2f}|{y:+06.2f}|{z:+06.2f}"


def parse_object_id(oid: str) -> tuple[str, tuple[float, float, float]]:
    """Type and position of an objectId such as `Sink|+00.02|+00.77|-01.71|SinkBasin`."""
    parts = oid.split("|")
    # A fifth part names a sub-object: `SinkBasin` of a sink, `TomatoSliced_1` of a tomato.
    type_ = parts[4].split("_")[0] if len(parts) > 4 else parts[0]
    return type_, (float(parts[1]), float(parts[2]), float(parts[3]))


def _coordinate(raw: Any) -> tuple[str, tuple[float, float, float]]:
    """Planner coordinates `[type, [4x, 4x, 4z, 4z, 4y, 4y]]` to (type, (x, y, z))."""
    type_, c = raw
    return type_, (c[0] / 4.0, c[4] / 4.0, c[2] / 4.0)


class _Reader:
    """Typed field access that names the file and field on failure."""

    def __init__(self, source: str):
        self.source = source

    def get(self, obj: Any, key: str | int, typ: type | tuple[type, ...], path: str) -> Any:
        try:
            value = obj[key]
        except (KeyError, IndexError, TypeError):
            raise DataError(self.source, path, "missing") from None
        if not isinstance(value, typ) or (typ in (int, float) and isinstance(value, bool)):
            raise DataError(self.source, path, f"expected {getattr(typ, '__name__', typ)}, got {type(value).__name__}")
        return value


def _high_steps(r: _Reader, plan: dict, source: str) -> list[Step]:
    """The plan's high-level steps (NoOps dropped), each checked, with what ALFRED's planner names."""
    steps = []
    held = None
    for i, hp in enumerate(r.get(plan, "high_pddl", list, "plan.high_pddl")):
        p = f"plan.high_pddl[{i}]"
        da = r.get(hp, "discrete_action", dict, p + ".discrete_action")
        action = r.get(da, "action", str, p + ".discrete_action.action")
        args = r.get(da, "args", list, p + ".discrete_action.args")
        if action == "NoOp":
            continue
        if action not in HIGH_ACTIONS:
            raise DataError(source, p + ".discrete_action.action", f"unknown action {action!r}")
        if action in STATE_CHANGES and not any(args) and held:
            # 20 trajectories (19 train, 1 valid_seen) leave a clean/heat/cool step's argument empty; ALFRED's
            # step acts on the object in hand, which its planner_action names
            args = [held]
        held = args[0] if action == "PickupObject" and args else None if action == "PutObject" else held
        pa = r.get(hp, "planner_action", dict, p + ".planner_action")
        loc = Pose.from_loc(pa["location"]) if action == "GotoLocation" and "location" in pa else None
        if action == "GotoLocation" and loc is None:
            raise DataError(source, p + ".planner_action.location", "missing")
        src = _coordinate(pa["coordinateReceptacleObjectId"]) if action == "PickupObject" and "coordinateReceptacleObjectId" in pa else None
        steps.append(Step(action, tuple(str(a) for a in args), pa.get("objectId"), pa.get("receptacleObjectId"), loc, src))
    return steps


def parse_trajectory(raw: Any, split: str, source: str = "<memory>") -> Trajectory:
    """A Trajectory from the decoded contents of one traj_data.json; DataError on bad input."""
    r = _Reader(source)
    if not isinstance(raw, dict):
        raise DataError(source, "<root>", f"expected object, got {type(raw).__name__}")
    task_type = r.get(raw, "task_type", str, "task_type")
    if task_type not in TASK_TYPES:
        raise DataError(source, "task_type", f"unknown task type {task_type!r}")
    trial_id = r.get(raw, "task_id", str, "task_id")
    scene = r.get(raw, "scene", dict, "scene")
    floor_plan = r.get(scene, "floor_plan", str, "scene.floor_plan")
    init = r.get(scene, "init_action", dict, "scene.init_action")
    num = (int, float)
    pose = Pose(
        float(r.get(init, "x", num, "scene.init_action.x")), float(r.get(init, "z", num, "scene.init_action.z")),
        int(round(r.get(init, "rotation", num, "scene.init_action.rotation"))) % 360,
        int(round(r.get(init, "horizon", num, "scene.init_action.horizon"))),
        float(r.get(init, "y", num, "scene.init_action.y")),
    )
    poses = []
    for i, op in enumerate(r.get(scene, "object_poses", list, "scene.object_poses")):
        p = f"scene.object_poses[{i}]"
        name = r.get(op, "objectName", str, p + ".objectName")
        pos = r.get(op, "position", dict, p + ".position")
        rot = op.get("rotation", {}) if isinstance(op, dict) else {}
        xyz = tuple(float(r.get(pos, k, num, f"{p}.position.{k}")) for k in "xyz")
        poses.append(ObjectPose(name, name.split("_")[0], xyz, tuple(float(rot.get(k, 0.0)) for k in "xyz")))
    toggles = tuple(r.get(scene, "object_toggles", list, "scene.object_toggles"))
    dirty = bool(scene.get("dirty_and_empty", False))

    plan = r.get(raw, "plan", dict, "plan")
    steps = _high_steps(r, plan, source)
    if not steps:
        raise DataError(source, "plan.high_pddl", "empty plan")
    pddl = r.get(raw, "pddl_params", dict, "pddl_params")
    for k in ("object_target", "parent_target", "mrecep_target", "toggle_target", "object_sliced"):
        r.get(pddl, k, (str, bool), f"pddl_params.{k}")
    anns = []
    for i, a in enumerate(r.get(r.get(raw, "turk_annotations", dict, "turk_annotations"), "anns", list, "turk_annotations.anns")):
        p = f"turk_annotations.anns[{i}]"
        anns.append(Annotation(r.get(a, "task_desc", str, p + ".task_desc").strip(),
                               tuple(str(d) for d in r.get(a, "high_descs", list, p + ".high_descs")), i))
    low = r.get(plan, "low_actions", list, "plan.low_actions")
    task = Path(source).parent.parent.name if source.endswith("traj_data.json") else ""
    return Trajectory(trial_id, split, task, task_type, floor_plan, dict(pddl), tuple(steps), len(low), pose,
                      tuple(poses), toggles, dirty, tuple(anns), source)


def load_trajectory(path: str | os.PathLike, split: str | None = None) -> Trajectory:
    """Read one traj_data.json; the split defaults to the folder three levels up."""
    path = Path(path)
    split = split or path.parent.parent.parent.name
    try:
        raw = json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise DataError(str(path), "<json>", f"invalid JSON at line {e.lineno} column {e.colno}: {e.msg}") from None
    return parse_trajectory(raw, split, str(path))


def trajectory_from_record(rec: dict[str, Any]) -> Trajectory:
    """The Trajectory that `asdict` (as JSON) turned into `rec`: tuples and nested records restored."""
    xyz = lambda v: tuple(float(c) for c in v)
    steps = tuple(Step(s["action"], tuple(s["args"]), s["object_id"], s["receptacle_id"],
                       Pose(**s["location"]) if s["location"] else None,
                       (s["source_receptacle"][0], xyz(s["source_receptacle"][1])) if s["source_receptacle"] else None)
                  for s in rec["steps"])
    return Trajectory(
        rec["trial_id"], rec["split"], rec["task"], rec["task_type"], rec["floor_plan"], rec["pddl_params"], steps,
        rec["low_action_count"], Pose(**rec["agent_pose"]),
        tuple(ObjectPose(o["name"], o["type"], xyz(o["position"]), xyz(o["rotation"])) for o in rec["object_poses"]),
        tuple(rec["object_toggles"]), rec["dirty_and_empty"],
        tuple(Annotation(a["goal"], tuple(a["step_descriptions"]), a["index"]) for a in rec["annotations"]),
        rec["source"])


def save_trajectories(path: str | os.PathLike, trajs: Iterator[Trajectory] | list[Trajectory]) -> None:
    """Parsed trajectories as gzipped JSON lines, written atomically (for `roblm prepare`'s output)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    with gzip.open(tmp, "wt", encoding="utf-8") as f:
        for t in trajs:
            f.write(json.dumps(asdict(t), separators=(",", ":")) + "\n")
    tmp.replace(path)


class TrajectoryStore(Mapping):
    """The trajectories of `save_trajectories` files keyed (split, trial_id), each parsed on first use: an actor
    that simulates a part of a large split parses only that part (reading the files takes a tenth of parsing them).
    DataError names the file and line of a broken record."""

    # save_trajectories writes `asdict` of a Trajectory, whose first fields are trial_id and split
    _KEY = re.compile(r'\{"trial_id":\s*"([^"\\]*)",\s*"split":\s*"([^"\\]*)"')

    PARSED_KEPT = 2048   # parsed trajectories held, the most recently used: an actor's memory stays flat on train

    def __init__(self, paths):
        self._raw: dict[tuple[str, str], tuple[str, int, str]] = {}
        self._parsed: OrderedDict[tuple[str, str], Trajectory] = OrderedDict()
        for path in [paths] if isinstance(paths, (str, os.PathLike)) else paths:
            with gzip.open(path, "rt", encoding="utf-8") as f:
                for n, line in enumerate(f, 1):
                    m = self._KEY.match(line)
                    if m is None:   # another writer's key order: read the record for its key
                        rec = self._record(path, n, line)
                        key = (rec.get("split"), rec.get("trial_id"))
                    else:
                        key = (m.group(2), m.group(1))
                    self._raw[key] = (str(path), n, line)

    @staticmethod
    def _record(path, n: int, line: str) -> dict:
        try:
            return json.loads(line)
        except json.JSONDecodeError as e:
            raise DataError(f"{path}:{n}", "<record>", f"{type(e).__name__}: {e}") from None

    def __getitem__(self, key: tuple[str, str]) -> Trajectory:
        t = self._parsed.get(key)
        if t is not None:
            self._parsed.move_to_end(key)
            return t
        path, n, line = self._raw[key]
        try:
            t = trajectory_from_record(self._record(path, n, line))
        except (KeyError, TypeError, IndexError) as e:
            raise DataError(f"{path}:{n}", "<record>", f"{type(e).__name__}: {e}") from None
        self._parsed[key] = t
        if len(self._parsed) > self.PARSED_KEPT:
            self._parsed.popitem(last=False)
        return t

    def __iter__(self):
        return iter(self._raw)

    def __len__(self) -> int:
        return len(self._raw)


def load_trajectories(path: str | os.PathLike) -> list[Trajectory]:
    """The trajectories `save_trajectories` wrote; DataError names the file and line of a broken record."""
    return list(TrajectoryStore(path).values())


@dataclass
class SkipReport:
    """Every trajectory that was skipped, with its reason; nothing is dropped silently."""

    errors: list[DataError] = field(default_factory=list)
    loaded: Counter = field(default_factory=Counter)

    def add(self, err: DataError) -> None:
        self.errors.append(err)

    @property
    def by_reason(self) -> dict[str, int]:
        return dict(Counter(e.reason.split(":")[0] + ": " + e.message.split(" at line")[0] for e in self.errors))

    def as_dict(self) -> dict[str, Any]:
        return {"loaded": dict(self.loaded), "skipped": len(self.errors), "skipped_by_reason": self.by_reason,
                "skipped_files": [str(e) for e in self.errors]}


def find_json_root(alfred: str | os.PathLike) -> Path:
    """The json_2.1.0 folder or .tar.xz archive inside (or at) `alfred`."""
    p = Path(alfred)
    for cand in (p, p / "json_2.1.0", p / "json_2.1.0.tar.xz"):
        if cand.is_file() and cand.name.endswith((".tar.xz", ".tar")):
            return cand
        if cand.is_dir() and any((cand / s).is_dir() for s in SPLITS):
            return cand
    raise FileNotFoundError(f"no json_2.1.0 folder or json_2.1.0.tar.xz under {p} (set --alfred or ROBLM_ALFRED)")


def iter_trajectories(alfred: str | os.PathLike, splits: tuple[str, ...] | list[str] = ("train", "valid_seen", "valid_unseen"),
                      report: SkipReport | None = None) -> Iterator[Trajectory]:
    """Yield trajectories of `splits` in sorted path order; bad files raise, or go to `report` if given."""
    root = find_json_root(alfred)
    splits = tuple(splits)
    if root.is_dir():
        files = sorted(f for s in splits for f in (root / s).glob("*/*/traj_data.json"))
        items = ((str(f), f.parent.parent.parent.name, (lambda f=f: f.read_bytes())) for f in files)
        yield from _decode(items, report)
    else:
        # Archive order is not guaranteed: parse while streaming, then sort the (small) records.
        parsed = sorted(_decode(_tar_members(root, splits), report, count=False), key=lambda t: t.source.split("!")[-1])
        if report is not None:
            report.errors.sort(key=lambda e: e.source)
            report.loaded.update(t.split for t in parsed)
        yield from parsed


def _tar_members(archive: Path, splits: tuple[str, ...]) -> Iterator[tuple[str, str, Any]]:
    # Streamed: the archive is read once front to back, no unpacking to disk.
    try:
        yield from _tar_stream(archive, splits)
    except (tarfile.TarError, EOFError, OSError) as e:   # lzma's and gzip's errors are OSErrors
        if isinstance(e, (FileNotFoundError, PermissionError)):
            raise
        raise CorruptFile(archive, "tar archive of ALFRED's json files", e) from e


def _tar_stream(archive: Path, splits: tuple[str, ...]) -> Iterator[tuple[str, str, Any]]:
    with tarfile.open(archive, "r|*") as tf:
        for m in tf:
            parts = Path(m.name).parts
            if not m.isfile() or parts[-1] != "traj_data.json" or len(parts) < 4:
                continue
            split = parts[-4]
            if split in splits:
                data = tf.extractfile(m).read()
                yield f"{archive}!{m.name}", split, (lambda d=data: d)


def _decode(items, report: SkipReport | None, count: bool = True) -> Iterator[Trajectory]:
    for source, split, read in items:
        try:
            try:
                raw = json.loads(read())
            except (json.JSONDecodeError, UnicodeDecodeError) as e:
                raise DataError(source, "<json>", f"invalid JSON: {getattr(e, 'msg', e)}") from None
            traj = parse_trajectory(raw, split, source)
        except DataError as e:
            if report is None:
                raise
            report.add(e)
            continue
        if report is not None and count:
            report.loaded[split] += 1
        yield traj
