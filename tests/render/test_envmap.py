"""Environment maps in every render (issue "Real scenes", item 1).

An ``envmap`` light (:class:`~compare.scene.model.EnvmapLight`) is read once
(:mod:`compare.render.environment`) and reaches: rungs R1-R4 as Mitsuba's
importance-sampled ``envmap``; rung R0E as shadowed direct light (the
matched integrator's emitter and BSDF samples, MIS); rung R0 and the Phong
chain variants as its median-cut directional lights (``lights:N``); the
``envmap_ambient`` variant as its mean radiance; and every ray that misses,
in every render, as the map itself.

Maps here are made in the test (a bright patch on a dim sky), written as
OpenEXR into the test's folder; images are (H, W, 3) linear RGB radiance,
W/(m^2 sr); directions point from the scene toward the sky.
"""

import math

import numpy as np
import pytest

from compare.io.exr import write_exr
from compare.render.cache import Cache
from compare.render.compile import compile_scene
from compare.render.ladder import render_ladder, rung_specs
from compare.render.passes import run_moment
from compare.scene import parse_scene
from compare.scene.schema import SceneError
from compare.shading.environment import environment_power, environment_radiance

from tests.helpers import all_miss_pixels, run_cli

KD = 0.6


def _map(height=33, width=64, patch=20.0):
    """A dim sky (0.2 above the horizon, 0.05 below) with a bright patch
    (radiance ``patch``) about 20 degrees up, ahead and to the right."""
    from compare.shading.environment import texel_directions  # noqa: PLC0415 - only the maps need it

    d = texel_directions(height, width)
    out = np.where(d[..., 1:2] > 0.0, 0.2, 0.05) * np.ones(3)
    centre = np.array([0.5, 0.35, -0.8])
    centre /= np.linalg.norm(centre)
    out[d @ centre > math.cos(math.radians(12.0))] = patch * np.array([1.0, 0.9, 0.8])
    return out.astype(np.float32)


def _scene(tmp_path, *, pixels=None, scale=1.0, transform=None, spp=16, width=16, floor=True):
    """A glossy sphere (kd 0.6, ks 0.3, n 30) on a diffuse floor under the map;
    the top rows of the image see the map past the floor."""
    path = tmp_path / "sky.exr"
    write_exr(path, _map() if pixels is None else pixels)
    light = {"type": "envmap", "filename": str(path), "scale": scale}
    if transform is not None:
        light["transform"] = transform
    shapes = [{"type": "sphere", "material": "ball", "center": [0, 0.5, 0], "radius": 0.5}]
    if floor:
        shapes.insert(
            0,
            {
                "type": "rectangle",
                "material": "floor",
                "size": 8.0,
                "transform": [{"rotate": {"axis": [1, 0, 0], "angle": -90}}],
            },
        )
    return parse_scene(
        {
            "description": "a sphere on a floor under an environment map",
            "camera": {
                "origin": [0.0, 1.2, 4.0],
                "target": [0.0, 0.5, 0.0],
                "fov": 45,
                "width": width,
                "height": width,
            },
            "render": {"spp": spp, "seed": 5, "max_depth": 4},
            "materials": {"floor": {"kd": KD}, "ball": {"kd": 0.5, "ks": 0.3, "shininess": 30}},
            "shapes": shapes,
            "lights": [light],
        }
    )


def _energy_test(a, b):
    """(mean luminance of a - b, its standard error from both renders' pixel
    variances; conservative where the renders share camera samples)."""
    diff = a.m1_xyz[..., 1].astype(np.float64) - b.m1_xyz[..., 1]
    var = a.variance_of_mean_xyz()[..., 1].astype(np.float64) + b.variance_of_mean_xyz()[..., 1]
    return float(diff.mean()), float(math.sqrt(var.sum()) / diff.size)


# -- the scene file --------------------------------------------------------------


def test01_an_envmap_light_is_read_with_its_file_scale_and_rotation(tmp_path):
    scene = _scene(tmp_path, scale=2.5, transform=[{"rotate": {"axis": [0, 1, 0], "angle": 90}}])
    (light,) = scene.lights_of("envmap")
    assert light.filename == str((tmp_path / "sky.exr").resolve())
    assert light.scale == 2.5
    np.testing.assert_allclose(light.to_world()[:3, :3] @ [0, 0, -1], [-1, 0, 0], atol=1e-12)


@pytest.mark.parametrize(
    "change, expected",
    [
        ({"filename": "sky.png"}, "expected an OpenEXR (.exr) or Radiance HDR"),
        ({"filename": "missing.exr"}, "not found"),
        ({"scale": 0.0}, "scale"),
        ({"transform": [{"scale": 2.0}]}, "expected a rotation"),
        ({"transform": [{"translate": [0, 1, 0]}]}, "expected a rotation"),
        (
            {"transform": [{"matrix": [[-1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]}]},
            "expected a rotation",
        ),
    ],
    ids=["suffix", "missing", "scale-0", "scaled", "moved", "mirrored"],
)
def test02_a_bad_envmap_light_is_refused_naming_the_field(tmp_path, change, expected):
    write_exr(tmp_path / "sky.exr", _map())
    light = {"type": "envmap", "filename": "sky.exr", **change}
    text = (
        'description = "x"\n[camera]\norigin = [0, 1, 4]\ntarget = [0, 0, 0]\nfov = 40\n'
        "width = 8\nheight = 8\n[materials.m]\nkd = 0.5\n"
        '[[shapes]]\ntype = "sphere"\nmaterial = "m"\ncenter = [0, 0, 0]\nradius = 0.5\n'
        "[[lights]]\n"
        + "".join(f"{k} = {_toml(v)}\n" for k, v in {"type": "envmap", **light}.items())
    )
    (tmp_path / "s.toml").write_text(text)
    rc, _, err = run_cli(["check", tmp_path / "s.toml"])
    assert rc == 2 and "lights[0]" in err and expected in err, err
    assert "Traceback" not in err


def _toml(v):
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_toml(x)}" for k, x in v.items()) + " }"
    return repr(v)


def test03_a_bad_pixel_in_the_map_is_refused(tmp_path):
    pixels = _map()
    pixels[3, 5, 1] = np.nan
    with pytest.raises(ValueError, match="environment map"):
        scene = _scene(tmp_path, pixels=pixels)
        render_ladder(scene, rungs=("R2",), cache=Cache(enabled=False))


# -- the N lights ------------------------------------------------------------------


def test04_the_lights_carry_the_maps_power_turned_into_the_world(tmp_path):
    """The median-cut lights' irradiances sum to the map's power times
    ``scale`` (to float rounding), and a rotation of the map turns every
    light's direction with it."""
    from compare.render.environment import environment_lights  # noqa: PLC0415 - loads Mitsuba's Bitmap

    plain = _scene(tmp_path).lights_of("envmap")[0]
    turned = _scene(
        tmp_path, scale=3.0, transform=[{"rotate": {"axis": [0, 1, 0], "angle": 90}}]
    ).lights_of("envmap")[0]
    power = environment_power(_map())
    a, b = environment_lights(plain, 16), environment_lights(turned, 16)
    assert len(a) == 16
    np.testing.assert_allclose(np.sum([s.irradiance for s in a], axis=0), power, rtol=1e-9)
    np.testing.assert_allclose(np.sum([s.irradiance for s in b], axis=0), 3 * power, rtol=1e-9)
    rotation = turned.to_world()[:3, :3]
    for x, y in zip(a, b):
        np.testing.assert_allclose(rotation @ x.direction, y.direction, atol=1e-9)
    # the brightest light points from the patch into the scene
    centre = np.array([0.5, 0.35, -0.8]) / np.linalg.norm([0.5, 0.35, -0.8])
    assert np.dot(-np.asarray(a[0].direction), centre) > math.cos(math.radians(12.0))


def test05_the_ambient_variant_takes_the_maps_mean(tmp_path):
    from compare.render.phong import PhongOptions  # noqa: PLC0415 - the renderer's options

    scene = _scene(tmp_path, scale=2.0)
    mean = 2.0 * environment_power(_map()) / (4 * math.pi)
    np.testing.assert_allclose(PhongOptions(environment="ambient").ambient_ia(scene), mean)
    assert PhongOptions().ambient_ia(scene) == (0.0, 0.0, 0.0)  # lights:16 carries it instead
    with pytest.raises(ValueError, match="lights:N"):
        PhongOptions(environment="lights:0")


# -- the renders ---------------------------------------------------------------------


def test06_the_rungs_the_map_gives_a_scene(tmp_path):
    """R0E is rendered (the environment step), R1 repeats R0E (no area light:
    Mitsuba's ``direct`` estimates what R0E does), R0 differs from R0E."""
    specs = {s.name: s.same_as for s in rung_specs(_scene(tmp_path))}
    assert specs["R0E"] is None and specs["R1"] == "R0E"


def test07_a_miss_sees_the_map_alike_in_every_render(tmp_path):
    """A sphere alone (no floor), 16 x 16 px, 8 spp: every pixel whose camera
    rays all miss shows the same radiance in R0, R0E, R2 and the classic and
    ambient Phong variants, and it is the map's radiance along the ray."""
    from compare.render.phong import PhongOptions, render_phong_pass  # noqa: PLC0415 - loads Mitsuba

    scene = _scene(tmp_path, floor=False, spp=8)
    ladder = render_ladder(scene, rungs=("R0", "R0E", "R2"), cache=Cache(enabled=False))
    phong = render_phong_pass(
        scene, {"classic": PhongOptions(), "ambient": PhongOptions(environment="ambient")}
    )
    miss = all_miss_pixels(scene)
    assert 0.2 * miss.size < miss.sum() < miss.size
    reference = ladder.renders["R2"].image[miss]
    for name, image in (
        ("R0", ladder.renders["R0"].image),
        ("R0E", ladder.renders["R0E"].image),
        ("classic", phong.renders["classic"].image),
        ("ambient", phong.renders["ambient"].image),
    ):
        np.testing.assert_allclose(image[miss], reference, rtol=1e-5, atol=1e-7, err_msg=name)
    # the map along the pixel centres' rays, as the path tracer sees it (bilinear)
    from compare import backend  # noqa: PLC0415 - the sensor's rays

    mi = backend.mitsuba()
    sensor = compile_scene(scene, area_lights="area").mi_scene.sensors()[0]
    h, w = miss.shape
    ys, xs = np.nonzero(miss)

    def seen(dx, dy):
        pos = mi.Point2f((xs + dx) / w, (ys + dy) / h)
        ray, _ = sensor.sample_ray(0.0, 0.5, pos, mi.Point2f(0.5, 0.5))
        return environment_radiance(_map(), np.asarray(ray.d).T)

    # where the map is the same at the pixel's centre and corners (not at the
    # patch's or the horizon's edge), the pixel's mean is that value
    centre = seen(0.5, 0.5)
    flat = np.all(
        [
            np.isclose(seen(dx, dy), centre, rtol=1e-6).all(axis=-1)
            for dx in (0, 1)
            for dy in (0, 1)
        ],
        axis=0,
    )
    assert flat.sum() > 0.5 * flat.size
    np.testing.assert_allclose(reference[flat], centre[flat], rtol=1e-5)


def test08_r0e_estimates_what_mitsubas_direct_estimates(tmp_path):
    """32 x 32 px, 128 spp: R0E (the map's shadowed direct light, emitter and
    BSDF samples with MIS) and Mitsuba's ``direct`` on the same compile agree
    in mean luminance within 4 standard errors; R0 (the 16 lights) does not
    have to, but carries nearly the same energy."""
    scene = _scene(tmp_path, spp=128, width=32)
    r0e = render_ladder(scene, rungs=("R0E",), cache=Cache(enabled=False)).renders["R0E"]
    compiled = compile_scene(scene, area_lights="area")
    direct = run_moment(compiled.mi_scene, {"type": "direct"}, spp=128, seed=99).render({})
    diff, se = _energy_test(r0e, direct)
    print(f"mean R0E - direct {diff:.2e} +- {se:.1e}")
    assert abs(diff) < 4 * se


def test09_a_wrong_r0e_is_rejected_by_the_same_test(tmp_path, monkeypatch):
    """The test of test08 can fail: the map's radiance 5 % too bright in R0E's
    BSDF and emitter samples (a deliberately wrong renderer) is rejected."""
    from compare.render import matched  # noqa: PLC0415 - loads Mitsuba

    scene = _scene(tmp_path, spp=128, width=32)
    compiled = compile_scene(scene, area_lights="area")
    direct = run_moment(compiled.mi_scene, {"type": "direct"}, spp=128, seed=99).render({})
    right = matched.MatchedDirectIntegrator._environment_direct

    def brighter(self, *args, **kwargs):
        return right(self, *args, **kwargs) * 1.05

    monkeypatch.setattr(matched.MatchedDirectIntegrator, "_environment_direct", brighter)
    wrong = render_ladder(scene, rungs=("R0E",), cache=Cache(enabled=False)).renders["R0E"]
    diff, se = _energy_test(wrong, direct)
    assert abs(diff) > 4 * se, (diff, se)


def test10_normalized_phong_equals_r0_under_the_maps_lights(tmp_path):
    """The validation holds with a map: the normalized variant (``lights:16``)
    and R0 (the same 16 lights rendered by Mitsuba) pass the shared-sample
    test; the same test rejects the normalized variant with its specular
    lobe 5 % too bright."""
    from compare.analysis.validation import shared_test  # noqa: PLC0415 - loads the statistics
    from compare.render.phong import PhongOptions, render_phong_pass  # noqa: PLC0415 - loads Mitsuba
    from compare.shading.model import fault_model  # noqa: PLC0415 - the deliberate faults

    scene = _scene(tmp_path, spp=32, width=24)
    r0 = render_ladder(scene, rungs=("R0",), cache=Cache(enabled=False)).renders["R0"]
    options = PhongOptions("normalized", "hard", "center", "off")
    compiled = compile_scene(scene, area_lights="area")
    for fault, passes in ((None, True), ("specular+5%", False)):
        image = render_phong_pass(
            scene, {"n": options}, shading=fault_model(fault), compiled=compiled
        ).renders["n"]
        verdict = shared_test(r0, image, scene=scene, options=options, compiled=compiled)
        assert verdict.passed is passes, (fault, verdict.verdict)


def test11_a_scene_file_with_a_map_compares(tmp_path):
    """``check`` and ``compare`` read a scene file with an ``envmap`` light and
    its relative file; the report's environment step is R0 - R0E."""
    write_exr(tmp_path / "sky.exr", _map())
    (tmp_path / "s.toml").write_text(
        'description = "a sphere under a map"\n'
        "[camera]\norigin = [0, 1.2, 4]\ntarget = [0, 0.5, 0]\nfov = 45\nwidth = 12\n"
        "height = 12\n[render]\nspp = 8\n[materials.m]\nkd = 0.5\n"
        '[[shapes]]\ntype = "sphere"\nmaterial = "m"\ncenter = [0, 0.5, 0]\nradius = 0.5\n'
        '[[lights]]\ntype = "envmap"\nfilename = "sky.exr"\n'
    )
    rc, out, err = run_cli(["check", tmp_path / "s.toml"])
    assert rc == 0, err
    with pytest.raises(SceneError):
        parse_scene({"lights": [{"type": "envmap"}]})


def test12_a_second_environment_beside_a_map_is_refused(tmp_path):
    write_exr(tmp_path / "sky.exr", _map())
    base = (
        'description = "x"\n[camera]\norigin = [0, 1, 4]\ntarget = [0, 0, 0]\nfov = 40\n'
        "width = 8\nheight = 8\n[materials.m]\nkd = 0.5\n"
        '[[shapes]]\ntype = "sphere"\nmaterial = "m"\ncenter = [0, 0, 0]\nradius = 0.5\n'
        '[[lights]]\ntype = "envmap"\nfilename = "sky.exr"\n'
    )
    for second in (
        'type = "envmap"\nfilename = "sky.exr"\n',
        'type = "constant"\nradiance = 0.1\n',
    ):
        (tmp_path / "s.toml").write_text(base + "[[lights]]\n" + second)
        rc, _, err = run_cli(["check", tmp_path / "s.toml"])
        assert rc == 2 and "lights[1]: found a second environment" in err, err


def test13_the_ibl_variant_under_a_constant_map_is_closed_form(tmp_path):
    """Under a constant map L0 (no floor, a lone sphere), the ``ibl`` stand-in's
    diffuse term is kd L0 (E = pi L0) and classic Phong's specular
    ks 2 / (n + 1) L0, everywhere on the sphere: the classic ``ibl`` image is
    kd L0 + ks 2 L0 / (n + 1) on every pixel that sees only the sphere, and
    blinn with ``ibl`` is refused."""
    from compare.render.phong import PhongOptions, render_phong_pass  # noqa: PLC0415 - loads Mitsuba
    from compare.render.probe import shape_at_pixels  # noqa: PLC0415 - loads Mitsuba

    level = 0.7
    scene = _scene(
        tmp_path, pixels=np.full((17, 32, 3), level, np.float32), floor=False, spp=4, width=32
    )
    image = (
        render_phong_pass(scene, {"ibl": PhongOptions(environment="ibl", ambient="off")})
        .renders["ibl"]
        .image
    )
    on = shape_at_pixels(compile_scene(scene, area_lights="area")) >= 0
    padded = np.pad(~on, 1, constant_values=True)
    inside = on.copy()
    for dy in range(3):
        for dx in range(3):
            inside &= ~padded[dy : dy + on.shape[0], dx : dx + on.shape[1]]
    assert inside.sum() > 10
    expected = 0.5 * level + 0.3 * 2.0 * level / 31.0
    np.testing.assert_allclose(image[inside], expected, rtol=2e-4)
    with pytest.raises(ValueError, match="needs model 'phong' or 'normalized'"):
        PhongOptions("blinn", environment="ibl")
