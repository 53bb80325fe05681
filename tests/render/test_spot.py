"""Spot lights and distance attenuation in the renderers (issue 12, items 1-2).

The ``mitsuba`` falloff against Mitsuba's own ``spot`` emitter
(``sample_direction`` from points on a sphere around it, across the beam's
transition band), the Phong floor under a spot against the closed form
kd I f(gamma) cos(theta) / (pi r^2) at pixel centres, and OpenGL's distance
attenuation on ``lambert_plane``: [0, 0, 1] bit-identical to the inverse
square, other values the closed form kd I cos(theta) / (pi (kc + kl d + kq d^2)).
"""

import math

import numpy as np
import pytest

from compare.backend import mitsuba
from compare.render.compile import compile_scene, spot_emitter
from compare.render.phong import PhongOptions, render_phong
from compare.scene import parse_scene
from compare.shading import phong as pm

from tests.render.test_phong import lambert_data, plane_hits

SPOT = {
    "type": "spot",
    "position": [0.3, 2.0, -0.2],
    "target": [0.0, 0.0, 0.1],
    "intensity": [6.0, 5.0, 4.0],
    "cutoff_angle": 35.0,
    "beam_width": 20.0,
}


def _mitsuba_profile(light, directions):
    """Mitsuba's spot toward unit ``directions`` (N, 3) from the light: the
    weight of ``sample_direction`` times r^2 over the intensity, i.e. f(gamma)."""
    mi = mitsuba()
    import drjit as dr

    emitter = mi.load_dict(spot_emitter(mi, light))
    r = 1.7
    pts = np.asarray(light.position) + r * directions
    it = dr.zeros(mi.Interaction3f, len(pts))
    it.p = mi.Point3f(*[mi.Float(pts[:, k].astype(np.float32)) for k in range(3)])
    ds, weight = emitter.sample_direction(it, mi.Point2f(0.5, 0.5))
    w = np.asarray(weight[0], dtype=np.float64)
    dist = np.asarray(ds.dist, dtype=np.float64)
    return w * dist**2 / light.intensity[0]


def _directions_across_band(axis, cutoff_deg, beam_deg, count=400):
    """Unit vectors at angles from 0 to cutoff + 5 degrees off ``axis``, at varied azimuths."""
    axis = np.asarray(axis, dtype=np.float64)
    t = np.cross(axis, [0.0, 1.0, 0.0] if abs(axis[1]) < 0.9 else [1.0, 0.0, 0.0])
    t /= np.linalg.norm(t)
    b = np.cross(axis, t)
    gamma = np.radians(np.linspace(0.0, cutoff_deg + 5.0, count))
    phi = np.linspace(0.0, 2 * math.pi, count) * 7.3
    d = np.cos(gamma)[:, None] * axis + np.sin(gamma)[:, None] * (
        np.cos(phi)[:, None] * t + np.sin(phi)[:, None] * b
    )
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


@pytest.mark.parametrize("cutoff, beam", [(35.0, 20.0), (20.0, 15.0), (60.0, 59.0), (30.0, 30.0)])
def test_mitsuba_falloff_equals_mitsubas_spot(cutoff, beam):
    light = parse_scene(
        {**lambert_data(4, 4), "lights": [{**SPOT, "cutoff_angle": cutoff, "beam_width": beam}]}
    ).lights[0]
    d = _directions_across_band(light.direction, cutoff, beam)
    theirs = _mitsuba_profile(light, d)
    ours = pm.spot_falloff_mitsuba(
        d @ np.asarray(light.direction), math.radians(cutoff), math.radians(beam)
    )
    band = (theirs > 0.0) & (theirs < 1.0)
    if cutoff > beam:
        assert band.sum() > 20  # the transition band is sampled
    assert ((theirs == 0) | (theirs > 0)).all() and (theirs == 0).sum() > 10
    # Mitsuba computes in float32: 1e-6 (a few float32 ulps of 1) times the
    # ramp's slope 1 / (cutoff - beam) per radian (measured: 1.3e-6 at 35/20,
    # 4.5e-6 at 20/15, 8.6e-6 at 60/59, 3.6e-8 without a band).
    slope = 1.0 / math.radians(cutoff - beam) if cutoff > beam else 1.0
    tol = 1e-6 * max(1.0, slope)
    diff = np.abs(ours - theirs)
    # a direction within float32 rounding of a band edge may fall either side
    gamma = np.degrees(np.arccos(np.clip(d @ np.asarray(light.direction), -1, 1)))
    edge = (np.abs(gamma - cutoff) < 1e-3) | (np.abs(gamma - beam) < 1e-3)
    assert edge.sum() < 5
    assert diff[~edge].max() < tol, diff[~edge].max()


def test_mitsuba_falloff_is_not_the_opengl_one():
    """The test above must be able to fail: the opengl factor differs from Mitsuba's."""
    light = parse_scene({**lambert_data(4, 4), "lights": [SPOT]}).lights[0]
    d = _directions_across_band(light.direction, 35.0, 20.0)
    theirs = _mitsuba_profile(light, d)
    wrong = pm.spot_falloff_opengl(d @ np.asarray(light.direction), math.radians(35.0), 1.0)
    assert np.abs(wrong - theirs).max() > 0.1


def _spot_scene(spot, width=40, height=32):
    data = lambert_data(width, height)
    data["lights"] = [spot]
    return parse_scene(data)


@pytest.mark.parametrize(
    "spot",
    [
        SPOT,
        {**SPOT, "falloff": "opengl", "spot_exponent": 8.0},
        {**SPOT, "beam_width": 35.0},
    ],
)
def test_floor_under_a_spot_is_analytic(spot):
    """kd I f(gamma) cos(theta) / (pi r^2) at every pixel centre."""
    scene = _spot_scene(spot)
    light = scene.lights[0]
    img = render_phong(scene, PhongOptions(), pixel_centers=True).image.astype(np.float64)
    p, _, _, inside = plane_hits(scene.camera, 2.0)
    to_l = np.asarray(light.position) - p
    r2 = np.sum(to_l**2, axis=-1)
    l = to_l / np.sqrt(r2)[..., None]
    cos_theta = l[..., 1]
    cos_g = -(l @ np.asarray(light.direction))
    cut, beam = math.radians(light.cutoff_angle), math.radians(light.beam_width)
    g = np.arccos(np.clip(cos_g, -1.0, 1.0))
    if light.falloff == "opengl":  # cos(gamma)^e inside the cutoff
        f = np.where(g < cut, np.maximum(cos_g, 0.0) ** light.spot_exponent, 0.0)
    elif cut > beam:  # 1 in the beam, linear in gamma to the cutoff
        f = np.clip((cut - g) / (cut - beam), 0.0, 1.0)
    else:
        f = np.where(g < cut, 1.0, 0.0)
    expected = (
        np.asarray(scene.materials["grey"].kd)
        * np.asarray(light.intensity)
        * (f * np.maximum(cos_theta, 0) / (math.pi * r2))[..., None]
    )
    edge = np.minimum(2.0 - np.abs(p[..., 0]), 2.0 - np.abs(p[..., 2]))
    gamma = np.degrees(np.arccos(np.clip(cos_g, -1, 1)))
    near_cut = np.abs(gamma - light.cutoff_angle) < 0.05  # float32 either side of the cutoff
    keep = inside & (edge > 1e-3) & ~near_cut
    assert (f[keep] == 0).sum() > 10 and (f[keep] > 0).sum() > 100  # lit and dark floor
    tol = 2e-5 * img.max() * (1 + 1 / max(cut - beam, 0.05))
    np.testing.assert_allclose(img[keep], expected[keep], rtol=2e-5, atol=tol)
    # A wrong answer it must reject: the isotropic point light (f = 1 everywhere).
    iso = (
        np.asarray(scene.materials["grey"].kd)
        * np.asarray(light.intensity)
        * (np.maximum(cos_theta, 0) / (math.pi * r2))[..., None]
    )
    assert not np.allclose(img[keep], iso[keep], rtol=1e-3, atol=tol)


def test_mitsuba_renders_its_own_spot():
    """compile_scene makes the light Mitsuba's ``spot`` (R0 samples it like any emitter)."""
    scene = _spot_scene(SPOT, 24, 20)
    compiled = compile_scene(scene, materials="diffuse", area_lights="center")
    emitters = compiled.mi_scene.emitters()
    assert len(emitters) == 1 and "SpotLight" in str(emitters[0])


# ------------------------------------------------------------ attenuation


def _attenuated(k, width=40, height=32):
    data = lambert_data(width, height)
    if k is not None:
        data["lights"][0]["attenuation"] = k
    return parse_scene(data)


def test_normalized_model_is_physical():
    """The normalized model ignores the Phong-only choices: Mitsuba's spot
    profile and the inverse square (what R0 renders), whatever the scene sets."""
    opts = PhongOptions(model="normalized")
    plain = render_phong(_spot_scene(SPOT), opts, pixel_centers=True).image
    chosen = render_phong(
        _spot_scene({**SPOT, "falloff": "opengl", "spot_exponent": 4.0, "attenuation": [1, 2, 3]}),
        opts,
        pixel_centers=True,
    ).image
    np.testing.assert_array_equal(plain, chosen)
    classic = PhongOptions(model="phong")
    a = render_phong(_spot_scene(SPOT), classic, pixel_centers=True).image
    b = render_phong(
        _spot_scene({**SPOT, "falloff": "opengl", "spot_exponent": 4.0}),
        classic,
        pixel_centers=True,
    ).image
    assert not np.allclose(a, b, rtol=1e-2)


@pytest.mark.parametrize("model", ["phong", "blinn", "normalized"])
def test_attenuation_001_is_bit_identical(model):
    a = render_phong(_attenuated(None), PhongOptions(model=model), pixel_centers=True).image
    b = render_phong(_attenuated([0, 0, 1]), PhongOptions(model=model), pixel_centers=True).image
    assert a.max() > 0
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("k", [[1.0, 0.0, 0.0], [0.5, 0.3, 0.2], [0.0, 1.0, 0.0], [0.2, 0.0, 2.0]])
@pytest.mark.parametrize("model", ["phong", "blinn"])
def test_attenuation_matches_the_closed_form(k, model):
    """kd I cos(theta) / (pi (kc + kl d + kq d^2)) at every pixel centre."""
    scene = _attenuated(k)
    img = render_phong(scene, PhongOptions(model=model), pixel_centers=True).image.astype(
        np.float64
    )
    p, _, _, inside = plane_hits(scene.camera, 2.0)
    light = scene.lights[0]
    to_l = np.asarray(light.position) - p
    d = np.sqrt(np.sum(to_l**2, axis=-1))
    cos = to_l[..., 1] / d
    denom = k[0] + k[1] * d + k[2] * d * d
    expected = (
        np.asarray(scene.materials["grey"].kd)
        * np.asarray(light.intensity)
        * (np.maximum(cos, 0) / (math.pi * denom))[..., None]
    )
    edge = np.minimum(2.0 - np.abs(p[..., 0]), 2.0 - np.abs(p[..., 2]))
    keep = inside & (edge > 1e-3)
    np.testing.assert_allclose(img[keep], expected[keep], rtol=2e-6, atol=1e-7)
    inverse_square = expected * (denom / (d * d))[..., None]
    assert not np.allclose(img[keep], inverse_square[keep], rtol=1e-3)


def test_attenuation_is_phong_only():
    """Mitsuba's scene is the same with and without attenuation (the inverse square)."""
    a = compile_scene(_attenuated(None, 8, 8), materials="diffuse").mi_scene.emitters()[0]
    b = compile_scene(_attenuated([1, 2, 3], 8, 8), materials="diffuse").mi_scene.emitters()[0]
    assert str(a) == str(b) and "PointLight" in str(a)
