"""The prepared-data interface: what evaluation reads (sample rows, trajectories, scenes) from `roblm prepare`'s
folder or, for per-trajectory runs without one, straight from the ALFRED archive."""
from __future__ import annotations

import json
import os
from collections import OrderedDict
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path


from roblm import storage
from roblm.alfred.scene import Scene, SceneBuilder
from roblm.alfred.trajectories import DataError, SkipReport, Trajectory, TrajectoryStore, iter_trajectories
from roblm.dataset.plan import Plan

EVIDENCE = "evidence.json"
TRAJECTORIES = "trajectories"    # <out>/trajectories/<split>.jsonl.gz: the parsed trajectories


# what the model reads: the goal; the goal and ALFRED's step-by-step descriptions; the goal and the first of them
INSTRUCTIONS = ("goal", "steps", "first")
STEPS_COLUMN = "instructions_steps"
FIRST_COLUMN = "instructions_first"
INSTRUCTION_COLUMNS = {"steps": STEPS_COLUMN, "first": FIRST_COLUMN}


def steps_text(descriptions) -> str:
    """ALFRED's step descriptions (`high_descs`) as one text: each whitespace-folded, ended with a period, joined
    by a space (`Turn left to the counter. Pick up the apple. ...`)."""
    out = []
    for d in descriptions:
        d = " ".join(str(d).split()).rstrip(" .")
        if d:
            out.append(d + ".")
    return " ".join(out)


def prompt(row: dict, context_col: str | None, instructions: str = "goal") -> tuple[str, str, str]:
    """(goal, context, steps) of a sample row as the model reads them: `Goal [<SEP> Steps] [<SEP> Context] <BOS>`."""
    if instructions not in INSTRUCTIONS:
        raise ValueError(f"instructions must be one of {', '.join(INSTRUCTIONS)}, not {instructions!r}")
    col = INSTRUCTION_COLUMNS.get(instructions)
    if col and col not in row:
        raise KeyError(f"the prepared data has no {col!r} column: run roblm prepare again")
    return row["goal"], row[context_col] if context_col else "", row[col] if col else ""


def context_column(mode: str, symbols: bool = False) -> str | None:
    """Column of the prepared dataset holding a context mode's text (None for `none`)."""
    return None if mode == "none" else f"context_{mode}_{'symbols' if symbols else 'words'}"


def default_object_types(layouts: str) -> str:
    """`ai2thor_object_types.csv` beside the layouts folder, unless ROBLM_OBJECT_TYPES says otherwise."""
    return os.environ.get("ROBLM_OBJECT_TYPES") or str(Path(layouts).parent / "ai2thor_object_types.csv")


def evaluation_builder(layouts: str, object_types: str, trajectories, data: str | os.PathLike | None = None
                       ) -> SceneBuilder:
    """Scenes for evaluation: with the evidence `roblm prepare` saved in `data` (the scenes its contexts describe),
    else with the evidence of the given trajectories."""
    types = object_types or default_object_types(layouts)
    evidence = Path(data) / EVIDENCE if data else None
    if evidence is not None and evidence.is_file():
        builder = SceneBuilder(layouts, types)
        builder.load_evidence(evidence)
        return builder
    return SceneBuilder(layouts, types, trajectories)


def evaluation_trajectories(alfred: str | os.PathLike | None, data: str | os.PathLike | None, splits,
                            report: SkipReport | None = None) -> list[Trajectory]:
    """The splits' trajectories: from `roblm prepare`'s copy in `data` where it has every split (a fraction of a
    second, where streaming the archive takes seconds in every simulator actor), else read from `alfred`."""
    return list(evaluation_store(alfred, data, splits, report).values())


def evaluation_store(alfred: str | os.PathLike | None, data: str | os.PathLike | None, splits,
                     report: SkipReport | None = None) -> Mapping[tuple[str, str], Trajectory]:
    """The splits' trajectories keyed (split, trial_id): prepare's copy, each parsed when first used, else read
    from `alfred` now."""
    files = [Path(data) / TRAJECTORIES / f"{s}.jsonl.gz" for s in splits] if data else []
    if files and all(f.is_file() for f in files):
        store = TrajectoryStore(files)
        if report is not None:
            report.loaded.update(split for split, _ in store)
        return store
    if alfred is None:
        raise FileNotFoundError(f"no prepared trajectories for {','.join(splits)} under {data} and no ALFRED folder")
    return {(t.split, t.trial_id): t for t in iter_trajectories(alfred, splits, report)}


def scene_words(row: dict) -> frozenset[str]:
    """The object words of a sample's scene, read from its scene-knowledge context."""
    text = row["context_scene_knowledge_words"]
    return frozenset(w.strip() for w in text.split("=", 1)[1].rstrip("]").split(",") if w.strip())


def domain_words(rows: list[dict]) -> frozenset[str]:
    """The object words of every scene in `rows`: what a no-context model may name when constrained."""
    return frozenset().union(*(scene_words(r) for r in rows)) if rows else frozenset()


def splits_domain(data: str, splits) -> frozenset[str]:
    """The object words of every scene of the splits' prepared samples."""
    col = ["context_scene_knowledge_words"]
    return domain_words([r for s in splits for r in
                         storage.read_parquet(Path(storage.local(data)) / f"{s}.parquet", columns=col).to_dict("records")])


def trajectory_row(traj: Trajectory) -> dict:
    """A trajectory as one sample row (its first annotation's goal; no contexts): per-trajectory runs."""
    a = traj.annotations[0] if traj.annotations else None
    return {"split": traj.split, "trial_id": traj.trial_id, "task": traj.task, "annotation": a.index if a else 0,
            "task_type": traj.task_type, "floor_plan": traj.floor_plan, "goal": " ".join(a.goal.split()) if a else "",
            "plan": Plan.of(traj).text(), "pddl_params": json.dumps(traj.pddl_params, sort_keys=True),
            "source": traj.source}


def data_error_row(err: DataError, splits) -> dict:
    """A trajectory that could not be read, as a sample row that carries its error (count in = count out)."""
    parts = err.source.split("!")[-1].split("/")
    return {"split": next((s for s in splits if f"/{s}/" in err.source), ""),
            "trial_id": parts[-2] if len(parts) >= 2 else "", "task": parts[-3] if len(parts) >= 3 else "",
            "annotation": 0, "task_type": None, "goal": "", "plan": "", "source": err.source,
            "data_error": str(err)}


SCENES_KEPT = 2048   # a sweep over both validation splits needs about 500


@dataclass
class World:
    """The splits' trajectories and their initial scenes, each built when first needed; the SCENES_KEPT most
    recently used are kept (a simulator actor's memory stays flat over a split of any size)."""

    alfred: str | None
    layouts: str
    data: str | None
    splits: tuple[str, ...]
    object_types: str = ""
    report: SkipReport = field(default_factory=SkipReport)

    def __post_init__(self):
        data = storage.local(self.data)
        self.trajectories = evaluation_store(self.alfred, data, self.splits, self.report)
        # the trajectories are read for evidence only where prepare saved none
        self.builder = evaluation_builder(self.layouts, self.object_types, self.trajectories.values(), data)
        self.scenes: OrderedDict = OrderedDict()

    def trajectory(self, split: str, trial_id: str) -> Trajectory:
        t = self.trajectories.get((split, trial_id))
        if t is None:
            raise LookupError(f"trajectory {split}/{trial_id} not found under {self.data or self.alfred}")
        return t

    def scene(self, split: str, trial_id: str) -> Scene:
        key = (split, trial_id)
        if key in self.scenes:
            self.scenes.move_to_end(key)
            return self.scenes[key]
        scene = self.scenes[key] = self.builder.build(self.trajectory(split, trial_id))
        if len(self.scenes) > SCENES_KEPT:
            self.scenes.popitem(last=False)
        return scene


def load_samples(data: str | None, splits, max_samples: int | None = None, world: World | None = None,
                 contexts: tuple[str, ...] | None = None) -> dict[str, list[dict]]:
    """Sample rows per split: the prepared annotations of `data`, or with `world` one row per trajectory (and one
    per trajectory that could not be read), in load order; `max_samples` keeps the first N of each split;
    `contexts`: of the context_* columns only these (None: all)."""
    out: dict[str, list[dict]] = {s: [] for s in splits}
    if world is not None:
        for t in world.trajectories.values():
            out[t.split].append(trajectory_row(t))
        for e in world.report.errors:
            r = data_error_row(e, splits)
            out.setdefault(r["split"], []).append(r)
    else:
        for s in splits:
            path = Path(storage.local(data)) / f"{s}.parquet"
            columns = None
            if contexts is not None and path.is_file():   # rows go to every actor: only the contexts read there
                import pyarrow.parquet as pq
                columns = [c for c in pq.read_schema(path).names if not c.startswith("context_") or c in contexts]
            table = storage.read_parquet(path, columns=columns)
            out[s] = (table.iloc[:max_samples] if max_samples else table).to_dict("records")
    return {s: rows[:max_samples] if max_samples else rows for s, rows in out.items()}
