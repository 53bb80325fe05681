"""What one Phong pass shares among its variants (compare.render.phong_integrator).

Variants that a scene renders alike (the area-light strategy without area
lights, Gouraud without meshes, transparency options without transparent
surfaces, ambient "off" where the scene has none) are rendered once, and each
still gets exactly the image and moments it gets rendered alone.
"""

from __future__ import annotations

import numpy as np

from compare.render.compile import compile_scene
from compare.render.phong import PhongOptions, render_phong, render_phong_pass
from compare.scene import parse_scene

FLOOR = [{"rotate": {"axis": [1, 0, 0], "angle": -90}}]


def _scene(lights):
    return parse_scene(
        {
            "description": "a sphere on a floor",
            "camera": {
                "origin": [0.0, 2.0, 4.0],
                "target": [0.0, 0.5, 0.0],
                "fov": 40,
                "width": 16,
                "height": 12,
            },
            "materials": {
                "grey": {"kd": [0.7, 0.6, 0.5]},
                "red": {"kd": [0.8, 0.2, 0.1], "ks": 0.15, "shininess": 30},
            },
            "shapes": [
                {"type": "rectangle", "material": "grey", "size": 6.0, "transform": FLOOR},
                {"type": "sphere", "material": "red", "center": [0, 0.6, 0], "radius": 0.6},
            ],
            "lights": lights,
        }
    )


VARIANTS = {
    "classic": PhongOptions(),
    "samples": PhongOptions(area_lights="samples:4"),
    "no_ambient": PhongOptions(ambient="off"),
    "gouraud": PhongOptions(shading="gouraud"),
    "refract": PhongOptions(transparency="refract", transparent_shadows="blocked"),
    "blinn": PhongOptions(model="blinn"),
    "none": PhongOptions(shadows="none"),
}


def test_variants_that_render_alike_are_rendered_once():
    from compare.render.phong_integrator import PhongIntegrator

    scene = _scene([{"type": "point", "position": [1.5, 3.0, 1.0], "intensity": 8.0}])
    compiled = compile_scene(scene, materials="phong", area_lights="area")
    integrator = PhongIntegrator.for_scene(compiled, VARIANTS)
    assert {k: integrator.source(k) for k in VARIANTS} == {
        "classic": "classic",
        "samples": "classic",
        "no_ambient": "classic",
        "gouraud": "classic",
        "refract": "classic",
        "blinn": "blinn",
        "none": "none",
    }
    assert integrator.aov_names() == [f"{k}.{c}" for k in ("blinn", "none") for c in "RGBXYZ"]
    both = render_phong_pass(scene, VARIANTS, spp=2, seed=1)
    for key, options in VARIANTS.items():
        alone = render_phong(scene, options, spp=2, seed=1)
        np.testing.assert_array_equal(both.renders[key].image, alone.image, err_msg=key)
        np.testing.assert_array_equal(both.renders[key].m1_xyz, alone.m1_xyz, err_msg=key)
        np.testing.assert_array_equal(both.renders[key].m2_xyz, alone.m2_xyz, err_msg=key)
        assert both.renders[key].settings["area_lights"] == options.area_lights


def test_options_that_matter_keep_their_own_image():
    """With an area light and an ambient term the strategy and the ambient
    choice change the image: nothing is shared."""
    from compare.render.phong_integrator import PhongIntegrator

    scene = _scene(
        [
            {"type": "ambient", "Ia": 0.05},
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
    compiled = compile_scene(scene, materials="phong", area_lights="area")
    variants = {k: VARIANTS[k] for k in ("classic", "samples", "no_ambient")}
    integrator = PhongIntegrator.for_scene(compiled, variants)
    assert {k: integrator.source(k) for k in variants} == {k: k for k in variants}
    out = render_phong_pass(scene, variants, spp=2, seed=1)
    assert not np.array_equal(out.renders["classic"].image, out.renders["samples"].image)
    assert not np.array_equal(out.renders["classic"].image, out.renders["no_ambient"].image)
