"""The notebook face: a comparison or a sweep as self-contained HTML and as pandas tables.

What Jupyter shows for a :class:`~compare.analysis.comparison.SceneComparison`
(its ``_repr_html_``) and a :class:`~compare.analysis.sweep.SweepResult`, and
what their ``to_dataframe()`` return, are these functions:

:func:`comparison_html`
    The reference (R4), the classic Phong image and the normalized variant
    side by side at the comparison's display exposure (base64 PNG data URIs,
    converted by :func:`compare.io.display.to_display` like every PNG of the
    project), the headline numbers (:meth:`SceneComparison.headline`), the
    Phong variants' main metrics, the attribution table and the validation
    verdict.
:func:`comparison_dataframe`
    Every metric of every Phong variant against R4: one row per variant, one
    column per metric key.
:func:`sweep_html`, :func:`sweep_dataframe`
    One row per sweep point: the swept field(s), the total and per-step RMSE,
    the headline numbers.

The HTML references nothing outside itself (no files, no URLs, no scripts,
no ``<style>`` block that would restyle the rest of a notebook: inline styles
only) and escapes every piece of text. Images are shrunk (box filter in linear
radiance, before the display conversion) until the three together stay under
:data:`IMAGE_BUDGET` bytes of base64, so a preview comparison's HTML stays
well under 100 KB. Numbers read as everywhere else in the project
(:mod:`compare.report.format`, 4 significant digits).

pandas is needed only by the two ``*_dataframe`` functions (an ImportError
that names it otherwise); nothing here renders.
"""

from __future__ import annotations

import base64
import html
import io
import math

import numpy as np
from PIL import Image

from compare.analysis.comparison import SceneComparison
from compare.analysis.metrics import METRICS
from compare.analysis.sweep import SweepResult
from compare.io.png import encode_png
from compare.report.tables import ambient_sentence, as_sentence
from compare.report.format import NO_VALUE, fmt, pct, pct_interval, signed, signed_pct

__all__ = [
    "comparison_html",
    "comparison_dataframe",
    "sweep_html",
    "sweep_dataframe",
    "register_display",
    "png_data_uri",
    "PICTURES",
    "IMAGE_BUDGET",
    "DISPLAY_WIDTH",
]

#: The images of :func:`comparison_html`, left to right: (image key, caption).
PICTURES = (
    ("R4", "reference (R4, path traced)"),
    ("classic", "classic Phong"),
    ("normalized", "normalized Phong"),
)

#: The most base64 bytes the pictures of one comparison take together.
IMAGE_BUDGET = 60_000

#: Small images are shown enlarged by an integer factor (pixelated) to about this width (CSS px).
DISPLAY_WIDTH = 240

#: The variants table of :func:`comparison_html`: metric keys, in order.
HTML_METRICS = ("rmse", "bias", "energy_ratio", "flip", "delta_e_mean")

_CELL = "padding:2px 8px;border-bottom:1px solid rgba(127,127,127,0.35);white-space:nowrap;"
_TABLE = "border-collapse:collapse;margin:4px 0 10px 0;font-size:90%;"


def _e(text) -> str:
    """``text`` (anything) as escaped HTML text."""
    return html.escape(str(text), quote=True)


def _pandas(what: str):
    try:
        import pandas  # noqa: PLC0415 - pandas is an optional extra (lighting-compare[notebook])
    except ImportError as exc:
        raise ImportError(
            f"{what} needs pandas, which is not installed; install it into this environment "
            "(pip install pandas, or .venv/bin/pip install pandas)"
        ) from exc
    return pandas


# ----------------------------------------------------------------------------
# Images


def _shrink(image: np.ndarray, factor: int) -> np.ndarray:
    """Box-filter ``image`` (H, W, 3) by an integer ``factor`` (edges repeated)."""
    if factor <= 1:
        return image
    h, w = image.shape[:2]
    ph, pw = -h % factor, -w % factor
    padded = np.pad(image, ((0, ph), (0, pw), (0, 0)), mode="edge")
    return padded.reshape(
        (h + ph) // factor, factor, (w + pw) // factor, factor, image.shape[2]
    ).mean(axis=(1, 3))


def png_data_uri(image, *, exposure: float = 0.0) -> str:
    """A linear RGB radiance image (H, W, 3) as a ``data:image/png;base64,`` URI.

    The pixels are those :func:`compare.io.png.write_png` would write
    (:func:`compare.io.png.encode_png`: exposure in stops, clip, sRGB); NaN
    pixels, which have no display value, are shown black.
    """
    image = np.nan_to_num(np.asarray(image, np.float64), nan=0.0)
    pixels, _ = encode_png("<notebook image>", image, exposure=exposure)
    buf = io.BytesIO()
    Image.fromarray(pixels).save(buf, format="PNG", optimize=True)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def _pictures(c) -> tuple[list[tuple[str, str, str]], int, int]:
    """[(caption, title, data URI)], the shrink factor and the display scale."""
    images = []
    for key, caption in PICTURES:
        if key in getattr(c, "images", {}):
            entry = c.images[key]
            title = f"{key}: {entry.label}" + (
                f" (same render as {entry.same_as})" if entry.same_as else ""
            )
            images.append((caption, title, np.asarray(c.image(key), np.float64)))
    if not images:
        return [], 1, 1
    h, w = images[0][2].shape[:2]
    factor = 1
    while True:
        uris = [png_data_uri(_shrink(img, factor), exposure=c.exposure) for _, _, img in images]
        if sum(map(len, uris)) <= IMAGE_BUDGET or max(h, w) // (factor + 1) < 16:
            break
        factor += 1
    shown_w = -(-w // factor)
    scale = max(1, DISPLAY_WIDTH // shown_w)
    return ([(cap, title, uri) for (cap, title, _), uri in zip(images, uris)], factor, scale)


# ----------------------------------------------------------------------------
# Tables


def _table(head, rows) -> str:
    """An HTML table: ``head`` texts, ``rows`` of cell texts (escaped here);
    a cell may be a (text, title) pair (the title shows on hover)."""

    def cell(tag, value, align):
        text, title = value if isinstance(value, tuple) else (value, None)
        attr = f' title="{_e(title)}"' if title else ""
        return f'<{tag} style="{_CELL}text-align:{align};"{attr}>{_e(text)}</{tag}>'

    out = [f'<table style="{_TABLE}"><thead><tr>']
    out += [cell("th", h, "left" if i == 0 else "right") for i, h in enumerate(head)]
    out.append("</tr></thead><tbody>")
    for row in rows:
        out.append(
            "<tr>"
            + "".join(cell("td", v, "left" if i == 0 else "right") for i, v in enumerate(row))
            + "</tr>"
        )
    out.append("</tbody></table>")
    return "".join(out)


def _metric_cell(result):
    if result is None:
        return NO_VALUE
    if result.value is None:
        return (NO_VALUE, f"undefined: {result.reason}")
    return fmt(result.value)


def _headline_rows(c) -> list[tuple[str, str]]:
    h = c.headline()
    largest = h.get("largest_step")
    share = h.get("largest_step_share")
    reduction = h.get("largest_step_reduction")
    return [
        ("RMSE, classic Phong vs R4 (W m⁻² sr⁻¹)", fmt(h.get("rmse"))),
        ("energy ratio (classic / R4)", fmt(h.get("energy_ratio"))),
        ("FLIP (LDR)", fmt(h.get("flip"))),
        ("ΔE00 mean", fmt(h.get("delta_e_mean"))),
        (
            "largest effect",
            f"{largest}"
            + (
                f" (modelling it alone would cut the total MSE by {pct(reduction)}; "
                f"{signed_pct(share)} of the error)"
                if reduction is not None
                else ""
            ),
        ),
        ("validation (normalized vs R0)", str(h.get("validation"))),
    ]


def _variants_rows(c) -> tuple[list[str], list[list]]:
    head = ["variant vs R4"] + [METRICS[k].short if k in METRICS else k for k in HTML_METRICS]
    rows = []
    for key, results in c.metrics.items():
        entry = c.images.get(key)
        label = entry.label if entry is not None else key
        rows.append([(label, key)] + [_metric_cell(results.get(k)) for k in HTML_METRICS])
    return head, rows


def _attribution_rows(a) -> tuple[list[str], list[list]]:
    head = [
        "step",
        "definition",
        "RMSE",
        "energy",
        "energy share",
        "share of the error",
        "error if modelled",
        "noise",
    ]
    rows = []
    for s in a.steps:
        ci = None if s.is_zero else s.intervals.get("share")
        share = signed_pct(s.share)
        rows.append(
            [
                s.label,
                s.definition,
                fmt(s.rmse),
                signed(s.energy),
                signed_pct(s.energy_share),
                (share, f"95 % interval {pct_interval(ci)}") if ci else share,
                pct(s.error_if_modelled),
                "exactly 0" if s.is_zero else "beyond noise" if s.beyond_noise else "within noise",
            ]
        )
    total_share = signed_pct(1.0) if any(s.share is not None for s in a.steps) else NO_VALUE
    total_energy_share = (
        signed_pct(1.0) if any(s.energy_share is not None for s in a.steps) else NO_VALUE
    )
    rows.append(
        [
            "total (P − R4)",
            "",
            fmt(a.total_rmse),
            signed(a.total_energy),
            total_energy_share,
            total_share,
            "",
            "",
        ]
    )
    return head, rows


def _attribution_notes(a) -> list[str]:
    """The sentences under the attribution table: the criterion, the
    cancelling pairs, what ambient puts back (or why that is undefined)."""
    out = [f"Largest effect: {a.criterion}."]
    out += [as_sentence(c.sentence()) for c in a.cancellations]
    out.append(
        f"{ambient_sentence(a)} Indirect RMSE with ambient: {fmt(a.indirect_rmse_after_ambient)}."
    )
    out.append(
        "Energy: signed mean luminance of the step image d (W m⁻² sr⁻¹). Share of the "
        "error: ⟨d, e⟩ / ⟨e, e⟩ on the total error e = P − R4 (the shares add up to "
        "+100 %; negative: the step cancels part of the others' error). Error if "
        "modelled: MSE(e − d) / MSE(e)."
    )
    return out


def _validation_text(c) -> str:
    v = getattr(c, "validation", None)
    if v is None:
        return "not run"
    verdict = str(v.verdict)
    word = "pass" if v.passed else "FAIL"
    return verdict if verdict.lower().startswith(word.lower()) else f"{word}: {verdict}"


def comparison_html(c) -> str:
    """A :class:`~compare.analysis.comparison.SceneComparison` as one self-contained
    HTML fragment (see the module doc): pictures, headline, variants,
    attribution, validation. All text is escaped; images are data URIs."""
    p = getattr(c, "provenance", {}) or {}
    size = (
        f"{p['width']}×{p['height']}, {p['spp']} spp, seed {p['seed']}"
        if all(k in p for k in ("width", "height", "spp", "seed"))
        else ""
    )
    quality = getattr(getattr(c, "quality", None), "name", p.get("quality", ""))
    total = (getattr(c, "timings", {}) or {}).get("total")
    facts = ", ".join(
        x
        for x in (
            size,
            f"quality {quality}" if quality else "",
            f"{fmt(total, 3)} s" if total is not None else "",
        )
        if x
    )
    out = [
        '<div class="lighting-compare-comparison" style="font-family:sans-serif;'
        'line-height:1.35;max-width:100%;">',
        f'<div style="font-size:120%;font-weight:bold;margin-bottom:2px;">{_e(c.scene.name)}</div>',
        f'<div style="opacity:0.75;margin-bottom:6px;">{_e(facts)}; '
        f"display exposure {_e(fmt(c.exposure))} EV</div>",
    ]

    pictures, factor, scale = _pictures(c)
    if pictures:
        out.append('<div style="display:flex;flex-wrap:wrap;gap:10px;margin-bottom:8px;">')
        h, w = c.reference.shape[:2]
        shown_w, shown_h = -(-w // factor) * scale, -(-h // factor) * scale
        for caption, title, uri in pictures:
            out.append(
                f'<figure style="margin:0;"><img src="{uri}" alt="{_e(caption)}" '
                f'title="{_e(title)}" width="{shown_w}" height="{shown_h}" '
                'style="image-rendering:pixelated;display:block;">'
                f'<figcaption style="font-size:85%;text-align:center;">{_e(caption)}'
                "</figcaption></figure>"
            )
        out.append("</div>")
        if factor > 1:
            out.append(
                f'<div style="font-size:80%;opacity:0.7;">images shown at 1/{factor} '
                "of the rendered resolution (box filter in linear radiance)</div>"
            )

    out.append(_table(["headline", ""], _headline_rows(c)))
    head, rows = _variants_rows(c)
    out.append(_table(head, rows))
    a = c.attribution
    out.append(
        '<div style="font-weight:bold;">Attribution of the classic Phong image\'s error '
        "against R4</div>"
    )
    head, rows = _attribution_rows(a)
    out.append(_table(head, rows))
    out += [f'<div style="font-size:85%;">{_e(text)}</div>' for text in _attribution_notes(a)]
    out.append(
        f'<div style="margin-top:6px;"><b>Validation</b> (normalized Phong vs R0, shared '
        f"samples): {_e(_validation_text(c))}</div>"
    )
    out.append("</div>")
    return "".join(out)


def _value(result) -> float:
    v = getattr(result, "value", result)
    return math.nan if v is None else float(v)


def comparison_dataframe(c):
    """Every metric of every Phong variant against R4 as a pandas DataFrame.

    Rows: the variants (index ``variant``: ``classic``, ``blinn``, ...),
    columns: the metric keys (``rmse``, ``energy_ratio``, ``flip``, ...; see
    :data:`compare.analysis.metrics.METRICS`), float values, NaN where a
    metric is undefined. ``df.attrs`` holds ``scene``, ``reference``,
    ``labels`` (variant key -> label), ``units`` (metric key -> unit) and
    ``undefined`` ({(variant, metric): reason}). Raises ImportError naming
    pandas when it is not installed.
    """
    pd = _pandas("SceneComparison.to_dataframe()")
    columns = list(dict.fromkeys(k for results in c.metrics.values() for k in results))
    data = {key: [_value(results.get(k)) for k in columns] for key, results in c.metrics.items()}
    df = pd.DataFrame.from_dict(data, orient="index", columns=columns, dtype="float64")
    df.index.name = "variant"
    df.columns.name = "metric"
    df.attrs.update(
        scene=c.scene.name,
        reference="R4",
        labels={k: c.images[k].label for k in c.metrics if k in c.images},
        units={k: METRICS[k].unit for k in columns if k in METRICS},
        undefined={
            (v, k): r.reason
            for v, results in c.metrics.items()
            for k, r in results.items()
            if getattr(r, "reason", None)
        },
    )
    return df


# ----------------------------------------------------------------------------
# Sweeps


def _sweep_fields(result) -> tuple:
    fields = getattr(result, "fields", None)
    return tuple(fields) if fields else (result.field,)


def _sweep_records(result) -> list[dict]:
    """Each row with the swept fields first, under their field paths (a 1-D
    sweep's ``value`` becomes the column of its field), then every other key."""
    fields = _sweep_fields(result)
    records = []
    for row in result.rows:
        used, record = set(), {}
        for i, f in enumerate(fields):
            if f in row:
                source, value = f, row[f]
            elif len(fields) == 1 and "value" in row:
                source, value = "value", row["value"]
            elif isinstance(row.get("values"), (list, tuple)) and len(row["values"]) == len(fields):
                source, value = "values", row["values"][i]
            else:
                source, value = None, None
            record[f] = value
            used.add(source)
        if len(fields) == 1:
            used.add("value")  # a one-field sweep's `value` is that field's column
        record.update((k, v) for k, v in row.items() if k not in used and k not in record)
        records.append(record)
    return records


def sweep_dataframe(result):
    """A :class:`~compare.analysis.sweep.SweepResult` as a pandas DataFrame: one
    row per point; the swept field paths first (a 1-D sweep's ``value`` under
    its field's name), then the headline numbers, ``<step>_rmse``,
    ``<step>_energy``, ``total_rmse`` and ``total_energy`` as in the rows.
    ``df.attrs``: ``scene`` and ``fields``. Raises ImportError naming pandas
    when it is not installed."""
    pd = _pandas("SweepResult.to_dataframe()")
    records = _sweep_records(result)
    df = (
        pd.DataFrame.from_records(records)
        if records
        else pd.DataFrame(columns=list(_sweep_fields(result)))
    )
    df.attrs.update(scene=result.scene, fields=_sweep_fields(result))
    return df


def _step_keys(records) -> list[str]:
    keys = dict.fromkeys(
        k[:-5] for r in records for k in r if k.endswith("_rmse") and k != "total_rmse"
    )
    return list(keys)


def sweep_html(result) -> str:
    """A :class:`~compare.analysis.sweep.SweepResult` as a self-contained HTML
    table: the swept field(s), the total RMSE of classic Phong against R4 and
    each attribution step's RMSE (steps that are 0 at every point are left
    out and named), the energy ratio, FLIP, the largest effect and the
    validation verdict per point. All text is escaped."""
    fields = _sweep_fields(result)
    records = _sweep_records(result)
    steps = _step_keys(records)
    zero = [s for s in steps if all(r.get(f"{s}_rmse") in (0, 0.0, None) for r in records)]
    shown = [s for s in steps if s not in zero]
    extra = [
        (k, label)
        for k, label in (
            ("energy_ratio", "energy ratio"),
            ("flip", "FLIP"),
            ("largest_step", "largest effect"),
            ("largest_step_reduction", "its modelling cuts the MSE by"),
            ("validation", "validation"),
        )
        if any(k in r for r in records)
    ]

    def extra_cell(k, value):
        if k == "largest_step":
            return NO_VALUE if value is None else str(value)
        return pct(value) if k == "largest_step_reduction" else fmt(value)

    head = list(fields) + ["total RMSE"] + [f"{s} RMSE" for s in shown] + [l for _, l in extra]
    rows = []
    for r in records:
        cells = [fmt(r.get(f), 6) for f in fields]
        cells.append(fmt(r.get("total_rmse")))
        cells += [fmt(r.get(f"{s}_rmse")) for s in shown]
        cells += [extra_cell(k, r.get(k)) for k, _ in extra]
        rows.append(cells)
    out = [
        '<div class="lighting-compare-sweep" style="font-family:sans-serif;line-height:1.35;">',
        f'<div style="font-weight:bold;">sweep of {_e(result.scene)}: '
        f"{_e(' × '.join(fields))}, {len(records)} point(s)</div>",
        '<div style="font-size:85%;opacity:0.75;">RMSE (W m⁻² sr⁻¹) of the classic Phong '
        "image against R4 and of each attribution step</div>",
        _table(head, rows),
    ]
    if zero:
        out.append(
            f'<div style="font-size:80%;opacity:0.7;">0 at every point, left out: '
            f"{_e(', '.join(zero))}</div>"
        )
    out.append("</div>")
    return "".join(out)


def register_display() -> None:
    """Put the notebook face on the result types: ``_repr_html_`` (what
    Jupyter shows) and ``to_dataframe()`` of
    :class:`~compare.analysis.comparison.SceneComparison` and
    :class:`~compare.analysis.sweep.SweepResult`. Done when this module is
    imported (``compare.api`` and the pipeline import it), so that the
    analysis stage never imports the report stage."""
    SceneComparison._repr_html_ = comparison_html
    SceneComparison.to_dataframe = comparison_dataframe
    SweepResult._repr_html_ = sweep_html
    SweepResult.to_dataframe = sweep_dataframe


register_display()
