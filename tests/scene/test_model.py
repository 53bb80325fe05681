"""The scene records: transforms and the material's energy-conserving ks."""

import numpy as np
import pytest

from compare.scene import Material, transform_matrix


def test01_transform_order():
    m = transform_matrix(
        [("scale", 2.0), ("rotate", {"axis": [0, 0, 1], "angle": 90}), ("translate", [1, 0, 0])]
    )
    # (1,0,0) -> scale (2,0,0) -> rotate 90 about z (0,2,0) -> translate (1,2,0)
    np.testing.assert_allclose(m @ [1, 0, 0, 1], [1, 2, 0, 1], atol=1e-12)


@pytest.mark.parametrize(
    "kd, ks, conserving",
    [
        ((0.5, 0.5, 0.5), (0.2, 0.2, 0.2), (0.2, 0.2, 0.2)),  # kd + ks <= 1: ks as given
        ((0.7, 0.6, 0.5), (0.5, 0.5, 0.5), (0.3, 0.4, 0.5)),  # per channel: min(ks, 1 - kd)
        (
            (1.2, 0.0, 0.9),
            (1.0, 1.0, 0.05),
            (0.0, 1.0, 0.05),
        ),  # never negative (kd > 1 built directly)
    ],
)
def test02_conserving_ks(kd, ks, conserving):
    m = Material("m", kd, ks, kd, 10.0)
    np.testing.assert_allclose(m.conserving_ks, conserving, atol=1e-12)
    assert m.energy_conserving == (m.conserving_ks == ks)
    assert all(s >= 0 and (d + s <= 1 + 1e-12 or s == 0) for d, s in zip(kd, m.conserving_ks))
