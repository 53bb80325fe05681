"""Validation against Lambertian ground truth: the true Phong renderer is
accepted, deliberately wrong ones are rejected by the same test."""

import subprocess
import sys

import numpy as np
import pytest
from scipy import stats

from compare.render.phong import PhongOptions
from compare.scene import load_scene
from compare.analysis.validation import (
    FAULTS,
    HIGHLIGHT_SHARE,
    INDEPENDENT_MAX_REJECTED,
    MODES,
    REGION_MODES,
    REGIONS,
    validate_scene,
    validation_setup,
)
from compare.shading.phong import FAULTY_LOBES

from tests.conftest import ROOT, SCENES
from tests.helpers import write_evidence

DIFFUSE = ["lambert_plane.toml", "lambert_sphere.toml", "validation/sphere_light.toml"]
SPECULAR = "validation/specular_spheres.toml"
#: Every light type the renderer shades, each with the normalized model
#: (the faults once missed directional lights and emitter lobes).
LIGHT_TYPES = [
    "validation/disk_light.toml",
    "validation/directional_glossy.toml",
    "validation/spot_light.toml",
    "validation/alpha_sphere.toml",
]


def _small(name, spp=16):
    from dataclasses import replace

    scene = load_scene(SCENES / name)
    cam = replace(scene.camera, width=scene.camera.width // 2, height=scene.camera.height // 2)
    return replace(scene, camera=cam, render=replace(scene.render, spp=spp))


ARTIFACTS = ROOT / "test-artifacts"
#: The validation scenes with a specular lobe (the normalized model).
SPECULAR_SCENES = [SPECULAR] + LIGHT_TYPES
#: The faults of the light terms and cosines, which every scene shows.
LIGHT_FAULTS = [f for f in FAULTS if f not in FAULTY_LOBES]
PIXEL_MODES = [m for m in MODES if m not in REGION_MODES]


def _accepted(result, reference_name):
    """Assert that every test passed; on failure write the evidence first."""
    if not result.passed:
        from compare.render.ladder import render_matched

        scene = _small(reference_name) if isinstance(reference_name, str) else reference_name
        ref, _ = render_matched(scene, materials=result.materials)
        per_pixel = {m: t for m, t in result.tests.items() if t.unit != "region"}
        write_evidence(per_pixel, ref, ARTIFACTS, name=f"validation_{result.scene}")
    assert result.passed, result.verdict


@pytest.mark.parametrize("name", DIFFUSE + [SPECULAR] + LIGHT_TYPES)
def test01_true_model_accepted(name):
    result = validate_scene(_small(name))
    assert set(result.tests) == set(MODES)
    _accepted(result, name)
    for mode, t in result.tests.items():
        assert t.n_pixels > 0 and not t.nothing_tested
        # per pixel thousands of tests; per region (REGIONS) x 3 channels
        assert t.n_tests > 100 if mode in PIXEL_MODES else t.n_tests + t.n_exact >= 3


def test02_setup_per_scene():
    assert validation_setup(load_scene(SCENES / "lambert_sphere.toml")) == ("phong", "diffuse")
    assert validation_setup(load_scene(SCENES / SPECULAR)) == ("normalized", "phong")
    for name in LIGHT_TYPES:
        assert validation_setup(load_scene(SCENES / name)) == ("normalized", "phong")


@pytest.mark.parametrize("fault", LIGHT_FAULTS)
@pytest.mark.parametrize("name", DIFFUSE + [SPECULAR] + LIGHT_TYPES)
def test03_wrong_models_rejected_by_both_tests(name, fault):
    result = validate_scene(_small(name), fault=fault)
    assert not result.passed
    for mode in PIXEL_MODES:
        t = result.tests[mode]
        assert not t.passed, f"{fault} on {name} was not rejected by the {mode} test: {t.verdict}"
        # rejected by the statistics, not by one stray pixel: more tests reject
        # than the independent test's rule lets pass
        assert t.n_rejected > INDEPENDENT_MAX_REJECTED * t.n_tests, (mode, t.verdict)
    # the paired region test sees them too (a light fault is everywhere)
    assert not result.tests["shared regions"].passed, result.tests["shared regions"].verdict


def _region_row(t, name):
    return t.params["regions"].index(name)


#: Rejection figures of test03b, printed at the end of the session's run.
LOBE_FIGURES = []


@pytest.mark.slow
@pytest.mark.parametrize("fault", list(FAULTY_LOBES))
@pytest.mark.parametrize("name", SPECULAR_SCENES)
def test03b_lobe_faults_rejected_at_preview(name, fault, capsys):
    """The faults inside the specular lobe's formula (a lobe 5 % too bright,
    (n + 1) for (n + 2), the exponent n - 1, an extra cos(theta_i)) give finite
    values; at the scene files' own resolution and spp (quality preview) the
    validation rejects each on every scene with a specular lobe, through the
    paired test of the highlight region (before the region tests, the lobe 10 %
    too bright passed on directional_glossy, disk_light and spot_light)."""
    scene = load_scene(SCENES / name)
    result = validate_scene(scene, fault=fault)
    assert not result.passed, result.verdict
    t = result.tests["shared regions"]
    row = _region_row(t, "highlight")
    assert t.rejected[row].all(), t.verdict  # X, Y and Z of the highlight
    p_highlight = float(np.max(t.p_values[row]))
    assert p_highlight < t.threshold
    with capsys.disabled():
        print(
            f"\n{scene.name} {fault}: shared regions highlight max p {p_highlight:.2g}, "
            f"|t| {float(np.min(np.abs(t.statistic[row]))):.3g}; rejected "
            + ", ".join(f"{m} {r.n_rejected}/{r.n_tests}" for m, r in result.tests.items())
        )


def test03c_true_model_passes_where_the_faults_fail():
    """The counterpart of test03b at preview: the true model on the same scene
    passes every test, its highlight's paired |t| far below the threshold."""
    result = validate_scene(load_scene(SCENES / "validation/directional_glossy.toml"))
    assert result.passed, result.verdict
    t = result.tests["shared regions"]
    assert t.params["regions"][0] == "highlight"
    assert float(np.max(np.abs(t.statistic[0]))) < 1.0


@pytest.mark.slow
def test03d_cli_rejects_a_lobe_fault_on_every_specular_scene():
    """``lighting-compare validate --inject-fault lobe-norm-n+1`` (the smallest
    of the lobe faults: -1.6 % of the lobe at n = 60) exits 1 with every
    specular scene FAIL, at the scenes' own resolution and spp."""
    cmd = [sys.executable, "-m", "compare", "validate", "--quiet", "--json"]
    cmd += ["--inject-fault", "lobe-norm-n+1"] + [str(SCENES / n) for n in SPECULAR_SCENES]
    res = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    assert res.returncode == 1, res.stdout + res.stderr
    import json

    rows = json.loads(res.stdout)
    by_scene = {}
    for row in rows:
        by_scene.setdefault(row["scene"], []).append(row)
    assert len(by_scene) == len(SPECULAR_SCENES)
    for scene, scene_rows in by_scene.items():
        regions = [r for r in scene_rows if r["mode"] == "shared regions"]
        assert regions and regions[0]["verdict"] == "FAIL", (scene, scene_rows)


def test04_a_fault_is_another_model_not_a_patched_module():
    """Rendering with a fault changes no module: the true model renders the
    same image before and after, and the fault model is a different value."""
    from compare.render.phong import render_phong
    from compare.shading import phong as pm
    from compare.shading.model import TRUE, fault_model

    scene = _small("lambert_plane.toml", spp=2)
    before = render_phong(scene, pixel_centers=True).image
    wrong = render_phong(scene, shading=fault_model("no-pi"), pixel_centers=True).image
    after = render_phong(scene, pixel_centers=True).image
    assert (before == after).all() and not np.allclose(wrong, before)
    assert fault_model(None) is TRUE and TRUE.point_light_term is pm.point_light_term
    with pytest.raises(ValueError, match="unknown fault"):
        fault_model("no-such")


def test05_classic_specular_is_not_the_normalized_brdf():
    """The lecture's specular term is not the BRDF of the plugin: validating
    the specular scene with the classic model must fail."""
    result = validate_scene(
        _small(SPECULAR), phong_options=PhongOptions("phong", "hard", "center", "off")
    )
    assert not result.passed


def test06_wrong_shadow_mode_rejected():
    """No shadows where the reference has them: rejected (the sphere shadows the plane)."""
    result = validate_scene(
        _small(SPECULAR), phong_options=PhongOptions("normalized", "none", "center", "off")
    )
    assert not result.passed


@pytest.mark.slow
def test07_cli_validate_exit_codes():
    cmd = [
        sys.executable,
        "-m",
        "compare",
        "validate",
        "--quiet",
        "--spp",
        "8",
        str(SCENES / "lambert_plane.toml"),
        str(SCENES / SPECULAR),
    ]
    ok = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    assert ok.returncode == 0, ok.stdout + ok.stderr
    assert "max |z|" in ok.stdout and "pass" in ok.stdout
    bad = subprocess.run(
        cmd + ["--inject-fault", "no-pi"], capture_output=True, text=True, cwd=ROOT
    )
    assert bad.returncode == 1 and "FAIL" in bad.stdout


def test08_nothing_tested_is_not_a_pass():
    """A scene whose every pixel sees the emitter (or nothing) has 0 tests: FAIL, not PASS."""
    from compare.scene import parse_scene

    scene = parse_scene(
        {
            "description": "the camera looks straight into a big area light",
            "camera": {
                "origin": [0, 0, 0],
                "target": [0, 0, -1],
                "fov": 10,
                "width": 8,
                "height": 8,
            },
            "materials": {"grey": {"kd": 0.5}},
            "shapes": [],
            "lights": [
                {
                    "type": "area",
                    "radiance": 1.0,
                    "shape": {
                        "type": "rectangle",
                        "size": 10.0,
                        "transform": [{"translate": [0, 0, -1]}],
                    },
                }
            ],
        }
    )
    result = validate_scene(scene, spp=4)
    assert result.tests == {} and not result.passed and result.nothing_tested
    assert [row["verdict"] for row in result.rows()] == ["FAIL (nothing tested)"]
    assert result.verdict.startswith("FAIL (nothing tested)")
    assert "no pixel to test" in result.verdict


def _fake_render(m1, var=None, spp=8, batches=None):
    """A Render of XYZ moments m1 (and per-pixel variances var of the mean)."""
    from dataclasses import replace as _replace

    from compare.render.passes import Render

    m1 = np.asarray(m1, np.float32)
    var = np.zeros_like(m1) if var is None else np.asarray(var, np.float32)
    m2 = m1 * m1 + var * (spp - 1)
    render = Render(m1.copy(), spp, 0, 0.0, {}, m1, m2)
    if batches is not None and "batch_xyz" in Render.__dataclass_fields__:
        render = _replace(render, batch_xyz=np.asarray(batches, np.float32))
    return render


def test08b_black_reference_is_nothing_tested_everywhere():
    """A black R0 against a black Phong render (every unit zero-variance and 0):
    the shared test (what ``compare`` and the report show), a HypothesisTest
    and a ValidationResult all say FAIL (nothing tested), never "PASS: 0 of 0"."""
    from compare.analysis.statistics import region_test
    from compare.analysis.validation import ValidationResult, shared_test

    black = _fake_render(np.zeros((6, 8, 3)))
    t = shared_test(black, black)
    assert not t.passed and t.nothing_tested and t.n_tests == 0
    assert t.verdict.startswith("FAIL (nothing tested)"), t.verdict
    empty = {"empty": np.zeros((4, 4), bool)}  # every pixel masked: no unit to test
    masked = region_test(np.ones((4, 4, 3)), np.ones((4, 4, 3)), np.ones((4, 4, 3)), regions=empty)
    assert masked.nothing_tested and masked.verdict.startswith("FAIL (nothing tested)")
    result = ValidationResult("black", "normalized", "phong", 8, {"shared": t})
    assert not result.passed and result.verdict.startswith("FAIL (nothing tested)")
    assert [row["verdict"] for row in result.rows()] == ["FAIL (nothing tested)"]
    # a black reference against a lit test image is a difference, not "nothing"
    lit = shared_test(black, _fake_render(np.full((6, 8, 3), 0.5)))
    assert (
        not lit.passed
        and not lit.nothing_tested
        and lit.verdict.startswith("FAIL: the images differ")
    )
    assert "pixel (x, y) = (" in lit.verdict and "channel" in lit.verdict


@pytest.mark.parametrize(
    "extra, field",
    [
        ({"attenuation": [1.0, 0.0, 0.5]}, "lights[0].attenuation"),
        ({"falloff": "opengl", "spot_exponent": 4.0}, "lights[0].falloff"),
    ],
)
def test_phong_only_lights_are_refused(tmp_path, extra, field):
    """Distance attenuation and the opengl falloff are not Mitsuba's: validate
    refuses them with exit 2, before any render, naming the field."""
    import subprocess
    import sys
    import tomllib

    from compare.analysis.validation import phong_only_problems
    from compare.scene import SceneError, parse_scene

    data = tomllib.loads((SCENES / "validation/spot_light.toml").read_text())
    data["lights"][0].update(extra)
    if "falloff" not in extra:
        data["lights"][0].pop("falloff")
    scene = parse_scene(data, name="refused")
    assert [p.split(":")[0] for p in phong_only_problems(scene)] == [field]
    with pytest.raises(SceneError, match=field.replace("[", r"\[").replace("]", r"\]")):
        validate_scene(scene)
    assert phong_only_problems(load_scene(SCENES / "validation/spot_light.toml")) == []
    # the command line: exit 2, naming the file and the field, nothing rendered
    text = (SCENES / "validation/spot_light.toml").read_text()
    if "falloff" in extra:
        text = text.replace('falloff = "mitsuba"', 'falloff = "opengl"\nspot_exponent = 4.0')
    else:
        text += "attenuation = [1.0, 0.0, 0.5]\n"
    path = tmp_path / "refused.toml"
    path.write_text(text)
    res = subprocess.run(
        [sys.executable, "-m", "compare", "validate", str(path)],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert res.returncode == 2, res.stderr
    assert f"{path}: {field}:" in res.stderr and "Traceback" not in res.stderr
    assert "R0:" not in res.stderr and "spp" not in res.stdout


@pytest.mark.parametrize(
    "wrong",
    [
        {"transparent_shadows": "blocked"},
        {"transparency": "opaque"},
        {"transparency": "refract"},
        {"depth": 1},
    ],
)
def test12_other_transparency_models_are_rejected_on_the_alpha_scene(wrong):
    """R0 traces the alpha model with scaled shadows (mask, opacity 1 - kt):
    the default Phong options pass (test01); blocking the shadows, ignoring
    kt, refracting, or passing fewer surfaces are other models and fail."""
    from dataclasses import replace

    scene = _small("validation/alpha_sphere.toml")
    options = PhongOptions("normalized", "hard", "center", "off")
    result = validate_scene(scene, phong_options=replace(options, **wrong))
    for mode, t in result.tests.items():
        assert not t.passed, (wrong, mode, t.verdict)


# ------------------------------------------------------------------ regions


@pytest.mark.parametrize("name", ["lambert_sphere.toml", SPECULAR, "validation/spot_light.toml"])
def test13_regions_partition_the_lit_pixels(name):
    """The regions are disjoint, named in REGIONS' order; the highlight is where
    the specular-only render carries more than HIGHLIGHT_SHARE of the image,
    and only where the scene has a specular lobe."""
    from compare.analysis.validation import specular_only, validation_regions
    from compare.render.phong import render_phong_pass
    from compare.shading.model import TRUE

    scene = _small(name)
    options = PhongOptions("normalized", "hard", "center", "off")
    regions = validation_regions(scene, options)
    assert list(regions) == [r for r in REGIONS if r in regions]
    stack = np.stack(list(regions.values()))
    assert stack.sum(axis=0).max() == 1  # disjoint
    assert ("highlight" in regions) == (name != "lambert_sphere.toml")
    assert "lit" in regions
    if name != "lambert_sphere.toml":  # spheres on a floor: their shadows
        assert "shadow" in regions and "shadow edge" in regions
    # the highlight from an independent specular-only render at many spp: the
    # region's pixels carry a large specular share there too
    full = render_phong_pass(scene, {"p": options}, spp=64, seed=77).renders["p"].m1_xyz[..., 1]
    spec = (
        render_phong_pass(scene, {"p": options}, spp=64, seed=77, shading=specular_only(TRUE))
        .renders["p"]
        .m1_xyz[..., 1]
    )
    if "highlight" in regions:
        share = spec[regions["highlight"]] / full[regions["highlight"]]
        assert np.median(share) > HIGHLIGHT_SHARE
        assert (
            np.median(spec[regions["lit"]] / np.maximum(full[regions["lit"]], 1e-12))
            < HIGHLIGHT_SHARE
        )


def test14_specular_only_is_the_render_with_kd_zero():
    """specular_only(TRUE) renders what the scene renders with every kd = 0 (the
    honest highlight map: the same formulas, the diffuse terms removed)."""
    from dataclasses import replace

    from compare.analysis.validation import specular_only
    from compare.render.phong import render_phong
    from compare.shading.model import TRUE

    scene = _small(SPECULAR, spp=4)
    options = PhongOptions("normalized", "hard", "center", "off")
    no_kd = replace(
        scene,
        materials={k: replace(m, kd=(0.0, 0.0, 0.0)) for k, m in scene.materials.items()},
    )
    a = render_phong(scene, options, shading=specular_only(TRUE), pixel_centers=True).image
    b = render_phong(no_kd, options, pixel_centers=True).image
    assert a.max() > 0.1
    np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-7)


def test15_separate_batches_give_the_same_verdicts():
    """Without the renders' own batch means, the paired test renders its batches
    separately (R0 and Phong alike per batch seed): the true model passes, the
    lobe fault fails."""
    scene = _small("validation/spot_light.toml")
    ok = validate_scene(scene, batches="separate", modes=("shared regions",))
    assert ok.passed, ok.verdict
    assert "separate" in ok.tests["shared regions"].params["batch_source"]
    bad = validate_scene(scene, batches="separate", modes=("shared regions",), fault="specular+5%")
    assert not bad.passed, bad.verdict
    with pytest.raises(ValueError, match="batches"):
        validate_scene(scene, batches="sometimes")


def test16_shared_test_with_the_scene_adds_the_region_test():
    """shared_test(..., scene=) (the compare path's validation) runs the region
    test beside the per-pixel one, folding both into one verdict."""
    from compare.analysis.validation import shared_test
    from compare.render.ladder import render_matched
    from compare.render.phong import render_phong_pass
    from compare.shading.model import fault_model

    scene = load_scene(SCENES / "validation/directional_glossy.toml")
    ref, _ = render_matched(scene, materials="phong")
    options = PhongOptions("normalized", "hard", "center", "off")
    verdicts = {}
    for fault in (None, "specular+5%"):
        phong = render_phong_pass(
            scene,
            {"p": options},
            spp=ref.spp,
            seed=ref.seed,
            masks=("emitter",),
            shading=fault_model(fault),
        )
        mask = phong.masks["emitter"] == 0
        plain = shared_test(ref, phong.renders["p"], mask=mask)
        both = shared_test(ref, phong.renders["p"], mask=mask, scene=scene)
        assert "regions" in both.params and both.n_tests == plain.n_tests
        assert "per pixel:" in both.verdict and "; regions:" in both.verdict
        verdicts[fault] = (plain.passed, both.passed)
    assert verdicts[None] == (True, True)
    # per pixel the brighter lobe passes at preview; the regions catch it
    assert verdicts["specular+5%"][1] is False


#: Seeds of the false-alarm test.
FALSE_ALARM_SEEDS = 20
#: The false-alarm rate the module documents for one scene (3 families at 1 %).
DOCUMENTED_RATE = 0.03


@pytest.mark.slow
def test17_false_alarm_rate_of_a_correct_renderer(capsys):
    """A correct renderer over 20 seeds on every validation scene (half size,
    16 spp): the number of failed scenes is within what the documented rate
    (at most 3 %) allows (its 99.9 % binomial quantile), and the independent
    region test's p-values (Y channel) are calibrated: the fraction below 0.1
    within 4 binomial standard deviations of 0.1. Prints the observed rates."""
    from compare.analysis.validation import default_validation_scenes

    paths = default_validation_scenes(SCENES)
    failed = {m: 0 for m in MODES}
    scenes_failed = runs = 0
    p_y = []
    for path in paths:
        name = str(path.relative_to(SCENES))
        scene = _small(name)
        for k in range(FALSE_ALARM_SEEDS):
            result = validate_scene(scene, seed=1000 + 7919 * k)
            runs += 1
            scenes_failed += not result.passed
            for mode, t in result.tests.items():
                failed[mode] += not t.passed
            t = result.tests["independent regions"]
            p = t.p_values[:, 1]
            p_y.extend(float(x) for x in p[np.isfinite(p) & ~np.isnan(t.statistic[:, 1])])
    p_y = np.array(p_y)
    low = float((p_y < 0.1).mean())
    bound = int(stats.binom.ppf(0.999, runs, DOCUMENTED_RATE))
    with capsys.disabled():
        print(
            f"\nfalse alarms over {FALSE_ALARM_SEEDS} seeds x {len(paths)} scenes: "
            f"{scenes_failed}/{runs} scenes ({scenes_failed / runs:.1%}); per test "
            + ", ".join(f"{m} {n}/{runs}" for m, n in failed.items())
            + f"; independent regions P(p < 0.1) = {low:.3f} over {len(p_y)} region tests"
        )
    assert scenes_failed <= bound, (scenes_failed, runs, bound)
    assert abs(low - 0.1) <= 4 * np.sqrt(0.1 * 0.9 / len(p_y)), (low, len(p_y))
