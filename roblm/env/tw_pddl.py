"""TextWorld's PDDL games (`game.tw-pddl`: domain, grammar, problem) interpreted as TextWorld 1.7's PddlEnv plays them.

The game file is the game: the domain's actions decide what applies (PDDL semantics, as Fast Downward grounds them),
the grammar's templates and rules say every word, and the problem is the house. Nothing here knows ALFRED; the
ALFWorld naming (`AlfredDemangler`) lives in `alfworld_files.py`. What TextWorld does that PDDL does not say, and is
kept here on purpose (docs/agents.md, "ALFWorld's own games"):
- the grammar's queries read TextWorld's fact set, which holds `not_p(...)` facts only where an effect deleted p;
- a query never binds two placeholders to one object; a rule's first applicable alternative is taken;
- admissible commands are the applicable actions' texts, sorted, without duplicates; a command that is not one of
  them changes nothing and is answered "Nothing happens.".
"""
from __future__ import annotations

import functools
import operator
import re
from collections import defaultdict
from dataclasses import dataclass, field
from itertools import product

from roblm.env.tw_grammar import Entity, GameFileError, Grammar

NOTHING = "Nothing happens."


# --- PDDL ----------------------------------------------------------------------------------------------------------
def sexprs(text: str) -> list:
    """PDDL text as nested lists, lowercased, `;` comments dropped (Fast Downward's reader)."""
    tokens = re.findall(r"\(|\)|[^\s()]+", "\n".join(line.split(";", 1)[0] for line in text.lower().splitlines()))
    stack: list[list] = [[]]
    for t in tokens:
        if t == "(":
            stack.append([])
        elif t == ")":
            if len(stack) == 1:
                raise GameFileError("unbalanced ')' in PDDL")
            done = stack.pop()
            stack[-1].append(done)
        else:
            stack[-1].append(t)
    if len(stack) != 1 or len(stack[0]) != 1:
        raise GameFileError("unbalanced '(' in PDDL" if len(stack) != 1 else "PDDL text is not one expression")
    return stack[0][0]


def typed(items: list) -> list[tuple[str, str]]:
    """`?a ?b - t ?c - u` -> [(a, t), (b, t), (c, u)] (untyped: object); `?` dropped."""
    out, names = [], []
    it = iter(items)
    for x in it:
        if x == "-":
            t = next(it)
            out += [(n, t) for n in names]
            names = []
        else:
            names.append(x.lstrip("?"))
    return out + [(n, "object") for n in names]


@dataclass
class Clause:
    """One disjunct of a formula in DNF: atoms that must hold, atoms that must not, (in)equalities, extra variables
    (hoisted `exists`)."""

    pos: list[tuple] = field(default_factory=list)
    neg: list[tuple] = field(default_factory=list)
    eq: list[tuple] = field(default_factory=list)
    neq: list[tuple] = field(default_factory=list)
    extra: list[tuple[str, str]] = field(default_factory=list)

    def __add__(self, other: "Clause") -> "Clause":
        return Clause(self.pos + other.pos, self.neg + other.neg, self.eq + other.eq, self.neq + other.neq,
                      self.extra + other.extra)


class _Fresh:
    def __init__(self):
        self.n = 0

    def __call__(self, name: str) -> str:
        self.n += 1
        return f"{name}#{self.n}"


def dnf(f, rename: dict | None = None, negated: bool = False, fresh: _Fresh | None = None) -> list[Clause]:
    """A precondition or goal as clauses (or of ands), `exists` hoisted with fresh names, negation pushed to atoms."""
    rename, fresh = rename or {}, fresh or _Fresh()
    if not f:
        return [Clause()]
    head = f[0] if isinstance(f[0], str) else None

    def arg(x):
        return ("?", rename.get(x[1:], x[1:])) if x.startswith("?") else ("c", x)

    if head == "and" or head == "or":
        parts = [dnf(g, rename, negated, fresh) for g in f[1:]]
        if (head == "and") != negated:
            out = [Clause()]
            for p in parts:
                out = [a + b for a in out for b in p]
            return out
        return [c for p in parts for c in p]
    if head == "not":
        return dnf(f[1], rename, not negated, fresh)
    if head in ("exists", "forall"):
        if (head == "forall") != negated:
            raise GameFileError(f"'{head}' under {'not' if negated else 'a positive context'} is not supported")
        vs = typed(f[1])
        inner = dict(rename, **{n: fresh(n) for n, _ in vs})
        clauses = dnf(f[2], inner, negated, fresh)
        return [Clause(c.pos, c.neg, c.eq, c.neq, [(inner[n], t) for n, t in vs] + c.extra) for c in clauses]
    if head == "imply":
        return dnf(["or", ["not", f[1]], f[2]], rename, negated, fresh)
    if head == "=":
        lit = (arg(f[1]), arg(f[2]))
        return [Clause(neq=[lit])] if negated else [Clause(eq=[lit])]
    if head is None:
        raise GameFileError(f"not a formula: {f!r}")
    atom = (head,) + tuple(arg(x) for x in f[1:])
    return [Clause(neg=[atom])] if negated else [Clause(pos=[atom])]


@dataclass
class Effect:
    """`(when cond (and lits))` or an unconditional literal set: atoms set true, atoms set false."""

    cond: list[Clause] | None
    add: list[tuple]
    delete: list[tuple]


def effects(f) -> list[Effect]:

    def arg(x):
        return ("?", x[1:]) if x.startswith("?") else ("c", x)

    out: list[Effect] = []
    base = Effect(None, [], [])

    def walk(g, into: Effect):
        if not g:
            return
        h = g[0]
        if h == "and":
            for x in g[1:]:
                walk(x, into)
        elif h == "when":
            e = Effect(dnf(g[1]), [], [])
            walk(g[2], e)
            out.append(e)
        elif h == "not":
            into.delete.append((g[1][0],) + tuple(arg(x) for x in g[1][1:]))
        elif h in ("increase", "decrease", "assign"):
            pass     # action costs: no state of the game
        elif h == "forall":
            raise GameFileError("'forall' effects are not supported")
        else:
            into.add.append((h,) + tuple(arg(x) for x in g[1:]))

    walk(f, base)
    return [base] + out


@dataclass
class Schema:
    name: str
    params: list[tuple[str, str]]
    pre: list[Clause]
    effects: list[Effect]

    @functools.cached_property
    def param_types(self) -> dict[str, str]:
        return dict(self.params)


class Domain:
    """A PDDL domain: its types and action schemas."""

    def __init__(self, text: str):
        d = sexprs(text)
        if not d or d[0] != "define":
            raise GameFileError("the PDDL domain does not start with (define ...)")
        self.types: dict[str, str] = {}
        self.schemas: dict[str, Schema] = {}
        self.constants: dict[str, str] = {}
        self.predicates: dict[str, list[str]] = {}
        for part in d[1:]:
            if part[0] == ":types":
                self.types.update({n: t for n, t in typed(part[1:])})
            elif part[0] == ":constants":
                self.constants.update(dict(typed(part[1:])))
            elif part[0] == ":predicates":
                self.predicates.update({p[0]: [t for _, t in typed(p[1:])] for p in part[1:] if p})
            elif part[0] == ":action":
                k = {part[i]: part[i + 1] for i in range(2, len(part) - 1, 2)}
                self.schemas[part[1]] = Schema(part[1], typed(k.get(":parameters", [])),
                                               dnf(k.get(":precondition", [])), effects(k.get(":effect", [])))
        # every type descends from `object` (Fast Downward's root type)
        self.types.pop("object", None)
        self._subtypes: dict[str, set[str]] = {}

    def named_objects(self) -> dict[str, str]:
        """The objects the actions name (`SinkType` in a precondition), with the type their predicate gives them."""
        out: dict[str, str] = {}

        def atoms(clauses):
            for c in clauses:
                yield from c.pos + c.neg

        for s in self.schemas.values():
            for atom in [*atoms(s.pre), *(a for e in s.effects for a in e.add + e.delete + list(atoms(e.cond or [])))]:
                types = self.predicates.get(atom[0], [])
                for k, (kind, x) in enumerate(atom[1:]):
                    if kind == "c":
                        out.setdefault(x, types[k] if k < len(types) else "object")
        return out

    def subtypes(self, t: str) -> set[str]:
        if t in self._subtypes:
            return self._subtypes[t]
        self._subtypes[t] = out = self._descendants(t)
        return out

    def _descendants(self, t: str) -> set[str]:
        if t == "object":
            return {"object", *self.types}
        out, frontier = {t}, [t]
        while frontier:
            x = frontier.pop()
            for n, sup in self.types.items():
                if sup == x and n not in out:
                    out.add(n)
                    frontier.append(n)
        return out


class Problem:
    """A PDDL problem: objects with their types, the initial facts, the goal."""

    def __init__(self, text: str, domain: Domain):
        p = sexprs(text)
        if not p or p[0] != "define":
            raise GameFileError("the PDDL problem does not start with (define ...)")
        self.objects: dict[str, str] = dict(domain.constants)
        self.init: set[tuple] = set()
        self.goal: list[Clause] = [Clause()]
        for part in p[1:]:
            if part[0] == ":objects":
                self.objects.update(dict(typed(part[1:])))
            elif part[0] == ":init":
                for fact in part[1:]:
                    if fact[0] == "=" or fact[0] == "not":   # numeric fluents (distances), explicit negatives
                        continue
                    self.init.add(tuple(fact))
            elif part[0] == ":goal":
                self.goal = dnf(part[1])
        for fact in self.init:
            for x in fact[1:]:
                if x not in self.objects:
                    raise GameFileError(f"the PDDL problem's :init names {x!r}, which is not one of its :objects")


# --- the state: facts with an index per argument -------------------------------------------------------------------
class Facts:
    """A set of ground atoms with lookups by predicate and by (predicate, position, object)."""

    __slots__ = ("by_pred", "by_arg")

    def __init__(self, atoms=()):
        self.by_pred: dict[str, set] = defaultdict(set)
        self.by_arg: dict[tuple, set] = defaultdict(set)
        for a in atoms:
            self.add(a)

    def add(self, atom: tuple) -> None:
        s = self.by_pred[atom[0]]
        if atom[1:] in s:
            return
        s.add(atom[1:])
        for i, x in enumerate(atom[1:]):
            self.by_arg[(atom[0], i, x)].add(atom[1:])

    def discard(self, atom: tuple) -> None:
        s = self.by_pred.get(atom[0])
        if not s or atom[1:] not in s:
            return
        s.discard(atom[1:])
        for i, x in enumerate(atom[1:]):
            self.by_arg[(atom[0], i, x)].discard(atom[1:])

    def __contains__(self, atom: tuple) -> bool:
        s = self.by_pred.get(atom[0])
        return bool(s) and atom[1:] in s

    def copy(self) -> "Facts":
        f = Facts()
        f.by_pred = defaultdict(set, {k: set(v) for k, v in self.by_pred.items() if v})
        f.by_arg = defaultdict(set, {k: set(v) for k, v in self.by_arg.items() if v})
        return f


def ground(atom: tuple, b: dict) -> tuple:
    """An atom of a schema with its variables bound: (predicate, object, ...)."""
    return (atom[0],) + tuple(x[1] if x[0] == "c" else b[x[1]] for x in atom[1:])


_COMPILED: dict[str, object] = {}   # JoinPlan source -> its code


def _frozen(cache: dict, facts: Facts, preds) -> tuple:
    """The facts of these predicates as a key, each kept in `cache` until `Game._changed` forgets it."""
    out = []
    for p in preds:
        f = cache.get(p)
        if f is None:
            f = cache[p] = frozenset(facts.by_pred.get(p, ()))
        out.append(f)
    return tuple(out)


class JoinPlan:
    """A clause's join over the facts, ordered once (the action schemas' hot path): each step a lookup of one atom's
    facts by an argument already bound, or a membership test once all are; variables held by index."""

    def __init__(self, clause: Clause, params: list[tuple[str, str]], facts: Facts, objects_of, typed_set,
                 given: tuple[str, ...] = ()):
        """`given`: variables bound before the join (an effect's condition: the action's binding), first in
        `names`; then `params`, then the clause's own (`exists`) variables."""
        names = list(given) + [n for n, _ in params if n not in given]
        self.names = names = names + [n for n, _ in clause.extra if n not in names]
        types = {n: t for n, t in [*params, *clause.extra] if n not in given}
        self.n_given, self.n = len(given), len(names)
        idx = {v: i for i, v in enumerate(names)}

        def src(a):
            return ("c", a[1]) if a[0] == "c" else ("v", idx[a[1]])

        def size(pred, pos=None):
            n = len(facts.by_pred.get(pred, ()))
            if pos is None:
                return n
            distinct = len({args[pos] for args in facts.by_pred.get(pred, ()) if pos < len(args)}) or 1
            return n / distinct

        bound: set[int] = set(range(len(given)))
        todo, self.steps = list(clause.pos), []
        while todo:
            def cost(atom):
                srcs = [src(a) for a in atom[1:]]
                free = [k for k, (kind, v) in enumerate(srcs) if kind == "v" and v not in bound]
                if not free:
                    return (-1, 0)
                keyed = [k for k, (kind, v) in enumerate(srcs) if kind == "c" or v in bound]
                return (0, min((size(atom[0], k) for k in keyed), default=size(atom[0])))
            atom = min(todo, key=cost)
            todo.remove(atom)
            srcs = [src(a) for a in atom[1:]]
            known = [(k, sv) for k, sv in enumerate(srcs) if sv[0] == "c" or sv[1] in bound]
            new = []
            for k, (kind, v) in enumerate(srcs):
                if kind == "v" and v not in bound and v not in [x for _, x in new]:
                    new.append((k, v))
                elif kind == "v" and v in [x for _, x in new]:
                    known.append((k, ("v", v)))     # a variable twice in one atom: the second must agree
            if not new:
                self.steps.append(("test", atom[0], tuple(srcs)))
            else:
                key = known[0] if known and known[0][1][0] == "c" or (known and known[0][1][1] in bound) else None
                checks = tuple(kv for kv in known if kv is not key)
                self.steps.append(("join", atom[0], len(srcs), key, checks, tuple(new)))
                bound.update(v for _, v in new)
        self.free = [(i, objects_of(types[n])) for n, i in idx.items() if i not in bound]
        # typed variables bound by a join are checked against their type's objects
        self.typed = [(idx[n], typed_set(t)) for n, t in types.items() if t != "object" and idx[n] in bound]
        self.neg = [(a[0], tuple(src(x) for x in a[1:])) for a in clause.neg]
        self.eq = [(src(x), src(y)) for x, y in clause.eq]
        self.neq = [(src(x), src(y)) for x, y in clause.neq]

    def run(self, facts: Facts, given: tuple = ()):
        """The values of every binding (`names`, in order) under which the clause holds."""
        vals = list(given) + [None] * (self.n - self.n_given)
        steps, by_pred, by_arg = self.steps, facts.by_pred, facts.by_arg

        def val(sv):
            return sv[1] if sv[0] == "c" else vals[sv[1]]

        def rec(k):
            if k == len(steps):
                yield from self._finish(vals, facts, val)
                return
            step = steps[k]
            if step[0] == "test":
                if tuple(val(sv) for sv in step[2]) in by_pred.get(step[1], ()):
                    yield from rec(k + 1)
                return
            _, pred, arity, key, checks, new = step
            cands = by_pred.get(pred, ()) if key is None else by_arg.get((pred, key[0], val(key[1])), ())
            for args in tuple(cands):
                if len(args) != arity or any(args[p] != val(sv) for p, sv in checks):
                    continue
                for p, i in new:
                    vals[i] = args[p]
                yield from rec(k + 1)

        yield from rec(0)

    def all(self, facts: Facts) -> list[tuple]:
        """`run`'s bindings, in its order, as a list: the join compiled once into nested loops (`_source`)."""
        fn = self.__dict__.get("_all")
        if fn is None:
            scope = {"product": product}
            src = self._source(scope)
            code = _COMPILED.get(src)
            if code is None:   # one plan's shape, in every game that has it (its constants live in `scope`)
                if len(_COMPILED) > 4096:
                    _COMPILED.clear()
                code = _COMPILED[src] = compile(src, "<JoinPlan>", "exec")
            exec(code, scope)
            fn = self._all = scope["join"]
        return fn(facts.by_pred, facts.by_arg)

    def _source(self, scope: dict) -> str:
        """The Python of `run` for this plan, with no binding given: one loop per join step, one test per check,
        in `run`'s order (constants and object lists bound in `scope`)."""
        assert self.n_given == 0
        consts: dict = {}

        def const(x) -> str:
            name = consts.setdefault(repr(x), f"K{len(consts)}")
            scope[name] = x
            return name

        def val(sv) -> str:
            return const(sv[1]) if sv[0] == "c" else f"v{sv[1]}"

        def tup(srcs) -> str:
            return "(" + "".join(val(sv) + ", " for sv in srcs) + ")"

        lines, depth = ["def join(by_pred, by_arg):", " out = []"], 1
        for k, step in enumerate(self.steps):
            ind = " " * depth
            if step[0] == "test":
                lines.append(f"{ind}if {tup(step[2])} in by_pred.get({const(step[1])}, ()):")
                depth += 1
                continue
            _, pred, arity, key, checks, new = step
            cands = (f"by_pred.get({const(pred)}, ())" if key is None else
                     f"by_arg.get(({const(pred)}, {key[0]}, {val(key[1])}), ())")
            conds = [f"len(a{k}) == {arity}"] + [f"a{k}[{p}] == {val(sv)}" for p, sv in checks]
            lines.append(f"{ind}for a{k} in {cands}:")
            lines.append(f"{ind} if {' and '.join(conds)}:")
            depth += 2
            lines += [f"{' ' * depth}v{i} = a{k}[{p}]" for p, i in new]
        for j, (i, objs) in enumerate(self.free):
            lines.append(f"{' ' * depth}for v{i} in {const(tuple(objs))}:")
            depth += 1
        conds = [f"v{i} in {const(objs)}" for i, objs in self.typed]
        conds += [f"{tup(srcs)} not in by_pred.get({const(p)}, ())" for p, srcs in self.neg]
        conds += [f"{val(x)} == {val(y)}" for x, y in self.eq] + [f"{val(x)} != {val(y)}" for x, y in self.neq]
        if conds:
            lines.append(f"{' ' * depth}if {' and '.join(conds)}:")
            depth += 1
        lines.append(f"{' ' * depth}out.append(({''.join(f'v{i}, ' for i in range(self.n))}))")
        lines.append(" return out")
        return "\n".join(lines) + "\n"

    def _finish(self, vals, facts, val):
        for combo in product(*(objs for _, objs in self.free)):
            for (i, _), x in zip(self.free, combo):
                vals[i] = x
            if any(vals[i] not in objs for i, objs in self.typed):
                continue
            if any((p,) + tuple(val(sv) for sv in srcs) in facts for p, srcs in self.neg):
                continue
            if all(val(x) == val(y) for x, y in self.eq) and all(val(x) != val(y) for x, y in self.neq):
                yield tuple(vals)


class Game:
    """One TextWorld PDDL game: `reset()`, `step(command)`, `admissible`, `won`, as TextWorld's PddlEnv plays it."""

    def __init__(self, data: dict, naming=None, source: str = "game"):
        """`data`: a game file's JSON (`pddl_domain`, `grammar`, `pddl_problem`); `naming(ids) -> {id: name}`:
        the names the text uses (TextWorld's own: the ids)."""
        for key in ("pddl_domain", "grammar", "pddl_problem"):
            if not isinstance(data.get(key), str):
                raise GameFileError(f"{source}: no {key!r} text")
        self.source = source
        try:
            self.domain = Domain(data["pddl_domain"])
        except GameFileError as e:
            raise GameFileError(f"{source}: pddl_domain: {e}") from None
        try:
            self.problem = Problem(data["pddl_problem"], self.domain)
        except GameFileError as e:
            raise GameFileError(f"{source}: pddl_problem: {e}") from None
        self.grammar = Grammar(data["grammar"], source)
        # a domain action with no template in the grammar: TextWorld fails once it applies; here, at once
        missing = [a for a in self.domain.schemas if a not in self.grammar.actions]
        if missing:
            raise GameFileError(f"{source}: the grammar has no template for the domain's {', '.join(missing)}")
        self.types = self.problem.objects
        self._by_type: dict[str, list[str]] = {}
        # the entities TextWorld knows: whatever some initial fact names
        ids = sorted({x for f in self.problem.init for x in f[1:]})
        self.names = naming(ids) if naming else {i: i for i in ids}
        self._entities: dict = {}
        # what can change (a predicate some effect sets), and what each part of the game reads of it: the caches of
        # applicable actions, of the goal and of command texts are keyed by exactly that
        fluent = {a[0] for s in self.domain.schemas.values() for e in s.effects for a in e.add + e.delete}
        self._reads = {n: sorted({a[0] for c in s.pre for a in c.pos + c.neg} & fluent)
                       for n, s in self.domain.schemas.items()}
        self._goal_reads = sorted({a[0] for c in self.problem.goal for a in c.pos + c.neg} & fluent)
        self._static_templates = {n for n, a in self.grammar.actions.items()
                                  if not {p.removeprefix("not_") for p in self.grammar.reads(a.template)} & fluent}
        # what a text reads that can change: fluent facts, and TextWorld's `not_p` facts (what was deleted, which
        # history decides, not the facts alone); a text is derived once per such state (the grammar has no chance)
        self._fluent = fluent
        self._text_reads: dict[str, tuple] = {}
        self._command_reads = self._reads_of(sorted({p for r in self._reads.values() for p in r}), *(
            self.grammar.actions[n].template for n in self.grammar.actions if n not in self._static_templates))
        self._text_cache: dict = {}
        self._commands_cache: dict = {}
        self._app_cache: dict[str, dict] = {n: {} for n in self.domain.schemas}
        self._won_cache: dict = {}
        self._cmd_cache: dict = {}
        self._template_vars: dict = {}   # schema -> the binding's values its command reads
        self._plans: dict = {}
        self._holds_plans: dict = {}
        self._typed: dict = {}
        self.reset()
        self._prepare()

    def _prepare(self) -> None:
        """What every step reads, made once at load (as TextWorld translates the game at reset): each schema's join
        plans (ordered by the initial facts' sizes, as they would be at the first step) compiled, the goal's and
        the conditional effects' plans, and what each action's feedback reads."""
        for s in self.domain.schemas.values():   # per clause: its join and Fast Downward's operator test
            plans = [(c, JoinPlan(c, s.params, self.facts, self.objects_of, self.typed_set)) for c in s.pre]
            self._plans[s.name] = [(c, plan, self._keeps(s, c, plan)) for c, plan in plans]
            for _, plan in plans:
                plan.all(self.facts)
        self._holds_plans_of(self.problem.goal, ())
        for s in self.domain.schemas.values():   # conditional effects, read with the action's binding
            for e in s.effects:
                if e.cond is not None:
                    self._holds_plans_of(e.cond, tuple(n for n, _ in s.params))
        for a in self.grammar.actions.values():
            self._text_reads_of(a.feedback)

    def entity(self, x: str):
        e = self._entities.get(x)
        if e is None:
            e = self._entities[x] = Entity(x, self.names.get(x, x))
        return e

    def objects_of(self, t: str) -> list[str]:
        if t not in self._by_type:
            sub = self.domain.subtypes(t)
            self._by_type[t] = sorted(o for o, ot in self.types.items() if ot in sub)
        return self._by_type[t]

    # --- state ------------------------------------------------------------------------------------------------
    def reset(self) -> str:
        self.facts = Facts(self.problem.init)          # what PDDL holds true
        self.negs = Facts()                            # TextWorld's `not_p` facts, added by deleting effects
        self.moves = 0
        self._changed()
        self.feedback = self.text("#intro#", {})
        return self.feedback

    def save(self):
        return self.facts.copy(), self.negs.copy(), self.moves, self.feedback

    def restore(self, snap) -> None:
        facts, negs, self.moves, self.feedback = snap
        self.facts, self.negs = facts.copy(), negs.copy()
        self._changed()

    def _changed(self, preds=None) -> None:
        """Forget what was read of these predicates (all: None); caches keyed by their content stay."""
        self._actions = None
        if preds is None:
            self._frozen, self._frozen_negs = {}, {}
        else:
            for p in preds:
                self._frozen.pop(p, None)
                self._frozen_negs.pop(p, None)

    def _reads_of(self, facts: list[str], *texts: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
        """(fluent predicates, predicates whose `not_` facts) that `facts` and the grammar's `texts` read."""
        reads = set(facts)
        for t in texts:
            reads |= self.grammar.reads(t)
        return (tuple(sorted({p for p in reads if p in self._fluent})),
                tuple(sorted({p[4:] for p in reads if p.startswith("not_") and p[4:] in self._fluent})))

    def state_key(self, reads: tuple[tuple[str, ...], tuple[str, ...]]) -> tuple:
        """The current facts, and deleted facts, of what `reads` names: what a cached result depends on."""
        pos, neg = reads
        key = self.frozen(pos)
        return key + _frozen(self._frozen_negs, self.negs, neg) if neg else key

    def _text_reads_of(self, start: str) -> tuple:
        """What the text of `start` reads of the state, and of the binding (`You arrive at {r.name}`: r, not
        lstart)."""
        reads = self._text_reads.get(start)
        if reads is None:
            reads = self._text_reads[start] = (self._reads_of([], start), tuple(sorted(self.grammar.variables(start))))
        return reads

    def text(self, start: str, binding: dict, schema: str | None = None) -> str:
        """The grammar's text of `start` now (derived once per state of what it reads)."""
        reads = self._text_reads_of(start)
        key = (start, schema, tuple(binding.get(v) for v in reads[1]), self.state_key(reads[0]))
        out = self._text_cache.get(key)
        if out is None:
            if len(self._text_cache) > 16384:
                self._text_cache.clear()
            out = self._text_cache[key] = self.grammar.derive(start, self, binding, schema)
        return out

    def frozen(self, preds) -> tuple:
        """The current facts of these predicates, as a key (what an action's applicability or the goal reads)."""
        return _frozen(self._frozen, self.facts, preds)

    def typed_set(self, t: str) -> frozenset:
        if t not in self._typed:
            self._typed[t] = frozenset(self.objects_of(t))
        return self._typed[t]

    def holds(self, clauses: list[Clause], binding: dict | None = None) -> bool:
        """Whether some clause holds now, its variables bound as `binding` says (a goal; an effect's condition)."""
        binding = binding or {}
        plans = self._holds_plans_of(clauses, tuple(binding))
        start = tuple(binding.values())
        return any(next(p.run(self.facts, start), None) is not None for p in plans)

    def _holds_plans_of(self, clauses: list[Clause], given: tuple[str, ...]) -> list[JoinPlan]:
        key = (id(clauses), given)
        plans = self._holds_plans.get(key)
        if plans is None:
            plans = self._holds_plans[key] = [JoinPlan(c, [], self.facts, self.objects_of, self.typed_set, given)
                                              for c in clauses]
        return plans

    @property
    def won(self) -> bool:
        key = self.frozen(self._goal_reads)
        if key not in self._won_cache:
            if len(self._won_cache) > 4096:
                self._won_cache.clear()
            self._won_cache[key] = self.holds(self.problem.goal)
        return self._won_cache[key]

    # --- actions ----------------------------------------------------------------------------------------------
    def applicable(self) -> list[tuple[str, dict]]:
        """(schema, binding) of every applicable ground action, each binding once, in schema order."""
        out = []
        for s in self.domain.schemas.values():
            cache = self._app_cache[s.name]
            key = self.frozen(self._reads[s.name])
            found = cache.get(key)
            if found is None:
                if len(cache) > 4096:
                    cache.clear()
                found = cache[key] = self._ground(s)
            out += found
        return out

    def _ground(self, s: Schema) -> list[tuple[str, dict]]:
        out, seen = [], set()
        params = [n for n, _ in s.params]
        n = len(params)
        for _, plan, keeps in self._plans[s.name]:   # (made at load)
            for vals in plan.all(self.facts):
                key = vals[:n]
                if key not in seen and (keeps is True or keeps(vals)):
                    seen.add(key)
                    out.append((s.name, dict(zip(params, key))))
        return out

    @classmethod
    def _keeps(cls, s: Schema, clause: Clause, plan: JoinPlan):
        """`_changes` of this clause's groundings: True where every one is kept (several effects, or an added atom
        of a predicate the precondition holds none of), else it compiled to a test of `plan`'s values."""
        if len(s.effects) > 1 or {a[0] for a in s.effects[0].add} - {a[0] for a in clause.pos}:
            return True
        idx = {v: i for i, v in enumerate(plan.names)}

        def term(a) -> str:
            return repr(a[1]) if a[0] == "c" else f"v[{idx[a[1]]}]"

        def atoms(xs) -> str:   # the ground atoms, as `ground` makes them
            return "{" + ", ".join(f"({x[0]!r}, {''.join(term(a) + ', ' for a in x[1:])})" for x in xs) + "}" \
                if xs else "set()"

        e = s.effects[0]
        src = (f"def keeps(v):\n adds = {atoms(e.add)}\n if adds - {atoms(clause.pos)}:\n  return True\n"
               f" return bool({atoms(e.delete)} - adds - {atoms(clause.neg)})\n")
        code = _COMPILED.get(src)
        if code is None:
            code = _COMPILED[src] = compile(src, "<keeps>", "exec")
        scope: dict = {}
        exec(code, scope)
        return scope["keeps"]

    def command(self, name: str, b: dict) -> str:
        """An applicable action's command (its template's text; kept where the template reads no fluent)."""
        if name not in self._static_templates:
            return self.grammar.command(name, b, self)
        used = self._template_vars.get(name)
        if used is None:   # the text depends on these of the binding alone (`go to` reads `lend` and `r`, not `lstart`)
            names = sorted(self.grammar.variables(self.grammar.actions[name].template) & set(b))
            used = self._template_vars[name] = operator.itemgetter(*names) if names else (lambda _: ())
        key = (name, used(b))
        text = self._cmd_cache.get(key)
        if text is None:
            text = self._cmd_cache[key] = self.grammar.command(name, b, self)
        return text

    def _commands(self) -> tuple[list, list[str], dict]:
        """The applicable actions' (command, schema, binding) in the order the engine finds them, the admissible
        list, and each command's first action: once per state of what the actions and their texts read."""
        if self._actions is None:
            key = self.state_key(self._command_reads)
            found = self._commands_cache.get(key)
            if found is None:
                if len(self._commands_cache) > 4096:
                    self._commands_cache.clear()
                acts = [(self.command(name, b), name, b) for name, b in self.applicable()]
                first: dict = {}
                for c, n, b in acts:
                    first.setdefault(c, (n, b))
                found = self._commands_cache[key] = (acts, sorted(first), first)
            self._actions = found
        return self._actions

    def commands(self) -> list[tuple[str, str, dict]]:
        """(command, schema, binding) for every applicable action, in the order the engine finds them."""
        return self._commands()[0]

    @property
    def admissible(self) -> list[str]:
        return list(self._commands()[1])

    def step(self, command: str) -> str:
        act = self._commands()[2].get(command.strip())
        if act is None:
            self.feedback = NOTHING
            return self.feedback
        self.apply(*act)
        self.moves += 1
        self.feedback = self.text(self.grammar.actions[act[0]].feedback, act[1], act[0])
        return self.feedback

    @staticmethod
    def _changes(s: Schema, clause: Clause, b: dict) -> bool:
        """Whether Fast Downward keeps the ground action as an operator: some effect left once an atom both added
        and deleted is added, and an effect its precondition already fixes (a walk to where the agent stands) is
        dropped. A conditional effect always stays."""
        if len(s.effects) > 1:
            return True

        adds = {ground(a, b) for a in s.effects[0].add}
        if adds - {ground(a, b) for a in clause.pos}:
            return True
        return bool({ground(a, b) for a in s.effects[0].delete} - adds - {ground(a, b) for a in clause.neg})

    def apply(self, name: str, b: dict) -> None:
        """PDDL semantics: every effect's condition read before any change; an atom both added and deleted stays."""
        s = self.domain.schemas[name]

        adds, dels = [], []
        for e in s.effects:
            if e.cond is None or self.holds(e.cond, b):
                adds += [ground(a, b) for a in e.add]
                dels += [ground(a, b) for a in e.delete]
        added = set(adds)
        for a in dels:
            if a not in added:
                self.facts.discard(a)
                self.negs.add(a)
        for a in adds:
            self.facts.add(a)
            self.negs.discard(a)
        self._changed({a[0] for a in adds} | {a[0] for a in dels})

    # --- TextWorld's fact set, as its grammar's queries read it -----------------------------------------------
    def tw_facts(self, pred: str, pos: int | None = None, value: str | None = None):
        """The facts of a predicate (`not_p`: p's deleted ones), or those with `value` at argument `pos`."""
        facts, p = (self.negs, pred[4:]) if pred.startswith("not_") else (self.facts, pred)
        if pos is None:
            return facts.by_pred.get(p, ())
        return facts.by_arg.get((p, pos, value), ())

