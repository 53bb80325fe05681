"""Mitsuba references against analytic answers, and the pass machinery."""

import math


from compare.render.compile import compile_scene
from compare.render.passes import pass_plan, pass_seed, render_mitsuba
from compare.scene import parse_scene


def test01_pass_plan_covers_spp():
    assert sum(pass_plan(512, 512, 64, max_samples=1 << 20)) == 64
    assert max(pass_plan(512, 512, 64, max_samples=1 << 20)) == 4
    assert list(pass_plan(4, 4, 3)) == [3]
    assert list(pass_plan(2048, 2048, 2, max_samples=1000)) == [1, 1]
    assert list(pass_plan(10, 10, 7, max_samples=300)) == [3, 3, 1]
    huge = pass_plan(16384, 16384, 2**32 - 1)  # nothing materialised
    assert (huge.per_pass, len(huge)) == (1, 2**32 - 1)
    seeds = {pass_seed(s, i) for s in range(4) for i in range(16)}
    assert len(seeds) == 64


def _lambert_polygon_centre(a, h):
    """Irradiance under the centre of a square light of half-size a at height h,
    radiance 1 (Lambert's polygon formula): E = 4 (a / s) atan(a / s), s = sqrt(a^2 + h^2)."""
    s = math.sqrt(a * a + h * h)
    return 4 * (a / s) * math.atan(a / s)


def test02_area_light_plane_matches_lambert_polygon_formula(lambert_plane_data):
    """A white floor (kd = 1) under the square light, seen straight from below the
    camera looking at it from the side, below the light: the centre pixel's radiance is E / pi within 3 sigma."""
    data = {
        "description": "analytic check",
        "camera": {
            "origin": [0, 0.5, 3],
            "target": [0, 0, 0],
            "up": [0, 1, 0],
            "fov": 0.5,
            "width": 3,
            "height": 3,
        },
        "materials": {"white": {"kd": 1.0}},
        "shapes": [
            {
                "type": "rectangle",
                "material": "white",
                "size": 4.0,
                "transform": [{"rotate": {"axis": [1, 0, 0], "angle": -90}}],
            }
        ],
        "lights": [
            {
                "type": "area",
                "radiance": 1.0,
                "shape": {
                    "type": "rectangle",
                    "size": 1.0,
                    "transform": [
                        {"rotate": {"axis": [1, 0, 0], "angle": 90}},
                        {"translate": [0, 1, 0]},
                    ],
                },
            }
        ],
    }
    scene = parse_scene(data)
    render = render_mitsuba(
        compile_scene(scene, materials="diffuse"), integrator={"type": "direct"}, spp=4096, seed=11
    )
    expected = _lambert_polygon_centre(0.5, 1.0) / math.pi
    value = float(render.image[1, 1, 1])
    sigma = math.sqrt(render.variance_of_mean_xyz()[1, 1, 1])
    assert sigma > 0
    assert abs(value - expected) < 3 * sigma, (value, expected, sigma)
    # and a 2 % brighter light would be told apart at this spp
    assert abs(1.02 * expected - value) > 3 * sigma
