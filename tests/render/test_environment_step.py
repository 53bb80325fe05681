"""The constant environment in a step of its own (issue 19, item 3).

Rung R0E is R0 plus the scene's ``constant`` light as shadowed direct light
(:mod:`compare.render.ladder`, :mod:`compare.render.matched`); the
attribution's "environment" step is R0 - R0E and the area step R0E - R1. The
sky must land in the environment step with or without an area light, the
steps must still telescope, R1 must not be "the same as R0" where a sky makes
them differ, and a scene without a sky must render the rungs it rendered
before.

Conventions: images are (H, W, 3) linear RGB radiance, W/(m^2 sr); a step is
"what Phong would gain by ignoring the effect", so the environment step,
minus the sky's light on the surfaces, is negative.
"""

import math
import zlib
from dataclasses import replace

import numpy as np
import pytest

from compare.analysis.attribution import (
    IMAGE_KEYS,
    STEPS,
    TOTAL,
    attribute,
    image_keys,
    step_images,
)
from compare.render.cache import Cache
from compare.render.compile import compile_scene
from compare.render.integrators import has_transparency
from compare.render.ladder import (
    RUNG_NAMES,
    RUNGS,
    has_spectra,
    has_sky,
    ladder_keys,
    render_ladder,
    rung_key,
    rung_specs,
)
from compare.render.passes import run_moment
from compare.scene import load_scene, parse_scene

from tests.conftest import SCENES
from tests.helpers import all_miss_pixels, same_arrays

#: Mitsuba's Y row of linear Rec.709 RGB -> XYZ (the moments' luminance).
Y = np.array([0.212671, 0.715160, 0.072169])
#: Every scene file of the suite (scenes/*.toml, scenes/validation/*.toml).
SUITE = sorted(SCENES.glob("*.toml")) + sorted((SCENES / "validation").glob("*.toml"))

KD = 0.8  # the floor's albedo in the one-point scenes
SKY = 0.3  # the constant environment's radiance Le, W/(m^2 sr)
AREA_LE = 2.0  # the square area light's radiance
HALF, HEIGHT = 0.5, 1.0  # its half-size a and height h above the floor point


def _floor_point(*, sky: bool, area: bool, spp: int, seed: int = 21):
    """A diffuse floor (kd 0.8, 6 m square) with a point light far off to the
    side (3 m up), optionally the sky (Le 0.3) and a square area light of
    half-size 0.5 facing down at height 1 over the origin, seen by a 3 x 3
    camera of 0.1 degree aimed at the origin (the centre pixel sees the floor
    there)."""
    lights = [{"type": "point", "position": [2.5, 3.0, 0.0], "intensity": 2.0}]
    if sky:
        lights.append({"type": "constant", "radiance": SKY})
    if area:
        lights.append(
            {
                "type": "area",
                "radiance": AREA_LE,
                "shape": {
                    "type": "rectangle",
                    "size": 2 * HALF,
                    "transform": [
                        {"rotate": {"axis": [1, 0, 0], "angle": 90}},
                        {"translate": [0.0, HEIGHT, 0.0]},
                    ],
                },
            }
        )
    return parse_scene(
        {
            "description": "one floor point under a sky",
            "camera": {
                "origin": [2.0, 0.4, 0.0],
                "target": [0.0, 0.0, 0.0],
                "fov": 0.1,
                "width": 3,
                "height": 3,
            },
            "render": {"spp": spp, "seed": seed},
            "materials": {"floor": {"kd": KD}},
            "shapes": [
                {
                    "type": "rectangle",
                    "material": "floor",
                    "size": 6.0,
                    "transform": [{"rotate": {"axis": [1, 0, 0], "angle": -90}}],
                }
            ],
            "lights": lights,
        }
    )


def _sphere_scene(*, sky=True, area=False, floor=True, kt=0.0, width=16, spp=8):
    """A glossy sphere (kd 0.5, ks 0.3, n 20; transmission ``kt``) on a diffuse
    floor under a point light, with the sky (Le 0.3) and a small area light
    as asked; the top rows of a 16 x 16 image see the sky past the floor."""
    lights = [{"type": "point", "position": [1.0, 3.0, 1.0], "intensity": 4.0}]
    if sky:
        lights.append({"type": "constant", "radiance": SKY})
    if area:
        lights.append(
            {
                "type": "area",
                "radiance": 4.0,
                "shape": {
                    "type": "rectangle",
                    "size": 0.6,
                    "transform": [
                        {"rotate": {"axis": [1, 0, 0], "angle": 90}},
                        {"translate": [-0.8, 2.0, 0.0]},
                    ],
                },
            }
        )
    ball = {"kd": 0.5, "ks": 0.3, "shininess": 20}
    if kt:
        ball["transmission"] = kt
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
            "description": "a sphere on a floor under a sky",
            "camera": {
                "origin": [0.0, 1.5, 4.0],
                "target": [0.0, 0.4, 0.0],
                "fov": 40,
                "width": width,
                "height": width,
            },
            "render": {"spp": spp, "seed": 3, "max_depth": 4},
            "materials": {"floor": {"kd": 0.6}, "ball": ball},
            "shapes": shapes,
            "lights": lights,
        }
    )


def _centre(render):
    """(luminance of the centre pixel's mean, its variance of the mean)."""
    return float(render.m1_xyz[1, 1, 1]), float(render.variance_of_mean_xyz()[1, 1, 1])


def _energy_test(a, b):
    """(mean luminance of a - b over the image, its standard error), the two
    renders taken as independent (their shared camera samples only lower the
    true spread of the difference: the test is conservative)."""
    diff = a.m1_xyz[..., 1].astype(np.float64) - b.m1_xyz[..., 1]
    var = a.variance_of_mean_xyz()[..., 1].astype(np.float64) + b.variance_of_mean_xyz()[..., 1]
    return float(diff.mean()), float(math.sqrt(var.sum()) / diff.size)


# -- the registries ------------------------------------------------------------


def test01_registered_between_r0_and_r1_and_the_steps_telescope_symbolically():
    """R0E sits between R0 and R1 and repeats R0 without a sky; R1 repeats R0E
    (not R0) without an area light; the environment step is R0 - R0E and the
    area step R0E - R1; summed as signed images the steps are P - R4 exactly
    (every image but P and R4 cancels), and every rung is an image the steps read."""
    rung = {r.name: r for r in RUNGS}
    assert RUNG_NAMES[:3] == ("R0", "R0E", "R1")
    assert rung["R0E"].repeats == "R0" and rung["R1"].repeats == "R0E"
    assert rung["R0E"].sky_light and not rung["R0"].sky_light
    assert "no environment (constant or map)" in rung["R0E"].repeat_reason
    step = {s.key: s for s in STEPS}
    assert (step["environment"].minuend, step["environment"].subtrahend) == ("R0", "R0E")
    assert step["environment"].label == "environment light"
    assert (step["area"].minuend, step["area"].subtrahend) == ("R0E", "R1")
    signed = {}
    for s in STEPS:
        signed[s.minuend] = signed.get(s.minuend, 0) + 1
        signed[s.subtrahend] = signed.get(s.subtrahend, 0) - 1
    assert {k: v for k, v in signed.items() if v} == {TOTAL.minuend: 1, TOTAL.subtrahend: -1}
    # every rung is read by the steps; RF only by the chain that ends at it
    assert set(RUNG_NAMES) - {"RF"} <= set(IMAGE_KEYS)
    assert set(RUNG_NAMES) <= set(image_keys("RF"))


def _suite_images(scene, rng, *, dyadic):
    """Random images for the rungs ``scene`` renders, each repeating rung the
    very image of the one it repeats (as :func:`render_ladder` gives them), P
    and P0 random. ``dyadic``: multiples of 2^-10 below 4, whose sums and
    differences float64 holds exactly."""
    shape = (5, 4, 3)

    def draw():
        if dyadic:
            return rng.integers(0, 4096, shape).astype(np.float64) / 1024.0
        return rng.uniform(0.0, 2.0, shape)

    images = {"P": draw(), "P0": draw()}
    for spec in rung_specs(scene):
        images[spec.name] = images[spec.same_as] if spec.same_as else draw()
    return images


@pytest.mark.parametrize("path", SUITE, ids=lambda p: p.stem)
def test02_the_steps_telescope_on_every_suite_scene(path):
    """Per suite scene (its own repeats), the step images sum to P - R4:
    bit-exactly on dyadic images, to float64 round-off on random ones; the
    attribution's energies sum to its total; a step whose two rungs are one
    render is exactly 0 (the environment step in every suite scene without a sky;
    studio_spheres has an environment map)."""
    scene = load_scene(path)
    rng = np.random.default_rng(zlib.crc32(path.stem.encode()))
    specs = {s.name: s.same_as for s in rung_specs(scene)}
    for dyadic in (True, False):
        images = _suite_images(scene, rng, dyadic=dyadic)
        steps = step_images(images)
        total = TOTAL.image(images)
        summed = sum(steps.values())
        if dyadic:
            assert np.array_equal(summed, total)
        else:
            np.testing.assert_allclose(summed, total, rtol=0, atol=1e-13)
        for spec in STEPS:
            if specs.get(spec.subtrahend) == spec.minuend:
                assert not steps[spec.key].any(), spec.key
        a = attribute(images)
        assert sum(s.energy for s in a.steps) == pytest.approx(a.total_energy, rel=1e-12, abs=1e-14)
    if has_sky(scene):  # studio_spheres: an environment map
        assert scene.lights_of("envmap") and specs["R0E"] is None
    else:
        assert specs["R0E"] == "R0"
        assert not steps["environment"].any()


@pytest.mark.parametrize("path", SUITE, ids=lambda p: p.stem)
def test03_a_scene_without_a_sky_renders_the_rungs_it_rendered_before(path):
    """Without a sky, R0E repeats R0 and the rendered rungs are the ones of the
    ladder before R0E existed (R0 and R2 always, R1 with an area light, R2T
    with a transparent material, R3 unless all diffuse, R4 with spectra); the
    keys a client looks up are those rungs' keys, R0's unchanged in form."""
    scene = load_scene(path)
    specs = {s.name: s.same_as for s in rung_specs(scene)}
    rendered = {n for n, same in specs.items() if same is None}
    diffuse = not any(m.physical is not None or max(m.ks) > 0 for m in scene.materials.values())
    before = {"R0", "R2"}
    before |= {"R1"} if scene.lights_of("area") else set()
    before |= {"R2T"} if has_transparency(scene) else set()
    before |= set() if diffuse else {"R3"}
    before |= {"R4"} if has_spectra(scene) else set()
    if has_sky(scene):  # an environment map's scene renders R0E too, R0 with its lights
        assert scene.lights_of("envmap")
        before |= {"R0E"}
        assert RUNGS[0].integrator_dict(scene) == {"type": "matched", "environment": "lights:16"}
    else:
        assert RUNGS[0].integrator_dict(scene) == {"type": "matched"}
    assert rendered == before
    assert set(ladder_keys(scene, spp=4, seed=0)) == before


def test04_without_a_sky_r0e_is_r0_and_costs_nothing(tmp_path):
    """lambert_sphere (no sky, no area light), 16 x 12 px, 8 spp: R0E and R1 are
    not rendered and share R0's render; R0E rendered on purpose is
    bit-identical to R0 (the repeat is exact, not an approximation)."""
    scene = load_scene(SCENES / "lambert_sphere.toml")
    scene = replace(
        scene,
        camera=replace(scene.camera, width=16, height=12),
        render=replace(scene.render, spp=8),
    )
    calls = []
    ladder = render_ladder(
        scene, cache=Cache(tmp_path), on_rung=lambda name, cached, s: calls.append(name)
    )
    assert "R0E" not in calls and "R1" not in calls
    assert ladder.renders["R0E"] is ladder.renders["R0"] is ladder.renders["R1"]
    forced = render_ladder(scene, rungs=("R0E",), cache=Cache(enabled=False)).renders["R0E"]
    assert same_arrays(forced, ladder.renders["R0"])


def test05_the_cache_key_tells_r0e_from_r0():
    """On a sky scene R0E and R0 have different keys (and both are looked up);
    R0's integrator is recorded as before."""
    scene = _floor_point(sky=True, area=False, spp=8)
    rung = {r.name: r for r in RUNGS}
    k0 = rung_key(rung["R0"], scene, spp=8, seed=0)
    k0e = rung_key(rung["R0E"], scene, spp=8, seed=0)
    assert k0 != k0e
    assert ladder_keys(scene, spp=8, seed=0) == {
        "R0": k0,
        "R0E": k0e,
        "R2": rung_key(rung["R2"], scene, spp=8, seed=0),
    }
    assert rung["R0E"].integrator_dict(scene) == {"type": "matched", "sky_light": "shadowed direct"}


# -- the sky in one step, with or without an area light -------------------------------


def test06_r1_is_not_the_same_as_r0_when_there_is_a_sky():
    """Sky, no area light: R1 repeats R0E ("no area light", true of those two),
    never R0, and the render R1 shares differs from R0 by the sky's light; with
    an area light R1 is rendered. Without a sky R1 comes back to R0's render."""
    scene = _floor_point(sky=True, area=False, spp=16)
    specs = {s.name: s.same_as for s in rung_specs(scene)}
    assert specs["R0E"] is None and specs["R1"] == "R0E"
    ladder = render_ladder(scene, rungs=("R0", "R0E", "R1"), cache=Cache(enabled=False))
    assert ladder.renders["R1"] is ladder.renders["R0E"]
    assert ladder.renders["R1"].image[1, 1, 1] > ladder.renders["R0"].image[1, 1, 1] + 0.2
    with_area = {s.name: s.same_as for s in rung_specs(_floor_point(sky=True, area=True, spp=8))}
    assert with_area["R0E"] is None and with_area["R1"] is None
    no_sky = {s.name: s.same_as for s in rung_specs(_floor_point(sky=False, area=False, spp=8))}
    assert no_sky["R0E"] == "R0" and no_sky["R1"] == "R0E"


def test07_the_sky_lands_in_the_environment_step_without_an_area_light():
    """The floor point under an unoccluded sky, no area light: the sky's light
    on it is kd Le = 0.24 (the Phong ambient's unoccluded sky). The BSDF's
    cosine sampling weighs every sample kd exactly, so the environment step
    R0 - R0E is -kd Le to float precision (R0 and R0E draw the same numbers
    for the point light); the area step is exactly 0 (R1 repeats R0E). The
    old ladder (R1 - R0 with the sky in R1) put -0.24 in the area step."""
    scene = _floor_point(sky=True, area=False, spp=64)
    ladder = render_ladder(scene, rungs=("R0", "R0E", "R1"), cache=Cache(enabled=False))
    images = {n: ladder.renders[n].image for n in ("R0", "R0E", "R1")}
    environment = float(images["R0"][1, 1] @ Y - images["R0E"][1, 1] @ Y)
    area = images["R0E"][1, 1] - images["R1"][1, 1]
    assert environment == pytest.approx(-KD * SKY, rel=1e-5)
    assert not area.any()
    # what the area step was before R0E: the sky's light in it
    r1_direct = render_ladder(scene, rungs=("R1",), cache=Cache(enabled=False)).renders["R1"]
    old_area, var = _centre(r1_direct)
    old_area = float(images["R0"][1, 1] @ Y) - old_area
    assert abs(old_area - (-KD * SKY)) < 4 * math.sqrt(var)
    print(f"environment step {environment:.6f} (expected {-KD * SKY}), area step 0")


def test08_the_sky_lands_in_the_environment_step_with_an_area_light():
    """The same floor point under a square light (half-size a = 0.5, height
    h = 1, Le = 2) and the sky, 16384 spp. The light's shape hides the
    fraction F = 4 (a / s) atan(a / s) / pi (s = sqrt(a^2 + h^2)) of the
    cosine-weighted sky, so the environment step is -kd Le_sky (1 - F); the
    area step is the light's extent alone, kd Le (A / (pi h^2) - F) with A =
    4 a^2 (the ``center`` point light of the same power minus the true
    square, Lambert's polygon formula), with no sky in it. Both within 4
    standard errors; a sky 5 % too bright, an unshadowed sky, and the old
    ladder's area step (R0 - R1, the sky in it) are each rejected."""
    scene = _floor_point(sky=True, area=True, spp=16384)
    ladder = render_ladder(scene, rungs=("R0", "R0E", "R1"), cache=Cache(enabled=False))
    (r0, v0), (r0e, v0e), (r1, v1) = (_centre(ladder.renders[n]) for n in ("R0", "R0E", "R1"))
    s = math.hypot(HALF, HEIGHT)
    hidden = 4 * (HALF / s) * math.atan(HALF / s) / math.pi
    env_expected = -KD * SKY * (1 - hidden)
    area_expected = KD * AREA_LE * (4 * HALF**2 / (math.pi * HEIGHT**2) - hidden)
    env_sigma, area_sigma = math.sqrt(v0 + v0e), math.sqrt(v0e + v1)
    assert 0 < env_sigma < 0.01 and 0 < area_sigma < 0.02
    environment, area = r0 - r0e, r0e - r1
    print(
        f"environment {environment:.5f} (expected {env_expected:.5f}, sigma {env_sigma:.1e}); "
        f"area {area:.5f} (expected {area_expected:.5f}, sigma {area_sigma:.1e})"
    )
    assert abs(environment - env_expected) < 4 * env_sigma
    assert abs(area - area_expected) < 4 * area_sigma
    assert abs(environment - 1.05 * env_expected) > 4 * env_sigma  # sky 5 % too bright
    assert abs(environment - (-KD * SKY)) > 4 * env_sigma  # sky not shadowed by the light
    assert abs((r0 - r1) - area_expected) > 4 * math.sqrt(v0 + v1)  # the old area step


def test09_the_area_step_has_no_sky_in_it():
    """The sphere scene with a small area light, 16 x 16 px, 64 spp, with and
    without the sky: the area step's energy is the same within noise (the sky
    is all in the environment step, whose energy is the sky's: negative and
    beyond noise with the sky, exactly 0 without)."""
    out = {}
    for sky in (True, False):
        scene = _sphere_scene(sky=sky, area=True, spp=64)
        ladder = render_ladder(scene, rungs=("R0", "R0E", "R1"), cache=Cache(enabled=False))
        out[sky] = {
            "environment": _energy_test(ladder.renders["R0"], ladder.renders["R0E"]),
            "area": _energy_test(ladder.renders["R0E"], ladder.renders["R1"]),
        }
        if not sky:
            assert ladder.renders["R0E"] is ladder.renders["R0"]
    (e, se), (e0, se0) = out[True]["area"], out[False]["area"]
    print(f"area step with sky {e:.5f} +- {se:.5f}, without {e0:.5f} +- {se0:.5f}")
    assert abs(e - e0) < 4 * math.hypot(se, se0)
    env, env_se = out[True]["environment"]
    assert env < -20 * env_se
    assert out[False]["environment"][0] == 0.0


# -- R0E is R1 without the area lights' extent -------------------------------------------


def _wrong_r0e(scene, factor, spp):
    """R0E with the sky's light on the surfaces scaled by ``factor`` (what a
    miss sees untouched): a deliberately wrong renderer."""
    from compare.render.compile import own_shells, sphere_shells  # noqa: PLC0415 - only this helper needs them
    from compare.render.matched import MatchedDirectIntegrator  # noqa: PLC0415 - loads Mitsuba

    integrator = MatchedDirectIntegrator.create(
        shells=sphere_shells(scene),
        transparent=has_transparency(scene),
        owners=own_shells(scene),
        sky=(SKY,) * 3,
        sky_light=(factor * SKY,) * 3,
    )
    compiled = compile_scene(scene, area_lights="center")
    return run_moment(compiled.mi_scene, integrator, spp=spp, seed=scene.render.seed).render({})


@pytest.mark.parametrize("kt", [0.0, 0.5], ids=["opaque", "transparent"])
def test10_r0e_estimates_what_mitsubas_direct_estimates(kt):
    """The sphere scene with the sky and no area light (R1 would repeat R0E),
    16 x 16 px, 64 spp: R1 rendered on purpose (Mitsuba's ``direct``, or
    ``volpath`` with max_depth 2 through a kt = 0.5 sphere; the sky from its
    ``constant`` emitter, MIS) and R0E agree per pixel (99 % within 4 sigma)
    and in their mean luminance (within 4 standard errors); R0E with the sky's
    light 5 % too bright is rejected by the same mean test."""
    spp = 64
    scene = _sphere_scene(sky=True, area=False, kt=kt, spp=spp)
    ladder = render_ladder(scene, rungs=("R0E",), cache=Cache(enabled=False))
    r0e = ladder.renders["R0E"]
    r1 = render_ladder(scene, rungs=("R1",), cache=Cache(enabled=False)).renders["R1"]
    diff, se = _energy_test(r0e, r1)
    print(f"kt {kt}: mean R0E - R1 {diff:.2e} +- {se:.1e}")
    assert abs(diff) < 4 * se
    sigma = np.sqrt(r0e.variance_of_mean_xyz() + r1.variance_of_mean_xyz())
    close = np.abs(r0e.m1_xyz - r1.m1_xyz) <= 4 * sigma + 1e-6
    assert close.mean() > 0.99, close.mean()
    wrong, wrong_se = _energy_test(_wrong_r0e(scene, 1.05, spp), r1)
    assert abs(wrong) > 4 * wrong_se, (wrong, wrong_se)


def test11_a_miss_sees_the_sky_alike_in_every_rung():
    """A sphere alone under the sky (no floor), 16 x 16 px, 8 spp: every pixel
    whose camera rays all miss (its 3 x 3 neighbourhood of pixel centres sees
    nothing: the sphere's silhouette is convex) has the sky's radiance in R0,
    R0E, R1 (rendered) and R2, so no step holds what a miss sees."""
    scene = _sphere_scene(sky=True, area=False, floor=False, spp=8)
    ladder = render_ladder(scene, rungs=("R0", "R0E", "R2"), cache=Cache(enabled=False))
    r1 = render_ladder(scene, rungs=("R1",), cache=Cache(enabled=False)).renders["R1"]
    miss = all_miss_pixels(scene)
    assert 0.2 * miss.size < miss.sum() < miss.size
    for name, render in (*((n, ladder.renders[n]) for n in ("R0", "R0E", "R2")), ("R1", r1)):
        np.testing.assert_allclose(render.image[miss], SKY, rtol=1e-6, err_msg=name)
    assert (ladder.renders["R0E"].image[~miss] > ladder.renders["R0"].image[~miss]).any()


@pytest.mark.slow
def test12_the_comparison_puts_the_sky_in_the_environment_step():
    """End to end (compare_scene, quality ``tiny`` of the 16 x 16 sphere
    scene at 32 spp): with and without an area light the comparison has an
    environment step beyond noise and negative, read from the registry; without an
    area light R1 is R0E's render and the area step is exactly 0; the steps'
    energies add up to the total."""
    from compare.analysis.comparison import compare_scene  # noqa: PLC0415 - ~1 s of imports

    for area in (False, True):
        scene = _sphere_scene(sky=True, area=area, width=32, spp=32)
        c = compare_scene(scene, quality="tiny", cache=Cache(enabled=False))
        a = c.attribution
        env = a.step("environment")
        assert env.label == "environment light" and env.definition == "R0 - R0E"
        assert env.energy < 0 and env.beyond_noise
        assert c.images["R0E"].same_as is None
        assert c.images["R1"].same_as == (None if area else "R0E")
        if not area:
            assert a.step("area").rmse == 0.0 and a.step("area").energy == 0.0
        assert sum(s.energy for s in a.steps) == pytest.approx(a.total_energy, rel=1e-9)


def test13_a_bad_sky_radiance_is_refused_with_its_name():
    """``sky_light`` must be three finite radiances >= 0: the error names it."""
    from compare.render.matched import MatchedDirectIntegrator  # noqa: PLC0415 - loads Mitsuba

    for bad in ((1.0, -0.1, 0.0), (1.0, 2.0), (float("nan"),) * 3, "sky"):
        with pytest.raises(ValueError, match="sky_light: expected three finite radiances"):
            MatchedDirectIntegrator.create(sky=(0.3,) * 3, sky_light=bad)
    ok = MatchedDirectIntegrator.create(sky_light=[0.1, 0.2, 0.3])
    assert "sky_light = (0.1, 0.2, 0.3)" in ok.to_string()
