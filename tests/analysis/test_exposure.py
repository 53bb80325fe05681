"""The display exposure of an imported scene that gives none (issue "Real scenes", item 7)."""

import math

import numpy as np
import pytest

from compare.analysis.exposure import KEY, PERCENTILE, key_exposure
from compare.scene import load_scene

from tests.conftest import SCENES

FOREIGN = SCENES.parent / "examples" / "foreign"


def test_the_metered_luminance_lands_on_the_key():
    """2^E Y_p = KEY for the PERCENTILE-th percentile Y_p of the lit compared
    pixels: black pixels and pixels outside the mask do not count."""
    rng = np.random.default_rng(3)
    image = rng.uniform(0.0, 0.01, (40, 50, 3))
    image[:10] = 0.0  # a black background
    mask = np.ones((40, 50), bool)
    mask[:, :5] = False
    image[:, :5] = 100.0  # bright, but not compared
    e = key_exposure(image, mask)
    y = image[mask] @ [0.212671, 0.715160, 0.072169]
    assert 2.0**e * np.percentile(y[y > 0], PERCENTILE) == pytest.approx(KEY, rel=1e-12)
    assert key_exposure(np.zeros((3, 3, 3))) == 0.0
    assert key_exposure(np.full((2, 2, 3), KEY)) == pytest.approx(0.0, abs=1e-12)
    assert key_exposure(np.full((2, 2, 3), KEY / 8)) == pytest.approx(3.0, abs=1e-12)


def test_only_a_scene_without_an_exposure_of_its_own_is_metered():
    """The suite's TOML scenes give theirs (default 0); McGuire's OBJ box gives
    none (no overlay): the comparison meters it."""
    assert load_scene(SCENES / "lambert_plane.toml").own_exposure
    assert not load_scene(FOREIGN / "mcguire_cornellbox" / "CornellBox-Original.obj").own_exposure


@pytest.mark.slow
def test_an_imported_box_is_shown_at_its_metered_exposure():
    """McGuire's Cornell box at quality tiny: about 1.6 stops up, the rule in
    the comparison, and its background (black, nothing hit) left out of the
    compared pixels."""
    from compare.analysis.comparison import compare_scene  # noqa: PLC0415 - ~1 s of imports
    from compare.render.cache import Cache  # noqa: PLC0415 - with the comparison

    c = compare_scene(
        FOREIGN / "mcguire_cornellbox" / "CornellBox-Original.obj",
        quality="tiny",
        cache=Cache(enabled=False),
    )
    assert c.exposure_rule and "99th percentile" in c.exposure_rule
    assert c.exposure == pytest.approx(key_exposure(c.reference, c.mask), abs=1e-12)
    assert 0.5 < c.exposure < 4.0 and math.isfinite(c.exposure)
    assert 0.1 < c.mask.mean() < 0.6  # the box fills the middle of the frame
