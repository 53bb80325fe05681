"""Plain-text tables for the terminal (``diff``, ``compare``): what pbrt's
``imgtool diff`` or tev's statistics show, with the settings beside the
numbers. Pure formatting of results computed elsewhere.

Metric names, labels and units come from the registry
(:data:`compare.analysis.metrics.METRICS`); numbers from the one formatter
(:mod:`compare.report.format`). An undefined metric prints a dash, and the
reason follows the table as a numbered note (``[1] energy_ratio: ...``).
"""

from __future__ import annotations

from compare.analysis.attribution import AMBIENT_STANDS_FOR
from compare.analysis.metrics import METRICS, metric
from compare.analysis.sweep import step_keys
from compare.report.format import NO_VALUE, fmt, pct, signed, signed_pct

__all__ = [
    "metrics_table",
    "variants_table",
    "attribution_table",
    "regions_table",
    "ambient_table",
    "ambient_sentence",
    "as_sentence",
    "comparison_text",
    "format_sweep",
    "fmt",
    "VARIANT_COLUMNS",
]

#: The metrics of :func:`variants_table`, one column each (keys of the registry).
VARIANT_COLUMNS = ("rmse", "bias", "energy_ratio", "psnr", "ssim", "delta_e_mean", "flip")


class _Notes:
    """Numbered footnotes for undefined values: ``cell(result)`` -> "— [1]"."""

    def __init__(self):
        self.reasons: list[str] = []

    def cell(self, result, digits: int = 4) -> str:
        if result is None:
            return NO_VALUE
        if result.value is None:
            reason = f"{result.name}: {result.reason}"
            if reason not in self.reasons:
                self.reasons.append(reason)
            return f"{NO_VALUE} [{self.reasons.index(reason) + 1}]"
        return fmt(result.value, digits)

    def lines(self) -> list[str]:
        return [f"[{i}] undefined: {r}" for i, r in enumerate(self.reasons, start=1)]


def _param_note(result) -> str:
    """The settings a value depends on, in a few words."""
    p = result.params
    bits = [f"{k}={p[k]}" for k in ("exposure", "eps", "win_size", "illuminant") if k in p]
    if isinstance(p.get("flip"), dict):
        f = p["flip"]
        bits.append(f"ppd={fmt(f['ppd'])}")
        if p.get("mode") == "HDR":
            bits.append(
                f"exposures [{fmt(f['startExposure'], 3)}, {fmt(f['stopExposure'], 3)}] "
                f"x{int(f['numExposures'])}"
            )
    if result.name == "energy_ratio" and "luminance_weights" in p:
        bits.append("Y = " + " ".join(fmt(w, 6) for w in p["luminance_weights"]))
    return ", ".join(bits)


def metrics_table(results: dict, intervals: dict | None = None) -> str:
    """One row per metric: label, value, 95 % CI (where given), unit, parameters.

    ``results``: ``{key: MetricResult}`` as :func:`compare.analysis.metrics.compute_all`
    returns; ``intervals``: ``{key: Interval}`` (statistics). Labels and units
    from the registry; keys it does not know print as themselves.
    """
    intervals = intervals or {}
    notes = _Notes()
    lines = [f"{'metric':<26} {'value':>12} {'95% CI':>25}  {'unit':<16} parameters"]
    lines.append("-" * len(lines[0]))
    for name, res in results.items():
        spec = METRICS.get(name)
        label, unit = (spec.label, spec.unit) if spec else (name, "")
        ci = intervals.get(name)
        ci_text = f"[{fmt(ci.low)}, {fmt(ci.high)}]" if ci is not None else ""
        lines.append(
            f"{label:<26} {notes.cell(res):>12} {ci_text:>25}  {unit:<16} "
            f"{_param_note(res)}".rstrip()
        )
    return "\n".join(lines + notes.lines())


def variants_table(comparison) -> str:
    """Every Phong variant against the reference (R4, or RF: an imported file
    as written): the :data:`VARIANT_COLUMNS` metrics side by side."""
    notes = _Notes()
    ref = getattr(comparison, "reference_key", "R4")
    head = f"{'variant vs ' + ref:<30}" + "".join(f"{metric(k).short:>14}" for k in VARIANT_COLUMNS)
    lines = [head, "-" * len(head)]
    for key, results in comparison.metrics.items():
        label = comparison.images[key].label
        lines.append(
            f"{label:<30}" + "".join(f"{notes.cell(results.get(k)):>14}" for k in VARIANT_COLUMNS)
        )
    for key, why in comparison.skipped.items():
        lines.append(f"{key:<30} skipped: {why}")
    return "\n".join(lines + notes.lines())


def as_sentence(text: str) -> str:
    """``text`` as a sentence: its first letter upper case (the rest as it is,
    so "RMSE" stays), a full stop at the end (a cancellation's words on the
    page, in summary.md, the notebook and the terminal)."""
    text = text.strip()
    if not text:
        return text
    return text[0].upper() + text[1:] + ("" if text.endswith(".") else ".")


def ambient_sentence(attribution) -> str:
    """What the ambient term puts back, in one sentence (page, summary.md,
    notebook, terminal): ``ambient_recovers`` of the energy that Phong misses
    in the steps the ambient term stands for
    (:data:`~compare.analysis.attribution.AMBIENT_STANDS_FOR`), or why that
    fraction is undefined (``ambient_recovers_reason``)."""
    a = attribution
    labels = {st.key: st.label for st in a.steps}
    words = ", ".join(labels[k] for k in AMBIENT_STANDS_FOR if k in labels)
    what = f"the energy that Phong misses in the steps it stands for ({words})"
    if a.ambient_recovers is not None:
        return f"The ambient term puts back {pct(a.ambient_recovers)} of {what}."
    reason = a.ambient_recovers_reason or "no reason given"
    return f"What the ambient term puts back of {what} is undefined: {reason}."


def attribution_table(attribution, headline: dict | None = None) -> str:
    """The attribution of e = P - R4 (:class:`~compare.analysis.attribution.Attribution`)
    as text: per step its RMSE, signed energy (W m⁻² sr⁻¹) and standard error,
    energy share, signed share of the error <d, e> / <e, e> (sums to +100 %)
    with its 95 % interval, error if modelled MSE(e - d) / MSE(e) and noise;
    then the total, the largest effect by the stated criterion, the
    cancelling pairs and what ambient puts back (or why that is undefined).
    ``headline``: the comparison's :meth:`SceneComparison.headline`, whose
    largest effect the line names (it names none where Phong agrees with the
    reference); without it, :meth:`Attribution.largest`."""
    a = attribution
    head = (
        f"{'step':<32} {'definition':<10} {'RMSE':>10} {'energy':>11} {'+/-':>9} "
        f"{'E share':>9} {'share of error':>14} {'95% interval':>19} {'if modelled':>11} "
        f"{'noise':>9}"
    )
    lines = [head, "-" * len(head)]
    for s in a.steps:
        flag = "  (exactly 0)" if s.is_zero else "" if s.beyond_noise else "  (within noise)"
        share_ci = None if s.is_zero else s.intervals.get("share")
        ci = f"[{signed_pct(share_ci[0])}, {signed_pct(share_ci[1])}]" if share_ci else ""
        lines.append(
            f"{s.label:<32} {s.definition:<10} {fmt(s.rmse):>10} {signed(s.energy):>11} "
            f"{fmt(s.energy_stderr, 2):>9} {signed_pct(s.energy_share):>9} "
            f"{signed_pct(s.share):>14} {ci:>19} {pct(s.error_if_modelled):>11} "
            f"{fmt(s.noise_rmse, 2):>9}{flag}"
        )
    rmse_ci = a.total_rmse_interval
    lines.append(
        f"{f'total ({a.split} - {a.reference})':<32} {'':<10} {fmt(a.total_rmse):>10} "
        f"{signed(a.total_energy):>11}"
        + (f"  RMSE 95% interval [{fmt(rmse_ci[0])}, {fmt(rmse_ci[1])}]" if rmse_ci else "")
    )
    if headline is None:
        largest = a.largest()
        label, share, reduction = (
            (largest.label, largest.share, largest.reduction) if largest else (None, None, None)
        )
    else:
        label = headline.get("largest_step")
        share, reduction = (
            headline.get("largest_step_share"),
            headline.get("largest_step_reduction"),
        )
    lines.append(
        "largest effect: "
        + (
            f"{label} (modelling it alone would cut the total MSE by "
            f"{pct(reduction)}; {signed_pct(share)} of the error)"
            if reduction is not None
            else label or "none (no step beyond noise whose modelling alone would cut the error)"
        )
        + f"; criterion: {a.criterion}"
    )
    lines += [as_sentence(c.sentence()) for c in a.cancellations]
    if a.split == "P":  # the ambient term is the classic image's own
        lines.append(
            f"{ambient_sentence(a)} Indirect RMSE with ambient: "
            f"{fmt(a.indirect_rmse_after_ambient)}"
        )
    noise = (
        f"+/-: batch-means standard error over the renders' {a.batches} batches; the interval "
        f"is a 95 % Student-t interval ({a.batches - 1} degrees of freedom, jackknife over "
        "the batches); noise: RMS noise of the step's luminance from its per-batch images "
        "(a step is within noise when its luminance RMSE is below twice that and its "
        "energy's 99.9 % t-interval contains 0)"
        if a.batches
        else "no batches: no noise is known, and every non-zero step counts as beyond noise"
    )
    lines.append(
        "energy: signed mean luminance of the step image d (W m⁻² sr⁻¹); share of error: "
        f"the signed projection <d, e> / <e, e> on the total error e = {a.split} - {a.reference} (the shares "
        "add up to +100 %; negative: the step cancels part of the others' error); if "
        f"modelled: MSE(e - d) / MSE(e); {noise}"
    )
    return "\n".join(lines)


def regions_table(rows) -> str:
    head = (
        f"{'region':<10} {'pixels':>7} {'share':>8} {'RMSE':>10} {'MAE':>10} {'bias':>11} "
        f"{'rel. bias':>10}"
    )
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(
            f"{r.region:<10} {r.pixels:>7} {pct(r.fraction):>8} {fmt(r.rmse):>10} "
            f"{fmt(r.mae):>10} {signed(r.bias):>11} {pct(r.relative_bias):>10}"
        )
    return "\n".join(lines)


def ambient_table(fitted) -> str:
    ia = ", ".join(fmt(x) for x in fitted.ia)
    scene = ", ".join(fmt(x) for x in fitted.scene_ia)
    return (
        f"fitted Ia = ({ia}) (scene: ({scene}))\n"
        f"RMSE vs R2: no ambient {fmt(fitted.rmse_none)}, scene's {fmt(fitted.rmse_scene)}, "
        f"fitted {fmt(fitted.rmse_fitted)}  (what is left no constant can model)"
    )


def patches_table(rows) -> str:
    """Per patch: mean radiance of R3 (RGB rendering) and R4 (spectral), their
    CIEDE2000 and the Delta E the spectra predict (:mod:`compare.analysis.patches`)."""
    head = (
        f"{'patch':<40} {'pixels':>6}  {'R3 (RGB) r, g, b':<24} {'R4 (spectral) r, g, b':<24}"
        f" {'ΔE00':>6} {'predicted':>9}"
    )
    lines = [head, "-" * len(head)]
    for r in rows:

        def rgb(v):
            return ", ".join(f"{x:.4f}" for x in v)

        pred = fmt(r["predicted_delta_e"]) if r["predicted_delta_e"] is not None else "—"
        lines.append(
            f"{r['patch'][:40]:<40} {r['pixels']:>6}  {rgb(r['rgb_R3']):<24} "
            f"{rgb(r['rgb_R4']):<24} {fmt(r['delta_e']):>6} {pred:>9}"
        )
    if rows:
        mean = sum(r["delta_e"] for r in rows) / len(rows)
        lines.append(
            f"mean ΔE00 {fmt(mean)} over {len(rows)} patches; ΔE00 of the display images "
            "at the scene's exposure, RGB (R3) against spectral (R4) rendering"
        )
    return "\n".join(lines)


def _reference_words(c) -> str:
    """The reference in words: R4 (physical reference), or RF (the imported file
    as Mitsuba renders it, where the import approximated something)."""
    if c.reference_key == "RF":
        return "RF (the imported file as Mitsuba renders it: the import approximated it)"
    return "R4 (physical reference)"


def comparison_text(c) -> str:
    """The whole ``lighting-compare compare`` printout for one comparison."""
    p = c.provenance
    parts = [
        f"== {c.scene.name}  ({p['width']}x{p['height']}, {p['spp']} spp, seed {p['seed']}, "
        f"quality {p['quality']}, {fmt(c.timings.get('total', 0), 3)} s)",
        "",
        variants_table(c),
        "",
        f"attribution of the classic Phong image's error against {_reference_words(c)}:",
        attribution_table(c.attribution, c.headline()),
        "",
    ]
    for key, a in getattr(c, "external_attributions", {}).items():
        parts += [
            f"attribution of {c.images[key].label}'s error X against {c.reference_key}: what "
            "its renderer does otherwise than the classic Phong image (X - P), then P's steps:",
            attribution_table(a),
            "",
        ]
    parts += [
        f"regions (classic Phong vs {c.reference_key}):",
        regions_table(c.regions),
        "",
        ambient_table(c.fitted_ambient),
    ]
    if getattr(c, "patches", None):
        parts += [
            "",
            "per patch, RGB rendering (R3) against spectral rendering (R4):",
            patches_table(c.patches),
        ]
    if c.validation is not None:
        parts += ["", f"validation, normalized Phong vs R0: {c.validation.verdict}"]
    return "\n".join(parts)


def format_sweep(result) -> str:
    """A text table of a :class:`~compare.analysis.sweep.SweepResult`: value,
    total RMSE, and RMSE of each attribution step."""
    keys = step_keys(result.rows)
    head = f"{result.field:>24} {'total':>9} " + " ".join(f"{k:>9}" for k in keys)
    lines = [
        f"sweep of {result.scene}: RMSE (W m^-2 sr^-1) of the classic Phong image vs R4, "
        "and of each attribution step",
        head,
        "-" * len(head),
    ]
    for row in result.rows:
        lines.append(
            f"{row['value']:>24.4g} {row['total_rmse']:>9.4f} "
            + " ".join(f"{row[k + '_rmse']:>9.4f}" for k in keys)
        )
    return "\n".join(lines)


def format_sweep_grid(result) -> str:
    """A text table of a :class:`~compare.analysis.sweep.SweepResult` of one
    or two fields: :func:`format_sweep`'s for one; for two, one row per point
    (in sweep order, the first field slowest, a blank line between its
    values): both fields' values, total RMSE and the RMSE of each
    attribution step."""
    fields = tuple(getattr(result, "fields", (result.field,)))
    if len(fields) == 1:
        return format_sweep(result)
    widths = [max(10, len(f)) for f in fields]
    keys = step_keys(result.rows)
    head = (
        " ".join(f"{f:>{w}}" for f, w in zip(fields, widths))
        + f" {'total':>9} "
        + " ".join(f"{k:>9}" for k in keys)
    )
    lines = [
        f"sweep of {result.scene} over {' x '.join(fields)} "
        f"({' x '.join(str(len(v)) for v in result.values)} points): RMSE (W m^-2 sr^-1) "
        "of the classic Phong image vs R4, and of each attribution step",
        head,
        "-" * len(head),
    ]

    def num(value, spec):
        return f"{value:{spec}}" if value is not None else f"{NO_VALUE:>{spec.split('.')[0]}}"

    previous = None
    for row in result.rows:
        if previous is not None and row[fields[0]] != previous:
            lines.append("")
        previous = row[fields[0]]
        lines.append(
            " ".join(f"{row[f]:>{w}.4g}" for f, w in zip(fields, widths))
            + f" {num(row.get('total_rmse'), '>9.4f')} "
            + " ".join(num(row.get(k + "_rmse"), ">9.4f") for k in keys)
        )
    return "\n".join(lines)


__all__ += ["format_sweep_grid"]
