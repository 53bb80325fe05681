"""compare.colorimetry: each colour constant written once, checked against its source."""

import subprocess
import sys

import numpy as np
import pytest

from compare import colorimetry as C

from tests.conftest import ROOT


def test01_bt709_matrices_are_colour_sciences():
    import colour

    space = colour.RGB_COLOURSPACES["ITU-R BT.709"]
    np.testing.assert_allclose(C.BT709_RGB_TO_XYZ, space.matrix_RGB_to_XYZ, rtol=0, atol=1e-15)
    np.testing.assert_allclose(C.BT709_XYZ_TO_RGB, space.matrix_XYZ_to_RGB, rtol=0, atol=1e-15)
    np.testing.assert_allclose(C.BT709_XYZ_TO_RGB @ C.BT709_RGB_TO_XYZ, np.eye(3), atol=1e-12)


def test02_mitsuba_matrix_is_srgb_to_xyz_and_its_y_row_the_luminance():
    from compare import backend

    mi = backend.mitsuba()
    for rgb in np.eye(3):
        xyz = np.asarray(mi.srgb_to_xyz(mi.Color3f(*map(float, rgb)))).ravel()
        np.testing.assert_allclose(xyz, C.MITSUBA_RGB_TO_XYZ @ rgb, rtol=1e-6, atol=1e-7)
        y = float(np.asarray(mi.luminance(mi.Color3f(*map(float, rgb)))).ravel()[0])
        assert y == pytest.approx(float(np.dot(C.LUMINANCE_WEIGHTS, rgb)), rel=1e-6)
    assert C.LUMINANCE_WEIGHTS == tuple(C.MITSUBA_RGB_TO_XYZ[1])
    assert all(type(w) is float for w in C.LUMINANCE_WEIGHTS)


def test03_the_two_matrices_are_two_facts():
    """Mitsuba's matrix is BT.709 rounded to six decimals: 3.1e-4 apart, so its Y row
    (the luminance) is not BT.709's; neither may stand in for the other."""
    diff = np.abs(C.MITSUBA_RGB_TO_XYZ - C.BT709_RGB_TO_XYZ).max()
    assert 1e-4 < diff < 4e-4
    assert C.LUMINANCE_WEIGHTS != tuple(C.BT709_RGB_TO_XYZ[1])


def test04_every_user_reads_the_one_module():
    from compare.analysis import metrics, statistics
    from compare.scene import spectra

    assert metrics.LUMINANCE_WEIGHTS is C.LUMINANCE_WEIGHTS
    assert spectra.LUMINANCE_WEIGHTS is C.LUMINANCE_WEIGHTS
    assert statistics.RGB_TO_XYZ is C.MITSUBA_RGB_TO_XYZ
    assert statistics.RELATIVE_MSE_EPS is metrics.RELATIVE_MSE_EPS
    assert spectra._observer()[3] is C.BT709_XYZ_TO_RGB
    rgb = np.array([0.3, 0.5, 0.2])
    np.testing.assert_array_equal(statistics.rgb_to_xyz(rgb), C.MITSUBA_RGB_TO_XYZ @ rgb)


def test05_read_only_and_light():
    with pytest.raises(ValueError):
        C.BT709_XYZ_TO_RGB[0, 0] = 1.0
    code = (
        "import sys, compare.colorimetry; print(sorted({'colour', 'mitsuba'} & set(sys.modules)))"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert res.stdout.split() == ["[]"], res.stderr
