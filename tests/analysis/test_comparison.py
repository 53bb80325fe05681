"""The end-to-end comparison of a scene (tiny sizes)."""

import numpy as np
import pytest

from compare.render.cache import Cache
from compare.analysis.comparison import QUALITIES, compare_scene, scaled_scene
from compare.scene import load_scene
from compare.analysis.sweep import parse_sweep, set_field
from compare.pipeline import run_sweep

from tests.conftest import SCENES


@pytest.fixture(scope="module")
def soft(tmp_path_factory):
    return compare_scene(
        SCENES / "soft_shadows.toml", quality="tiny", cache=Cache(tmp_path_factory.mktemp("cache"))
    )


def test01_everything_present(soft):
    assert set(soft.metrics) == {"classic", "fixed_function", "blinn", "normalized", "area_samples"}
    assert {"R0", "R1", "R2", "R3"} <= set(soft.images)
    assert soft.mask.shape == soft.reference.shape[:2] and soft.mask.any()
    for key, results in soft.metrics.items():
        assert np.isfinite(results["rmse"].value)
        lo, hi = soft.intervals[key]["rmse"].low, soft.intervals[key]["rmse"].high
        assert lo <= results["rmse"].value <= hi


def test02_energy_terms_sum_to_total(soft):
    a = soft.attribution
    assert sum(s.energy for s in a.steps) == pytest.approx(a.total_energy, rel=1e-9, abs=1e-12)


def test03_normalized_model_mismatch_passes_validation(soft):
    assert soft.validation is not None and soft.validation.passed, soft.validation.verdict


def test04_regions(soft):
    names = {r.region for r in soft.regions}
    assert {"all", "lit", "penumbra"} <= names
    by = {r.region: r.pixels for r in soft.regions}
    assert by["lit"] + by["penumbra"] + by.get("umbra", 0) <= by["all"]


def test05_fitted_ambient_is_fitted_to_the_comparison_images(soft):
    """The fit runs on the comparison's own images: its "scene" RMSE is the classic
    image's RMSE against R2 over the compared pixels (the least-squares fit itself is
    tested against numpy's lstsq in test_attribution)."""
    from compare.analysis.attribution import rmse_of

    f = soft.fitted_ambient
    classic = soft.image("classic").astype(np.float64)
    r2 = soft.image("R2").astype(np.float64)
    assert f.rmse_scene == pytest.approx(rmse_of(classic - r2, soft.mask), rel=1e-6)
    assert f.scene_ia == soft.scene.ambient
    assert all(x >= 0 for x in f.ia)


def test06_quality_scaling():
    scene = load_scene(SCENES / "cornell_box.toml")
    final = scaled_scene(scene, QUALITIES["final"])
    assert final.camera.width == 2 * scene.camera.width and final.render.spp == 4 * scene.render.spp


def test07_sweep_rows(tmp_path):
    spec = parse_sweep("lights[0].shape.size=0.4:1.6:2")
    result = run_sweep(SCENES / "soft_shadows.toml", spec, quality="tiny", cache=Cache(tmp_path))
    assert [r["value"] for r in result.rows] == [0.4, 1.6]
    # a larger light: more soft-shadow error (the 'area' step grows)
    assert result.rows[1]["area_rmse"] > result.rows[0]["area_rmse"]


def test08_sweep_field_errors():
    with pytest.raises(KeyError, match="no field lights\\[5\\]"):
        set_field({"lights": [{}]}, "lights[5].radiance", 1.0)
    with pytest.raises(ValueError, match="START:STOP:COUNT"):
        parse_sweep("lights[0].radiance=1:2")
    assert parse_sweep("materials.m.shininess=5,50").values == (5.0, 50.0)


def test09_sweep_plot(tmp_path):
    from compare.analysis.sweep import STEP_KEYS, SweepResult
    from compare.report.plots import plot_sweep

    rows = tuple(
        {"value": v, "total_rmse": 0.1 * v, **{f"{k}_rmse": 0.01 * v for k in STEP_KEYS}}
        for v in (1.0, 2.0, 3.0)
    )
    out = plot_sweep(SweepResult("s", "lights[0].shape.size", rows), tmp_path / "sweep.png")
    assert out.stat().st_size > 1000


@pytest.mark.slow
def test_accepted_approximations_reach_the_provenance_and_the_page(tmp_path):
    """An import approximation accepted with --approximate is listed in the
    comparison's provenance and on the scene page, once per approximation."""
    from pathlib import Path

    from compare.analysis.comparison import compare_scene
    from compare.render.cache import Cache
    from compare.report.build import render_scene_page
    from compare.scene import LoadOptions, read_document

    path = Path(__file__).resolve().parents[1] / "scene" / "data" / "xml_approx" / "tiles_tent.xml"
    scene = read_document(path, LoadOptions(approximate=True)).parse()
    c = compare_scene(scene, quality="tiny", cache=Cache(enabled=False))
    (said,) = c.provenance["approximations"]
    assert "tent reconstruction filter" in said
    html = render_scene_page(c, tmp_path / "tiles").read_text()
    assert "Import approximations accepted (--approximate)" in html and "tent" in html


def test_the_headline_says_why_it_names_no_largest_effect():
    """No largest effect: "none beyond the reference noise" only when the
    images agree or no step is beyond noise; when steps are beyond noise but
    each alone would make the total error larger (studio_spheres: model
    mismatch and material model cancel), the headline says that instead."""
    from types import SimpleNamespace  # noqa: PLC0415 - only this test fakes a comparison

    from compare.analysis.comparison import NO_EFFECT, NO_SINGLE_EFFECT, SceneComparison  # noqa: PLC0415

    def fake(agree, beyond):
        steps = [SimpleNamespace(beyond_noise=b) for b in beyond]
        return SimpleNamespace(agrees=lambda: agree, attribution=SimpleNamespace(steps=steps))

    assert SceneComparison._no_largest(fake(True, [True])) == NO_EFFECT
    assert SceneComparison._no_largest(fake(False, [False, False])) == NO_EFFECT
    assert SceneComparison._no_largest(fake(False, [False, True])) == NO_SINGLE_EFFECT
    assert "would increase the total error" in NO_SINGLE_EFFECT
