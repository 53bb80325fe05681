"""Plots for the report: pure functions that write one PNG each.

Every function takes plain data (arrays, dicts, the attribution value) and a
target path, draws with matplotlib's Agg canvas (no display, no pyplot, no
global backend switch), writes the PNG atomically
(:func:`compare.io.images.atomic_path`) and returns its path. What a plot's
scale means is stored next to the pixels, in PNG text chunks: ``lc.plot``
(the function), and for :func:`false_colour` ``lc.vmin``, ``lc.vmax`` and
``lc.colormap`` (``repr`` of the floats), so a test or a reader can check the
colour bar without reading pixels.

Arrays follow the project's conventions: images (H, W, 3) linear RGB
radiance, error maps (H, W) float, masks (H, W) bool (True = compared).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from compare.io.images import atomic_path

__all__ = ["false_colour", "false_colour_pixels", "colour_bar", "attribution_bars", "error_histogram", "convergence_plot",
           "sweep_lines", "predicted_mse", "DPI"]

#: Resolution of every plot (pixels per inch of the figure size).
DPI = 110

#: Colour of pixels that are not compared (emitters seen directly), in false-colour maps.
MASKED_COLOUR = "#8c8c8c"

#: Line colours, one per series (colour-blind safe, Okabe-Ito).
PALETTE = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000",
           "#F0E442")


def _figure(width_in: float, height_in: float, layout: str | None = "constrained"):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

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
    return x is not None and isinstance(x, (int, float, np.floating)) and math.isfinite(float(x))


# ----------------------------------------------------------------------------
# False-colour error map


def false_colour(error_map, path, *, label: str, vmax: float | None = None, vmin: float = 0.0,
                 mask=None, title: str | None = None, cmap: str = "magma") -> Path:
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
    from matplotlib import colormaps
    from matplotlib.colors import Normalize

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
    im = ax.imshow(data, cmap=colormap, norm=Normalize(vmin=vmin, vmax=vmax),
                   interpolation="nearest", aspect="auto")
    ax.set_axis_off()
    if title:
        ax.set_title(title, fontsize=8, pad=3)
    shown = data.compressed()
    over = bool(shown.size and shown.max() > vmax)
    under = bool(shown.size and shown.min() < vmin)
    extend = "both" if over and under else "max" if over else "min" if under else "neither"
    cax = fig.add_axes((left, bar_y / fig_h, map_w / fig_w, bar_h / fig_h))
    bar = fig.colorbar(im, cax=cax, orientation="horizontal", extend=extend,
                       extendfrac=0.04)
    bar.set_label(label, fontsize=7.5, labelpad=2)
    bar.ax.tick_params(labelsize=7, length=2, pad=1.5)
    lo, hi = bar.mappable.norm.vmin, bar.mappable.norm.vmax
    return _save(fig, path, "false_colour", **{"lc.vmin": float(lo), "lc.vmax": float(hi),
                                                "lc.colormap": cmap, "lc.label": label})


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


def false_colour_pixels(error_map, path, *, vmax: float | None = None, vmin: float = 0.0,
                        mask=None, cmap: str = "magma") -> Path:
    """The map alone, one PNG pixel per image pixel, through ``cmap``'s 256-entry table.

    The fast path for reports, where many maps share one colour scale and
    :func:`colour_bar` draws that scale once. Values are clipped to
    [vmin, vmax] (``vmax=None``: as :func:`false_colour`); masked and NaN
    pixels are grey. Text chunks ``lc.vmin`` / ``lc.vmax`` / ``lc.colormap``
    hold the scale.
    """
    from matplotlib import colormaps
    from PIL import Image, PngImagePlugin

    data = _masked_map(error_map, mask)
    vmax = _map_range(data, vmin, vmax)
    lut = (np.asarray(colormaps[cmap](np.linspace(0.0, 1.0, 256)))[:, :3] * 255 + 0.5).astype(np.uint8)
    t = np.clip((data.filled(vmin) - vmin) / (vmax - vmin), 0.0, 1.0)
    rgb = lut[np.rint(t * 255).astype(np.intp)]
    grey = (np.asarray(_rgb_of(MASKED_COLOUR)) * 255 + 0.5).astype(np.uint8)
    rgb[np.ma.getmaskarray(data)] = grey
    info = PngImagePlugin.PngInfo()
    for key, value in (("lc.plot", "false_colour_pixels"), ("lc.vmin", repr(float(vmin))),
                       ("lc.vmax", repr(float(vmax))), ("lc.colormap", cmap)):
        info.add_text(key, value)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        Image.fromarray(rgb, "RGB").save(tmp, format="PNG", pnginfo=info)
    return path


def _rgb_of(colour) -> tuple:
    from matplotlib.colors import to_rgb

    return to_rgb(colour)


def colour_bar(path, *, label: str, vmax: float, vmin: float = 0.0, cmap: str = "magma",
               extend: str = "neither", width_in: float = 3.0) -> Path:
    """A horizontal colour bar from ``vmin`` to ``vmax`` with ``label`` (units),
    for maps drawn by :func:`false_colour_pixels`; ``extend`` "max" draws the
    arrow that says brighter values were clipped."""
    from matplotlib import colormaps
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    if not (math.isfinite(vmin) and math.isfinite(vmax) and vmax > vmin):
        raise ValueError(f"need finite vmin < vmax, got vmin={vmin!r}, vmax={vmax!r}")
    fig = _figure(width_in, 0.62, layout=None)
    cax = fig.add_axes((0.05, 0.62, 0.9, 0.3))
    bar = fig.colorbar(ScalarMappable(norm=Normalize(vmin=vmin, vmax=vmax), cmap=colormaps[cmap]),
                       cax=cax, orientation="horizontal", extend=extend, extendfrac=0.04)
    bar.set_label(label, fontsize=7.5, labelpad=2)
    bar.ax.tick_params(labelsize=7, length=2, pad=1.5)
    return _save(fig, path, "colour_bar", **{"lc.vmin": float(vmin), "lc.vmax": float(vmax),
                                              "lc.colormap": cmap, "lc.label": label})


# ----------------------------------------------------------------------------
# Attribution


def attribution_bars(attribution, path, *, title: str | None = None) -> Path:
    """Bar chart of an :class:`compare.analysis.attribution.Attribution`.

    Left: each step's signed energy (mean luminance of the step image,
    W m^-2 sr^-1) with +-1 standard error where known, and the total
    P - R3 (the energies add up to it). Right: each step's share of the
    summed step MSE.
    """
    steps = list(attribution.steps)
    labels = [f"{s.label}\n({s.definition})" for s in steps]
    energies = [s.energy for s in steps]
    errs = [s.energy_stderr if _finite(s.energy_stderr) else 0.0 for s in steps]
    fig = _figure(8.6, 0.55 * (len(steps) + 1) + 1.2)
    ax_e, ax_m = fig.subplots(1, 2, sharey=True, width_ratios=(1.25, 1))
    y = np.arange(len(steps) + 1)
    colours = [PALETTE[0] if e >= 0 else PALETTE[1] for e in energies] + ["#444444"]
    ax_e.barh(y, energies + [attribution.total_energy], xerr=errs + [0.0], color=colours,
              capsize=3, error_kw={"elinewidth": 1})
    ax_e.axvline(0.0, color="black", linewidth=0.8)
    ax_e.set_yticks(y, labels + ["total\n(P - R3)"], fontsize=8)
    ax_e.invert_yaxis()
    ax_e.set_xlabel("energy: mean luminance, W m$^{-2}$ sr$^{-1}$ (+-1 s.e.)", fontsize=8)
    ax_e.tick_params(axis="x", labelsize=7)
    ax_e.grid(axis="x", alpha=0.3)
    shares = [s.mse_share for s in steps]
    ax_m.barh(y[:-1], shares, color=PALETTE[2])
    for yi, sh in zip(y[:-1], shares):
        ax_m.text(sh, yi, f" {100 * sh:.1f} %", va="center", fontsize=7)
    ax_m.set_xlim(0, max(1.0, max(shares, default=0) * 1.2))
    ax_m.set_xlabel("share of the summed step MSE", fontsize=8)
    ax_m.tick_params(axis="x", labelsize=7)
    ax_m.grid(axis="x", alpha=0.3)
    fig.suptitle(title or "What each effect contributes to the error of classic Phong vs R3",
                 fontsize=9)
    return _save(fig, path, "attribution_bars")


# ----------------------------------------------------------------------------
# Histograms


def error_histogram(errors: Mapping[str, np.ndarray], path, *, xlabel: str = "per-pixel error",
                    mask=None,
                    bins: int = 80, symmetric: bool = False,
                    log: bool = True, title: str | None = None) -> Path:
    """Overlaid histograms (step lines) of per-pixel errors, one line per entry.

    Parameters
    ----------
    errors : {label: array (H, W)}, e.g. the signed luminance error test - ref
        of each Phong variant, or its Delta E map. NaN / Inf values are left out.
    xlabel : the x axis, with units.
    mask : bool (H, W) or None, pixels to include.
    bins : number of bins, shared by all entries.
    symmetric : bins symmetric around 0 (for signed errors; a line marks 0).
    log : logarithmic counts.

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
    pooled = np.concatenate([v for v in values.values()]) if values else np.zeros(0)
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
    fig = _figure(5.6, 3.4)
    ax = fig.add_subplot()
    for i, (name, v) in enumerate(values.items()):
        counts, _ = np.histogram(np.clip(v, lo, hi), bins=edges)
        ax.stairs(counts, edges, label=name, color=PALETTE[i % len(PALETTE)], linewidth=1.4)
    if symmetric:
        ax.axvline(0.0, color="black", linewidth=0.8)
    if log:
        ax.set_yscale("log")
    _label_axes(ax, xlabel, "pixels" + (" (log)" if log else ""), title)
    return _save(fig, path, "error_histogram")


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


def convergence_plot(noise: Mapping[str, Mapping], spp: float, path, *,
                     labels: Mapping[str, str] | None = None, span: tuple = (1 / 16, 1024),
                     title: str | None = None) -> Path:
    """Luminance RMSE against the reference's spp, predicted from the measured variance.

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
    noise alone ``sqrt(noise * spp / s)``. Dots: the measured values at ``spp``.
    """
    if not spp > 0:
        raise ValueError(f"spp must be > 0, got {spp!r}")
    s = np.geomspace(spp * span[0], spp * span[1], 200)
    fig = _figure(5.8, 3.8)
    ax = fig.add_subplot()
    noise_values = []
    for i, (key, n) in enumerate(noise.items()):
        c = PALETTE[i % len(PALETTE)]
        name = (labels or {}).get(key, key)
        deb = float(n["debiased_mse_luminance"])
        nt = float(n["noise_luminance"])
        noise_values.append(nt)
        ax.plot(s, np.sqrt(predicted_mse(deb, nt, spp, s)), color=c, linewidth=1.5, label=name)
        if deb > 0:
            ax.axhline(math.sqrt(deb), color=c, linestyle="--", linewidth=0.9, alpha=0.8)
        ax.plot([spp], [math.sqrt(max(float(n["mse_luminance"]), 0.0)) or np.nan], "o", color=c,
                markersize=4)
    if noise_values:
        nt = float(np.max(noise_values))
        if nt > 0:
            ax.plot(s, np.sqrt(nt * spp / s), color="black", linestyle=":", linewidth=1.2,
                    label="reference noise alone")
    ax.axvline(spp, color="#777777", linewidth=0.8, label=f"now: {spp:g} spp (dots: measured)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("reference samples per pixel", fontsize=8)
    ax.set_ylabel("luminance RMSE vs reference, W m$^{-2}$ sr$^{-1}$", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7, frameon=False, loc="lower left")
    ax.set_title(title or "Predicted from the measured variance (dashed: converged error)",
                 fontsize=9)
    return _save(fig, path, "convergence_plot", **{"lc.spp": float(spp)})


# ----------------------------------------------------------------------------
# Parameter sweeps


def sweep_lines(rows: Sequence[Mapping], path, *, x: str = "value", series: Sequence[str] | None = None,
                xlabel: str | None = None, ylabel: str = "", title: str | None = None,
                logx: bool = False, logy: bool = False) -> Path:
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
                if v is None or isinstance(v, (int, float, np.floating)) and not isinstance(v, bool):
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
            ax.errorbar(xs, ys, yerr=np.nan_to_num(err), fmt="none", ecolor=c, capsize=2,
                        linewidth=0.8)
    if logx:
        ax.set_xscale("log")
    if logy:
        ax.set_yscale("log")
    else:
        ax.axhline(0.0, color="black", linewidth=0.6)
    _label_axes(ax, xlabel or x, ylabel, title)
    return _save(fig, path, "sweep_lines")
