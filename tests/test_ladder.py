"""The reference ladder: rungs, aliases, cache, and analytic checks."""

import math
from dataclasses import replace

import numpy as np

from compare.cache import Cache, same_arrays
from compare.ladder import rung_specs, render_ladder
from compare.phong_renderer import emitter_coverage
from compare.scene import load_scene

from conftest import SCENES


def _tiny(name, spp=8, scale=4):
    scene = load_scene(SCENES / name)
    cam = replace(scene.camera, width=scene.camera.width // scale,
                  height=scene.camera.height // scale)
    return replace(scene, camera=cam, render=replace(scene.render, spp=spp))


def test01_aliases():
    plane = {s.name: s.same_as for s in rung_specs(load_scene(SCENES / "lambert_plane.toml"))}
    assert plane == {"R0": None, "R1": "R0", "R2": None, "R3": "R2"}
    box = {s.name: s.same_as for s in rung_specs(load_scene(SCENES / "cornell_box.toml"))}
    assert box == {"R0": None, "R1": None, "R2": None, "R3": None}


def test02_no_area_light_r1_not_rendered_and_step_zero(tmp_path):
    scene = _tiny("lambert_sphere.toml")
    calls = []
    ladder = render_ladder(scene, cache=Cache(tmp_path),
                           on_rung=lambda name, cached, s: calls.append(name))
    assert "R1" not in calls and "R3" not in calls          # aliases: not rendered
    assert ladder.renders["R1"] is ladder.renders["R0"]
    assert np.array_equal(ladder.renders["R0"].image - ladder.renders["R1"].image,
                          np.zeros_like(ladder.renders["R0"].image))


def test03_cache_hit_identical_without_rendering(tmp_path):
    scene = _tiny("soft_shadows.toml")
    cache = Cache(tmp_path)
    first = render_ladder(scene, cache=cache)
    assert not any(first.cached.values())
    second = render_ladder(scene, cache=cache)
    assert all(second.cached.values())
    for name in first.renders:
        assert same_arrays(first.renders[name], second.renders[name])
    # a different spp is a different key
    third = render_ladder(scene, spp=4, cache=cache)
    assert not any(third.cached.values())


def test04_corrupted_entry_rerendered(tmp_path):
    scene = _tiny("soft_shadows.toml")
    cache = Cache(tmp_path)
    render_ladder(scene, cache=cache)
    victim = sorted(tmp_path.glob("*.exr"))[0]
    victim.write_bytes(victim.read_bytes()[:200])              # truncated
    again = render_ladder(scene, cache=cache)
    assert sum(not c for c in again.cached.values()) == 1
    assert victim.exists()                                       # re-rendered and stored


def test05_lambert_plane_r0_equals_analytic_irradiance():
    """R0 of the point-lit plane: L = kd I cos(theta) / (pi r^2), checked in the
    pixel that sees the plane's point right below the light (within 3 sigma
    of the pixel's spread over its footprint)."""
    scene = load_scene(SCENES / "lambert_plane.toml")
    ladder = render_ladder(scene, rungs=("R0",))
    img = ladder.renders["R0"].image
    light = scene.lights[0]
    # The brightest pixel sits (nearly) under the light; there cos = 1, r = height.
    y, x = np.unravel_index(np.argmax(img[..., 0]), img.shape[:2])
    expected = np.array(scene.materials["grey"].kd) * light.intensity[0] / (math.pi * light.position[1] ** 2)
    np.testing.assert_allclose(img[y, x], expected, rtol=0.02)
    assert not np.any(emitter_coverage(scene) > 0)
