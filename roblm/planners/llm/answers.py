"""Any answer (`0.GotoLocation(countertop) ...`, `Action(arg)` lists, numbered or bulleted steps, "pick up the
apple") mapped onto the plan grammar with the domain's action and object words; what cannot be mapped keeps its
text and says why."""
from __future__ import annotations

import re
from dataclasses import dataclass

from roblm.dataset.plan import ARITY, EOS, Plan, PlanStep, parse_plan
from roblm.dataset.samples import scene_words

# Action names as models write them (lowercased, letters only) -> ALFRED's high-level action.
ALIASES = {
    "GotoLocation": ("gotolocation", "goto", "gotoloc", "navigate", "navigateto", "walkto", "moveto", "go", "find"),
    "PickupObject": ("pickupobject", "pickup", "pick", "grab", "take", "get"),
    "PutObject": ("putobject", "put", "place", "putdown", "placeobject", "puton", "putin"),
    "CoolObject": ("coolobject", "cool", "chill", "refrigerate"),
    "HeatObject": ("heatobject", "heat", "warm", "cook", "microwave"),
    "CleanObject": ("cleanobject", "clean", "wash", "rinse"),
    "SliceObject": ("sliceobject", "slice", "cut", "chop"),
    "ToggleObject": ("toggleobject", "toggle", "toggleon", "toggleoff", "turnon", "turnoff", "switchon", "switchoff"),
}
NAMES = {alias: action for action, aliases in ALIASES.items() for alias in aliases}
# Verb phrases of prose steps, longest first so that "pick up" wins over "put"
VERBS = sorted(((p, a) for a, ps in {
    "GotoLocation": ("go to", "walk to", "walk over to", "navigate to", "move to", "head to", "go over to",
                     "return to", "go back to", "approach", "find", "locate"),
    "PickupObject": ("pick up", "grab", "take", "get", "lift", "retrieve"),
    "PutObject": ("put", "place", "set", "drop", "insert", "leave"),
    "CoolObject": ("cool", "chill", "refrigerate"),
    "HeatObject": ("heat", "warm", "cook", "microwave"),
    "CleanObject": ("clean", "wash", "rinse"),
    "SliceObject": ("slice", "cut", "chop"),
    "ToggleObject": ("turn on", "turn off", "switch on", "switch off", "toggle"),
}.items() for p in ps), key=lambda pa: -len(pa[0]))
# Steps ALFRED's high-level actions do implicitly (a PutObject opens the fridge): skipped, not errors
IMPLIED = ("open", "close", "look", "face", "turn around", "turn left", "turn right", "wait", "stand", "done",
           "stop", "finish", "end", "observe", "examine", "inspect")
# Everyday names of object types (their words are ALFRED's types, lowercased)
SYNONYMS = {"refrigerator": "fridge", "counter": "countertop", "trash": "garbagecan", "trashcan": "garbagecan",
            "bin": "garbagecan", "computer": "laptop", "tv": "television", "keys": "keychain", "key": "keychain",
            "sink": "sinkbasin", "phone": "cellphone", "remote": "remotecontrol", "couch": "sofa", "oven": "stoveburner",
            "stove": "stoveburner", "knife": "butterknife", "lamp": "desklamp", "plant": "houseplant"}
STOP = {"the", "a", "an", "of", "to", "in", "into", "on", "onto", "at", "from", "with", "and", "it", "its", "that",
        "this", "then", "next", "now", "first", "finally", "up", "back", "over", "inside", "top", "near", "by"}
_OWN = re.compile(r"^0\.[A-Z][A-Za-z]*\(")
_CALL = re.compile(r"([A-Za-z_][A-Za-z_ ]*?)\s*\(\s*([^()]*?)\s*\)")
_ITEM = re.compile(r"^\s*(?:(?:step\s*)?\d+\s*[.):\-]|[-*\u2022])\s*", re.IGNORECASE)
_VERB = "(?:" + "|".join(re.escape(v) for v, _ in VERBS) + r")\b"
_SPLIT = re.compile(r";|\bthen\b|\.\s+(?=[A-Z])|,\s*(?:and\s+)?(?=" + _VERB + r")|\band\s+(?=" + _VERB + ")",
                    re.IGNORECASE)


@dataclass(frozen=True)
class Mapped:
    """An answer read as a plan: `text` is the plan in the grammar (`form` plan or mapped), else the answer as it
    came (`form` unmapped) with `errors` saying what could not be read."""

    text: str
    form: str                  # plan: already in the grammar; mapped: read from another form; unmapped
    errors: tuple[str, ...] = ()


class Vocabulary:
    """Object words of the domain (every scene's) and of one scene: a word a model writes -> an ALFRED word."""

    def __init__(self, domain: frozenset[str], scene: frozenset[str] | None = None):
        self.domain, self.scene = domain, scene or frozenset()
        self.known = self.domain | self.scene

    @classmethod
    def for_row(cls, domain: frozenset[str], row: dict) -> "Vocabulary":
        """The domain's words and those of the row's scene (its scene-knowledge context, where it has one)."""
        return cls(domain, scene_words(row) if row.get("context_scene_knowledge_words") else None)

    def word(self, text: str) -> tuple[str | None, str | None]:
        """(the ALFRED word a phrase names, None) or (None, why not)."""
        tokens = [t for t in re.findall(r"[a-z]+", text.lower()) if t not in STOP]
        found = self.words(tokens)
        if found:
            return found[0][1], None
        return None, f"no object word in {text.strip()!r}"

    def words(self, tokens: list[str]) -> list[tuple[int, str]]:
        """(position, ALFRED word) for each object the tokens name, in order; longest phrase first."""
        out, i = [], 0
        while i < len(tokens):
            for n in (3, 2, 1):
                w = self._one("".join(tokens[i:i + n])) if i + n <= len(tokens) else None
                if w:
                    out.append((i, w))
                    i += n
                    break
            else:
                i += 1
        return out

    def _one(self, w: str) -> str | None:
        for cand in (w, SYNONYMS.get(w), w[:-2] if w.endswith("es") else None, w[:-1] if w.endswith("s") else None):
            if cand and cand in self.known:
                return cand
            if cand and SYNONYMS.get(cand) in self.known:
                return SYNONYMS[cand]
        # a part of a type's word ("lamp" for desklamp): only where it names one type of this scene
        if len(w) >= 4 and self.scene:
            hits = sorted(s for s in self.scene if s.startswith(w) or s.endswith(w))
            if len(hits) == 1:
                return hits[0]
        return None


def map_answer(text, vocab: Vocabulary) -> Mapped:
    """An answer of any form mapped onto the plan grammar (never raises)."""
    if not isinstance(text, str):
        return Mapped(str(text), "unmapped", (f"not text: {type(text).__name__}",))
    body = text.split(EOS, 1)[0].strip()
    # the grammar's own form (`0.Action(...`) is left to the parser, also when it does not parse: the same text
    # scores the same whichever planner wrote it
    if parse_plan(body).ok or _OWN.match(body):
        return Mapped(body, "plan")
    steps, errors = _calls(body, vocab)
    if not steps and not errors:
        steps, errors = _prose(body, vocab)
    if errors or not steps:   # the answer kept, its ends' white space aside (`completion` has it as it came)
        return Mapped(text.strip(), "unmapped", tuple(errors) or ("no step in the answer",))
    return Mapped(Plan(tuple(steps)).text(), "mapped")


def _calls(body: str, vocab: Vocabulary) -> tuple[list[PlanStep], list[str]]:
    """Steps written as calls, `Action(arg, arg)`, in any numbering or none."""
    steps, errors = [], []
    for m in _CALL.finditer(body):
        name = re.sub(r"[^a-z]", "", m.group(1).lower().split()[-1] if m.group(1).split() else "")
        action = NAMES.get(name)
        if action is None:
            continue
        args, bad = [], []
        for raw in [a for a in m.group(2).split(",") if a.strip()]:
            w, why = vocab.word(raw)
            (args.append(w) if w else bad.append(why))
        if bad or len(args) != ARITY[action]:
            errors.append(f"{m.group(0)!r}: " + ("; ".join(bad) if bad else f"{action} takes {ARITY[action]} argument(s)"))
            continue
        steps.append(PlanStep(action, tuple(args)))
    return steps, errors


def _prose(body: str, vocab: Vocabulary) -> tuple[list[PlanStep], list[str]]:
    """Steps written as sentences: one per numbered or bulleted line (else per clause), a verb then its objects."""
    lines = [ln for ln in body.splitlines() if ln.strip()]
    numbered = [ln for ln in lines if _ITEM.match(ln)]
    clauses = [c for ln in (numbered or lines) for c in _SPLIT.split(_ITEM.sub("", ln)) if c and c.strip(" .,")]
    steps, errors, held = [], [], None
    for clause in clauses:
        low = " " + re.sub(r"[^a-z ]", " ", clause.lower()) + " "
        hits = [(low.find(f" {v} "), v, a) for v, a in VERBS if f" {v} " in low]
        if not hits:
            if numbered and not any(f" {w} " in low for w in IMPLIED):
                errors.append(f"no ALFRED action in {clause.strip()!r}")
            continue
        pos, verb, action = min(hits, key=lambda h: (h[0], -len(h[1])))
        tokens = [t for t in low[pos + len(verb) + 1:].split() if t not in STOP]
        objs = [w for _, w in vocab.words(tokens)]
        if action == "PutObject":
            args = objs[:2] if len(objs) >= 2 else ([held, objs[0]] if held and objs else [])
        else:
            args = objs[:1]
        if len(args) != ARITY[action] or not all(args):
            errors.append(f"{action} without its object(s) in {clause.strip()!r}")
            continue
        steps.append(PlanStep(action, tuple(args)))
        held = args[0] if action == "PickupObject" else (None if action == "PutObject" else held)
    return steps, errors


def mapped_plans(texts: list[str], vocab: Vocabulary) -> tuple[list[str], dict]:
    """Each answer mapped onto the grammar, and its per-plan row columns (`completion`: the answer as it came)."""
    ms = [map_answer(t, vocab) for t in texts]
    return [m.text for m in ms], {"completion": list(texts), "answer_form": [m.form for m in ms],
                                  "answer_errors": [list(m.errors) for m in ms]}
