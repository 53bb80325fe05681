"""compare.render.matched: rung R0's integrator, every light summed per sample."""

from dataclasses import replace

import numpy as np

from compare.render.compile import compile_scene, sphere_shells
from compare.render.matched import MatchedDirectIntegrator
from compare.render.passes import render_mitsuba, run_moment
from compare.render.phong import PhongOptions, render_phong_pass
from compare.scene import load_scene, parse_scene

from tests.conftest import SCENES


def _small(name, width=32, height=24, spp=8):
    scene = load_scene(SCENES / name)
    return replace(
        scene,
        camera=replace(scene.camera, width=width, height=height),
        render=replace(scene.render, spp=spp),
    )


def test01_camera_samples_are_shared_with_the_phong_renderer():
    """Same seed and spp: the matched integrator and the Phong renderer put their
    camera samples at the same places (the mean ray direction of every pixel is
    bit-identical); another seed moves them."""
    scene = _small("validation/specular_spheres.toml")
    r0 = run_moment(
        compile_scene(scene, area_lights="center").mi_scene,
        MatchedDirectIntegrator.create(aovs=("ray",)),
        spp=8,
        seed=3,
    )
    phong = render_phong_pass(scene, {"p": PhongOptions()}, spp=8, seed=3, masks=("ray",))
    other = render_phong_pass(scene, {"p": PhongOptions()}, spp=8, seed=4, masks=("ray",))
    ray = np.stack([r0.aov(f"ray.{c}") for c in "xyz"], axis=-1)
    assert np.array_equal(ray, phong.masks["ray"])
    assert not np.array_equal(ray, other.masks["ray"])


def test02_sum_of_lights_equals_mitsuba_direct_in_expectation():
    """Two point lights: the matched integrator (every light per sample) and
    Mitsuba's direct (one light picked per sample) estimate the same image; the
    matched one has the smaller variance, and both agree within 4 sigma per pixel."""
    scene = _small("lambert_sphere.toml", 24, 18, 64)
    compiled = compile_scene(scene, materials="diffuse", area_lights="center")
    matched = run_moment(compiled.mi_scene, MatchedDirectIntegrator.create(), spp=64, seed=1)
    matched = matched.render({})
    direct = render_mitsuba(compiled, integrator={"type": "direct"}, spp=64, seed=2)
    var = matched.variance_of_mean_xyz() + direct.variance_of_mean_xyz()
    diff = np.abs(matched.m1_xyz - direct.m1_xyz)
    assert (diff <= 4 * np.sqrt(var) + 1e-6).mean() > 0.995
    assert matched.variance_of_mean_xyz().sum() < direct.variance_of_mean_xyz().sum()
    assert matched.image.mean() > 0.01


def test03_sphere_light_is_a_point_in_its_shell():
    """A sphere light's R0 stand-in shines (shadow rays stop at the shell), and the
    same render without the shell rule is black: the shell hides the point."""
    scene = _small("validation/sphere_light.toml")
    compiled = compile_scene(scene, materials="diffuse", area_lights="center")
    shells = sphere_shells(scene)
    assert list(shells.values()) == [0.25]
    lit = (
        run_moment(compiled.mi_scene, MatchedDirectIntegrator.create(shells=shells), spp=4, seed=1)
        .render({})
        .image
    )
    dark = (
        run_moment(compiled.mi_scene, MatchedDirectIntegrator.create(), spp=4, seed=1)
        .render({})
        .image
    )
    assert lit.mean() > 0.02 and dark.max() == 0.0


def test04_a_directional_light_and_its_shadow():
    """A directional light of irradiance E0 straight down on a white floor (kd 1)
    gives L = E0 / pi where the floor is unshadowed (Mitsuba's diffuse BSDF)."""
    scene = parse_scene(
        {
            "description": "sun on a floor",
            "camera": {
                "origin": [0, 3, 3],
                "target": [0, 0, 0],
                "fov": 30,
                "width": 16,
                "height": 12,
            },
            "materials": {"white": {"kd": 1.0}},
            "shapes": [
                {
                    "type": "rectangle",
                    "material": "white",
                    "size": 20.0,
                    "transform": [{"rotate": {"axis": [1, 0, 0], "angle": -90}}],
                }
            ],
            "lights": [{"type": "directional", "direction": [0, -1, 0], "irradiance": 2.0}],
        }
    )
    compiled = compile_scene(scene, materials="diffuse", area_lights="center")
    img = (
        run_moment(compiled.mi_scene, MatchedDirectIntegrator.create(), spp=2, seed=1)
        .render({})
        .image
    )
    np.testing.assert_allclose(img, 2.0 / np.pi, rtol=1e-5)
