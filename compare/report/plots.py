"""Plots for the report: pure functions that write one image file each.

Every function takes plain data (arrays, dicts, the attribution value) and a
target path, writes atomically (:func:`compare.io.images.atomic_path` /
:func:`~compare.io.images.atomic_write_text`) and returns the path.

Two kinds of output:

- **SVG charts** for the report page (:func:`attribution_bars`,
  :func:`error_histogram`, :func:`convergence_plot`, :func:`colour_bar`),
  drawn as SVG text by :mod:`compare.report.svg`: a few milliseconds each.
  What a chart's scale means is stored on its root element as attributes
  ``data-lc-plot`` (the function) and, for :func:`colour_bar`,
  ``data-lc-vmin`` / ``data-lc-vmax`` / ``data-lc-colormap`` (``repr`` of
  the floats).
- **PNG images**: :func:`false_colour_pixels` (one PNG pixel per image
  pixel, through the colour map's table: numpy and Pillow, no figure) for
  the report's error maps, and matplotlib's Agg canvas (no display, no
  pyplot, no global backend switch) for the command line's
  :func:`false_colour` (``diff --maps``) and :func:`sweep_lines`
  (``sweep --plot``). Their scale is in PNG text chunks ``lc.plot``,
  ``lc.vmin``, ``lc.vmax``, ``lc.colormap``.

Arrays follow the project's conventions: images (H, W, 3) linear RGB
radiance, error maps (H, W) float, masks (H, W) bool (True = compared).
Units in labels are written with Unicode superscripts (W m⁻² sr⁻¹).
"""

from __future__ import annotations

import functools
import math
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
from matplotlib import colormaps
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from PIL import Image, PngImagePlugin

from compare.analysis.attribution import ALL_STEPS
from compare.analysis.sweep import step_keys
from compare.io.images import atomic_path
from compare.report.format import fmt, signed_pct
from compare.report.svg import Canvas, Scale, text_width, tick_label

__all__ = [
    "false_colour",
    "false_colour_pixels",
    "colour_bar",
    "colormap_lut",
    "attribution_bars",
    "error_histogram",
    "convergence_plot",
    "sweep_lines",
    "plot_sweep",
    "predicted_mse",
    "DPI",
]

#: Resolution of the matplotlib PNG plots (pixels per inch of the figure size).
DPI = 110

#: Colour of pixels that are not compared (emitters seen directly), in false-colour maps.
MASKED_COLOUR = "#8c8c8c"

#: Line colours, one per series (colour-blind safe, Okabe-Ito).
PALETTE = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000", "#F0E442")


def _figure(width_in: float, height_in: float, layout: str | None = "constrained"):
    fig = Figure(figsize=(width_in, height_in), dpi=DPI, layout=layout)
    FigureCanvasAgg(fig)
    return fig


def _save(fig, path, plot: str, **meta) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    metadata = {"Software": "lighting-compare (matplotlib Agg)", "lc.plot": plot}
    metadata.update({k: v if isinstance(v, str) else repr(v) for k, v in meta.items()})
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=DPI, metadata=metadata)
    return path


def _label_axes(ax, xlabel: str, ylabel: str, title: str | None) -> None:
    """The axis labels, grid, legend and title every line plot here shares."""
    ax.set_xlabel(xlabel, fontsize=8)
    ax.set_ylabel(ylabel, fontsize=8)
    ax.tick_params(labelsize=7)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, frameon=False)
    if title:
        ax.set_title(title, fontsize=9)


def _finite(x) -> bool:
    return (
        x is not None
        and isinstance(x, (int, float, np.floating))
        and not isinstance(x, bool)
        and math.isfinite(float(x))
    )


@functools.lru_cache(maxsize=8)
def colormap_lut(cmap: str = "magma") -> np.ndarray:
    """The 256-entry sRGB table of a matplotlib colour map, array (256, 3) uint8 (read-only)."""
    lut = np.asarray(colormaps[cmap](np.linspace(0.0, 1.0, 256)))[:, :3] * 255 + 0.5
    lut = lut.astype(np.uint8)
    lut.setflags(write=False)
    return lut


def _hex(rgb) -> str:
    return "#" + "".join(f"{int(c):02x}" for c in rgb)


# ----------------------------------------------------------------------------
# SVG chart pieces


def _frame(cv: Canvas, x0, y0, x1, y1):
    """The plot area's border."""
    cv.rect(x0, y0, x1 - x0, y1 - y0, fill="none", stroke="#444", width=0.8)


def _x_axis(
    cv: Canvas,
    sx: Scale,
    y_bottom,
    y_top,
    *,
    label: str | None,
    size=11.0,
    grid=True,
    percent=False,
):
    for t in sx.ticks():
        x = sx(t)
        if grid:
            cv.line(x, y_top, x, y_bottom, stroke="#000", width=0.6, opacity=0.12)
        cv.line(x, y_bottom, x, y_bottom + 4, stroke="#444", width=0.8)
        text = f"{fmt(100 * t, 3)} %" if percent else tick_label(t, log=sx.log)
        cv.text(x, y_bottom + 6 + size, text, size=size - 1, anchor="middle")
    if label:
        cv.text((sx.px0 + sx.px1) / 2, y_bottom + 2 * size + 14, label, size=size, anchor="middle")


def _y_axis(
    cv: Canvas,
    sy: Scale,
    x_left,
    x_right,
    *,
    label: str | None,
    size=11.0,
    grid=True,
    label_x: float | None = None,
):
    for t in sy.ticks():
        y = sy(t)
        if grid:
            cv.line(x_left, y, x_right, y, stroke="#000", width=0.6, opacity=0.12)
        cv.line(x_left - 4, y, x_left, y, stroke="#444", width=0.8)
        cv.text(
            x_left - 6, y, tick_label(t, log=sy.log), size=size - 1, anchor="end", baseline="middle"
        )
    if label:
        lx = label_x if label_x is not None else 14
        cv.text(lx, (sy.px0 + sy.px1) / 2, label, size=size, anchor="middle", rotate=-90)


def _legend(cv: Canvas, entries, *, x, y, corner="top-right", size=10.5):
    """``entries``: [(label, colour, dash)] drawn as line samples with text."""
    if not entries:
        return
    w = 24 + max(text_width(e[0], size) for e in entries) + 10
    h = len(entries) * (size + 5) + 6
    if corner.endswith("right"):
        x = x - w
    if corner.startswith("bottom"):
        y = y - h
    cv.rect(x, y, w, h, fill="#fff", opacity=0.85)
    for i, (label, colour, dash) in enumerate(entries):
        yy = y + 4 + (i + 0.5) * (size + 5)
        cv.line(x + 5, yy, x + 23, yy, stroke=colour, width=1.6, dash=dash)
        cv.text(x + 28, yy, label, size=size, baseline="middle")


def _title(cv: Canvas, title: str | None, size=12.5):
    if title:
        cv.text(cv.width / 2, 16, title, size=size, anchor="middle", weight="600")


# ----------------------------------------------------------------------------
# False-colour error map


def false_colour(
    error_map,
    path,
    *,
    label: str,
    vmax: float | None = None,
    vmin: float = 0.0,
    mask=None,
    title: str | None = None,
    cmap: str = "magma",
) -> Path:
    """A per-pixel error map in false colour with a colour bar from ``vmin`` to ``vmax``.

    Parameters
    ----------
    error_map : array (H, W), float, e.g. a value of
        :func:`compare.analysis.metrics.error_maps`; NaN pixels are drawn like masked ones.
    path : target ``.png``.
    label : colour-bar label, with units (``"|test - ref|, W m^-2 sr^-1"``).
    vmax, vmin : the colour bar's range, exactly (values outside are clipped
        to the end colours; an arrow on the bar shows that values exceed vmax).
        ``vmax=None``: the 99th percentile of the compared finite values (the
        largest value if that is not above ``vmin``; ``vmin + 1`` if none is).
    mask : bool (H, W) or None; False pixels (not compared) in grey.
    title : optional title above the map.
    cmap : a matplotlib colormap name.

    The PNG's text chunks ``lc.vmin`` / ``lc.vmax`` hold the range drawn.
    """
    data = _masked_map(error_map, mask)
    m = data.data
    vmax = _map_range(data, vmin, vmax)
    colormap = colormaps[cmap].with_extremes(bad=MASKED_COLOUR)
    # Fixed layout (inches), no layout engine: the map's axes have the map's
    # aspect, the colour bar runs horizontally under it with room for its label.
    h, w = m.shape
    fig_w, map_w = 3.0, 2.7
    map_h = map_w * h / w
    bar_y, bar_h, gap, top = 0.5, 0.12, 0.07, (0.27 if title else 0.06)
    map_y = bar_y + bar_h + gap
    fig_h = map_y + map_h + top
    fig = _figure(fig_w, fig_h, layout=None)
    left = (fig_w - map_w) / 2 / fig_w
    ax = fig.add_axes((left, map_y / fig_h, map_w / fig_w, map_h / fig_h))
    im = ax.imshow(
        data,
        cmap=colormap,
        norm=Normalize(vmin=vmin, vmax=vmax),
        interpolation="nearest",
        aspect="auto",
    )
    ax.set_axis_off()
    if title:
        ax.set_title(title, fontsize=8, pad=3)
    shown = data.compressed()
    over = bool(shown.size and shown.max() > vmax)
    under = bool(shown.size and shown.min() < vmin)
    extend = "both" if over and under else "max" if over else "min" if under else "neither"
    cax = fig.add_axes((left, bar_y / fig_h, map_w / fig_w, bar_h / fig_h))
    bar = fig.colorbar(im, cax=cax, orientation="horizontal", extend=extend, extendfrac=0.04)
    bar.set_label(label, fontsize=7.5, labelpad=2)
    bar.ax.tick_params(labelsize=7, length=2, pad=1.5)
    lo, hi = bar.mappable.norm.vmin, bar.mappable.norm.vmax
    return _save(
        fig,
        path,
        "false_colour",
        **{"lc.vmin": float(lo), "lc.vmax": float(hi), "lc.colormap": cmap, "lc.label": label},
    )


def _map_range(data, vmin: float, vmax: float | None) -> float:
    """``vmax``, or the 99th percentile of the shown values (see :func:`false_colour`)."""
    if vmax is None:
        shown = data.compressed()
        vmax = float(np.quantile(shown, 0.99)) if shown.size else vmin + 1.0
        if not vmax > vmin:
            vmax = float(shown.max()) if shown.size and shown.max() > vmin else vmin + 1.0
    if not (math.isfinite(vmin) and math.isfinite(vmax) and vmax > vmin):
        raise ValueError(f"need finite vmin < vmax, got vmin={vmin!r}, vmax={vmax!r}")
    return vmax


def _masked_map(error_map, mask):
    m = np.asarray(error_map, dtype=np.float64)
    if m.ndim != 2:
        raise ValueError(f"error_map must be (H, W), got shape {m.shape}")
    data = np.ma.masked_invalid(m)
    if mask is not None:
        mk = np.asarray(mask, bool)
        if mk.shape != m.shape:
            raise ValueError(f"mask must have the map's shape {m.shape}, got {mk.shape}")
        data = np.ma.masked_where(~mk, data)
    return data


def false_colour_pixels(
    error_map, path, *, vmax: float | None = None, vmin: float = 0.0, mask=None, cmap: str = "magma"
) -> Path:
    """The map alone, one PNG pixel per image pixel, through ``cmap``'s 256-entry table.

    The fast path for reports, where many maps share one colour scale and
    :func:`colour_bar` draws that scale once (numpy and Pillow, no figure). Values are clipped to
    [vmin, vmax] (``vmax=None``: as :func:`false_colour`); masked and NaN
    pixels are grey. Text chunks ``lc.vmin`` / ``lc.vmax`` / ``lc.colormap``
    hold the scale.
    """
    data = _masked_map(error_map, mask)
    vmax = _map_range(data, vmin, vmax)
    lut = colormap_lut(cmap)
    t = np.clip((data.filled(vmin) - vmin) / (vmax - vmin), 0.0, 1.0)
    rgb = lut[np.rint(t * 255).astype(np.intp)]
    grey = np.frombuffer(bytes.fromhex(MASKED_COLOUR[1:]), dtype=np.uint8)
    rgb[np.ma.getmaskarray(data)] = grey
    info = PngImagePlugin.PngInfo()
    for key, value in (
        ("lc.plot", "false_colour_pixels"),
        ("lc.vmin", repr(float(vmin))),
        ("lc.vmax", repr(float(vmax))),
        ("lc.colormap", cmap),
    ):
        info.add_text(key, value)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        # zlib level 1: half the encoding time of the default 6, files ~5 % larger
        Image.fromarray(rgb, "RGB").save(tmp, format="PNG", pnginfo=info, compress_level=1)
    return path


def colour_bar(
    path,
    *,
    label: str,
    vmax: float,
    vmin: float = 0.0,
    cmap: str = "magma",
    extend: str = "neither",
    width_px: float = 300.0,
) -> Path:
    """A horizontal colour bar from ``vmin`` to ``vmax`` with ``label`` (units), as SVG,
    for maps drawn by :func:`false_colour_pixels`.

    ``extend`` "max" draws the arrow that says brighter values were clipped
    ("min" / "both" likewise). The root element carries ``data-lc-vmin``,
    ``data-lc-vmax``, ``data-lc-colormap`` and ``data-lc-label``.
    """
    if not (math.isfinite(vmin) and math.isfinite(vmax) and vmax > vmin):
        raise ValueError(f"need finite vmin < vmax, got vmin={vmin!r}, vmax={vmax!r}")
    if extend not in ("neither", "min", "max", "both"):
        raise ValueError(f"extend must be neither, min, max or both, got {extend!r}")
    lut = colormap_lut(cmap)
    cv = Canvas(
        width_px,
        64,
        desc=f"colour bar: {label}, {fmt(vmin)} to {fmt(vmax)}",
        meta={
            "lc-plot": "colour_bar",
            "lc-vmin": repr(float(vmin)),
            "lc-vmax": repr(float(vmax)),
            "lc-colormap": cmap,
            "lc-label": label,
        },
    )
    arrow = 9.0
    x0 = 12 + (arrow if extend in ("min", "both") else 0)
    x1 = width_px - 12 - (arrow if extend in ("max", "both") else 0)
    y0, h = 6.0, 13.0
    grad = cv.gradient("lc-bar", [_hex(lut[i]) for i in np.linspace(0, 255, 33).astype(int)])
    cv.rect(x0, y0, x1 - x0, h, fill=f"url(#{grad})")
    if extend in ("max", "both"):
        cv.path(
            f"M{x1:.2f},{y0:.2f} L{x1 + arrow:.2f},{y0 + h / 2:.2f} L{x1:.2f},{y0 + h:.2f} Z",
            fill=_hex(lut[-1]),
        )
    if extend in ("min", "both"):
        cv.path(
            f"M{x0:.2f},{y0:.2f} L{x0 - arrow:.2f},{y0 + h / 2:.2f} L{x0:.2f},{y0 + h:.2f} Z",
            fill=_hex(lut[0]),
        )
    cv.rect(x0, y0, x1 - x0, h, fill="none", stroke="#444", width=0.6)
    sx = Scale(vmin, vmax, x0, x1)
    for t in sx.ticks(4):
        x = sx(t)
        cv.line(x, y0 + h, x, y0 + h + 3, stroke="#444", width=0.8)
        cv.text(x, y0 + h + 14, tick_label(t), size=10.5, anchor="middle")
    cv.text(width_px / 2, 58, label, size=11, anchor="middle")
    return cv.save(path)


# ----------------------------------------------------------------------------
# Attribution


def attribution_bars(attribution, path, *, title: str | None = None) -> Path:
    """Bar chart (SVG) of an :class:`compare.analysis.attribution.Attribution`.

    Left: each step's signed energy (mean luminance of the step image,
    W m⁻² sr⁻¹) with ±1 standard error where known, and the total P − R4 (the
    energies add up to it). Right: each step's signed share of the error
    e = P − R4, the projection ⟨d, e⟩ / ⟨e, e⟩ (dimensionless, printed as a
    signed percentage; the steps' shares add up to the total's +100 %; a
    negative share cancels part of the others' error), with its 95 %
    interval over the render batches where known. Steps whose numbers are
    undefined (None / NaN: a scene without light) draw no bar and print a dash.
    """
    steps = list(attribution.steps)
    rows = [(s.label, f"({s.definition})") for s in steps] + [("total", "(P − R4)")]
    energies = [float(s.energy) if _finite(s.energy) else None for s in steps]
    energies.append(float(attribution.total_energy) if _finite(attribution.total_energy) else None)
    errs = [float(s.energy_stderr) if _finite(s.energy_stderr) else 0.0 for s in steps] + [0.0]
    shares = [float(s.share) if _finite(s.share) else None for s in steps]
    # the total's share is 1 exactly when the steps' shares are defined (they sum to it)
    shares.append(1.0 if any(sh is not None for sh in shares) else None)
    share_cis = []
    for s in steps:
        ci = None if s.is_zero else (getattr(s, "intervals", None) or {}).get("share")
        share_cis.append(
            (float(ci[0]), float(ci[1])) if ci and _finite(ci[0]) and _finite(ci[1]) else None
        )
    share_cis.append(None)

    size = 11.0
    row_h = 40.0
    label_w = max(text_width(t, size) for pair in rows for t in pair) + 14
    width = 860.0
    top, bottom = 30.0, 48.0
    height = top + row_h * len(rows) + bottom
    gap = 26.0
    left0 = label_w
    avail = width - left0 - 16 - gap
    left1 = left0 + avail * 0.56
    right0 = left1 + gap
    right1 = width - 16
    y0, y1 = top, top + row_h * len(rows)
    cv = Canvas(
        width,
        height,
        meta={"lc-plot": "attribution_bars"},
        desc="attribution of the classic Phong error: energy and signed share of the error per step",
    )
    _title(cv, title or "What each effect contributes to the error of classic Phong vs R4")

    lo = min([0.0] + [e - d for e, d in zip(energies, errs) if e is not None])
    hi = max([0.0] + [e + d for e, d in zip(energies, errs) if e is not None])
    pad = 0.08 * (hi - lo) if hi > lo else 1.0
    sx = Scale(
        lo - pad if lo < 0 else lo,
        hi + pad if hi > 0 else hi + (pad if lo == hi else 0),
        left0,
        left1,
    )
    _x_axis(cv, sx, y1, y0, label="energy: mean luminance, W m⁻² sr⁻¹ (±1 s.e.)", size=size)
    for i, ((label, definition), e, d) in enumerate(zip(rows, energies, errs)):
        yc = y0 + (i + 0.5) * row_h
        cv.text(left0 - 8, yc - 6, label, size=size, anchor="end", baseline="middle")
        cv.text(
            left0 - 8,
            yc + 7,
            definition,
            size=size - 1,
            anchor="end",
            baseline="middle",
            fill="#555",
        )
        if e is None:
            cv.text(sx(0.0) + 4, yc, "—", size=size, baseline="middle")
            continue
        colour = "#444444" if i == len(rows) - 1 else (PALETTE[0] if e >= 0 else PALETTE[1])
        cv.rect(sx(0.0), yc - row_h * 0.3, sx(e) - sx(0.0), row_h * 0.6, fill=colour)
        if d > 0:
            cv.line(sx(e - d), yc, sx(e + d), yc, stroke="#000", width=1)
            for xe in (sx(e - d), sx(e + d)):
                cv.line(xe, yc - 4, xe, yc + 4, stroke="#000", width=1)
    cv.line(sx(0.0), y0, sx(0.0), y1, stroke="#000", width=0.9)
    _frame(cv, left0, y0, left1, y1)

    # the share axis spans 0 and 100 % and every share and interval end, with
    # room for the labels beside the bars' ends: a label of width w px needs a
    # margin of w / (panel width) of the axis span on its side
    ends = [0.0, 1.0] + [sh for sh in shares if sh is not None]
    ends += [x for ci in share_cis if ci is not None for x in ci]
    s_lo, s_hi = min(ends), max(ends)
    label_px = (
        max((text_width(signed_pct(sh), size - 1) for sh in shares if sh is not None), default=0)
        + 10
    )
    frac = min(label_px / (right1 - right0), 0.3)
    sides = 2 if s_lo < 0 else 1
    margin = frac * (s_hi - s_lo) / (1.0 - sides * frac)
    ss = Scale(s_lo - (margin if s_lo < 0 else 0.0), s_hi + margin, right0, right1)
    _x_axis(
        cv,
        ss,
        y1,
        y0,
        label="share of the error ⟨d, e⟩ / ⟨e, e⟩ (signed)",
        size=size,
        percent=True,
    )
    for i, (sh, ci) in enumerate(zip(shares, share_cis)):
        yc = y0 + (i + 0.5) * row_h
        if sh is None:
            cv.text(ss(0.0) + 4, yc, "—", size=size, baseline="middle")
            continue
        total = i == len(rows) - 1
        colour = "#444444" if total else (PALETTE[2] if sh >= 0 else PALETTE[3])
        x0, x1 = sorted((ss(0.0), ss(sh)))
        cv.rect(x0, yc - row_h * 0.3, x1 - x0, row_h * 0.6, fill=colour)
        if ci is not None:
            cv.line(ss(ci[0]), yc, ss(ci[1]), yc, stroke="#000", width=1)
            for xe in (ss(ci[0]), ss(ci[1])):
                cv.line(xe, yc - 4, xe, yc + 4, stroke="#000", width=1)
        # the label beside the outer end of the bar or its interval
        if sh >= 0:
            end = max(ss(sh), ss(ci[1])) if ci else ss(sh)
            cv.text(end + 4, yc, signed_pct(sh), size=size - 1, baseline="middle")
        else:
            end = min(ss(sh), ss(ci[0])) if ci else ss(sh)
            cv.text(end - 4, yc, signed_pct(sh), size=size - 1, anchor="end", baseline="middle")
    cv.line(ss(0.0), y0, ss(0.0), y1, stroke="#000", width=0.9)
    _frame(cv, right0, y0, right1, y1)
    return cv.save(path)


# ----------------------------------------------------------------------------
# Histograms


def error_histogram(
    errors: Mapping[str, np.ndarray],
    path,
    *,
    xlabel: str = "per-pixel error",
    mask=None,
    bins: int = 80,
    symmetric: bool = False,
    log: bool = True,
    title: str | None = None,
) -> Path:
    """Overlaid histograms (step lines, SVG) of per-pixel errors, one line per entry.

    Parameters
    ----------
    errors : {label: array (H, W)}, e.g. the signed luminance error test − ref
        of each Phong variant, or its Delta E map. NaN / Inf values are left out.
    xlabel : the x axis, with units.
    mask : bool (H, W) or None, pixels to include.
    bins : number of bins, shared by all entries.
    symmetric : bins symmetric around 0 (for signed errors; a line marks 0).
    log : logarithmic counts (empty bins drop to the axis).

    The range ends at the 99.9th percentile of the pooled values (of |value|
    when symmetric); values beyond are counted in the outermost bins.
    """
    if not errors:
        raise ValueError("error_histogram needs at least one error map")
    values = {}
    for name, arr in errors.items():
        a = np.asarray(arr, dtype=np.float64)
        if mask is not None:
            a = a[np.asarray(mask, bool)]
        a = a.ravel()
        values[name] = a[np.isfinite(a)]
    pooled = np.concatenate(list(values.values()))
    if pooled.size == 0:
        lo, hi = -1.0, 1.0
    elif symmetric:
        hi = float(np.quantile(np.abs(pooled), 0.999)) or float(np.abs(pooled).max()) or 1.0
        lo = -hi
    else:
        lo, hi = float(pooled.min()), float(np.quantile(pooled, 0.999))
        if hi <= lo:
            hi = lo + 1.0
    edges = np.linspace(lo, hi, bins + 1)
    counts = {name: np.histogram(np.clip(v, lo, hi), bins=edges)[0] for name, v in values.items()}
    top = max([1] + [int(c.max()) for c in counts.values() if c.size])

    width, height = 560.0, 340.0
    x0, x1, y0, y1 = 64.0, width - 14, 28.0, height - 48
    cv = Canvas(width, height, meta={"lc-plot": "error_histogram"}, desc=f"histogram: {xlabel}")
    _title(cv, title)
    sx = Scale(lo, hi, x0, x1)
    sy = Scale(0.7, top * 1.6, y1, y0, log=True) if log else Scale(0.0, top * 1.08, y1, y0)
    _x_axis(cv, sx, y1, y0, label=xlabel)
    _y_axis(cv, sy, x0, x1, label="pixels" + (" (log)" if log else ""))
    clip = cv.clip_rect("lc-area", x0, y0, x1 - x0, y1 - y0)
    if symmetric:
        cv.line(sx(0.0), y0, sx(0.0), y1, stroke="#000", width=0.9)
    xs = sx(edges)
    entries = []
    for i, (name, c) in enumerate(counts.items()):
        colour = PALETTE[i % len(PALETTE)]
        ys = sy(np.maximum(c, 0.7)) if log else sy(c)
        d = [f"M{xs[0]:.2f},{y1:.2f}"]
        d += [f"V{yk:.2f}H{xk:.2f}" for yk, xk in zip(ys.tolist(), xs[1:].tolist())]
        d.append(f"V{y1:.2f}")
        cv.path("".join(d), stroke=colour, width=1.4, clip=clip)
        entries.append((name, colour, None))
    _frame(cv, x0, y0, x1, y1)
    _legend(cv, entries, x=x1 - 6, y=y0 + 6)
    return cv.save(path)


# ----------------------------------------------------------------------------
# Convergence


def predicted_mse(debiased: float, noise_term: float, spp_now: float, spp) -> np.ndarray:
    """Predicted raw MSE against a reference with ``spp`` samples per pixel.

    ``MSE(s) = debiased + noise_term * spp_now / s``: the converged error plus
    the reference's noise, whose variance scales as 1 / spp. ``debiased`` is
    clamped at 0 (a negative estimate means "indistinguishable from noise").
    """
    s = np.asarray(spp, dtype=np.float64)
    return max(float(debiased), 0.0) + float(noise_term) * float(spp_now) / s


def convergence_plot(
    noise: Mapping[str, Mapping],
    spp: float,
    path,
    *,
    labels: Mapping[str, str] | None = None,
    span: tuple = (1 / 16, 1024),
    title: str | None = None,
) -> Path:
    """Luminance RMSE against the reference's spp, predicted from the measured variance (SVG).

    Parameters
    ----------
    noise : {variant: {"mse_luminance", "noise_luminance", "debiased_mse_luminance", ...}}
        as :attr:`compare.analysis.comparison.SceneComparison.noise` (luminance MSE of
        test vs reference, the mean variance of the reference's pixel means,
        and their difference), measured at ``spp``.
    spp : the reference's current samples per pixel (marked on the plot).
    labels : optional display names per variant.
    span : the spp range drawn, as factors of ``spp``.

    Each variant's solid line is ``sqrt(debiased + noise * spp / s)``
    (:func:`predicted_mse`), its dashed line the converged error
    ``sqrt(debiased)`` it tends to; the dotted black line is the reference's
    noise alone ``sqrt(noise * spp / s)``. Dots: the measured values at
    ``spp``. Variants with undefined numbers are left out. The root element
    carries ``data-lc-spp``.
    """
    if not spp > 0:
        raise ValueError(f"spp must be > 0, got {spp!r}")
    s = np.geomspace(spp * span[0], spp * span[1], 120)
    series = []
    for key, n in noise.items():
        deb, nt, m = (
            n.get("debiased_mse_luminance"),
            n.get("noise_luminance"),
            n.get("mse_luminance"),
        )
        if not (_finite(deb) and _finite(nt)):
            continue
        series.append((key, float(deb), float(nt), float(m) if _finite(m) else None))
    ys_all = []
    for _, deb, nt, m in series:
        ys_all.append(np.sqrt(predicted_mse(deb, nt, spp, s)))
        if deb > 0:
            ys_all.append(np.array([math.sqrt(deb)]))
        if m is not None and m > 0:
            ys_all.append(np.array([math.sqrt(m)]))
    nt_max = max([nt for _, _, nt, _ in series], default=0.0)
    noise_line = np.sqrt(nt_max * spp / s) if nt_max > 0 else None
    if noise_line is not None:
        ys_all.append(noise_line)
    pos = np.concatenate(ys_all) if ys_all else np.zeros(0)
    pos = pos[np.isfinite(pos) & (pos > 0)]
    ylo, yhi = (float(pos.min()) / 1.3, float(pos.max()) * 1.3) if pos.size else (1e-3, 1.0)

    width, height = 580.0, 380.0
    x0, x1, y0, y1 = 70.0, width - 14, 28.0, height - 48
    cv = Canvas(
        width,
        height,
        meta={"lc-plot": "convergence_plot", "lc-spp": repr(float(spp))},
        desc="predicted luminance RMSE against the reference's samples per pixel",
    )
    _title(cv, title or "Predicted from the measured variance (dashed: converged error)")
    sx = Scale(float(s[0]), float(s[-1]), x0, x1, log=True)
    sy = Scale(ylo, yhi, y1, y0, log=True)
    _x_axis(cv, sx, y1, y0, label="reference samples per pixel")
    _y_axis(cv, sy, x0, x1, label="luminance RMSE vs reference, W m⁻² sr⁻¹")
    clip = cv.clip_rect("lc-area", x0, y0, x1 - x0, y1 - y0)
    entries = []
    xs = sx(s)
    for i, (key, deb, nt, m) in enumerate(series):
        colour = PALETTE[i % len(PALETTE)]
        cv.polyline(
            xs, sy(np.sqrt(predicted_mse(deb, nt, spp, s))), stroke=colour, width=1.5, clip=clip
        )
        if deb > 0:
            yf = sy(math.sqrt(deb))
            cv.line(x0, yf, x1, yf, stroke=colour, width=0.9, dash="5 3", opacity=0.8)
        if m is not None and m > 0:
            cv.circle(sx(spp), sy(math.sqrt(m)), 3.2, fill=colour)
        entries.append(((labels or {}).get(key, key), colour, None))
    if noise_line is not None:
        cv.polyline(xs, sy(noise_line), stroke="#000", width=1.2, dash="1.5 2.5", clip=clip)
        entries.append(("reference noise alone", "#000", "1.5 2.5"))
    cv.line(sx(spp), y0, sx(spp), y1, stroke="#777", width=0.8)
    entries.append((f"now: {fmt(spp)} spp (dots: measured)", "#777", None))
    _frame(cv, x0, y0, x1, y1)
    _legend(cv, entries, x=x0 + 6, y=y1 - 6, corner="bottom-left")
    return cv.save(path)


# ----------------------------------------------------------------------------
# Parameter sweeps


def sweep_lines(
    rows: Sequence[Mapping],
    path,
    *,
    x: str = "value",
    series: Sequence[str] | None = None,
    xlabel: str | None = None,
    ylabel: str = "",
    title: str | None = None,
    logx: bool = False,
    logy: bool = False,
) -> Path:
    """Lines of quantities against a swept parameter.

    Parameters
    ----------
    rows : list of dicts, one per parameter value, e.g.
        ``[{"value": 0.5, "area": 0.012, "area_stderr": 0.001, "indirect": -0.03}, ...]``.
        ``rows[i][x]`` is the parameter value; every other key with a number
        (or None / NaN for a gap) is a series, drawn as one line. A key
        ``<name>_stderr`` is not a series of its own: it draws +-1 error bars
        on series ``<name>``. Rows are sorted by ``x``.
    x : the key of the parameter.
    series : the series to draw, in order (default: all, in first-seen order).
    xlabel, ylabel, title : axis labels (``xlabel`` defaults to ``x``), with units.
    logx, logy : logarithmic axes.
    """
    if not rows:
        raise ValueError("sweep_lines needs at least one row")
    rows = sorted(rows, key=lambda r: float(r[x]))
    xs = np.array([float(r[x]) for r in rows])
    if series is None:
        seen = []
        for r in rows:
            for k, v in r.items():
                if k == x or k.endswith("_stderr") or k in seen:
                    continue
                if (
                    v is None
                    or isinstance(v, (int, float, np.floating))
                    and not isinstance(v, bool)
                ):
                    seen.append(k)
        series = seen
    if not series:
        raise ValueError(f"no numeric series in the rows besides {x!r}")

    def col(key):
        return np.array([np.nan if r.get(key) is None else float(r[key]) for r in rows])

    fig = _figure(5.8, 3.6)
    ax = fig.add_subplot()
    for i, name in enumerate(series):
        c = PALETTE[i % len(PALETTE)]
        ys = col(name)
        err = col(f"{name}_stderr") if any(f"{name}_stderr" in r for r in rows) else None
        ax.plot(xs, ys, marker="o", markersize=3, color=c, label=name, linewidth=1.4)
        if err is not None:
            ax.errorbar(
                xs, ys, yerr=np.nan_to_num(err), fmt="none", ecolor=c, capsize=2, linewidth=0.8
            )
    if logx:
        ax.set_xscale("log")
    if logy:
        ax.set_yscale("log")
    else:
        ax.axhline(0.0, color="black", linewidth=0.6)
    _label_axes(ax, xlabel or x, ylabel, title)
    return _save(fig, path, "sweep_lines")


def plot_sweep(result, path, *, logx: bool = False):
    """Line plot of the total and per-step RMSE of a
    :class:`~compare.analysis.sweep.SweepResult` against the swept value (PNG)."""
    rows = [
        {
            "value": r["value"],
            "total": r["total_rmse"],
            **{k: r[f"{k}_rmse"] for k in step_keys(result.rows)},
        }
        for r in result.rows
    ]
    return sweep_lines(
        rows,
        path,
        xlabel=result.field,
        ylabel="RMSE (W m^-2 sr^-1)",
        title=f"{result.scene}: classic Phong vs R4, by attribution step",
        logx=logx,
    )


def _grid_tick_labels(values) -> tuple:
    """(positions, labels) of a heatmap axis: every value as it is (``.4g``),
    at most about 12 of them (every k-th, the last always)."""
    n = len(values)
    step = max(1, math.ceil(n / 12))
    positions = sorted(set(range(0, n, step)) | {n - 1})
    return positions, [f"{float(values[i]):.4g}" for i in positions]


def plot_sweep_heatmaps(result, path) -> Path:
    """Heatmaps of a two-field :class:`~compare.analysis.sweep.SweepResult`
    (PNG): one panel per attribution step (its ``<key>_rmse``) and one for
    the total (``total_rmse``: the RMSE of the classic Phong image against
    the reference R4), each with its colour bar, in radiance units
    (W m⁻² sr⁻¹).

    x: the first field, y: the second, one cell per value with the values as
    tick labels (log-spaced values are shown as they are, evenly spaced
    cells). A cell without a number is grey. The number of panels is stored
    in the PNG text chunk ``lc.panels`` (``lc.plot``: ``sweep_heatmaps``,
    ``lc.fields``: the two fields, ``lc.shape``: the grid's).
    """
    fields = tuple(getattr(result, "fields", (result.field,)))
    if len(fields) != 2:
        raise ValueError(
            f"plot_sweep_heatmaps needs a sweep of two fields, found {len(fields)} "
            f"({', '.join(fields)}); plot_sweep draws one field"
        )
    xs, ys = result.values
    rows = list(result.rows)
    if len(rows) != len(xs) * len(ys):
        raise ValueError(
            f"plot_sweep_heatmaps: {len(rows)} rows for a grid of {len(xs)} x {len(ys)} points"
        )
    present = step_keys(rows)
    panels = [(f"{s.key}_rmse", f"{s.key}: {s.label}") for s in ALL_STEPS if s.key in present]
    panels.append(("total_rmse", "total: classic Phong vs R4"))

    cols = 4
    nrows = math.ceil(len(panels) / cols)
    cell_in = 0.32
    w_in = max(2.6, 1.3 + cell_in * len(xs))
    h_in = max(2.2, 1.2 + cell_in * len(ys))
    fig = _figure(cols * w_in, nrows * h_in + 0.4)
    fig.suptitle(f"{result.scene}: RMSE (W m⁻² sr⁻¹) by attribution step", fontsize=10)
    cmap = colormaps["magma"].with_extremes(bad=MASKED_COLOUR)
    xpos, xlab = _grid_tick_labels(xs)
    ypos, ylab = _grid_tick_labels(ys)
    heat_axes = []
    for i, (key, title) in enumerate(panels):
        ax = fig.add_subplot(nrows, cols, i + 1)
        heat_axes.append(ax)
        z = (
            np.array(
                [np.nan if not _finite(r.get(key)) else float(r[key]) for r in rows], dtype=float
            )
            .reshape(len(xs), len(ys))
            .T
        )  # z[y, x]
        finite = z[np.isfinite(z)]
        vmax = float(finite.max()) if finite.size else 1.0
        vmin = min(0.0, float(finite.min())) if finite.size else 0.0
        if vmax <= vmin:  # every cell the same (a step that is 0 everywhere)
            vmax = vmin + (abs(vmin) * 0.1 if vmin else 1.0)
        im = ax.imshow(
            np.ma.masked_invalid(z),
            origin="lower",
            aspect="auto",
            cmap=cmap,
            vmin=vmin,
            vmax=vmax,
            interpolation="nearest",
        )
        if z.size <= 30:
            for (yi, xi), v in np.ndenumerate(z):
                if np.isfinite(v):
                    light = (v - vmin) / (vmax - vmin) > 0.6
                    ax.text(
                        xi,
                        yi,
                        f"{v:.3g}",
                        ha="center",
                        va="center",
                        fontsize=6,
                        color="black" if light else "white",
                    )
        ax.set_xticks(xpos, xlab, fontsize=6, rotation=45 if len(xpos) > 4 else 0)
        ax.set_yticks(ypos, ylab, fontsize=6)
        ax.set_xlabel(fields[0], fontsize=7)
        ax.set_ylabel(fields[1], fontsize=7)
        ax.set_title(title, fontsize=8)
        bar = fig.colorbar(im, ax=ax, fraction=0.08, pad=0.03)
        bar.ax.tick_params(labelsize=6)
        bar.set_label("RMSE (W m⁻² sr⁻¹)", fontsize=6)
    return _save(
        fig,
        path,
        "sweep_heatmaps",
        **{
            "lc.panels": str(len(heat_axes)),
            "lc.fields": ", ".join(fields),
            "lc.shape": f"{len(xs)} x {len(ys)}",
        },
    )


__all__ += ["plot_sweep_heatmaps"]
