"""Answers of any form mapped onto the plan grammar, or kept with the reason they cannot be."""
import pytest

from roblm.dataset.plan import parse_plan
from roblm.planners.llm.answers import Vocabulary, map_answer

SCENE = frozenset("apple countertop fridge microwave sinkbasin butterknife diningtable sidetable desklamp keychain "
                  "dresser garbagecan cabinet".split())
V = Vocabulary(SCENE | {"sofa", "floorlamp"}, SCENE)
PLAN = "0.GotoLocation(countertop) 1.PickupObject(apple) 2.GotoLocation(fridge) 3.PutObject(apple,fridge)"


@pytest.mark.parametrize("answer", [
    PLAN,
    PLAN + " <EOS> trailing text",
    "1. GotoLocation(CounterTop)\n2. PickupObject(Apple)\n3. GotoLocation(Fridge)\n4. PutObject(Apple, Fridge)",
    "Sure! Here is the plan:\n1. Go to the counter.\n2. Pick up the apple.\n3. Walk to the refrigerator.\n"
    "4. Open the fridge.\n5. Put the apple in the fridge.",
    "- navigate_to(counter top)\n- pick_up(apple)\n- goto(fridge)\n- put(apple, fridge)",
    "Go to the countertop, pick up the apple, then go to the fridge and put it in the fridge.",
    "Step 1: go to the countertop\nStep 2: grab the apples\nStep 3: head to the fridge\nStep 4: place the apple "
    "inside the fridge",
])
def test_every_form_of_the_same_plan_maps_to_it(answer):
    m = map_answer(answer, V)
    assert m.text == PLAN and not m.errors and parse_plan(m.text).ok
    assert m.form == ("plan" if answer.startswith("0.") else "mapped")


def test_a_part_of_a_word_names_a_type_only_where_the_scene_has_one():
    assert map_answer("1. go to the lamp\n2. turn on the lamp", V).text == \
        "0.GotoLocation(desklamp) 1.ToggleObject(desklamp)"
    amb = map_answer("1. go to the table", V)   # diningtable and sidetable: no guess
    assert amb.form == "unmapped" and "without its object" in amb.errors[0]


@pytest.mark.parametrize("answer, why", [
    ("I cannot help with that.", "no step in the answer"),
    ("1. Dance wildly\n2. Pick up the apple", "no ALFRED action in 'Dance wildly'"),
    ("PutObject(apple)", "PutObject takes 2 argument(s)"),
    ("PickupObject(unicorn)", "no object word in 'unicorn'"),
    ("", "no step in the answer"),
    (None, "not text: NoneType"),
])
def test_what_cannot_be_mapped_keeps_its_text_and_says_why(answer, why):
    m = map_answer(answer, V)
    assert m.form == "unmapped" and any(why in e for e in m.errors), m.errors
    assert m.text == (str(answer).strip() if answer is not None else "None")


def test_the_grammars_own_form_is_left_to_the_parser():
    """`0.Action(` text that does not parse stays a parse failure, as it is for roblm's own planner."""
    garbage = "0.GotoLocation(diningtable) 1.GotoLocation(((diningtable) 1.GotoLocation("
    m = map_answer(garbage, V)
    assert m.form == "plan" and m.text == garbage and not parse_plan(m.text).ok
