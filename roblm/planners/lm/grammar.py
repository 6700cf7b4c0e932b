"""The plan grammar over token ids (`N.Action(arg[,arg])` steps, then <EOS>) and what each sample may name."""
from __future__ import annotations

from typing import Sequence

from roblm.alfred.trajectories import HIGH_ACTIONS
from roblm.dataset.plan import ARITY
from roblm.errors import UserError
from roblm.planners.base import Ban

MAX_STEPS = 20             # ALFRED plans have at most 17 steps (NoOp dropped)


def _trie(seqs: dict[str, list[int]]) -> dict:
    root: dict = {}
    for value, ids in seqs.items():
        node = root
        for t in ids:
            node = node.setdefault(t, {})
        node[None] = value
    return root


class PlanGrammar:
    """The plan grammar over token ids: `N.Action(arg[,arg])` steps separated by spaces, then <EOS>.

    Relies on the tokenizer isolating punctuation and digits (roblm.planners.lm.model.train_tokenizer does; for other
    tokenizers `check` says whether the pieces tokenize the same in context)."""

    def __init__(self, tok, actions: Sequence[str] = HIGH_ACTIONS):
        self.tok = tok
        one = lambda s: self._single(s)
        self.dot, self.lp, self.rp, self.comma, self.space = one("."), one("("), one(")"), one(","), one(" ")
        self.digits = [one(str(d)) for d in range(10)]
        self.eos = tok.eos_token_id
        self.action_names = tuple(actions)
        self.actions = _trie({a: self._ids(a) for a in actions})
        self._arg_tries: dict[frozenset[str], dict] = {}

    def _ids(self, s: str) -> list[int]:
        return self.tok.encode(s, add_special_tokens=False)

    def _single(self, s: str) -> int:
        ids = self._ids(s)
        if len(ids) != 1:
            raise UserError(f"tokenizer splits {s!r} into {len(ids)} tokens: constrained decoding needs roblm's tokenizer")
        return ids[0]

    def args(self, words: frozenset[str]) -> dict:
        t = self._arg_tries.get(words)
        if t is None:
            t = self._arg_tries[words] = _trie({w: self._ids(w) for w in sorted(words)})
        return t

    # State: (phase, step, node, action, n_args, args_done). Phases: num, act, lp, arg, after_rp, end.
    def start(self, step: int = 0) -> tuple:
        """Before step `step`'s number: 0 for a whole plan, k to continue a plan whose steps 0..k-1 are given."""
        return ("num", step, str(step), None, 0, ())

    def allowed(self, state: tuple, args: "ArgWords | dict") -> list[int]:
        phase, k, node, action, n, done = state
        if phase == "num":
            return [self.digits[int(node[0])]] if node else [self.dot]
        if phase == "act":
            return [t for t in node if t is not None]
        if phase == "lp":
            return [self.lp]
        if phase == "arg":
            out = [t for t in node if t is not None]
            if None in node:
                out.append(self.comma if n + 1 < ARITY[action] else self.rp)
            return out
        if phase == "after_rp":
            return [self.eos] if k + 1 >= MAX_STEPS else [self.space, self.eos]
        return [self.eos]

    def advance(self, state: tuple, t: int, args: "ArgWords | dict") -> tuple:
        phase, k, node, action, n, done = state
        words = args if isinstance(args, ArgWords) else ArgWords(self, args)
        if phase == "num":
            if node:
                return ("num", k, node[1:], None, 0, ())
            return ("act", k, words.actions(k), None, 0, ())
        if phase == "act":
            child = node[t]
            if None in child and len(child) == 1:
                return ("lp", k, None, child[None], 0, ())
            return ("act", k, child, None, 0, ())
        if phase == "lp":
            return ("arg", k, words.trie(k, action, ()), action, 0, ())
        if phase == "arg":
            if t in node:
                return ("arg", k, node[t], action, n, done)
            done = done + (node[None],)
            if t == self.comma:
                return ("arg", k, words.trie(k, action, done), action, n + 1, done)
            return ("after_rp", k, None, action, n, done)
        if phase == "after_rp":
            return ("num", k + 1, str(k + 1), None, 0, ()) if t == self.space else ("end", k, None, None, 0, ())
        return state


class ArgWords:
    """What one sample's steps may name (its words' trie), with an optional banned step: at the banned position the
    ban's last argument is left out once the others match (a ban with fewer arguments than the action takes bans
    every step that starts with them); when that leaves no word, the action itself."""

    def __init__(self, grammar: PlanGrammar, words: "frozenset[str] | dict", ban: Ban | None = None):
        self.g, self.ban = grammar, ban
        self.words = words if isinstance(words, frozenset) else None
        self._trie = grammar.args(words) if isinstance(words, frozenset) else words
        self._actions = grammar.actions
        if ban is not None:
            rest = self.words - {ban.args[-1]}
            self._banned_trie = grammar.args(rest)
            if not rest:
                self._actions = _trie({a: grammar._ids(a) for a in grammar.action_names if a != ban.action})

    def actions(self, k: int) -> dict:
        return self._actions if self.ban is not None and k == self.ban.index else self.g.actions

    def trie(self, k: int, action: str, done: tuple[str, ...]) -> dict:
        b = self.ban
        if b is not None and k == b.index and action == b.action and done == b.args[:-1]:
            return self._banned_trie
        return self._trie
