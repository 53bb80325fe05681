"""Transparency in the renderers (issue 12, item 3).

The Phong renderer's ``alpha`` mode and scaled shadows against the closed
form kt^2 kd I cos(theta) / (pi r^2) (a kt plane between the camera, the light
and a floor); ``blocked`` shadows and ``opaque`` mode; the transparency
depth; ``refract`` against the analytic offset of a ray through a slab of
thickness t and index n; the rungs' Mitsuba side (``mask`` in R0-R2,
``blendbsdf`` with a dielectric in R2T and R3, ``volpath``); and the caustic
of ``glass_sphere``, which R2T and R3 show and no Phong mode does.
"""

import math
from dataclasses import replace

import numpy as np
import pytest

from compare.backend import mitsuba
from compare.render.compile import compile_scene, dielectric_bsdf
from compare.render.phong import PhongOptions, render_phong
from compare.scene import load_scene, parse_scene

from tests.conftest import SCENES
from tests.render.test_phong import FLOOR, plane_hits, scene_of

LIGHT = {"type": "point", "position": [1.5, 3.0, 1.0], "intensity": 8.0}
KD = np.array([0.7, 0.6, 0.5])


def _pane_scene(kt, *, panes=(1.0,), width=32, height=24):
    """A grey floor (y = 0) under horizontal panes of kd = ks = 0 and
    transmission ``kt`` at the heights ``panes``, all below the light and
    the camera (y = 2): every camera ray and every shadow ray to the floor
    crosses each pane once."""
    shapes = [{"type": "rectangle", "material": "grey", "size": 6.0, "transform": FLOOR}]
    shapes += [
        {
            "type": "rectangle",
            "material": "pane",
            "size": 40.0,
            "transform": FLOOR + [{"translate": [0.0, h, 0.0]}],
        }
        for h in panes
    ]
    return scene_of(
        [LIGHT],
        shapes=shapes,
        width=width,
        height=height,
        materials={
            "grey": {"kd": KD.tolist()},
            "pane": {"kd": 0.0, "transmission": kt, "ior": 1.0},
        },
    )


def _floor_closed_form(scene):
    """kd I cos(theta) / (pi r^2) at the floor's pixel centres (no pane), and the floor mask."""
    p, _, _, inside = plane_hits(scene.camera, 3.0)
    to_light = np.asarray(LIGHT["position"]) - p
    r2 = np.sum(to_light**2, axis=-1)
    cos = to_light[..., 1] / np.sqrt(r2)
    return KD * (LIGHT["intensity"] * cos / (math.pi * r2))[..., None], inside


@pytest.mark.parametrize("model", ["phong", "normalized"])
def test01_alpha_blends_and_scales_shadows_by_kt(model):
    kt = 0.5
    scene = _pane_scene(kt)
    expected, floor = _floor_closed_form(scene)
    options = PhongOptions(model, "hard", "center", "off", transparency="alpha")
    img = render_phong(scene, options, spp=1, pixel_centers=True).image
    # (1 - kt) x the black pane + kt x (the floor lit through the pane: kt I ...)
    np.testing.assert_allclose(img[floor], kt * kt * expected[floor], rtol=2e-4, atol=1e-7)
    assert np.all(img[~floor] == 0.0)
    blocked = render_phong(
        scene, replace(options, transparent_shadows="blocked"), spp=1, pixel_centers=True
    ).image
    assert np.all(blocked == 0.0)  # the pane's full shadow covers the floor
    unshadowed = render_phong(
        scene, replace(options, shadows="none"), spp=1, pixel_centers=True
    ).image
    np.testing.assert_allclose(unshadowed[floor], kt * expected[floor], rtol=2e-4, atol=1e-7)


def test02_opaque_mode_is_the_scene_with_kt_0():
    options = PhongOptions("phong", "hard", "center", "off", transparency="opaque")
    transparent = render_phong(_pane_scene(0.5), options, spp=1, pixel_centers=True).image
    opaque = render_phong(_pane_scene(0.0), options, spp=1, pixel_centers=True).image
    np.testing.assert_allclose(transparent, opaque, rtol=1e-6, atol=0)
    assert np.all(opaque == 0.0)  # a black opaque pane hides the floor


def test03_depth_limits_the_surfaces_a_camera_ray_passes():
    kt = 0.5
    scene = _pane_scene(kt, panes=(0.8, 1.4))
    expected, floor = _floor_closed_form(scene)
    options = PhongOptions("phong", "hard", "center", "off", transparency="alpha")
    two = render_phong(scene, replace(options, depth=2), spp=1, pixel_centers=True).image
    # two panes on the way in, two on the way to the light
    np.testing.assert_allclose(two[floor], kt**4 * expected[floor], rtol=2e-4, atol=1e-7)
    one = render_phong(scene, replace(options, depth=1), spp=1, pixel_centers=True).image
    assert np.all(one == 0.0)  # the floor is the third surface
    with pytest.raises(ValueError, match="depth"):
        replace(options, depth=0)


def _edge_crossings(options, slab_thickness, ior, theta):
    """Where a fan of parallel rays at ``theta`` from the vertical starts to see
    the emitter x > 0 on the floor through a horizontal glass slab: the ray's
    start x (at y = 3) of the first ray that sees it."""
    mi = mitsuba()

    from compare.render.phong_integrator import PhongIntegrator

    t = slab_thickness
    data = {
        "description": "a slab over an emitter edge",
        "camera": {
            "origin": [0.0, 4.0, 0.1],
            "target": [0.0, 0.0, 0.0],
            "fov": 40,
            "width": 4,
            "height": 4,
        },
        "materials": {"glass": {"kd": 0.0, "transmission": 1.0, "ior": ior}},
        "shapes": [
            {
                "type": "cube",
                "material": "glass",
                "size": 2.0,
                "transform": [{"scale": [10.0, t / 2, 10.0]}, {"translate": [0.0, 1.5, 0.0]}],
            }
        ],
        "lights": [
            {
                "type": "area",
                "radiance": 1.0,
                "shape": {
                    "type": "rectangle",
                    "size": [8.0, 8.0],
                    "transform": FLOOR + [{"translate": [4.0, 0.0, 0.0]}],
                },
            }
        ],
    }
    compiled = compile_scene(parse_scene(data), area_lights="area")
    integrator = PhongIntegrator.for_scene(compiled, {"v": options})
    x0 = np.linspace(-4.0, 0.0, 40001)
    d = np.array([math.sin(theta), -math.cos(theta), 0.0])
    ray = mi.Ray3f(
        mi.Point3f(mi.Float(x0), mi.Float(np.full_like(x0, 3.0)), mi.Float(np.zeros_like(x0))),
        mi.Vector3f(*[mi.Float(np.full_like(x0, c)) for c in d]),
    )
    seen = np.asarray(integrator.radiance(compiled.mi_scene, ray)["v"][0]) > 0.5
    assert seen[-1] and not seen[0]
    return x0[np.argmax(seen)], x0[1] - x0[0]


@pytest.mark.parametrize("ior, theta_deg", [(1.5, 30.0), (1.33, 50.0), (2.0, 10.0)])
def test04_refract_offsets_a_ray_through_a_slab_by_the_analytic_shift(ior, theta_deg):
    t, theta = 0.6, math.radians(theta_deg)
    theta_t = math.asin(math.sin(theta) / ior)  # Snell: sin(theta) = n sin(theta_t)
    straight = -3.0 * math.tan(theta)  # no slab: reach x = 0 at y = 0
    # inside the slab the ray runs at theta_t: it comes down t (tan theta - tan theta_t) short,
    # the lateral offset t sin(theta - theta_t) / cos(theta_t) seen along the floor
    shift = t * (math.tan(theta) - math.tan(theta_t))
    assert shift == pytest.approx(
        t * math.sin(theta - theta_t) / math.cos(theta_t) / math.cos(theta)
    )
    options = PhongOptions("normalized", "hard", "center", "off", transparency="refract")
    edge, step = _edge_crossings(options, t, ior, theta)
    assert edge == pytest.approx(straight + shift, abs=2 * step)
    alpha, _ = _edge_crossings(replace(options, transparency="alpha"), t, ior, theta)
    assert alpha == pytest.approx(straight, abs=2 * step)  # alpha: seen straight through


def test05_mitsuba_side_of_a_transparent_material():
    scene = load_scene(SCENES / "glass_sphere.toml")
    glass = scene.materials["glass"]
    assert glass.transparent and glass.transmission == 0.9 and glass.ior == 1.5
    assert dielectric_bsdf(glass) == {"type": "dielectric", "int_ior": 1.5, "ext_ior": 1.0}
    rough = replace(glass, shininess=20.0)
    assert dielectric_bsdf(rough)["type"] == "roughdielectric"
    assert dielectric_bsdf(rough)["alpha"] == pytest.approx(math.sqrt(2 / 22))
    from compare.render.compile import _bsdf

    masked = _bsdf(glass, "phong")
    assert masked["type"] == "mask" and masked["opacity"] == pytest.approx(0.1)
    assert masked["bsdf"]["type"] == "twosided"
    for mode in ("dielectric", "physical"):
        blend = _bsdf(glass, mode)
        assert blend["type"] == "blendbsdf" and blend["weight"] == 0.9
        assert blend["bsdf_1"]["type"] == "dielectric"
    assert _bsdf(scene.materials["floor"], "phong")["type"] == "twosided"
    from compare.render.ladder import RUNGS

    by = {r.name: r.integrator_dict(scene) for r in RUNGS}
    assert by["R0"] == {"type": "matched"}
    assert by["R1"]["type"] == "volpath" and by["R1"]["max_depth"] == 2
    assert by["R2"]["type"] == by["R2T"]["type"] == by["R3"]["type"] == "volpath"
    opaque = load_scene(SCENES / "cornell_box.toml")
    # (RF's "file": an imported file's own integrator, repeated by R4 here)
    assert {r.integrator_dict(opaque)["type"] for r in RUNGS} - {"file"} == {
        "matched",
        "direct",
        "path",
    }


def _small_glass(width=64, height=48):
    scene = load_scene(SCENES / "glass_sphere.toml")
    return replace(scene, camera=replace(scene.camera, width=width, height=height))


def test06_glass_sphere_caustic_in_r3_and_in_no_phong_mode():
    """The floor in the sphere's geometric shadow, against the unshadowed
    floor's direct light: R2T and R3 (a dielectric sphere) focus the light
    there to several times it; R2 (the alpha model traced) adds only its
    indirect light, and every Phong mode (no indirect light, no ambient here)
    leaves it darker."""
    from compare.render.ladder import render_ladder

    scene = _small_glass()
    cam = scene.camera
    p, o, d, floor = plane_hits(cam, 4.0)
    centre, radius = np.array([0.0, 0.5, 0.0]), 0.5
    oc = o - centre
    b = np.sum(d * oc, axis=-1)
    covered = b * b - (oc @ oc - radius**2) > 0  # the camera sees the sphere there
    light = np.array([-1.6, 2.8, 0.9])  # the disk light's centre
    to_light = light - p
    dist = np.linalg.norm(to_light, axis=-1, keepdims=True)
    u = to_light / dist
    pc = p - centre
    bb = np.sum(u * pc, axis=-1)
    shadowed = (bb * bb - (np.sum(pc * pc, axis=-1) - radius**2) > 0) & (bb < 0)
    from scipy.ndimage import binary_erosion, uniform_filter

    # pixels whose 3 x 3 neighbourhood is all floor in the shadow (the 3 x 3 mean below)
    region = binary_erosion(floor & ~covered & shadowed)
    assert region.sum() >= 10
    unshadowed = render_phong(
        scene, PhongOptions("normalized", "none", "center", "off"), spp=16
    ).image
    ladder = render_ladder(scene, spp=256, rungs=("R2", "R2T", "R3"))

    def ratio(img):
        y = img @ np.array([0.2126, 0.7152, 0.0722])
        smooth = uniform_filter(y, 3)  # no single firefly decides
        u0 = unshadowed @ np.array([0.2126, 0.7152, 0.0722])
        return np.max(smooth[region] / uniform_filter(u0, 3)[region])

    # measured: R3 5.1, R2T 5.0, R2 1.10 (its indirect light; the kt^2 = 0.81 shadow)
    assert ratio(ladder.renders["R3"].image) > 2.0
    assert ratio(ladder.renders["R2T"].image) > 2.0
    assert ratio(ladder.renders["R2"].image) < 1.3
    for mode in ("opaque", "alpha", "refract"):
        img = render_phong(
            scene, PhongOptions("normalized", "hard", "center", "off", transparency=mode), spp=16
        ).image
        assert ratio(img) < 1.0, mode
