"""The plan as a structure a decoder can be held to: a JSON schema (`--answer-format json`, sent as the OpenAI and
vLLM `response_format`) and an EBNF grammar of the plan text (`--llm-backend hf --constrained`, through xgrammar),
both with the domain's actions and the sample's scene words as their only names."""
from __future__ import annotations

import json

from roblm.alfred.trajectories import HIGH_ACTIONS
from roblm.dataset.plan import ARITY, Plan

MAX_STEPS = 20            # ALFRED's plans have at most 17 high-level steps
JSON_INSTRUCTIONS = ('Answer with JSON only, in this form: {"plan": [{"action": "GotoLocation", "arguments": '
                     '["countertop"]}, {"action": "PutObject", "arguments": ["apple", "fridge"]}, ...]}.')


def plan_json(plan: Plan) -> str:
    """A plan as the JSON answer the schema describes (the few-shot examples of a JSON prompt)."""
    return json.dumps({"plan": [{"action": s.action, "arguments": list(s.args)} for s in plan.steps]})


def plan_schema(words) -> dict:
    """A JSON schema of a plan: steps of one of ALFRED's actions and one or two of `words` (PutObject's two)."""
    names = sorted(words)
    step = lambda action: {   # noqa: E731
        "type": "object", "additionalProperties": False, "required": ["action", "arguments"],
        "properties": {"action": {"const": action},
                       "arguments": {"type": "array", "items": {"enum": names}, "minItems": ARITY[action],
                                     "maxItems": ARITY[action]}}}
    return {"type": "object", "additionalProperties": False, "required": ["plan"],
            "properties": {"plan": {"type": "array", "minItems": 1, "maxItems": MAX_STEPS,
                                    "items": {"anyOf": [step(a) for a in HIGH_ACTIONS]}}}}


def response_format(words, field: str = "json_schema") -> dict:
    """The request field that asks a server for JSON of `plan_schema`: OpenAI's and vLLM's form (`json_schema`), or
    the one llama-cpp-python's server and Together take (`json_object` with a `schema`)."""
    if field == "json_object":
        return {"type": "json_object", "schema": plan_schema(words)}
    return {"type": "json_schema", "json_schema": {"name": "plan", "strict": True, "schema": plan_schema(words)}}


def plan_ebnf(words) -> str:
    """The plan grammar (`0.GotoLocation(countertop) 1.PutObject(apple,fridge)`, numbered from 0, at most
    MAX_STEPS steps) in xgrammar's EBNF, arguments only `words`."""
    word = " | ".join(json.dumps(w) for w in sorted(words))
    one = " | ".join(f'"{a}(" word ")"' if ARITY[a] == 1 else f'"{a}(" word "," word ")"' for a in HIGH_ACTIONS)
    rules = ['root ::= s0', f'step ::= {one}', f'word ::= {word}']
    for k in range(MAX_STEPS):
        rest = f' (" " s{k + 1})?' if k + 1 < MAX_STEPS else ""
        rules.append(f's{k} ::= "{k}." step{rest}')
    return "\n".join(rules)


def complete_steps(text: str) -> str:
    """A constrained answer cut off by the token limit, back to its last whole step (the grammar guarantees the
    rest)."""
    cut = text.rfind(")")
    return text[:cut + 1] if cut >= 0 else text


