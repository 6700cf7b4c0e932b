"""What the `llm` planner sends per sample: the `roblm` template (a RobLM checkpoint's own input), `fewshot`
(instructions, actions, K train examples nearest in goal, the context, the goal) or a user's template file."""
from __future__ import annotations

import json
import math
import re
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from string import Template


from roblm import storage
from roblm.dataset.plan import BOS, SEP, Plan, parse_plan
from roblm.dataset.samples import context_column, prompt as sample_prompt
from roblm.planners.llm.structured import JSON_INSTRUCTIONS, plan_json

INSTRUCTIONS = ("You are the task planner of a household robot in an AI2-THOR house. Given a task, write the plan "
                "as numbered steps on one line, `0.Action(object) 1.Action(object) ...`, using only the actions "
                "below and object words of the scene (lowercase, no spaces).")
ACTIONS = """Actions:
GotoLocation(x): walk to receptacle or object x
PickupObject(x): pick up x (the hand must be empty)
PutObject(x,r): put the held object x in or on receptacle r
CoolObject(x): cool the held x in the fridge (go to the fridge first)
HeatObject(x): heat the held x in the microwave (go to the microwave first)
CleanObject(x): rinse the held x in the sink basin (go to the sink basin first)
SliceObject(x): slice x with the knife in hand
ToggleObject(x): switch x (a lamp, say) on or off"""
# A template file's placeholders ($name); a .json file holds chat messages [{"role": ..., "content": ...}]
FIELDS = ("instructions", "actions", "examples", "context", "goal", "steps", "scene_objects")


@dataclass(frozen=True)
class Prompt:
    """One request's input: a text for the completions API or messages for the chat API."""

    api: str                                  # completions | chat
    text: str | None = None
    messages: tuple[tuple[str, str], ...] | None = None

    def body(self) -> dict:
        if self.api == "chat":
            return {"messages": [{"role": r, "content": c} for r, c in self.messages]}
        return {"prompt": self.text}

    def as_text(self) -> str:
        """The prompt as one text (a local model without a chat template reads this)."""
        if self.api == "chat":
            return "\n\n".join(c for _, c in self.messages)
        return self.text


def roblm_text(row: dict, col: str | None, instructions: str, prefix: str = "") -> str:
    """`Goal [<SEP> Steps] [<SEP> Context] <BOS>` as text whose tokens are a RobLM checkpoint's own input
    (the specials are added tokens, so no space goes next to them; roblm.planners.lm.model.encode_sample)."""
    goal, context, steps = sample_prompt(row, col, instructions)
    text = " ".join(goal.split())
    if steps:
        text += SEP + steps
    if context:
        text += SEP + context
    return text + BOS + (prefix + " " if prefix else "")


def _words(text: str) -> list[str]:
    return re.findall(r"[a-z]+", text.lower())


class Examples:
    """Train samples chosen per goal by TF-IDF cosine similarity of the goals (LLM-Planner picks its in-context
    examples by goal similarity, with BERT; no sentence encoder can be downloaded here). Deterministic."""

    def __init__(self, rows: list[dict]):
        self.rows = rows
        docs = [Counter(_words(r["goal"])) for r in rows]
        df = Counter(w for d in docs for w in d)
        n = len(docs)
        self.idf = {w: math.log((1 + n) / (1 + c)) + 1 for w, c in df.items()}
        self.vecs = [self._vec(d) for d in docs]
        self.index: dict[str, list[int]] = {}
        for i, v in enumerate(self.vecs):
            for w in v:
                self.index.setdefault(w, []).append(i)

    def _vec(self, counts: Counter) -> dict[str, float]:
        v = {w: c * self.idf.get(w, 0.0) for w, c in counts.items() if w in self.idf}
        norm = math.sqrt(sum(x * x for x in v.values())) or 1.0
        return {w: x / norm for w, x in v.items()}

    def nearest(self, goal: str, k: int) -> list[dict]:
        if k == 0 or not self.rows:
            return []
        q = self._vec(Counter(_words(goal)))
        score: dict[int, float] = {}
        for w, x in q.items():
            for i in self.index.get(w, ()):
                score[i] = score.get(i, 0.0) + x * self.vecs[i][w]
        ranked = sorted(score, key=lambda i: (-score[i], i))
        ranked += [i for i in range(len(self.rows)) if i not in score][:max(0, k - len(ranked))]
        # one example per trajectory: its annotations share a plan
        out, seen = [], set()
        for i in ranked:
            t = self.rows[i]["trial_id"]
            if t not in seen:
                out.append(self.rows[i])
                seen.add(t)
            if len(out) == k:
                break
        return out


class PromptBuilder:
    """Prompts of the run's template for sample rows (the same whether sent, written by `roblm prompts`, or
    rebuilt on resume)."""

    def __init__(self, cfg, template: str, shots: int, api: str, answer_format: str = "text"):
        self.cfg, self.template, self.shots, self.answer_format = cfg, template, shots, answer_format
        self.col = context_column(cfg.context, cfg.symbols)
        self.file: Template | list | None = None
        file_api = "completions"
        if template not in ("roblm", "fewshot"):
            self.file, file_api = read_template(template)
        default = {"roblm": "completions", "fewshot": "chat"}.get(template, file_api)
        self.api = default if api == "auto" else api
        self.examples = None
        if template != "roblm" and shots:
            train = Path(storage.local(cfg.data)) / "train.parquet"
            self.examples = Examples(storage.read_parquet(train, columns=["trial_id", "goal", "plan"]).to_dict("records"))

    def build(self, row: dict, prefix: str = "", ban=None) -> Prompt:
        """The prompt for a row; with `prefix` (steps carried out) and `ban` (the step that failed), the prompt
        that asks for the rest of the plan."""
        if self.template == "roblm":
            text = roblm_text(row, self.col, self.cfg.instructions, prefix)
            return Prompt("chat", messages=(("user", text),)) if self.api == "chat" else Prompt("completions", text)
        values = self.values(row)
        if prefix:
            values["goal"] += "\n" + continuation_note(prefix, ban)
        if isinstance(self.file, list):
            msgs = tuple((m["role"], Template(m["content"]).substitute(values)) for m in self.file)
        elif self.file is not None:
            msgs = (("user", self.file.substitute(values)),)
        else:
            system = f"{values['instructions']}\n\n{values['actions']}"
            user = (f"{values['examples']}\n\n" if values["examples"] else "") + (
                f"Scene: {values['context']}\n" if values["context"] else "") + (
                f"Steps: {values['steps']}\n" if values["steps"] else "") + f"Task: {values['goal']}\nPlan:"
            msgs = (("system", system), ("user", user))
        if self.api == "chat":
            return Prompt("chat", messages=msgs)
        return Prompt("completions", "\n\n".join(c for _, c in msgs))

    def values(self, row: dict) -> dict[str, str]:
        goal, context, steps = sample_prompt(row, self.col, self.cfg.instructions)
        shots = self.examples.nearest(goal, self.shots) if self.examples is not None else []
        json_answer = self.answer_format == "json"
        show = (lambda p: plan_json(parse_plan(p).plan)) if json_answer else (lambda p: p)
        examples = "\n\n".join(f"Task: {' '.join(e['goal'].split())}\nPlan: {show(e['plan'])}" for e in shots)
        objects = row.get("context_scene_knowledge_words") or ""
        instructions = INSTRUCTIONS + (" " + JSON_INSTRUCTIONS if json_answer else "")
        return {"instructions": instructions, "actions": ACTIONS, "examples": examples, "context": context or "",
                "goal": " ".join(goal.split()), "steps": steps or "",
                "scene_objects": objects.split("=", 1)[-1].rstrip("]").strip()}


def continuation_note(prefix: str, ban) -> str:
    k = len(parse_plan(prefix).plan.steps)
    banned = f" Step {ban.index} {ban.action}({','.join(ban.args)}) failed there: write another step." if ban else ""
    return (f"Steps carried out so far: {prefix}.{banned} Write only the remaining steps, numbered from {k}.")


def read_template(path: str) -> tuple[Template | list, str]:
    """A template file: text with $placeholders (completions), or a .json list of chat messages (chat)."""
    p = Path(path)
    raw = p.read_text()
    if p.suffix == ".json":
        try:
            msgs = json.loads(raw)
            assert isinstance(msgs, list) and all({"role", "content"} <= set(m) for m in msgs)
        except (ValueError, AssertionError, TypeError) as e:
            raise ValueError(f"--prompt-template {path}: a .json template is a list of {{\"role\", \"content\"}} "
                             f"messages") from e
        texts, out = [m["content"] for m in msgs], msgs
    else:
        texts, out = [raw], Template(raw)
    for t in texts:
        ids = set(Template(t).get_identifiers())
        bad = ids - set(FIELDS)
        if bad or not Template(t).is_valid():
            raise ValueError(f"--prompt-template {path}: unknown placeholder(s) {sorted(bad)}; it may use "
                             f"{', '.join('$' + f for f in FIELDS)} ($$ for a dollar sign)")
    return out, ("chat" if p.suffix == ".json" else "completions")


def continued(prefix: str, answer_plan: Plan | None, text: str) -> str:
    """The whole plan after a continuation: the steps carried out, then the answer's steps (renumbered)."""
    done = parse_plan(prefix).plan.steps
    if answer_plan is None:
        return f"{prefix} {text}".strip()
    return Plan(tuple(done) + tuple(answer_plan.steps)).text()
