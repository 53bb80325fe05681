"""compare.render.phong: options, analytic scenes, the match with Mitsuba's own
``direct`` integrator sample for sample, emitters, shadows, models, ambient.

Analytic expectations are computed here in numpy from the camera alone: a
pinhole ray through each pixel centre, with Mitsuba's perspective
conventions (film x to the right, y down; ``look_at`` puts the image's left
edge on cross(up, forward); the fov spans the ``fov_axis``), then the
closed-form hit point and the formula of docs/design.md#radiometric-conventions
written next to each test.
Renders are tiny (at most 40 x 32) so the file runs in seconds.
"""

import copy
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from compare.shading import phong as pm
from compare.render import phong as pr
from compare.render import phong_options
from compare.scene.emitters import CENTER_OFFSET
from compare.render.compile import compile_scene
from compare.render.phong import PhongOptions, render_phong
from compare.render.passes import render_mitsuba
from compare.scene import parse_scene

SCENES = Path(__file__).resolve().parents[2] / "scenes"
FLOOR = [{"rotate": {"axis": [1, 0, 0], "angle": -90}}]  # rectangle normal +z -> +y
DIRECT = {"type": "direct", "emitter_samples": 1, "bsdf_samples": 0}


def lambert_data(width=40, height=32):
    data = tomllib.loads((SCENES / "lambert_plane.toml").read_text())
    data["camera"]["width"], data["camera"]["height"] = width, height
    return data


def scene_of(lights, shapes=None, materials=None, width=32, height=24, camera=None):
    return parse_scene(
        {
            "description": "inline test scene",
            "camera": camera
            or {
                "origin": [0.0, 2.0, 4.0],
                "target": [0.0, 0.5, 0.0],
                "fov": 40,
                "width": width,
                "height": height,
            },
            "materials": materials
            or {
                "grey": {"kd": [0.7, 0.6, 0.5]},
                "red": {"kd": [0.8, 0.2, 0.1], "ks": 0.15, "shininess": 30},
            },
            "shapes": shapes
            if shapes is not None
            else [
                {"type": "rectangle", "material": "grey", "size": 6.0, "transform": FLOOR},
                {"type": "sphere", "material": "red", "center": [0, 0.6, 0], "radius": 0.6},
            ],
            "lights": lights,
        }
    )


POINT = {"type": "point", "position": [1.5, 3.0, 1.0], "intensity": 8.0}


def pixel_rays(camera):
    """(origin (3,), unit directions (H, W, 3)) of the rays through pixel centres."""
    o, t, up = (np.asarray(x, dtype=np.float64) for x in (camera.origin, camera.target, camera.up))
    fwd = (t - o) / np.linalg.norm(t - o)
    left = np.cross(up, fwd)
    left /= np.linalg.norm(left)
    upp = np.cross(fwd, left)
    w, h = camera.width, camera.height
    half = math.tan(math.radians(camera.fov) / 2)
    tan_x, tan_y = (half, half * h / w) if camera.fov_axis == "x" else (half * w / h, half)
    u = (np.arange(w) + 0.5) / w
    v = (np.arange(h) + 0.5) / h
    uu, vv = np.meshgrid(u, v)
    d = (1 - 2 * uu)[..., None] * tan_x * left + (1 - 2 * vv)[..., None] * tan_y * upp + fwd
    return o, d / np.linalg.norm(d, axis=-1, keepdims=True)


def plane_hits(camera, half_size):
    """Hit points (H, W, 3) on the floor y = 0 and the mask of pixels inside it."""
    o, d = pixel_rays(camera)
    t = -o[1] / d[..., 1]
    p = o + t[..., None] * d
    inside = (t > 0) & (np.abs(p[..., 0]) < half_size) & (np.abs(p[..., 2]) < half_size)
    return p, o, d, inside


def sphere_hits(camera, centre, radius):
    """Mask of pixel-centre rays that hit the sphere."""
    o, d = pixel_rays(camera)
    oc = o - np.asarray(centre)
    b = np.sum(d * oc, axis=-1)
    disc = b * b - (oc @ oc - radius**2)
    return disc > 0


# ------------------------------------------------------------------ options


def test01_options_defaults_and_strings():
    o = PhongOptions()
    assert (o.model, o.shadows, o.area_lights, o.ambient) == ("phong", "hard", "center", "scene")
    o = PhongOptions.from_strings(
        model="blinn", shadows="none", area_lights="samples:9", ambient="0.1"
    )
    assert o.ambient == (0.1, 0.1, 0.1) and o.area_lights == "samples:9"
    assert PhongOptions.from_strings(ambient="0.1, 0.2,0.3").ambient == (0.1, 0.2, 0.3)
    assert PhongOptions.from_strings(ambient="off").ambient == "off"
    assert PhongOptions(ambient=[0, 0.5, 1]).ambient == (0.0, 0.5, 1.0)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"model": "gouraud"}, "model: found 'gouraud', expected one of phong, blinn, normalized"),
        ({"shadows": "soft"}, "shadows: found 'soft', expected one of none, hard"),
        ({"area_lights": "samples:0"}, "samples:N"),
        ({"area_lights": "corners"}, "samples:N"),
        ({"ambient": "bright"}, "expected 'scene', 'off', a number"),
        ({"ambient": "0.1,0.2"}, "expected 1 or 3"),
        ({"ambient": "-0.1"}, ">= 0"),
        ({"ambient": "nan"}, "finite"),
        ({"ambient": "1e300"}, "finite in float32"),
        ({"area_lights": "samples:65537"}, "1 <= N <= 65536"),
    ],
)
def test02_option_errors(kwargs, match):
    with pytest.raises(ValueError, match=match):
        PhongOptions.from_strings(**kwargs)


def test03_kd_plus_ks_above_one_uses_conserving_ks_in_the_normalized_model():
    """kd + ks > 1: the normalized BRDF uses ks' = 1 - kd (the same image as a
    scene that says so), the classic model ks as given (brighter than ks')."""
    over = scene_of([POINT], materials={"grey": {"kd": 0.7}, "red": {"kd": 0.8, "ks": 0.5}})
    clamped = scene_of([POINT], materials={"grey": {"kd": 0.7}, "red": {"kd": 0.8, "ks": 0.2}})
    assert over.warnings and not clamped.warnings
    assert over.materials["red"].conserving_ks == pytest.approx((0.2, 0.2, 0.2))
    norm = PhongOptions(model="normalized")
    a = render_phong(over, norm, pixel_centers=True).image
    b = render_phong(clamped, norm, pixel_centers=True).image
    np.testing.assert_array_equal(a, b)
    classic_over = render_phong(over, PhongOptions(model="phong"), pixel_centers=True).image
    classic_clamped = render_phong(clamped, PhongOptions(model="phong"), pixel_centers=True).image
    assert np.isfinite(classic_over).all()
    assert classic_over.sum() > classic_clamped.sum()


# --------------------------------------------------------------- the image


def test04_image_is_finite_float32_of_the_declared_size():
    scene = scene_of(
        [
            POINT,
            {"type": "ambient", "Ia": 0.05},
            {"type": "directional", "direction": [0.3, -1, 0.2], "irradiance": 1.0},
        ],
        width=24,
        height=16,
    )
    r = render_phong(scene, PhongOptions(model="blinn"), spp=3, seed=2)
    assert r.image.shape == (16, 24, 3) and r.image.dtype == np.float32
    assert np.isfinite(r.image).all() and (r.image >= 0).all() and r.image.max() > 0
    assert (r.spp, r.seed) == (3, 2)
    assert r.m1_xyz.shape == r.m2_xyz.shape == (16, 24, 3)
    s = r.settings
    assert (s["renderer"], s["model"], s["shadows"], s["area_lights"], s["ambient"]) == (
        "phong",
        "blinn",
        "hard",
        "center",
        "scene",
    )
    assert s["ambient_ia"] == [0.05] * 3 and s["shading"] == "true" and s["passes"] == 1


def test05_analytic_lambert_plane():
    """kd I cos(theta) / (pi r^2) at every pixel centre (lambert_plane.toml)."""
    scene = parse_scene(lambert_data())
    img = render_phong(scene, PhongOptions(), pixel_centers=True).image.astype(np.float64)
    p, _, _, inside = plane_hits(scene.camera, 2.0)
    light = scene.lights[0]
    to_l = np.asarray(light.position) - p
    r2 = np.sum(to_l**2, axis=-1)
    cos = to_l[..., 1] / np.sqrt(r2)
    expected = (
        np.asarray(scene.materials["grey"].kd)
        * np.asarray(light.intensity)
        * (np.maximum(cos, 0) / (math.pi * r2))[..., None]
    )
    # Pixels whose centre lands within a hair of the plane's edge are left out.
    edge = np.minimum(2.0 - np.abs(p[..., 0]), 2.0 - np.abs(p[..., 2]))
    keep = inside & (edge > 1e-3)
    assert keep.sum() > 0.5 * keep.size
    np.testing.assert_allclose(img[keep], expected[keep], rtol=2e-6, atol=1e-7)
    assert (img[~inside & (edge < -1e-3)] == 0).all()  # rays that miss: 0
    # A wrong implementation this test must reject: without the 1 / pi.
    assert not np.allclose(img[keep], math.pi * expected[keep], rtol=1e-3)


def test06_two_sided_plane_seen_from_either_side():
    """The floor flipped (normal -y) shades as the original: n is turned to the eye."""
    data = lambert_data(16, 12)
    flipped = copy.deepcopy(data)
    flipped["shapes"][0]["transform"] = [{"rotate": {"axis": [1, 0, 0], "angle": 90}}]
    a = render_phong(parse_scene(data), PhongOptions(), pixel_centers=True).image
    b = render_phong(parse_scene(flipped), PhongOptions(), pixel_centers=True).image
    np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-7)


# ------------------------------------------------ same samples as Mitsuba


@pytest.mark.parametrize("spp", [1, 2, 3, 4])
def test07_same_sample_positions_as_mitsuba_direct(spp):
    """Mitsuba's ``direct`` (its own Lambertian ``diffuse``, point light, 1 emitter
    sample) and Phong ``normalized`` give the same image pixel for pixel at
    1-4 spp for one seed: edges of the sphere and of its shadow are
    anti-aliased by the sub-pixel positions, so this holds only if the camera
    rays are the same. Passes of 2 spp at most, so pass seeds must match too."""
    scene = scene_of(
        [POINT], materials={"grey": {"kd": [0.7, 0.6, 0.5]}, "red": {"kd": [0.8, 0.2, 0.1]}}
    )
    per_pass = scene.camera.width * scene.camera.height * 2
    opts = PhongOptions(model="normalized", shadows="hard", ambient="off")
    mitsuba = render_mitsuba(
        compile_scene(scene, materials="diffuse"),
        integrator=DIRECT,
        spp=spp,
        seed=7,
        max_samples_per_pass=per_pass,
    ).image
    phong = render_phong(scene, opts, spp=spp, seed=7, max_samples_per_pass=per_pass).image
    other = render_phong(scene, opts, spp=spp, seed=8, max_samples_per_pass=per_pass).image
    assert np.abs(phong - mitsuba).max() < 1e-5 * mitsuba.max()
    # ... and a different seed (other sub-pixel positions) is far off at the edges.
    assert np.abs(other - mitsuba).max() > 0.1 * mitsuba.max()


def test08_glossy_matches_mitsuba_direct_with_the_phong_bsdf():
    """With the project's normalized Phong BSDF in Mitsuba (glossy sphere), the
    same holds: same BRDF, same rays, same shadow rays."""
    scene = scene_of([POINT])
    opts = PhongOptions(model="normalized", shadows="hard", ambient="off")
    mitsuba = render_mitsuba(
        compile_scene(scene, materials="phong"), integrator=DIRECT, spp=2, seed=3
    ).image
    phong = render_phong(scene, opts, spp=2, seed=3).image
    assert np.abs(phong - mitsuba).max() < 1e-4 * mitsuba.max()


# ---------------------------------------------------------------- emitters


def test09_emitter_pixels_show_their_radiance_front_only():
    """Two rectangle lights face the camera, one turned away: Le on the front,
    0 on the back (Mitsuba's one-sided area emitter on a black BSDF)."""
    facing = [{"translate": [-0.8, 0.8, 0.0]}]  # normal +z: to the camera
    away = [{"rotate": {"axis": [0, 1, 0], "angle": 180}}, {"translate": [0.8, 0.8, 0.0]}]
    scene = scene_of(
        [
            {
                "type": "area",
                "radiance": [2.0, 3.0, 4.0],
                "shape": {"type": "rectangle", "size": 0.8, "transform": facing},
            },
            {
                "type": "area",
                "radiance": 5.0,
                "shape": {"type": "rectangle", "size": 0.8, "transform": away},
            },
        ],
        shapes=[],
        camera={"origin": [0, 0.8, 4], "target": [0, 0.8, 0], "fov": 40, "width": 32, "height": 16},
    )
    img = render_phong(scene, PhongOptions(), pixel_centers=True).image
    left, right = img[8, 10], img[8, 21]
    np.testing.assert_array_equal(left, np.float32([2.0, 3.0, 4.0]))
    np.testing.assert_array_equal(right, 0.0)
    assert set(np.unique(img)) <= {0.0, 2.0, 3.0, 4.0}


def test10_sphere_light_center_not_shadowed_by_its_own_sphere(monkeypatch):
    """Sphere light of radius R, center strategy: an isotropic Le pi R^2 at its
    centre. The floor gets kd I cos / (pi r^2) with hard shadows too (shadow
    rays stop at the sphere), and pixels on the sphere show Le. The same in
    the symbolic-loop path (UNROLL_LIMIT = 0)."""
    le, rad, centre = 2.0, 0.3, [0.0, 1.2, 0.0]
    scene = scene_of(
        [
            {
                "type": "area",
                "radiance": le,
                "shape": {"type": "sphere", "center": centre, "radius": rad},
            }
        ],
        shapes=[{"type": "rectangle", "material": "grey", "size": 6.0, "transform": FLOOR}],
        camera={
            "origin": [0, 2.0, 4.0],
            "target": [0, 0.3, 0],
            "fov": 45,
            "width": 32,
            "height": 24,
        },
    )
    hard = render_phong(scene, PhongOptions(shadows="hard"), pixel_centers=True).image
    none = render_phong(scene, PhongOptions(shadows="none"), pixel_centers=True).image
    np.testing.assert_array_equal(hard, none)
    on_sphere = sphere_hits(scene.camera, centre, rad)
    assert on_sphere.sum() > 4
    inner = sphere_hits(scene.camera, centre, 0.8 * rad)  # safely inside the silhouette
    np.testing.assert_array_equal(hard[inner], le)
    p, _, _, inside = plane_hits(scene.camera, 3.0)
    floor = inside & ~sphere_hits(scene.camera, centre, 1.05 * rad)
    to_l = np.asarray(centre) - p
    r2 = np.sum(to_l**2, axis=-1)
    expected = (
        np.asarray([0.7, 0.6, 0.5])
        * (le * math.pi * rad**2 * to_l[..., 1] / np.sqrt(r2) / (math.pi * r2))[..., None]
    )
    np.testing.assert_allclose(hard[floor], expected[floor], rtol=2e-5)
    monkeypatch.setattr(phong_options, "UNROLL_LIMIT", 0)
    looped = render_phong(scene, PhongOptions(shadows="hard"), pixel_centers=True).image
    np.testing.assert_allclose(looped, hard, rtol=1e-6, atol=1e-8)


def test11_samples_converge_to_the_polygon_formula():
    """Diffuse floor under a square light of half-size a = 0.5 at height h = 1,
    Le = 1 (docs/design.md#a-square-light-over-a-diffuse-floor):
    L = kd E / pi, E = 4 (a / s) atan(a / s),
    s = sqrt(a^2 + h^2): 0.2395 kd right under its centre. samples:256
    (the symbolic-loop path) gets within 0.2 %; center is far off."""
    a, h, kd = 0.5, 1.0, 0.5
    s = math.hypot(a, h)
    exact = kd * 4 * (a / s) * math.atan(a / s) / math.pi
    down = [{"rotate": {"axis": [1, 0, 0], "angle": 90}}, {"translate": [0, h, 0]}]
    scene = scene_of(
        [
            {
                "type": "area",
                "radiance": 1.0,
                "shape": {"type": "rectangle", "size": 2 * a, "transform": down},
            }
        ],
        shapes=[{"type": "rectangle", "material": "m", "size": 4.0, "transform": FLOOR}],
        materials={"m": {"kd": kd}},
        camera={"origin": [0, 0.5, 2.0], "target": [0, 0, 0], "fov": 30, "width": 5, "height": 5},
    )
    centre = {}
    for strategy in ("center", "samples:256"):
        img = render_phong(
            scene, PhongOptions(area_lights=strategy, shadows="hard"), pixel_centers=True
        ).image
        centre[strategy] = float(img[2, 2, 0])  # the ray to (0, 0, 0)
    assert centre["samples:256"] == pytest.approx(exact, rel=2e-3)
    # the center point sits CENTER_OFFSET sqrt(A) below the light (emitters.center_point)
    h_center = h - CENTER_OFFSET * (2 * a)
    assert centre["center"] == pytest.approx(
        kd * 1.0 * (2 * a) ** 2 / (math.pi * h_center**2), rel=1e-5
    )
    assert abs(centre["center"] - exact) > 0.1 * exact


def test12_point_loop_equals_unrolled_lights(monkeypatch):
    """samples:12 as a symbolic loop over light arrays (limit 0) and unrolled
    (limit raised) must give the same image."""
    light = {
        "type": "area",
        "radiance": 3.0,
        "shape": {
            "type": "disk",
            "radius": 0.4,
            "transform": [
                {"rotate": {"axis": [1, 0, 0], "angle": 90}},
                {"translate": [0.5, 2.0, 0.5]},
            ],
        },
    }
    scene = scene_of(
        [
            light,
            {
                "type": "area",
                "radiance": 1.0,
                "shape": {"type": "sphere", "center": [-1, 1.8, 0], "radius": 0.2},
            },
        ]
    )
    opts = PhongOptions(area_lights="samples:12", model="blinn")
    monkeypatch.setattr(phong_options, "UNROLL_LIMIT", 0)
    looped = render_phong(scene, opts, spp=1, seed=4).image
    monkeypatch.setattr(phong_options, "UNROLL_LIMIT", 1000)
    unrolled = render_phong(scene, opts, spp=1, seed=4).image
    np.testing.assert_allclose(looped, unrolled, rtol=1e-5, atol=1e-7)
    assert looped.max() > 0


# ----------------------------------------------------------------- shadows


def test13_shadows_differ_only_where_occluded():
    """A sphere floating between a point light and the floor. At pixel centres
    on the floor, 'hard' equals 'none' wherever the segment to the light
    misses the sphere, and is 0 (no ambient) where it passes through it."""
    centre, rad = np.array([0.0, 0.8, 0.0]), 0.35
    light = np.array([0.4, 2.5, 0.3])
    scene = scene_of(
        [{"type": "point", "position": light.tolist(), "intensity": 6.0}],
        shapes=[
            {"type": "rectangle", "material": "grey", "size": 6.0, "transform": FLOOR},
            {"type": "sphere", "material": "red", "center": centre.tolist(), "radius": rad},
        ],
        camera={"origin": [0, 3.0, 3.0], "target": [0, 0, 0], "fov": 45, "width": 40, "height": 32},
    )
    hard = render_phong(scene, PhongOptions(shadows="hard"), pixel_centers=True).image
    none = render_phong(scene, PhongOptions(shadows="none"), pixel_centers=True).image
    p, _, _, inside = plane_hits(scene.camera, 3.0)
    floor = inside & ~sphere_hits(scene.camera, centre, rad * 1.02)
    # distance of the sphere's centre from the segment p -> light
    seg = light - p
    t = np.clip(np.sum((centre - p) * seg, -1) / np.sum(seg * seg, -1), 0, 1)
    miss = np.linalg.norm(p + t[..., None] * seg - centre, axis=-1)
    shadowed = floor & (miss < rad * 0.98)
    lit = floor & (miss > rad * 1.02)
    assert shadowed.sum() >= 10 and lit.sum() > 300
    np.testing.assert_array_equal(hard[lit], none[lit])
    assert (hard[shadowed] == 0).all() and (none[shadowed] > 0).all()
    on_sphere = sphere_hits(scene.camera, centre, rad * 0.98)  # nothing above it: same
    np.testing.assert_array_equal(hard[on_sphere], none[on_sphere])


def test14_directional_light_and_its_infinite_shadow_ray():
    """Directional light: L = kd E0 cos / pi on the floor; a far-away occluder
    between the floor and the light (far above) still casts its shadow."""
    direction = np.array([0.2, -1.0, -0.1])
    direction /= np.linalg.norm(direction)
    scene = scene_of(
        [{"type": "directional", "direction": direction.tolist(), "irradiance": 2.0}],
        shapes=[
            {"type": "rectangle", "material": "grey", "size": 6.0, "transform": FLOOR},
            {"type": "sphere", "material": "grey", "center": [-8, 40, 4], "radius": 1.0},
        ],
        camera={"origin": [0, 3.0, 3.0], "target": [0, 0, 0], "fov": 45, "width": 32, "height": 24},
    )
    img = render_phong(scene, PhongOptions(shadows="hard"), pixel_centers=True).image
    p, _, _, inside = plane_hits(scene.camera, 3.0)
    expected = np.asarray([0.7, 0.6, 0.5]) * 2.0 * (-direction[1]) / math.pi
    # the sphere's shadow: the line from p toward the light passes within R of its centre
    to_c = np.array([-8.0, 40.0, 4.0]) - p
    along = to_c @ (-direction)
    dist = np.linalg.norm(to_c - along[..., None] * (-direction), axis=-1)
    lit = inside & (dist > 1.02)
    shadowed = inside & (dist < 0.98)
    assert shadowed.sum() >= 5 and lit.sum() > 300
    np.testing.assert_allclose(img[lit], np.broadcast_to(expected, img[lit].shape), rtol=1e-5)
    assert (img[shadowed] == 0).all()


# ------------------------------------------------------- models and ambient


@pytest.mark.parametrize("model", ["phong", "blinn"])
def test15_classic_and_blinn_per_pixel(model):
    """A glossy floor under a point light, at pixel centres: every pixel equals
    phong_model's classic_phong / blinn_phong evaluated in numpy at the
    analytic hit point (n = +y, l to the light, v to the eye)."""
    light = np.array([0.0, 1.5, -0.5])
    scene = scene_of(
        [{"type": "point", "position": light.tolist(), "intensity": 4.0}],
        shapes=[{"type": "rectangle", "material": "gloss", "size": 6.0, "transform": FLOOR}],
        materials={"gloss": {"kd": 0.3, "ks": [0.6, 0.5, 0.4], "shininess": 40}},
        camera={"origin": [0, 1.5, 2.5], "target": [0, 0, 0], "fov": 50, "width": 40, "height": 32},
    )
    img = render_phong(scene, PhongOptions(model=model), pixel_centers=True).image
    p, o, _, inside = plane_hits(scene.camera, 3.0)
    to_l = light - p
    dist = np.linalg.norm(to_l, axis=-1, keepdims=True)
    l, v = to_l / dist, (o - p) / np.linalg.norm(o - p, axis=-1, keepdims=True)
    shade = pm.blinn_phong if model == "blinn" else pm.classic_phong
    expected = shade(
        np.full(3, 0.3),
        np.array([0.6, 0.5, 0.4]),
        40.0,
        np.array([0.0, 1.0, 0.0]),
        l,
        v,
        pm.point_light_term(4.0, dist),
    )
    np.testing.assert_allclose(img[inside], expected[inside], rtol=5e-5, atol=1e-6)


def test16_blinn_highlight_is_wider_than_phong():
    """Same exponent: (n.h)^n >= (r.v)^n in the plane of incidence, so Blinn's
    highlight covers more pixels; both peak at the same pixel (to one), near
    the mirror point (0, 0, 1) of camera and light (kd = 0: specular only)."""
    light = np.array([0.0, 1.5, -0.5])
    scene = scene_of(
        [{"type": "point", "position": light.tolist(), "intensity": 4.0}],
        shapes=[{"type": "rectangle", "material": "gloss", "size": 6.0, "transform": FLOOR}],
        materials={"gloss": {"kd": 0.0, "ks": 0.8, "shininess": 60}},
        camera={"origin": [0, 1.5, 2.5], "target": [0, 0, 0], "fov": 50, "width": 40, "height": 32},
    )
    phong = render_phong(scene, PhongOptions(model="phong"), pixel_centers=True).image[..., 0]
    blinn = render_phong(scene, PhongOptions(model="blinn"), pixel_centers=True).image[..., 0]
    peak_p = np.unravel_index(phong.argmax(), phong.shape)
    peak_b = np.unravel_index(blinn.argmax(), blinn.shape)
    assert max(abs(int(a) - int(b)) for a, b in zip(peak_p, peak_b)) <= 1
    p, _, _, _ = plane_hits(scene.camera, 3.0)
    assert np.linalg.norm(p[peak_p] - [0, 0, 1.0]) < 0.1
    threshold = 0.5 * phong.max()
    assert (blinn > threshold).sum() > 1.5 * (phong > threshold).sum()
    assert blinn.sum() > phong.sum()


def test17_ambient_adds_ia_ka_at_surface_hits_only():
    scene = scene_of(
        [POINT, {"type": "ambient", "Ia": [0.1, 0.2, 0.05]}],
        materials={"grey": {"kd": 0.5, "ka": [0.2, 0.4, 0.6]}, "red": {"kd": [0.8, 0.2, 0.1]}},
        camera={
            "origin": [0, 1.0, 4.0],
            "target": [0, 0.8, 0],
            "fov": 50,
            "width": 32,
            "height": 24,
        },
    )
    base = render_phong(scene, PhongOptions(ambient="off"), pixel_centers=True).image
    with_scene = render_phong(scene, PhongOptions(ambient="scene"), pixel_centers=True).image
    given = render_phong(scene, PhongOptions(ambient=(1.0, 1.0, 1.0)), pixel_centers=True).image
    sphere = sphere_hits(scene.camera, [0, 0.6, 0], 0.59)
    _, _, _, inside = plane_hits(scene.camera, 3.0)
    floor = inside & ~sphere_hits(scene.camera, [0, 0.6, 0], 0.61)
    sky = ~inside & ~sphere_hits(scene.camera, [0, 0.6, 0], 0.61)
    assert sky.sum() > 10 and floor.sum() > 10 and sphere.sum() > 10
    np.testing.assert_allclose(
        (with_scene - base)[floor],
        np.broadcast_to([0.1 * 0.2, 0.2 * 0.4, 0.05 * 0.6], (floor.sum(), 3)),
        atol=1e-6,
    )
    np.testing.assert_allclose(
        (with_scene - base)[sphere],
        np.broadcast_to(  # ka = kd
            [0.1 * 0.8, 0.2 * 0.2, 0.05 * 0.1], (sphere.sum(), 3)
        ),
        atol=1e-6,
    )
    np.testing.assert_allclose(
        (given - base)[floor], np.broadcast_to([0.2, 0.4, 0.6], (floor.sum(), 3)), atol=1e-6
    )
    assert (with_scene[sky] == 0).all() and (given[sky] == 0).all()


def test18_compiled_scene_must_keep_area_emitters():
    scene = scene_of([POINT])
    with pytest.raises(ValueError, match="area_lights='area'"):
        render_phong(scene, compiled=compile_scene(scene, area_lights="center"), spp=1)


def test19_ka_mask_is_what_ambient_multiplies():
    """The ka mask of a pass times Ia equals the ambient part of a render (Ia on minus off),
    all three from one pass."""
    scene = parse_scene(lambert_data(16, 12))
    out = pr.render_phong_pass(
        scene,
        {"on": PhongOptions(ambient=(0.2, 0.3, 0.4)), "off": PhongOptions(ambient="off")},
        spp=4,
        seed=3,
        masks=("ka",),
    )
    ka = out.masks["ka"]
    on, off = out.renders["on"].image, out.renders["off"].image
    np.testing.assert_allclose(ka * [0.2, 0.3, 0.4], on - off, rtol=1e-4, atol=1e-6)
    kd = np.asarray(scene.materials["grey"].kd)
    assert ka.max(axis=(0, 1)) == pytest.approx(kd)  # pixels wholly on the plane
    assert (ka >= 0).all()


def test20_one_pass_equals_one_render_per_variant():
    """Every variant of a multi-variant pass is the image (and moments) of the
    same variant rendered alone, with the same seed and spp."""
    scene = scene_of(
        [
            POINT,
            {"type": "ambient", "Ia": 0.05},
            {"type": "directional", "direction": [0.3, -1, 0.2], "irradiance": 1.0},
            {
                "type": "area",
                "radiance": 3.0,
                "shape": {
                    "type": "rectangle",
                    "size": 0.5,
                    "transform": [
                        {"rotate": {"axis": [1, 0, 0], "angle": 90}},
                        {"translate": [-1.0, 2.5, 0.5]},
                    ],
                },
            },
        ]
    )
    variants = {
        "classic": PhongOptions(),
        "none": PhongOptions(shadows="none"),
        "blinn": PhongOptions(model="blinn"),
        "normalized": PhongOptions(model="normalized", ambient="off"),
        "samples": PhongOptions(area_lights="samples:12"),
    }
    both = pr.render_phong_pass(scene, variants, spp=3, seed=5, masks=("emitter", "visibility"))
    for key, options in variants.items():
        alone = render_phong(scene, options, spp=3, seed=5)
        np.testing.assert_allclose(
            both.renders[key].image, alone.image, rtol=1e-6, atol=1e-7, err_msg=key
        )
        np.testing.assert_allclose(both.renders[key].m2_xyz, alone.m2_xyz, rtol=1e-5, atol=1e-7)
    assert not np.allclose(both.renders["classic"].image, both.renders["none"].image)


def test21_moments_give_the_variance_of_the_mean():
    """Phong images carry moments: m1's Y is the image's luminance (Mitsuba's
    srgb_to_xyz), and the variance of the mean is >= 0 and shrinks ~1/spp."""
    from compare.backend import mitsuba

    mi = mitsuba()
    scene = parse_scene(lambert_data(16, 12))
    r4 = render_phong(scene, PhongOptions(), spp=4, seed=1)
    r16 = render_phong(scene, PhongOptions(), spp=16, seed=1)
    xyz = np.asarray(mi.srgb_to_xyz(mi.Color3f(r4.image.reshape(-1, 3).T)))
    np.testing.assert_allclose(r4.m1_xyz.reshape(-1, 3), xyz.T, rtol=1e-5, atol=1e-7)
    v4, v16 = r4.variance_of_mean_xyz()[..., 1], r16.variance_of_mean_xyz()[..., 1]
    assert (v4 >= 0).all() and v4.max() > 0
    assert 2.0 < v4.sum() / v16.sum() < 8.0
