"""TextWorld's game grammar (`.twl2`: action templates, feedback rules, a context-sensitive grammar) and its derivation,
as TextWorld 1.7's `textworld.envs.pddl.textgen` derives text: a stack of symbols, each rule's first alternative
whose condition holds, lists joined with the grammar's own separators. Expressions are read, never `eval`ed."""
from __future__ import annotations

import ast
import json
import re
import textwrap
from dataclasses import dataclass



class GameFileError(ValueError):
    """A game file this interpreter cannot read (the message names the file and the part)."""

_STRING = r'"(?:[^"\\]|\\.)*"'
_BLOCK = r'"""(.*?)"""'


@dataclass(frozen=True)
class Entity:
    """What a grammar expression may read of an object (TextWorld's EntityInfo): its name, id and articles."""

    id: str
    name: str
    indefinite: str = "a"
    definite: str = "the"

    def __str__(self) -> str:
        return self.name


@dataclass
class GrammarAction:
    name: str
    template: str
    feedback: str


# --- a rule's right-hand side as symbols: ("T", text) ("N", name) ("E", code) ("C", expr, query) ("L", C) ----------
_TAG = re.compile(r"#([\w()/!<>\-\s,.]+)#")
_LITERAL = re.compile(r'[^;|"<>\[\]#{}]*')
_STATEMENT = re.compile(r"[^|\[\]{}\n<>]+")
_GIVEN = re.compile(r"\s*\|\s*([^;|{}\n\[\]#]+)")


def symbols(text: str, where: str) -> list[tuple]:
    """The symbols of a rule's text. As TextWorld's parser (which reads the longest prefix that parses), text from
    the first place no symbol can start on is dropped: `{r.name})}` reads as `{r.name})`."""
    out, i = [], 0
    while True:
        i = _skip(text, i)
        if i >= len(text):
            break
        c = text[i]
        try:
            if c == "[":
                sym, j = _conditional(text, i + 1, where)
                if not text.startswith("]", j):
                    break
                out.append(("L", sym))
                i = j + 1
            elif c == "{":
                sym, i = _conditional(text, i, where)
                out.append(sym)
            elif c == "#":
                m = _TAG.match(text, i)
                if not m:
                    break
                out.append(("N", m.group(1)))
                i = m.end()
            elif c == '"':
                m = _LITERAL.match(text, i + 1)
                if not text.startswith('"', m.end()):
                    break
                out.append(("T", m.group(0)))
                i = m.end() + 1
            else:
                m = _LITERAL.match(text, i)
                if m.end() == i:
                    break
                out.append(("T", m.group(0)))
                i = m.end()
        except _NoParse:
            break
    return out


_EOL_COMMENT = re.compile(r"(//.*|\s*)\n?")


def _skip(text: str, i: int) -> int:
    """What TextWorld's parser skips before each symbol: tabs, and at a line's start blank space up to and with one
    newline or a `//` comment (so a rule's leading newline is not said)."""
    while True:
        j = i
        while j < len(text) and text[j] == "\t":
            j += 1
        if j == 0 or text[j - 1] == "\n":
            j = _EOL_COMMENT.match(text, j).end()
        if j == i:
            return i
        i = j


class _NoParse(Exception):
    pass


def _conditional(text: str, i: int, where: str) -> tuple[tuple, int]:
    if not text.startswith("{", i):
        raise _NoParse
    i += 1
    m = _TAG.match(text, i) if text.startswith("#", i) else None
    if m:
        expr, i = ("N", m.group(1)), m.end()
    else:
        m = _STATEMENT.match(text, i)
        if not m:
            raise _NoParse
        expr, i = ("E", _expression(m.group(0), where)), m.end()
    given = None
    m = _GIVEN.match(text, i)
    if m:
        given, i = query(m.group(1), where), m.end()
    if not text.startswith("}", i):
        raise _NoParse
    return ("C", expr, given), i + 1


# --- expressions: names, attributes, +, or, and, string constants (what TextWorld's grammars use) ------------------
_ATTRS = {"name", "id", "indefinite", "definite"}


def _expression(code: str, where: str):
    try:
        tree = ast.parse(code.strip(), mode="eval").body
    except SyntaxError:
        raise GameFileError(f"{where}: {code!r} is not an expression") from None
    for node in ast.walk(tree):
        ok = isinstance(node, (ast.Name, ast.Load, ast.BinOp, ast.Add, ast.BoolOp, ast.Or, ast.And)) or (
            isinstance(node, ast.Attribute) and node.attr in _ATTRS) or (
            isinstance(node, ast.Constant) and isinstance(node.value, str))
        if not ok:
            raise GameFileError(f"{where}: {code!r}: only names, .{'/.'.join(sorted(_ATTRS))}, +, or and strings "
                                f"may stand in a grammar's {{...}}")
    return tree


def evaluate(node, variables: dict):
    if isinstance(node, ast.Name):
        if node.id not in variables:
            raise GameFileError(f"the grammar reads {node.id!r}, which nothing binds here")
        return variables[node.id]
    if isinstance(node, ast.Attribute):
        return getattr(evaluate(node.value, variables), node.attr)
    if isinstance(node, ast.Constant):
        return node.value
    if isinstance(node, ast.BinOp):
        return evaluate(node.left, variables) + evaluate(node.right, variables)
    vals = node.values
    if isinstance(node.op, ast.Or):
        v = evaluate(vals[0], variables)
        for x in vals[1:]:
            v = v or evaluate(x, variables)
        return v
    v = evaluate(vals[0], variables)
    for x in vals[1:]:
        v = v and evaluate(x, variables)
    return v


# --- queries: `pred(ph:type, ph:type) & ...` over TextWorld's fact set -----------------------------------------------
_PRED = re.compile(r"\s*([\w@-]+)\s*\(([^()]*)\)\s*")


def query(text: str, where: str) -> tuple:
    preds = []
    for part in text.split("&"):
        m = _PRED.fullmatch(part)
        if not m:
            raise GameFileError(f"{where}: {part.strip()!r} is not a predicate (name(ph:type, ...))")
        args = []
        for a in filter(None, (x.strip() for x in m.group(2).split(","))):
            name, sep, t = a.partition(":")
            if not sep:
                raise GameFileError(f"{where}: {a!r} has no type (name:type)")
            args.append((name.strip(), t.strip()))
        preds.append((m.group(1).lower(), tuple(args)))
    return tuple(preds)


def assignments(q: tuple, mapping: dict, game) -> list[dict]:
    """Every extension of `mapping` ((placeholder, type) -> (object, type)) that satisfies the query, in TextWorld's
    order: predicate by predicate, each over its facts sorted; no object bound to two placeholders."""
    out: list[dict] = []
    types, sub = game.types, game.domain.subtypes

    def rec(depth: int, m: dict, used: set):
        if depth == len(q):
            out.append(dict(m))
            return
        pred, phs = q[depth]
        subs = [sub(t) for _, t in phs]
        n = len(phs)
        # the facts with a bound argument (an index), else all of them: sorted, the order TextWorld reads them in
        bound = next(((k, m[ph][0]) for k, ph in enumerate(phs) if ph in m), None)
        facts = game.tw_facts(pred) if bound is None else game.tw_facts(pred, *bound)
        for args in sorted(facts):
            if len(args) != n:
                continue
            typed = True   # (a loop, not any() over a generator: the text's hot path)
            for x, allowed in zip(args, subs):
                if types.get(x) not in allowed:
                    typed = False
                    break
            if not typed:
                continue
            new = []
            for ph, x in zip(phs, args):
                var = (x, types.get(x))
                have = m.get(ph)
                if have is None:
                    if var in used:
                        break
                    m[ph] = var
                    used.add(var)
                    new.append(ph)
                elif have != var:
                    break
            else:
                rec(depth + 1, m, used)
            for ph in new:
                used.discard(m.pop(ph))

    rec(0, dict(mapping), set(mapping.values()))
    return out


# --- the grammar ------------------------------------------------------------------------------------------------
class Grammar:
    """A `.twl2` text: its actions (template, feedback rule) and production rules, derived against a game's state."""

    def __init__(self, text: str, source: str = "grammar"):
        self.source = source
        self.actions: dict[str, GrammarAction] = {}
        rules: dict = {}
        pos = 0
        top = re.compile(r"\s*(?:grammar\s*::\s*" + _BLOCK + r"\s*;|action\s+([\w-]+)\s*\{(.*?)\n\}\s*)", re.S)
        while pos < len(text.rstrip()):
            m = top.match(text, pos)
            if not m:
                raise GameFileError(f"{source}: grammar text not understood at {text[pos:pos + 60]!r}")
            if m.group(1) is not None:
                rules.update(self._json(m.group(1), False))
            else:
                rules.update(self._action(m.group(2).lower(), m.group(3)))
            pos = m.end()
        self.rules: dict[str, list[tuple]] = {}
        for lhs, alts in rules.items():
            where = f"{source}: rule {lhs!r}"
            if not isinstance(alts, list) or not all(isinstance(a, dict) and isinstance(a.get("rhs"), str)
                                                     for a in alts):
                raise GameFileError(f"{where}: each alternative must be an object with an 'rhs' string")
            self.rules[lhs] = [(query(a["condition"], where) if a.get("condition") else None,
                                symbols(a["rhs"].replace("\\n", "\n"), where)) for a in alts]
        self._parsed: dict[str, list] = {}
        self._static = None

    def _json(self, block: str, strip_comments: bool) -> dict:
        code = textwrap.dedent(block)
        if strip_comments:
            code = "\n".join(line for line in code.split("\n") if not line.lstrip().startswith("#"))
        try:
            data = json.loads(code)
        except json.JSONDecodeError as e:
            raise GameFileError(f"{self.source}: a grammar block is not JSON ({e})") from None
        if not isinstance(data, dict):
            raise GameFileError(f"{self.source}: a grammar block is not a JSON object")
        return data

    def _action(self, name: str, body: str) -> dict:
        fields = dict(re.findall(r"(template|feedback)\s*::\s*(" + _STRING + r")\s*;", body))
        if "template" not in fields or "feedback" not in fields:
            raise GameFileError(f"{self.source}: action {name!r} needs a template and a feedback")
        self.actions[name] = GrammarAction(name, fields["template"][1:-1], fields["feedback"][1:-1])
        block = re.search(r"grammar\s*::\s*" + _BLOCK + r"\s*;", body, re.S)
        return self._json(block.group(1), True) if block else {}

    def parsed(self, start: str) -> list:
        if start not in self._parsed:
            self._parsed[start] = symbols(start, f"{self.source}: {start!r}")
        return self._parsed[start]

    def _reached(self, start: str) -> tuple[list, list]:
        """The queries (rules' conditions and `|` clauses) and expressions the derivation of `start` may reach,
        through its rules, lists and nested rules."""
        seen, queries, exprs = set(), [], []

        def walk(syms):
            for sym in syms:
                if sym[0] == "N" and sym[1] not in seen:
                    seen.add(sym[1])
                    for cond, rhs in self.rules.get(sym[1], ()):
                        queries.append(cond or ())
                        walk(rhs)
                elif sym[0] == "E":
                    exprs.append(sym[1])
                elif sym[0] == "C":
                    queries.append(sym[2] or ())
                    walk([sym[1]])
                elif sym[0] == "L":
                    walk([sym[1]])
                    walk([("N", "list_empty"), ("N", "list_separator"), ("N", "list_last_separator")])

        walk(self.parsed(start))
        return queries, exprs

    def reads(self, start: str) -> set[str]:
        """Every predicate the derivation of `start` may query."""
        return {p for q in self._reached(start)[0] for p, _ in q}

    def variables(self, start: str) -> set[str]:
        """Every name the derivation of `start` may read of a binding: its expressions' names and its queries'
        placeholders (a text depends on the binding's values of these alone)."""
        queries, exprs = self._reached(start)
        return ({ph for q in queries for _, phs in q for ph, _ in phs}
                | {n.id for e in exprs for n in ast.walk(e) if isinstance(n, ast.Name)})

    def command(self, name: str, binding: dict, game) -> str:
        """An applicable action's command: its template derived with the action's binding (a template of text and
        `{expressions}` alone, as most are, read straight off its symbols: the same text)."""
        syms = self.parsed(self.actions[name].template)
        if all(x[0] == "T" or x[0] == "C" and x[1][0] == "E" and x[2] is None for x in syms):
            variables = {p: game.entity(x) for p, x in binding.items()}
            return "".join(x[1] if x[0] == "T" else str(evaluate(x[1][1], variables)) for x in syms)
        return self.derive(self.actions[name].template, game, binding, name)

    def derive(self, start: str, game, binding: dict, schema: str | None = None) -> str:
        """The text of `start` (`#intro#`, a feedback rule, a template) in the game's state, an action's binding."""
        params = game.domain.schemas[schema].param_types if schema else {}
        mapping = {(p, params.get(p, "object")): (x, params.get(p, "object")) for p, x in binding.items()}
        variables = {p: game.entity(x) for p, x in binding.items()}
        stack = [(s, variables, mapping) for s in reversed(self.parsed(start))]
        out: list[str] = []
        while stack:
            sym, var, m = stack.pop()
            kind = sym[0]
            if kind == "T":
                out.append(sym[1])
            elif kind == "N":
                stack += [(s, var, m) for s in reversed(self._choose(sym[1], game, m))]
            elif kind == "C":
                stack += reversed(self._conditional(sym, game, var, m))
            elif kind == "E":
                out.append(str(evaluate(sym[1], var)))
            else:   # a list: the items, then the grammar's separators between them
                items = self._conditional(sym[1], game, var, m)
                if not items:
                    seq = [(("N", "list_empty"), var, m)]
                elif len(items) == 1:
                    seq = items
                else:
                    seq = []
                    for k, it in enumerate(items[:-1]):
                        if k:
                            seq.append((("N", "list_separator"), var, m))
                        seq.append(it)
                    seq += [(("N", "list_last_separator"), var, m), items[-1]]
                stack += reversed(seq)
        return "".join(out)

    def _conditional(self, sym, game, var, m) -> list:
        _, expr, given = sym
        if given is None:
            return [(expr, var, m)]
        out = []
        for new in assignments(given, m, game):
            v = dict(var)
            v.update({ph[0]: game.entity(x[0]) for ph, x in new.items() if ph not in m})
            out.append((expr, v, new))
        return out

    def _choose(self, name: str, game, m: dict) -> list:
        alts = self.rules.get(name)
        if alts is None:
            raise GameFileError(f"{self.source}: no rule #{name}# in the grammar")
        for cond, rhs in alts:
            if cond is None or assignments(cond, m, game):
                return rhs
        raise GameFileError(f"{self.source}: no alternative of #{name}# applies")
