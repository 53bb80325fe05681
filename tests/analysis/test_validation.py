"""Validation against Lambertian ground truth: the true Phong renderer is
accepted, deliberately wrong ones are rejected by the same test."""

import subprocess
import sys

import numpy as np
import pytest

from compare.render.phong import PhongOptions
from compare.scene import load_scene
from compare.analysis.validation import (
    FAULTS,
    INDEPENDENT_MAX_REJECTED,
    MODES,
    validate_scene,
    validation_setup,
)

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


def _accepted(result, reference_name):
    """Assert that every test passed; on failure write the evidence first."""
    if not result.passed:
        from compare.render.ladder import render_matched

        scene = _small(reference_name) if isinstance(reference_name, str) else reference_name
        ref, _ = render_matched(scene, materials=result.materials)
        write_evidence(result.tests, ref, ARTIFACTS, name=f"validation_{result.scene}")
    assert result.passed, result.verdict


@pytest.mark.parametrize("name", DIFFUSE + [SPECULAR] + LIGHT_TYPES)
def test01_true_model_accepted(name):
    result = validate_scene(_small(name))
    assert set(result.tests) == set(MODES)
    _accepted(result, name)
    for t in result.tests.values():
        assert t.n_pixels > 0 and t.n_tests > 100


def test02_setup_per_scene():
    assert validation_setup(load_scene(SCENES / "lambert_sphere.toml")) == ("phong", "diffuse")
    assert validation_setup(load_scene(SCENES / SPECULAR)) == ("normalized", "phong")
    for name in LIGHT_TYPES:
        assert validation_setup(load_scene(SCENES / name)) == ("normalized", "phong")


@pytest.mark.parametrize("fault", FAULTS)
@pytest.mark.parametrize("name", DIFFUSE + [SPECULAR] + LIGHT_TYPES)
def test03_wrong_models_rejected_by_both_tests(name, fault):
    result = validate_scene(_small(name), fault=fault)
    for mode, t in result.tests.items():
        assert not t.passed, f"{fault} on {name} was not rejected by the {mode} test: {t.verdict}"
        # rejected by the statistics, not by one stray pixel: more tests reject
        # than the independent test's rule lets pass
        assert t.n_rejected > INDEPENDENT_MAX_REJECTED * t.n_tests, (mode, t.verdict)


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
    assert result.tests == {} and not result.passed
    assert [row["verdict"] for row in result.rows()] == ["FAIL (nothing tested)"]
    assert "no pixel to test" in result.verdict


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
