"""Spectra in scene files (compare.scene.spectra): every form parses, every bad
table is one SpectrumError saying what was found and what was expected, and
every spectrum has the one RGB meaning of the module docstring, re-derived
here with colour-science's own functions. Mitsuba sees the same function:
the project's RGB variant is checked in process; the spectral variant in a
child process (LIGHTING_COMPARE_VARIANT, through compare.backend), so this
session's variant never changes."""

import dataclasses
import math
import os
import subprocess
import sys
import textwrap

import colour
import numpy as np
import pytest
import scipy.interpolate
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from compare.scene import spectra as S
from compare.scene.spectra import Spectrum, SpectrumError, parse_spectrum, spectrum_rgb

from tests.conftest import ROOT

CMFS = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
SHAPE_1NM = colour.SpectralShape(360, 830, 1)
YBAR_SUM = float(CMFS.values[:, 1].sum())  # colour-science's 1 nm table, 360-830 nm


def _cc(name):
    return parse_spectrum({"colorchecker": name}, "reflectance")


def _ill(name, y=1.0):
    return parse_spectrum({"illuminant": name, "Y": y}, "emission")


def _sampled(wl, v, role, **extra):
    return parse_spectrum({"wavelengths": list(wl), "values": list(v), **extra}, role)


# ----------------------------------------------------------------------------
# The forms
# ----------------------------------------------------------------------------


def test_sampled_form_parses_ints_and_floats_with_an_optional_scale():
    s = _sampled([400, 500.5, 700], [0, 1, 0.25], "reflectance")
    assert s.role == "reflectance" and s.label == "sampled (3 values)"
    assert s.wavelengths.dtype == np.float64 and s.values.dtype == np.float64
    np.testing.assert_array_equal(s.wavelengths, [400, 500.5, 700])
    np.testing.assert_array_equal(s.values, [0, 1, 0.25])
    e = _sampled([300, 900], [2, 4], "emission", scale=0.5)
    np.testing.assert_array_equal(e.values, [1, 2])
    assert e.label == "sampled (2 values) scaled by 0.5"
    # a reflectance may exceed 1 before its scale, not after
    np.testing.assert_array_equal(
        _sampled([400, 700], [1.5, 2], "reflectance", scale=0.5).values, [0.75, 1]
    )


def test_a_spectrum_is_immutable_and_checks_itself():
    s = _cc("red")
    with pytest.raises(ValueError):
        s.values[0] = 0.5
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.role = "emission"
    with pytest.raises(SpectrumError, match="strictly increasing"):
        Spectrum([500, 400], [0.1, 0.2], "reflectance", "x")
    with pytest.raises(SpectrumError, match="reflectance in"):
        Spectrum([400, 500], [0.1, 1.2], "reflectance", "x")
    with pytest.raises(ValueError, match="role"):
        Spectrum([400, 500], [0.1, 0.2], "transmittance", "x")
    np.testing.assert_allclose(
        s.at([300, 380, 385, 730, 731]),
        [0, s.values[0], (s.values[0] + s.values[1]) / 2, s.values[-1], 0],
    )


def test_the_24_colorchecker_names_are_colour_sciences_in_chart_order():
    dataset = colour.SDS_COLOURCHECKERS["BabelColor Average"]
    assert len(S.COLORCHECKER_NAMES) == 24
    assert S.COLORCHECKER_NAMES == tuple(dataset.keys())
    for name in S.COLORCHECKER_NAMES:
        s = _cc(name)
        assert s.role == "reflectance" and s.label == f"colorchecker {name!r}"
        np.testing.assert_array_equal(s.values, dataset[name].values)
        np.testing.assert_array_equal(s.wavelengths, dataset[name].wavelengths)


def test_colorchecker_names_are_case_insensitive():
    assert _cc("Dark Skin").label == "colorchecker 'dark skin'"
    assert _cc("  NEUTRAL 5 (.70 D) ").label == "colorchecker 'neutral 5 (.70 D)'"


def test_every_illuminant_parses_and_y_scaling_hits_the_project_luminance():
    names = S.illuminant_names()
    assert names == tuple(colour.SDS_ILLUMINANTS.keys())
    assert {"A", "D65", "E", "FL2", "FL12", "LED-B1"} <= set(names)
    for name in names:
        for y in (1.0, 5.0):
            s = _ill(name, y)
            assert s.role == "emission" and s.label == f"illuminant {name} scaled to Y = {y:g}"
            assert S.luminance(spectrum_rgb(s)) == pytest.approx(y, rel=1e-12)
    assert _ill("fl2").label == "illuminant FL2 scaled to Y = 1"  # case-insensitive
    assert S.luminance(spectrum_rgb(_ill("D65", 0.0))) == 0.0


def test_illuminant_scale_multiplies_the_tabulated_values():
    s = parse_spectrum({"illuminant": "FL2", "scale": 0.01}, "emission")
    sd = colour.SDS_ILLUMINANTS["FL2"]
    np.testing.assert_allclose(s.values, sd.values * 0.01, rtol=1e-15)
    np.testing.assert_array_equal(s.wavelengths, sd.wavelengths)
    assert s.label == "illuminant FL2 scaled by 0.01"


# ----------------------------------------------------------------------------
# The errors
# ----------------------------------------------------------------------------

WL = [400, 500, 600]


@pytest.mark.parametrize(
    "raw, role, key, expected",
    [
        # unknown dataset names, with close names
        (
            {"colorchecker": "dark skinn"},
            "reflectance",
            "colorchecker",
            ["'dark skinn'", "did you mean 'dark skin'"],
        ),
        (
            {"colorchecker": "neutral 5"},
            "reflectance",
            "colorchecker",
            ["did you mean 'neutral 5 (.70 D)'"],
        ),
        (
            {"colorchecker": "zzzz"},
            "reflectance",
            "colorchecker",
            ["expected one of the 24 patches", "dark skin"],
        ),
        (
            {"colorchecker": 3},
            "reflectance",
            "colorchecker",
            ["3 (an integer)", "expected the name"],
        ),
        (
            {"illuminant": "FL13", "Y": 1},
            "emission",
            "illuminant",
            ["'FL13'", "close names", "FL3", "FL12"],
        ),
        ({"illuminant": "D66", "Y": 1}, "emission", "illuminant", ["close names: D65"]),
        (
            {"illuminant": "nothing like it", "Y": 1},
            "emission",
            "illuminant",
            ["e.g. A, D65, E, FL1-FL12"],
        ),
        # the wavelengths
        (
            {"wavelengths": [400, 500, 450], "values": [0, 0, 0]},
            "emission",
            "wavelengths[2]",
            ["found 450 after 500", "strictly increasing"],
        ),
        (
            {"wavelengths": [400, 400], "values": [0, 0]},
            "emission",
            "wavelengths[1]",
            ["strictly increasing"],
        ),
        (
            {"wavelengths": [250, 500], "values": [0, 0]},
            "emission",
            "wavelengths[0]",
            ["250 nm", "300-900 nm"],
        ),
        (
            {"wavelengths": [400, 950], "values": [0, 0]},
            "emission",
            "wavelengths[1]",
            ["950 nm", "300-900 nm"],
        ),
        (
            {"wavelengths": [500], "values": [0]},
            "emission",
            "wavelengths",
            ["found 1 wavelength,", "at least 2"],
        ),
        (
            {"wavelengths": [], "values": []},
            "emission",
            "wavelengths",
            ["found 0 wavelengths", "at least 2"],
        ),
        (
            {"wavelengths": 500, "values": [0]},
            "emission",
            "wavelengths",
            ["expected a list of numbers"],
        ),
        (
            {"wavelengths": [400, "500"], "values": [0, 0]},
            "emission",
            "wavelengths[1]",
            ["'500' (a string)", "expected a number"],
        ),
        (
            {"wavelengths": [400, True], "values": [0, 0]},
            "emission",
            "wavelengths[1]",
            ["(a boolean)"],
        ),
        # the values
        (
            {"wavelengths": WL, "values": [0.1, -0.2, 0.3]},
            "emission",
            "values[1]",
            ["found -0.2 (at 500 nm)", "expected values >= 0"],
        ),
        (
            {"wavelengths": WL, "values": [0.1, 0.2]},
            "emission",
            "values",
            ["found 2 values for 3 wavelengths", "one value per wavelength"],
        ),
        (
            {"wavelengths": WL, "values": [0.1, math.nan, 0.3]},
            "emission",
            "values[1]",
            ["expected a finite number"],
        ),
        (
            {"wavelengths": WL, "values": [0.1, math.inf, 0.3]},
            "emission",
            "values[1]",
            ["expected a finite number"],
        ),
        ({"wavelengths": WL, "values": [0.1, 1e39, 0.3]}, "emission", "values[1]", ["float32"]),
        (
            {"wavelengths": WL, "values": [0.1, 10**400, 0.3]},
            "emission",
            "values[1]",
            ["expected a finite number"],
        ),
        (
            {"wavelengths": WL, "values": [0.5, 1.2, 0.3]},
            "reflectance",
            "values[1]",
            ["found 1.2 (at 500 nm)", "expected a reflectance in [0, 1]"],
        ),
        (
            {"wavelengths": WL, "values": [0.5, 0.6, 0.3], "scale": 2},
            "reflectance",
            "values[1]",
            ["found 1.2 = 0.6 x scale 2 (at 500 nm)", "reflectance in [0, 1]"],
        ),
        (
            {"wavelengths": WL, "values": [1, 1, 1], "scale": -1},
            "emission",
            "scale",
            ["found -1", ">= 0"],
        ),
        (
            {"wavelengths": WL, "values": [10, 10, 10], "scale": 1e38},
            "emission",
            "scale",
            ["beyond float32"],
        ),
        # the wrong role
        (
            {"illuminant": "FL2", "Y": 1},
            "reflectance",
            None,
            [
                "{ illuminant = 'FL2' } where a reflectance goes",
                "an illuminant is an emission spectrum",
            ],
        ),
        (
            {"colorchecker": "red"},
            "emission",
            None,
            [
                "{ colorchecker = 'red' } where an emission spectrum goes",
                "a ColorChecker patch is a reflectance",
            ],
        ),
        # missing and extra keys
        ({"wavelengths": WL}, "emission", None, ["missing required field 'values'"]),
        ({"values": [0, 0, 0]}, "emission", None, ["missing required field 'wavelengths'"]),
        ({"illuminant": "FL2"}, "emission", None, ["found neither of Y and scale", "exactly one"]),
        (
            {"illuminant": "FL2", "Y": 1, "scale": 2},
            "emission",
            None,
            ["found both of Y and scale"],
        ),
        ({"illuminant": "FL2", "Y": -1}, "emission", "Y", ["found -1", ">= 0"]),
        (
            {"illuminant": "FL2", "Y": "bright"},
            "emission",
            "Y",
            ["'bright' (a string)", "expected a number"],
        ),
        (
            {"wavelengths": WL, "values": [0, 0, 0], "Y": 1},
            "emission",
            None,
            ["unknown key 'Y' in a sampled spectrum", "expected only wavelengths, values, scale"],
        ),
        (
            {"colorchecker": "red", "scale": 0.5},
            "reflectance",
            None,
            ["unknown key 'scale' in a colorchecker spectrum", "expected only colorchecker"],
        ),
        (
            {"illuminant": "FL2", "Y": 1, "cct": 4000, "x": 1},
            "emission",
            None,
            ["unknown keys 'cct', 'x'"],
        ),
        (
            {"colorchecker": "red", "illuminant": "FL2"},
            "emission",
            None,
            ["found keys of 2 spectrum forms ('colorchecker', 'illuminant')", "exactly one form"],
        ),
        (
            {"colour": "red"},
            "reflectance",
            None,
            ["found a table with keys 'colour'", "expected a spectrum"],
        ),
        ({}, "reflectance", None, ["found a table with keys none"]),
        ([0.1, 0.2, 0.3], "reflectance", None, ["found a list", "expected a spectrum table"]),
    ],
)
def test_every_bad_spectrum_says_what_was_found_and_expected(raw, role, key, expected):
    with pytest.raises(SpectrumError) as info:
        parse_spectrum(raw, role)
    err = info.value
    message = str(err)
    assert "\n" not in message
    assert err.key == key
    for part in expected:
        assert part in message, (part, message)
    # the caller prefixes the field path
    where = f"materials.ball.kd.{key}" if key else "materials.ball.kd"
    assert err.at("materials.ball.kd") == f"{where}: {err.reason}"
    assert message == (f"{key}: {err.reason}" if key else err.reason)


def test_a_bad_role_is_the_callers_mistake_not_a_spectrum_error():
    with pytest.raises(ValueError, match="role") as info:
        parse_spectrum({"colorchecker": "red"}, "transmittance")
    assert not isinstance(info.value, SpectrumError)


def test_is_spectrum_and_the_only_rgb_message():
    for raw in (
        {"colorchecker": "red"},
        {"illuminant": "A"},
        {"wavelengths": []},
        {"values": [1]},
        {"colorchecker": "nonsense", "extra": 1},
    ):
        assert S.is_spectrum(raw)
    for raw in (
        0.5,
        [0.1, 0.2, 0.3],
        "red",
        None,
        {},
        {"texture": "checkerboard"},
        {"texture": "bitmap", "colorchecker": "red"},
        {"type": "irregular", "wavelengths": "400, 500"},
        {"type": "spectrum", "value": [(400, 1), (500, 1)]},
    ):
        assert not S.is_spectrum(raw)
    message = S.only_rgb_message("shapes[0].texture.color0")
    assert message.startswith(
        "shapes[0].texture.color0: found a spectrum table, expected an RGB colour"
    )
    assert "\n" not in message


# ----------------------------------------------------------------------------
# The one RGB meaning
# ----------------------------------------------------------------------------


def test_the_luminance_weights_are_the_projects():
    from compare.analysis.metrics import LUMINANCE_WEIGHTS

    assert S.LUMINANCE_WEIGHTS == LUMINANCE_WEIGHTS
    assert S.luminance((1.0, 0.0, 0.0)) == LUMINANCE_WEIGHTS[0]


@pytest.mark.parametrize("rho", [0.0, 0.18, 0.5, 1.0])
def test_a_flat_reflectance_is_grey(rho):
    for wl in ([360, 830], [300, 900], list(range(300, 901, 10))):
        rgb = spectrum_rgb(_sampled(wl, [rho] * len(wl), "reflectance"))
        np.testing.assert_allclose(rgb, [rho] * 3, rtol=0, atol=1e-14)  # float64 rounding
    # zero outside its range, as in Mitsuba: flat on 400-700 only is not quite grey
    r, g, b = spectrum_rgb(_sampled([400, 700], [0.5, 0.5], "reflectance"))
    assert max(abs(r - 0.5), abs(g - 0.5), abs(b - 0.5)) > 1e-3


def test_an_equal_energy_emission_of_1_has_y_1():
    e = _sampled([360, 830], [1, 1], "emission")
    assert S.spectrum_xyz(e)[1] == pytest.approx(1.0, abs=1e-14)
    # the project's (Mitsuba's) luminance weights are not exactly the Y row of colour's
    # BT.709 matrix: 1.0000091
    assert S.luminance(spectrum_rgb(e)) == pytest.approx(1.0, abs=2e-5)
    # colour-science's own E (100 everywhere) scaled by 1/100 is the same spectrum
    e100 = parse_spectrum({"illuminant": "E", "scale": 0.01}, "emission")
    np.testing.assert_allclose(spectrum_rgb(e100), spectrum_rgb(e), rtol=1e-14)


def _colour_sd(s: Spectrum):
    """s on the 1 nm grid with scipy's linear interpolant (zero outside), as a colour SD."""
    f = scipy.interpolate.interp1d(
        s.wavelengths, s.values, kind="linear", bounds_error=False, fill_value=0.0
    )
    return colour.SpectralDistribution(f(SHAPE_1NM.wavelengths), SHAPE_1NM.wavelengths)


def _colour_xyz(sd):
    """colour-science's XYZ by integration against E = 1, k so that E = 1 has Y = 1
    (with k given, colour's sd_to_XYZ returns k * sum / 100)."""
    ones = colour.sd_ones(SHAPE_1NM)
    return colour.sd_to_XYZ(sd, CMFS, illuminant=ones, k=100.0 / YBAR_SUM, method="Integration")


def _colour_rgb(xyz):
    return colour.XYZ_to_RGB(
        xyz,
        "ITU-R BT.709",
        illuminant=None,
        chromatic_adaptation_transform=None,
        apply_cctf_encoding=False,
    )


def _colour_meaning(s: Spectrum, sd=None):
    rgb = _colour_rgb(_colour_xyz(_colour_sd(s) if sd is None else sd))
    if s.role == "reflectance":
        rgb = rgb / _colour_rgb(_colour_xyz(colour.sd_ones(SHAPE_1NM)))
    return rgb


def _spectra_for_rederivation():
    out = [_cc(n) for n in S.COLORCHECKER_NAMES]
    out += [_ill(n, 3.0) for n in ("A", "D65", "FL2", "FL11", "LED-B1", "HP1")]
    rng = np.random.default_rng(7)
    for role in ("reflectance", "emission"):
        wl = np.sort(rng.choice(np.arange(300.0, 900.0, 0.5), size=17, replace=False))
        out.append(_sampled(wl, rng.uniform(0, 1, wl.size), role))
    return out


@pytest.mark.parametrize("s", _spectra_for_rederivation(), ids=lambda s: s.label)
def test_spectrum_rgb_is_colour_sciences_own_integration(s):
    np.testing.assert_allclose(spectrum_rgb(s), _colour_meaning(s), rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(S.spectrum_xyz(s), _colour_xyz(_colour_sd(s)), rtol=1e-9, atol=1e-12)


def test_colour_science_aligning_by_itself_gives_the_same_rgb():
    """A spectrum tabulated on all of 360-830 nm at 5 nm: colour-science's own
    linear alignment to 1 nm, no interpolation of ours."""
    wl = np.arange(360.0, 830.1, 5.0)
    v = 0.5 + 0.4 * np.sin(wl / 37.0)
    for role in ("reflectance", "emission"):
        s = _sampled(wl, v, role)
        sd = colour.SpectralDistribution(v, wl, interpolator=colour.LinearInterpolator).align(
            SHAPE_1NM
        )
        np.testing.assert_allclose(spectrum_rgb(s), _colour_meaning(s, sd), rtol=1e-9, atol=1e-12)


def test_the_reflectance_white_is_e_so_an_rgb_renderer_is_exact_under_e():
    e = parse_spectrum({"illuminant": "E", "scale": 0.01}, "emission")
    for name in S.COLORCHECKER_NAMES:
        true, rgb = S.rgb_error_prediction(_cc(name), e)
        np.testing.assert_allclose(true, rgb, rtol=1e-12, atol=1e-15)
        assert S.predicted_delta_e(_cc(name), e) < 1e-9


def test_the_product_spectrum_is_the_product_on_the_1nm_grid():
    r, e = _cc("orange"), _ill("FL2", 2.0)
    p = S.product_spectrum(r, e)
    assert (
        p.role == "emission" and p.label == "colorchecker 'orange' x illuminant FL2 scaled to Y = 2"
    )
    assert p.wavelengths[0] == 380 and p.wavelengths[-1] == 730
    grid = np.arange(360.0, 831.0)
    by_hand = (r.at(grid) * e.at(grid)) @ CMFS.values / YBAR_SUM
    np.testing.assert_allclose(S.spectrum_xyz(p), by_hand, rtol=1e-12)
    m709 = colour.RGB_COLOURSPACES["ITU-R BT.709"].matrix_XYZ_to_RGB
    np.testing.assert_allclose(S.rgb_error_prediction(r, e)[0], m709 @ by_hand, rtol=1e-12)
    np.testing.assert_allclose(
        S.rgb_error_prediction(r, e)[1], np.multiply(spectrum_rgb(r), spectrum_rgb(e)), rtol=1e-15
    )
    # a flat reflectance scales a light: no error
    grey = _sampled([300, 900], [0.4, 0.4], "reflectance")
    true, rgb = S.rgb_error_prediction(grey, e)
    np.testing.assert_allclose(true, 0.4 * np.asarray(spectrum_rgb(e)), rtol=1e-12)
    np.testing.assert_allclose(rgb, true, rtol=1e-12)
    # no overlap: zero
    uv = _sampled([300, 350], [1, 1], "emission")
    assert spectrum_rgb(S.product_spectrum(_sampled([400, 700], [1, 1], "reflectance"), uv)) == (
        0.0,
        0.0,
        0.0,
    )


def test_predicted_delta_e_is_colour_sciences_ciede2000():
    r, e = _cc("purplish blue"), _ill("FL2")
    true, rgb = S.rgb_error_prediction(r, e)
    m_inv = colour.RGB_COLOURSPACES["ITU-R BT.709"].matrix_RGB_to_XYZ
    white = colour.sd_to_XYZ(
        _colour_sd(e),
        CMFS,
        illuminant=colour.sd_ones(SHAPE_1NM),
        k=100.0 / YBAR_SUM,
        method="Integration",
    )
    xy = colour.XYZ_to_xy(white)
    lab = [colour.XYZ_to_Lab(m_inv @ np.asarray(c) / white[1], xy) for c in (true, rgb)]
    expected = colour.delta_E(lab[0], lab[1], method="CIE 2000")
    assert S.predicted_delta_e(r, e) == pytest.approx(float(expected), rel=1e-6)
    assert S.predicted_delta_e(r, e) > 1.0  # FL2's spikes: visibly wrong in RGB


# ----------------------------------------------------------------------------
# Mitsuba
# ----------------------------------------------------------------------------


def test_mitsuba_spectrum_is_the_wavelength_value_list_within_360_830():
    r = _cc("dark skin")
    d = S.mitsuba_spectrum(r)
    assert set(d) == {"type", "value"} and d["type"] == "spectrum"
    assert all(
        isinstance(p, tuple) and len(p) == 2 and all(type(x) is float for x in p)
        for p in d["value"]
    )
    assert d["value"] == [
        (float(w), float(v)) for w, v in zip(r.wavelengths, r.values)
    ]  # 380-730: as is
    wide = _sampled(np.arange(300, 901, 50), np.linspace(0, 12, 13), "emission")
    pairs = S.mitsuba_spectrum(wide)["value"]
    wl = [w for w, _ in pairs]
    assert wl[0] == 360.0 and wl[-1] == 830.0 and wl == sorted(set(wl))
    assert all(v == pytest.approx(float(wide.at(w)), rel=1e-15) for w, v in pairs)
    # cropping to Mitsuba's range leaves the RGB meaning unchanged
    cropped = Spectrum([w for w, _ in pairs], [v for _, v in pairs], "emission", "cropped")
    np.testing.assert_allclose(spectrum_rgb(cropped), spectrum_rgb(wide), rtol=1e-12)
    assert S.mitsuba_spectrum(_sampled([300, 350], [1, 1], "emission"))["value"] == [
        (360.0, 0.0),
        (830.0, 0.0),
    ]


def test_mitsubas_rgb_variant_preintegrates_emission_as_we_do_but_reflectance_under_d65():
    """In the project's own (RGB) variant, Mitsuba turns a spectrum dictionary
    into an RGB itself: an emission as spectrum_rgb (to 0.25 %, its tables), a
    reflectance under D65 instead of E. So RGB scenes must get spectrum_rgb's
    triple, not mitsuba_spectrum's dictionary."""
    from compare import backend

    mi = backend.mitsuba()
    if mi.variant().endswith("spectral"):
        pytest.skip("this session runs a spectral variant")
    for name in ("FL2", "A", "D65", "LED-B1", "E"):
        e = _ill(name)
        emitter = mi.load_dict({"type": "point", "intensity": S.mitsuba_spectrum(e)})
        got = np.array(mi.traverse(emitter)["intensity.value"]).ravel()
        np.testing.assert_allclose(got, spectrum_rgb(e), rtol=2.5e-3)
    d65 = parse_spectrum({"illuminant": "D65", "scale": 1.0}, "emission")
    y_d65 = S.spectrum_xyz(d65)[1]
    worst_vs_e = 0.0
    for name in S.COLORCHECKER_NAMES:
        r = _cc(name)
        bsdf = mi.load_dict({"type": "diffuse", "reflectance": S.mitsuba_spectrum(r)})
        got = np.array(mi.traverse(bsdf)["reflectance.value"]).ravel()
        under_d65 = np.maximum(np.asarray(spectrum_rgb(S.product_spectrum(r, d65))) / y_d65, 0.0)
        np.testing.assert_allclose(got, under_d65, atol=2.5e-3)
        worst_vs_e = max(worst_vs_e, float(np.abs(got - spectrum_rgb(r)).max()))
    assert worst_vs_e > 0.02


_SPECTRAL_CHECK = textwrap.dedent("""
    import json, sys, warnings
    import numpy as np
    warnings.simplefilter("ignore")
    from compare import backend
    from compare.scene import spectra as S
    mi = backend.mitsuba()
    out = {"variant": mi.variant()}
    # 1. the loaded spectrum evaluates to Spectrum.at, zero outside its range
    r = S.parse_spectrum({"colorchecker": "orange"}, "reflectance")
    e = S.parse_spectrum({"illuminant": "FL2", "Y": 1}, "emission")
    wide = S.parse_spectrum({"wavelengths": [300, 500, 900], "values": [1, 3, 2]}, "emission")
    si = mi.SurfaceInteraction3f()
    evals = []
    for s in (r, e, wide):
        tex = mi.load_dict(S.mitsuba_spectrum(s))
        for wl in ([365.0, 380.0, 384.5, 555.5], [600.0, 729.5, 730.0, 731.0], [779.0, 780.0, 800.0, 829.0]):
            si.wavelengths = mi.Spectrum(wl)
            evals.append([list(map(float, tex.eval(si))), list(map(float, s.at(wl)))])
    out["evals"] = evals
    # 2. a unit-radiance sky and an FL2 sky seen by the spectral film
    renders = []
    for s in (S.parse_spectrum({"wavelengths": [360, 830], "values": [1, 1]}, "emission"), e):
        scene = mi.load_dict({"type": "scene", "integrator": {"type": "path"},
            "sensor": {"type": "perspective",
                       "film": {"type": "hdrfilm", "width": 8, "height": 8, "rfilter": {"type": "box"}},
                       "sampler": {"type": "independent", "sample_count": 1024}},
            "sky": {"type": "constant", "radiance": S.mitsuba_spectrum(s)}})
        img = np.array(mi.render(scene, seed=3), dtype=np.float64).reshape(-1, 3)
        renders.append([img.mean(0).tolist(), list(S.spectrum_rgb(s))])
    out["renders"] = renders
    out["normalization"] = float(mi.MI_CIE_Y_NORMALIZATION)
    print(json.dumps(out))
""")


def test_mitsubas_spectral_variant_sees_the_same_spectrum(tmp_path):
    """In a child process with LIGHTING_COMPARE_VARIANT=scalar_spectral (set by
    compare.backend; this session's variant is untouched): the loaded dictionary
    evaluates to Spectrum.at, and the spectral film renders a spectrum at
    mitsuba_spectral_gain() x spectrum_rgb (Mitsuba's MI_CIE_Y_NORMALIZATION
    against its own curves' integral: a unit spectrum renders at Y = 1.0010)."""
    from compare import backend

    if "scalar_spectral" not in backend.mitsuba().variants():
        pytest.skip("this Mitsuba build has no scalar_spectral variant")
    env = dict(os.environ, LIGHTING_COMPARE_VARIANT="scalar_spectral")
    run = subprocess.run(
        [sys.executable, "-c", _SPECTRAL_CHECK],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    import json

    out = json.loads(run.stdout.strip().splitlines()[-1])
    assert out["variant"] == "scalar_spectral"
    assert out["normalization"] == pytest.approx(S.MITSUBA_CIE_Y_NORMALIZATION, rel=1e-15)
    for got, ours in out["evals"]:
        np.testing.assert_allclose(got, ours, rtol=1e-6, atol=1e-6)
    gain = S.mitsuba_spectral_gain()
    assert gain == pytest.approx(1.0010, abs=1e-4)
    for got, ours in out["renders"]:
        # Monte Carlo over wavelengths (1024 spp x 64 pixels, fixed seed): 0.1 % on luminance
        assert S.luminance(got) == pytest.approx(gain * S.luminance(ours), rel=1e-3)
        np.testing.assert_allclose(got, gain * np.asarray(ours), rtol=6e-3)
    unit = out["renders"][0][0]
    assert S.luminance(unit) > 1.0004  # the 0.1 % is Mitsuba's, not noise


# ----------------------------------------------------------------------------
# Properties
# ----------------------------------------------------------------------------


@st.composite
def valid_sampled(draw):
    role = draw(st.sampled_from(S.ROLES))
    wl = draw(st.lists(st.floats(300, 900, allow_nan=False), min_size=2, max_size=40, unique=True))
    wl = sorted(wl)
    top = 1.0 if role == "reflectance" else 1e6
    values = draw(st.lists(st.floats(0, top, allow_nan=False), min_size=len(wl), max_size=len(wl)))
    raw = {"wavelengths": wl, "values": values}
    if draw(st.booleans()):
        raw["scale"] = draw(st.floats(0, 1, allow_nan=False))
    return raw, role


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(valid_sampled())
def test_random_valid_sampled_spectra_parse_to_finite_rgb_of_non_negative_luminance(case):
    raw, role = case
    s = parse_spectrum(raw, role)
    rgb = spectrum_rgb(s)
    assert all(math.isfinite(c) for c in rgb)
    assert S.luminance(rgb) >= -1e-12 * (1.0 + max(abs(c) for c in rgb))
    assert S.spectrum_xyz(s)[1] >= 0.0
    if role == "reflectance":
        assert S.luminance(rgb) <= 1.0 + 1e-9
    d = S.mitsuba_spectrum(s)
    assert all(360.0 <= w <= 830.0 and v >= 0.0 for w, v in d["value"])


_junk = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**30), 10**30),
    st.integers(10**300, 10**400),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8),
    st.lists(st.floats(allow_nan=True), max_size=4),
    st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
)
_number_lists = st.lists(
    st.one_of(
        st.floats(allow_nan=True, allow_infinity=True), st.integers(-(10**3), 10**500), _junk
    ),
    max_size=12,
)


@st.composite
def invalid_tables(draw):
    keys = ["wavelengths", "values", "scale", "Y", "colorchecker", "illuminant", "other"]
    raw = {}
    for key in draw(st.lists(st.sampled_from(keys), max_size=5, unique=True)):
        if key in ("wavelengths", "values"):
            raw[key] = draw(st.one_of(_number_lists, _junk))
        elif key in ("colorchecker", "illuminant"):
            raw[key] = draw(
                st.one_of(st.sampled_from(["red", "FL2", "D65", "dark skin", "nope", ""]), _junk)
            )
        else:
            raw[key] = draw(_junk)
    return draw(st.one_of(st.just(raw), _junk)), draw(st.sampled_from(S.ROLES))


def _valid(raw, role):
    """Whether raw is one of the three forms, valid for role (the rules, restated)."""
    if not isinstance(raw, dict):
        return False

    def num(x):
        return (
            isinstance(x, (int, float))
            and not isinstance(x, bool)
            and math.isfinite(float(x) if abs(x) < 1e308 else math.inf)
            and abs(x) <= 3.4028234663852886e38
        )

    keys = set(raw)
    if keys in ({"wavelengths", "values"}, {"wavelengths", "values", "scale"}):
        wl, v = raw["wavelengths"], raw["values"]
        if not (isinstance(wl, list) and isinstance(v, list) and len(wl) == len(v) >= 2):
            return False
        if not all(num(x) for x in wl + v) or (
            "scale" in raw and not (num(raw["scale"]) and raw["scale"] >= 0)
        ):
            return False
        wl, v = np.array(wl, float), np.array(v, float) * float(raw.get("scale", 1.0))
        return bool(
            np.all(np.diff(wl) > 0)
            and wl[0] >= 300
            and wl[-1] <= 900
            and np.all(v >= 0)
            and np.all(v <= 3.4028234663852886e38)
            and (role == "emission" or np.all(v <= 1))
        )
    if keys == {"colorchecker"}:
        return role == "reflectance" and raw["colorchecker"] in ("red", "dark skin")
    if keys in ({"illuminant", "Y"}, {"illuminant", "scale"}):
        k = (keys - {"illuminant"}).pop()
        return (
            role == "emission"
            and raw["illuminant"] in ("FL2", "D65")
            and num(raw[k])
            and raw[k] >= 0
        )
    return False


@settings(max_examples=500, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(invalid_tables())
def test_random_tables_give_a_spectrum_or_a_spectrum_error_never_another_exception(case):
    raw, role = case
    try:
        s = parse_spectrum(raw, role)
    except SpectrumError as err:
        assert str(err) and "\n" not in str(err)
        assert not _valid(raw, role), (raw, role, str(err))
    else:
        assert _valid(raw, role), (raw, role)
        assert all(math.isfinite(c) for c in spectrum_rgb(s))


# ----------------------------------------------------------------------------
# A given RGB (an imported file's Mitsuba RGB) and Mitsuba's XML spectra
# ----------------------------------------------------------------------------


def test_a_given_rgb_stands_for_the_spectrum_in_the_rgb_renders_only():
    """``rgb`` is what spectrum_rgb returns (the RGB renders' colour); the RGB
    meaning, the product spectrum (the true colour) and the spectrum itself
    ignore it; the scale does not apply to it; one number is a grey."""
    plain = _sampled([400, 700], [0.2, 0.6], "reflectance")
    given = _sampled([400, 700], [0.2, 0.6], "reflectance", rgb=[0.1, 0.2, 0.3])
    assert spectrum_rgb(given) == (0.1, 0.2, 0.3)
    assert S.rgb_meaning(given) == spectrum_rgb(plain) == S.rgb_meaning(plain)
    assert given.label == "sampled (2 values) with its RGB given"
    np.testing.assert_array_equal(given.values, plain.values)
    e = _sampled([400, 700], [1.0, 2.0], "emission", scale=2.0, rgb=5)
    assert spectrum_rgb(e) == (5.0, 5.0, 5.0) and e.values.tolist() == [2.0, 4.0]
    true, rgb_renderer = S.rgb_error_prediction(given, e)
    assert rgb_renderer == (0.5, 1.0, 1.5)
    assert true == S.rgb_meaning(S.product_spectrum(given, e))


@pytest.mark.parametrize(
    "rgb, role, key, expected",
    [
        ([0.1, -0.2, 0.3], "emission", "rgb[1]", "found -0.2, expected a channel >= 0"),
        ([0.1, 1.2, 0.3], "reflectance", "rgb[1]", "in [0, 1] (a reflectance)"),
        ([0.1, 0.2], "emission", "rgb", "expected [r, g, b] (3 numbers) or one number"),
        ("red", "emission", "rgb", "found 'red' (a string), expected a number"),
        ([0.1, float("nan"), 0.3], "emission", "rgb[1]", "expected a finite number"),
    ],
)
def test_a_bad_given_rgb_says_what_was_found(rgb, role, key, expected):
    with pytest.raises(SpectrumError) as info:
        _sampled([400, 700], [0.2, 0.6], role, rgb=rgb)
    assert info.value.key == key and expected in info.value.reason


def test_mitsuba_xml_spectra_are_the_function_mitsuba_evaluates(tmp_path):
    """Pairs as written (restricted to 360-830 nm, ends interpolated), one
    value as [360, 830] x [v, v], an .spd file with comments and blank lines;
    what the scene format cannot hold is a SpectrumError naming the reason."""
    t = S.mitsuba_xml_spectrum(((300, 0.0), (400, 0.5), (900, 1.0)), "reflectance", (0.5,) * 3)
    assert t["wavelengths"] == [360.0, 400.0, 830.0]
    np.testing.assert_allclose(t["values"], [0.3, 0.5, 0.93])
    assert t["rgb"] == [0.5, 0.5, 0.5]
    assert parse_spectrum(t, "reflectance").rgb == (0.5, 0.5, 0.5)
    t = S.mitsuba_xml_spectrum(2.5, "emission", (3.0, 2.4, 2.3))
    assert t == {"wavelengths": [360.0, 830.0], "values": [2.5, 2.5], "rgb": [3.0, 2.4, 2.3]}
    spd = tmp_path / "s.spd"
    spd.write_text("# wl value\n\n400 0.25\n  500\t0.5 \n600 1.0\n")
    t = S.mitsuba_xml_spectrum(None, "emission", (1.0, 1.0, 1.0), path=spd)
    assert t["wavelengths"] == [400.0, 500.0, 600.0] and t["values"] == [0.25, 0.5, 1.0]
    with pytest.raises(SpectrumError, match="reflectance in"):
        S.mitsuba_xml_spectrum(((400, 0.5), (700, 1.5)), "reflectance", (0.5,) * 3)
    with pytest.raises(SpectrumError, match="overlaps 360-830"):
        S.mitsuba_xml_spectrum(((900, 0.5), (1000, 0.5)), "emission", (0.0,) * 3)
    spd.write_text("400 0.25\n500 a\n")
    with pytest.raises(SpectrumError, match=r"s\.spd:2: found '500 a'"):
        S.read_spd(spd)
