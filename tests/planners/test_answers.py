"""Answers of any form mapped onto the plan grammar: the hand-written suite of real answer styles, each failure the
issue lists, and what cannot be read kept with the reason."""
from collections import Counter

import pandas as pd
import pytest

from roblm.dataset.plan import parse_plan
from roblm.dataset.samples import splits_domain
from roblm.planners.answers import FORMS, Vocabulary, map_answer, mapped_plans
from benchmarks.answer_suite import SUITE

SCENE = frozenset("apple countertop fridge microwave sinkbasin sink butterknife knife diningtable sidetable desklamp "
                  "keychain dresser garbagecan cabinet mug coffeemachine box sofa egg".split())
V = Vocabulary(SCENE | {"lamp", "laptop", "floorlamp"}, SCENE)
PLAN = "0.GotoLocation(countertop) 1.PickupObject(apple) 2.GotoLocation(fridge) 3.PutObject(apple,fridge)"


@pytest.fixture(scope="module")
def suite_rows(prepared_sample):
    rows = pd.concat([pd.read_parquet(prepared_sample / f"{s}.parquet") for s in ("valid_seen", "valid_unseen")])
    domain = splits_domain(str(prepared_sample), ("train", "valid_seen", "valid_unseen"))
    out = []
    for style, trial, ann, text in SUITE:
        r = rows[rows.trial_id.str.endswith(trial) & (rows.annotation == ann)]
        assert len(r) == 1, (style, trial, ann)
        r = r.iloc[0].to_dict()
        out.append((style, r, text, map_answer(text, Vocabulary.for_row(domain, r))))
    return out


def test_the_suite_covers_many_styles_and_every_task_type():
    styles = Counter(s for s, *_ in SUITE)
    assert len(styles) >= 15 and min(styles.values()) >= 5 and len(SUITE) >= 150
    assert len({t for _, t, *_ in SUITE}) == 28     # every validation trial of the sample


def test_the_suite_reads_as_the_plans_it_means(suite_rows):
    ok, n = Counter(), Counter()
    misses = []
    for style, r, text, m in suite_rows:
        n[style] += 1
        if parse_plan(m.text).plan.text() == r["plan"]:     # the plan the scorer reads
            ok[style] += 1
        else:
            misses.append((style, r["trial_id"], m.text))
    assert len({r["task_type"] for _, r, _, _ in suite_rows}) == 7
    assert sum(ok.values()) / len(suite_rows) >= 0.97, misses
    assert all(ok[s] / n[s] >= 0.9 for s in n), {s: f"{ok[s]}/{n[s]}" for s in n}
    assert all(m.form in FORMS for *_, m in suite_rows)


@pytest.mark.parametrize("part", ["TUNING", "HELD_OUT"])
def test_explanation_bullets_arrows_tables_and_remarks_read_as_the_plan(prepared_sample, part):
    """benchmarks/answer_styles.py: six more styles (issue 43), every style at least 0.9 and all at least 0.97."""
    import benchmarks.answer_styles as styles
    rows = pd.concat([pd.read_parquet(prepared_sample / f"{s}.parquet") for s in ("valid_seen", "valid_unseen")])
    domain = splits_domain(str(prepared_sample), ("train", "valid_seen", "valid_unseen"))
    ok, n, misses = Counter(), Counter(), []
    for style, trial, ann, text in getattr(styles, part):
        r = rows[rows.trial_id.str.endswith(trial) & (rows.annotation == ann)].iloc[0].to_dict()
        got = parse_plan(map_answer(text, Vocabulary.for_row(domain, r)).text).plan.text()
        n[style] += 1
        ok[style] += got == r["plan"]
        if got != r["plan"]:
            misses.append((style, trial, got))
    assert len(n) == 6 and sum(ok.values()) / sum(n.values()) >= 0.97, misses
    assert all(ok[s] / n[s] >= 0.9 for s in n), misses


def test_no_preamble_or_closing_remark_becomes_a_step(suite_rows):
    for style, r, text, m in suite_rows:
        assert parse_plan(m.text).ok, (style, text)
        assert len(parse_plan(m.text).plan.steps) <= len(parse_plan(r["plan"]).plan.steps) + 1, (style, text)


@pytest.mark.parametrize("answer, plan", [
    # sentences with verbs roblm did not list, phrasal verbs with the particle after the object, ALFWorld's use
    ("1. Proceed to the dresser.\n2. Pick the box up.\n3. Make your way to the sofa.\n4. Set it down.",
     "0.GotoLocation(dresser) 1.PickupObject(box) 2.GotoLocation(sofa) 3.PutObject(box,sofa)"),
    ("1. Go to the dresser.\n2. Grab the keys.\n3. Bring it over to the desk lamp.\n4. Turn the lamp on.",
     "0.GotoLocation(dresser) 1.PickupObject(keychain) 2.GotoLocation(desklamp) 3.ToggleObject(desklamp)"),
    ("go to dresser 1\ntake keychain 1 from dresser 1\ngo to desklamp 1\nuse desklamp 1",
     "0.GotoLocation(dresser) 1.PickupObject(keychain) 2.GotoLocation(desklamp) 3.ToggleObject(desklamp)"),
    # an explanation under a step, a heading, a preamble and a closing remark are no steps
    ("Sure! Here's a plan to put a clean egg in the microwave:\n\n**Plan:**\n1. Go to the counter.\n"
     "   - You'll find the egg there.\n2. Pick up the egg.\n3. Go to the sink.\n4. Rinse the egg.\n"
     "5. Go to the microwave.\n6. Put the egg in the microwave.\n\nLet me know if you need anything else! "
     "I hope this helps.",
     "0.GotoLocation(countertop) 1.PickupObject(egg) 2.GotoLocation(sinkbasin) 3.CleanObject(egg) "
     "4.GotoLocation(microwave) 5.PutObject(egg,microwave)"),
    # JSON and Python lists
    ('[{"action": "GotoLocation", "object": "countertop"}, {"action": "PickupObject", "object": "apple"}, '
     '{"action": "GotoLocation", "object": "fridge"}, {"action": "PutObject", "object": "apple", '
     '"receptacle": "fridge"}]', PLAN),
    ("[('GotoLocation', 'countertop'), ('PickupObject', 'apple'), ('GotoLocation', 'fridge'), "
     "('PutObject', 'apple', 'fridge')]", PLAN),
    ("1. **Go to** the counter.\n2. **Pick up** the apple.\n3. **Go to** the fridge.\n4. **Put** the apple in it.",
     PLAN),
    # an appliance noun is no verb; "a set of keys" is no Put
    ("1. Go to the microwave.\n2. Open the microwave.\n3. Pick up a set of keys.",
     "0.GotoLocation(microwave) 1.PickupObject(keychain)"),
    # the scene's names: the sink is its sinkbasin, the lamp its desk lamp, a coffee mug a mug
    ("1. Go to the sink.\n2. Pick up the coffee mug.\n3. Go to the lamp.\n4. Turn on the lamp.",
     "0.GotoLocation(sinkbasin) 1.PickupObject(mug) 2.GotoLocation(desklamp) 3.ToggleObject(desklamp)"),
    # the object held fills in for heat and cool, not only for put
    ("1. Go to the counter.\n2. Pick up the egg.\n3. Go to the microwave.\n4. Heat it in the microwave.\n"
     "5. Go to the fridge.\n6. Cool it in the fridge.",
     "0.GotoLocation(countertop) 1.PickupObject(egg) 2.GotoLocation(microwave) 3.HeatObject(egg) "
     "4.GotoLocation(fridge) 5.CoolObject(egg)"),
    # an argument more than the grammar has, ToggleObjectOn, the grammar's own form with spaced names
    ("GotoLocation(CounterTop)\nPickupObject(Apple)\nGotoLocation(Microwave)\nHeatObject(Apple, Microwave)",
     "0.GotoLocation(countertop) 1.PickupObject(apple) 2.GotoLocation(microwave) 3.HeatObject(apple)"),
    ("PickupObject(Knife)\nSliceObject(Apple, Knife)", "0.PickupObject(knife) 1.SliceObject(apple)"),
    ("GotoLocation(DeskLamp)\nToggleObjectOn(DeskLamp)", "0.GotoLocation(desklamp) 1.ToggleObject(desklamp)"),
    ("0.GotoLocation(Counter Top) 1.PickupObject(Apple)", "0.GotoLocation(countertop) 1.PickupObject(apple)"),
])
def test_each_listed_failure_now_reads_as_meant(answer, plan):
    m = map_answer(answer, V)
    assert m.text == plan, m


def test_the_lamp_is_the_scenes_lamp():
    scene = frozenset({"floorlamp", "lamp", "sofa", "creditcard"})
    m = map_answer("1. Go to the lamp.\n2. Turn on the lamp.", Vocabulary(scene | {"desklamp"}, scene))
    assert m.text == "0.GotoLocation(floorlamp) 1.ToggleObject(floorlamp)"


def test_a_bad_sentence_costs_its_step_and_says_so():
    m = map_answer("1. Go to the counter.\n2. Dance wildly.\n3. Pick up the apple.\n4. Open the fridge.", V)
    assert m.text == "0.GotoLocation(countertop) 1.PickupObject(apple)" and m.form == "list"
    assert any("Dance wildly" in e for e in m.errors) and any("Open the fridge" in e for e in m.errors)


def test_a_name_that_fits_no_type_stays_as_written():
    """The simulator then calls it what it is: a hallucinated object."""
    assert map_answer("PickupObject(unicorn)", V).text == "0.PickupObject(unicorn)"
    assert map_answer("1. Go to the garage.", V).text == "0.GotoLocation(garage)"


@pytest.mark.parametrize("answer, why", [
    ("I cannot help with that.", "no step in the answer"),
    ("", "no step in the answer"),
    (None, "not text: NoneType"),
    ("PutObject()", "PutObject takes 2 argument(s)"),
])
def test_what_cannot_be_mapped_keeps_its_text_and_says_why(answer, why):
    m = map_answer(answer, V)
    assert m.form == "unmapped" and any(why in e for e in m.errors), m.errors
    assert m.text == (str(answer).strip() if answer is not None else "None")


def test_a_shuffle_of_a_plans_characters_is_no_plan():
    """check-simulator's `garbage` (a plan's characters shuffled) holds scraps like `gO ,rapb` or `go(u)`: never
    read as steps."""
    import random
    from roblm.sim.check_simulator import garbage
    rng, plan = random.Random(0), parse_plan(PLAN + " 4.PickupObject(apple) 5.GotoLocation(sinkbasin)").plan
    for _ in range(2000):
        m = map_answer(garbage(plan, None, rng), V)
        assert m.form == "unmapped" or (m.form == "plan" and not parse_plan(m.text).ok), m


def test_the_grammars_own_form_is_left_to_the_parser():
    """`0.Action(` text that does not parse stays a parse failure, as it is for roblm's own planner; a plan in the
    grammar with the scene's words is kept as written."""
    garbage = "0.GotoLocation(diningtable) 1.GotoLocation(((diningtable) 1.GotoLocation("
    m = map_answer(garbage, V)
    assert m.form == "plan" and m.text == garbage and not parse_plan(m.text).ok
    # a step with an argument short or over is the parser's to judge, not the reader's to mend
    wrong = "0.GotoLocation(bed) 1.PickupObject(cellphone) 2.PutObject(cellphone)"
    assert map_answer(wrong, V) == map_answer(wrong, V) and map_answer(wrong, V).text == wrong
    assert map_answer(PLAN, V) == map_answer(PLAN + " <EOS> trailing", V) and map_answer(PLAN, V).text == PLAN


def test_mapped_plans_gives_the_row_columns():
    texts, cols = mapped_plans([PLAN, "1. go to the fridge\n2. jump", None], V)
    assert texts[0] == PLAN and cols["answer_form"] == ["plan", "list", "unmapped"]
    assert cols["completion"][1].startswith("1. go") and any("jump" in e for e in cols["answer_errors"][1])
