"""Any answer mapped onto the plan grammar: the grammar itself, JSON and Python lists, function calls, ALFWorld
commands, markdown lists and prose. Text before the first step and after the last is never a step; a sentence that
cannot be read costs its step, not the answer, and says why in `errors`."""
from __future__ import annotations

import ast
import json
import re
from dataclasses import dataclass, replace

from roblm.dataset.plan import ARITY, EOS, Plan, PlanStep, parse_plan
from roblm.planners.answers.names import PRONOUNS, STOP, SYNONYMS, Vocabulary, words_of
from roblm.planners.answers.sentences import (CLEAN, COOL, FILLER, GOTO, HEAT, IMPLIED, PICK, PUT, SKIP, SLICE,
                                              STARTS, TOGGLE, State, advance, lead, read_sentence, tokens, verb_at)

__all__ = ["Mapped", "Vocabulary", "map_answer", "mapped_plans", "FORMS"]

FORMS = ("plan", "calls", "json", "python", "yaml", "alfworld", "list", "prose", "unmapped")
# Action names as models write them (letters only, lower case) -> ALFRED's high-level action
ALIASES = {
    GOTO: "gotolocation goto gotoloc navigate navigateto walkto moveto go find gotoobject navigatetoobject",
    PICK: "pickupobject pickup pick grab take get pickobject grabobject takeobject",
    PUT: "putobject put place putdown placeobject puton putin placeon placein",
    COOL: "coolobject cool chill refrigerate chillobject",
    HEAT: "heatobject heat warm cook microwave microwaveobject",
    CLEAN: "cleanobject clean wash rinse washobject rinseobject",
    SLICE: "sliceobject slice cut chop cutobject",
    TOGGLE: "toggleobject toggle toggleon toggleoff turnon turnoff switchon switchoff toggleobjecton toggleobjectoff "
            "turnonobject turnoffobject use",
    SKIP: "openobject closeobject open close lookat look examine inspect lookdown lookup rotateleft rotateright "
          "moveahead moveback moveleft moveright done stop end noop teleport teleportfull",
}
NAMES = {alias: action for action, aliases in ALIASES.items() for alias in aliases.split()}
_OWN = re.compile(r"^\s*0\s*\.\s*[A-Z][A-Za-z]*\s*\(")
_CALL = re.compile(r"\b([A-Za-z_][A-Za-z_0-9]*)\s*\(([^()]*)\)")
_MARK = re.compile(r"^(\s*)(\*\*|__)?\s*(?:(step\s*\d+\s*[.:)\-]?|\(?\d+\s*[.):\-](?!\d)|[-*\u2022+\u25cf\u2013]\s)"
                   r"(\*\*|__)?)\s*", re.IGNORECASE)
_NOTES = re.compile(r"^\s*(?:\*\*)?(?:notes?|tips?|explanation|reasoning|rationale|thoughts?|analysis|observations?|"
                    r"assumptions?|why|summary|context|scene|objects|goal|objective|task|remarks?|caveats?|"
                    r"considerations|answer format|expected outcome|result|outcome)\b[^:\n]{0,40}:", re.IGNORECASE)
_LABEL = re.compile(r"^\s*(?:\*\*)?(?:plan|steps|high[- ]level plan|answer|actions|solution|final plan|"
                    r"step[- ]by[- ]step plan)(?:\*\*)?\s*:(?:\*\*)?\s*", re.IGNORECASE)
_ALFWORLD = re.compile(r"^\s*>?\s*(go to|take|put|move|open|close|use|heat|cool|clean|slice|examine|toggle)"
                       r"\s+[a-z]+\s+\d+(\s+(from|in/on|in|on|with|to)\s+[a-z]+\s+\d+)?\s*\.?\s*$", re.IGNORECASE)
_FENCE = re.compile(r"```[ \t]*([A-Za-z0-9_+-]*)[ \t]*\n(.*?)```", re.DOTALL)
# JSON step keys: the action, its object and its place, arguments as a list, and what is no argument at all
ACTION_KEYS = ("action", "name", "act", "verb", "type", "skill", "function", "op", "operation", "action_name",
               "actionname", "high_level_action", "tool", "command", "action_type", "step_action")
OBJECT_KEYS = ("object", "obj", "target", "item", "object_name", "target_object", "arg", "arg1", "argument", "what",
               "entity", "thing", "noun", "objecttype", "object_type", "objectid", "object_id", "subject")
PLACE_KEYS = ("receptacle", "location", "destination", "target_location", "to", "place", "container", "recep",
              "where", "arg2", "receptacle_object", "receptacleobject", "surface", "into", "on", "in", "parent",
              "target_receptacle", "receptacle_type", "receptacletype", "goal_location", "destination_object",
              "location_name", "appliance", "with", "from", "source")
ARGS_KEYS = ("args", "arguments", "params", "parameters", "objects", "inputs", "targets", "argument_list")
TEXT_KEYS = ("instruction", "text", "sentence", "description", "step", "command_text", "natural_language")
NOT_ARGS = frozenset("""step id index number n no reason reasoning thought thoughts explanation comment comments note
notes details rationale purpose why status description expected_result result outcome precondition preconditions
effect effects duration confidence priority order""".split())
LIST_KEYS = ("plan", "steps", "actions", "high_level_plan", "highlevelplan", "action_sequence", "sequence", "tasks",
             "subtasks", "commands", "calls", "tool_calls", "result", "answer", "output", "response")


@dataclass(frozen=True)
class Mapped:
    """An answer read as a plan: `text` is the plan in the grammar, else (`form` unmapped) the answer as it came;
    `form` what the reader found, one of FORMS; `errors` the sentences it skipped and why."""

    text: str
    form: str
    errors: tuple[str, ...] = ()


class _Reader:
    """Steps gathered from an answer's pieces, with what the plan holds and where it is (for pronouns)."""

    def __init__(self, vocab: Vocabulary):
        self.vocab, self.state, self.steps, self.errors, self.kinds = vocab, State(), [], [], []

    def add(self, action: str, args: tuple, kind: str) -> None:
        self.steps.append(PlanStep(action, tuple(args)))
        advance(self.state, action, args)
        self.kinds.append(kind)

    def call(self, name: str, raw_args: list, kind: str, where: str) -> bool | None:
        """A step as (action name, arguments); True read, False the name is no action, None skipped or bad."""
        action = action_of(name)
        if action is None:
            return False
        if action == SKIP:
            self.errors.append(f"skipped {where!r}: ALFRED's high-level actions open, close and look themselves")
            return None
        args = [self.vocab.name(str(a)) if not _pronoun(a) else "<it>" for a in raw_args if str(a).strip()]
        args = [a for a in args if a]
        if any(len(a) < 2 for a in args):       # "GotoLocation(u)": a letter is no name
            self.errors.append(f"skipped {where!r}: no object name")
            return None
        st = self.state
        if action == PUT and len(args) == 1:
            args = [st.held, args[0]] if st.held else args
        implied = {x for w in IMPLIED[action] for x in (w, self.vocab.one(w))}
        if len(args) > ARITY[action]:
            args = [a for a in args if a not in implied] or args   # HeatObject(Mug, Microwave): the appliance
        args = [(st.held if action != TOGGLE else st.at) if a == "<it>" else a for a in args]
        if not args and action in (HEAT, COOL, CLEAN) and st.held:
            args = [st.held]
        if len(args) < ARITY[action] or not all(args):
            self.errors.append(f"skipped {where!r}: {action} takes {ARITY[action]} argument(s)")
            return None
        self.add(action, args[:ARITY[action]], kind)
        return True

    def sentence(self, text: str, kind: str) -> tuple[bool, list[str]]:
        """A sentence's steps added; (any step read, why the clauses without one could not be read)."""
        if kind == "alfworld":
            text = re.sub(r"^\s*move\b", "put", text, flags=re.IGNORECASE)   # ALFWorld's `move X to Y` is a put
        got, why, skipped = False, [], False
        for r in read_sentence(text, self.vocab, self.state):
            for action, args in r.steps:
                self.steps.append(PlanStep(action, tuple(args)))
                self.kinds.append(kind)
                got = True
            if not r.steps and r.why and not r.skipped:
                why.append(r.why)
            skipped |= r.skipped and r.why == "done by ALFRED's high-level actions"
        if skipped and not got:
            self.errors.append(f"skipped {text.strip()!r}: ALFRED's high-level actions open, close and look "
                               f"themselves")
        return got or skipped, ([] if got or skipped else why)

    def unit(self, text: str) -> tuple[bool, list[str]]:
        """One step's text (a line, a list item, a JSON string): calls if it has any, else a sentence."""
        calls = [m for m in _CALL.finditer(text) if action_of(m.group(1)) is not None]
        if calls:
            for m in calls:
                self.call(m.group(1), _split_args(m.group(2)), "calls", m.group(0))
            broken = [b.strip() for b in re.findall(r"\w+\s*\([^)]*\(+[^)]*\)?", _CALL.sub(" ", text))]
            if broken:            # "GotoLocation(((diningtable)": a call that does not read is no step
                self.errors.append(f"skipped {len(broken)} broken call(s), the first {broken[0][:60]!r}")
            return True, []
        if text.count("|") >= 2:                  # a markdown table's row
            cells = [c.strip(" *`") for c in text.strip().strip("|").split("|")]
            cells = [c for c in cells if c and not re.fullmatch(r"[\d.:\-\s]+", c)]
            if cells and action_of(cells[0]) is not None and " " not in cells[0].strip():
                return self.call(cells[0], cells[1:], "calls", text.strip()) is not False, []
            text = " ".join(cells)
        parts = [re.sub(r"\(.*?\)", "", p).strip(" *_`.,;") for p in _ARROW.split(text)]
        if len(parts) >= 2 and all(parts):
            return self._arrows(parts, text), []
        pairs = dict((k.lower(), v.strip()) for k, v in re.findall(r"\b([A-Za-z_]+)\s*[:=]\s*([^,;|]+)", text))
        if len(pairs) >= 2 and any(k in ACTION_KEYS for k in pairs):   # "Action: PutObject, Target: box, ..."
            before = len(self.steps)
            _item(self, pairs)
            return len(self.steps) > before, []
        if not _words_like(text):
            return False, ["not words"]
        kind = "alfworld" if _ALFWORLD.match(_unmark(text)) else "sentence"
        bold = re.match(r"^\s*(?:\*\*|__)(.+?)(?:\*\*|__)\s*[:\-\u2013\u2014]\s*\S", text)
        if bold:       # "**Cool the plate**: Place the plate in the fridge ...": the bold words are the step
            got, why = self._tried(lambda: self._sentences(bold.group(1), kind))
            if got:
                return got, why
        return self._sentences(text, kind)

    def _arrows(self, parts: list[str], text: str) -> bool:
        """Arrows between an action and its arguments ("**Put** → **box** → **dresser**": one step, every argument
        kept), or between steps ("armchair → pick up laptop → floor lamp → turn on floor lamp": a place alone is
        going there)."""
        head = parts[0]
        # a verb and more is a step; one word that names a thing here is that thing ("Microwave", not microwave it)
        verbs = [_starts_with_verb(p) and (len(p.split()) > 1 or not self.vocab.name(p)) for p in parts]
        if action_of(head) is not None and len(head.split()) <= 3 and not any(verbs[1:]):
            return self.call(head, parts[1:], "sentence", text.strip()) is not False
        got = False
        for p, verb in zip(parts, verbs):
            if verb:
                g, _ = self.unit(p)
            else:
                name = self.vocab.name(p)
                g = bool(name) and self.call("GotoLocation", [p], "sentence", p) is True
            got |= bool(g)
        return got

    def _tried(self, read) -> tuple[bool, list[str]]:
        """`read()` kept where it reads a step; else undone (its steps, notes and the state)."""
        mark = (len(self.steps), len(self.errors), len(self.kinds), replace(self.state))
        got, why = read()
        if not got:
            del self.steps[mark[0]:], self.errors[mark[1]:], self.kinds[mark[2]:]
            self.state = mark[3]
        return got, why

    def _sentences(self, text: str, kind: str) -> tuple[bool, list[str]]:
        got, why = False, []
        for s in _sentences(text):
            g, w = self._explained(s, kind)
            got |= g
            why += w
        return got, why

    def _explained(self, text: str, kind: str) -> tuple[bool, list[str]]:
        """A sentence; where a dash or a bracket follows its step ("Chill the wine bottle – open the fridge, place
        it inside ..."), what follows explains the step."""
        head = re.split(r"\s[-\u2013\u2014]+\s|[\u2013\u2014(]", text, maxsplit=1)
        if len(head) == 2 and head[0].strip(" *_,"):
            got, why = self._tried(lambda: self.sentence(head[0], kind))
            if got:
                return got, why
        return self.sentence(text, kind)


_ARROW = re.compile(r"\s*(?:\u2192|->|=>|\u27f6|\u279c|\u21d2)\s*")
_SHORT = frozenset("a i an to in on it of at up go by or is be do me my we us so if no".split())
_CAMEL_SPLIT = re.compile(r"(?<=[a-z])(?=[A-Z][a-z])")
# words an answer about a plan is made of: the verbs, fillers and names the reader knows, and common ones
_PLAIN = frozenset(STARTS | FILLER | STOP | PRONOUNS | set(SYNONYMS) | set(NAMES) | set(
    """here is are the plan step steps robot will would should need first then next finally you your task this
    these that with for and into onto from object location location receptacle action sure okay ok let me know
    help hope can do done goal put all its where there which what when how after before once so as be by""".split()))


def _words_like(text: str, vocab: Vocabulary | None = None) -> bool:
    """Whether a text reads as words: a shuffle of letters and brackets ("G1)Otuone).o(bf(e)tc") does not (too
    many scraps, or almost no word a plan would use)."""
    toks = re.findall(r"[a-z]+", _CAMEL_SPLIT.sub(" ", text).lower())
    if len(toks) < 6:
        return True
    short = sum(len(t) <= 2 and t not in _SHORT for t in toks)
    vowelless = sum(len(t) >= 3 and not re.search(r"[aeiouy]", t) for t in toks)
    if (short + vowelless) / len(toks) >= 0.3:
        return False
    if vocab is None or len(toks) < 8:
        return True
    plain = _PLAIN | vocab.known
    return sum(t in plain or t.rstrip("s") in plain for t in toks) / len(toks) >= 0.15


def action_of(name: str) -> str | None:
    """The ALFRED action a call's name means (`PickupObject`, `pick_up`, `ToggleObjectOn`, `walk_to`), or None."""
    key = re.sub(r"[^a-z]", "", name.lower())
    if key in NAMES:
        return NAMES[key]
    toks = words_of(name)
    v = verb_at(toks, 0) if toks else None
    return v[0] if v and v[0] != "carry" else None


def _pronoun(a) -> bool:
    return isinstance(a, str) and a.strip().lower() in PRONOUNS


def _split_args(raw: str) -> list[str]:
    """Call arguments: quoted or not, `key=value` keeping the value."""
    out = []
    for a in re.split(r",(?=(?:[^\"']*[\"'][^\"']*[\"'])*[^\"']*$)", raw):
        a = a.strip()
        if "=" in a:
            a = a.split("=", 1)[1]
        a = a.strip().strip("\"'`").strip()
        if a and a.lower() not in ("none", "null"):
            out.append(a)
    return out


def _unmark(line: str) -> str:
    return _MARK.sub("", line, count=1).strip().strip("*_ ")


def _sentences(text: str) -> list[str]:
    """A text's sentences (a period before a space or the end, or `!`, `?`, a new line)."""
    text = re.sub(r"[*_`]{1,3}", "", text)
    return [s for s in re.split(r"(?<=[.!?])\s+|\n+|(?<=[a-z)])\.(?=[A-Z])", text) if s.strip(" .,:;-")]


def map_answer(text, vocab: Vocabulary) -> Mapped:
    """An answer of any form mapped onto the plan grammar (never raises)."""
    if not isinstance(text, str):
        return Mapped(str(text), "unmapped", (f"not text: {type(text).__name__}",))
    body = text.split(EOS, 1)[0]
    body = re.sub(r"<think>.*?</think>", "", body, flags=re.DOTALL | re.IGNORECASE).strip()
    parsed = parse_plan(body)
    if parsed.ok:
        # the grammar as roblm writes it stays as it is; its steps with names spelt otherwise
        # (`0.GotoLocation(Counter Top)`) are read as calls
        if re.search(r"\((?:[^()]*[A-Z ][^()]*)\)", body.replace(", ", ",")) is None or \
                all(a in vocab.known for s in parsed.plan.steps for a in s.args):
            return Mapped(body, "plan")
    for read in (_structured, _own_form, _lines):
        got = read(body, vocab)
        if got is not None:
            return got
    return Mapped(text.strip(), "unmapped", ("no step in the answer",))


def _done(r: _Reader, form: str, text: str) -> Mapped:
    if not r.steps:
        return Mapped(text.strip(), "unmapped", tuple(r.errors) or ("no step in the answer",))
    return Mapped(Plan(tuple(fold(r.steps, r.errors))).text(), form, tuple(r.errors))


def fold(steps: list[PlanStep], notes: list[str]) -> list[PlanStep]:
    """ALFRED's high-level actions written as their parts: "put the apple in the microwave, turn it on" is
    HeatObject(apple), a Put into the fridge before CoolObject is part of it, and taking out what is held is no
    step."""
    out, held = [], None
    for s in steps:
        prev = out[-1] if out else None
        if s.action in (HEAT, COOL, CLEAN) and prev and prev.action == PUT and prev.args[0] == s.args[0] and \
                prev.args[1] in IMPLIED[s.action]:
            notes.append(f"read {prev} {s} as {s}")
            out[-1] = s
            held = s.args[0]
            continue
        if s.action == TOGGLE and prev and prev.action == PUT and s.args[0] == prev.args[1] == "microwave":
            notes.append(f"read {prev} {s} as HeatObject({prev.args[0]})")
            out[-1] = PlanStep(HEAT, (prev.args[0],))
            held = prev.args[0]
            continue
        if s.action in (HEAT, COOL) and prev and prev.action == HEAT and s.args == prev.args:
            continue
        if s.action == TOGGLE and prev and prev.action in (HEAT, CLEAN) and s.args[0] in IMPLIED[prev.action]:
            notes.append(f"read {prev} {s} as {prev}")   # "Rinse the knife. Use the tap.": the faucet is the clean's
            continue
        if s.action == PICK and held == s.args[0]:
            notes.append(f"dropped {s}: {held} is held already")
            continue
        held = s.args[0] if s.action == PICK else None if s.action == PUT else held
        out.append(s)
    return out


def _own_form(body: str, vocab: Vocabulary) -> Mapped | None:
    """The grammar's own form (`0.Action(...`) that does not parse: normalised where every piece is a call to an
    action (`0.GotoLocation(Counter Top)`), else left to the parser (the same text scores the same whichever planner
    wrote it)."""
    if not _OWN.match(body):
        return None
    rest = re.sub(r"\d+\s*\.", " ", _CALL.sub(" ", body)).strip(" \n\t,;")
    calls = list(_CALL.finditer(body))
    # only the names are read again: each step an ALFRED action with its number of arguments, as the parser wants
    if rest or not calls or any(m.group(1) not in ARITY or len(_split_args(m.group(2))) != ARITY[m.group(1)]
                                for m in calls):
        return Mapped(body, "plan")
    r = _Reader(vocab)
    for m in calls:
        r.call(m.group(1), _split_args(m.group(2)), "calls", m.group(0))
    return _done(r, "calls", body) if not r.errors else Mapped(body, "plan")


# ---- JSON and Python lists --------------------------------------------------------------------------------------

def _structured(body: str, vocab: Vocabulary) -> Mapped | None:
    """A JSON or Python list (in a code fence or after a preamble) of steps: objects with any sensible key names,
    lists or tuples, strings, or tool calls."""
    for lang, chunk in [(m.group(1).lower(), m.group(2)) for m in _FENCE.finditer(body)] + [("", body)]:
        cut = _cut_json(chunk)
        if cut is not None:   # the outermost value is not closed: the answer was cut off
            got = _read_items(cut, vocab, "json", body, "the JSON answer was cut off: read up to its last whole step")
            if got:
                return got
        for start in [k for k, ch in enumerate(chunk) if ch in "[{"][:20]:
            end = _balanced(chunk, start)
            value, form = _literal(chunk[start:end]) if end is not None else (None, None)
            got = _read_items(_items(value), vocab, form, body) if value is not None else None
            if got:
                return got
    return _read_items(_yaml(body), vocab, "yaml", body)


def _read_items(items: list | None, vocab: Vocabulary, form: str, body: str, note: str | None = None) -> Mapped | None:
    """A structured answer's items read as steps; None where none is a step."""
    if not items:
        return None
    r = _Reader(vocab)
    for item in items:
        _item(r, item)
    if not r.steps:
        return None
    if note:
        r.errors.append(note)
    return _done(r, form, body)


def _cut_json(body: str) -> list | None:
    """The whole steps of a JSON answer cut off by the token limit (`{"plan": [{...}, {...}, {"act`)."""
    start = min([k for k in (body.find("{"), body.find("[")) if k >= 0], default=-1)
    if start < 0 or _balanced(body, start) is not None:
        return None
    text = body[start:]
    for end in [k for k, ch in enumerate(text) if ch == "}"][::-1][:40]:
        head = text[:end + 1]
        closers = "".join({"[": "]", "{": "}", "(": ")"}[c] for c in reversed(_open_brackets(head)))
        try:
            items = _items(json.loads(head + closers))
        except ValueError:
            continue
        if items:
            return items
    return None


def _open_brackets(s: str) -> list[str]:
    """The brackets still open at the end of `s` (JSON: double quotes only)."""
    return _scan(s, 0, '"')[1]


def _balanced(s: str, start: int) -> int | None:
    """The end of the bracketed value opening at s[start], quotes respected."""
    return _scan(s, start, "\"'")[0]


def _scan(s: str, start: int, quotes: str) -> tuple[int | None, list[str]]:
    """(the end of the value opening at s[start], or None), and the brackets open where the text ends."""
    stack, quote, k = [], None, start
    while k < len(s):
        ch = s[k]
        if quote:
            if ch == "\\":
                k += 1
            elif ch == quote:
                quote = None
        elif ch in quotes:
            quote = ch
        elif ch in "[{(":
            stack.append(ch)
        elif ch in "]})" and stack:
            stack.pop()
            if not stack:
                return k + 1, []
        k += 1
    return None, stack


def _yaml(body: str):
    """A YAML plan (`- action: GotoLocation` ...): only where it holds step objects, not a markdown list."""
    import yaml
    for lang, chunk in [(m.group(1).lower(), m.group(2)) for m in _FENCE.finditer(body)] + [("", body)]:
        if not re.search(r"^\s*-?\s*[A-Za-z_]+\s*:\s*\S", chunk, re.MULTILINE):
            continue
        try:
            value = yaml.safe_load(chunk)
        except yaml.YAMLError:
            continue
        items = _items(value)
        if items and any(isinstance(i, dict) for i in items):
            return items
    return None


def _literal(src: str):
    try:
        return json.loads(src), "json"
    except ValueError:
        pass
    try:
        return ast.literal_eval(src), "python"
    except (ValueError, SyntaxError, TypeError, MemoryError, RecursionError):
        return None, None


def _items(value) -> list | None:
    """The steps of a parsed value: a list of steps, or an object holding one under `plan`, `steps`, ..."""
    if isinstance(value, dict):
        low = {str(k).lower(): v for k, v in value.items()}
        for k in LIST_KEYS:
            if isinstance(low.get(k), (list, tuple)):
                return _items(low[k])
        if any(k in low for k in ACTION_KEYS) or "function" in low:
            return [value]
        lists = [v for v in low.values() if isinstance(v, (list, tuple))]
        return _items(lists[0]) if len(lists) == 1 else None
    if isinstance(value, (list, tuple)) and value:
        if all(isinstance(v, str) for v in value) and action_of(str(value[0])) and len(value) <= 3 and \
                not any(_CALL.search(v) or " " in v.strip() for v in value):
            return [value]                   # ["PutObject", "apple", "fridge"]: one step
        return list(value)
    return None


def _item(r: _Reader, item) -> None:
    where = json.dumps(item)[:120] if not isinstance(item, str) else item
    if isinstance(item, str):
        got, why = r.unit(item)
        if not got:
            r.errors.append(f"skipped {item!r}: {'; '.join(why) or 'no ALFRED action'}")
        return
    if isinstance(item, (list, tuple)):
        flat = [a for x in item for a in (x if isinstance(x, (list, tuple)) else [x])]
        if flat and isinstance(flat[0], str) and action_of(flat[0]) is not None:
            r.call(flat[0], [a for a in flat[1:] if isinstance(a, str)], "structured", where)
        else:
            r.errors.append(f"skipped {where}: no action first")
        return
    if not isinstance(item, dict):
        r.errors.append(f"skipped {where}: not a step")
        return
    low = {str(k).lower().replace(" ", "_"): v for k, v in item.items()}
    if isinstance(low.get("function"), dict):           # OpenAI tool calls: {"function": {"name", "arguments"}}
        low = {k.lower(): v for k, v in low["function"].items()}
    name = next((low[k] for k in ACTION_KEYS if isinstance(low.get(k), str) and low[k].strip()), None)
    if name is None:     # {"step": "GotoLocation", "object": "Toilet"}: an action's name under another key
        name = next((v for k, v in low.items() if k not in OBJECT_KEYS + PLACE_KEYS and isinstance(v, str) and
                     v.strip() and " " not in v.strip() and action_of(v) is not None), None)
    args = next((low[k] for k in ARGS_KEYS if k in low and low[k] not in (None, "")), None)
    if isinstance(args, str) and args.strip().startswith("{"):
        try:
            args = json.loads(args)
        except ValueError:
            pass
    if isinstance(args, dict):
        args = _ordered(args)
    elif isinstance(args, str):
        args = [args]
    elif isinstance(args, (list, tuple)):
        args = [a for x in args for a in (_ordered(x) if isinstance(x, dict) else [x])]
    else:
        used = {k for k in low if low.get(k) == name and k not in OBJECT_KEYS + PLACE_KEYS} | set(ARGS_KEYS)
        args = _ordered({k: v for k, v in low.items() if k not in used})
    args = [a for a in args if isinstance(a, (str, int, float)) and str(a).strip()]
    if name is None:
        text = next((low[k] for k in TEXT_KEYS if isinstance(low.get(k), str)), None)
        if text:
            _item(r, text)
        else:
            r.errors.append(f"skipped {where}: no action")
        return
    if r.call(name, [str(a) for a in args], "structured", where) is False:
        # an action written as words ({"action": "walk over to", "target": "the counter"}): read as a sentence
        got, why = r.sentence(f"{name} {args[0]} in {' '.join(map(str, args[1:]))}" if len(args) > 1 else
                              f"{name} {' '.join(map(str, args))}", "sentence")
        if not got:
            r.errors.append(f"skipped {where}: {'; '.join(why) or 'no ALFRED action'}")


def _ordered(d: dict) -> list:
    """A step object's arguments: the object's keys first, then the place's, then any other but notes."""
    low = {str(k).lower().replace(" ", "_"): v for k, v in d.items()}
    keys = [k for k in OBJECT_KEYS if k in low] + [k for k in PLACE_KEYS if k in low]
    keys += [k for k in low if k not in keys and k not in NOT_ARGS and k not in ACTION_KEYS]
    out = []
    for k in keys:
        v = low[k]
        if isinstance(v, (list, tuple)):
            out += [x for x in v if isinstance(x, str)]
        elif isinstance(v, str) and v.strip() and not (k in PLACE_KEYS and k in ("from", "source", "with",
                                                                                   "appliance")):
            out.append(v)
    return out


# ---- markdown lists, headings and prose -------------------------------------------------------------------------

@dataclass
class _Line:
    indent: int
    rank: int        # 0 heading, 1 numbered, 2 bulleted, 3 text
    text: str
    notes: bool = False
    children: list = None
    item_kind: int = 0       # a bold list item's own rank (1 numbered, 2 bulleted), where it may be a heading


def _parse_lines(body: str) -> list[_Line]:
    out = []
    for raw in body.splitlines():
        if not raw.strip() or re.fullmatch(r"\s*(```\w*|---+|===+|\*\*\*+)\s*", raw):
            continue
        raw = raw.expandtabs(4)
        indent = len(raw) - len(raw.lstrip())
        m = _MARK.match(raw)
        text = _unmark(raw) if m else raw.strip()
        text = _LABEL.sub("", text) if not _LABEL.fullmatch(text) else text
        numbered = bool(m) and not re.match(r"\s*(\*\*|__)?\s*[-*\u2022+\u25cf\u2013]\s", raw)
        bare = re.sub(r"[*_`]", "", text).strip()
        heading = raw.lstrip().startswith("#") or bare.endswith(":") or \
            (re.fullmatch(r"(\*\*|__)[^*_]+(\*\*|__):?", raw[len(_MARK.match(raw).group(0)):].strip() if m
                          else raw.strip()) is not None and not _CALL.search(raw))
        notes = bool(_NOTES.match(bare) or _NOTES.match(text.lstrip("# ")))
        if notes and not heading:
            continue     # "Reasoning: the apple is on the counter": not a step
        kind = 1 if numbered else 2 if m else 3
        # a bold list item is a heading only where items of another kind, or deeper ones, follow it
        bold_item = heading and bool(m) and not bare.endswith(":")
        out.append(_Line(indent, 0 if heading else kind, bare.lstrip("#").strip() if heading else text, notes, [],
                         kind if bold_item else 0))
    for a, b in zip(out, out[1:] + [None]):
        if a.item_kind and (b is None or not (b.indent > a.indent or b.rank not in (0, a.item_kind))):
            a.rank = a.item_kind
        elif a.item_kind and b.rank == 0 and b.item_kind == a.item_kind and b.indent == a.indent:
            a.rank = a.item_kind
    return out


def _tree(lines: list[_Line]) -> list[_Line]:
    """Each line under the nearest line before it of a smaller (indent, rank): headings hold lists, items hold
    their explanations."""
    roots, stack = [], []
    for ln in lines:
        # (a bold list item read as a heading holds its deeper lines, never the items of its own list after it)
        while stack and ((stack[-1].indent, stack[-1].rank) >= (ln.indent, ln.rank) and
                         not (stack[-1].rank == 0 and ln.rank == 0 and ln.indent > stack[-1].indent) or
                         stack[-1].item_kind and stack[-1].indent >= ln.indent and
                         stack[-1].item_kind in (ln.rank, ln.item_kind)):
            stack.pop()
        (stack[-1].children if stack else roots).append(ln)
        stack.append(ln)
    return roots


def _lines(body: str, vocab: Vocabulary) -> Mapped | None:
    if not _words_like(body, vocab):
        return Mapped(body, "unmapped", ("the answer is not words",))
    lines = _parse_lines(body)
    if not lines:
        return None
    r = _Reader(vocab)
    listed = any(ln.rank in (1, 2) for ln in lines)
    if not listed and not any(ln.rank == 0 for ln in lines):
        _prose(r, "\n".join(ln.text for ln in lines))
        form = _form(r, "prose")
    else:
        _read_tree(r, _tree(lines))
        form = _form(r, "list")
    return _done(r, form, body)


def _form(r: _Reader, default: str) -> str:
    if not r.kinds:
        return default
    top = max(set(r.kinds), key=r.kinds.count)
    return {"calls": "calls", "alfworld": "alfworld"}.get(top, default)


def _prose(r: _Reader, text: str) -> None:
    """Sentences read one by one; those before the first step and after the last are no steps and no errors."""
    pending = []
    for s in _sentences(text):
        before = len(r.steps)
        got, why = r.unit(s)
        if got and len(r.steps) > before:
            if before:                     # sentences between two steps that could not be read
                r.errors += pending
            pending = []
        elif not got:
            pending.append(f"skipped {s.strip()!r}: {'; '.join(why) or 'no ALFRED action'}")


def _read_tree(r: _Reader, nodes: list[_Line]) -> None:
    """List items are steps; a heading's items are its steps; an item's sub-lines explain it (read only where the
    item itself says no step); text before the first step and after the last is no step."""
    pending = []
    for n in nodes:
        if n.notes:
            continue
        before = len(r.steps)
        if n.rank == 0 and n.children:
            _read_tree(r, n.children)
            if len(r.steps) > before:
                continue
        if (n.rank == 3 or n.rank == 0 and not n.item_kind) and not r.steps:
            # a text or heading before the first step ("Great question! Cleaning an egg first is a good habit."):
            # a step only where it starts with one
            got, why = r.unit(n.text) if _starts_with_verb(n.text) else (False, [])
        else:
            got, why = r.unit(n.text)
        if not got and n.children:
            _read_tree(r, n.children)
            got = len(r.steps) > before
        if got and len(r.steps) > before:
            if before:
                r.errors += pending
            pending = []
        elif not got and n.rank in (1, 2):
            pending.append(f"skipped {n.text.strip()!r}: {'; '.join(why) or 'no ALFRED action'}")
            if not r.steps:          # a list item before any step is an unreadable step, not a preamble
                r.errors.append(pending.pop())
    # a list item after the last step that could not be read is a step the answer lost
    r.errors += [p for p in pending if p]


def _starts_with_verb(text: str) -> bool:
    toks = tokens(text)
    return verb_at(toks, lead(toks)) is not None


def answer_counts(df) -> dict:
    """summary.json's account of a run's answers: how many in each form, how many with sentences skipped, and how
    many sentences were skipped."""
    if "answer_form" not in df or df.empty:
        return {}
    forms = df["answer_form"].fillna("none")
    errs = df["answer_errors"] if "answer_errors" in df else None
    n = [0 if e is None or isinstance(e, float) else len(e) for e in errs] if errs is not None else [0] * len(df)
    return {"answer_form": {f: int(c) for f, c in forms.value_counts().sort_index().items()},
            "answers_with_skipped_sentences": int(sum(k > 0 for k in n)), "sentences_skipped": int(sum(n))}


def mapped_plans(texts: list[str], vocab: Vocabulary) -> tuple[list[str], dict]:
    """Each answer mapped onto the grammar, and its per-plan row columns (`completion`: the answer as it came)."""
    ms = [map_answer(t, vocab) for t in texts]
    return [m.text for m in ms], {"completion": list(texts), "answer_form": [m.form for m in ms],
                                  "answer_errors": [list(m.errors) for m in ms]}
