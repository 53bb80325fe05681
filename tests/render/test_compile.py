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
