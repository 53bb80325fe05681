"""compare.render.moments: the variance of a pixel's mean from its moments."""

import numpy as np
import pytest

from compare.render.moments import variance_of_mean


def test01_hand_values():
    """Samples 1, 1, 3, 3: m1 = 2, m2 = 5; the unbiased variance of the mean is
    (m2 - m1^2) / (spp - 1) = 1 / 3, the plug-in one (m2 - m1^2) / spp = 1 / 4."""
    m1 = np.full((1, 1, 1), 2.0)
    m2 = np.full((1, 1, 1), 5.0)
    assert variance_of_mean(m1, m2, 4)[0, 0, 0] == pytest.approx(1 / 3)
    assert variance_of_mean(m1, m2, 4, ddof=0)[0, 0, 0] == pytest.approx(1 / 4)


def test02_round_off_clamps_at_zero_and_spp_per_pixel():
    m1 = np.array([[[1.0], [2.0]]])
    m2 = np.array([[[1.0 - 1e-9], [6.0]]])
    spp = np.array([[2.0, 3.0]])
    out = variance_of_mean(m1, m2, spp)
    assert out[0, 0, 0] == 0.0 and out[0, 1, 0] == pytest.approx(1.0)


@pytest.mark.parametrize(
    "m1, m2, spp, match",
    [
        (np.full((1, 1, 1), np.nan), np.ones((1, 1, 1)), 4, "non-finite"),
        (np.ones((1, 1, 1)), -np.ones((1, 1, 1)), 4, "negative"),
        (np.ones((1, 1, 1)), np.ones((1, 1, 1)), 1, ">= 2"),
        (np.ones((2, 2)), np.ones((2, 2)), 4, "H x W x C"),
    ],
)
def test03_bad_moments_are_refused(m1, m2, spp, match):
    with pytest.raises(ValueError, match=match):
        variance_of_mean(m1, m2, spp)
