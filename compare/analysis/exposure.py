"""The display exposure of a scene that gives none: a key value from its reference.

An imported scene (Mitsuba XML, OBJ) carries no display exposure of its own,
and its radiance can be of any scale (McGuire's Cornell boxes have a mean of
about 0.002 W/(m^2 sr): black at exposure 0). Its exposure is then chosen
from the reference image, the way a photographer meters a highlight: the
exposure E (stops) that maps the :data:`PERCENTILE` th percentile of the
luminance of the lit compared pixels to :data:`KEY` of display white,

    2^E * Y_p = KEY,   E = log2(KEY / Y_p).

Lit pixels are the compared ones whose reference luminance is above 0 (a
black background or an unlit wall does not pull the exposure up). Display
metrics (PSNR, SSIM, Delta E, FLIP) and the PNGs then use E; the page says
it was chosen, and how. A scene file's own ``exposure`` always wins: the
project's TOML scenes and an OBJ overlay that sets one.

Images are (H, W, 3) linear Rec.709 RGB radiance; luminance is the project's
(:func:`compare.analysis.metrics.luminance`).
"""

from __future__ import annotations

import math

import numpy as np

from compare.analysis.metrics import luminance

__all__ = ["KEY", "PERCENTILE", "RULE", "key_exposure"]

#: The display value (of white, 1.0) the metered luminance is mapped to.
KEY = 0.8
#: The percentile of the lit pixels' luminance that is metered.
PERCENTILE = 99.0
#: The rule in words, for the page and the summaries.
RULE = (
    f"chosen from the reference: the exposure that maps the {PERCENTILE:g}th percentile "
    f"of the lit compared pixels' luminance to {KEY:g} of white (the scene file gives none)"
)


def key_exposure(reference, mask=None) -> float:
    """E = log2(KEY / Y_p) in stops (module docstring): ``reference`` (H, W, 3)
    linear RGB radiance, ``mask`` (H, W) bool of the compared pixels (None:
    all). 0.0 when no compared pixel is lit (nothing to meter).

    >>> key_exposure(np.full((4, 4, 3), 0.1))   # 0.1 -> 0.8: three stops
    3.0
    >>> key_exposure(np.zeros((2, 2, 3)))
    0.0
    """
    y = luminance(np.asarray(reference, np.float64))
    if mask is not None:
        y = y[np.asarray(mask, bool)]
    lit = y[np.isfinite(y) & (y > 0.0)]
    if lit.size == 0:
        return 0.0
    return float(math.log2(KEY / float(np.percentile(lit, PERCENTILE))))
