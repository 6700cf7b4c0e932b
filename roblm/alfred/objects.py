"""AI2-THOR object types: actionable properties and default compatible receptacles."""
from __future__ import annotations

import csv
import functools
import os
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class ObjectType:
    name: str
    properties: frozenset[str]
    receptacles: frozenset[str]      # default compatible receptacle types

    @property
    def word(self) -> str:
        return self.name.lower()

    def has(self, prop: str) -> bool:
        return prop in self.properties


# ALFRED's action-object sets (alfred/gen/constants.py, VAL_ACTION_OBJECTS); the csv has no such columns.
HEATABLE = frozenset({"Apple", "AppleSliced", "Bread", "BreadSliced", "Cup", "Egg", "Mug", "Plate", "Potato",
                      "PotatoSliced", "Tomato", "TomatoSliced"})
COOLABLE = frozenset({"Apple", "AppleSliced", "Bread", "BreadSliced", "Cup", "Egg", "Lettuce", "LettuceSliced", "Mug",
                      "Pan", "Plate", "Pot", "Potato", "PotatoSliced", "Tomato", "TomatoSliced", "WineBottle"})
CLEANABLE = frozenset({"Apple", "AppleSliced", "Bowl", "ButterKnife", "Cloth", "Cup", "DishSponge", "Egg", "Fork",
                       "Kettle", "Knife", "Ladle", "Lettuce", "LettuceSliced", "Mug", "Pan", "Plate", "Pot", "Potato",
                       "PotatoSliced", "SoapBar", "Spatula", "Spoon", "Tomato", "TomatoSliced"})
MOVABLE_RECEPTACLES = frozenset({"Bowl", "Box", "Cup", "Mug", "Plate", "Pan", "Pot"})
LAMP_TYPES = ("DeskLamp", "FloorLamp")   # what look_at_obj_in_light toggles


class ObjectTypes:
    """The type table from `ai2thor_object_types.csv`, looked up case-insensitively."""

    def __init__(self, types: dict[str, ObjectType]):
        self.types = types
        self._lower = {k.lower(): v for k, v in types.items()}
        # Some receptacle types (Cart) have no row of their own but are named as others' receptacles.
        self.receptacle_types = frozenset({k for k, v in types.items() if v.has("Receptacle")}
                                          | {r for v in types.values() for r in v.receptacles} | MOVABLE_RECEPTACLES)

    @classmethod
    def load(cls, path: str | os.PathLike) -> "ObjectTypes":
        types = {}
        with open(path, newline="") as f:
            for row in csv.DictReader(f):
                name = row["ObjectType"].strip().rstrip("*")
                props = {p.strip().split(" (")[0] for p in row["Actionable Properties"].split(",") if p.strip()}
                if name in HEATABLE:
                    props.add("Heatable")
                if name in COOLABLE:
                    props.add("Coolable")
                if name in CLEANABLE:
                    props.add("Cleanable")
                recs = {r.strip() for r in row["Default Compatible Receptacles"].split(",") if r.strip()}
                types[name] = ObjectType(name, frozenset(props), frozenset(recs))
        return cls(types)

    def get(self, name: str) -> ObjectType | None:
        return self.types.get(name) or self._lower.get(name.lower())

    def compatible(self, obj_type: str, recep_type: str) -> bool:
        t = self.get(obj_type)
        return t is not None and recep_type in t.receptacles

    def is_receptacle(self, name: str) -> bool:
        return name in self.receptacle_types

    def by_word(self, word: str) -> ObjectType | None:
        return self._lower.get(word.lower())


@functools.lru_cache(maxsize=4)
def load_object_types(path: str) -> ObjectTypes:
    return ObjectTypes.load(Path(path))
