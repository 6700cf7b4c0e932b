"""The llm agent: a prompted model as a chat whose history is the observations and its own answers, over the llm
planner's client, cache and retries; one action read from each answer (ReAct: `think:` lines kept apart)."""
from __future__ import annotations

import re
from pathlib import Path

from roblm.planners.agents.base import Action, Agent, History
from roblm.planners.llm.client import Answer
from roblm.planners.llm.prompts import ACTIONS, Prompt

ROBLM_RULES = ("You control a household robot in an AI2-THOR house, one action at a time. After each action you are "
               "told whether it worked and what you now see and hold. Answer each turn with exactly one action, "
               "written as in this list, with object words in lowercase and no spaces, or `done` once the task is "
               "complete.\n" + ACTIONS)
ALFWORLD_RULES = ("Interact with a household to solve a task. Each turn, answer with exactly one command: go to X, "
                  "open X, close X, take X from Y, move X to Y, heat X with Y, cool X with Y, clean X with Y, "
                  "slice X with Y, use X, look, inventory, examine X; name things as the game does (`apple 1`). "
                  "Answer `done` once the task is complete.")
REACT = ("\nYou may first think: write one line starting with `think:`, then the action on the next line. Thoughts "
         "are not carried out.")
RULES = {("roblm", "plain"): ROBLM_RULES, ("roblm", "react"): ROBLM_RULES + REACT,
         ("alfworld", "plain"): ALFWORLD_RULES, ("alfworld", "react"): ALFWORLD_RULES + REACT}
_THOUGHT = re.compile(r"^\s*(?:think|thought|reasoning)\s*:\s*(.*)$", re.IGNORECASE)
_LEAD = re.compile(r"^\s*(?:[-*>]+|\d+[.)]|action\s*:|act\s*:|command\s*:)\s*", re.IGNORECASE)


def read_turn(text: str) -> tuple[str, str]:
    """(action, thought) of one answer: the thoughts (`think: ...` lines, <think> blocks) apart, and the first other
    line with its list marks, `Action:` and quotes taken off."""
    thoughts = [m.strip() for m in re.findall(r"<think>(.*?)</think>", text, flags=re.DOTALL | re.IGNORECASE)]
    body = re.sub(r"<think>.*?</think>", "", text, flags=re.DOTALL | re.IGNORECASE)
    action = ""
    for line in body.splitlines():
        m = _THOUGHT.match(line)
        if m:
            thoughts.append(m.group(1).strip())
            continue
        line = _LEAD.sub("", line).strip().strip("`\"'").strip()
        if line and not action:
            action = line
    return action, " ".join(t for t in thoughts if t)


class LLMAgent(Agent):
    name = "llm"

    @classmethod
    def check(cls, cfg) -> None:
        if cfg.llm is None or not cfg.llm.llm_model:
            raise ValueError("--loop step --planner llm: --llm-model (and --endpoint for --llm-backend openai)")
        if cfg.decoding == "beam":
            raise ValueError("--loop step --planner llm: --decoding greedy or sample")

    def __init__(self, cfg, world=None):
        super().__init__(cfg, world)
        from roblm.dataset.samples import splits_domain
        from roblm.planners.llm.models import Models
        self.o = cfg.llm
        self.models = Models(self.o, cfg.batch_size)
        self.domain = splits_domain(cfg.data, cfg.splits) if cfg.data else frozenset()
        self.api = "completions" if self.o.llm_api == "completions" else "chat"
        t = cfg.agent_template
        if ("roblm", t) in RULES:
            self.rules = {d: RULES[d, t] for d in ("roblm", "alfworld")}
        else:   # the user's own instructions (a file), for either dialect
            text = Path(t).read_text(encoding="utf-8").strip()
            self.rules = {"roblm": text, "alfworld": text}

    def prompt(self, h: History) -> Prompt:
        """The system's rules, then the observations as the user's turns and the model's answers as its own."""
        turns = [("system", self.rules[h.dialect]), ("user", h.observations[0])]
        pairs = list(zip(h.answers or h.actions, h.observations[1:]))
        for said, obs in pairs[-self.cfg.agent_turns:] if self.cfg.agent_turns else pairs:
            turns += [("assistant", said), ("user", obs)]
        if self.api == "chat":
            return Prompt("chat", messages=tuple(turns))
        text = "\n\n".join(c if r != "assistant" else f"> {c}" for r, c in turns) + "\n\n> "
        return Prompt("completions", text=text)

    def sampling(self, k: int, h: History) -> dict:
        cfg = self.cfg
        if cfg.decoding == "greedy" and k == 0:
            return {"temperature": 0.0, "max_tokens": cfg.max_new_tokens}
        return {"temperature": self.o.temperature, "top_p": cfg.top_p, "max_tokens": cfg.max_new_tokens,
                "seed": cfg.seed + 1000 * h.step + k}

    def action(self, h: History, a: Answer) -> Action:
        line, thought = read_turn(a.text)
        text = line
        if h.dialect == "roblm" and line:
            text = self._grammar(line)
        fields = {"prompt_tokens": a.prompt_tokens, "completion_tokens": a.completion_tokens,
                  "llm_retries": a.retries, "llm_cache_hits": int(a.cached)}
        return Action(text, thought, a.text, a.seconds, fields)

    def _grammar(self, line: str) -> str:
        """A roblm-dialect answer read as one step of the plan grammar (the answer reader's forms), if it is one."""
        from roblm.env.game import said_done
        from roblm.planners.answers import Vocabulary, map_answer
        if said_done(line):
            return "done"
        m = map_answer(line, Vocabulary(self.domain, None))
        if m.form == "unmapped" or not m.text.strip():
            return line
        first = m.text.split()[0]
        return first.split(".", 1)[1] if "." in first else first

    def propose(self, histories: list[History], k: int) -> list[list[Action]]:
        items = [(self.prompt(h), self.sampling(j, h)) for h in histories for j in range(k)]
        got = self.models.fetch(items)
        out = []
        for i, h in enumerate(histories):
            acts = []
            for a in got[i * k:(i + 1) * k]:
                if not isinstance(a, Answer):   # the request failed for good: the episode is an error row
                    acts = [Action("", fields={"error": f"llm {self.o.endpoint or self.o.llm_model}: {a}",
                                               "error_kind": "LLMRequestError"})]
                    break
                acts.append(self.action(h, a))
            out.append(acts)
        return out

    def act(self, histories: list[History]) -> list[Action]:
        return [a[0] for a in self.propose(histories, 1)]
