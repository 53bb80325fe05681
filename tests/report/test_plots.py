"""compare.report.plots: every plot function writes a sane PNG or SVG; scales are the ones asked for."""

import xml.etree.ElementTree as ET

import numpy as np
import pytest
from PIL import Image

from compare.report import plots as plots
from compare.analysis.attribution import attribute

SVG = "{http://www.w3.org/2000/svg}"


def _png(path):
    assert path.is_file() and path.stat().st_size > 2000, f"{path} missing or nearly empty"
    with Image.open(path) as im:
        im.load()
        w, h = im.size
        assert 200 <= w <= 2500 and 120 <= h <= 2500, f"{path.name}: odd size {im.size}"
        assert im.getextrema() != ((255, 255),) * len(im.getbands()), "blank (all white) image"
        return dict(im.text)


def _svg(path):
    """Parse an SVG chart: a well-formed document with a size, a white background
    and drawn content; returns (root, {tag: count}, [texts])."""
    assert path.is_file() and path.suffix == ".svg", path
    root = ET.parse(path).getroot()  # raises on malformed XML (e.g. unescaped text)
    assert root.tag == SVG + "svg"
    w, h = float(root.get("width")), float(root.get("height"))
    assert 200 <= w <= 2500 and 50 <= h <= 2500, f"{path.name}: odd size {w} x {h}"
    assert root.get("viewBox") == f"0 0 {root.get('width')} {root.get('height')}"
    tags = {}
    for el in root.iter():
        tags[el.tag.removeprefix(SVG)] = tags.get(el.tag.removeprefix(SVG), 0) + 1
    texts = [el.text for el in root.iter(SVG + "text")]
    return root, tags, texts


def test01_false_colour_range_is_vmax(tmp_path):
    rng = np.random.default_rng(0)
    err = rng.random((24, 32)) * 3.0  # values beyond vmax: clipped, arrow on the bar
    mask = np.ones(err.shape, bool)
    mask[:3, :3] = False
    err[5, 5] = np.nan
    out = plots.false_colour(
        err,
        tmp_path / "map.png",
        label="abs. error, W m^-2 sr^-1",
        vmax=1.25,
        mask=mask,
        title="classic",
    )
    text = _png(out)
    assert float(text["lc.vmax"]) == 1.25
    assert float(text["lc.vmin"]) == 0.0
    assert text["lc.plot"] == "false_colour"


def test02_false_colour_default_range(tmp_path):
    """Without vmax (as ``lighting-compare diff --maps`` calls it): the 99th percentile."""
    err = np.linspace(0.0, 2.0, 24 * 32).reshape(24, 32)
    text = _png(plots.false_colour(err, tmp_path / "d.png", label="x"))
    assert float(text["lc.vmax"]) == float(np.quantile(err, 0.99))
    text = _png(plots.false_colour(np.zeros((8, 8)), tmp_path / "z.png", label="x"))
    assert float(text["lc.vmax"]) == 1.0  # all zero: a unit range, not a crash


def test03_false_colour_refuses_bad_input(tmp_path):
    with pytest.raises(ValueError, match="vmin < vmax"):
        plots.false_colour(np.zeros((4, 4)), tmp_path / "a.png", label="x", vmax=0.0)
    with pytest.raises(ValueError, match=r"\(H, W\)"):
        plots.false_colour(np.zeros((4, 4, 3)), tmp_path / "b.png", label="x", vmax=1.0)
    with pytest.raises(ValueError, match="mask"):
        plots.false_colour(
            np.zeros((4, 4)), tmp_path / "c.png", label="x", vmax=1.0, mask=np.ones((3, 4), bool)
        )
    assert not list(tmp_path.iterdir()), "nothing is written on bad input"
    with pytest.raises(ValueError, match="vmin < vmax"):
        plots.false_colour(np.zeros((4, 4)), tmp_path / "n.png", label="x", vmax=float("nan"))


def _attribution():
    """A hand-made ladder whose steps have shares of both signs (the indirect
    step R1 - R2 cancels part of the others), with B = 4 render batches."""
    rng = np.random.default_rng(1)
    base = rng.random((16, 16, 3)) * 0.5
    images = {
        "R4": base,
        "R3": base * 0.99,
        "R2T": base * 1.02,
        "R2": base * 1.05,
        "R1": base * 0.9,
        "R0E": base * 0.88,
        "R0": base * 0.85,
        "P0": base * 0.8,
        "P": base * 0.8 + 0.02,
    }
    # batch means around each image (mean over the batches = the image)
    batches = {}
    for k, im in images.items():
        noise = rng.normal(0.0, 1e-3, (4,) + im.shape)
        batches[k] = im + noise - noise.mean(axis=0)
    return attribute(images, batches=batches)


def test04_attribution_bars(tmp_path):
    from compare.report.format import signed_pct

    a = _attribution()
    assert any(s.share < 0 for s in a.steps) and any(s.share > 0 for s in a.steps)
    root, tags, texts = _svg(plots.attribution_bars(a, tmp_path / "attr.svg"))
    assert root.get("data-lc-plot") == "attribution_bars"
    for s in a.steps:
        assert s.label in texts and f"({s.definition})" in texts
        assert signed_pct(s.share) in texts, s.key  # each step's signed share of the error
        assert s.intervals.get("share"), s.key
    assert "total" in texts and "+100.0 %" in texts  # the shares add up to the total's
    assert not any("MSE" in t for t in texts if t), "no MSE share is drawn"
    # one energy bar per step and the total, one share bar each (plus frames, background)
    assert tags["rect"] >= 2 * (len(a.steps) + 1)


def test04_negative_shares_are_drawn_left_of_zero(tmp_path):
    """A negative share of the error is a bar from 0 to the left, its label at its left end."""
    a = _attribution()
    path = plots.attribution_bars(a, tmp_path / "attr.svg")
    root = ET.parse(path).getroot()
    from compare.report.format import signed_pct

    labels = {el.text: el for el in root.iter(SVG + "text")}
    negative = [s for s in a.steps if s.share < 0]
    positive = [s for s in a.steps if s.share > 0]
    zero_x = float(labels["0 %"].get("x"))  # the share axis's 0 tick
    for s in negative:
        el = labels[signed_pct(s.share)]
        assert el.get("text-anchor") == "end" and float(el.get("x")) < zero_x, s.key
    for s in positive:
        assert float(labels[signed_pct(s.share)].get("x")) > zero_x, s.key


def test04_attribution_bars_with_undefined_numbers(tmp_path):
    """A scene without light: energies and shares may be None or NaN; dashes, no crash."""
    import dataclasses

    a = _attribution()
    steps = [
        dataclasses.replace(s, energy_share=None, share=float("nan"), intervals={}) for s in a.steps
    ]
    a = dataclasses.replace(a, steps=steps, total_energy=float("nan"))
    _, _, texts = _svg(plots.attribution_bars(a, tmp_path / "attr.svg"))
    assert texts.count("—") >= len(steps)


def test05_error_histogram(tmp_path):
    rng = np.random.default_rng(2)
    errors = {
        "classic": rng.normal(0.02, 0.05, (20, 30)),
        "normalized": rng.normal(0, 0.01, (20, 30)),
    }
    errors["classic"][0, 0] = np.inf  # left out, no crash
    mask = np.ones((20, 30), bool)
    root, tags, texts = _svg(
        plots.error_histogram(
            errors,
            tmp_path / "h.svg",
            xlabel="test − ref, W m⁻² sr⁻¹",
            mask=mask,
            symmetric=True,
            title="<b>t</b>",
        )
    )
    assert root.get("data-lc-plot") == "error_histogram"
    assert {"classic", "normalized", "test − ref, W m⁻² sr⁻¹", "<b>t</b>"} <= set(texts)
    assert "<b>" not in (tmp_path / "h.svg").read_text()  # text is escaped
    assert tags["path"] == 2  # one step line per entry
    _svg(plots.error_histogram({"zero": np.zeros((5, 5))}, tmp_path / "z.svg", xlabel="x"))
    _svg(plots.error_histogram({"none": np.full((5, 5), np.nan)}, tmp_path / "n.svg", xlabel="x"))
    with pytest.raises(ValueError):
        plots.error_histogram({}, tmp_path / "e.svg", xlabel="x")


def test06_predicted_mse_formula():
    # MSE(s) = debiased + noise * spp_now / s: measured value at s = spp_now, floor at s -> inf.
    assert plots.predicted_mse(0.01, 0.002, 64, 64) == pytest.approx(0.012)
    assert plots.predicted_mse(0.01, 0.002, 64, 256) == pytest.approx(0.0105)
    assert plots.predicted_mse(0.01, 0.002, 64, 1e12) == pytest.approx(0.01)
    assert plots.predicted_mse(-0.001, 0.002, 64, 128) == pytest.approx(0.001)  # clamped floor


def test07_convergence_plot(tmp_path):
    noise = {
        "classic": {
            "mse_luminance": 0.012,
            "noise_luminance": 0.002,
            "debiased_mse_luminance": 0.010,
            "noise_share": 1 / 6,
        },
        "normalized": {
            "mse_luminance": 0.0015,
            "noise_luminance": 0.002,
            "debiased_mse_luminance": -0.0005,
            "noise_share": 1.33,
        },
    }
    root, tags, texts = _svg(
        plots.convergence_plot(noise, 64, tmp_path / "c.svg", labels={"classic": "Phong"})
    )
    assert float(root.get("data-lc-spp")) == 64.0
    assert "Phong" in texts and "normalized" in texts and "reference noise alone" in texts
    assert tags["polyline"] == 3  # two variants and the noise line
    assert tags["circle"] == 2  # the measured dots
    with pytest.raises(ValueError):
        plots.convergence_plot(noise, 0, tmp_path / "d.svg")
    # undefined numbers (a scene without light) leave their variant out, no crash
    noise["classic"] = {
        "mse_luminance": 0.0,
        "noise_luminance": None,
        "debiased_mse_luminance": None,
        "noise_share": None,
    }
    _, tags, _ = _svg(plots.convergence_plot(noise, 64, tmp_path / "e.svg"))
    assert tags["polyline"] == 2


def test07_colour_bar_records_its_scale(tmp_path):
    root, tags, texts = _svg(
        plots.colour_bar(
            tmp_path / "b.svg", label="|test − R3|, W m⁻² sr⁻¹", vmax=0.25, extend="max"
        )
    )
    assert root.get("data-lc-plot") == "colour_bar"
    assert float(root.get("data-lc-vmin")) == 0.0 and float(root.get("data-lc-vmax")) == 0.25
    assert root.get("data-lc-colormap") == "magma"
    assert "|test − R3|, W m⁻² sr⁻¹" in texts
    ticks = [float(t) for t in texts if t.replace(".", "", 1).isdigit()]
    assert min(ticks) == 0.0 and max(ticks) <= 0.25 and len(ticks) >= 3
    stops = list(root.iter(SVG + "stop"))
    lut = plots.colormap_lut("magma")
    assert stops[0].get("stop-color") == "#%02x%02x%02x" % tuple(lut[0])
    assert stops[-1].get("stop-color") == "#%02x%02x%02x" % tuple(lut[-1])
    assert tags["path"] == 1  # the arrow for clipped values
    for bad in (dict(vmax=0.0), dict(vmax=float("inf")), dict(vmax=1.0, extend="up")):
        with pytest.raises(ValueError):
            plots.colour_bar(tmp_path / "x.svg", label="x", **bad)


def test08_sweep_lines(tmp_path):
    rows = [
        {
            "value": v,
            "area": 0.01 * v,
            "area_stderr": 0.001,
            "indirect": -0.02 * v,
            "material": None if v == 2 else 0.005,
        }
        for v in (4, 1, 2, 3)
    ]
    _png(
        plots.sweep_lines(
            rows, tmp_path / "s.png", xlabel="light size, m", ylabel="energy, W m^-2 sr^-1"
        )
    )
    _png(plots.sweep_lines(rows, tmp_path / "s2.png", series=["area"], logx=True))
    with pytest.raises(ValueError):
        plots.sweep_lines([], tmp_path / "e.png")
    with pytest.raises(ValueError, match="no numeric series"):
        plots.sweep_lines([{"value": 1, "name": "x"}], tmp_path / "e.png")
