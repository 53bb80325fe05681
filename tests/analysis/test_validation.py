"""Validation against Lambertian ground truth: the true Phong renderer is
accepted, deliberately wrong ones are rejected by the same test."""

import subprocess
import sys

import pytest

from compare.render.phong import PhongOptions
from compare.scene import load_scene
from compare.analysis.validation import FAULTS, injected_fault, validate_scene, validation_setup

from tests.conftest import ROOT, SCENES

DIFFUSE = ["lambert_plane.toml", "lambert_sphere.toml"]
SPECULAR = "validation/specular_spheres.toml"


def _small(name, spp=16):
    from dataclasses import replace

    scene = load_scene(SCENES / name)
    cam = replace(scene.camera, width=scene.camera.width // 2, height=scene.camera.height // 2)
    return replace(scene, camera=cam, render=replace(scene.render, spp=spp))


@pytest.mark.parametrize("name", DIFFUSE + [SPECULAR])
def test01_true_model_accepted(name):
    result = validate_scene(_small(name))
    assert result.passed, result.test.verdict
    assert result.test.n_pixels > 0 and result.test.n_tests > 100


def test02_setup_per_scene():
    assert validation_setup(load_scene(SCENES / "lambert_sphere.toml")) == ("phong", "diffuse")
    assert validation_setup(load_scene(SCENES / SPECULAR)) == ("normalized", "phong")


@pytest.mark.parametrize("fault", FAULTS)
@pytest.mark.parametrize("name", DIFFUSE + [SPECULAR])
def test03_wrong_models_rejected(name, fault):
    result = validate_scene(_small(name), fault=fault)
    assert not result.passed, f"{fault} on {name} was not rejected: {result.test.verdict}"
    assert result.test.fraction_rejected > 0.05


def test04_fault_is_undone_after_the_block():
    from compare.shading import phong as pm
    before = pm.point_light_term
    with injected_fault("no-pi"):
        assert pm.point_light_term is not before
    assert pm.point_light_term is before


def test05_classic_specular_is_not_the_normalized_brdf():
    """The lecture's specular term is not the BRDF of the plugin: validating
    the specular scene with the classic model must fail."""
    result = validate_scene(_small(SPECULAR), phong_options=PhongOptions("phong", "hard", "center", "off"))
    assert not result.passed


def test06_wrong_shadow_mode_rejected():
    """No shadows where the reference has them: rejected (the sphere shadows the plane)."""
    result = validate_scene(_small(SPECULAR), phong_options=PhongOptions("normalized", "none", "center", "off"))
    assert not result.passed


@pytest.mark.slow
def test07_cli_validate_exit_codes():
    cmd = [sys.executable, "-m", "compare", "validate", "--quiet", "--spp", "8",
           str(SCENES / "lambert_plane.toml"), str(SCENES / SPECULAR)]
    ok = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    assert ok.returncode == 0, ok.stdout + ok.stderr
    assert "max |z|" in ok.stdout and "pass" in ok.stdout
    bad = subprocess.run(cmd + ["--inject-fault", "no-pi"], capture_output=True, text=True, cwd=ROOT)
    assert bad.returncode == 1 and "FAIL" in bad.stdout
