"""One step as a sentence ("Walk over to the counter.", "Pick the box up", "Heat it in the microwave", ALFWorld's
`take apple 1 from countertop 1`) read into ALFRED's high-level steps: an imperative verb at the start of each clause,
then its objects; pronouns are the object held, or the place the agent is at."""
from __future__ import annotations

import re
from dataclasses import dataclass, field

from roblm.planners.answers.names import PRONOUNS, STOP, Vocabulary

GOTO, PICK, PUT = "GotoLocation", "PickupObject", "PutObject"
HEAT, COOL, CLEAN, SLICE, TOGGLE = "HeatObject", "CoolObject", "CleanObject", "SliceObject", "ToggleObject"
SKIP, CARRY = "skip", "carry"      # steps ALFRED's high-level actions do themselves; "bring it to X"
# Imperative verb phrases (a `*` stands for the object: "pick the box up") -> action, longest first when matched
_VERBS = {
    GOTO: """go to|go over to|go back to|go back over to|go across to|walk to|walk over to|walk back to|
        walk up to|walk across to|head to|head over to|head back to|head back over to|head towards|head toward|
        move to|move over to|move back to|navigate to|navigate over to|navigate back to|return to|proceed to|
        proceed over to|proceed back to|approach|travel to|make your way to|make your way over to|
        make your way back to|come to|come back to|get to|step over to|step to|find|locate|goto|goto location|
        go|walk|head|navigate|navigate to object|going to|walking to|walking over to|heading to|heading over to|
        heading back to|navigating to|moving to|returning to|approaching|travelling to|traveling to|reach""",
    PICK: """pick up|pickup|pickup object|pick up object|pick * up|grab|take|take out|take * out|get|lift|
        lift up|retrieve|collect|obtain|remove|pick|picking up|grabbing|taking|retrieving|lifting|fetch""",
    PUT: """put|put object|put down|put * down|put away|put * away|place|place down|place * down|set|set down|
        set * down|drop|drop off|drop * off|insert|leave|deposit|store|stash|putting|placing|setting|dropping|
        inserting|dispose of|throw away|throw * away|throw|toss|discard|dispose|hang|stick|lay|lay down|
        lay * down|lower|rest|position|return|put back|place back|put * back|place * back""",
    COOL: """cool object|cool|cool down|cool * down|chill|refrigerate|freeze|cooling|chilling""",
    HEAT: """heat object|heat|heat up|heat * up|warm|warm up|warm * up|cook|microwave|nuke|heating|warming|
        cooking|microwaving""",
    CLEAN: """clean object|clean|clean off|clean * off|wash|wash off|wash * off|rinse|rinse off|rinse * off|
        scrub|cleaning|washing|rinsing""",
    SLICE: """slice object|slice|slice up|cut|cut up|chop|chop up|dice|slicing|cutting|chopping""",
    TOGGLE: """toggle object|toggle object on|toggle object off|turn on|turn off|turn * on|turn * off|switch on|
        switch off|switch * on|switch * off|toggle|use|light|activate|deactivate|power on|turn|switch|
        turning on|switching on|toggling""",
    CARRY: """bring|carry|bring * over|bring * back|carry * over|transport|bringing|carrying""",
    SKIP: """open object|close object|open|close|shut|look|look at|look around|examine|inspect|observe|check|
        view|face|turn around|turn left|turn right|rotate|wait|stand|done|stop|finish|end|verify|confirm|ensure|
        hold|read|study|admire|watch|inventory|opening|closing|examining|inspecting|looking|think|plan|repeat|
        complete|task|note""",
}
VERBS = sorted(((tuple(p.split()), a) for a, ps in _VERBS.items() for p in re.split(r"\s*\|\s*", ps.strip())),
               key=lambda pa: -len(pa[0]))
STARTS = frozenset(p[0] for p, _ in VERBS)
# Words before the verb that do not change the step ("Next, carefully pick up", "You'll need to go to")
FILLER = frozenset("""then next now first firstly second secondly third thirdly finally lastly afterwards afterward
also again and subsequently carefully quickly gently please simply just so immediately once more step""".split())
MODAL = ("you need to", "you will need to", "you ll need to", "you should", "you must", "you d need to", "we need to",
         "we will", "we ll", "we should", "i will", "i ll", "i would", "i need to", "i should", "i must", "i d", "i",
         "let s",
         "let us", "the robot should", "the robot will", "the robot needs to", "it should", "it will", "it needs to",
         "he should", "she should", "they should", "the agent should", "the agent will", "robot", "agent",
         "make sure to", "be sure to", "remember to", "don t forget to", "go ahead and", "proceed to", "try to",
         "start by", "begin by", "to begin", "to start", "after that", "once there", "once you re there", "there",
         "we", "you", "need to", "in order to", "now", "it s time to", "time to", "go and", "then")
SUBORDINATE = frozenset("after once when while before if since as because although with without now having so".split())
# The place or tool an action implies: named beside it, it is not its object
IMPLIED = {HEAT: {"microwave", "stoveburner", "oven"}, COOL: {"fridge"}, CLEAN: {"sinkbasin", "sink", "faucet"},
           SLICE: {"knife", "butterknife"}, TOGGLE: set(), PICK: set(), GOTO: set(), PUT: set()}
AT = frozenset("in into on onto inside atop at under beneath below above within".split())
TO = frozenset("to toward towards".split())
FROM = frozenset("from off out".split())


@dataclass
class State:
    """What a plan has done so far: the object held, the place the agent went to last, the last Put."""

    held: str | None = None
    at: str | None = None
    last_put: tuple[str, str] | None = None


@dataclass
class Read:
    """What one clause says: steps (an empty list: nothing to do), else `why` it cannot be read."""

    steps: list = field(default_factory=list)
    why: str | None = None
    skipped: bool = False      # an open/close/look step: done by ALFRED's high-level actions themselves


def tokens(text: str) -> list[str]:
    """Words and the punctuation that splits clauses; markdown, ids and instance numbers gone."""
    text = re.sub(r"[*_`#>]+", " ", text)
    text = re.sub(r"\b([A-Za-z]+)\|[-+0-9.|A-Za-z_]*", r"\1", text)
    text = re.sub(r"(?<=[a-z])(?=[A-Z][a-z])", " ", text)   # CounterTop -> Counter Top (the name joins again)
    text = re.sub(r"\s[-\u2013\u2014]+\s|[\u2013\u2014]|[()\[\]]", " , ", text.replace("’", "'"))
    return re.findall(r"[a-z]+|[,;:]", text.lower().replace("'", " "))


def verb_at(toks: list[str], i: int) -> tuple[str, int, int] | None:
    """(action, the verb's first object position, the position of a `*` particle after it or -1) of the verb
    phrase that starts at toks[i]."""
    if i >= len(toks) or toks[i] not in STARTS:
        return None
    for phrase, action in VERBS:
        if "*" in phrase:
            k = phrase.index("*")
            head, tail = phrase[:k], phrase[k + 1:]
            if tuple(toks[i:i + len(head)]) != head or toks[i + len(head):i + len(head) + len(tail)] == list(tail):
                continue
            for j in range(i + len(head) + 1, min(len(toks), i + len(head) + 6)):   # the object, a few words
                if tuple(toks[j:j + len(tail)]) == tail and not (set(toks[i + len(head):j]) & {",", ";", ":"}):
                    return action, i + len(head), j
            continue
        if tuple(toks[i:i + len(phrase)]) == phrase:
            if phrase == ("set",) and toks[i + 1:i + 2] == ["of"]:    # "a set of keys" is no verb
                return None
            return action, i + len(phrase), -1
    return None


def lead(toks: list[str], i: int = 0) -> int:
    """The position after the words that may stand before the verb (fillers, "you'll need to", a numbering)."""
    while i < len(toks):
        if toks[i] in FILLER or toks[i] in (",", ":"):
            i += 1
            continue
        for m in MODAL:
            mw = m.split()
            if tuple(toks[i:i + len(mw)]) == tuple(mw) and (m != "proceed to" or verb_at(toks, i + 2)) and \
                    (m not in ("go and", "there", "i", "we", "you", "then") or verb_at(toks, i + len(mw))):
                i += len(mw)
                break
        else:
            return i
    return i


def clauses(toks: list[str]) -> list[list[str]]:
    """A sentence's clauses: split at `;` always, and at a comma, `and`, `then` or `and then` before a verb."""
    out, cur, i = [], [], 0
    while i < len(toks):
        t = toks[i]
        if t == ";":
            out.append(cur); cur = []; i += 1; continue
        if t in (",", "and", "then", "before") and cur:
            j = lead(toks, i + 1)
            if verb_at(toks, j):
                out.append(cur); cur = []; i += 1; continue
        cur.append(t)
        i += 1
    out.append(cur)
    return [c for c in out if c]


def objects(toks: list[str], vocab: Vocabulary, prefer=()) -> list[tuple[str, str]]:
    """(role, name) of each noun phrase: role `obj` (no preposition before it), `at` (in/on/at/to ...), `from`,
    `with`; name a type, `<it>` for a pronoun or `<there>`, or a name that fits no type as written."""
    out, role, phrase = [], "obj", []

    def flush():
        if phrase:
            out.append((role, vocab.phrase(phrase, prefer) or "".join(phrase)))
            phrase.clear()

    i = 0
    while i < len(toks):
        t = toks[i]
        if t in (",", ";", ":"):
            flush(); i += 1; continue
        if t == "of" and phrase:
            # "bar of soap": a compound, read as "soap bar" where that names a type ("bottle of wine" too)
            rest = [w for w in toks[i + 1:i + 4] if w not in STOP and w not in (",", ";", ":")]
            if rest and vocab.one(rest[0] + phrase[-1]) or (rest and vocab.one(rest[0] + phrase[-1] + "s")):
                joined = vocab.one(rest[0] + phrase[-1]) or vocab.one(rest[0] + phrase[-1] + "s")
                phrase.clear()
                k = toks.index(rest[0], i + 1)
                out.append((role, joined))
                i = k + 1
                continue
            if phrase and phrase[-1] in ("set", "pair", "piece", "slice", "bunch", "head", "loaf", "roll", "bar",
                                         "bottle", "box", "glass", "cup", "stack"):
                if phrase[-1] in ("set", "pair", "piece", "slice", "bunch", "head", "loaf", "stack"):
                    phrase.pop()      # "set of keys": the keys
                i += 1
                continue
            flush(); i += 1; continue
        if t in AT or t in FROM or t in TO or t in ("with", "using", "beside", "next", "near", "behind", "where",
                                                    "which", "so", "until", "for", "by", "through", "across",
                                                    "around", "against", "is", "are", "was", "be", "you", "if",
                                                    "while", "as", "and"):
            flush()
            if t != "and":      # "the fork and the knife": the same role
                role = ("at" if t in AT else "from" if t in FROM else "to" if t in TO else
                        "with" if t in ("with", "using", "by") else "rest")
            if t in ("out",) and toks[i + 1:i + 2] == ["of"]:
                i += 1
            i += 1
            continue
        if t == "there" or t == "here":
            flush(); out.append((role, "<there>")); i += 1; continue
        if t in ("one", "each", "either", "any", "some", "all", "both") and toks[i + 1:i + 2] == ["of"]:
            i += 2       # "one of the books": the books
            continue
        if t in PRONOUNS:
            flush(); out.append((role, "<it>")); i += 1; continue
        if t in STOP or t == "s":
            i += 1
            continue
        phrase.append(t)
        i += 1
    flush()
    return out


def first(objs, roles, exclude=frozenset()) -> str | None:
    return next((n for r, n in objs if r in roles and n not in exclude), None)


def read_clause(toks: list[str], vocab: Vocabulary, state: State) -> Read:
    """One clause, its verb at its start, as steps (navigation the clause names added where the agent is not there
    yet: "take the box from the couch" goes to the couch first)."""
    i = lead(toks)
    if i < len(toks) and toks[i] in SUBORDINATE:
        return Read(why="a subordinate clause", skipped=True)
    v = verb_at(toks, i)
    if v is None:
        return Read(why="no ALFRED action")
    action, j, particle = v
    verb = toks[i]
    rest = toks[j:particle] + toks[particle + 1:] if particle >= 0 else toks[j:]
    purpose = next((k + 1 for k, t in enumerate(rest) if t == "to" and verb_at(rest, k + 1) and
                    not (vocab.one(rest[k + 1]) and rest[k + 2:k + 3] not in (["it"], ["them"], ["the"], ["a"]))),
                   None)
    if purpose is not None and (action in (TOGGLE, PICK) and verb in ("use", "get", "take", "grab") or
                                action == SKIP):
        return read_clause(rest[purpose:], vocab, state)      # "use the knife to slice the apple"
    if action == TOGGLE and verb in ("turn", "switch") and not ({"on", "off"} & set(toks[i:])):
        return Read(why="a turn without on or off", skipped=True)
    if action == SKIP:
        return Read(skipped=True, why="done by ALFRED's high-level actions")
    c = Clause(verb, rest, purpose, objects(rest[:purpose - 1] if purpose else rest, vocab, {state.held, state.at}),
               vocab, state)
    return CLAUSE_READERS.get(action, read_operation)(c, action)


@dataclass
class Clause:
    """A clause being read: its verb, the words after it, where a purpose ("to chill it") starts, the objects it
    names with their roles, and what is known (the vocabulary, where the agent is and what it holds)."""

    verb: str
    rest: list[str]
    purpose: int | None
    objs: list
    vocab: Vocabulary
    state: State

    def it(self, n: str) -> str:
        return self.state.held if n == "<it>" else self.state.at if n == "<there>" else n


def read_goto(c: Clause, _action: str) -> Read:
    if c.verb in ("find", "locate"):   # "find the apple on the counter": the counter is where to go
        target = first(c.objs, ("at",), {"<it>", "<there>"}) or first(c.objs, ("obj",))
    else:
        target = first(c.objs, ("obj", "at", "to")) or first(c.objs, ("from", "rest"))
    target = c.it(target) if target else None
    if not target:
        return Read(why="GotoLocation without a place")
    return Read([(GOTO, (target,))])


def read_carry(c: Clause, _action: str) -> Read:
    target, obj = first(c.objs, ("to", "at"), {"<it>"}), first(c.objs, ("obj",))
    if not target:
        return Read(why="carry without a place")
    steps = [(PICK, (obj,))] if obj and obj not in ("<it>", "<there>") and obj != c.state.held else []
    return Read(steps + [(GOTO, (c.it(target),))])


def read_pick(c: Clause, _action: str) -> Read:
    state, steps = c.state, []
    obj = first(c.objs, ("obj",)) or first(c.objs, ("at",))
    if obj == "<it>":      # "take it out" of what it holds; else what was just put here; else where it is
        obj = state.held or (state.last_put[1] if state.last_put and state.last_put[1] == state.at else state.at)
    if not obj or obj == "<there>":
        return Read(why="PickupObject without its object")
    place = next((n for r, n in c.objs if r in ("from", "at") and n not in ("<it>", "<there>", obj) and
                  n in c.vocab.known), None)
    if place and not same_place(place, state.at):
        steps.append((GOTO, (place,)))
    steps.append((PICK, (obj,)))
    to = first(c.objs, ("to",), {"<it>", "<there>"})
    if to:                                 # "take the apple to the fridge"
        steps.append((GOTO, (to,)))
    return Read(steps)


def read_put(c: Clause, _action: str) -> Read:
    state, steps = c.state, []
    obj = first(c.objs, ("obj",))
    place = first(c.objs, ("at", "to"), {"<it>"}) or first(c.objs, ("at", "to"))
    obj = state.held if obj in (None, "<it>", "<there>") or (obj not in c.vocab.known and state.held) else obj
    place = state.at if place in (None, "<it>", "<there>") else place
    if c.verb in ("throw", "toss", "discard", "dispose") and not first(c.objs, ("at", "to")):
        place = c.vocab.one("garbagecan") or "garbagecan"
    if not obj or not place:
        return Read(why="PutObject without its object or place")
    if c.purpose is not None:                # "put the plate in the fridge to chill it": cooling, as ALFRED's
        p = verb_at(c.rest, c.purpose)
        if p and p[0] in (HEAT, COOL, CLEAN):
            if place != state.at:
                steps.append((GOTO, (place,)))
            return Read(steps + [(p[0], (obj,))])
    if not same_place(place, state.at):
        steps.append((GOTO, (place,)))
    elif state.at:
        place = state.at
    return Read(steps + [(PUT, (obj, place))])


def read_operation(c: Clause, action: str) -> Read:
    """Heat, cool, clean, slice, toggle: the appliance or tool named beside the object is not the object."""
    state, steps = c.state, []
    implied = {x for w in IMPLIED[action] for x in (w, c.vocab.one(w))}
    obj = first(c.objs, ("obj",), implied) or (first(c.objs, ("at",), implied) if action == TOGGLE else None)
    if obj and obj not in c.vocab.known and obj[0] != "<" and state.held and action in (HEAT, COOL, CLEAN):
        obj = state.held            # "heat the slice" while holding the apple: what it holds
    if obj in (None, "<it>", "<there>"):
        if action == SLICE:     # slice "it": what was put down here, else where the agent went
            obj = state.last_put[0] if state.last_put and state.last_put[1] == state.at else state.at
        elif action == TOGGLE:
            obj = state.at
        else:
            obj = state.held or (state.last_put[0] if state.last_put else None)
    if not obj:
        return Read(why=f"{action} without its object")
    named = next((n for r, n in c.objs if n in implied), None)
    if named and action in (HEAT, COOL, CLEAN):
        place = c.vocab.one("sinkbasin") or "sinkbasin" if action == CLEAN else named
        if place != state.at and not (action == CLEAN and state.at in implied):
            steps.append((GOTO, (place,)))
    return Read(steps + [(action, (obj,))])


CLAUSE_READERS = {GOTO: read_goto, CARRY: read_carry, PICK: read_pick, PUT: read_put}


def same_place(a: str | None, b: str | None) -> bool:
    """Two names of one place ("chair" where the agent is at the armchair)."""
    return bool(a and b) and (a == b or (len(a) >= 4 and len(b) >= 4 and (a.endswith(b) or b.endswith(a))))


def read_sentence(text: str, vocab: Vocabulary, state: State) -> list[Read]:
    """Each clause of a sentence read, `state` carried from one to the next."""
    out = []
    for c in clauses(tokens(text)):
        r = read_clause(c, vocab, state)
        for action, args in r.steps:
            advance(state, action, args)
        out.append(r)
    return out


def advance(state: State, action: str, args: tuple) -> None:
    """What a step changes: the object held, the place, the last Put."""
    if action == GOTO:
        state.at = args[0]
    elif action == PICK:
        state.held = args[0]
    elif action == PUT:
        state.held, state.last_put = None, (args[0], args[1])

