"""From linear radiance to display-referred values: exposure, clip, sRGB encoding.

Every PNG the project writes and every display-referred metric (PSNR, SSIM,
Delta E, LDR-FLIP) goes through :func:`to_display`, so "what the picture
shows" means the same thing everywhere.
"""

from __future__ import annotations

import colour
import numpy as np

__all__ = ["to_display", "exposure_scale"]


def exposure_scale(exposure: float) -> float:
    """Linear factor of an exposure given in stops (EV): ``2 ** exposure``."""
    return float(2.0**exposure)


def to_display(radiance, *, exposure: float = 0.0):
    """Display-referred sRGB values in [0, 1].

    Parameters
    ----------
    radiance : array (..., 3), linear RGB radiance with Rec.709/sRGB primaries.
    exposure : float, stops; the radiance is multiplied by ``2 ** exposure``.

    Returns
    -------
    array (..., 3) float64: ``sRGB_OETF(clip(radiance * 2**exposure, 0, 1))``,
    the piecewise sRGB encoding of IEC 61966-2-1 from colour-science.
    """
    linear = np.clip(np.asarray(radiance, dtype=np.float64) * exposure_scale(exposure), 0.0, 1.0)
    return np.asarray(colour.cctf_encoding(linear, function="sRGB"), dtype=np.float64)
