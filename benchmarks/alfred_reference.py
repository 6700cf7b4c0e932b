"""ALFRED's own judge (`env/tasks.py` in ../shared/alfred/reference), loaded unchanged where a test or a benchmark
asks (never copied in).

Only the imports a judgement never reaches get stand-ins: the navigation graph (`graph.graph_obj`, built in
BaseTask.__init__) and OpenCV (`cv2`, imported by `gen.utils.game_util` for its image helpers). `gen.constants`,
`gen.goal_library`, `gen.utils.game_util` and `env.reward` are ALFRED's own files.
"""
from __future__ import annotations

import importlib
import json
import sys
import types
from pathlib import Path
from types import SimpleNamespace

_OWN = ("env", "gen", "graph", "cv2")


def load_tasks(reference: Path):
    """ALFRED's `env.tasks` module; sys.modules is left as it was (the module keeps its own globals)."""
    if not (reference / "env" / "tasks.py").is_file():
        raise FileNotFoundError(f"{reference}/env/tasks.py: ALFRED's evaluation code is not there")
    before = {k: v for k, v in sys.modules.items() if k.split(".")[0] in _OWN}
    graph, graph_obj = types.ModuleType("graph"), types.ModuleType("graph.graph_obj")
    graph_obj.Graph = lambda **kwargs: None     # the navigation graph serves dense rewards only
    graph.graph_obj = graph_obj
    stand_ins = {"graph": graph, "graph.graph_obj": graph_obj}
    try:
        import cv2  # noqa: F401  (a real OpenCV, where installed, is used as is)
    except ImportError:
        stand_ins["cv2"] = types.ModuleType("cv2")
    sys.modules.update(stand_ins)
    sys.path.insert(0, str(reference))
    try:
        for k in [k for k in sys.modules if k.split(".")[0] in ("env", "gen")]:
            del sys.modules[k]
        return importlib.import_module("env.tasks")
    finally:
        sys.path.remove(str(reference))
        for k in [k for k in sys.modules if k.split(".")[0] in _OWN]:
            del sys.modules[k]
        sys.modules.update(before)


class AlfredJudge:
    """ALFRED's task object of one trajectory, judging states given as THOR metadata and the env's sets."""

    def __init__(self, tasks_module, traj_data: dict, reward_config: Path):
        self.tasks = tasks_module
        self.env = SimpleNamespace(last_event=SimpleNamespace(metadata={"objects": [], "inventoryObjects": []}),
                                   cleaned_objects=set(), heated_objects=set(), cooled_objects=set())
        args = SimpleNamespace(reward_config=str(reward_config))
        self.task = tasks_module.get_task(traj_data["task_type"], traj_data, self.env, args)

    def __call__(self, metadata: dict, marks: dict[str, set[str]]) -> tuple[int, int]:
        self.env.cleaned_objects = set(marks["cleaned"])
        self.env.heated_objects = set(marks["heated"])
        self.env.cooled_objects = set(marks["cooled"])
        state = SimpleNamespace(metadata=metadata)
        self.env.last_event = state
        s, ts = self.task.goal_conditions_met(state)
        return int(s), int(ts)


def write_reward_config(path: Path) -> Path:
    # BaseTask reads a reward config at construction; goal_conditions_met never uses it
    path.write_text(json.dumps({"Generic": {}}))
    return path
