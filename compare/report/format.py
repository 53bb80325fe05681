"""The one number formatter of the report and the terminal tables.

Every number a person reads (HTML pages, ``summary.md``, the tables of
``lighting-compare diff`` / ``compare``) goes through these functions, so a
value reads the same everywhere. Files meant for programs (``summary.csv``,
``*.json``) keep the unrounded floats and never come here.

Conventions
-----------
- ``digits`` significant digits (4 by default): ``0.01234``, ``1.235e+05``.
- No value: :data:`NO_VALUE` (an em dash). A metric that is undefined for
  the images (:class:`compare.analysis.metrics.MetricResult` with ``value``
  None) prints the same dash; its ``reason`` goes beside it (a title
  attribute or footnote in HTML, a note under a terminal table).
- Infinity ``∞`` / ``−∞`` (PSNR of identical images); NaN ``NaN``.
- Booleans ``yes`` / ``no``; integers exactly; strings unchanged.
- :func:`signed` writes an explicit ``+`` on positive values; :func:`pct`
  writes ``25 %`` for 0.25; :func:`signed_pct` writes a signed fraction
  with one decimal, ``+105.7 %`` / ``-25.1 %`` (the attribution's shares of
  the error, whose sign says whether a step adds to the error or cancels
  part of it); :func:`pct_interval` writes an interval of fractions.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "NO_VALUE",
    "fmt",
    "pct",
    "signed",
    "signed_pct",
    "pct_interval",
    "metric_value",
    "metric_reason",
    "FILTERS",
]

#: What is printed where there is no number (missing, skipped or undefined).
NO_VALUE = "—"


def _real(x) -> float | None:
    """``x`` as a float, or None for None / undefined results / non-numbers."""
    if x is None or isinstance(x, (str, bool, np.bool_)):
        return None
    if hasattr(x, "value") and hasattr(x, "reason"):  # a MetricResult
        return _real(x.value)
    try:
        return float(x)
    except (TypeError, ValueError):
        return None


def fmt(x, digits: int = 4) -> str:
    """A number for reading: ``digits`` significant digits, :data:`NO_VALUE` for None.

    Accepts floats, numpy scalars, ints (printed exactly), bools (yes / no),
    strings (unchanged) and :class:`~compare.analysis.metrics.MetricResult`
    (its value; :data:`NO_VALUE` when undefined).
    """
    if x is None:
        return NO_VALUE
    if isinstance(x, str):
        return x
    if isinstance(x, (bool, np.bool_)):
        return "yes" if x else "no"
    if hasattr(x, "value") and hasattr(x, "reason"):
        return fmt(x.value, digits)
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    x = float(x)
    if math.isnan(x):
        return "NaN"
    if math.isinf(x):
        return "∞" if x > 0 else "−∞"
    if x == 0:
        return "0"
    return f"{x:.{digits}g}"


def pct(x, digits: int = 3) -> str:
    """A fraction as a percentage (``0.25`` -> ``"25 %"``); :data:`NO_VALUE` if not finite."""
    v = _real(x)
    return NO_VALUE if v is None or not math.isfinite(v) else f"{100 * v:.{digits}g} %"


def signed(x, digits: int = 4) -> str:
    """A signed number with an explicit ``+`` for positive values (energies, biases)."""
    v = _real(x)
    if v is None or not math.isfinite(v) or v == 0:
        return fmt(x, digits)
    return f"{v:+.{digits}g}"


def signed_pct(x) -> str:
    """A signed fraction as a percentage with one decimal and an explicit sign:
    ``1.0574`` -> ``"+105.7 %"``, ``-0.2506`` -> ``"-25.1 %"``; exactly 0 ->
    ``"0 %"``; a non-zero value that one decimal would print as 0.0 keeps two
    significant digits (``"+0.0012 %"``), so that a small share never reads
    as none. :data:`NO_VALUE` if not finite."""
    v = _real(x)
    if v is None or not math.isfinite(v):
        return NO_VALUE
    if v == 0:
        return "0 %"
    p = 100 * v
    return f"{p:+.1f} %" if abs(p) >= 0.05 else f"{p:+.2g} %"


def pct_interval(interval, signed_values: bool = True) -> str:
    """An interval (low, high) of fractions as ``"[-27.3 %, -22.8 %]"``
    (:func:`signed_pct` of each end; :func:`pct` when ``signed_values`` is
    False); ``""`` when there is none."""
    if not interval:
        return ""
    low, high = interval
    f = signed_pct if signed_values else pct
    return f"[{f(low)}, {f(high)}]"


def metric_value(result, digits: int = 4) -> str:
    """The text of a MetricResult's value (:data:`NO_VALUE` when undefined or None)."""
    return fmt(None if result is None else result.value, digits)


def metric_reason(result) -> str:
    """Why a MetricResult is undefined ("" when it is defined or missing)."""
    return "" if result is None or getattr(result, "reason", None) is None else result.reason


#: Jinja filters of the report templates.
FILTERS = {
    "num": fmt,
    "pct": pct,
    "signed": signed,
    "spct": signed_pct,
    "pct_interval": pct_interval,
}
