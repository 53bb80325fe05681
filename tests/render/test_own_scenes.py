"""What imported scenes need from the renderers (issue 11, items 4-5).

A textured diffuse plane under a point light against the closed form
kd(uv) I cos(theta) / (pi r^2) per pixel (kd decoded from the PNG here, by
colour-science's sRGB transfer function); a checkerboard kd the same in the
Phong renderer and R0; meshes handed over as arrays; any mesh as an area
light: a planar mesh light equals the rectangle light it traces, its
``samples:N`` converges to R1 about as 1/N; a cube light's ``center`` lobes
and their R0 proxies agree (validation); the uniform environment
(``constant``) in the path-traced rungs and as Phong's ambient.
"""

import math
from dataclasses import replace

import numpy as np
import pytest

from compare.render.ladder import render_ladder
from compare.render.phong import PhongOptions, render_phong
from compare.scene import parse_scene
from compare.scene.imported import MeshArrays

from tests.render.test_phong import FLOOR, plane_hits, sphere_hits

LIGHT = {"type": "point", "position": [0.8, 2.5, 0.6], "intensity": 6.0}
CAMERA = {
    "origin": [0.0, 2.0, 3.0],
    "target": [0.0, 0.0, 0.0],
    "fov": 50,
    "width": 48,
    "height": 36,
}


def _png(path, pixels):
    from PIL import Image

    Image.fromarray(np.asarray(pixels, dtype=np.uint8)).save(path)


def test01_textured_plane_equals_the_closed_form(tmp_path):
    import colour

    rng = np.random.default_rng(3)
    pixels = rng.integers(20, 235, size=(4, 4, 3))
    _png(tmp_path / "albedo.png", pixels)
    data = {
        "description": "a textured plane",
        "camera": CAMERA,
        "materials": {
            "tex": {"kd": {"texture": "bitmap", "filename": "albedo.png", "filter_type": "nearest"}}
        },
        "shapes": [{"type": "rectangle", "material": "tex", "size": 4.0, "transform": FLOOR}],
        "lights": [LIGHT],
    }
    (tmp_path / "s.toml").write_text("")  # anchors the texture's relative path
    scene = parse_scene(data, path=tmp_path / "s.toml")
    mat = scene.materials["tex"]
    linear = colour.models.eotf_sRGB(pixels / 255.0)
    assert mat.textured and mat.kd == pytest.approx(tuple(linear.reshape(-1, 3).mean(0)), rel=1e-5)
    assert mat.kd_max == pytest.approx(tuple(linear.reshape(-1, 3).max(0)), rel=1e-5)
    img = render_phong(
        scene, PhongOptions("phong", "hard", "center", "off"), spp=1, pixel_centers=True
    ).image
    p, _, _, inside = plane_hits(scene.camera, 2.0)
    # Mitsuba's rectangle: uv = (x / w + 1/2, y / h + 1/2) in object space (x, -z world
    # here); a bitmap's row 0 (the image's top) is v in [0, 1/4); nearest filtering
    u, v = p[..., 0] / 4.0 + 0.5, -p[..., 2] / 4.0 + 0.5
    col, row = np.floor(u * 4).astype(int), np.floor(v * 4).astype(int)
    away = (np.abs(u * 4 - np.round(u * 4)) > 1e-3) & (np.abs(v * 4 - np.round(v * 4)) > 1e-3)
    ok = inside & away
    kd = linear[np.clip(row, 0, 3), np.clip(col, 0, 3)]
    to_light = np.asarray(LIGHT["position"]) - p
    r2 = np.sum(to_light**2, axis=-1)
    cos = to_light[..., 1] / np.sqrt(r2)
    expected = kd * (LIGHT["intensity"] * cos / (math.pi * r2))[..., None]
    np.testing.assert_allclose(img[ok], expected[ok], rtol=1e-4, atol=1e-7)
    assert ok.sum() > 500


def _checker_scene(light_shape, meshes=None, extra_lights=()):
    data = {
        "description": "a checkerboard floor under a light",
        "camera": CAMERA,
        "render": {"spp": 32, "seed": 2},
        "materials": {
            "board": {
                "kd": {
                    "texture": "checkerboard",
                    "color0": [0.8, 0.7, 0.6],
                    "color1": 0.15,
                    "to_uv": [[4, 0, 0], [0, 4, 0], [0, 0, 1]],
                }
            },
            "ball": {"kd": [0.6, 0.2, 0.1], "ks": 0.2, "shininess": 30},
        },
        "shapes": [
            {"type": "rectangle", "material": "board", "size": 4.0, "transform": FLOOR},
            {"type": "sphere", "material": "ball", "center": [0, 0.35, 0], "radius": 0.35},
        ],
        "lights": [{"type": "area", "radiance": 6.0, "shape": light_shape}, *extra_lights],
    }
    return parse_scene(data, meshes=meshes)


QUAD = MeshArrays(
    np.array([[-0.3, 0, -0.3], [0.3, 0, -0.3], [0.3, 0, 0.3], [-0.3, 0, 0.3]], np.float32),
    np.array([[0, 1, 2], [0, 2, 3]], np.uint32),
)  # counter-clockwise from below
RECT = {
    "type": "rectangle",
    "size": 0.6,
    "transform": [{"rotate": {"axis": [1, 0, 0], "angle": 90}}, {"translate": [0, 2.0, 0]}],
}
MESH = {"type": "mesh", "file": "meshes/quad.ply", "transform": [{"translate": [0, 2.0, 0]}]}


def test02_a_planar_mesh_light_is_the_rectangle_it_traces():
    mesh = _checker_scene(MESH, meshes={"meshes/quad.ply": QUAD})
    rect = _checker_scene(RECT)
    options = PhongOptions("normalized", "hard", "center", "off")
    a = render_phong(mesh, options, spp=4).image
    b = render_phong(rect, options, spp=4).image
    np.testing.assert_allclose(a, b, rtol=1e-4, atol=1e-6)
    la, lb = (render_ladder(s, spp=32, rungs=("R0", "R1")) for s in (mesh, rect))
    np.testing.assert_allclose(la.renders["R0"].image, lb.renders["R0"].image, rtol=1e-3, atol=1e-6)
    # R1: the same emitter, two shapes (noise of independent triangle sampling)
    assert la.renders["R1"].image.mean() == pytest.approx(lb.renders["R1"].image.mean(), rel=0.02)


def test03_mesh_light_samples_converge_to_r1_as_1_over_n():
    """samples:N on a (non-planar, 4-triangle) mesh light close over a floor:
    at pixel centres the error against the converged N = 4096 falls about as
    1/N (a smooth integrand, stratified points), and the converged image is
    R1 within R1's noise."""
    tent = MeshArrays(
        np.array(
            [[-0.5, 0, -0.4], [0.5, 0, -0.4], [0.5, 0, 0.4], [-0.5, 0, 0.4], [0, 0.3, 0]],
            np.float32,
        ),
        np.array([[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]], np.uint32),
    )
    shape = {"type": "mesh", "file": "meshes/tent.ply", "transform": [{"translate": [0, 0.7, 0]}]}
    scene = _checker_scene(shape, meshes={"meshes/tent.ply": tent})
    scene = replace(scene, shapes=scene.shapes[:1])  # the floor alone: no occluder

    def phong(n, **kw):
        return render_phong(
            scene, PhongOptions("normalized", "hard", f"samples:{n}", "off"), **kw
        ).image

    limit = phong(4096, spp=1, pixel_centers=True)
    errors = [
        float(np.sqrt(np.mean((phong(n, spp=1, pixel_centers=True) - limit) ** 2)))
        for n in (4, 16, 64)
    ]
    assert errors[0] / errors[1] > 2.5 and errors[1] / errors[2] > 2.5, errors  # 1/sqrt(N): 2
    r1 = render_ladder(scene, spp=256, rungs=("R1",)).renders["R1"]
    converged = phong(4096, spp=256)
    noise = float(np.sqrt(np.mean(r1.variance_of_mean_xyz()[..., 1])))
    y = np.array([0.2126, 0.7152, 0.0722])
    assert float(np.sqrt(np.mean(((converged - r1.image) @ y) ** 2))) < 3 * noise, noise


def test04_a_cube_light_validates():
    """A closed mesh light (a cube: six lobes inside its own black shell):
    Phong's ``center`` lobes and R0's proxies agree."""
    from compare.analysis.validation import validate_scene

    cube = {"type": "cube", "size": 0.3, "transform": [{"translate": [0.2, 1.6, 0.3]}]}
    scene = _checker_scene(cube)
    assert len(scene.lights[0].shape.params) >= 1
    result = validate_scene(scene)
    assert result.passed, result.verdict
    wrong = validate_scene(scene, fault="light+2%")
    assert not wrong.passed


def test05_the_environment_in_the_rungs_and_as_ambient():
    scene = _checker_scene(RECT)
    sky = _checker_scene(RECT, extra_lights=[{"type": "constant", "radiance": 0.2}])
    assert sky.ambient == (0.2, 0.2, 0.2)
    p = render_phong(
        sky, PhongOptions("phong", "hard", "center", "scene"), spp=1, pixel_centers=True
    ).image
    _, _, _, floor = plane_hits(sky.camera, 2.0)
    miss = ~floor & ~sphere_hits(sky.camera, (0, 0.35, 0), 0.35)  # camera rays that hit nothing
    np.testing.assert_allclose(p[miss], 0.2)  # they see the sky
    r = {s: render_ladder(x, spp=16, rungs=("R0", "R2")) for s, x in (("sky", sky), ("no", scene))}
    # R0 does not light with the sky (Phong's ambient); a ray that misses sees it, as in Phong
    from compare.render.phong import render_phong_pass

    seen = render_phong_pass(sky, {"p": PhongOptions()}, spp=16, masks=("emitter",)).masks[
        "emitter"
    ]
    hit = seen == 0.0  # every sample of the pixel hits a surface (same samples)
    np.testing.assert_array_equal(
        r["sky"].renders["R0"].image[hit], r["no"].renders["R0"].image[hit]
    )
    assert r["sky"].renders["R2"].image.mean() > r["no"].renders["R2"].image.mean() + 0.05


def test06_checkerboard_kd_is_the_same_in_phong_and_r0():
    from compare.analysis.validation import validate_scene

    result = validate_scene(_checker_scene(RECT))
    assert result.passed, result.verdict
    assert not validate_scene(_checker_scene(RECT), fault="no-pi").passed


def test07_a_mesh_light_shines_through_a_transparent_surface():
    """A triangle emitter's center lobes, which its own shell does not shadow,
    still pass a transparent surface scaled by its kt: the same image as the
    rectangle light it traces, in the Phong renderer and in R0 (found by
    trying a foreign scene: the glass sphere's shadow was black)."""

    def scene(light):
        data = {
            "description": "a mesh light over a glassy sphere",
            "camera": CAMERA,
            "render": {"spp": 16, "seed": 2},
            "materials": {
                "floor": {"kd": 0.6},
                "glass": {"kd": 0.1, "transmission": 0.8, "ior": 1.5},
            },
            "shapes": [
                {"type": "rectangle", "material": "floor", "size": 4.0, "transform": FLOOR},
                {"type": "sphere", "material": "glass", "center": [0, 0.5, 0], "radius": 0.4},
            ],
            "lights": [{"type": "area", "radiance": 6.0, "shape": light}],
        }
        return parse_scene(data, meshes={"meshes/quad.ply": QUAD})

    mesh, rect = scene(MESH), scene(RECT)
    options = PhongOptions("phong", "hard", "center", "off")
    a = render_phong(mesh, options, spp=4).image
    b = render_phong(rect, options, spp=4).image
    np.testing.assert_allclose(a, b, rtol=1e-4, atol=1e-6)
    _, _, _, floor = plane_hits(mesh.camera, 2.0)
    under = floor & ~sphere_hits(mesh.camera, (0, 0.5, 0), 0.4)
    blocked = render_phong(mesh, replace(options, transparent_shadows="blocked"), spp=4).image
    assert (blocked[under].sum(-1) == 0).sum() > 10  # the sphere's full shadow ...
    shadow = under & (blocked.sum(-1) == 0)
    assert np.all(a[shadow].sum(-1) > 0)  # ... lit through kt^2 when scaled
    ra, rb = (render_ladder(s, spp=16, rungs=("R0",)).renders["R0"].image for s in (mesh, rect))
    np.testing.assert_allclose(ra, rb, rtol=1e-3, atol=1e-6)
    assert np.all(ra[shadow].sum(-1) > 0)


def test08_an_obj_box_with_an_emissive_ceiling_validates():
    """The OBJ/MTL Cornell-like box (tests/scene/data/obj/box): its light is
    the MTL's Ke on a mesh, and validate passes on it (and rejects a fault)."""
    from compare.analysis.validation import validate_scene
    from compare.scene import load_scene

    from tests.conftest import ROOT

    scene = load_scene(ROOT / "tests" / "scene" / "data" / "obj" / "box" / "box.obj")
    scene = replace(
        scene,
        camera=replace(scene.camera, width=48, height=48),
        render=replace(scene.render, spp=16),
    )
    assert [l.type for l in scene.lights][:1] == ["area"] and scene.lights[0].shape.type == "mesh"
    assert scene.lights[0].radiance == pytest.approx((18.387, 13.9873, 6.75357))
    result = validate_scene(scene)
    assert result.passed, result.verdict
    assert not validate_scene(scene, fault="no-cos").passed


def test09_a_cylinder_light_validates_and_converges():
    """Mitsuba's cylinder as an area light: its 64-facet side gives the center
    lobes (R0's proxies the same, so validation holds) and samples:N points,
    which converge to R1, the true cylinder."""
    from compare.analysis.validation import validate_scene

    scene = parse_scene(
        {
            "description": "a tube light over a floor",
            "camera": CAMERA,
            "render": {"spp": 32, "seed": 1},
            "materials": {"floor": {"kd": 0.6}},
            "shapes": [{"type": "rectangle", "material": "floor", "size": 4.0, "transform": FLOOR}],
            "lights": [
                {
                    "type": "area",
                    "radiance": 3.0,
                    "shape": {
                        "type": "cylinder",
                        "radius": 0.1,
                        "p0": [-0.5, 1.2, 0],
                        "p1": [0.5, 1.2, 0],
                    },
                }
            ],
        }
    )
    assert validate_scene(scene).passed
    r1 = render_ladder(scene, spp=256, rungs=("R1",)).renders["R1"]
    p = render_phong(scene, PhongOptions("normalized", "hard", "samples:256", "off"), spp=256)
    _, _, _, floor = plane_hits(scene.camera, 2.0)
    y = np.array([0.2126, 0.7152, 0.0722])
    assert abs(float((p.image[floor] @ y).mean()) / float((r1.image[floor] @ y).mean()) - 1) < 0.02
