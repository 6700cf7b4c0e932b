"""McNemar's exact p as compare.json and compare.md give it."""
import math

from roblm.eval.compare import _p, mcnemar, mcnemar_exact


def test_mcnemar_p_is_never_rounded_to_zero():
    mc = mcnemar(69, 0)
    assert math.isclose(mc["p"], 2 / 2 ** 69, rel_tol=1e-3) and mc["p"] > 0   # 3.4e-21, not 0.0
    assert _p(mc) == "3.39e-21"
    assert math.isclose(mc["log10_p"], math.log10(2) - 69 * math.log10(2), abs_tol=1e-4)


def test_mcnemar_past_the_floats_range_keeps_its_exponent():
    mc = mcnemar(1424, 0)
    assert mc["p"] == 0.0 and mcnemar_exact(1424, 0) == 0.0      # 2^-1423 underflows
    assert _p(mc) == "4.3e-429" and math.isclose(mc["log10_p"], -1423 * math.log10(2), abs_tol=1e-3)


def test_mcnemar_of_balanced_or_no_discordant_pairs():
    assert mcnemar(0, 0)["p"] == 1.0 and mcnemar(0, 0)["log10_p"] == 0.0
    assert mcnemar(5, 5)["p"] == 1.0 and _p(mcnemar(5, 5)) == "1"
    assert math.isclose(mcnemar(10, 2)["p"], 2 * sum(math.comb(12, k) for k in range(3)) / 2 ** 12, rel_tol=1e-3)
