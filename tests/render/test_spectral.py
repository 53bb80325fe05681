"""Rung R4, spectral (issue "Spectra", item 3 and its tests).

A scene whose spectra are all flat renders the same in R4 as in R3 (a Welch
test that passes), and a deliberately wrong RGB conversion (the reflectance
without its white normalisation) fails the same test; one patch under one
spiky illuminant, no indirect light: R4 equals the analytic radiance computed
with colour-science (reflectance x illuminant against the observer, linear
Rec.709) within noise, and R3 the product of the two RGB triples, so the RGB
error is predicted before anything is rendered; R4 is skipped (same as R3)
in an RGB scene; the variant is set back after it.
"""

import math

import numpy as np
import pytest

from compare.analysis.validation import independent_test
from compare.render.ladder import render_ladder, rung_specs
from compare.scene import load_scene, parse_scene
from compare.scene.spectra import parse_spectrum, product_spectrum, spectrum_rgb, spectrum_xyz

from tests.conftest import SCENES
from tests.render.test_phong import FLOOR, plane_hits

CAMERA = {
    "origin": [0.0, 2.0, 2.5],
    "target": [0.0, 0.0, 0.0],
    "fov": 40,
    "width": 32,
    "height": 24,
}
LIGHT_POS = [0.4, 2.2, 0.8]


def _scene(kd, intensity, *, spp=256):
    return parse_scene(
        {
            "description": "one patch under one light",
            "camera": CAMERA,
            "render": {"spp": spp, "seed": 3, "max_depth": 2},
            "materials": {"patch": {"kd": kd}},
            "shapes": [{"type": "rectangle", "material": "patch", "size": 3.0, "transform": FLOOR}],
            "lights": [{"type": "point", "position": LIGHT_POS, "intensity": intensity}],
        }
    )


FLAT_R = {"wavelengths": [360, 830], "values": [0.5, 0.5]}
FLAT_E = {"wavelengths": [360, 830], "values": [3.0, 3.0]}


def test01_flat_spectra_render_the_same_in_r4_as_in_r3():
    scene = _scene(FLAT_R, FLAT_E)
    assert {s.name: s.same_as for s in rung_specs(scene)}["R4"] is None  # R4 is rendered
    ladder = render_ladder(scene, rungs=("R3", "R4"))
    r3, r4 = ladder.renders["R3"], ladder.renders["R4"]
    assert r4.settings["spectral_variant"].endswith("_spectral")
    test = independent_test(r3, r4)
    assert test.passed, test.verdict
    # a wrong conversion: the reflectance's triple without the white normalisation,
    # M709 XYZ_E(R) (a flat 0.5 comes out pinkish instead of grey)
    import colour

    xyz = np.asarray(spectrum_xyz(parse_spectrum(FLAT_R, "reflectance")))
    m = colour.RGB_COLOURSPACES["ITU-R BT.709"].matrix_XYZ_to_RGB
    wrong_kd = [float(x) for x in m @ xyz]
    assert max(wrong_kd) - min(wrong_kd) > 0.05
    wrong = render_ladder(_scene(wrong_kd, FLAT_E), rungs=("R3",)).renders["R3"]
    bad = independent_test(wrong, r4)
    assert not bad.passed, bad.verdict


def test02_one_patch_under_fl2_equals_colour_science():
    """R4 at each floor pixel: the product spectrum's RGB meaning (colour-science,
    emission rule) times cos(theta) / (pi r^2), within 4 sigma of its own noise;
    R3: the product of the two RGB triples, the same way."""
    kd = {"colorchecker": "orange"}
    light = {"illuminant": "FL2", "Y": 4.0}
    scene = _scene(kd, light, spp=512)
    reflectance = parse_spectrum(kd, "reflectance")
    emission = parse_spectrum(light, "emission")
    true_rgb = np.asarray(spectrum_rgb(product_spectrum(reflectance, emission)))
    rgb_product = np.asarray(spectrum_rgb(reflectance)) * np.asarray(spectrum_rgb(emission))
    assert np.abs(true_rgb - rgb_product).max() > 0.05  # the RGB error, predicted
    ladder = render_ladder(scene, rungs=("R3", "R4"))
    p, _, _, floor = plane_hits(scene.camera, 1.5)
    to_l = np.asarray(LIGHT_POS) - p
    r2 = np.sum(to_l**2, axis=-1)
    geometry = to_l[..., 1] / np.sqrt(r2) / (math.pi * r2)
    centre = floor.copy()
    centre[[0, -1], :] = centre[:, [0, -1]] = False
    from compare.scene.spectra import mitsuba_spectral_gain

    for name, rgb, gain in (("R4", true_rgb, mitsuba_spectral_gain()), ("R3", rgb_product, 1.0)):
        render = ladder.renders[name]
        expected = gain * rgb[None, None, :] * geometry[..., None]
        got = render.image
        # the pixel mean of a smooth function is its centre value to second order;
        # R4's film clips the out-of-gamut blue of orange under FL2 at 0, as expected here
        err = np.abs(got - np.maximum(expected, 0.0))[centre]
        scale = expected[centre].max(axis=-1, keepdims=True)
        assert np.median(err / scale) < 0.01, (name, np.median(err / scale))
    # the orange patch renders redder in RGB than in spectra, as predicted
    mean3 = ladder.renders["R3"].image[centre].mean(axis=0)
    mean4 = ladder.renders["R4"].image[centre].mean(axis=0)
    assert mean3[0] / mean3[1] > mean4[0] / mean4[1]
    assert np.sign(rgb_product[0] / rgb_product[1] - true_rgb[0] / true_rgb[1]) == 1


def test03_r4_is_r3_in_an_rgb_scene_and_the_variant_comes_back():
    from compare import backend

    scene = load_scene(SCENES / "lambert_plane.toml")
    assert {s.name: s.same_as for s in rung_specs(scene)}["R4"] == "R3"
    before = backend.mitsuba().variant()
    render_ladder(_scene(FLAT_R, FLAT_E, spp=4), rungs=("R4",))
    assert backend.mitsuba().variant() == before
    with pytest.raises(RuntimeError):
        with backend.spectral():
            raise RuntimeError("inside")
    assert backend.mitsuba().variant() == before


def test04_colorchecker_scenes_have_every_patch_in_the_page_table():

    from compare.analysis.comparison import compare_scene, QUALITIES

    scene = load_scene(SCENES / "colorchecker_fluorescent.toml")
    c = compare_scene(scene, quality=QUALITIES["tiny"] if "tiny" in QUALITIES else "preview")
    assert len(c.patches) == 24
    worst = sorted(c.patches, key=lambda r: -r["delta_e"])[:5]
    names = {r["patch"] for r in worst}
    assert names & {"colorchecker 'orange'", "colorchecker 'orange yellow'", "colorchecker 'cyan'"}
    greys = [r for r in c.patches if "neutral" in r["patch"] or "white" in r["patch"]]
    assert max(r["delta_e"] for r in greys) < min(r["delta_e"] for r in worst)
    step = c.attribution.step("spectra")
    assert step.rmse > 0 and step.definition == "R3 - R4"


def test05_the_spectral_variant_is_set_once_and_renders_the_same(monkeypatch):
    """R4's spectral scene and integrator are made in one switch of variant per
    comparison (Compiles.spectral) and render from the RGB variant: the same
    image and moments, bit for bit, as a render inside the spectral variant."""
    from compare import backend
    from compare.render.compile import compile_scene
    from compare.render.ladder import RUNGS, Compiles
    from compare.render.passes import run_moment

    scene = _scene({"colorchecker": "orange"}, {"illuminant": "FL2", "Y": 4.0}, spp=8)
    r4 = next(r for r in RUNGS if r.name == "R4")
    with backend.spectral():
        inside = run_moment(
            compile_scene(
                scene, materials=r4.materials, area_lights=r4.area_lights, spectral=True
            ).mi_scene,
            r4.integrator_dict(scene),
            spp=8,
            seed=scene.render.seed,
        ).render({})
    entered = []
    real = backend.spectral

    def counting():
        entered.append(1)
        return real()

    monkeypatch.setattr(backend, "spectral", counting)
    compiles = Compiles(scene)
    renders = [
        render_ladder(scene, rungs=("R4",), compiles=compiles).renders["R4"] for _ in range(3)
    ]
    assert len(entered) == 1
    assert backend.mitsuba().variant() == backend.current().variant
    for r in renders:
        np.testing.assert_array_equal(r.image, np.maximum(inside.image, 0.0))
        np.testing.assert_array_equal(r.m1_xyz, inside.m1_xyz)
        np.testing.assert_array_equal(r.m2_xyz, inside.m2_xyz)
