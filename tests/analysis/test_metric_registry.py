"""compare.analysis.metrics: the registry, the one luminance, undefined metrics.

01 the registry is complete and is what compute_all iterates; 02 the
luminance is Mitsuba's (checked against ``mi.luminance`` itself); 03 metrics
that have no value (a scene where no light reaches the camera) come back as
undefined results with a reason, and everything else stays defined;
04 compute_all hands back the very maps its means came from.
"""

import json
import math

import numpy as np
import pytest

from compare.analysis import metrics as M


def _images(h=16, w=20, seed=0):
    rng = np.random.default_rng(seed)
    ref = rng.random((h, w, 3)) * 0.8 + 0.05
    test = np.clip(ref + rng.normal(0.0, 0.05, ref.shape), 0.0, None)
    return ref, test


def _dark_scene_images():
    """A scene whose only light has zero intensity, and its two images.

    The scene is lambert_plane's with ``intensity = 0``, built with
    ``parse_scene``. The images are exact zeros at the scene's ``tiny`` size:
    what both renderers must return for it (the report test in
    tests/report/test_undefined.py runs the whole pipeline on this scene).
    """
    import copy
    import tomllib
    from pathlib import Path

    from compare.scene import parse_scene

    root = Path(__file__).resolve().parents[2]
    data = copy.deepcopy(tomllib.loads((root / "scenes" / "lambert_plane.toml").read_text()))
    data["lights"][0]["intensity"] = 0.0
    scene = parse_scene(data, name="dark")
    h, w = scene.camera.height // 4, scene.camera.width // 4
    return scene, np.zeros((h, w, 3)), np.zeros((h, w, 3))


# ----------------------------------------------------------------------------
# 01: the registry


def test01_every_record_is_complete():
    assert list(M.METRICS) == list(M.metric_keys())
    for key, m in M.METRICS.items():
        assert m.key == key
        assert m.domain in M.DOMAINS and m.better in M.BETTER, key
        assert m.label and m.short and m.unit and m.description, key
        assert callable(m.function)
    # keys other code reads stay as they were
    for key in ("mse", "rmse", "energy_ratio", "flip", "delta_e_mean", "hdr_flip", "psnr"):
        assert key in M.METRICS
    assert M.metric_keys(table_only=True) == tuple(k for k in M.METRICS if k != "mse")
    assert set(M.metric_keys(domain="display")) == {
        "psnr",
        "ssim",
        "delta_e_mean",
        "delta_e_median",
        "delta_e_p95",
        "flip",
    }
    with pytest.raises(KeyError, match="unknown metric 'rmsee'; known: mse, rmse"):
        M.metric("rmsee")


def test01_bad_records_are_refused():
    with pytest.raises(ValueError, match="domain must be one of"):
        M.Metric("x", M.mse, "linear", "1", "lower", "x", "x")
    with pytest.raises(ValueError, match="better must be one of"):
        M.Metric("x", M.mse, "radiance", "1", "smaller", "x", "x")


def test01_compute_all_is_the_registry():
    ref, test = _images()
    res = M.compute_all(ref, test, exposure=0.5)
    assert list(res) == list(M.METRICS)
    for key, r in res.items():
        assert r.name == key and r.defined and r.reason is None
        assert r.params["domain"] == M.METRICS[key].domain, key
    # each registered function, called alone, gives compute_all's value
    for key, m in M.METRICS.items():
        kw = {"exposure": 0.5} if "exposure" in m.options else {}
        alone = m.function(ref, test, **kw)
        alone = alone[key] if isinstance(alone, dict) else alone
        assert alone.value == pytest.approx(res[key].value, rel=1e-12, abs=1e-15), key


def test01_the_tables_read_the_registry():
    from compare.report import build, tables

    assert [k for k, *_ in build.METRICS] == list(M.metric_keys(table_only=True))
    assert build.CSV_METRICS == M.metric_keys()
    for key, label, unit, better in build.METRICS:
        m = M.metric(key)
        assert (label, unit, better) == (m.label, m.unit, m.better)
    ref, test = _images()
    text = tables.metrics_table(M.compute_all(ref, test))
    for m in M.METRICS.values():
        assert m.label in text
    assert all(k in M.METRICS for k in tables.VARIANT_COLUMNS)


# ----------------------------------------------------------------------------
# 02: one luminance, Mitsuba's


def _check_against_mitsuba(luminance):
    """``luminance`` (rgb (3,) -> Y) against mi.luminance on the primaries and random
    colours, to float32 precision (Mitsuba computes in float32)."""
    from compare import backend

    mi = backend.mitsuba()
    rng = np.random.default_rng(3)
    for c in np.concatenate([np.eye(3), rng.random((20, 3)) * 4.0]):
        expected = float(np.asarray(mi.luminance(mi.Color3f(*map(float, c)))).ravel()[0])
        assert luminance(c) == pytest.approx(expected, rel=2e-6, abs=1e-9), c


def test02_luminance_is_mitsubas():
    assert M.LUMINANCE_WEIGHTS == (0.212671, 0.715160, 0.072169)
    _check_against_mitsuba(M.luminance)
    # n-dimensional input, float64 output, the same per pixel
    img = np.random.default_rng(4).random((4, 5, 3)).astype(np.float32)
    y = M.luminance(img)
    assert y.shape == (4, 5) and y.dtype == np.float64
    assert y[2, 3] == M.luminance(img[2, 3].astype(np.float64))
    assert sum(M.LUMINANCE_WEIGHTS) == pytest.approx(1.0, abs=1e-6)


def test02_the_check_rejects_the_rounded_weights(monkeypatch):
    """The check can fail: the rounded BT.709 weights (the old luminance) are rejected."""
    monkeypatch.setattr(M, "LUMINANCE_WEIGHTS", (0.2126, 0.7152, 0.0722))
    with pytest.raises(AssertionError):
        _check_against_mitsuba(M.luminance)


def test02_statistics_uses_the_same_y():
    from compare.analysis import statistics

    np.testing.assert_allclose(
        np.asarray(statistics.RGB_TO_XYZ)[1], M.LUMINANCE_WEIGHTS, rtol=0, atol=1e-12
    )


# ----------------------------------------------------------------------------
# 03: undefined metrics


def test03_zero_light_scene_gives_undefined_not_a_crash():
    scene, ref, test = _dark_scene_images()
    assert scene.lights[0].intensity == (0.0, 0.0, 0.0)
    res = M.compute_all(ref, test)
    assert list(res) == list(M.METRICS)
    undefined = {k for k, r in res.items() if not r.defined}
    assert undefined == {"energy_ratio", "hdr_flip"}
    er = res["energy_ratio"]
    assert er.value is None and "mean luminance is 0" in er.reason
    assert not er.reason.startswith("energy_ratio:")  # the key is not repeated in the reason
    assert "black everywhere" in res["hdr_flip"].reason
    # what is defined is right: identical black images
    for key in ("mse", "rmse", "mae", "bias", "delta_e_mean", "flip"):
        assert res[key].value == 0.0, key
    assert res["psnr"].value == math.inf and res["ssim"].value == pytest.approx(1.0)
    # JSON: null plus the reason
    back = json.loads(json.dumps(M.results_to_json(res), allow_nan=False))
    assert back["energy_ratio"]["value"] is None
    assert back["energy_ratio"]["reason"] == er.reason
    assert back["rmse"]["reason"] is None and back["rmse"]["value"] == 0.0


def test03_the_functions_still_raise_alone():
    black = np.zeros((8, 8, 3))
    with pytest.raises(M.UndefinedMetricError, match="mean luminance is 0"):
        M.energy_ratio(black, black)
    with pytest.raises(ValueError):  # UndefinedMetricError is a ValueError
        M.hdr_flip(black, black)
    # bad input is not "undefined": it still raises from compute_all
    with pytest.raises(ValueError, match="non-finite") as info:
        M.compute_all(black, black + np.nan)
    assert not isinstance(info.value, M.UndefinedMetricError)


def test03_ssim_too_small_is_undefined():
    ref, test = _images(5, 9)
    res = M.compute_all(ref, test)
    assert not res["ssim"].defined and "at least 7 x 7" in res["ssim"].reason
    assert res["rmse"].defined


def test03_result_invariants():
    with pytest.raises(ValueError, match="needs a reason"):
        M.MetricResult("x", None)
    with pytest.raises(ValueError, match="must have none"):
        M.MetricResult("x", 1.0, reason="why")
    assert M.MetricResult("x", None, reason="why").to_dict() == {
        "name": "x",
        "value": None,
        "params": {},
        "reason": "why",
    }


def test03_undefined_prints_a_dash_with_its_reason():
    from compare.report import format as F
    from compare.report.tables import metrics_table

    _, ref, test = _dark_scene_images()
    res = M.compute_all(ref, test)
    assert F.fmt(res["energy_ratio"]) == F.NO_VALUE
    assert F.metric_reason(res["energy_ratio"]) == res["energy_ratio"].reason
    text = metrics_table(res)
    row = next(ln for ln in text.splitlines() if ln.startswith("energy ratio"))
    assert f"{F.NO_VALUE} [1]" in row
    assert f"[1] undefined: energy_ratio: {res['energy_ratio'].reason}" in text


# ----------------------------------------------------------------------------
# 04: maps computed once


def test04_compute_all_returns_its_maps():
    ref, test = _images()
    mask = np.ones(ref.shape[:2], bool)
    mask[:2] = False
    res, maps = M.compute_all(ref, test, mask=mask, exposure=0.5, return_maps=True)
    assert list(maps) == list(M.ERROR_MAP_KINDS)
    again = M.error_maps(ref, test, exposure=0.5)
    for kind in M.ERROR_MAP_KINDS:
        np.testing.assert_array_equal(maps[kind], again[kind])
    # the means in the results are the masked means of these very maps
    assert res["flip"].value == pytest.approx(float(np.mean(maps["flip"][mask])), rel=1e-12)
    assert res["delta_e_mean"].value == pytest.approx(
        float(np.mean(maps["delta_e"][mask])), rel=1e-12
    )
    assert M.compute_all(ref, test, mask=mask, exposure=0.5).keys() == res.keys()


def test04_flip_and_delta_e_run_once(monkeypatch):
    calls = {"flip": 0, "lab": 0}
    real_flip, real_lab = M._flip_run, M.display_to_lab

    def flip_run(*a, **kw):
        calls["flip"] += 1
        return real_flip(*a, **kw)

    def lab(*a, **kw):
        calls["lab"] += 1
        return real_lab(*a, **kw)

    monkeypatch.setattr(M, "_flip_run", flip_run)
    monkeypatch.setattr(M, "display_to_lab", lab)
    ref, test = _images()
    M.compute_all(ref, test, include_hdr_flip=False, return_maps=True)
    assert calls == {"flip": 1, "lab": 2}  # one LDR-FLIP; Lab of the two images once


# ----------------------------------------------------------------------------
# 05: two epsilons, two units


def test05_each_relative_metric_has_its_own_epsilon():
    import inspect

    assert inspect.signature(M.relative_mse).parameters["eps"].default == M.RELATIVE_MSE_EPS
    assert inspect.signature(M.compute_all).parameters["eps"].default == M.RELATIVE_MSE_EPS
    assert (
        inspect.signature(M.relative_error_map).parameters["eps"].default
        == inspect.signature(M.error_maps).parameters["eps"].default
        == M.RELATIVE_ERROR_EPS
    )
    ref, test = _images()
    r = M.relative_mse(ref, test)
    assert r.params["eps"] == M.RELATIVE_MSE_EPS and r.params["eps_unit"] == "radiance^2"
    # compute_all's eps is the relative MSE's: the map keeps its own (radiance) epsilon
    res, maps = M.compute_all(ref, test, eps=0.5, return_maps=True)
    assert res["relative_mse"].value == M.relative_mse(ref, test, eps=0.5).value
    np.testing.assert_array_equal(maps["relative"], M.relative_error_map(ref, test))
