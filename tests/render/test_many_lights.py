"""The Phong renderer with many lights (compare.render.phong_integrator).

A scene's own lights of one kind (directional, or point lights of one spot /
attenuation configuration) beyond ``UNROLL_LIMIT`` run in a symbolic loop
over arrays of their parameters: the image is the unrolled one (up to the
order of a float32 sum), and the kernel does not grow with the number of lights.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from compare.render import phong_options
from compare.render.phong import PhongOptions, render_phong, render_phong_pass
from compare.scene import parse_scene

FLOOR = [{"rotate": {"axis": [1, 0, 0], "angle": -90}}]


def _ring(count, make):
    return [make(i, 2 * math.pi * i / count) for i in range(count)]


def _point(i, a):
    return {
        "type": "point",
        "position": [2.0 * math.cos(a), 2.2 + 0.2 * (i % 3), 2.0 * math.sin(a)],
        "intensity": [1.0, 0.8, 0.6],
    }


def _scene(lights, *, width=24, height=16, glass=True):
    shapes = [
        {"type": "rectangle", "material": "floor", "size": 6.0, "transform": FLOOR},
        {"type": "sphere", "material": "ball", "center": [0.5, 0.5, 0.0], "radius": 0.5},
    ]
    if glass:
        shapes.append(
            {"type": "sphere", "material": "glass", "center": [-0.6, 0.45, 0.3], "radius": 0.4}
        )
    return parse_scene(
        {
            "description": "many lights",
            "camera": {
                "origin": [0.0, 2.0, 4.0],
                "target": [0.0, 0.5, 0.0],
                "fov": 40,
                "width": width,
                "height": height,
            },
            "render": {"spp": 2, "seed": 3},
            "materials": {
                "floor": {"kd": [0.7, 0.6, 0.5], "ks": 0.2, "shininess": 10},
                "ball": {"kd": [0.6, 0.2, 0.1], "ks": 0.3, "shininess": 20},
                "glass": {"kd": 0.1, "ks": 0.1, "shininess": 50, "transmission": 0.6, "ior": 1.4},
            },
            "shapes": shapes,
            "lights": lights,
        }
    )


def _mixed(per_kind):
    """per_kind lights of each kind the loop handles, interleaved, and one disk light."""
    lights = []
    for i in range(per_kind):
        a = 2 * math.pi * i / per_kind
        pos = [2.0 * math.cos(a), 2.2 + 0.2 * (i % 3), 2.0 * math.sin(a)]
        lights += [
            {"type": "point", "position": pos, "intensity": [1.0, 0.8, 0.6]},
            {
                "type": "spot",
                "position": pos,
                "target": [0.0, 0.0, 0.0],
                "intensity": 3.0,
                "cutoff_angle": 30,
                "beam_width": 20,
            },
            {
                "type": "spot",
                "position": pos,
                "target": [0.3, 0.0, 0.0],
                "intensity": 2.0,
                "cutoff_angle": 40,
                "falloff": "opengl",
                "spot_exponent": 6,
            },
            {"type": "point", "position": pos, "intensity": 2.0, "attenuation": [1.0, 0.2, 0.5]},
            {
                "type": "directional",
                "direction": [math.cos(a), -1.0, math.sin(a)],
                "irradiance": 0.1,
            },
        ]
    lights.append(
        {
            "type": "area",
            "radiance": 2.0,
            "shape": {
                "type": "disk",
                "radius": 0.3,
                "transform": [
                    {"rotate": {"axis": [1, 0, 0], "angle": 90}},
                    {"translate": [0.0, 2.5, 0.5]},
                ],
            },
        }
    )
    return _scene(lights)


def test_scene_lights_loop_equals_unrolled(monkeypatch):
    """Every kind looped (limit 0) against every kind unrolled (limit 1000), for
    each model, hard and no shadows, alpha and refract, scaled and blocked
    shadows through the glass, and the visibility mask."""
    scene = _mixed(3)
    variants = {
        m: PhongOptions(m, "hard", "center", "scene") for m in ("phong", "blinn", "normalized")
    }
    variants["none"] = PhongOptions("phong", "none", "center", "scene")
    variants["refract"] = PhongOptions("phong", "hard", "center", "scene", transparency="refract")
    variants["blocked"] = PhongOptions(
        "blinn", "hard", "samples:4", "off", transparent_shadows="blocked"
    )
    out = {}
    for limit in (0, 1000):
        monkeypatch.setattr(phong_options, "UNROLL_LIMIT", limit)
        monkeypatch.setattr(phong_options, "UNROLL_LIMIT_TRANSPARENT", limit)
        out[limit] = render_phong_pass(scene, variants, masks=("visibility",), visibility_samples=4)
    for key in variants:
        looped, unrolled = out[0].renders[key].image, out[1000].renders[key].image
        assert unrolled.max() > 0
        np.testing.assert_allclose(
            looped, unrolled, rtol=1e-5, atol=1e-6 * unrolled.max(), err_msg=key
        )
    np.testing.assert_allclose(
        out[0].masks["visibility"], out[1000].masks["visibility"], rtol=1e-6, atol=1e-7
    )


def _largest_kernel(run) -> int:
    import drjit as dr

    dr.kernel_history()  # drop what came before
    dr.set_flag(dr.JitFlag.KernelHistory, True)
    try:
        run()
        history = dr.kernel_history()
    finally:
        dr.set_flag(dr.JitFlag.KernelHistory, False)
    return max(
        int(k.get("operation_count") or 0) for k in history if k.get("type") == dr.KernelType.JIT
    )


@pytest.mark.parametrize("glass", [False, True])
def test_kernel_does_not_grow_with_the_lights(glass):
    """20 and 60 point lights (both beyond UNROLL_LIMIT): one kernel size."""
    sizes = []
    for count in (20, 60):
        scene = _scene(_ring(count, _point), width=8, height=8, glass=glass)
        sizes.append(
            _largest_kernel(
                lambda: render_phong(scene, PhongOptions("phong", "hard"), spp=1, seed=1)
            )
        )
    assert sizes[0] == sizes[1] > 0


def test_few_lights_stay_unrolled():
    """At most UNROLL_LIMIT lights of a kind are unrolled: each adds to the kernel."""
    limit = phong_options.UNROLL_LIMIT
    sizes = [
        _largest_kernel(
            lambda: render_phong(
                _scene(_ring(n, _point), width=8, height=8, glass=False),
                PhongOptions("phong", "hard"),
                spp=1,
                seed=1,
            )
        )
        for n in (limit - 1, limit)
    ]
    assert sizes[1] > sizes[0]
