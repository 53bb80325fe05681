"""compare.report.lights: each light as a sentence in the scene's own words."""

import copy
import tomllib
from pathlib import Path

import pytest

from compare.cli import suite_paths

from compare.report.lights import describe_light, light_rows
from compare.scene import parse_scene

ROOT = Path(__file__).resolve().parents[2]


def _scene(lights, shapes=None):
    data = copy.deepcopy(tomllib.loads((ROOT / "scenes" / "lambert_plane.toml").read_text()))
    data["lights"] = lights
    if shapes is not None:
        data["shapes"] = shapes
    return parse_scene(data, name="lights")


def test01_each_kind_in_the_scene_s_words():
    s = _scene(
        [
            {
                "type": "area",
                "radiance": 4.0,
                "shape": {
                    "type": "rectangle",
                    "size": 1.6,
                    "transform": [
                        {"rotate": {"axis": [1, 0, 0], "angle": 90}},
                        {"translate": [0.6, 2.8, 0.3]},
                    ],
                },
            },
            {"type": "point", "position": [1.0, 3.0, 1.0], "intensity": 5.0},
            {"type": "directional", "direction": [0, -2, 0], "irradiance": 1.0},
            {"type": "ambient", "Ia": 0.05},
        ]
    )
    assert [describe_light(light) for light in s.lights] == [
        "area light: rectangle 1.6 x 1.6 m at (0.6, 2.8, 0.3), facing -y, radiance 4 W m⁻² sr⁻¹",
        "point light at (1, 3, 1), 5 W/sr",
        "directional light travelling (0, -1, 0), 1 W/m²",  # the unit direction the scene means
        "ambient Ia 0.05",
    ]
    assert [r["type"] for r in light_rows(s.lights)] == ["area", "point", "directional", "ambient"]


def test02_colours_sizes_and_other_shapes():
    s = _scene(
        [
            {"type": "point", "position": [0.5, 1.5, 0.3], "intensity": [6, 6, 5]},
            {
                "type": "area",
                "radiance": [18.4, 14.0, 6.75],
                "shape": {
                    "type": "rectangle",
                    "size": [0.47, 0.38],
                    "transform": [
                        {"scale": 2.0},
                        {"rotate": {"axis": [1, 0, 0], "angle": 90}},
                        {"translate": [0, 0.99, 0]},
                    ],
                },
            },
            {
                "type": "area",
                "radiance": 3.0,
                "shape": {
                    "type": "disk",
                    "radius": 0.35,
                    "transform": [
                        {"rotate": {"axis": [0, 1, 0], "angle": -90}},
                        {"translate": [-2, 0.8, 0.5]},
                    ],
                },
            },
            {
                "type": "area",
                "radiance": 2.0,
                "shape": {"type": "sphere", "center": [0, 2, 0], "radius": 0.25},
            },
            {
                "type": "area",
                "radiance": 1.0,
                "shape": {
                    "type": "rectangle",
                    "size": 1.0,
                    "transform": [{"rotate": {"axis": [1, 0, 0], "angle": 120}}],
                },
            },
        ]
    )
    text = [describe_light(light) for light in s.lights]
    assert text[0] == "point light at (0.5, 1.5, 0.3), (6, 6, 5) W/sr"
    # world-space size after the scale, no round-off noise in the position
    assert text[1] == (
        "area light: rectangle 0.94 x 0.76 m at (0, 0.99, 0), facing -y, "
        "radiance (18.4, 14, 6.75) W m⁻² sr⁻¹"
    )
    assert text[2] == (
        "area light: disk of radius 0.35 m at (-2, 0.8, 0.5), facing -x, radiance 3 W m⁻² sr⁻¹"
    )
    assert text[3] == (
        "area light: sphere of radius 0.25 m at (0, 2, 0), emitting outward, radiance 2 W m⁻² sr⁻¹"
    )
    # not along an axis: the unit normal, 3 digits
    assert text[4].startswith(
        "area light: rectangle 1 x 1 m at (0, 0, 0), facing (0, -0.866, -0.5)"
    )


def test03_zero_and_unknown_lights_do_not_break_the_list():
    s = _scene([{"type": "point", "position": [0.5, 1.5, 0.3], "intensity": 0.0}])
    assert describe_light(s.lights[0]) == "point light at (0.5, 1.5, 0.3), 0 W/sr"

    from dataclasses import dataclass

    @dataclass(frozen=True)
    class LaserLight:  # a kind this module does not know yet
        position: tuple
        cutoff: float
        type: str = "laser"

    assert (
        describe_light(LaserLight((0, 1, 0), 30.0))
        == "laser light: position (0, 1, 0), cutoff 30.0"
    )


@pytest.mark.parametrize(
    "path",
    suite_paths(ROOT / "scenes") + sorted((ROOT / "scenes" / "validation").glob("*.toml")),
    ids=lambda p: p.stem,
)
def test04_the_suite_reads_as_sentences(path):
    from compare.scene import load_scene

    for light in load_scene(path).lights:
        text = describe_light(light)
        assert "(" not in text.split(" ")[0] and "=" not in text and "{" not in text, text
        assert "params" not in text and "material=None" not in text, text


def test_spot_lights_and_attenuation_in_words():
    s = _scene(
        [
            {
                "type": "spot",
                "position": [0, 3, 0],
                "direction": [0, -2, 0],
                "intensity": 10.0,
                "cutoff_angle": 30,
                "beam_width": 20,
            },
            {
                "type": "spot",
                "position": [1, 2, 0],
                "target": [1, 2, 5],
                "intensity": [4, 3, 2],
                "cutoff_angle": 40,
                "falloff": "opengl",
                "spot_exponent": 8,
                "attenuation": [1, 0.5, 0.25],
            },
            {
                "type": "point",
                "position": [1.0, 3.0, 1.0],
                "intensity": 5.0,
                "attenuation": [0, 0, 1],
            },
        ]
    )
    assert [describe_light(light) for light in s.lights] == [
        "spot light at (0, 3, 0) pointing -y, 10 W/sr on the axis, cutoff 30°, beam 20°, "
        "mitsuba falloff",
        "spot light at (1, 2, 0) pointing +z, (4, 3, 2) W/sr on the axis, cutoff 40°, "
        "beam 30°, opengl falloff cos^8, attenuation 1 / (1 + 0.5 d + 0.25 d²) (Phong only)",
        "point light at (1, 3, 1), 5 W/sr, attenuation 1 / (0 + 0 d + 1 d²) (Phong only)",
    ]
    assert [r["type"] for r in light_rows(s.lights)] == ["spot", "spot", "point"]


def test_an_environment_map_in_words():
    """The map's file name (not its path), its scale and its rotation as an
    angle about an axis; no rotation, no words for it."""
    from compare.scene.model import EnvmapLight  # noqa: PLC0415 - only this test makes one

    turned = EnvmapLight(
        "/any/folder/sky.exr", 3.0, (("rotate", {"axis": [0, 2, 0], "angle": 120}),)
    )
    assert describe_light(turned) == (
        "environment map sky.exr, scale 3, turned 120° about (0, 1, 0) (the path-traced "
        "rungs; R0 and Phong: its 16 median-cut directional lights)"
    )
    half = EnvmapLight("sky.exr", 1.0, (("rotate", {"axis": [1, 0, 0], "angle": 180}),))
    assert "turned 180° about (1, 0, 0)" in describe_light(half)
    assert "turned" not in describe_light(EnvmapLight("sky.exr"))


def test_an_imported_bsdf_in_words():
    from compare.report.build import bsdf_text  # noqa: PLC0415 - the page's helper

    assert (
        bsdf_text(
            {
                "type": "diffuse",
                "reflectance": {
                    "type": "checkerboard",
                    "color0": {"type": "rgb", "value": (0.4, 0.4, 0.4)},
                    "to_uv": ((8, 0, 0), (0, 8, 0), (0, 0, 1)),
                },
            }
        )
        == "diffuse: reflectance checkerboard (color0 (0.4, 0.4, 0.4), to_uv [8 0 0; 0 8 0; 0 0 1])"
    )
    assert bsdf_text({"type": "conductor"}) == "conductor"
    assert "{" not in bsdf_text({"type": "twosided", "bsdf": {"type": "diffuse"}})
