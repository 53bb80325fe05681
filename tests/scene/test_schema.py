"""The scene schema: every kind of bad value names the field path, what was
found and what was expected; every problem is reported at once; every number
must be finite (one walk over the parsed data, before any bound)."""

import math

import pytest

from compare.scene import SceneError, parse_scene
from compare.scene.schema import (
    FLOAT32_MAX,
    INT32_MAX,
    UINT32_MAX,
    nonfinite_numbers,
    schema_problems,
)

from tests.conftest import SCENES


def _problems(data, path=SCENES / "lambert_plane.toml"):
    with pytest.raises(SceneError) as info:
        parse_scene(data, path=path)
    return info.value.problems, str(info.value)


@pytest.mark.parametrize(
    "mutate, field, expected",
    [
        (lambda d: d["shapes"][0].update(radiuss=1), "shapes[0].radiuss", "unknown key 'radiuss'"),
        (lambda d: d.update(camra={}), "camra", "unknown key 'camra'"),
        (lambda d: d["camera"].update(width="96"), "camera.width", "expected integer"),
        (lambda d: d["camera"].update(fov=[45]), "camera.fov", "expected number"),
        (lambda d: d["materials"]["grey"].update(kd=1.5), "materials.grey.kd", "<= 1.0"),
        (
            lambda d: d["materials"]["grey"].update(ks=[0.1, -0.2, 0.0]),
            "materials.grey.ks",
            ">= 0.0",
        ),
        (
            lambda d: d["materials"]["grey"].update(kd=[0.1, 0.2]),
            "materials.grey.kd",
            "a list of 3",
        ),
        (
            lambda d: d["shapes"].append({"type": "sphere", "radius": -1.0, "material": "grey"}),
            "shapes[1].radius",
            "expected number > 0",
        ),
        (lambda d: d["lights"][0].update(intensity=-5.0), "lights[0].intensity", ">= 0.0"),
        (
            lambda d: d["lights"].append(
                {"type": "area", "radiance": 1.0, "shape": {"type": "disk", "radius": 0.0}}
            ),
            "lights[1].shape.radius",
            "expected number > 0",
        ),
        (
            lambda d: d["shapes"].append({"type": "cone", "material": "grey"}),
            "shapes[1].type",
            "one of",
        ),
        (
            lambda d: d["shapes"][0].update(transform=[{"rotate": {"axis": [1, 0, 0]}}]),
            "shapes[0].transform[0].rotate",
            "missing required field 'angle'",
        ),
        (
            lambda d: d["shapes"][0].update(transform=[{"scale": 1.0, "translate": [0, 0, 0]}]),
            "shapes[0].transform[0]",
            "exactly one of translate, rotate, scale",
        ),
        (lambda d: d.pop("description"), "(top level)", "missing required field 'description'"),
        (lambda d: d["lights"].append({"type": "laser"}), "lights[1].type", "one of"),
        # Mitsuba's integer limits
        (lambda d: d["render"].update(spp=UINT32_MAX + 1), "render.spp", "<= 4294967295 (2^32 - 1"),
        (lambda d: d["render"].update(seed=2**32), "render.seed", "<= 4294967295 (2^32 - 1"),
        (
            lambda d: d["render"].update(max_depth=INT32_MAX + 1),
            "render.max_depth",
            "<= 2147483647",
        ),
        # messages that said too little
        (
            lambda d: d.update(description=""),
            "description",
            "is empty, expected a non-empty description",
        ),
        (lambda d: d.update(name=""), "name", "is empty, expected a non-empty name"),
        (lambda d: d.update(lights=[]), "lights", "is empty, expected at least one light"),
        (lambda d: d.update(materials={}), "materials", "is empty, expected at least one material"),
        # transparency (issue 12): kt in [0, 1]; ior in IOR_RANGE, [0.1, 10] (issue 20)
        (
            lambda d: d["materials"]["grey"].update(transmission=1.2),
            "materials.grey.transmission",
            "<= 1",
        ),
        (
            lambda d: d["materials"]["grey"].update(transmission=-0.1),
            "materials.grey.transmission",
            ">= 0",
        ),
        (lambda d: d["materials"]["grey"].update(ior=0.0), "materials.grey.ior", ">= 0.1"),
        (lambda d: d["materials"]["grey"].update(ior=-1.5), "materials.grey.ior", ">= 0.1"),
        (lambda d: d["materials"]["grey"].update(ior=1e30), "materials.grey.ior", "<= 10.0"),
        (
            lambda d: d["materials"]["grey"].update(transmission=[0.5, 0.5, 0.5]),
            "materials.grey.transmission",
            "expected number",
        ),
        (
            lambda d: d["materials"]["grey"].update(physical={"type": "plastic", "alpha": 0.2}),
            "materials.grey.physical.alpha",
            "plastic is smooth, use type = 'roughplastic'",
        ),
    ],
)
def test01_bad_values(lambert_plane_data, mutate, field, expected):
    mutate(lambert_plane_data)
    problems, text = _problems(lambert_plane_data)
    assert str(SCENES / "lambert_plane.toml") in text
    assert any(field in p and expected in p for p in problems), problems


def test02_every_problem_reported_at_once(lambert_plane_data):
    lambert_plane_data["camera"]["width"] = -3
    lambert_plane_data["materials"]["grey"]["kd"] = 2.0
    lambert_plane_data["shapes"][0]["transform"][0]["rotate"]["angle"] = math.nan
    problems, _ = _problems(lambert_plane_data)
    assert len(problems) == 3, problems


@pytest.mark.parametrize(
    "value, shown",
    [
        (math.nan, "found nan, expected a finite number"),
        (math.inf, "found inf, expected a finite number"),
        (-math.inf, "found -inf, expected a finite number"),
        (
            1e300,
            "found 1e+300, expected a finite number (|x| <= 3.403e+38: Mitsuba computes in float32)",
        ),
        (
            10**40,
            "found 1e+40, expected a finite number (|x| <= 3.403e+38: Mitsuba computes in float32)",
        ),
    ],
)
def test03_nonfinite_numbers_named_by_path(lambert_plane_data, value, shown):
    lambert_plane_data["shapes"][0]["transform"][0]["rotate"]["angle"] = value
    problems = schema_problems(lambert_plane_data)
    assert problems == [f"shapes[0].transform[0].rotate.angle: {shown}"]


def test04_nonfinite_replaces_the_bound_message(lambert_plane_data):
    """inf fails `<= 1` and NaN passes it: either way only the finiteness message."""
    lambert_plane_data["materials"]["grey"]["kd"] = [0.5, math.inf, math.nan]
    lambert_plane_data["camera"]["width"] = math.nan
    problems = schema_problems(lambert_plane_data)
    assert problems == [
        "camera.width: found nan, expected a finite number",
        "materials.grey.kd[1]: found inf, expected a finite number",
        "materials.grey.kd[2]: found nan, expected a finite number",
    ]


def test05_walk_covers_every_number():
    data = {"a": [1.0, {"b": math.nan}], "c": True, "d": "nan", "e": FLOAT32_MAX, "f": -math.inf}
    assert list(nonfinite_numbers(data)) == [
        (("a", 1, "b"), data["a"][1]["b"]),
        (("f",), -math.inf),
    ]


@pytest.mark.parametrize(
    "mutate, field",
    [
        (
            lambda d: d["lights"][0].update(
                attenuation={"wavelengths": [400, 500], "values": [1, 1]}
            ),
            "lights[0].attenuation",
        ),
        (
            lambda d: d["materials"]["grey"].update(
                physical={"type": "diffuse", "reflectance": {"illuminant": "D65", "Y": 1}}
            ),
            "materials.grey.physical.reflectance",
        ),
        (
            lambda d: d["materials"]["grey"].update(
                kd={"texture": "checkerboard", "color0": {"colorchecker": "orange"}}
            ),
            "materials.grey.kd.color0",
        ),
    ],
)
def test06_a_spectrum_where_only_rgb_is_allowed(lambert_plane_data, mutate, field):
    """Issue 13: a spectrum table where only RGB may go says so, naming the field."""
    mutate(lambert_plane_data)
    problems, _ = _problems(lambert_plane_data)
    assert any(
        p.startswith(field) and "found a spectrum table, expected an RGB colour" in p
        for p in problems
    ), problems


def test07_a_texture_table_names_what_is_wrong_inside_it(lambert_plane_data):
    lambert_plane_data["materials"]["grey"]["kd"] = {"texture": "checkerboard", "colour1": 0.1}
    problems, _ = _problems(lambert_plane_data)
    assert any("unknown key 'colour1' at materials.grey.kd.colour1" in p for p in problems), (
        problems
    )
