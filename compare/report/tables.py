"""Plain-text tables for the terminal (``diff``, ``compare``): what pbrt's
``imgtool diff`` or tev's statistics show, with the settings beside the
numbers. Pure formatting of results computed elsewhere."""

from __future__ import annotations

import math

__all__ = ["metrics_table", "variants_table", "attribution_table", "regions_table",
           "ambient_table", "comparison_text", "fmt"]

#: Display names and units of :func:`compare.analysis.metrics.compute_all`'s results.
METRIC_LABELS = {
    "mse": ("MSE", "(W m^-2 sr^-1)^2"),
    "rmse": ("RMSE", "W m^-2 sr^-1"),
    "mae": ("MAE", "W m^-2 sr^-1"),
    "relative_mse": ("relative MSE", "1"),
    "bias": ("bias (test - ref)", "W m^-2 sr^-1"),
    "energy_ratio": ("energy ratio (test / ref)", "1"),
    "psnr": ("PSNR", "dB"),
    "ssim": ("SSIM", "1"),
    "delta_e_mean": ("Delta E 2000 mean", "1"),
    "delta_e_median": ("Delta E 2000 median", "1"),
    "delta_e_p95": ("Delta E 2000 p95", "1"),
    "flip": ("FLIP (LDR)", "1"),
    "hdr_flip": ("HDR-FLIP", "1"),
}


def fmt(value, digits: int = 4) -> str:
    """Numbers for tables: None -> '-', inf -> 'inf', else ``digits`` significant."""
    if value is None:
        return "-"
    if isinstance(value, str):
        return value
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    if math.isnan(value):
        return "nan"
    return f"{value:.{digits}g}"


def _param_note(result) -> str:
    """The settings a value depends on, in a few words."""
    p = result.params
    bits = [f"{k}={p[k]}" for k in ("exposure", "eps", "win_size", "illuminant") if k in p]
    if isinstance(p.get("flip"), dict):
        f = p["flip"]
        bits.append(f"ppd={f['ppd']:.1f}")
        if p.get("mode") == "HDR":
            bits.append(f"exposures [{f['startExposure']:.2f}, {f['stopExposure']:.2f}] "
                        f"x{int(f['numExposures'])}")
    if result.name == "energy_ratio":
        bits.append("Rec.709 Y")
    return ", ".join(bits)


def metrics_table(results: dict, intervals: dict | None = None) -> str:
    """One row per metric: name, value, 95 % CI (where given), unit, parameters."""
    intervals = intervals or {}
    lines = [f"{'metric':<26} {'value':>12} {'95% CI':>25}  {'unit':<18} parameters"]
    lines.append("-" * len(lines[0]))
    for name, res in results.items():
        label, unit = METRIC_LABELS.get(name, (name, ""))
        ci = intervals.get(name)
        ci_text = f"[{fmt(ci.low)}, {fmt(ci.high)}]" if ci is not None else ""
        lines.append(f"{label:<26} {fmt(res.value):>12} {ci_text:>25}  {unit:<18} {_param_note(res)}")
    return "\n".join(lines)


def variants_table(comparison) -> str:
    """Every Phong variant against R3: the headline metrics side by side."""
    columns = {"rmse": "RMSE", "bias": "bias", "energy_ratio": "energy ratio", "psnr": "PSNR dB",
               "ssim": "SSIM", "delta_e_mean": "dE00 mean", "flip": "FLIP"}
    keys = tuple(columns)
    head = f"{'variant vs R3':<30}" + "".join(f"{columns[k]:>13}" for k in keys)
    lines = [head, "-" * len(head)]
    for key, results in comparison.metrics.items():
        label = comparison.images[key].label
        lines.append(f"{label:<30}" + "".join(f"{fmt(results[k].value):>13}" for k in keys))
    for key, why in comparison.skipped.items():
        lines.append(f"{key:<30} skipped: {why}")
    return "\n".join(lines)


def attribution_table(attribution) -> str:
    head = (f"{'step':<32} {'definition':<10} {'RMSE':>9} {'energy':>11} {'+/-':>9} "
            f"{'energy %':>9} {'MSE %':>7} {'noise':>9}")
    lines = [head, "-" * len(head)]
    for s in attribution.steps:
        share = "-" if s.energy_share is None else f"{100 * s.energy_share:.1f}"
        lines.append(f"{s.label:<32} {s.definition:<10} {s.rmse:>9.4f} {s.energy:>11.5f} "
                     f"{fmt(s.energy_stderr, 2):>9} {share:>9} {100 * s.mse_share:>7.1f} "
                     f"{fmt(s.noise_rmse, 2):>9}{'' if s.beyond_noise else '  (within noise)'}")
    lines.append(f"{'total (P - R3)':<32} {'':<10} {attribution.total_rmse:>9.4f} "
                 f"{attribution.total_energy:>11.5f}")
    rec = attribution.ambient_recovers
    lines.append(f"ambient recovers {fmt(None if rec is None else 100 * rec, 3)} % of the missing "
                 f"indirect energy; indirect RMSE with ambient: "
                 f"{attribution.indirect_rmse_after_ambient:.4f}")
    lines.append("energy: signed mean luminance of the step image (W m^-2 sr^-1); "
                 "+/-: standard error from the rungs' variance; noise: RMS noise of the step's "
                 "luminance (a step is within noise when its luminance RMSE is below twice that and "
                 "its energy within 4 standard errors of 0)")
    return "\n".join(lines)


def regions_table(rows) -> str:
    head = f"{'region':<10} {'pixels':>7} {'share':>7} {'RMSE':>9} {'MAE':>9} {'bias':>10} {'rel. bias':>10}"
    lines = [head, "-" * len(head)]
    for r in rows:
        rel = "-" if r.relative_bias is None else f"{100 * r.relative_bias:+.1f}%"
        lines.append(f"{r.region:<10} {r.pixels:>7} {100 * r.fraction:>6.1f}% {r.rmse:>9.4f} "
                     f"{r.mae:>9.4f} {r.bias:>+10.5f} {rel:>10}")
    return "\n".join(lines)


def ambient_table(fitted) -> str:
    ia = ", ".join(f"{x:.4f}" for x in fitted.ia)
    scene = ", ".join(f"{x:.4f}" for x in fitted.scene_ia)
    return (f"fitted Ia = ({ia}) (scene: ({scene}))\n"
            f"RMSE vs R2: no ambient {fitted.rmse_none:.4f}, scene's {fitted.rmse_scene:.4f}, "
            f"fitted {fitted.rmse_fitted:.4f}  (what is left no constant can model)")


def comparison_text(c) -> str:
    """The whole ``lighting-compare compare`` printout for one comparison."""
    p = c.provenance
    parts = [
        f"== {c.scene.name}  ({p['width']}x{p['height']}, {p['spp']} spp, seed {p['seed']}, "
        f"quality {p['quality']}, {c.timings.get('total', 0):.1f} s)",
        "",
        variants_table(c),
        "",
        "attribution of the classic Phong image's error against R3 (physical reference):",
        attribution_table(c.attribution),
        "",
        "regions (classic Phong vs R3):",
        regions_table(c.regions),
        "",
        ambient_table(c.fitted_ambient),
    ]
    if c.validation is not None:
        parts += ["", f"validation, normalized Phong vs R0: {c.validation.verdict}"]
    return "\n".join(parts)
