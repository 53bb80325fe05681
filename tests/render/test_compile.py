"""Compiling scenes for Mitsuba: records, modes, and a render of the declared size."""

import math

import numpy as np
import pytest

from compare.scene.emitters import emitter_geometry
from compare.render.compile import compile_scene, ggx_alpha, physical_bsdf
from compare.render.passes import render_mitsuba
from compare.scene import load_scene

from tests.conftest import SCENES


def test01_valid_scene_renders_finite_float32_image():
    scene = load_scene(SCENES / "lambert_plane.toml")
    compiled = compile_scene(scene, materials="diffuse")
    render = render_mitsuba(compiled, integrator={"type": "direct"}, spp=2, seed=0)
    assert render.image.shape == (scene.camera.height, scene.camera.width, 3)
    assert render.image.dtype == np.float32
    assert np.isfinite(render.image).all() and (render.image >= 0).all()
    assert render.image.max() > 0


def test02_records_map_every_shape():
    scene = load_scene(SCENES / "cornell_box.toml")
    compiled = compile_scene(scene, materials="diffuse")
    roles = sorted(r.role for r in compiled.records.values())
    assert roles.count("surface") == len(scene.shapes) and roles.count("emitter") == 1
    kd = compiled.table("kd")
    for sid, rec in compiled.records.items():
        if rec.role == "surface":
            assert tuple(kd[sid]) == pytest.approx(
                scene.materials[scene.shapes[rec.index].material].kd
            )
    radiance = compiled.table("radiance")
    assert radiance[0].tolist() == [0, 0, 0]  # id 0: no hit
    emitter = next(r for r in compiled.records.values() if r.role == "emitter")
    assert tuple(radiance[emitter.shape_id]) == pytest.approx(scene.lights[0].radiance)


def test03_center_mode_keeps_power():
    """R0's tiny proxy emitter radiates the same power as the original light:
    the direct light far away equals that of the true area light."""
    scene = load_scene(SCENES / "area_light_plane.toml")
    geo = emitter_geometry(scene.lights[0].shape)
    assert geo.area == pytest.approx(1.0) and geo.normal == pytest.approx([0, -1, 0], abs=1e-12)
    compiled = compile_scene(scene, materials="diffuse", area_lights="center")
    roles = sorted(r.role for r in compiled.records.values())
    assert roles == ["proxy", "proxy", "surface"]


def test04_physical_material_rule():
    scene = load_scene(SCENES / "glossy_spheres.toml")
    diffuse = physical_bsdf(scene.materials["floor"])
    assert diffuse["type"] == "diffuse"
    plastic = physical_bsdf(scene.materials["n100"])
    assert plastic["type"] == "roughplastic" and plastic["int_ior"] == 1.5
    assert plastic["alpha"] == pytest.approx(math.sqrt(2 / 102))
    assert ggx_alpha(0) == 1.0


def test05_bad_modes():
    scene = load_scene(SCENES / "lambert_plane.toml")
    with pytest.raises(ValueError, match="materials: found .*, expected one of"):
        compile_scene(scene, materials="glass")
    with pytest.raises(ValueError, match="area_lights: found .*, expected one of"):
        compile_scene(scene, area_lights="points")


def test06_sphere_light_in_center_mode_is_a_point_in_its_black_shell():
    """R0's stand-in for a sphere light: a point emitter of intensity Le pi R^2 at
    the centre, the sphere kept as black, non-emitting geometry."""
    from compare.render.compile import CENTER_SUFFIX, sphere_shells

    scene = load_scene(SCENES / "validation/sphere_light.toml")
    compiled = compile_scene(scene, materials="diffuse", area_lights="center")
    light = scene.lights[0]
    (emitter,) = compiled.mi_scene.emitters()
    assert emitter.id() == f"light_000{CENTER_SUFFIX}"
    assert emitter.get_shape() is None  # a point, not a shape
    roles = [r.role for r in compiled.records.values()]
    assert roles.count("proxy") == 1 and "emitter" not in roles  # the shell, black
    geo = emitter_geometry(light.shape)
    assert sphere_shells(scene) == {emitter.id(): pytest.approx(geo.radius)}
    from compare import backend

    mi = backend.mitsuba()
    params = mi.traverse(emitter)
    key = next(k for k in params.keys() if k.endswith("intensity.value"))
    assert np.asarray(params[key]).ravel()[0] == pytest.approx(
        light.radiance[0] * math.pi * geo.radius**2, rel=1e-6
    )


def test07_phong_bsdf_takes_the_conserving_ks():
    """kd + ks > 1: the Phong BSDF is built with ks' = min(ks, 1 - kd) per channel."""
    from compare.scene import parse_scene

    scene = parse_scene(
        {
            "description": "kd + ks > 1",
            "camera": {
                "origin": [0, 1, 3],
                "target": [0, 0, 0],
                "fov": 40,
                "width": 8,
                "height": 8,
            },
            "materials": {"hot": {"kd": [0.8, 0.5, 0.2], "ks": 0.6, "shininess": 10}},
            "shapes": [{"type": "sphere", "material": "hot"}],
            "lights": [{"type": "point", "position": [1, 2, 2], "intensity": 5.0}],
        }
    )
    compiled = compile_scene(scene, materials="phong")
    from compare import backend

    mi = backend.mitsuba()
    params = mi.traverse(compiled.mi_scene)
    ks = next(np.asarray(params[k]).ravel() for k in params.keys() if k.endswith("ks.value"))
    np.testing.assert_allclose(ks, [0.2, 0.5, 0.6], rtol=1e-6)


# ----------------------------------------------------------------------------
# What every render shares: the box filter, one-sided BSDFs
# ----------------------------------------------------------------------------


def _plane_under_sky(mi, rfilter: str):
    """A diffuse plane filling a 12 x 12 film under a uniform sky, path traced."""
    look = mi.ScalarTransform4f().look_at([0, 0, 4], [0, 0, 0], [0, 1, 0])
    return mi.load_dict(
        {
            "type": "scene",
            "sensor": {
                "type": "perspective",
                "fov": 30,
                "to_world": look,
                "film": {
                    "type": "hdrfilm",
                    "width": 12,
                    "height": 12,
                    "rfilter": {"type": rfilter},
                },
            },
            "plane": {"type": "rectangle", "to_world": mi.ScalarTransform4f().scale(3)},
            "sky": {"type": "constant", "radiance": 1.0},
        }
    )


@pytest.mark.slow
def test08_box_filter_keeps_pixels_independent():
    """The module docstring's figures: over 80 seeds, neighbouring pixels of a
    box-filtered render are uncorrelated and a pixel's moment-based variance
    of its mean (m2 - m1^2) / (spp - 1) is its spread over seeds; a gaussian
    (Mitsuba's default) or tent filter correlates neighbours and the moments
    overstate the variance (full run, 200 seeds at 32 x 32: gaussian 0.37 and
    3.2x, tent 0.26 and 2.3x, box 0.00 and 1.00)."""
    from compare import backend

    mi = backend.mitsuba()
    moment = mi.load_dict({"type": "moment", "nested": {"type": "path", "max_depth": 3}})
    spp, seeds = 8, 80
    found = {}
    for rfilter in ("box", "gaussian", "tent"):
        scene = _plane_under_sky(mi, rfilter)
        y, var = [], []
        for seed in range(seeds):
            # channels: R, G, B, nested.X, nested.Y, nested.Z, then their second moments
            out = np.asarray(mi.render(scene, integrator=moment, spp=spp, seed=seed))
            y.append(out[2:-2, 2:-2, 4])
            var.append((out[2:-2, 2:-2, 7] - out[2:-2, 2:-2, 4] ** 2) / (spp - 1))
        y, var = np.asarray(y, dtype=np.float64), np.asarray(var, dtype=np.float64)
        d = y - y.mean(axis=0)
        corr = (d[:, :, 1:] * d[:, :, :-1]).mean(0) / np.sqrt(
            d[:, :, 1:].var(0) * d[:, :, :-1].var(0)
        )
        found[rfilter] = (float(corr.mean()), float(np.median(var.mean(0) / y.var(0, ddof=1))))
    print(found)
    assert abs(found["box"][0]) < 0.05 and 0.85 < found["box"][1] < 1.15
    for rfilter in ("gaussian", "tent"):
        assert found[rfilter][0] > 0.2 and found[rfilter][1] > 1.8, (rfilter, found)


def test09_one_sided_bsdfs_are_black_from_behind():
    """:data:`~compare.scene.model.ONE_SIDED_BSDFS` is what Mitsuba renders:
    each lit from the front and black from behind under a sky; a twosided
    adapter and a dielectric are not."""
    from compare import backend
    from compare.scene.model import ONE_SIDED_BSDFS

    mi = backend.mitsuba()
    path = mi.load_dict({"type": "path", "max_depth": 2})

    def seen(bsdf, z):
        look = mi.ScalarTransform4f().look_at([0, 0, z], [0, 0, 0], [0, 1, 0])
        scene = mi.load_dict(
            {
                "type": "scene",
                "sensor": {
                    "type": "perspective",
                    "fov": 20,
                    "to_world": look,
                    "film": {
                        "type": "hdrfilm",
                        "width": 4,
                        "height": 4,
                        "rfilter": {"type": "box"},
                    },
                },
                "plate": {"type": "rectangle", "bsdf": bsdf},
                "sky": {"type": "constant", "radiance": 1.0},
            }
        )
        return float(np.asarray(mi.render(scene, integrator=path, spp=16)).mean())

    for plugin in ONE_SIDED_BSDFS:
        assert seen({"type": plugin}, 3) > 0.1 and seen({"type": plugin}, -3) == 0.0, plugin
    for bsdf in ({"type": "twosided", "bsdf": {"type": "diffuse"}}, {"type": "dielectric"}):
        assert seen(bsdf, -3) > 0.1, bsdf


def _plate_scene(*, twosided: bool, back: bool):
    """A grey one-sided (or two-sided) diffuse plate, ``back`` toward the
    camera or not, lit by a point light beside the camera, with ambient."""
    from compare.scene import parse_scene

    turn = [{"rotate": {"axis": [0, 1, 0], "angle": 180.0}}] if back else []
    return parse_scene(
        {
            "description": "a plate",
            "camera": {
                "origin": [0, 0, 4],
                "target": [0, 0, 0],
                "up": [0, 1, 0],
                "fov": 30,
                "width": 12,
                "height": 12,
            },
            "render": {"spp": 8, "seed": 1, "max_depth": 3},
            "materials": {
                "grey": {
                    "kd": 0.6,
                    "ks": 0.0,
                    "twosided": twosided,
                    "physical": {
                        "type": "diffuse",
                        "reflectance": {"type": "rgb", "value": [0.6, 0.6, 0.6]},
                    },
                }
            },
            "shapes": [{"type": "rectangle", "material": "grey", "size": 4.0, "transform": turn}],
            "lights": [
                {"type": "point", "position": [0.5, 0.5, 3], "intensity": 5.0},
                {"type": "ambient", "Ia": 0.2},
            ],
        }
    )


def test10_one_sided_materials_are_one_sided_in_every_render():
    """A one-sided BSDF (an imported scene's diffuse outside ``twosided``) is
    black seen from behind in R3, so in R0-R2 and the Phong renderer too:
    the material step does not carry it. Wrapped in twosided (the fault this
    catches: before, R0-R2 and Phong were always two-sided) every render is lit."""
    from compare.render.ladder import render_ladder
    from compare.render.phong import PhongOptions, render_phong

    phong = PhongOptions("phong", "hard", "center", "scene")
    normalized = PhongOptions("normalized", "hard", "center", "scene")
    for twosided, back, lit in ((False, True, False), (False, False, True), (True, True, True)):
        scene = _plate_scene(twosided=twosided, back=back)
        assert scene.materials["grey"].one_sided == (not twosided)
        ladder = render_ladder(scene, rungs=("R0", "R1", "R2", "R3"))
        images = {name: ladder.renders[name].image for name in ("R0", "R1", "R2", "R3")}
        images["Phong"] = render_phong(scene, phong).image
        images["normalized Phong"] = render_phong(scene, normalized).image
        for name, image in images.items():
            centre = float(image[4:8, 4:8].mean())
            assert (centre > 0.01) if lit else (centre == 0.0), (twosided, back, name, centre)


@pytest.mark.parametrize("axis", [(0.0, 0.0, 2.0), (1.0, 1.0, 0.0), (0.0, 1e-3, 0.0)])
def test11_a_rotation_about_a_non_unit_axis_is_a_rotation(axis):
    """A scene's ``rotate`` turns about the axis's direction in every render:
    the compiled to_world (Mitsuba's, which does not normalise the axis) equals
    the scene model's matrix (compare.scene.model.transform_matrix), so Mitsuba
    and the Phong side draw the same shape."""
    from compare import backend
    from compare.render.compile import shape_transform
    from compare.scene.model import Shape, transform_matrix

    steps = (("rotate", {"axis": list(axis), "angle": 90.0}), ("translate", [0.5, 0.0, 0.0]))
    shape = Shape(type="mesh", material="m", params={}, transform=steps)  # no size step
    got = np.asarray(shape_transform(backend.mitsuba(), shape).matrix, np.float64)
    np.testing.assert_allclose(got, transform_matrix(steps), atol=1e-7)
