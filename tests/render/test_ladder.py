"""The reference ladder: rungs, aliases, cache, and analytic checks."""

import math
from dataclasses import replace

import numpy as np
import pytest

from compare.render.cache import Cache
from compare.render.ladder import RUNG_NAMES, render_ladder, rung_specs
from compare.scene import load_scene

from tests.conftest import SCENES
from tests.helpers import same_arrays


def _tiny(name, spp=8, scale=4):
    scene = load_scene(SCENES / name)
    cam = replace(
        scene.camera, width=scene.camera.width // scale, height=scene.camera.height // scale
    )
    return replace(scene, camera=cam, render=replace(scene.render, spp=spp))


def test01_aliases():
    """Which rung repeats which, per scene (none of these has a sky: R0E is R0;
    with a sky, tests/render/test_environment_step.py)."""
    plane = {s.name: s.same_as for s in rung_specs(load_scene(SCENES / "lambert_plane.toml"))}
    assert plane == {
        "R0": None,
        "R0E": "R0",
        "R1": "R0E",
        "R2": None,
        "R2T": "R2",
        "R3": "R2T",
        "R4": "R3",
        "RF": "R4",  # RF only for an approximated Mitsuba file (test_file_reference.py)
    }
    box = {s.name: s.same_as for s in rung_specs(load_scene(SCENES / "cornell_box.toml"))}
    assert box == {
        "R0": None,
        "R0E": "R0",
        "R1": None,
        "R2": None,
        "R2T": "R2",
        "R3": None,
        "R4": "R3",
        "RF": "R4",
    }
    glass = {s.name: s.same_as for s in rung_specs(load_scene(SCENES / "glass_sphere.toml"))}
    assert glass == {
        "R0": None,
        "R0E": "R0",
        "R1": None,
        "R2": None,
        "R2T": None,
        "R3": None,
        "R4": "R3",
        "RF": "R4",
    }


def test02_no_area_light_r1_not_rendered_and_step_zero(tmp_path):
    scene = _tiny("lambert_sphere.toml")
    calls = []
    ladder = render_ladder(
        scene, cache=Cache(tmp_path), on_rung=lambda name, cached, s: calls.append(name)
    )
    assert "R1" not in calls and "R3" not in calls and "R0E" not in calls  # aliases
    assert ladder.renders["R1"] is ladder.renders["R0"]
    # The attribution then has soft-shadow and environment steps of exactly 0,
    # with noise exactly 0, not beyond noise (batch noise from the renders).
    from compare.analysis.attribution import attribute
    from compare.analysis.batch_stats import batch_rgb

    images = {n: ladder.renders[n].image for n in RUNG_NAMES}
    batches = {n: batch_rgb(ladder.renders[n].batch_xyz) for n in RUNG_NAMES}
    a = attribute(
        {"P": images["R0"], "P0": images["R0"], **images},
        batches={"P": batches["R0"], "P0": batches["R0"], **batches},
    )
    for key in ("area", "environment"):
        step = a.step(key)
        assert step.rmse == 0.0 and step.energy == 0.0 and not step.beyond_noise, key
        assert step.noise_rmse == 0.0, key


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
    victim.write_bytes(victim.read_bytes()[:200])  # truncated
    again = render_ladder(scene, cache=cache)
    rendered = [s.name for s in again.specs if s.same_as is None]  # an alias shares its rung's flag
    assert sum(not again.cached[name] for name in rendered) == 1
    assert victim.exists()  # re-rendered and stored


def test05_lambert_plane_r0_equals_analytic_irradiance():
    """R0 of lambert_plane (Mitsuba, the Phong BSDF with ks = 0, direct light):
    every plane pixel's mean equals kd I cos(theta) / (pi r^2) at the pixel
    centre within 3 sigma of its own noise (the sub-pixel average of a smooth
    function differs from its centre value only to second order)."""
    from tests.render.test_phong import plane_hits

    scene = load_scene(SCENES / "lambert_plane.toml")
    r0 = render_ladder(scene, rungs=("R0",), cache=Cache(enabled=False)).renders["R0"]
    p, _, _, inside = plane_hits(scene.camera, 2.0)
    light = scene.lights[0]
    to_l = np.asarray(light.position) - p
    r2 = np.sum(to_l**2, axis=-1)
    cos = to_l[..., 1] / np.sqrt(r2)
    expected = (
        np.asarray(scene.materials["grey"].kd)
        * light.intensity[0]
        * (np.maximum(cos, 0) / (math.pi * r2))[..., None]
    )
    sigma = np.sqrt(r0.variance_of_mean_xyz()[..., 1])
    edge = np.minimum(2.0 - np.abs(p[..., 0]), 2.0 - np.abs(p[..., 2]))
    keep = inside & (edge > 0.05)  # pixels wholly on the plane
    assert keep.sum() > 0.5 * keep.size
    weights = np.array([0.212671, 0.715160, 0.072169])  # Y row of Mitsuba's RGB -> XYZ
    y_r0 = r0.image.astype(np.float64) @ weights
    y_expected = expected @ weights
    ok = np.abs(y_r0 - y_expected)[keep] <= 3 * sigma[keep] + 1e-6
    assert ok.mean() > 0.99, ok.mean()
    # a light 2 % off is told apart in most pixels
    off = np.abs(y_r0 - 1.02 * y_expected)[keep] > 3 * sigma[keep] + 1e-6
    assert off.mean() > 0.5, off.mean()


def test06_area_light_plane_r1_matches_lambert_polygon_formula():
    """The suite's area_light_plane, rung R1 (true area light, direct): the
    floor's centre under the square light of half-size a = 0.5 at height
    h = 1, Le = 1: L = kd E / pi with E = 4 (a / s) atan(a / s),
    s = sqrt(a^2 + h^2), within 3 standard errors. The camera is narrowed
    to look at that point only (same light and floor as the file)."""
    scene = load_scene(SCENES / "area_light_plane.toml")
    cam = replace(scene.camera, fov=0.5, width=3, height=3)
    scene = replace(scene, camera=cam, render=replace(scene.render, spp=4096))
    r1 = render_ladder(scene, rungs=("R1",), cache=Cache(enabled=False)).renders["R1"]
    a, h = 0.5, 1.0
    s = math.hypot(a, h)
    expected = scene.materials["floor"].kd[0] * 4 * (a / s) * math.atan(a / s) / math.pi
    value = float(r1.image[1, 1, 1])
    sigma = math.sqrt(r1.variance_of_mean_xyz()[1, 1, 1])
    assert 0 < sigma < 0.01 * expected
    assert abs(value - expected) < 3 * sigma, (value, expected, sigma)
    print(f"R1 {value:.5f}, Lambert {expected:.5f}, sigma {sigma:.2e}")
    assert abs(value - 1.02 * expected) > 3 * sigma  # 2 % off would be rejected


def _point_below(light, spp=4096):
    """A diffuse floor (kd 0.8) under ``light``, seen by a 3 x 3 camera of 0.1 degree
    aimed at the origin from the side (the centre pixel sees the floor at the origin)."""
    from compare.scene import parse_scene

    return parse_scene(
        {
            "description": "one floor point under a light",
            "camera": {
                "origin": [2.0, 0.4, 0.0],
                "target": [0.0, 0.0, 0.0],
                "fov": 0.1,
                "width": 3,
                "height": 3,
            },
            "render": {"spp": spp, "seed": 21},
            "materials": {"floor": {"kd": 0.8}},
            "shapes": [
                {
                    "type": "rectangle",
                    "material": "floor",
                    "size": 6.0,
                    "transform": [{"rotate": {"axis": [1, 0, 0], "angle": -90}}],
                }
            ],
            "lights": [light],
        }
    )


def _centre(render):
    value = float(render.image[1, 1, 1])
    sigma = math.sqrt(render.variance_of_mean_xyz()[1, 1, 1])
    return value, sigma


def test07_disk_light_r1_matches_on_axis_irradiance():
    """A disk light of radius R = 0.5 and radiance Le = 2 facing down at height
    h = 1: on its axis E = pi Le R^2 / (R^2 + h^2), so the floor's radiance is
    L = kd E / pi = kd Le R^2 / (R^2 + h^2) = 0.32 (R1, true area light), within
    3 standard errors; a disk 2 % too bright would be told apart."""
    scene = _point_below(
        {
            "type": "area",
            "radiance": 2.0,
            "shape": {
                "type": "disk",
                "radius": 0.5,
                "transform": [
                    {"rotate": {"axis": [1, 0, 0], "angle": 90}},
                    {"translate": [0.0, 1.0, 0.0]},
                ],
            },
        }
    )
    r1 = render_ladder(scene, rungs=("R1",), cache=Cache(enabled=False)).renders["R1"]
    expected = 0.8 * 2.0 * 0.25 / (0.25 + 1.0)
    value, sigma = _centre(r1)
    assert 0 < sigma < 0.005 * expected
    assert abs(value - expected) < 3 * sigma, (value, expected, sigma)
    assert abs(value - 1.02 * expected) > 3 * sigma


def test08_sphere_light_r0_and_r1_match_the_exact_point_light():
    """A sphere light of radius R = 0.2, Le = 5, centre at height d = 1 above the
    floor point: seen from outside a uniform sphere is exactly a point light of
    intensity Le pi R^2, so E = pi Le R^2 / d^2 and L = kd Le R^2 / d^2 = 0.16.
    R0 (a point emitter inside the sphere's black shell, shadow rays stopped at
    the shell) gives it exactly; R1 (the true sphere) within 3 standard errors.
    A black R0 (the proxy lost in the shell) fails."""
    scene = _point_below(
        {
            "type": "area",
            "radiance": 5.0,
            "shape": {"type": "sphere", "center": [0.0, 1.0, 0.0], "radius": 0.2},
        }
    )
    ladder = render_ladder(scene, rungs=("R0", "R1"), cache=Cache(enabled=False))
    expected = 0.8 * 5.0 * 0.2**2 / 1.0**2
    r0, _ = _centre(ladder.renders["R0"])
    assert r0 == pytest.approx(expected, rel=1e-4)
    value, sigma = _centre(ladder.renders["R1"])
    assert 0 < sigma < 0.005 * expected
    assert abs(value - expected) < 3 * sigma, (value, expected, sigma)
    assert abs(value - 1.02 * expected) > 3 * sigma


def test09_render_and_the_rungs_share_one_integrator_rule():
    """``render --integrator`` and the rungs ask one function: ``direct`` is R1's
    integrator and ``path`` R2's, ``volpath`` on a transparent scene, always with
    Russian roulette from RR_DEPTH."""
    from compare.render.integrators import INTEGRATORS, RR_DEPTH, mitsuba_integrator
    from compare.render.ladder import RUNGS

    glass = load_scene(SCENES / "glass_sphere.toml")
    box = load_scene(SCENES / "cornell_box.toml")
    rung = {r.name: r for r in RUNGS}
    for scene in (glass, box):
        assert mitsuba_integrator("direct", scene) == rung["R1"].integrator_dict(scene)
        for name in ("R2", "R2T", "R3", "R4"):
            assert mitsuba_integrator("path", scene) == rung[name].integrator_dict(scene)
    assert mitsuba_integrator("direct", box) == {"type": "direct"}
    assert mitsuba_integrator("direct", glass) == {
        "type": "volpath",
        "max_depth": 2,
        "rr_depth": RR_DEPTH,
    }
    assert mitsuba_integrator("path", box) == {
        "type": "path",
        "max_depth": box.render.max_depth,
        "rr_depth": RR_DEPTH,
    }
    for scene in (glass, box):
        assert mitsuba_integrator("volpath", scene) == {
            "type": "volpath",
            "max_depth": scene.render.max_depth,
            "rr_depth": RR_DEPTH,
        }
    assert mitsuba_integrator("path", glass)["type"] == "volpath"
    assert set(INTEGRATORS) == {"direct", "path", "volpath"}
    with pytest.raises(ValueError, match="matched"):
        mitsuba_integrator("matched", box)
