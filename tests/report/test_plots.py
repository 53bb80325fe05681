"""compare.report.plots: every plot function writes a sane PNG; scales are the ones asked for."""

import numpy as np
import pytest
from PIL import Image

from compare.report import plots as plots
from compare.analysis.attribution import attribute


def _png(path):
    assert path.is_file() and path.stat().st_size > 2000, f"{path} missing or nearly empty"
    with Image.open(path) as im:
        im.load()
        w, h = im.size
        assert 200 <= w <= 2500 and 120 <= h <= 2500, f"{path.name}: odd size {im.size}"
        assert im.getextrema() != ((255, 255),) * len(im.getbands()), "blank (all white) image"
        return dict(im.text)


def test01_false_colour_range_is_vmax(tmp_path):
    rng = np.random.default_rng(0)
    err = rng.random((24, 32)) * 3.0  # values beyond vmax: clipped, arrow on the bar
    mask = np.ones(err.shape, bool)
    mask[:3, :3] = False
    err[5, 5] = np.nan
    out = plots.false_colour(err, tmp_path / "map.png", label="abs. error, W m^-2 sr^-1",
                             vmax=1.25, mask=mask, title="classic")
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
        plots.false_colour(np.zeros((4, 4)), tmp_path / "c.png", label="x", vmax=1.0,
                           mask=np.ones((3, 4), bool))
    assert not list(tmp_path.iterdir()), "nothing is written on bad input"
    with pytest.raises(ValueError, match="vmin < vmax"):
        plots.false_colour(np.zeros((4, 4)), tmp_path / "n.png", label="x", vmax=float("nan"))


def _attribution():
    rng = np.random.default_rng(1)
    base = rng.random((16, 16, 3)) * 0.5
    images = {"R3": base, "R2": base * 1.05, "R1": base * 0.9, "R0": base * 0.85,
              "P0": base * 0.8, "P": base * 0.8 + 0.02}
    var = {k: np.full((16, 16), 1e-5) for k in ("R0", "R1", "R2", "R3")}
    return attribute(images, variances=var)


def test04_attribution_bars(tmp_path):
    text = _png(plots.attribution_bars(_attribution(), tmp_path / "attr.png"))
    assert text["lc.plot"] == "attribution_bars"


def test05_error_histogram(tmp_path):
    rng = np.random.default_rng(2)
    errors = {"classic": rng.normal(0.02, 0.05, (20, 30)), "normalized": rng.normal(0, 0.01, (20, 30))}
    errors["classic"][0, 0] = np.inf  # left out, no crash
    mask = np.ones((20, 30), bool)
    _png(plots.error_histogram(errors, tmp_path / "h.png", xlabel="test - ref", mask=mask,
                               symmetric=True))
    _png(plots.error_histogram({"zero": np.zeros((5, 5))}, tmp_path / "z.png", xlabel="x"))
    with pytest.raises(ValueError):
        plots.error_histogram({}, tmp_path / "e.png", xlabel="x")


def test06_predicted_mse_formula():
    # MSE(s) = debiased + noise * spp_now / s: measured value at s = spp_now, floor at s -> inf.
    assert plots.predicted_mse(0.01, 0.002, 64, 64) == pytest.approx(0.012)
    assert plots.predicted_mse(0.01, 0.002, 64, 256) == pytest.approx(0.0105)
    assert plots.predicted_mse(0.01, 0.002, 64, 1e12) == pytest.approx(0.01)
    assert plots.predicted_mse(-0.001, 0.002, 64, 128) == pytest.approx(0.001)  # clamped floor


def test07_convergence_plot(tmp_path):
    noise = {"classic": {"mse_luminance": 0.012, "noise_luminance": 0.002,
                         "debiased_mse_luminance": 0.010, "noise_share": 1 / 6},
             "normalized": {"mse_luminance": 0.0015, "noise_luminance": 0.002,
                            "debiased_mse_luminance": -0.0005, "noise_share": 1.33}}
    text = _png(plots.convergence_plot(noise, 64, tmp_path / "c.png",
                                       labels={"classic": "Phong"}))
    assert float(text["lc.spp"]) == 64.0
    with pytest.raises(ValueError):
        plots.convergence_plot(noise, 0, tmp_path / "d.png")


def test08_sweep_lines(tmp_path):
    rows = [{"value": v, "area": 0.01 * v, "area_stderr": 0.001, "indirect": -0.02 * v,
             "material": None if v == 2 else 0.005} for v in (4, 1, 2, 3)]
    _png(plots.sweep_lines(rows, tmp_path / "s.png", xlabel="light size, m",
                           ylabel="energy, W m^-2 sr^-1"))
    _png(plots.sweep_lines(rows, tmp_path / "s2.png", series=["area"], logx=True))
    with pytest.raises(ValueError):
        plots.sweep_lines([], tmp_path / "e.png")
    with pytest.raises(ValueError, match="no numeric series"):
        plots.sweep_lines([{"value": 1, "name": "x"}], tmp_path / "e.png")
