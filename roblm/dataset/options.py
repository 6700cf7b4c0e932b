"""The options of every command that reads ALFRED or prepared samples, declared once: where the files are and which
samples (`SampleOptions`), and what a model reads of a sample (`ReadOptions`). A command takes the fields it uses
(`add_options(..., only=...)`); a command whose meaning needs another default says so (`defaults=`)."""
from __future__ import annotations

import os
from dataclasses import dataclass

from roblm.dataset.graph2nl import CONTEXT_MODES
from roblm.dataset.samples import INSTRUCTIONS
from roblm.options import opt

ALL_SPLITS = ("train", "valid_seen", "valid_unseen")   # prepare's and simulate's default: every split


@dataclass
class SampleOptions:
    """Where ALFRED's files and the prepared samples are, and which samples are read."""

    data: str | None = opt(os.environ.get("ROBLM_DATA", "results/demo/data"), "output folder of `roblm prepare` "
                           "(env ROBLM_DATA)")
    alfred: str | None = opt(os.environ.get("ROBLM_ALFRED", "../shared/alfred"), "folder holding json_2.1.0/ or "
                             "json_2.1.0.tar.xz (env ROBLM_ALFRED)")
    layouts: str | None = opt(os.environ.get("ROBLM_LAYOUTS", ""), "folder of FloorPlanN-layout.npy/-openable.json/"
                              "-objects.json (env ROBLM_LAYOUTS; default: <alfred>/layouts)")
    object_types: str = opt("", "ai2thor_object_types.csv (default: beside the layouts)")
    splits: tuple = opt(("valid_seen", "valid_unseen"), "comma-separated splits")
    max_samples: int = opt(0, "only the first N samples of each split (0: all)")
    alfworld_data: str = opt("", "a folder holding ALFWorld's json_2.1.1/ (what alfworld-download installs, "
                             "$ALFWORLD_DATA). roblm prepare: each trial's initial_state.pddl (THOR's metadata) gives its "
                             "floor plan's receptacles and where objects lie in the scenes of its other trials. --loop "
                             "step --dialect alfworld: its game files are the episodes, one row per game, the games "
                             "ALFWorld's AlfredTWEnv collects; --splits are folders of json_2.1.1/ (valid_seen: ALFWorld's "
                             "eval_in_distribution, valid_unseen: eval_out_of_distribution); --data and --alfred are "
                             "not read", metavar="DIR")


@dataclass(kw_only=True)   # (after a command's own required fields: TrainOptions(data, out))
class ReadOptions:
    """What a model reads of a sample besides its goal (Goal [<SEP> Steps] [<SEP> Context] <BOS> Plan)."""

    context: str | None = opt(None, "the Graph2NL context the model reads (default: a checkpoint's training "
                              "setting, else none)", choices=CONTEXT_MODES)
    symbols: bool | None = opt(None, "context as 3-letter relation symbols instead of words (default: a checkpoint's "
                               "training setting, else words)")
    instructions: str | None = opt(None, "goal: the goal sentence; steps: the goal and ALFRED's step-by-step "
                                   "descriptions (Goal <SEP> Steps [<SEP> Context] <BOS> Plan); first: the goal and the "
                                   "first step's description alone, in the same place (default: a checkpoint's "
                                   "training setting, else goal)", choices=INSTRUCTIONS)

    def read_defaults(self) -> None:
        """Unset with no checkpoint to take them from: the goal alone, no context, in words."""
        self.context, self.symbols = self.context or "none", bool(self.symbols)
        self.instructions = self.instructions or "goal"
