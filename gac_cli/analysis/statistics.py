"""The paper's paired comparison of two controllers (Section VI, Tables II and III).

Every subject used both controllers, so each quality metric (mean position
error [m], mean angle error [rad], energy [J], duration [s], path lengths...)
gives N paired values. The paper reports, per metric, a paired (dependent
samples) t-test with ``N - 1`` degrees of freedom, its two-sided p-value,
and an effect size in standard-deviation units,

    effect = mean(a - b) / std(a - b, ddof=1) = t / sqrt(N),

plus a verdict column: ``GAC<DC`` when the difference is significant
(p < alpha) and GAC's mean is the smaller, ``-`` when it is not significant.

Note on the printed tables: the paper's t-statistics are *truncated* (not
rounded) to two decimals, while its effect sizes carry 4-6 digits; the
effect sizes times sqrt(17) reproduce the printed t (after truncation) and
the printed p-values (truncated to their printed digits) in all 8 rows,
whereas the printed t divided by sqrt(17) differs from the printed effect
by up to 0.0018 (row Tf of Table II). ``tests/test_statistics.py`` checks
both statements.
"""

from __future__ import annotations

import math
import warnings
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from gac_cli.errors import GacError

__all__ = ["PairedTest", "StatisticsInputError", "paired_test"]


class StatisticsInputError(GacError, ValueError):
    """The samples given to a statistical test cannot be compared (length, NaN, N < 2)."""


class PairedTest(NamedTuple):
    """One row of the paper's Tables II/III.

    Attributes:
        metric: name of the quality metric (e.g. ``"mean ||ep||"``).
        unit: unit of the metric values (e.g. ``"m"``, ``"rad"``, ``"J"``, ``"s"``).
        n: number of pairs N (subjects).
        means: mean of each sample, keyed by controller name, in ``unit``.
        t_stat: paired t statistic of ``a - b`` (negative when ``a`` is smaller).
        dof: degrees of freedom, ``N - 1``.
        p_value: two-sided p-value of ``t_stat`` under Student's t with ``dof``.
        effect_size: ``mean(a - b) / std(a - b, ddof=1)`` (dimensionless) = ``t / sqrt(N)``.
        result: ``"A<B"`` / ``"A>B"`` (upper-case controller names) when
            ``p_value < alpha``, else ``"-"``.
    """

    metric: str
    unit: str
    n: int
    means: dict[str, float]
    t_stat: float
    dof: int
    p_value: float
    effect_size: float
    result: str

    def row(self) -> str:
        """The row as the paper prints it: metric, result, t, d.f., p, effect size."""
        return (
            f"{self.metric} [{self.unit}]  {self.result}  {self.t_stat:.2f}  {self.dof}  "
            f"{self.p_value:.3g}  {self.effect_size:.5g}"
        )


def _sample(name: str, values: ArrayLike) -> np.ndarray:
    """1-D float array of finite values, or :class:`StatisticsInputError`."""
    try:
        x = np.asarray(values, dtype=float)
    except (TypeError, ValueError) as exc:
        raise StatisticsInputError(f"sample {name!r} is not numeric: {exc}") from exc
    if x.ndim != 1:
        raise StatisticsInputError(f"sample {name!r} must be 1-D, got shape {x.shape}")
    bad = ~np.isfinite(x)
    if bad.any():
        idx = np.flatnonzero(bad).tolist()
        raise StatisticsInputError(
            f"sample {name!r} has non-finite values (NaN/inf) at positions {idx}; "
            "drop those subjects from both samples before the paired test"
        )
    return x


def paired_test(
    metric: str,
    unit: str,
    a_name: str,
    a: ArrayLike,
    b_name: str,
    b: ArrayLike,
    alpha: float = 0.05,
) -> PairedTest:
    """Paired two-sided t-test of ``a`` against ``b``, as in the paper's Tables II/III.

    Args:
        metric: metric name, copied to the result.
        unit: unit of the values of ``a`` and ``b`` (the same for both).
        a_name: controller of sample ``a`` (e.g. ``"gac"``); upper-cased in ``result``.
        a: N values of the metric with controller ``a``, one per subject.
        b_name: controller of sample ``b`` (e.g. ``"dc"``).
        b: N values with controller ``b``, in the same subject order as ``a``.
        alpha: significance level, 0 < alpha < 1.

    Returns:
        A :class:`PairedTest`. ``t_stat`` and ``p_value`` come from
        ``scipy.stats.ttest_rel(a, b)``; ``effect_size`` is
        ``mean(a-b) / std(a-b, ddof=1)``. Both are computed on the differences
        scaled by a power of two when they are all below 0.5 in magnitude, so
        that tiny differences (below ~1e-154, whose squares underflow) give the
        same t as any other scale. Degenerate data: when every difference is
        exactly zero, ``t = 0, p = 1, effect = 0`` (scipy gives NaN); when the
        differences are all equal and non-zero (zero variance),
        ``t = effect = +-inf, p = 0``.

    Raises:
        StatisticsInputError (a ``ValueError``): unequal lengths, N < 2,
        NaN/inf values, non-1-D input, equal names, or alpha outside (0, 1).
    """
    if not 0.0 < alpha < 1.0:
        raise StatisticsInputError(f"alpha must be in (0, 1), got {alpha!r}")
    if a_name.upper() == b_name.upper():
        raise StatisticsInputError(f"the two controllers need different names, both are {a_name!r}")
    xa = _sample(a_name, a)
    xb = _sample(b_name, b)
    if xa.shape != xb.shape:
        raise StatisticsInputError(
            f"paired samples need equal lengths: {a_name!r} has {xa.size}, {b_name!r} has {xb.size}"
        )
    n = int(xa.size)
    if n < 2:
        raise StatisticsInputError(f"a paired t-test needs at least 2 pairs, got {n}")

    diff = xa - xb
    means = {a_name: float(np.mean(xa)), b_name: float(np.mean(xb))}

    if np.all(diff == 0.0):
        t, p, effect = 0.0, 1.0, 0.0
    elif np.all(diff == diff[0]):
        # Constant non-zero difference: zero variance, the t statistic is infinite.
        # Decided on the values, not on std(diff) == 0: the computed mean of n equal
        # values is not always that value (mean of 0.1, 0.1, 0.1 = 0.10000000000000002),
        # and the std is then a round-off of ~1e-17 |d| that would give t ~ 1e16 instead.
        t = math.copysign(math.inf, float(diff[0]))
        p, effect = 0.0, t
    else:
        # t and the effect size do not change when all differences are scaled by the
        # same factor. Below |d| ~ 1e-154 the squares of the differences are subnormal
        # floats (or underflow to 0), which keep few significant digits: std(diff) and
        # scipy's variance (divided by N twice there) lose digits, or vanish and the
        # data would read as a constant difference. Differences all below 0.5 are
        # therefore scaled by a power of two (exact) to a largest |d| in [0.5, 1);
        # larger ones are used as they are. Where nothing underflows, the scaling
        # changes no bit of t, p or the effect size.
        _, exp = np.frexp(np.max(np.abs(diff)))
        if exp < 0:
            diff = np.ldexp(diff, -exp)
        mean_d = float(np.mean(diff))
        sd_d = float(np.std(diff, ddof=1))  # > 0: the differences are not all equal
        with warnings.catch_warnings():
            # scipy warns on nearly identical data ("catastrophic cancellation");
            # the numbers are still the right ones for the data given.
            warnings.simplefilter("ignore", RuntimeWarning)
            from scipy import stats  # imported here: it costs ~0.6 s of start-up, and only the test needs it

            # = stats.ttest_rel(xa, xb), which is this test of xa - xb, on the scaled differences
            res = stats.ttest_1samp(diff, 0.0)
        t, p = float(res.statistic), float(res.pvalue)
        effect = mean_d / sd_d

    if p < alpha:
        op = "<" if t < 0 else ">"
        result = f"{a_name.upper()}{op}{b_name.upper()}"
    else:
        result = "-"
    return PairedTest(metric, unit, n, means, t, n - 1, p, effect, result)
