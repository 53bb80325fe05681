"""Per-pixel moments of a render: the variance of a pixel's Monte Carlo mean.

Every render runs inside Mitsuba's ``moment`` integrator
(:mod:`compare.render.passes`), which gives each pixel the mean of its
samples (m1) and of their squares (m2). From them comes the variance of the
pixel's mean, which the statistics (:mod:`compare.analysis.statistics`) and
the renders themselves (:meth:`compare.render.passes.Render.variance_of_mean_xyz`)
use.
"""

from __future__ import annotations

import numpy as np

from compare.arrays import NonFiniteImage

__all__ = ["variance_of_mean", "spp_array"]


def spp_array(spp, hw, name="spp", minimum=1) -> np.ndarray:
    s = np.asarray(spp, dtype=np.float64)
    if s.ndim not in (0, 2) or (s.ndim == 2 and s.shape != tuple(hw)):
        raise ValueError(
            f"{name} must be a scalar or an (H, W) = {tuple(hw)} array, got shape {s.shape}"
        )
    if not np.all(np.isfinite(s)) or np.any(s < minimum):
        raise ValueError(f"{name} must be finite and >= {minimum}, got min {s.min()!r}")
    return np.broadcast_to(s, tuple(hw))[..., None]


def variance_of_mean(m1, m2, spp, *, ddof: int = 1) -> np.ndarray:
    """Variance of each pixel's Monte Carlo mean from its sample moments.

    ``max(m2 - m1^2, 0) / (spp - ddof)``: ``m1`` and ``m2`` are the per-pixel
    means of the samples and of their squares (arrays (H, W, C), e.g. XYZ
    from Mitsuba's ``moment`` integrator), ``spp`` a scalar or (H, W) array.
    ``ddof = 1`` (default) is the unbiased estimate; ``ddof = 0`` is
    ``(m2 - m1^2) / spp``. The clamp at 0 removes float32 round-off.
    Returns float64 (H, W, C), units: (radiance)^2.
    """
    a = np.asarray(m1, dtype=np.float64)
    b = np.asarray(m2, dtype=np.float64)
    if a.shape != b.shape or a.ndim != 3:
        raise ValueError(
            f"m1 and m2 must be H x W x C arrays of one shape, got {a.shape} and {b.shape}"
        )
    for arr, name in ((a, "m1"), (b, "m2")):
        if not np.isfinite(arr).all():
            bad = ~np.isfinite(arr).all(axis=-1)
            raise NonFiniteImage(name, int(bad.sum()))
    if (b < 0).any():
        raise ValueError(
            f"m2 (mean of squares) is negative in {int((b < 0).any(axis=-1).sum())} pixel(s)"
        )
    if ddof not in (0, 1):
        raise ValueError(f"ddof must be 0 or 1, got {ddof!r}")
    s = spp_array(spp, a.shape[:2], minimum=ddof + 1)
    return np.maximum(b - a * a, 0.0) / (s - ddof)
