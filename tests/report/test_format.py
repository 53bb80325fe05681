"""compare.report.format: the one number formatter of pages, summaries and terminal tables."""

import math

import numpy as np
import pytest

from compare.analysis.metrics import MetricResult
from compare.report import format as F


@pytest.mark.parametrize(
    "value, text",
    [
        (None, F.NO_VALUE),
        (0.0, "0"),
        (-0.0, "0"),
        (0.012345678, "0.01235"),
        (123456.0, "1.235e+05"),
        (1.0, "1"),
        (7, "7"),
        (np.int64(12), "12"),
        (np.float32(0.5), "0.5"),
        (True, "yes"),
        (np.bool_(False), "no"),
        (math.inf, "∞"),
        (-math.inf, "−∞"),
        (math.nan, "NaN"),
        ("text", "text"),
    ],
)
def test01_fmt(value, text):
    assert F.fmt(value) == text


def test01_digits():
    assert F.fmt(math.pi, 2) == "3.1" and F.fmt(math.pi, 6) == "3.14159"


def test02_pct_and_signed():
    assert F.pct(0.25) == "25 %" and F.pct(0.001234) == "0.123 %"
    assert F.pct(None) == F.pct(math.nan) == F.pct(math.inf) == F.NO_VALUE
    assert F.signed(0.5) == "+0.5" and F.signed(-0.5) == "-0.5" and F.signed(0.0) == "0"
    assert F.signed(None) == F.NO_VALUE and F.signed(math.inf) == "∞"


def test02_signed_pct_keeps_the_sign_of_a_share():
    """Shares of the error are signed: a step that cancels others' error reads negative."""
    assert F.signed_pct(1.0574) == "+105.7 %" and F.signed_pct(-0.2506) == "-25.1 %"
    assert F.signed_pct(1.0) == "+100.0 %" and F.signed_pct(0.0) == "0 %"
    # a small share keeps two significant digits instead of reading as 0.0
    assert F.signed_pct(1.2e-5) == "+0.0012 %" and F.signed_pct(-3e-4) == "-0.03 %"
    assert F.signed_pct(None) == F.signed_pct(math.nan) == F.signed_pct(math.inf) == F.NO_VALUE
    assert F.pct_interval((-0.273, -0.228)) == "[-27.3 %, -22.8 %]"
    assert F.pct_interval((0.5, 0.75), signed_values=False) == "[50 %, 75 %]"
    assert F.pct_interval(None) == F.pct_interval(()) == ""


def test03_metric_results():
    ok = MetricResult("rmse", 0.0123456)
    undefined = MetricResult("energy_ratio", None, reason="no light reaches the camera")
    assert F.fmt(ok) == "0.01235" and F.metric_value(ok) == "0.01235"
    assert F.fmt(undefined) == F.metric_value(undefined) == F.NO_VALUE
    assert F.pct(undefined) == F.signed(undefined) == F.NO_VALUE
    assert F.metric_reason(undefined) == "no light reaches the camera"
    assert F.metric_reason(ok) == "" and F.metric_reason(None) == ""


def test04_one_formatter_everywhere():
    """build and tables do not keep formatters of their own."""
    from compare.report import build, tables

    assert build.fmt is F.fmt and build.pct is F.pct and build.signed is F.signed
    assert tables.fmt is F.fmt
    assert build._environment().filters["num"] is F.fmt
    assert build._environment().filters["spct"] is F.signed_pct
