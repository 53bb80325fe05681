"""A few SVG primitives for the report's charts: a canvas, scales and ticks.

The report's charts (attribution bars, histograms, the convergence plot,
colour bars) are simple shapes and text, so they are written as SVG text
directly: a page's charts cost milliseconds instead of matplotlib's tenths of
a second each, stay sharp at any zoom, and their text is the browser's.
matplotlib stays for the PNG plots of the command line (``sweep --plot``,
``diff --maps``).

Coordinates are CSS pixels of the SVG's own size (origin top left, y down).
Text is escaped; nothing of the caller's reaches the SVG unescaped.
"""

from __future__ import annotations

import math
from pathlib import Path
from xml.sax.saxutils import escape, quoteattr

import numpy as np

from compare.io.images import atomic_write_text
from compare.report.format import fmt

__all__ = ["Canvas", "Scale", "linear_ticks", "log_ticks", "tick_label", "text_width", "FONT"]

#: Font stack of every chart (the page's sans-serif; DejaVu Sans on Debian).
FONT = "DejaVu Sans, Helvetica, Arial, sans-serif"

_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def _n(x: float) -> str:
    """A coordinate: 2 decimals, no trailing zeros."""
    s = f"{float(x):.2f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def text_width(text: str, size: float) -> float:
    """Estimated width in px of ``text`` at font ``size`` px (DejaVu Sans averages 0.6 em)."""
    return 0.6 * size * len(text)


class Canvas:
    """An SVG document of ``width`` x ``height`` px, built element by element.

    ``meta``: attributes ``data-<key>`` on the root element (e.g. the colour
    scale of a colour bar), so tests and readers can check a chart's scale
    without reading pixels; ``desc``: the chart's description for screen readers.
    """

    def __init__(
        self, width: float, height: float, *, meta: dict | None = None, desc: str | None = None
    ):
        self.width, self.height = float(width), float(height)
        self.meta = dict(meta or {})
        self.desc = desc
        self.defs: list[str] = []
        self.parts: list[str] = []

    @staticmethod
    def _style(stroke=None, width=None, fill=None, dash=None, opacity=None, extra="") -> str:
        out = []
        if stroke is not None:
            out.append(f'stroke="{stroke}"')
        if width is not None:
            out.append(f'stroke-width="{_n(width)}"')
        if fill is not None:
            out.append(f'fill="{fill}"')
        if dash:
            out.append(f'stroke-dasharray="{dash}"')
        if opacity is not None:
            out.append(f'opacity="{_n(opacity)}"')
        if extra:
            out.append(extra)
        return " ".join(out)

    def line(self, x1, y1, x2, y2, *, stroke="#000", width=1.0, dash=None, opacity=None):
        self.parts.append(
            f'<line x1="{_n(x1)}" y1="{_n(y1)}" x2="{_n(x2)}" y2="{_n(y2)}" '
            f"{self._style(stroke, width, None, dash, opacity)}/>"
        )

    def rect(self, x, y, w, h, *, fill="#000", stroke=None, width=None, opacity=None):
        if w < 0:
            x, w = x + w, -w
        if h < 0:
            y, h = y + h, -h
        self.parts.append(
            f'<rect x="{_n(x)}" y="{_n(y)}" width="{_n(w)}" height="{_n(h)}" '
            f"{self._style(stroke, width, fill, None, opacity)}/>"
        )

    def polyline(self, xs, ys, *, stroke="#000", width=1.4, dash=None, clip: str | None = None):
        pts = " ".join(
            f"{_n(x)},{_n(y)}" for x, y in zip(xs, ys) if math.isfinite(x) and math.isfinite(y)
        )
        if not pts:
            return
        extra = (
            f'clip-path="url(#{clip})" stroke-linejoin="round"'
            if clip
            else 'stroke-linejoin="round"'
        )
        self.parts.append(
            f'<polyline points="{pts}" {self._style(stroke, width, "none", dash, None, extra)}/>'
        )

    def path(self, d: str, *, stroke=None, width=None, fill="none", clip: str | None = None):
        extra = f'clip-path="url(#{clip})"' if clip else ""
        self.parts.append(f'<path d="{d}" {self._style(stroke, width, fill, None, None, extra)}/>')

    def circle(self, cx, cy, r, *, fill="#000"):
        self.parts.append(f'<circle cx="{_n(cx)}" cy="{_n(cy)}" r="{_n(r)}" fill="{fill}"/>')

    def text(
        self,
        x,
        y,
        s: str,
        *,
        size=11.0,
        anchor="start",
        fill="#222",
        weight=None,
        baseline="auto",
        rotate: float | None = None,
    ):
        attrs = [f'x="{_n(x)}"', f'y="{_n(y)}"', f'font-size="{_n(size)}"']
        if anchor != "start":
            attrs.append(f'text-anchor="{anchor}"')
        if baseline != "auto":
            attrs.append(f'dominant-baseline="{baseline}"')
        if fill != "#222":
            attrs.append(f'fill="{fill}"')
        if weight:
            attrs.append(f'font-weight="{weight}"')
        if rotate is not None:
            attrs.append(f'transform="rotate({_n(rotate)} {_n(x)} {_n(y)})"')
        self.parts.append(f"<text {' '.join(attrs)}>{escape(str(s))}</text>")

    def clip_rect(self, ident: str, x, y, w, h) -> str:
        """Define a rectangular clip path ``ident``; returns the id."""
        self.defs.append(
            f'<clipPath id="{ident}"><rect x="{_n(x)}" y="{_n(y)}" '
            f'width="{_n(w)}" height="{_n(h)}"/></clipPath>'
        )
        return ident

    def gradient(self, ident: str, colours) -> str:
        """A left-to-right linear gradient through ``colours`` (hex strings); returns the id."""
        n = len(colours)
        stops = "".join(
            f'<stop offset="{_n(100 * i / max(n - 1, 1))}%" stop-color="{c}"/>'
            for i, c in enumerate(colours)
        )
        self.defs.append(
            f'<linearGradient id="{ident}" x1="0" y1="0" x2="1" y2="0">{stops}</linearGradient>'
        )
        return ident

    def to_string(self) -> str:
        meta = "".join(f" data-{k}={quoteattr(str(v))}" for k, v in self.meta.items())
        head = (
            f'<svg xmlns="http://www.w3.org/2000/svg" width="{_n(self.width)}" '
            f'height="{_n(self.height)}" viewBox="0 0 {_n(self.width)} {_n(self.height)}" '
            f'font-family="{FONT}"{meta}>'
        )
        body = []
        if self.desc:
            body.append(f"<desc>{escape(self.desc)}</desc>")
        body.append(f'<rect width="{_n(self.width)}" height="{_n(self.height)}" fill="#fff"/>')
        if self.defs:
            body.append("<defs>" + "".join(self.defs) + "</defs>")
        return head + "\n" + "\n".join(body + self.parts) + "\n</svg>\n"

    def save(self, path) -> Path:
        """Write the SVG atomically (:func:`compare.io.images.atomic_write_text`)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        return atomic_write_text(path, self.to_string())


class Scale:
    """Maps data values in [lo, hi] to pixels [px0, px1], linearly or by log10."""

    def __init__(self, lo: float, hi: float, px0: float, px1: float, *, log: bool = False):
        if log and not (lo > 0 and hi > 0):
            raise ValueError(f"a log scale needs lo, hi > 0, got {lo!r}, {hi!r}")
        if not hi > lo:
            hi = lo + (abs(lo) or 1.0) if not log else lo * 10.0
        self.lo, self.hi, self.px0, self.px1, self.log = float(lo), float(hi), px0, px1, log
        self._a = math.log10(self.lo) if log else self.lo
        self._b = math.log10(self.hi) if log else self.hi

    def __call__(self, v):
        v = np.asarray(v, dtype=np.float64)
        if self.log:
            with np.errstate(divide="ignore", invalid="ignore"):
                v = np.where(v > 0, np.log10(np.where(v > 0, v, 1.0)), -np.inf)
        out = self.px0 + (v - self._a) / (self._b - self._a) * (self.px1 - self.px0)
        return float(out) if out.ndim == 0 else out

    def ticks(self, n: int = 5) -> list[float]:
        return log_ticks(self.lo, self.hi) if self.log else linear_ticks(self.lo, self.hi, n)


def linear_ticks(lo: float, hi: float, n: int = 5) -> list[float]:
    """Round tick values (1, 2, 2.5 or 5 times a power of ten apart) inside [lo, hi]."""
    span = hi - lo
    if not span > 0 or not math.isfinite(span):
        return [lo]
    raw = span / max(n, 1)
    mag = 10.0 ** math.floor(math.log10(raw))
    step = next(m * mag for m in (1, 2, 2.5, 5, 10) if m * mag >= raw * (1 - 1e-9))
    first = math.ceil(lo / step - 1e-9)
    last = math.floor(hi / step + 1e-9)
    return [float(f"{k * step:.12g}") for k in range(first, last + 1)]


def log_ticks(lo: float, hi: float) -> list[float]:
    """Decades inside [lo, hi]; with fewer than two, also 2x and 5x; else linear ticks."""
    a, b = math.ceil(math.log10(lo) - 1e-9), math.floor(math.log10(hi) + 1e-9)
    ticks = [10.0**k for k in range(a, b + 1)]
    if len(ticks) > 8:  # every other decade on long axes
        step = math.ceil(len(ticks) / 6)
        ticks = ticks[::step]
    if len(ticks) < 2:
        ticks = sorted(
            m * 10.0**k
            for k in range(a - 1, b + 1)
            for m in (1, 2, 5)
            if lo * (1 - 1e-9) <= m * 10.0**k <= hi * (1 + 1e-9)
        )
    if len(ticks) < 2:
        ticks = [t for t in linear_ticks(lo, hi, 4) if t > 0]
    return [float(f"{t:.12g}") for t in ticks]


def tick_label(v: float, *, log: bool = False) -> str:
    """A tick's text: powers of ten on log axes as ``10⁻³`` (plain from 0.01 to 1000)."""
    if log and v > 0:
        k = math.log10(v)
        if abs(k - round(k)) < 1e-9:
            k = int(round(k))
            return f"{v:g}" if -2 <= k <= 3 else "10" + str(k).translate(_SUPERSCRIPT)
    if v == 0:
        return "0"
    text = fmt(v, 3)
    return text.replace("-", "−") if text.startswith("-") else text
