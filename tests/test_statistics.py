"""Tests of gac_cli.analysis.statistics: the paper's paired t-test (Tables II and III)."""

from __future__ import annotations

import math
import zlib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from gac_cli.analysis.statistics import PairedTest, StatisticsInputError, paired_test

N_SUBJECTS = 17

# (table, metric, result, printed t, d.f., printed p, printed effect size)
PAPER_ROWS = [
    ("II", "mean ||ep||", "GAC<DC", -10.63, 16, "1.15e-8", "-2.5802"),
    ("II", "mean theta_e", "GAC<DC", -13.08, 16, "5.8e-10", "-3.1739"),
    ("II", "E", "GAC<DC", -4.49, 16, "3.69e-4", "-1.0896"),
    ("II", "Tf", "-", -1.82, 16, "0.086", "-0.44318"),
    ("III", "dp", "GAC<GC", -6.81, 16, "4.13e-6", "-1.6534"),
    ("III", "do", "GAC<GC", -5.62, 16, "3.83e-5", "-1.3631"),
    ("III", "E", "GAC<GC", -3.67, 16, "0.002", "-0.891981"),
    ("III", "Tf", "GAC<GC", -8.51, 16, "2.44e-7", "-2.0655"),
]


def _last_digit(printed: str) -> float:
    """Value of one unit in the last printed digit of a number like '3.69e-4' or '0.086'."""
    mant, _, exp = printed.lower().partition("e")
    mant = mant.lstrip("-")
    decimals = len(mant.partition(".")[2])
    return 10.0 ** (-decimals + (int(exp) if exp else 0))


def _two_sided_p(t: float, dof: int) -> float:
    return float(2.0 * stats.t.sf(abs(t), dof))


# ------------------------------------------------------------ hand computation


def test_hand_computation_small_data() -> None:
    a = [1.0, 2.0, 4.0, 3.0, 6.0]
    b = [2.0, 2.5, 5.5, 3.0, 8.0]
    # differences a-b: -1, -0.5, -1.5, 0, -2 -> mean -1, sum of squares about
    # the mean 0 + 0.25 + 0.25 + 1 + 1 = 2.5, var 2.5/4 = 0.625
    mean_d = -1.0
    sd_d = math.sqrt(0.625)
    t = mean_d / (sd_d / math.sqrt(5))
    p = 2.0 * stats.t.sf(abs(t), 4)
    res = paired_test("err", "m", "gac", a, "dc", b)
    assert isinstance(res, PairedTest)
    assert res.n == 5 and res.dof == 4
    assert res.t_stat == pytest.approx(t, rel=1e-12)
    assert res.t_stat == pytest.approx(-2.8284271247461903, rel=1e-12)  # -sqrt(8)
    assert res.p_value == pytest.approx(p, rel=1e-10)
    assert res.effect_size == pytest.approx(mean_d / sd_d, rel=1e-12)
    assert res.effect_size == pytest.approx(res.t_stat / math.sqrt(5), rel=1e-12)
    assert res.means == {"gac": pytest.approx(3.2), "dc": pytest.approx(4.2)}
    assert res.metric == "err" and res.unit == "m"
    # p ~ 0.047 < 0.05: significant, GAC smaller
    assert 0.04 < res.p_value < 0.05
    assert res.result == "GAC<DC"
    # at alpha = 0.01 the same data are not significant
    assert paired_test("err", "m", "gac", a, "dc", b, alpha=0.01).result == "-"


def test_result_direction_uses_names() -> None:
    a = np.array([5.0, 6.0, 7.0, 8.0, 9.5])
    b = a - np.array([1.0, 1.2, 0.9, 1.1, 1.0])
    res = paired_test("E", "J", "gac", a, "gc", b)
    assert res.t_stat > 0
    assert res.result == "GAC>GC"
    swapped = paired_test("E", "J", "gc", b, "gac", a)
    assert swapped.result == "GC<GAC"
    assert swapped.t_stat == pytest.approx(-res.t_stat)
    assert swapped.p_value == pytest.approx(res.p_value)


U = np.finfo(float).eps / 2  # unit round-off of a float64


def _agreement_tol(d: np.ndarray) -> float:
    """Relative tolerance for ``effect == t / sqrt(N)`` on differences ``d``, from their conditioning.

    ``effect`` and ``t`` are two floating-point computations (numpy's and scipy's)
    of ``mean(d)`` and ``std(d, ddof=1)`` from the same ``d``; mathematically
    ``effect = t / sqrt(N)``. Standard forward error bounds (Higham, *Accuracy and
    Stability of Numerical Algorithms*, 4.2 and 1.9) bound how far they can differ:

    * a sum of N terms is off by at most (N-1) u sum|d_i|: the two means agree to
      2 (N-1) u k with k = sum|d_i| / |sum d_i|, the condition number of the sum
      (large when the mean is nearly zero compared to the differences);
    * the two-pass sum of squares about a mean computed with error delta is
      S + N delta^2 (the linear term vanishes) plus (N+2) u S of round-off: the two
      agree to 2 ((N+2) u + N delta^2 / S) with delta <= (N-1) u sum|d_i| / N, the
      standard deviations to half that (large when the differences are nearly
      constant, S << N max|d|^2);
    * the last dozen operations (divisions by N, N-1, sqrt(N), square roots) add 12 u.

    The bound is a function of ratios only, so it is computed on ``d`` scaled by
    a power of two (exact) to ``max|d|`` in [0.5, 1): neither that nor its squares
    underflow, whatever the scale of ``d``. (The library scales tiny differences
    the same way before computing; without that, differences below ~1e-154 have
    subnormal squares, and t and the effect size disagreed in the fifth digit,
    or t came out infinite.)
    """
    r = np.ldexp(d, -np.frexp(np.max(np.abs(d)))[1])
    n = r.size
    abs_sum = float(np.sum(np.abs(r)))
    total = abs(math.fsum(r))  # exactly rounded: the sum's true value up to u
    if total == 0.0:
        return math.inf
    s = math.fsum((r - math.fsum(r) / n) ** 2)
    delta = (n - 1) * U * abs_sum / n
    return 2 * (n - 1) * U * abs_sum / total + (n + 2) * U + n * delta**2 / s + 12 * U


# ill-conditioned above this: effect = t / sqrt(N) is then not checked to a
# tolerance (it would not detect effect = t / N, which is off by sqrt(N) >= 1.41)
WELL_CONDITIONED = 1e-6


@settings(max_examples=60, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.floats(-1e3, 1e3, allow_nan=False),
            st.floats(-1e3, 1e3, allow_nan=False),
        ),
        min_size=2,
        max_size=30,
    )
)
def test_effect_equals_t_over_sqrt_n(pairs: list[tuple[float, float]]) -> None:
    a = np.array([x for x, _ in pairs])
    b = np.array([y for _, y in pairs])
    d = a - b
    n = len(d)
    res = paired_test("m", "u", "a", a, "b", b)
    if np.all(d == 0):
        assert (res.t_stat, res.p_value, res.effect_size) == (0.0, 1.0, 0.0)
    elif np.all(d == d[0]):  # zero variance
        assert res.t_stat == res.effect_size == math.copysign(math.inf, d[0])
        assert res.p_value == 0.0
    else:
        # a non-zero variance, however small the differences (4e-160, 1e-320...)
        assert math.isfinite(res.t_stat) and math.isfinite(res.effect_size)
        # p is a function of the reported t alone: no conditioning involved
        assert res.p_value == pytest.approx(_two_sided_p(res.t_stat, n - 1), rel=1e-9, abs=1e-300)
        tol = _agreement_tol(d)
        if tol < WELL_CONDITIONED:
            assert res.effect_size == pytest.approx(res.t_stat / math.sqrt(n), rel=tol, abs=0.0)
    assert 0.0 <= res.p_value <= 1.0
    assert res.result in ("-", "A<B", "A>B")


@pytest.mark.parametrize("x", [[1.0, 3.0, 2.0, 5.0], [1.0, -1.0], [2.0, 3.0, 5.0, 7.0, 11.0, -4.0], [1.0, 1.0, 2.0]])
@pytest.mark.parametrize("k", [10, 500, 530, 600, 1000, 1070])
def test_tiny_differences_give_the_same_test(x: list[float], k: int) -> None:
    """t and the effect size are scale-invariant, down to differences that are subnormal.

    Scaling by 2^-k is exact (small integers times 2^-k are floats down to
    2^-1074), so the tiny data are exactly the unit data, scaled. Before the
    library rescaled the differences, k = 530 (|d| ~ 1e-159, squares ~ 1e-318)
    gave t and effect * sqrt(N) differing in the 5th digit, and k >= 540 an
    infinite t and p = 0, even for (1, -1) whose mean is 0 (t = 0, p = 1).
    """
    unit = paired_test("m", "u", "a", x, "b", [0.0] * len(x))
    tiny = paired_test("m", "u", "a", [math.ldexp(v, -k) for v in x], "b", [0.0] * len(x))
    assert (tiny.t_stat, tiny.p_value, tiny.effect_size, tiny.result) == (
        unit.t_stat,
        unit.p_value,
        unit.effect_size,
        unit.result,
    )
    assert math.isfinite(tiny.t_stat)
    assert tiny.effect_size == pytest.approx(tiny.t_stat / math.sqrt(len(x)), rel=1e-14)


def test_equal_differences_are_zero_variance_even_when_their_mean_rounds() -> None:
    """0.1 + 0.1 + 0.1 != 0.3: the computed std of (0.1, 0.1, 0.1) is ~1e-17, not 0; still t = inf."""
    assert float(np.std([0.1, 0.1, 0.1], ddof=1)) > 0.0
    res = paired_test("m", "u", "gac", [0.1, 0.1, 0.1], "dc", [0.0, 0.0, 0.0])
    assert res.t_stat == res.effect_size == math.inf and res.p_value == 0.0
    assert res.result == "GAC>DC"


# ---------------------------------------------------------------- degenerate


def test_identical_samples_give_no_difference() -> None:
    x = [0.1, 0.2, 0.3, 0.4]
    res = paired_test("Tf", "s", "gac", x, "dc", list(x))
    assert res.t_stat == 0.0 and res.p_value == 1.0 and res.effect_size == 0.0
    assert res.result == "-"
    assert not any(math.isnan(v) for v in (res.t_stat, res.p_value, res.effect_size))


def test_constant_nonzero_difference_is_infinite_t() -> None:
    res = paired_test("Tf", "s", "gac", [1.0, 2.0, 3.0], "dc", [2.0, 3.0, 4.0])
    assert res.t_stat == -math.inf and res.effect_size == -math.inf
    assert res.p_value == 0.0
    assert res.result == "GAC<DC"


@pytest.mark.parametrize(
    ("a", "b", "match"),
    [
        ([1.0, 2.0, 3.0], [1.0, 2.0], "equal lengths"),
        ([1.0], [2.0], "at least 2"),
        ([], [], "at least 2"),
        ([1.0, float("nan"), 3.0], [1.0, 2.0, 3.0], "non-finite"),
        ([1.0, 2.0, 3.0], [1.0, float("inf"), 3.0], "non-finite"),
        ([[1.0, 2.0]], [[1.0, 2.0]], "1-D"),
    ],
)
def test_bad_input_raises(a: list, b: list, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        paired_test("m", "u", "gac", a, "dc", b)


def test_bad_alpha_and_names() -> None:
    with pytest.raises(StatisticsInputError, match="alpha"):
        paired_test("m", "u", "gac", [1, 2], "dc", [2, 3], alpha=0.0)
    with pytest.raises(StatisticsInputError, match="different names"):
        paired_test("m", "u", "gac", [1, 2], "GAC", [2, 3])


# ------------------------------------------------- the paper's Tables II / III


@pytest.mark.parametrize("row", PAPER_ROWS, ids=[f"{r[0]}-{r[1]}" for r in PAPER_ROWS])
def test_paper_rows_effect_is_t_over_sqrt_n(row: tuple) -> None:
    """effect = t / sqrt(17), up to the precision of the *printed* t.

    The printed t has two decimals, so t/sqrt(17) is known to +-0.01/sqrt(17)
    (~0.0024): the printed effect sizes agree within that, but NOT to their own
    4-6 printed digits (e.g. Table II Tf: -1.82/sqrt(17) = -0.4414 vs -0.44318).
    """
    _, _, _, t, dof, _, effect = row
    assert dof == N_SUBJECTS - 1
    assert abs(t / math.sqrt(N_SUBJECTS) - float(effect)) <= 0.01 / math.sqrt(N_SUBJECTS)


@pytest.mark.parametrize("row", PAPER_ROWS, ids=[f"{r[0]}-{r[1]}" for r in PAPER_ROWS])
def test_paper_rows_consistent_to_printed_precision(row: tuple) -> None:
    """The printed effect size fixes t = effect*sqrt(17); that t reproduces the table.

    * truncating it to 2 decimals gives the printed t (the table truncates t);
    * its two-sided p with 16 d.f. lies in [printed p, printed p + 1 unit of the
      last printed digit), i.e. the printed p is that p truncated to its digits;
    * the significance verdict at alpha = 0.05 matches the result column.
    """
    _, _, result, t_printed, dof, p_printed, effect = row
    t_full = float(effect) * math.sqrt(N_SUBJECTS)
    # the effect is printed to +-half a unit of its last digit: t is known to
    # +-0.5*unit*sqrt(17), far below the 0.01 step of the printed t
    assert math.trunc(t_full * 100) / 100 == pytest.approx(t_printed, abs=1e-12)
    p_full = _two_sided_p(t_full, dof)
    unit = _last_digit(p_printed)
    assert float(p_printed) <= p_full * (1 + 1e-9) and p_full < float(p_printed) + unit
    assert (result != "-") == (p_full < 0.05)


@pytest.mark.parametrize("row", PAPER_ROWS, ids=[f"{r[0]}-{r[1]}" for r in PAPER_ROWS])
def test_paper_p_from_printed_t_agrees_to_two_digits(row: tuple) -> None:
    """The printed t gives p within 2 % (or one printed digit) of the printed p.

    Not to all printed digits: Table II row 1 gives 1.166e-8 for t = -10.63,
    printed 1.15e-8 (the p was computed from the untruncated t).
    """
    _, _, _, t_printed, dof, p_printed, _ = row
    p = _two_sided_p(t_printed, dof)
    assert abs(p - float(p_printed)) <= max(0.02 * float(p_printed), _last_digit(p_printed))


@pytest.mark.parametrize("row", PAPER_ROWS, ids=[f"{r[0]}-{r[1]}" for r in PAPER_ROWS])
def test_paired_test_reproduces_a_paper_row(row: tuple) -> None:
    """Synthetic 17-subject data built to have the row's effect size give the row back."""
    _, metric, result, t_printed, dof, p_printed, effect = row
    # zlib.crc32, not hash(): str hashes change with PYTHONHASHSEED, i.e. from run to run
    rng = np.random.default_rng(zlib.crc32(metric.encode()))
    noise = rng.standard_normal(N_SUBJECTS)
    noise = (noise - noise.mean()) / noise.std(ddof=1)  # mean 0, sd 1 exactly
    d = float(effect) + noise  # mean(d)/sd(d) = effect
    other = "DC" if "DC" in result or row[0] == "II" else "GC"
    b = 10.0 + rng.random(N_SUBJECTS)
    a = b + d
    res = paired_test(metric, "-", "gac", a, other.lower(), b)
    assert res.n == N_SUBJECTS and res.dof == dof
    assert res.effect_size == pytest.approx(float(effect), rel=1e-9)
    assert math.trunc(res.t_stat * 100) / 100 == pytest.approx(t_printed, abs=1e-12)
    assert float(p_printed) <= res.p_value * (1 + 1e-9) < float(p_printed) + _last_digit(p_printed)
    expected = result if result != "-" else "-"
    assert res.result == expected
