"""The HTML report: one page per scene, an index across scenes, summary tables.

The pages and tables of a report, from comparisons
(:class:`~compare.analysis.comparison.SceneComparison` values);
:func:`compare.pipeline.build_report` runs the comparisons and writes::

    out_dir/index.html            one row per scene: headline numbers, thumbnails
    out_dir/summary.csv|json|md   every metric of every variant of every scene, and
                                  the attribution of classic Phong's error
    out_dir/<scene>/index.html    the scene page (sections listed in SECTIONS)
    out_dir/<scene>/images/       <key>.exr (linear, metadata, moments) and
                                  <key>.png + <key>_ev<+-k>.png per render
    out_dir/<scene>/maps/         false-colour error maps with colour bars
    out_dir/<scene>/plots/        attribution bars, histograms, convergence
    out_dir/<scene>/comparison.json, scene.toml (a copy of the scene file)

:func:`render_scene_page` and :func:`render_index` write them from
comparisons computed anywhere.

Writing
-------
Every file goes through :mod:`compare.io.atomic`; :func:`render_scene_page`
builds a scene's folder in a hidden sibling and swaps it in whole. Running
the comparisons and writing a whole report folder (staging every scene,
the lock, the swap, then the index) is the pipeline's:
:func:`compare.pipeline.build_report`. This module only turns results into
pages and tables.

Numbers
-------
summary.csv and summary.json hold the floats :mod:`compare.analysis.metrics` returned,
unrounded (CSV: ``repr``; JSON: :func:`compare.analysis.metrics.to_jsonable`, so
non-finite values are the strings ``"inf"`` / ``"nan"``). summary.md and the
pages round to 4 significant digits for reading, through the one formatter
:mod:`compare.report.format`. Which metrics there are, their labels, units and
which value is best come from the registry :data:`compare.analysis.metrics.METRICS`.

Undefined metrics
-----------------
A metric with no value for a scene (the energy ratio where no light reaches
the camera) is a :class:`~compare.analysis.metrics.MetricResult` with value
None and a ``reason``. Pages and summary.md print a dash, with the reason as
the cell's title and in a note under the table; summary.csv leaves the cell
empty and lists ``key: reason`` in its ``undefined`` column; the JSON files
carry ``null`` and the reason. The page is written all the same.

Speed
-----
A page at ``preview`` costs well under half a second
(``benchmarks/bench_report.py`` measures it). The error maps are the
comparison's own when it carries them (``comparison.maps[variant][kind]``,
the arrays the FLIP and Delta E means came from), else computed once per
page; the charts are SVG written directly (:mod:`compare.report.svg`), the
error maps go pixel for pixel through the colour table, and no matplotlib
figure is drawn.
"""

from __future__ import annotations

import csv
import functools
import io
import json
import math
import re
import shutil
import time
from dataclasses import fields, is_dataclass
from datetime import datetime, timezone
from pathlib import Path

import jinja2
import numpy as np
from markupsafe import Markup

from compare import __version__
from compare.io.atomic import stage_dir, swap_in
from compare.io.images import atomic_write_text, write_exr, write_png
from compare.io.jsonable import to_jsonable
from compare.io.paths import safe_name
from compare.render.ladder import RUNGS
from compare.analysis.metrics import (
    LUMINANCE_WEIGHTS,
    METRICS as METRIC_REGISTRY,
    RELATIVE_ERROR_EPS,
    error_maps,
    luminance,
    metric_keys,
)
from compare.analysis.attribution import ALL_STEPS, STEPS, Attribution
from compare.analysis.comparison import AGREEMENT, REFERENCE
from compare.analysis.statistics import spp_for_noise
from compare.report.format import FILTERS, NO_VALUE, fmt, pct, signed, signed_pct
from compare.report.lights import light_rows
from compare.report.tables import ambient_sentence, as_sentence
from compare.report.plots import (
    attribution_bars,
    colour_bar,
    convergence_plot,
    error_histogram,
    false_colour_pixels,
)

__all__ = [
    "render_scene_page",
    "write_scene_folder",
    "render_index",
    "summary_rows",
    "summary_markdown",
    "scene_slug",
    "unique_slugs",
    "EV_OFFSETS",
    "SECTIONS",
    "METRICS",
    "CSV_METRICS",
    "ATTRIBUTION_COLUMNS",
    "ERROR_MAPS",
    "fmt",
    "pct",
    "signed",
]

#: Exposure offsets (stops, relative to the scene's exposure) of the pre-rendered PNGs.
EV_OFFSETS = (-2, -1, 0, 1, 2)

#: Section ids of a scene page, in order, with their titles.
SECTIONS = (
    ("scene", "Scene"),
    ("images", "Images"),
    ("compare", "Compare two images"),
    ("error-maps", "Error maps"),
    ("metrics", "Metrics"),
    ("attribution", "Attribution"),
    ("regions", "Regions"),
    ("ambient", "Fitted ambient"),
    ("validation", "Validation"),
    ("noise", "Reference noise"),
    ("histograms", "Histograms"),
    ("provenance", "Provenance"),
)

#: (key, label, unit, which value is best: lower / higher / one / zero) of the
#: page's and summary.md's metric tables, read from the registry.
METRICS = tuple((m.key, m.label, m.unit, m.better) for m in METRIC_REGISTRY.values() if m.table)

#: Columns of summary.csv taken from the metrics, in order (every registered metric).
CSV_METRICS = metric_keys()

#: (key, title, colour-bar label, floor of the colour scale's top)
ERROR_MAPS = (
    ("absolute", "absolute error", "|test − R4|, mean over RGB, W m⁻² sr⁻¹", None),
    (
        "relative",
        "relative error",
        f"|test − R4| / (R4 + {fmt(RELATIVE_ERROR_EPS)} W m⁻² sr⁻¹), mean over RGB",
        0.01,
    ),
    ("delta_e", "ΔE00", "ΔE00 (CIEDE2000) of the displayed images", 1.0),
    ("flip", "FLIP", "LDR-FLIP error of the displayed images", 0.01),
)

REGION_LABELS = {
    "all": "all compared pixels",
    "lit": "lit (visibility ≥ 0.98)",
    "penumbra": "penumbra",
    "umbra": "umbra (visibility ≤ 0.02)",
    "indirect": "indirect-dominated (R2 − R1 > R1)",
}


#: Why a rung repeats the one below, from the rung registry.
REPEAT_REASONS = {r.name: r.repeat_reason for r in RUNGS if r.repeats}

_TEMPLATES = Path(__file__).resolve().parent / "templates"


# ----------------------------------------------------------------------------
# Small helpers


def scene_slug(name: str) -> str:
    """A folder name for a scene: letters, digits, ``-`` and ``_`` only
    (:func:`compare.io.paths.safe_name`, the one rule for every output name)."""
    return safe_name(name)


def unique_slugs(names) -> list[str]:
    out, seen = [], set()
    for name in names:
        base = scene_slug(name)
        slug, k = base, 2
        while slug.lower() in seen or slug.lower() in ("index", "summary"):
            slug, k = f"{base}-{k}", k + 1
        seen.add(slug.lower())
        out.append(slug)
    return out


def _ev_name(offset: int) -> str:
    return "" if offset == 0 else f"_ev{offset:+d}"


def _resolve(comparison, key: str) -> str:
    """The key whose render ``key`` shares (follows ``same_as``)."""
    seen = set()
    while comparison.images[key].same_as and key not in seen:
        seen.add(key)
        key = comparison.images[key].same_as
    return key


def _short(value) -> str:
    """Compact text of a scene value (tuples, dicts, dataclasses)."""
    if is_dataclass(value) and not isinstance(value, type):
        inner = ", ".join(
            f"{f.name}={_short(getattr(value, f.name))}" for f in fields(value) if f.name != "type"
        )
        return f"{getattr(value, 'type', type(value).__name__)}({inner})"
    if isinstance(value, float):
        return fmt(value, 6)
    if isinstance(value, (list, tuple)):
        if value and all(isinstance(v, (tuple, list)) and len(v) == 2 for v in value):
            return "; ".join(f"{a} {_short(b)}" for a, b in value)
        return "(" + ", ".join(_short(v) for v in value) + ")"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {_short(v)}" for k, v in value.items()) + "}"
    return str(value)


def bsdf_text(value) -> str:
    """A Mitsuba BSDF (or texture) dict in words, one line: its type, then each
    parameter as ``name value``; an RGB as its triple, a nested plugin as
    ``type (its parameters)``, a matrix as its rows.

    >>> bsdf_text({"type": "plastic", "diffuse_reflectance": {"type": "rgb",
    ...     "value": [0.94, 0.271, 0.361]}, "int_ior": 1.9})
    'plastic: diffuse_reflectance (0.94, 0.271, 0.361), int_ior 1.9'
    """

    def word(v) -> str:
        if isinstance(v, dict):
            if v.get("type") == "rgb" and "value" in v:
                return _short(v["value"])
            inner = ", ".join(f"{k} {word(x)}" for k, x in v.items() if k != "type")
            return f"{v.get('type', 'object')} ({inner})" if inner else str(v.get("type"))
        if isinstance(v, (list, tuple)) and v and all(isinstance(r, (list, tuple)) for r in v):
            return "[" + "; ".join(" ".join(fmt(float(x), 4) for x in r) for r in v) + "]"
        if isinstance(v, float):
            return fmt(v, 6)
        return _short(v)

    if not isinstance(value, dict):
        return _short(value)
    inner = ", ".join(f"{k} {word(x)}" for k, x in value.items() if k != "type")
    return f"{value.get('type', 'bsdf')}: {inner}" if inner else str(value.get("type"))


def _paragraphs(text: str) -> list[str]:
    return [" ".join(p.split()) for p in re.split(r"\n\s*\n", text or "") if p.strip()]


def _first_sentence(text: str) -> str:
    first = (_paragraphs(text) or [""])[0]
    return re.split(r"(?<=[.!?])\s+(?=[A-Z])", first, maxsplit=1)[0]


@functools.lru_cache(maxsize=1)
def _environment():
    """The templates' Jinja environment (built once per process: compiling
    the templates costs more than rendering them)."""
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(_TEMPLATES)),
        autoescape=True,
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
    )
    env.filters.update(FILTERS)
    return env


@functools.lru_cache(maxsize=1)
def _assets() -> dict:
    """The inlined CSS and JS (read once per process; callers unpack a copy)."""
    css = (_TEMPLATES / "report.css").read_text(encoding="utf-8")
    js = (_TEMPLATES / "report.js").read_text(encoding="utf-8")
    if "</" in js or "</style" in css:
        raise RuntimeError("report.js / report.css must not contain '</' (inline in the page)")
    return {"css": Markup(css), "js": Markup(js)}


def _now() -> str:
    return datetime.now(timezone.utc).astimezone().strftime("%Y-%m-%d %H:%M:%S %Z")


# ----------------------------------------------------------------------------
# The scene page


def render_scene_page(
    comparison, scene_dir, *, index_href: str = "../index.html", log=None
) -> Path:
    """Write a scene's folder (page, images, maps, plots) and return its index.html.

    ``comparison``: a :class:`compare.analysis.comparison.SceneComparison`. The folder
    is built in a hidden sibling and swapped onto ``scene_dir`` only when
    complete (see the module doc), so ``scene_dir`` is at every moment either
    the old folder or the new one.
    """
    scene_dir = Path(scene_dir)
    tmp = stage_dir(scene_dir.parent, scene_dir.name)
    try:
        write_scene_folder(comparison, tmp, index_href=index_href, log=log or (lambda m: None))
        swap_in(tmp, scene_dir)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return scene_dir / "index.html"


def write_scene_folder(c, folder: Path, *, index_href: str, log) -> None:
    """Write the scene folder of comparison ``c`` into the (new, empty)
    ``folder``: images, error maps, plots, the scene file, comparison.json
    and, last, index.html. ``log(line)``: one line per part."""
    scene = c.scene
    for sub in ("images", "maps", "plots"):
        (folder / sub).mkdir(parents=True, exist_ok=True)
    say = lambda msg: log(f"[{scene.name}] {msg}")  # noqa: E731

    start = time.perf_counter()
    image_files = _write_images(c, folder)
    say(
        f"images: {len(image_files)} renders as EXR + {len(EV_OFFSETS)} PNG exposures "
        f"({time.perf_counter() - start:.2f} s)"
    )

    start = time.perf_counter()
    arrays, reused = comparison_maps(c)
    maps = _write_error_maps(c, folder, arrays)
    source = "the comparison's" if reused else "computed once"
    say(
        f"error maps: {sum(len(v['files']) for v in maps['variants'])} false-colour maps "
        f"({source}; {time.perf_counter() - start:.2f} s)"
    )

    start = time.perf_counter()
    plots = _write_plots(c, folder, arrays)
    say(f"plots: {len(plots)} SVG charts ({time.perf_counter() - start:.2f} s)")

    if scene.path and Path(scene.path).is_file():
        # the project's own file as scene.toml; an imported scene's source as source.xml / .obj
        name = "scene.toml" if scene.origin is None else "source" + Path(scene.path).suffix.lower()
        shutil.copyfile(scene.path, folder / name)
    atomic_write_text(
        folder / "comparison.json", json.dumps(comparison_json(c), indent=1, allow_nan=False) + "\n"
    )
    ctx = _scene_context(
        c,
        image_files,
        maps,
        plots,
        index_href=index_href,
        has_toml=(folder / "scene.toml").exists() or scene.origin is not None,
    )
    html = _environment().get_template("scene.html").render(**ctx, **_assets())
    atomic_write_text(folder / "index.html", html)
    say("page written")


def _exr_metadata(c, entry) -> dict:
    r = entry.render
    p = c.provenance
    return to_jsonable(
        {
            "scene": c.scene.name,
            "scene_file": str(c.scene.path),
            "scene_hash": c.scene.source_hash,
            "image": entry.key,
            "label": entry.label,
            "kind": entry.kind,
            "description": entry.description,
            "renderer": r.settings.get("renderer", "?"),
            "settings": r.settings,
            "spp": r.spp,
            "seed": r.seed,
            "seconds": r.seconds,
            "quality": c.quality.name,
            "width": c.scene.camera.width,
            "height": c.scene.camera.height,
            "display_exposure": c.exposure,
            "units": "radiance, W m^-2 sr^-1, linear Rec.709 RGB",
            "versions": {k: p.get(k) for k in ("lighting-compare", "mitsuba", "drjit", "numpy")},
            "variant": p.get("variant"),
        }
    )


def _write_images(c, folder: Path) -> dict:
    """EXR + PNGs per distinct render; returns {key: {"exr", "png": {offset: path}}}."""
    out = {}
    for key, entry in c.images.items():
        if entry.same_as:
            continue
        exr = f"images/{key}.exr"
        write_exr(
            folder / exr,
            entry.render.image,
            layers=entry.render.layers(),
            metadata=_exr_metadata(c, entry),
        )
        pngs = {}
        for off in EV_OFFSETS:
            name = f"images/{key}{_ev_name(off)}.png"
            write_png(folder / name, entry.render.image, exposure=c.exposure + off)
            pngs[off] = name
        out[key] = {"exr": exr, "png": pngs}
    return out


def _map_vmax(values: list[np.ndarray], floor: float | None) -> tuple[float, bool]:
    """Top of a colour scale: 99th percentile over all variants, at least ``floor``."""
    pooled = np.concatenate([v[np.isfinite(v)] for v in values]) if values else np.zeros(0)
    top = float(np.quantile(pooled, 0.99)) if pooled.size else 0.0
    floored = floor is not None and top < floor
    if floored:
        top = floor
    if not top > 0:
        top = float(pooled.max()) if pooled.size and pooled.max() > 0 else 1.0
    return top, floored


def comparison_maps(c) -> tuple[dict, bool]:
    """The per-pixel error maps of every Phong variant against R4, and whether
    they came from the comparison.

    Returns ``({variant: {kind: array (H, W) float64}}, reused)`` with the
    kinds of :func:`compare.analysis.metrics.error_maps` (absolute, relative,
    delta_e, flip) at the comparison's exposure. When the comparison carries
    ``maps`` (the arrays its metrics were computed from:
    ``compute_all(..., return_maps=True)``) they are used as they are;
    otherwise each variant's maps are computed here, once per page.
    """
    variants = [k for k, e in c.images.items() if e.kind == "variant"]
    own = getattr(c, "maps", None) or {}
    kinds = [k for k, _, _, _ in ERROR_MAPS]
    if variants and all(v in own and all(k in own[v] for k in kinds) for v in variants):
        return {v: own[v] for v in variants}, True
    ref = c.reference
    return {
        v: own[v]
        if v in own and all(k in own[v] for k in kinds)
        else error_maps(ref, c.image(v), exposure=c.exposure)
        for v in variants
    }, False


def _write_error_maps(c, folder: Path, maps: dict) -> dict:
    ref = c.reference
    variants = [k for k, e in c.images.items() if e.kind == "variant"]
    abs_floor = (
        0.01 * float(np.quantile(luminance(ref.astype(np.float64))[c.mask], 0.99))
        if c.mask.any()
        else None
    )
    scales = {}
    for kind, _, _, floor in ERROR_MAPS:
        fl = abs_floor if kind == "absolute" else floor
        scales[kind] = _map_vmax([maps[v][kind][c.mask] for v in variants], fl)
    # One colour bar per kind (the scale is shared by every variant), and each
    # map drawn pixel for pixel through the colour table: no figure per map.
    bars = {}
    for kind, _title, label, _ in ERROR_MAPS:
        vmax, _floored = scales[kind]
        over = any(bool((maps[v][kind][c.mask] > vmax).any()) for v in variants)
        bars[kind] = f"maps/bar_{kind}.svg"
        colour_bar(folder / bars[kind], label=label, vmax=vmax, extend="max" if over else "neither")
    rows = []
    for v in variants:
        files = []
        for kind, title, _label, _ in ERROR_MAPS:
            vmax, floored = scales[kind]
            name = f"maps/{v}_{kind}.png"
            false_colour_pixels(maps[v][kind], folder / name, vmax=vmax, mask=c.mask)
            mean = float(np.mean(maps[v][kind][c.mask])) if c.mask.any() else float("nan")
            files.append(
                {"kind": kind, "title": title, "file": name, "bar": bars[kind], "mean": mean}
            )
        rows.append({"key": v, "label": c.images[v].label, "files": files})
    return {
        "variants": rows,
        "scales": [
            {"kind": k, "title": t, "vmax": scales[k][0], "floored": scales[k][1]}
            for k, t, _, _ in ERROR_MAPS
        ],
    }


def _write_plots(c, folder: Path, maps: dict) -> dict:
    ref = c.reference.astype(np.float64)
    variants = [k for k, e in c.images.items() if e.kind == "variant"]
    labels = {k: c.images[k].label for k in variants}
    out = {}
    out["attribution"] = "plots/attribution.svg"
    attribution_bars(c.attribution, folder / out["attribution"])
    y_ref = luminance(ref)
    signed_err = {labels[k]: luminance(c.image(k).astype(np.float64)) - y_ref for k in variants}
    out["histogram_luminance"] = "plots/histogram_luminance.svg"
    error_histogram(
        signed_err,
        folder / out["histogram_luminance"],
        mask=c.mask,
        symmetric=True,
        xlabel="signed luminance error, test − R4, W m⁻² sr⁻¹",
        title="Per-pixel signed luminance error",
    )
    de = {labels[k]: maps[k]["delta_e"] for k in variants}
    out["histogram_delta_e"] = "plots/histogram_delta_e.svg"
    error_histogram(
        de,
        folder / out["histogram_delta_e"],
        mask=c.mask,
        xlabel="ΔE00 (CIEDE2000) of the displayed images",
        title="Per-pixel colour difference",
    )
    if c.noise:
        out["convergence"] = "plots/convergence.svg"
        convergence_plot(
            c.noise,
            c.images[c.reference_key].render.spp,
            folder / out["convergence"],
            labels=labels,
        )
    return out


def _best(values: list, rule: str):
    vals = [(i, v) for i, v in enumerate(values) if v is not None and math.isfinite(v)]
    if len(vals) < 2 or len({v for _, v in vals}) == 1:
        return None  # nothing to choose between: no variant is marked best
    score = {
        "lower": lambda v: v,
        "higher": lambda v: -v,
        "one": lambda v: abs(v - 1.0),
        "zero": lambda v: abs(v),
    }[rule]
    return min(vals, key=lambda iv: score(iv[1]))[0]


def _undefined_notes():
    """Numbered notes for undefined values: ``note(label, result)`` -> its number."""
    notes: list[dict] = []

    def note(label: str, result) -> int:
        for n in notes:
            if n["reason"] == result.reason and n["label"] == label:
                return n["n"]
        notes.append({"n": len(notes) + 1, "label": label, "reason": result.reason})
        return len(notes)

    return notes, note


def _metrics_table(c) -> dict:
    """Rows of the page's metric table (registry order, ``table`` metrics), each
    cell ``{"value", "best", "ci", "reason", "note"}``; an undefined value has
    value None, its reason and the number of its note in ``"undefined"``."""
    variants = [k for k, e in c.images.items() if e.kind == "variant" and k in c.metrics]
    undefined, note = _undefined_notes()
    rows = []
    for key, label, unit, better in METRICS:
        results = [c.metrics[v].get(key) for v in variants]
        values = [None if r is None else r.value for r in results]
        best = _best(values, better)
        cells = []
        for i, v in enumerate(variants):
            ci = c.intervals.get(v, {}).get(key)
            r = results[i]
            why = r.reason if r is not None and r.value is None else None
            cells.append(
                {
                    "value": values[i],
                    "best": i == best,
                    "ci": (ci.low, ci.high) if ci is not None and key == "rmse" else None,
                    "reason": why,
                    "note": note(label, r) if why else None,
                }
            )
        rows.append({"key": key, "label": label, "unit": unit, "better": better, "cells": cells})
    first = c.metrics[variants[0]] if variants else {}

    def param(metric, *path):
        d = first.get(metric).params if metric in first else {}
        for p in path:
            d = d.get(p, {}) if isinstance(d, dict) else {}
        return None if d == {} else d

    notes = {
        "exposure": c.exposure,
        "pixels": param("rmse", "pixels"),
        "eps": param("relative_mse", "eps"),
        "flip_ppd": param("flip", "flip", "ppd"),
        "flip_tonemapper": param("hdr_flip", "flip", "tonemapper"),
        "hdr_start": param("hdr_flip", "flip", "startExposure"),
        "hdr_stop": param("hdr_flip", "flip", "stopExposure"),
        "lab_white": param("delta_e_mean", "illuminant"),
        "lab_white_xy": param("delta_e_mean", "illuminant_xy"),
        "ssim_win": param("ssim", "win_size"),
        "ssim_gaussian": param("ssim", "gaussian_weights"),
        "luminance": list(LUMINANCE_WEIGHTS),
        "ci_method": (
            c.intervals.get(variants[0], {}).get("rmse").method
            if variants and "rmse" in c.intervals.get(variants[0], {})
            else None
        ),
    }
    return {
        "variants": [{"key": v, "label": c.images[v].label} for v in variants],
        "rows": rows,
        "notes": notes,
        "undefined": undefined,
    }


def _noise_rows(c) -> list:
    spp = c.images[c.reference_key].render.spp
    rows = []
    for v, n in c.noise.items():
        deb = n["debiased_mse_luminance"]
        need = None
        if deb is not None and deb > 0 and n["noise_luminance"] >= 0:
            need = spp_for_noise(0.05, deb, spp, n["noise_luminance"], kind="variance")
        rows.append(
            {
                "key": v,
                "label": c.images[v].label,
                "mse": n["mse_luminance"],
                "noise": n["noise_luminance"],
                "debiased": deb,
                "share": n["noise_share"],
                "spp_5": need,
            }
        )
    return rows


def _image_cards(c, files) -> dict:
    groups = {"variant": [], "rung": []}
    for key, e in c.images.items():
        card = {
            "key": key,
            "label": e.label,
            "description": e.description,
            "kind": e.kind,
            "spp": e.render.spp,
            "seed": e.render.seed,
            "seconds": e.render.seconds,
            "same_as": e.same_as,
            "reason": REPEAT_REASONS.get(key, "") if e.same_as else "",
        }
        if not e.same_as:
            card.update(png=files[key]["png"][0], exr=files[key]["exr"])
        groups[e.kind].append(card)
    for key, why in c.skipped.items():
        groups["variant"].append(
            {
                "key": key,
                "label": key,
                "description": "",
                "kind": "variant",
                "skipped": why,
                "same_as": None,
            }
        )
    return groups


#: The words for an imported scene's source format.
ORIGIN_FORMATS = {"xml": "Mitsuba 3 XML", "obj": "OBJ + MTL"}


def _origin(scene) -> dict | None:
    """Where an imported scene came from and its mapping table (None for TOML):
    ``{"format", "file", "copy", "rows": [{source, became, status, note}]}``,
    places given relative to the source file's folder."""
    if scene.origin is None:
        return None
    result = scene.origin
    base = f"{Path(result.source).resolve().parent}/"
    rows = [
        {
            "source": r.source.replace(base, ""),
            "became": r.became,
            "status": r.status,
            "note": r.note.replace(base, ""),
        }
        for r in result.rows
    ]
    return {
        "format": ORIGIN_FORMATS.get(result.format, result.format),
        "file": str(scene.path),
        "copy_name": "source" + Path(scene.path).suffix.lower(),
        "rows": rows,
        "counts": {
            k: sum(r["status"] == k for r in rows) for k in ("exact", "approximated", "dropped")
        },
    }


def _scene_context(c, files, maps, plots, *, index_href, has_toml) -> dict:
    s = c.scene
    cam = s.camera
    ref_spp = c.images[c.reference_key].render.spp
    image_data = {
        "offsets": list(EV_OFFSETS),
        "exposure": c.exposure,
        "images": {
            k: {"label": c.images[k].label, "png": {str(o): p for o, p in v["png"].items()}}
            for k, v in files.items()
        },
    }
    choices = [{"key": k, "label": c.images[k].label, "kind": c.images[k].kind} for k in files]
    materials = [
        {
            "name": m.name,
            "kd": (
                f"{m.kd_texture['texture']} texture, mean {_short(m.kd)}"
                if m.textured
                else _short(m.kd)
            ),
            "ks": _short(m.ks),
            "ka": _short(m.ka),
            "n": m.shininess,
            "physical": bsdf_text(m.physical) if m.physical else "—",
            "kt": (f"{fmt(m.transmission)}, ior {fmt(m.ior)}" if m.transparent else "—"),
        }
        for m in s.materials.values()
    ]
    lights = light_rows(s.lights)
    v = c.validation
    fa = c.fitted_ambient
    a = c.attribution
    prov = dict(c.provenance)
    cached = prov.pop("cached_rungs", [])
    renders = [
        {
            "key": k,
            "label": e.label,
            "renderer": e.render.settings.get("renderer", "?"),
            "how": _short(
                {
                    k2: v2
                    for k2, v2 in e.render.settings.items()
                    if k2 not in ("renderer", "variant", "materials_table")
                }
            ),
            "spp": e.render.spp,
            "seed": e.render.seed,
            "seconds": e.render.seconds,
            "cached": k in cached,
        }
        for k, e in c.images.items()
        if not e.same_as
    ]
    return {
        "sections": SECTIONS,
        "index_href": index_href,
        "generated": _now(),
        "version": __version__,
        "scene": s,
        "description": _paragraphs(s.description),
        "quality": c.quality,
        "camera": cam,
        "exposure": c.exposure,
        "exposure_rule": c.exposure_rule,
        "compared_pixels": int(np.count_nonzero(c.mask)),
        "total_pixels": int(c.mask.size),
        "ref_spp": ref_spp,
        "materials": materials,
        "lights": lights,
        "warnings": list(s.warnings),
        "approximations": [str(a) for a in s.approximations],
        "origin": _origin(s),
        "patches": [
            dict(r, rgb_R3=_short(tuple(r["rgb_R3"])), rgb_R4=_short(tuple(r["rgb_R4"])))
            for r in getattr(c, "patches", [])
        ],
        "patches_mean": (
            sum(r["delta_e"] for r in c.patches) / len(c.patches)
            if getattr(c, "patches", None)
            else None
        ),
        "has_toml": has_toml,
        "cards": _image_cards(c, files),
        "image_data": image_data,
        "choices": choices,
        "default_a": "classic" if "classic" in files else choices[0]["key"],
        "default_b": _resolve(c, c.reference_key),
        "aspect": cam.width / cam.height,
        "ev_offsets": EV_OFFSETS,
        "maps": maps,
        "metrics": _metrics_table(c),
        "attribution": a,
        "criterion": a.criterion,
        "no_largest_reason": _no_largest_reason(c),
        "cancellations": [as_sentence(x.sentence()) for x in a.cancellations],
        "ambient_sentence": ambient_sentence(a),
        "total_share": _total_share(a),
        "total_energy_share": (1.0 if any(st.energy_share is not None for st in a.steps) else None),
        "indirect_rmse": next((st.rmse for st in a.steps if st.key == "indirect"), None),
        "regions": c.regions,
        "region_labels": REGION_LABELS,
        "step_keys": [st.key for st in a.steps],
        "step_labels": {st.key: st.label for st in a.steps},
        "fitted": fa,
        "validation": v,
        "skipped": c.skipped,
        "noise_rows": _noise_rows(c),
        "plots": plots,
        "provenance": prov,
        "cached_rungs": cached,
        "renders": renders,
        "timings": c.timings,
        "headline": c.headline(),
        "headline_reasons": _reasons(c),
        "reference": c.reference_key,
        "external_attributions": [
            {
                "key": key,
                "label": c.images[key].label,
                "attribution": a,
                "largest": a.largest().label if a.largest() else "none beyond noise",
            }
            for key, a in c.external_attributions.items()
        ],
    }


def _no_largest_reason(c) -> str | None:
    """Why the headline names no largest effect (None when it names one)."""
    if c.headline().get("largest_step_reduction") is not None:
        return None
    if c.agrees():
        return (
            "classic Phong agrees with R4 to float precision: the total RMSE is at most "
            f"{fmt(AGREEMENT)} times the reference's mean luminance"
        )
    return "no step beyond noise would cut the total MSE if modelled alone"


def _total_share(a) -> float | None:
    """The total's share of the error: 1 (the steps' shares sum to it), or
    None when the shares are undefined (the total error is 0)."""
    return 1.0 if any(st.share is not None for st in a.steps) else None


def _reasons(c, variant: str = "classic") -> dict:
    """``{metric key: reason}`` of a variant's undefined metrics (the headline's)."""
    return {
        k: r.reason for k, r in c.metrics.get(variant, {}).items() if getattr(r, "reason", None)
    }


# ----------------------------------------------------------------------------
# Per-scene JSON and the summaries


def comparison_json(c) -> dict:
    """Everything numeric about one comparison, JSON-able (no images)."""
    return to_jsonable(
        {
            "scene": c.scene.name,
            "description": c.scene.description,
            "scene_file": str(c.scene.path),
            "quality": c.quality.name,
            "exposure": c.exposure,
            "width": c.scene.camera.width,
            "height": c.scene.camera.height,
            "spp": c.images[c.reference_key].render.spp,
            "seed": c.images[c.reference_key].render.seed,
            "reference": c.reference_key,
            "headline": c.headline(),
            "metrics": c.metrics,
            "intervals": c.intervals,
            "noise": c.noise,
            "attribution": c.attribution,
            "external_attributions": c.external_attributions,
            "regions": c.regions,
            "fitted_ambient": c.fitted_ambient,
            "patches": getattr(c, "patches", []),
            "validation": c.validation,
            "skipped": c.skipped,
            "provenance": c.provenance,
            "timings": c.timings,
            "images": {
                k: {
                    "label": e.label,
                    "kind": e.kind,
                    "same_as": e.same_as,
                    "spp": e.render.spp,
                    "seed": e.render.seed,
                    "seconds": e.render.seconds,
                    "settings": to_jsonable(e.render.settings),
                }
                for k, e in c.images.items()
            },
        }
    )


#: The attribution's columns of summary.csv / summary.json, after the metrics:
#: the headline's largest effect (:attr:`Attribution.criterion`), then per
#: step of the registry its signed share of the error and its error if modelled
#: (the import step's only filled for an imported file rendered as written, RF).
ATTRIBUTION_COLUMNS = (
    "largest_step",
    "largest_step_share_of_error",
    "largest_step_reduction",
) + tuple(f"{spec.key}_{k}" for spec in ALL_STEPS for k in ("share_of_error", "error_if_modelled"))


def _attribution_columns(c) -> dict:
    """The :data:`ATTRIBUTION_COLUMNS` of a comparison: the attribution of the
    classic Phong image's error e = P - R4 (dimensionless fractions).
    ``<step>_share_of_error``: the signed projection <d, e> / <e, e> (the
    steps' shares sum to 1); ``<step>_error_if_modelled``: MSE(e - d) / MSE(e);
    ``largest_step_reduction``: 1 - the largest step's error if modelled. None
    where undefined (the total error is 0, or no largest effect)."""
    h = c.headline()
    out = {
        "largest_step": h.get("largest_step"),
        "largest_step_share_of_error": h.get("largest_step_share"),
        "largest_step_reduction": h.get("largest_step_reduction"),
    }
    steps = {st.key: st for st in c.attribution.steps}
    for spec in ALL_STEPS:
        st = steps.get(spec.key)
        out[f"{spec.key}_share_of_error"] = None if st is None else st.share
        out[f"{spec.key}_error_if_modelled"] = None if st is None else st.error_if_modelled
    return out


def summary_rows(comparisons, slugs=None) -> list[dict]:
    """One dict per (scene, variant): identity columns, then every metric's float.

    Values are the :class:`compare.analysis.metrics.MetricResult` values themselves
    (``rmse_ci_low`` / ``rmse_ci_high``: the RMSE interval's ends; None where
    a metric is absent or undefined). Then the :data:`ATTRIBUTION_COLUMNS`,
    filled on the classic variant's row only (the attribution splits the
    classic Phong image's error; None on the other variants' rows).
    ``undefined``: ``{key: reason}`` of the row's undefined metrics (empty
    when all are defined; in the CSV one ``key: reason; ...`` cell).
    """
    slugs = slugs or unique_slugs(c.scene.name for c in comparisons)
    rows = []
    for c, slug in zip(comparisons, slugs):
        ref = c.images[c.reference_key].render
        valid = None if c.validation is None else ("pass" if c.validation.passed else "FAIL")
        attribution = _attribution_columns(c)
        for v, m in c.metrics.items():
            row = {
                "scene": c.scene.name,
                "slug": slug,
                "variant": v,
                "label": c.images[v].label,
                "quality": c.quality.name,
                "width": c.scene.camera.width,
                "height": c.scene.camera.height,
                "spp": ref.spp,
                "seed": ref.seed,
                "exposure": c.exposure,
            }
            for key in CSV_METRICS:
                row[key] = m[key].value if key in m else None
            ci = c.intervals.get(v, {}).get("rmse")
            row["rmse_ci_low"] = ci.low if ci is not None else None
            row["rmse_ci_high"] = ci.high if ci is not None else None
            row["noise_share_luminance"] = c.noise.get(v, {}).get("noise_share")
            row.update(attribution if v == "classic" else dict.fromkeys(attribution))
            row["validation"] = valid
            row["undefined"] = {k: r.reason for k, r in m.items() if getattr(r, "reason", None)}
            rows.append(row)
    return rows


def _csv_text(rows) -> str:
    buf = io.StringIO()
    if not rows:
        return ""
    w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow(
            {
                k: (
                    ""
                    if v is None
                    else repr(v)
                    if isinstance(v, float)
                    else "; ".join(f"{a}: {b}" for a, b in v.items())
                    if isinstance(v, dict)
                    else v
                )
                for k, v in r.items()
            }
        )
    return buf.getvalue()


def _md_cell(x) -> str:
    text = fmt(x) if not isinstance(x, str) else x
    # Escape what would break the table or turn into HTML / emphasis; "_" inside
    # words is plain text in CommonMark, so snake_case names stay readable.
    return re.sub(r"([|<>*`\\])", r"\\\1", text)


def summary_markdown(comparisons, slugs=None) -> str:
    """Markdown tables (metrics of every variant vs R4; attribution) ready to paste."""
    lines = []
    q = sorted({c.quality.name for c in comparisons})
    lines.append("## Phong variants against the physical reference (R4)")
    lines.append("")
    lines.append(
        f"Quality: {', '.join(q)}. Radiance metrics in W m⁻² sr⁻¹; "
        "display metrics (PSNR, SSIM, ΔE00, FLIP) after each scene's exposure and "
        "sRGB encoding. Values rounded to 4 significant digits; full precision in "
        "summary.csv / summary.json."
    )
    lines.append("")
    keys = [k for k, _, _, _ in METRICS]
    head = ["scene", "variant"]
    for k in keys:
        head.append(METRIC_REGISTRY[k].short)
        if k == "rmse":
            head.append("RMSE 95 % CI")
    lines.append("| " + " | ".join(_md_cell(h) for h in head) + " |")
    lines.append("|" + "|".join([":---", ":---"] + ["---:"] * (len(head) - 2)) + "|")
    notes: list[str] = []
    for r in summary_rows(comparisons, slugs):
        cells = [_md_cell(r["scene"]), _md_cell(r["label"])]
        for k in keys:
            why = r["undefined"].get(k)
            if why:
                text = f"{METRIC_REGISTRY[k].label}: {why}"
                if text not in notes:
                    notes.append(text)
                cells.append(f"{NO_VALUE} [{notes.index(text) + 1}]")
            else:
                cells.append(_md_cell(r[k]))
            if k == "rmse":
                cells.append(
                    NO_VALUE
                    if r["rmse_ci_low"] is None
                    else _md_cell(f"[{fmt(r['rmse_ci_low'])}, {fmt(r['rmse_ci_high'])}]")
                )
        lines.append("| " + " | ".join(cells) + " |")
    if notes:
        lines.append("")
        lines += [f"[{i}] undefined: {_md_cell(t)}  " for i, t in enumerate(notes, start=1)]
    lines.append("")
    lines += _attribution_markdown(comparisons)
    return "\n".join(lines)


def _attribution_markdown(comparisons) -> list[str]:
    """summary.md's attribution part: per scene, each step's signed share of
    the error (they add up to +100 %) and its error if modelled, the
    headline's largest effect with its criterion, and the cancelling pairs."""
    lines = ["## Attribution of the classic Phong error e = P − R4: share of the error", ""]
    if not comparisons:
        return lines + [""]
    lines.append(
        "Share of the error: each step d's signed projection ⟨d, e⟩ / ⟨e, e⟩ on the "
        "total error, over the compared pixels and channels; the steps' shares add up "
        "to +100 %, and a negative share cancels part of the other steps' error. "
        "Error if modelled: MSE(e − d) / MSE(e), the total MSE left, relative to "
        f"today's, if Phong modelled that one effect. Largest effect: {Attribution.criterion}."
    )
    lines.append("")
    present = {st.key for c in comparisons for st in c.attribution.steps}
    steps = [spec for spec in ALL_STEPS if spec in STEPS or spec.key in present]
    labels = [f"{spec.label} ({spec.definition})" for spec in steps]

    def table(head, rows):
        out = ["| " + " | ".join(_md_cell(h) for h in head) + " |"]
        out.append("|" + "|".join([":---"] + ["---:"] * (len(head) - 1)) + "|")
        out += ["| " + " | ".join(cells) + " |" for cells in rows]
        return out

    def cell(by_key, key, attr, f):
        st = by_key.get(key)
        return _md_cell(f(None if st is None else getattr(st, attr)))

    share_rows, left_rows = [], []
    for c in comparisons:
        by_key = {st.key: st for st in c.attribution.steps}
        h = c.headline()
        share_rows.append(
            [_md_cell(c.scene.name), _md_cell(c.attribution.total_rmse)]
            + [cell(by_key, spec.key, "share", signed_pct) for spec in steps]
        )
        left_rows.append(
            [
                _md_cell(c.scene.name),
                _md_cell(h["largest_step"]),
                _md_cell(pct(h.get("largest_step_reduction"))),
            ]
            + [cell(by_key, spec.key, "error_if_modelled", pct) for spec in steps]
        )
    lines += table(["scene", "total RMSE"] + labels, share_rows)
    lines += ["", "Error if modelled, MSE(e − d) / MSE(e):", ""]
    lines += table(["scene", "largest effect", "cuts the total MSE by"] + labels, left_rows)
    notes = []
    for c in comparisons:
        a = c.attribution
        said = [as_sentence(x.sentence()) for x in a.cancellations]
        if a.ambient_recovers is None:
            said.append(ambient_sentence(a))
        notes += [f"- {_md_cell(c.scene.name)}: {_md_cell(text)}" for text in said]
    if notes:
        lines += ["", "Cancelling steps and undefined fractions:", ""] + notes
    lines.append("")
    return lines


def summary_json(comparisons, slugs=None) -> dict:
    slugs = slugs or unique_slugs(c.scene.name for c in comparisons)
    return to_jsonable(
        {
            "generated": _now(),
            "lighting-compare": __version__,
            "reference": ", ".join(sorted({c.reference_key for c in comparisons}) or [REFERENCE]),
            "attribution_criterion": Attribution.criterion,
            "rows": summary_rows(comparisons, slugs),
            "scenes": [
                dict(comparison_json(c), slug=slug, page=f"{slug}/index.html")
                for c, slug in zip(comparisons, slugs)
            ],
        }
    )


def render_index(comparisons, out_dir, *, slugs=None, build_seconds: float | None = None) -> Path:
    """Write summary.csv / .json / .md and then index.html into ``out_dir``; return index.html.

    ``comparisons``: the scenes, in order; ``slugs``: their folder names
    (default: :func:`scene_slug` of each scene's name, made unique). Every
    scene's page ``out_dir/<slug>/index.html`` must exist already (write it
    with :func:`render_scene_page`): the index never links to a missing page.
    """
    out = Path(out_dir)
    comparisons = list(comparisons)
    slugs = list(slugs) if slugs is not None else unique_slugs(c.scene.name for c in comparisons)
    missing = [s for s in slugs if not (out / s / "index.html").is_file()]
    if missing:
        raise FileNotFoundError(
            f"scene pages missing in {out}: {', '.join(missing)} "
            "(write them with render_scene_page first)"
        )
    atomic_write_text(out / "summary.csv", _csv_text(summary_rows(comparisons, slugs)))
    atomic_write_text(
        out / "summary.json",
        json.dumps(summary_json(comparisons, slugs), indent=1, allow_nan=False) + "\n",
    )
    atomic_write_text(out / "summary.md", summary_markdown(comparisons, slugs))
    rows = []
    for c, slug in zip(comparisons, slugs):
        h = c.headline()
        rows.append(
            {
                "slug": slug,
                "name": c.scene.name,
                "summary": _first_sentence(c.scene.description),
                "description": " ".join(_paragraphs(c.scene.description)),
                "headline": h,
                "width": c.scene.camera.width,
                "height": c.scene.camera.height,
                "spp": c.images[c.reference_key].render.spp,
                "thumb_ref": f"{slug}/images/{_resolve(c, c.reference_key)}.png",
                "thumb_phong": f"{slug}/images/classic.png" if "classic" in c.images else None,
                "seconds": c.timings.get("total"),
                "reasons": _reasons(c),
            }
        )
    prov = comparisons[0].provenance if comparisons else {}
    html = (
        _environment()
        .get_template("index.html")
        .render(
            rows=rows,
            generated=_now(),
            version=__version__,
            provenance=prov,
            qualities=sorted({c.quality.name for c in comparisons}),
            build_seconds=build_seconds,
            criterion=Attribution.criterion,
            **_assets(),
        )
    )
    return atomic_write_text(out / "index.html", html)
