from hypothesis import given, strategies as st

from roblm.dataset.plan import BOS, EOS, SEP, Plan, PlanStep, parse_plan, prompt, sample_text

words = st.text(alphabet="abcdefghijklmnopqrstuvwxyz", min_size=1, max_size=12)
steps = st.one_of(
    st.builds(lambda a, w: PlanStep(a, (w,)), st.sampled_from(["GotoLocation", "PickupObject", "CoolObject",
              "HeatObject", "CleanObject", "SliceObject", "ToggleObject"]), words),
    st.builds(lambda a, b: PlanStep("PutObject", (a, b)), words, words),
)


def test_plan_of_trajectory(plate_traj):
    assert Plan.of(plate_traj).text() == ("0.GotoLocation(shelf) 1.PickupObject(plate) 2.GotoLocation(fridge) "
                                          "3.CoolObject(plate) 4.GotoLocation(cabinet) 5.PutObject(plate,cabinet)")


@given(st.lists(steps, min_size=1, max_size=20))
def test_round_trip(ss):
    plan = Plan(tuple(ss))
    parsed = parse_plan(sample_text("put a mug away", plan, "[Kitchen= - fnk mug]"))
    assert parsed.ok and parsed.plan == plan


@given(st.text(max_size=200))
def test_parser_never_raises(text):
    parsed = parse_plan(text)
    assert isinstance(parsed.errors, tuple)


def test_parser_reports_what_it_cannot_read():
    p = parse_plan("0.GotoLocation(sink) 1.PickupObject(soap,towel) blah 2.Fly(away) 3.PutObject(soap,sink) <EOS> junk")
    assert p.plan.steps == (PlanStep("GotoLocation", ("sink",)), PlanStep("PutObject", ("soap", "sink")))
    assert not p.ok
    assert p.errors == ("step 1: PickupObject takes 1 argument(s), got 'soap,towel'", "unreadable: 'blah'",
                        "step 2: unknown action 'Fly'")
    assert parse_plan("").errors == ("empty plan",)
    assert parse_plan(None).errors == ("not text: NoneType",)


def test_prompt_format():
    assert prompt("Put  soap\nin sink", "") == f"Put soap in sink {BOS}"
    assert prompt("g", "ctx") == f"g {SEP} ctx {BOS}"
    assert sample_text("g", Plan((PlanStep("GotoLocation", ("sink",)),))).endswith(f"0.GotoLocation(sink) {EOS}")
